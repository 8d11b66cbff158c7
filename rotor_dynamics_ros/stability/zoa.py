"""Milling chatter stability from a tool-point FRF: the Budak–Altintas zero-order solution (ZOA).

Method: Budak & Altintas (1998), ASME J. Dyn. Syst. Meas. Control 120:22–36, as used in §3.2 of
Özşahin, Özgüven & Budak (2014). Notation as in docs/stability.md: immersion angles φst, φex, the
averaged directional coefficients αxx, αxy, αyx, αyy, the oriented FRF Φ0 = [α][Φ].

Frames. The FRF ``H`` comes in the model (machine) frame: right-handed, z along the tool toward its tip,
spin Ω > 0 about +z. ``feed_angle_deg`` is the angle of the feed direction from the machine x axis,
about +z. The feed frame is (x_f = feed, y_f = z × x_f, z). Altintas draws the same cut with the cutter
turning clockwise in an (x, y) plot, i.e. about −z of his right-handed frame, so his normal axis is
y_A = −y_f. His directional coefficients are therefore mapped to the feed frame by S α S with
S = diag(1, −1) (the off-diagonal coefficients change sign). The semi-discretization module, written
from the cutting geometry in the feed frame, checks this independently.

Everything is vectorized over frequency; speeds are in rev/min, frequencies in Hz, depths in m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..io import figures
from ..numerics.checks import MIN_FREQUENCY_POINTS, validate_frf  # noqa: F401 (part of this module's API)

MILLING_MODES = ("down", "up")


@dataclass(frozen=True)
class CuttingConditions:
    """Cutting conditions for the ZOA.

    teeth: number of teeth N (≥ 1); diameter: cutter diameter D (m); radial_depth: ae (m), 0 < ae ≤ D;
    milling: "down" or "up"; kt, kr: tangential and radial cutting-force coefficients (Pa, i.e. N/m²);
    feed_angle_deg: feed direction measured from the FRF's x axis about +z (deg).
    """

    teeth: int
    diameter: float
    radial_depth: float
    milling: str
    kt: float
    kr: float
    feed_angle_deg: float = 0.0

    def __post_init__(self):
        teeth = self.teeth
        if isinstance(teeth, bool) or not float(teeth).is_integer() or teeth < 1:
            raise ValueError(f"teeth: must be an integer ≥ 1, got {teeth!r}")
        object.__setattr__(self, "teeth", int(teeth))
        for name in ("diameter", "radial_depth", "kt", "kr", "feed_angle_deg"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"{name}: must be a number, got {getattr(self, name)!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value!r}")
            object.__setattr__(self, name, value)
        if self.diameter <= 0:
            raise ValueError(f"diameter: must be > 0 m, got {self.diameter!r}")
        if self.radial_depth <= 0:
            raise ValueError(f"radial_depth: must be > 0 m, got {self.radial_depth!r}")
        if self.radial_depth > self.diameter * (1 + 1e-12):
            raise ValueError(
                f"radial_depth: {self.radial_depth!r} m exceeds the cutter diameter {self.diameter!r} m"
            )
        if self.kt <= 0:
            raise ValueError(f"kt: must be > 0 Pa, got {self.kt!r}")
        if self.kr < 0:
            raise ValueError(f"kr: must be ≥ 0 Pa, got {self.kr!r}")
        if self.milling not in MILLING_MODES:
            raise ValueError(f"milling: must be 'down' or 'up', got {self.milling!r}")

    @property
    def radial_immersion(self) -> float:
        """aD = ae / D, clipped to ≤ 1."""
        return min(self.radial_depth / self.diameter, 1.0)

    @property
    def immersion_angles(self) -> tuple[float, float]:
        """(φst, φex) in rad, Altintas' convention (φ from +y_A toward +x_A)."""
        a_d = self.radial_immersion
        if self.milling == "down":
            return float(np.arccos(np.clip(2 * a_d - 1, -1, 1))), math.pi
        return 0.0, float(np.arccos(np.clip(1 - 2 * a_d, -1, 1)))


