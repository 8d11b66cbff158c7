"""The functions of the flat public namespace that combine several subpackages (docs/api.md).

Each is a thin front over the subpackage that does the work, with the argument names of the whole API:
``model``, ``tool`` (an id or a Tool), ``speed_rpm`` (rev/min), ``frequency_hz`` (Hz).
"""
from __future__ import annotations

import threading
import weakref

import numpy as np

from .assembly import Assembly, ToolTipFrf
from .stability import CuttingConditions, Lobes, zoa_lobes

from .numerics.vocabulary import FRF_METHODS

# One Assembly per model object, so that repeated calls reuse its caches (the spindle–holder
# receptances per speed and grid, the segments' eigen-solutions) and a tool swap recouples only the tool.
_ASSEMBLIES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def _assembly(model) -> Assembly:
    with _LOCK:
        assembly = _ASSEMBLIES.get(model)
        if assembly is None:
            assembly = _ASSEMBLIES[model] = Assembly(model)
        return assembly


def tool_tip_frf(model, tool, speed_rpm: float, frequency_hz, method: str = "analytical") -> ToolTipFrf:
    """The tool-tip FRF of ``model`` with ``tool`` at ``speed_rpm``.

    frequency_hz (n,) Hz, ≥ 0; method: "analytical" (the paper's modal sum, the default), "exact"
    (closed-form dynamic stiffness, no truncation) or "fem" (the Nelson finite-element reference).
    Returns a ToolTipFrf: frequency_hz (n,), H (n, 2, 2) m/N (H[:, i, j] = displacement i per force j,
    x = 0, y = 1), R (n, 4, 4) station order; with .plot(), .to_csv(), .to_npz().
    """
    if method not in FRF_METHODS:
        raise ValueError(f"method: must be one of {', '.join(FRF_METHODS)}, got {method!r}")
    if method == "fem":
        from .fem import fem_tool_tip_frf

        return fem_tool_tip_frf(model, tool, speed_rpm, frequency_hz)
    return _assembly(model).tool_tip_frf(tool, speed_rpm, frequency_hz, method=method)


def natural_frequencies(model, tool, speed_rpm: float, fmax_hz: float = 4500.0) -> list:
    """The natural modes of the assembly up to fmax_hz (FEM eigenproblem, with the bearings), lowest
    first: a list of Mode(frequency_hz, damping_ratio, whirl 'forward'|'backward'|'planar', whirl_ratio)."""
    from .fem import model_modes

    return model_modes(model, tool, speed_rpm, fmax_hz)


def campbell(model, tool, speed_rpm, fmax_hz: float = 4500.0):
    """Campbell diagram over speed_rpm (s,): a Campbell with frequency_hz (s, m) and whirl labels,
    and .plot(), .to_csv()."""
    from .fem import campbell as _campbell

    return _campbell(model, tool, np.asarray(speed_rpm, dtype=float), fmax_hz)


def stability_lobes(frf, cutting: CuttingConditions, *, n_lobes: int | None = None,
                    speed_min_rpm: float = 1000.0, H_workpiece=None) -> Lobes:
    """The zero-order (Budak–Altintas) lobes of a tool-tip FRF for one set of cutting conditions.

    frf: anything with frequency_hz (n,) and H (n, 2, 2) (a ToolTipFrf, a MeasuredFrf from read_frf),
    or a pair (frequency_hz, H). Lobes are made for speeds ≥ speed_min_rpm (rev/min); H_workpiece
    (n, 2, 2) m/N, optional, adds a flexible workpiece. Pass the result to stability_boundary for the
    depth limit on a speed grid.
    """
    f, H = (frf.frequency_hz, frf.H) if hasattr(frf, "H") else frf
    return zoa_lobes(f, H, cutting, n_lobes=n_lobes, H_workpiece=H_workpiece, speed_min_rpm=speed_min_rpm)


