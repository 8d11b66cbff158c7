"""Natural frequencies, whirl directions and Campbell diagrams from the FE model (nelson.py).

The damped gyroscopic eigenproblem  (λ²M + λ(C_b + ΩG) + K_b + K_s) φ = 0  is solved in first-order
(state-space) form. Hysteretic shaft damping has no time-domain form, so it is left out here: the
frequencies are those of the undamped shaft on its (viscously damped) bearings; the FRF peaks of the
direct solve sit within a fraction of a percent of them for γ = 0.06.

Whirl direction from the mode shape's orbit: at each node the translation (ux, uy) = Re((Ux, Uy) e^{iωt})
splits into a forward circle of amplitude |Ux + iUy|/2 (turning with the spin, x toward y for Ω > 0
about +z) and a backward one |Ux − iUy|/2. The whirl ratio r = (F − B)/(F + B), with F and B the sums
of the squared amplitudes over the nodes, is +1 for a circular forward orbit, −1 for backward and 0 for a
straight line (planar, e.g. at rest with kx ≠ ky).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..io import figures
from .nelson import DEFAULT_MAX_ELEMENT_LENGTH, FemSystem, model_fem_system

__all__ = ["Mode", "Campbell", "natural_modes", "model_modes", "campbell", "whirl_ratio",
           "PLANAR_LIMIT"]

PLANAR_LIMIT = 0.05  # |r| below this is labelled planar: the orbit is a line within ~3° of ellipse width


@dataclass(frozen=True)
class Mode:
    """One natural mode: frequency_hz (damped natural frequency, Hz), damping_ratio (–),
    whirl ('forward' | 'backward' | 'planar'), whirl_ratio r in [−1, 1]."""

    frequency_hz: float
    damping_ratio: float
    whirl: str
    whirl_ratio: float


@dataclass(frozen=True)
class Campbell:
    """Campbell diagram: speed_rpm (s,), frequency_hz (s, m) and whirl_ratio (s, m), NaN-padded where a
    speed has fewer than m modes below fmax; whirl labels (s, m) as strings ('' for padding)."""

    speed_rpm: np.ndarray
    frequency_hz: np.ndarray
    whirl_ratio: np.ndarray
    whirl: np.ndarray

    def plot(self, ax=None, title: str = ""):
        """Natural frequency (Hz) against speed (rpm), marked by whirl direction."""
        return figures.draw_campbell(self, ax, title=title)

    def to_csv(self, path) -> None:
        """One row per (speed, mode): speed_rpm, mode (1-based), frequency_hz, whirl, whirl_ratio."""
        with open(path, "w") as fh:
            fh.write("speed_rpm,mode,frequency_hz,whirl,whirl_ratio\n")
            for i, s in enumerate(self.speed_rpm):
                for j, f in enumerate(self.frequency_hz[i]):
                    if np.isfinite(f):
                        fh.write(f"{s:.6g},{j + 1},{f:.6f},{self.whirl[i, j]},{self.whirl_ratio[i, j]:.6f}\n")


def whirl_ratio(shape: np.ndarray) -> float:
    """Whirl ratio (F − B)/(F + B) of a mode shape (N,) in node order (ux, θy, uy, θx, ...), for a
    mode of positive frequency (e^{+iωt}, ω > 0)."""
    ux, uy = shape[0::4], shape[2::4]
    fwd = np.sum(np.abs(ux + 1j * uy) ** 2)
    bwd = np.sum(np.abs(ux - 1j * uy) ** 2)
    total = fwd + bwd
    return float((fwd - bwd) / total) if total > 0 else 0.0


def _label(r: float) -> str:
    if r > PLANAR_LIMIT:
        return "forward"
    if r < -PLANAR_LIMIT:
        return "backward"
    return "planar"


def natural_modes(system: FemSystem, fmax_hz: float = 4500.0, fmin_hz: float = 1e-3) -> list:
    """Modes of ``system`` (at its speed) with fmin_hz < frequency <= fmax_hz, sorted by frequency.

    Rigid-body modes of a free rotor (frequency ~0) fall below fmin_hz and are left out.
    """
    if not fmax_hz > 0:
        raise ValueError(f"fmax_hz: must be > 0, got {fmax_hz!r}")
    n = system.n_dof
    spin = 2 * math.pi * system.speed_rpm / 60
    K = system.K + system.K_b
    C = system.C_b + spin * system.G
    # x' = A x with x = (q, q̇); M is symmetric positive definite, so factor it once.
    cho = scipy.linalg.cho_factor(system.M)
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -scipy.linalg.cho_solve(cho, K)
    A[n:, n:] = -scipy.linalg.cho_solve(cho, C)
    lam, vec = scipy.linalg.eig(A, overwrite_a=True, check_finite=False)
    wd = lam.imag
    keep = (wd > 2 * math.pi * fmin_hz) & (wd <= 2 * math.pi * fmax_hz)
    # Without spin and with symmetric supports the system is not gyroscopic: its modes are standing
    # (real shapes) and whirl is undefined; a degenerate pair (round shaft, kx = ky) would otherwise
    # come out as an arbitrary complex mix of the two planes.
    standing = spin == 0 and np.allclose(K, K.T) and np.allclose(C, C.T)
    modes = []
    for k in np.flatnonzero(keep):
        zeta = float(-lam[k].real / abs(lam[k]))
        r = 0.0 if standing else whirl_ratio(vec[:n, k])
        modes.append(Mode(float(wd[k] / (2 * math.pi)), zeta, _label(r), r))
    modes.sort(key=lambda m: m.frequency_hz)
    return modes


def model_modes(model, tool, speed_rpm: float, fmax_hz: float = 4500.0,
                max_element_length: float = 2 * DEFAULT_MAX_ELEMENT_LENGTH) -> list:
    """Modes of the whole assembly (model + tool) at speed_rpm up to fmax_hz. The default mesh
    (10 mm) is converged to ~0.01 % below 4.5 kHz on the default model (test_fem.py)."""
    return natural_modes(model_fem_system(model, tool, speed_rpm, max_element_length), fmax_hz)


def campbell(model, tool, speed_rpm, fmax_hz: float = 4500.0,
             max_element_length: float = 2 * DEFAULT_MAX_ELEMENT_LENGTH) -> Campbell:
    """Campbell diagram over speed_rpm (s,) rev/min; see Campbell."""
    speeds = np.atleast_1d(np.asarray(speed_rpm, float))
    if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)):
        raise ValueError("speed_rpm: must be a non-empty 1-D array of finite speeds")
    per_speed = [model_modes(model, tool, s, fmax_hz, max_element_length) for s in speeds]
    m = max((len(p) for p in per_speed), default=0)
    freq = np.full((speeds.size, m), np.nan)
    ratio = np.full((speeds.size, m), np.nan)
    whirl = np.full((speeds.size, m), "", dtype=object)
    for i, modes in enumerate(per_speed):
        for j, mode in enumerate(modes):
            freq[i, j], ratio[i, j], whirl[i, j] = mode.frequency_hz, mode.whirl_ratio, mode.whirl
    return Campbell(speeds, freq, ratio, whirl)