def directional_matrix(cutting: CuttingConditions) -> np.ndarray:
    """Average directional coefficient matrix [α] in the feed frame (x_f, y_f), shape (2, 2).

    Altintas' αxx … αyy (the ½[…] brackets from φst to φex, Kr as the ratio Kr/Kt), then
    mapped to the feed frame by S α S (module docstring).
    """
    kr = cutting.kr / cutting.kt
    phi_st, phi_ex = cutting.immersion_angles

    def bracket(f):
        return 0.5 * (f(phi_ex) - f(phi_st))

    axx = bracket(lambda p: np.cos(2 * p) - 2 * kr * p + kr * np.sin(2 * p))
    axy = bracket(lambda p: -np.sin(2 * p) - 2 * p + kr * np.cos(2 * p))
    ayx = bracket(lambda p: -np.sin(2 * p) + 2 * p + kr * np.cos(2 * p))
    ayy = bracket(lambda p: -np.cos(2 * p) - 2 * kr * p - kr * np.sin(2 * p))
    return np.array([[axx, -axy], [-ayx, ayy]], dtype=float)


def rotation_to_feed_frame(feed_angle_deg: float) -> np.ndarray:
    """R (2, 2) whose columns are the feed-frame axes in machine coordinates; H_f = Rᵀ H R."""
    t = math.radians(feed_angle_deg)
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s], [s, c]])


