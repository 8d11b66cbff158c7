"""Chatter stability from the tool-tip FRF: the zero-order (Budak–Altintas) lobes and boundary (zoa.py),
frequency grids fine enough for lightly damped modes (frequency_grid.py), the speed-dependent boundary
(speed_boundary.py) and the recommendation (recommendation.py) with its robust search (robust.py), and the delay equation
itself: a modal fit of the FRF (modal_fit.py, vector_fit.py) discretized over the tooth period
(semidiscretization.py, sd_core.py; from FRFs: sd_from_frf.py); method.py says which answers. A new
speed when chatter is heard: chatter_speed.py."""
from .zoa import (Boundary, CuttingConditions, Lobes, boundary_from_frf, check_speed_grid, directional_matrix,
                  rotation_to_feed_frame, stability_boundary, turning_lobes, validate_frf, zoa_lobes)
from .speed_boundary import (DEFAULT_FRF_SPEED_STEP_RPM, SpeedDependentBoundary, frf_speed_nodes,
                             interpolation_error, lobe_frf_at_speed, refined_speed_boundary,
                             speed_dependent_boundary)
from .recommendation import Recommendation, recommend
from .frequency_grid import refine_for_lobes, refine_frequency_grid, resolution_notes
from .semidiscretization import SdBoundary, sd_boundary
from .method import METHODS, ChosenBoundary, band_on_sd, choose, cut_fraction, resolve
from .sd_from_frf import fit_modes, sd_boundary_from_frf, speed_dependent_sd
from .chatter_speed import ChatterSpeed, speed_on_chatter

__all__ = ["Boundary", "ChatterSpeed", "ChosenBoundary", "CuttingConditions", "DEFAULT_FRF_SPEED_STEP_RPM", "Lobes", "METHODS",
           "Recommendation", "SdBoundary", "SpeedDependentBoundary", "band_on_sd", "boundary_from_frf",
           "check_speed_grid", "choose", "cut_fraction", "directional_matrix", "frf_speed_nodes",
           "interpolation_error", "fit_modes", "lobe_frf_at_speed", "recommend", "refine_for_lobes", "refine_frequency_grid",
           "refined_speed_boundary", "resolution_notes", "resolve", "rotation_to_feed_frame", "sd_boundary", "sd_boundary_from_frf",
           "speed_dependent_boundary", "speed_dependent_sd", "speed_on_chatter", "stability_boundary", "turning_lobes",
           "validate_frf", "zoa_lobes"]
