"""The delay-equation (SD) answers of a Pipeline, ROS-free: whether the stability method wants them, a
tool's SD boundary over the speed range (from the modal fits of its FRFs at the SD node speeds), and
the SD limits over the speed window around one speed from the FRF at that speed alone (a first answer,
or a speed outside the range). One `SdStage` per Pipeline owns the cache of computed boundaries.

Why both exist: on an interrupted cut the zero-order (ZOA) depth is up to 5× too deep (the flip lobes),
so where `auto` or `sd` asks for SD, no ZOA depth is ever the answer. The window answer takes one FRF,
one modal fit (fit_modes) and the SD at the boundary's grid speeds within n·(1 ± speed_band): a few
tens of milliseconds; the boundary takes the fits at settings.sd_frf_speeds_rpm and the SD at every
grid speed (stability/sd_continuation.py): seconds.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ..stability import ChosenBoundary, boundary_from_frf, choose, fit_modes, refine_for_lobes, resolve, sd_boundary
from ..stability.semidiscretization import SdBoundary
from ..stability.zoa import Boundary

__all__ = ["SdStage", "SD_MIN_SPEED_RPM", "WINDOW_MAX_SPEEDS"]

SD_MIN_SPEED_RPM = 500.0  # below this no SD answer is given (the steps grow as 1/speed; docs/stability.md)
WINDOW_MAX_SPEEDS = 17  # grid speeds of a window answer at most (plus the speed itself)
WINDOW_SCAN_EVERY = 4  # a window's speeds (2 % apart at most) share the lens search of every 4th


class SdStage:
    """The SD boundaries of one Pipeline's tools (an LRU of `cache_size`), and the window answers.

    settings: the pipeline's Settings; frf_at(tool, speed) -> ToolTipFrf on the published grid (the
    pipeline's cached FRF); poll: a callable polled between steps of a boundary (it raises to stop it)."""

    def __init__(self, settings, frf_at, cache_size: int = 32):
        if settings.stability_method != "zoa":
            # loaded now, not with the first answer it would delay (0.2 s; it needs no scipy.signal or
            # scipy.optimize: test_layering)
            from ..stability import modal_fit  # noqa: F401
        self.settings = settings
        self._frf_at = frf_at
        self._boundaries: OrderedDict = OrderedDict()
        self._cache_size = int(cache_size)
        self.computations = 0
        self._fits: OrderedDict = OrderedDict()  # (tool, speed) -> ModalModel, the nodes of the last tools

    def wanted(self, cutting) -> bool:
        """True if settings.stability_method (auto's rule: stability/method.py) answers `cutting` by SD."""
        return resolve(self.settings.stability_method, cutting) == "sd"

    def cached(self, tool, cutting) -> ChosenBoundary | None:
        return self._boundaries.get((tool, cutting))

    def depth_max(self, tool) -> float:
        """The deepest depth searched (m): twice the flute length (default 50 mm), as the ZOA's range."""
        return 2.0 * (tool.flute_length or 0.05)

    def install(self, tool, cutting, chosen: ChosenBoundary) -> None:
        """Take a boundary computed before (the store)."""
        self._boundaries[(tool, cutting)] = chosen
        while len(self._boundaries) > self._cache_size:
            self._boundaries.popitem(last=False)

    def fit(self, tool, speed: float, frf=None):
        """The ModalModel of the tool-tip FRF of `tool` at `speed` (published grid), kept for the SD
        node speeds of the recent tools."""
        key = (tool, float(speed))
        hit = self._fits.get(key)
        if hit is None:
            frf = self._frf_at(tool, speed) if frf is None else frf
            hit = self._fits[key] = fit_modes(frf.frequency_hz, frf.H)
            while len(self._fits) > 2 * self.settings.sd_frf_speeds_rpm.size:
                self._fits.popitem(last=False)
        return hit

    def boundary(self, tool, cutting, poll=None) -> ChosenBoundary:
        """The answering boundary of `tool` on settings.boundary_speed_rpm: SD, each speed from the fit of
        its nearest SD node, and beside it the zero-order (ZOA) boundary of the same fits (their FRFs
        on the published grid refined for the lobes, as the pipeline's ZOA boundary, but from the
        modal model, which costs nothing per frequency), which answers where the SD limit is fragile
        (stability.choose). poll: polled before each fit and during the SD (it raises to stop)."""
        key = (tool, cutting)
        hit = self._boundaries.get(key)
        if hit is not None:
            self._boundaries.move_to_end(key)
            return hit
        s = self.settings
        grid = s.boundary_speed_rpm
        nodes = s.sd_frf_speeds_rpm
        near = np.argmin(np.abs(grid[:, None] - nodes[None, :]), axis=1)
        depth = np.full(grid.size, np.inf)
        freq, mu = np.full(grid.size, np.nan), np.full(grid.size, np.nan + 0j)
        kind, fragile = np.full(grid.size, "none", dtype="<U4"), np.zeros(grid.size, dtype=bool)
        steps = np.zeros(grid.size, dtype=int)
        zoa_depth, zoa_freq, zoa_lobe = np.full(grid.size, np.inf), np.full(grid.size, np.nan), np.full(grid.size, -1)
        for j in np.unique(near):
            if poll is not None:
                poll()
            rows = np.flatnonzero(near == j)
            fit = self.fit(tool, float(nodes[j]))
            if poll is not None:
                poll()
            b = sd_boundary(fit, cutting, grid[rows], depth_max=self.depth_max(tool), poll=poll)
            depth[rows], freq[rows], mu[rows], kind[rows], fragile[rows] = (
                b.depth_limit_m, b.chatter_frequency_hz, b.multiplier, b.kind, b.fragile)
            steps[rows] = b.step_counts
            if poll is not None:
                poll()
            f, H, _ = refine_for_lobes(fit.frf, s.frequency_hz, cutting, tol=float(s.lobe_tol) or 1.0)
            z = boundary_from_frf(f, H, cutting, grid[rows])
            zoa_depth[rows], zoa_freq[rows], zoa_lobe[rows] = z.depth_limit_m, z.chatter_frequency_hz, z.lobe
        zoa = Boundary(grid, zoa_depth, zoa_freq, zoa_lobe, cutting, "zoa, of the SD fits")
        chosen = choose(zoa, SdBoundary(grid, depth, freq, mu, kind, fragile, int(steps.max()), steps))
        self.computations += 1
        self.install(tool, cutting, chosen)
        return chosen

    def window(self, tool, cutting, speed: float, frf=None):
        """(Boundary over the speed window, SdBoundary there) from the FRF at `speed` alone: the SD
        limits at the boundary's grid speeds within speed·(1 ± speed_band) and at the speed itself
        (at most WINDOW_MAX_SPEEDS of them, evenly; the lens search at the speed, the ends and every
        WINDOW_SCAN_EVERY-th; one step count for all, the largest of theirs). ValueError (the fit or the SD) names the cause;
        below SD_MIN_SPEED_RPM a ValueError says so."""
        if speed < SD_MIN_SPEED_RPM:
            raise ValueError(f"spindle_speed: {speed:g} rev/min is below {SD_MIN_SPEED_RPM:g}, where no SD "
                             "stable depth is computed")
        s = self.settings
        grid = s.boundary_speed_rpm
        lo, hi = speed * (1 - s.speed_band), speed * (1 + s.speed_band)
        inside = grid[(grid >= lo) & (grid <= hi)]
        if inside.size > WINDOW_MAX_SPEEDS:
            inside = inside[np.linspace(0, inside.size - 1, WINDOW_MAX_SPEEDS).round().astype(int)]
        speeds = np.unique(np.concatenate([inside, [lo, speed, hi]]))
        speeds = speeds[speeds >= SD_MIN_SPEED_RPM]
        frf = self._frf_at(tool, speed) if frf is None else frf
        model = fit_modes(frf.frequency_hz, frf.H)
        # the lens search at the speed, the window's ends and every WINDOW_SCAN_EVERY-th point between
        scan = (np.arange(speeds.size) % WINDOW_SCAN_EVERY == 0) | (speeds == speed)
        scan[-1] = True
        sd = sd_boundary(model, cutting, speeds, depth_max=self.depth_max(tool), lens_search=scan,
                         one_step_count=True)
        b = Boundary(sd.speed_rpm, sd.depth_limit_m, sd.chatter_frequency_hz, np.full(speeds.size, -1), cutting, "sd")
        return b, sd