@dataclass(frozen=True)
class Lobes:
    """ZOA lobes. m = positive-frequency points of the FRF, 2 eigenvalue branches, K lobes.

    frequency_hz (m,): chatter frequency fc of each point; eigenvalue (2, m) complex Λ;
    depth_limit_m (2, m): a_lim, NaN where not physical (a_lim ≤ 0); phase_rad (2, m): ε;
    lobe_index (K,): k = 0, 1, …; speed_rpm (K, 2, m): n = 60 / (N T), T = (ε + 2kπ)/ωc.
    """

    frequency_hz: np.ndarray
    eigenvalue: np.ndarray
    depth_limit_m: np.ndarray
    phase_rad: np.ndarray
    lobe_index: np.ndarray
    speed_rpm: np.ndarray
    cutting: CuttingConditions
    oriented_frf: np.ndarray = field(repr=False)  # Φ0 = [α][Φ], (m, 2, 2), feed frame
    speed_min_rpm: float = 0.0  # lobes were sized for speeds ≥ this; lower lobe points are dropped

    def plot(self, ax=None, *, speed_range=None, depth_top=None, **style):
        """Draw every lobe (depth in mm against speed in rpm) on ``ax`` (new figure if None)."""
        return figures.draw_lobes(self, ax, speed_range=speed_range, depth_top=depth_top, **style)

    @cached_property
    def segments(self) -> tuple[np.ndarray, ...]:
        """Valid lobe segments between consecutive frequencies, computed once per Lobes:
        (flat index, n0, n1, a0, a1), flat index over (K, 2, m − 1). Segments wholly below
        speed_min_rpm are dropped (they cannot reach the grids this Lobes serves)."""
        n0 = self.speed_rpm[:, :, :-1]
        n1 = self.speed_rpm[:, :, 1:]
        d = self.depth_limit_m
        keep = np.broadcast_to((np.isfinite(d[:, :-1]) & np.isfinite(d[:, 1:]))[None], n0.shape)
        if self.speed_min_rpm > 0:
            keep = keep & (np.maximum(n0, n1) >= self.speed_min_rpm)
        seg = np.flatnonzero(keep)
        m = d.shape[1] - 1
        i_freq = seg % m
        branch = (seg // m) % 2
        return (seg, n0.ravel()[seg], n1.ravel()[seg], d[branch, i_freq], d[branch, i_freq + 1])

    def points(self) -> dict[str, np.ndarray]:
        """The physical lobe points flattened: speed_rpm, depth_limit_m, chatter_frequency_hz, lobe."""
        k_count = self.lobe_index.size
        valid = np.broadcast_to(np.isfinite(self.depth_limit_m), self.speed_rpm.shape)
        depth = np.broadcast_to(self.depth_limit_m, self.speed_rpm.shape)
        freq = np.broadcast_to(self.frequency_hz, self.speed_rpm.shape)
        lobe = np.broadcast_to(self.lobe_index.reshape(k_count, 1, 1), self.speed_rpm.shape)
        return {
            "speed_rpm": self.speed_rpm[valid],
            "depth_limit_m": depth[valid],
            "chatter_frequency_hz": freq[valid],
            "lobe": lobe[valid],
        }


def _match_branches(lam: np.ndarray) -> np.ndarray:
    """Reorder the two roots (2, m) so each row varies continuously with frequency.

    np.sqrt's branch cut can swap the roots between neighbouring frequencies; a swapped pair would join
    two different lobes by a spurious segment.
    """
    a, b = lam
    fin = np.isfinite(a) & np.isfinite(b)
    a0, a1, b0, b1 = a[:-1], a[1:], b[:-1], b[1:]
    with np.errstate(invalid="ignore"):
        keep = np.abs(a1 - a0) + np.abs(b1 - b0)
        swap = np.abs(b1 - a0) + np.abs(a1 - b0)
    flip = (swap < keep) & fin[:-1] & fin[1:]
    parity = np.concatenate([[False], np.cumsum(flip) % 2 == 1])
    out = lam.copy()
    out[0, parity], out[1, parity] = lam[1, parity], lam[0, parity]
    return out


def lobes_from_oriented_frf(frequency_hz, Phi0, cutting: CuttingConditions, n_lobes: int) -> Lobes:
    """Solve det[I + Λ Φ0(iωc)] = 0 at every frequency and map Λ to lobes.

    Phi0 (m, 2, 2): oriented FRF [α][Φ] (m/N), frequency_hz (m,) > 0. Works for any time-invariant
    directional matrix (turning uses α = diag(−4π, 0) with N = 1, kt = Kf).
    """
    f = np.asarray(frequency_hz, dtype=float)
    p = np.asarray(Phi0, dtype=complex)
    n_teeth = cutting.teeth
    a1 = p[:, 0, 0] + p[:, 1, 1]  # trace
    a0 = p[:, 0, 0] * p[:, 1, 1] - p[:, 0, 1] * p[:, 1, 0]  # det[α]·det[Φ]
    q = np.sqrt(a1 * a1 - 4 * a0)
    q = np.where((np.conj(a1) * q).real < 0, -q, q)  # |a1 + q| ≥ |a1 − q|: no cancellation below
    with np.errstate(divide="ignore", invalid="ignore"):
        # Λ = −(a1 ± q)/(2 a0) in the cancellation-free pair −2/(a1 + q), −(a1 + q)/(2 a0); the second
        # is infinite (dropped) when det Φ0 = 0, e.g. an FRF along one direction only.
        lam = np.stack([-2.0 / (a1 + q), -(a1 + q) / (2.0 * a0)])
    lam[~np.isfinite(lam)] = np.nan
    lam = _match_branches(lam)
    lr, li = lam.real, lam.imag
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = -2 * np.pi * (lr * lr + li * li) / (lr * n_teeth * cutting.kt)
        psi = np.arctan(li / lr)
    physical = np.isfinite(depth) & (depth > 0)
    depth = np.where(physical, depth, np.nan)
    eps = np.where(physical, np.pi - 2 * psi, np.nan)
    k = np.arange(int(n_lobes))
    omega = 2 * np.pi * f
    period = (eps[None, :, :] + 2 * np.pi * k[:, None, None]) / omega  # tooth period T (s)
    with np.errstate(divide="ignore"):
        speed = 60.0 / (n_teeth * period)
    return Lobes(f, lam, depth, eps, k, speed, cutting, p)


def zoa_lobes(frequency_hz, H, cutting: CuttingConditions, n_lobes: int | None = None,
              H_workpiece=None, speed_min_rpm: float = 1000.0) -> Lobes:
    """ZOA lobes from a 2×2 tool-point FRF in the machine frame.

    frequency_hz (n,) Hz; H (n, 2, 2) complex m/N, H[:, i, j] = displacement i per force j.
    H_workpiece (n, 2, 2) or None: workpiece receptance in the same frame, own displacement per own force;
    the relative tool–workpiece receptance is H + H_workpiece (the cutting forces on tool and workpiece
    are equal and opposite). n_lobes: default enough for speeds down to speed_min_rpm.
    Points at f ≤ 0 are skipped (no chatter at zero frequency).
    """
    if not isinstance(cutting, CuttingConditions):
        raise ValueError(f"cutting: must be CuttingConditions, got {type(cutting).__name__}")
    f, h = validate_frf(frequency_hz, H)
    if H_workpiece is not None:
        _, hw = validate_frf(f, H_workpiece, name="H_workpiece")
        h = h + hw
    keep = f > 0
    f, h = f[keep], h[keep]
    if f.size < 2:
        raise ValueError("frequency_hz: needs at least 2 frequencies above 0 Hz")
    r = rotation_to_feed_frame(cutting.feed_angle_deg)
    h_feed = r.T @ h @ r
    phi0 = directional_matrix(cutting) @ h_feed
    auto = n_lobes is None
    if auto:
        if not (speed_min_rpm > 0 and math.isfinite(speed_min_rpm)):
            raise ValueError(f"speed_min_rpm: must be > 0, got {speed_min_rpm!r}")
        n_lobes = int(math.ceil(60.0 * f[-1] / (cutting.teeth * speed_min_rpm))) + 1
    if int(n_lobes) < 1:
        raise ValueError(f"n_lobes: must be ≥ 1, got {n_lobes!r}")
    lobes = lobes_from_oriented_frf(f, phi0, cutting, int(n_lobes))
    if auto:
        object.__setattr__(lobes, "speed_min_rpm", float(speed_min_rpm))
    return lobes


@dataclass(frozen=True)
class Boundary:
    """Stability boundary on a speed grid (p,): the minimum depth limit over all lobes at each speed.

    speed_rpm (p,); depth_limit_m (p,) (inf where no lobe reaches the speed inside the FRF band);
    chatter_frequency_hz (p,) and lobe (p,) int of the limiting lobe (NaN / −1 where none).
    """

    speed_rpm: np.ndarray
    depth_limit_m: np.ndarray
    chatter_frequency_hz: np.ndarray
    lobe: np.ndarray
    cutting: CuttingConditions | None = None
    label: str = ""

    def plot(self, ax=None, **style):
        """Draw the boundary (depth in mm against speed in rpm) on ``ax`` (new figure if None)."""
        return figures.draw_boundary(self, ax, label=self.label or "boundary", **style)

    def to_csv(self, path) -> None:
        """CSV with the header BOUNDARY_CSV_HEADER, one row per speed (rpm, m, Hz, lobe index)."""
        write_boundary_csv(path, self)


BOUNDARY_CSV_HEADER = "speed_rpm,depth_limit_m,chatter_frequency_hz,lobe"


def write_boundary_csv(path, boundary) -> None:
    """Write any boundary-like object (speed_rpm, depth_limit_m, chatter_frequency_hz, lobe) as CSV."""
    cols = np.column_stack([boundary.speed_rpm, boundary.depth_limit_m, boundary.chatter_frequency_hz,
                            boundary.lobe])
    with open(path, "w") as fh:
        fh.write(BOUNDARY_CSV_HEADER + "\n")
        for s, d, f, k in cols:
            fh.write(f"{s:.6f},{d:.9g},{f:.6f},{int(k)}\n")


def check_speed_grid(speed_rpm, name: str = "speed_rpm") -> np.ndarray:
    s = np.atleast_1d(np.asarray(speed_rpm, dtype=float))
    if s.ndim != 1 or s.size == 0:
        raise ValueError(f"{name}: must be a non-empty 1-D array of speeds")
    if not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"{name}: speeds must be finite and > 0 rpm")
    return s


