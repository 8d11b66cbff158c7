"""Which stability solution answers: the zero-order (ZOA) boundary, the discretized delay equation on a
fitted modal model (SD, semidiscretization.py), or `auto`.

The ZOA replaces the time-varying cutting force by its average over a tooth period. That is exact when
the directional matrix does not vary (N = 4 full slotting) and good while some tooth is always in the
cut; when the cut is interrupted the force is a pulse train and the ZOA misses the flip lobes and
misplaces the Hopf ones (Insperger & Stépán; on the default case, ae/D = 1/6 with two teeth, the ZOA
is up to 5.1× too high at 18 050 rpm). The measure used is the cut fraction, the share of the tooth
period with a tooth in the cut, N (φex − φst) / 2π, capped at 1. `auto` uses SD where it is below
AUTO_SD_BELOW (the rule and its measurement: docs/stability.md, bench/bench_sd.py), and the ZOA where
the cut is continuous. Where the SD limit is fragile (its largest multiplier stays within 0.002 of 1 over
a wide depth range, so a small model error moves it a lot) the smaller of the two is used.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .sd_core import engagement
from .zoa import Boundary, CuttingConditions

from ..numerics.vocabulary import STABILITY_METHODS as METHODS
AUTO_SD_BELOW = 1.0  # cut fraction below which `auto` uses SD: every interrupted cut


def cut_fraction(cutting: CuttingConditions) -> float:
    """Share of the tooth period during which some tooth is cutting, in (0, 1]."""
    enter, leave = engagement(cutting)
    return min(1.0, cutting.teeth * (leave - enter) / (2 * math.pi))


def resolve(method: str, cutting: CuttingConditions) -> str:
    """'zoa' or 'sd' for method 'zoa', 'sd' or 'auto' (the rule in the module docstring)."""
    if method not in METHODS:
        raise ValueError(f"method: must be one of {', '.join(METHODS)}, got {method!r}")
    if method != "auto":
        return method
    return "sd" if cut_fraction(cutting) < AUTO_SD_BELOW - 1e-12 else "zoa"


@dataclass(frozen=True)
class ChosenBoundary:
    """The boundary a recommendation uses (`boundary`: speed_rpm, depth_limit_m, ... as Boundary,
    label 'sd' or 'zoa'), with the SD boundary's instability kind and fragile flags on the same grid
    (empty strings / False for ZOA), and the ZOA boundary beside it for plots and messages."""

    boundary: Boundary
    method: str
    kind: np.ndarray
    fragile: np.ndarray
    zoa: Boundary | None = None
    sd: object = None  # the SdBoundary it was chosen from (None: the ZOA answers)

    def at(self, speed_rpm: float) -> tuple[str, bool]:
        """(kind, fragile) at the grid speed nearest speed_rpm."""
        i = int(np.argmin(np.abs(self.boundary.speed_rpm - speed_rpm)))
        return str(self.kind[i]), bool(self.fragile[i])

    def plot(self, ax=None):
        """Both boundaries: SD solid with its flip stretches marked, ZOA dashed."""
        from ..io import figures

        ax = figures.draw_boundary(self.boundary, ax, label=f"boundary ({self.method})", color="C0")
        if self.method == "sd" and self.zoa is not None:
            figures.draw_boundary(self.zoa, ax, label="zero-order (ZOA)", color="0.45", ls="--", lw=1.2)
        flip = self.kind == "flip"
        if np.any(flip):
            ax.plot(self.boundary.speed_rpm[flip], self.boundary.depth_limit_m[flip] * 1e3, "v", ms=3,
                    color="C3", label="flip lobe (period doubling)")
        fragile = self.fragile
        if np.any(fragile):
            ax.plot(self.boundary.speed_rpm[fragile], self.boundary.depth_limit_m[fragile] * 1e3, "x", ms=3,
                    color="C1", label="fragile (multiplier within 0.002 of 1)")
        ax.legend(loc="upper left", fontsize="small")
        return ax


def band_on_sd(sd: Boundary, zoa_nominal, zoa_low) -> Boundary:
    """The parameter band's low edge carried over to the SD boundary `sd`. zoa_nominal, zoa_low: the ZOA
    boundary and the band's low edge (anything with speed_rpm and depth_limit_m, on one grid).

    The band is sampled with the ZOA (its BAND_SAMPLES boundaries would take minutes each in SD): at
    each speed of `sd` the ratio zoa_low / zoa_nominal (interpolated in speed, clipped to [0, 1], 1
    where the ZOA has no limit) scales the SD limit. The CLI's `depth --parameter-ranges` and the node
    both use it, so a robust SD answer takes the band as the ZOA one does."""
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = zoa_low.depth_limit_m / zoa_nominal.depth_limit_m
    ratio = np.clip(np.nan_to_num(ratio, nan=1.0, posinf=1.0), 0.0, 1.0)
    ratio = np.interp(sd.speed_rpm, zoa_nominal.speed_rpm, ratio)
    return Boundary(sd.speed_rpm, sd.depth_limit_m * ratio, sd.chatter_frequency_hz, sd.lobe, sd.cutting,
                    "sd, parameter band low edge")


def choose(zoa: Boundary, sd=None) -> ChosenBoundary:
    """Combine a ZOA boundary with an SD boundary on the same speed grid (or None: the ZOA answers).

    Where the SD limit is fragile, the smaller of the two is used, so no recommendation rests on it.
    """
    if sd is None:
        n = zoa.speed_rpm.size
        return ChosenBoundary(zoa, "zoa", np.full(n, "", dtype="<U4"), np.zeros(n, dtype=bool), zoa)
    if sd.speed_rpm.shape != zoa.speed_rpm.shape or not np.allclose(sd.speed_rpm, zoa.speed_rpm):
        raise ValueError("sd: must be on the ZOA boundary's speed grid")
    depth = np.where(sd.fragile, np.minimum(sd.depth_limit_m, zoa.depth_limit_m), sd.depth_limit_m)
    freq = np.where(depth < sd.depth_limit_m, zoa.chatter_frequency_hz, sd.chatter_frequency_hz)
    b = Boundary(zoa.speed_rpm, depth, freq, np.full(depth.shape, -1), zoa.cutting, "sd")
    kinds = np.where(np.asarray(sd.kind) == "none", "", np.asarray(sd.kind))
    return ChosenBoundary(b, "sd", kinds, np.asarray(sd.fragile), zoa, sd)