def model_boundary(model, tool, cutting: CuttingConditions, speed_rpm, *, fmax_hz: float = 4500.0,
                   df_hz: float = 2.0, lobe_tol: float = 0.05, frf_speed_step_rpm: float = 5000.0,
                   method: str = "analytical", rtol: float | None = None, frf=None):
    """The speed-dependent stability boundary of ``model`` with ``tool`` on the speed grid speed_rpm (s,)
    rev/min, as `rotor-dynamics lobes` computes it: FRFs at speed nodes every frf_speed_step_rpm
    (refined by rtol if given), each on the grid df_hz … fmax_hz refined where the lobes jump by
    more than lobe_tol, interpolated in speed between the nodes. frf(speed_rpm, frequency_hz) -> H
    (n, 2, 2): where the FRFs come from (default the model's Assembly, or the FEM for method "fem").
    Returns a SpeedDependentBoundary."""
    from .stability import frf_speed_nodes, refine_for_lobes, speed_dependent_boundary

    if method not in FRF_METHODS:
        raise ValueError(f"method: must be one of {', '.join(FRF_METHODS)}, got {method!r}")
    base = df_hz * np.arange(1, int(np.floor(fmax_hz / df_hz + 1e-9)) + 1)  # 0 Hz is singular free–free
    if frf is None and method == "fem":
        from .fem import fem_tool_tip_frf

        frf = lambda speed, f: fem_tool_tip_frf(model, tool, speed, f).H  # noqa: E731
    elif frf is None:
        asm = Assembly(model)
        frf = lambda speed, f: asm.tool_tip_frf(tool, speed, f, method=method).H  # noqa: E731

    def frf_at(speed):
        f, h, _ = refine_for_lobes(lambda f: frf(speed, f), base, cutting, tol=lobe_tol)
        return f, h

    s = np.asarray(speed_rpm, dtype=float)
    nodes = frf_speed_nodes(float(s.min()), float(s.max()), frf_speed_step_rpm)
    return speed_dependent_boundary(frf_at, nodes, cutting, speed_rpm=s, idle=False, rtol=rtol)


def stability_band(model, tool, cutting: CuttingConditions, speed_rpm, band, *, nominal=None,
                   n_samples: int = 16, quantile: float = 0.1, seed: int = 0, **boundary_options):
    """The stability boundary of ``model`` with its band under ``band`` (a ParameterBand: ±% ranges
    or a calibration's covariance), on the speed grid speed_rpm (s,) rev/min: n_samples models drawn
    from the band, each boundary by model_boundary(**boundary_options) (tool: an id, or a Tool
    whose id is looked up in each sample so that a fitted tool joint varies), and at each speed the
    quantile and 1 − quantile of the samples. nominal: the model's own boundary, if computed.
    When the band holds bearing values only, every sample's FRFs come from one bearing reduction
    per speed (the bearing-free rotor, computed once per frequency; assembly.GrowingReduction),
    equal to the Assembly's to ~1e-8. Returns a BoundaryBand; ``.low`` goes to
    recommend(band_boundaries=[...])."""
    from .calibration import parameters
    from .calibration.uncertainty import boundary_band

    tool_id = tool if isinstance(tool, str) else tool.id
    own = tool_id in model.tool_ids
    params = parameters(model, band.paths)
    fast = all(p.bearing_only for p in params) and boundary_options.get("method", "analytical") != "fem"
    rotational = any(p.rotational for p in params) or None
    reductions = {}
    base = Assembly(model)

    def reduced(bearings, speed, f):
        if speed not in reductions:
            reductions[speed] = base.growing_bearing_reduction(
                tool_id if own else tool, speed, boundary_options.get("method", "analytical"), rotational)
        return reductions[speed].tip_frf(bearings, f)

    def boundary_of(m):
        t = m.tool(tool_id) if own else tool
        frf = (lambda speed, f: reduced(m.bearings, speed, f)) if fast else None
        return model_boundary(m, t, cutting, speed_rpm, frf=frf, **boundary_options)

    return boundary_band(model, band, boundary_of, nominal=nominal, n_samples=n_samples, quantile=quantile,
                         seed=seed)