def stability_boundary(lobes: Lobes, speed_rpm, label: str = "") -> Boundary:
    """Minimum over all lobes and both eigenvalue branches of the depth limit at each speed.

    Each lobe is a polyline in (speed, depth) through consecutive frequency points; the boundary value
    at a grid speed is the lowest crossing of any lobe segment, linearly interpolated. speed_rpm (p,)
    any order. Cost ~ the number of (segment, grid speed) crossings, not K·m·p.
    """
    s = check_speed_grid(speed_rpm)
    if s.min() < lobes.speed_min_rpm * (1 - 1e-9):
        raise ValueError(
            f"speed_rpm: {s.min():g} rpm is below the {lobes.speed_min_rpm:g} rpm these lobes were computed "
            "for; pass speed_min_rpm to zoa_lobes"
        )
    order = np.argsort(s, kind="stable")
    ss = s[order]
    seg, n0, n1, a0, a1 = lobes.segments
    lo = np.searchsorted(ss, np.minimum(n0, n1), side="left")
    hi = np.searchsorted(ss, np.maximum(n0, n1), side="right")
    count = hi - lo
    hit = count > 0
    seg, n0, n1, a0, a1, lo, count = seg[hit], n0[hit], n1[hit], a0[hit], a1[hit], lo[hit], count[hit]
    total = int(count.sum())
    p = ss.size
    depth = np.full(p, np.inf)
    freq = np.full(p, np.nan)
    lobe = np.full(p, -1, dtype=int)
    if total:
        which = np.repeat(np.arange(seg.size), count)
        starts = np.cumsum(count) - count
        grid = lo[which] + (np.arange(total) - starts[which])
        dn = (n1 - n0)[which]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dn != 0, (ss[grid] - n0[which]) / dn, 0.0)
        a = a0[which] + t * (a1 - a0)[which]
        m = lobes.frequency_hz.size - 1
        i_freq = seg[which] % m
        f0 = lobes.frequency_hz[i_freq]
        fc = f0 + t * (lobes.frequency_hz[i_freq + 1] - f0)
        k = seg[which] // (2 * m)
        best = np.lexsort((a, grid))
        g_sorted = grid[best]
        first = np.ones(g_sorted.size, dtype=bool)
        first[1:] = g_sorted[1:] != g_sorted[:-1]
        pick = best[first]
        depth[grid[pick]] = a[pick]
        freq[grid[pick]] = fc[pick]
        lobe[grid[pick]] = lobes.lobe_index[k[pick]]
    inverse = np.empty_like(order)
    inverse[order] = np.arange(p)
    return Boundary(s, depth[inverse], freq[inverse], lobe[inverse], lobes.cutting, label)


def boundary_from_frf(frequency_hz, H, cutting: CuttingConditions, speed_rpm, H_workpiece=None,
                      label: str = "") -> Boundary:
    """zoa_lobes with enough lobes for the grid's lowest speed, then stability_boundary."""
    s = check_speed_grid(speed_rpm)
    lobes = zoa_lobes(frequency_hz, H, cutting, H_workpiece=H_workpiece, speed_min_rpm=float(s.min()))
    return stability_boundary(lobes, s, label=label)


def turning_lobes(frequency_hz, G, kf: float, n_lobes: int = 20) -> Lobes:
    """Orthogonal turning (one edge, continuous cut) on a single direction: 1 + a Kf (1 − e^{−iωτ}) G = 0.

    G (n,) complex receptance along the chip-thickness direction (m/N); kf cutting coefficient (Pa).
    Expressed as the ZOA with N = 1 and α = diag(−4π, 0); speed_rpm is then 60/τ (rev/min of the work).
    """
    g = np.asarray(G, dtype=complex)
    h = np.zeros((g.size, 2, 2), dtype=complex)
    h[:, 0, 0] = g
    f, h = validate_frf(frequency_hz, h, name="G")
    cutting = CuttingConditions(teeth=1, diameter=1.0, radial_depth=1.0, milling="down", kt=kf, kr=0.0)
    keep = f > 0
    phi0 = np.array([[-4 * np.pi, 0.0], [0.0, 0.0]]) @ h[keep]
    return lobes_from_oriented_frf(f[keep], phi0, cutting, n_lobes)
