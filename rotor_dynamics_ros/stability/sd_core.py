"""Numerical core of the multi-mode semi-discretization (semidiscretization.py): cutting geometry, the
modal structure in the feed frame, the depth-free per-speed step data and the monodromy matrix.

Geometry conventions of the 1-2 DOF semidiscretization.py it comes from: feed frame x_f = feed,
y_f = z × x_f, spin about +z, tooth angle θ from +x_f; ê_r = (cos θ, sin θ) outward radial,
ê_t = (−sin θ, cos θ) the cutting velocity; dynamic chip thickness ê_r·(q(t) − q(t − τ)); the
workpiece pushes the tool against the cutting velocity and inward:
    A(θ) = −Σ_j g_j (ê_t,j + (Kr/Kt) ê_r,j) ê_r,jᵀ.
Up-milling enters the cut at zero chip thickness (θ = −π/2), down-milling leaves it there (θ = +π/2).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


# ---------------- geometry ----------------
def engagement(cutting) -> tuple[float, float]:
    """(θ_entry, θ_exit) in rad, feed frame, from the chip-thickness profile h ∝ cos θ."""
    a_d = min(cutting.radial_depth / cutting.diameter, 1.0)
    if cutting.milling == "up":
        return -math.pi / 2, math.asin(2 * a_d - 1)
    return math.asin(1 - 2 * a_d), math.pi / 2


def force_matrix(theta_tooth0, cutting) -> np.ndarray:
    """A at tooth-0 angles θ (s,) rad → (s, 2, 2); F = a Kt A Δq. (Pointwise; for tests.)"""
    theta0 = np.atleast_1d(np.asarray(theta_tooth0, dtype=float))
    enter, leave = engagement(cutting)
    ratio = cutting.kr / cutting.kt
    out = np.zeros((theta0.size, 2, 2))
    for j in range(cutting.teeth):
        th = theta0 + 2 * math.pi * j / cutting.teeth
        g = np.mod(th - enter, 2 * math.pi) <= (leave - enter)
        c, s = np.cos(th), np.sin(th)
        er = np.stack([c, s], axis=-1)
        et = np.stack([-s, c], axis=-1)
        out -= g[:, None, None] * (et + ratio * er)[:, :, None] * er[:, None, :]
    return out


def _antiderivative(phi, kr: float) -> np.ndarray:
    """∫ (ê_t + kr ê_r) ê_rᵀ dφ at φ (…,) → (…, 2, 2). With ∫c² = φ/2 + sin2φ/4, ∫s² = φ/2 − sin2φ/4,
    ∫sc = (1 − cos2φ)/4: ê_t ê_rᵀ = [[−sc, −s²], [c², sc]], ê_r ê_rᵀ = [[c², sc], [sc, s²]]."""
    icc = phi / 2 + np.sin(2 * phi) / 4
    iss = phi / 2 - np.sin(2 * phi) / 4
    isc = (1 - np.cos(2 * phi)) / 4
    return np.stack([np.stack([-isc + kr * icc, -iss + kr * isc], -1),
                     np.stack([icc + kr * isc, isc + kr * iss], -1)], -2)


def step_averages(theta_start: float, dtheta: float, m: int, cutting) -> np.ndarray:
    """Exact averages of A over m tooth-0 angle steps [θ_s + i Δθ, θ_s + (i+1) Δθ] → (m, 2, 2).
    Each tooth's engaged part of a step is clipped exactly (entry, exit, overlapping teeth)."""
    enter, leave = engagement(cutting)
    width = leave - enter
    kr = cutting.kr / cutting.kt
    a0 = theta_start + dtheta * np.arange(m)
    total = np.zeros((m, 2, 2))
    for j in range(cutting.teeth):
        r0 = np.mod(a0 + 2 * math.pi * j / cutting.teeth - enter, 2 * math.pi)
        for shift in (0.0, 2 * math.pi):  # the engaged arc [0, width] and its next turn
            lo = np.clip(r0, shift, shift + width)
            hi = np.clip(r0 + dtheta, shift, shift + width)
            seg = hi > lo
            if seg.any():
                total[seg] -= (_antiderivative(hi[seg] + enter, kr) - _antiderivative(lo[seg] + enter, kr))
    return total / dtheta


def cut_window(cutting) -> tuple[float, float, float]:
    """(θ_start, window angle, free-flight angle) per tooth period 2π/N: with one tooth at a time the
    window is the engaged arc and the rest is free flight; with overlapping teeth the window is the
    whole tooth period."""
    enter, leave = engagement(cutting)
    pitch = 2 * math.pi / cutting.teeth
    width = leave - enter
    if width < pitch * (1 - 1e-12):
        return enter, width, pitch - width
    return enter, pitch, 0.0


# ---------------- structure ----------------
@dataclass(frozen=True)
class Structure:
    """Half (one of each conjugate pair) diagonal modal form in the feed frame:
    q = Σ_k κ_k Re(c_k w_k), ẇ_k = λ_k w_k + b_k F. lam (K,) rad/s; b (K, 2); c (2, K) complex;
    kappa (K,) = 2 for complex λ (the conjugate partner is implied), 1 for real λ (real b, c)."""

    lam: np.ndarray
    b: np.ndarray
    c: np.ndarray
    kappa: np.ndarray

    @property
    def is_pair(self) -> np.ndarray:
        return self.kappa == 2

    def frf(self, frequency_hz) -> np.ndarray:
        """Receptance (n, 2, 2) in the feed frame, m/N (checks the conversion)."""
        iw = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        out = np.einsum("ik,nk,kj->nij", self.c, 1.0 / (iw[:, None] - self.lam[None, :]), self.b)
        p = self.is_pair
        gc = 1.0 / (iw[:, None] - np.conj(self.lam[p])[None, :])
        return out + np.einsum("ik,nk,kj->nij", np.conj(self.c[:, p]), gc, np.conj(self.b[p]))


def structure(obj, feed_angle_deg: float = 0.0, rank_tol: float = 1e-4) -> Structure:
    """Structure from a ModalModel (machine frame), an object with M, C, K (n×n, n = 1 or 2; the old
    ModalSystem), or a tuple (A, B, C) with A diagonal (complex, conjugate pairs present).
    Rotated into the feed frame: B R, Rᵀ C with R the feed-frame axes in machine coordinates."""
    if hasattr(obj, "state_space") and callable(obj.state_space):
        A, B, C = obj.state_space(rank_tol=rank_tol)
    elif all(hasattr(obj, k) for k in ("M", "C", "K")):
        A, B, C = _first_order(np.atleast_2d(obj.M), np.atleast_2d(obj.C), np.atleast_2d(obj.K))
    elif isinstance(obj, tuple) and len(obj) == 3:
        A, B, C = (np.asarray(x, dtype=complex) for x in obj)
        if A.ndim != 2 or not np.allclose(A, np.diag(np.diag(A))):
            raise ValueError("modal_or_system: A of (A, B, C) must be diagonal")
    else:
        raise ValueError("modal_or_system: expected a ModalModel, an object with M, C, K, or (A, B, C)")
    lam = np.diag(A).astype(complex)
    if np.any(lam.real >= 0):
        raise ValueError("modal_or_system: every pole must be stable (Re λ < 0)")
    B, C = np.asarray(B, dtype=complex), np.asarray(C, dtype=complex)
    if B.shape != (lam.size, 2) or C.shape != (2, lam.size):
        raise ValueError(f"modal_or_system: B must be ({lam.size}, 2) and C (2, {lam.size})")
    t = math.radians(feed_angle_deg)
    r = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    B, C = B @ r, r.T @ C
    real = np.abs(lam.imag) <= 1e-12 * np.abs(lam)
    keep = (lam.imag > 0) | real
    kappa = np.where(real[keep], 1, 2)
    b, c = B[keep], C[:, keep]
    # Real poles: the product c b is real; make the factors real (phase of b moved to c).
    for k in np.flatnonzero(kappa == 1):
        ph = np.exp(-1j * np.angle(b[k][np.argmax(np.abs(b[k]))]))
        b[k], c[:, k] = (b[k] * ph).real, (c[:, k] / ph).real
    return Structure(lam[keep], b, c, kappa)


def _first_order(M, Cd, K):
    """(A diagonal, B, C) of M q̈ + C q̇ + K q = F (n = 1 or 2 DOF, q padded to 2)."""
    n = M.shape[0]
    if n not in (1, 2) or Cd.shape != (n, n) or K.shape != (n, n):
        raise ValueError("modal_or_system: M, C, K must be 1×1 or 2×2")
    minv = np.linalg.inv(M)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ K, -minv @ Cd]])
    bf = np.zeros((2 * n, 2))
    bf[n:, :n] = minv
    cf = np.zeros((2, 2 * n))
    cf[:n, :n] = np.eye(n)
    lam, v = np.linalg.eig(a)
    return np.diag(lam), np.linalg.solve(v, bf), cf @ v


def combine(tool: Structure, workpiece: Structure | None) -> Structure:
    """Relative tool–workpiece structure: receptances add (workpiece states enter with the sign that
    makes q = q_tool − q_workpiece; the force on the workpiece is −F)."""
    if workpiece is None:
        return tool
    return Structure(np.concatenate([tool.lam, workpiece.lam]), np.concatenate([tool.b, workpiece.b]),
                     np.concatenate([tool.c, workpiece.c], axis=1),
                     np.concatenate([tool.kappa, workpiece.kappa]))


# ---------------- per-speed preparation (depth-free) ----------------
@dataclass(frozen=True)
class Prepared:
    """Depth-free data for S speeds and m steps over the cut window (see monodromy()).

    Step j of the full discretization (Λ-exponent, force interpolated linearly):
        w_{j+1} = P w_j + a (G0_j u_j + G1_j u_{j+1}),   u = q(t) − q(t − τ),   q = Re(cκ w),
    P = e^{λΔt}, G0_j = Kt (φ0 − φ1) b Ā_j, G1_j = Kt φ1 b Ā_j, φ0 = ∫₀^Δt e^{λ(Δt−s)} ds,
    φ1 = ∫₀^Δt e^{λ(Δt−s)} s/Δt ds. Unrolled, q depends on the past u only through 2×2 Markov blocks
    Re(cκ Pⁿ G), precomputed here: Q (S, m+1, 2, n_x) free response of q(t_j) to X's modal part;
    Cm (S, m, 2, 2(m+1)) the blocks acting on u_0 … u_m for q(t_{j+1}); S1 (S, m, 2, 2) = Re(cκ G1_j),
    the implicit part; F (S, K, 2(m+1)) and W0 (S, K, n_x) the end state after the free flight P_f.
    tau (S,): tooth period, s; lam_tau (S, K) = λτ (zero-depth multipliers e^{λτ})."""

    st: Structure
    Q: np.ndarray
    Cm: np.ndarray
    S1: np.ndarray
    F: np.ndarray
    W0: np.ndarray
    tau: np.ndarray
    lam_tau: np.ndarray

    @property
    def m(self) -> int:
        return self.S1.shape[1]

    def take(self, sel) -> "Prepared":
        """The speeds sel (index or mask) only."""
        return Prepared(self.st, self.Q[sel], self.Cm[sel], self.S1[sel], self.F[sel], self.W0[sel],
                        self.tau[sel], self.lam_tau[sel])


def _w0(st: Structure) -> np.ndarray:
    """(K, n_x) complex: w as a map of X's modal part [Re w (K), Im w (pairs)]."""
    k = st.lam.size
    pair = np.flatnonzero(st.is_pair)
    w0 = np.zeros((k, k + pair.size), dtype=complex)
    w0[np.arange(k), np.arange(k)] = 1.0
    w0[pair, k + np.arange(pair.size)] = 1j
    return w0


def prepare(st: Structure, cutting, speed_rpm, m: int) -> Prepared:
    """Depth-free data for speeds (S,) rpm, m steps over the cut window."""
    theta0, window, free = cut_window(cutting)
    a_bar = step_averages(theta0, window / m, m, cutting)  # (m, 2, 2): speed-independent
    omega = 2 * np.pi * np.asarray(speed_rpm, dtype=float) / 60.0  # rad/s
    dt = window / m / omega  # (S,)
    x = st.lam[None, :] * dt[:, None]  # (S, K)
    small = np.abs(x) < 1e-4  # series: (e^x − 1)/x and (e^x − 1 − x)/x² lose digits as x → 0
    xs = np.where(small, 1.0, x)
    phi0 = dt[:, None] * np.where(small, 1 + x / 2 + x**2 / 6, np.expm1(x) / xs)
    phi1 = dt[:, None] * np.where(small, 0.5 + x / 6 + x**2 / 24, (np.expm1(x) - x) / xs**2)
    ba = np.einsum("kp,jpq->jkq", st.b, a_bar) * cutting.kt  # (m, K, 2)
    g0 = (phi0 - phi1)[:, None, :, None] * ba[None]  # (S, m, K, 2)
    g1 = phi1[:, None, :, None] * ba[None]
    ck = st.c * st.kappa[None, :]
    pn = np.exp(x[:, None, :] * np.arange(m + 1)[None, :, None])  # Pⁿ, (S, m+1, K)
    h0 = np.einsum("xk,snk,sikq->snixq", ck, pn, g0).real  # (S, m+1, m, 2, 2): Re(cκ Pⁿ G0_i)
    h1 = np.einsum("xk,snk,sikq->snixq", ck, pn, g1).real
    n_s = omega.size
    cm = np.zeros((n_s, m, 2, m + 1, 2))
    for j in range(m):  # q(t_{j+1}) ∋ Σ_{l≤j} [H0(j−l, l) + H1(j−l+1, l−1)] u_l
        l = np.arange(j + 1)
        cm[:, j, :, l, :] += np.moveaxis(h0[:, j - l, l], 1, 0)
        l = np.arange(1, j + 1)
        cm[:, j, :, l, :] += np.moveaxis(h1[:, j - l + 1, l - 1], 1, 0)
    w0 = _w0(st)
    q = (ck[None, None] * pn[:, :, None, :]) @ w0  # (S, m+1, 2, n_x): Re(cκ Pⁿ W0)
    pf = np.exp(st.lam[None, :] * (free / omega)[:, None])  # (S, K)
    f = np.zeros((n_s, m + 1, st.lam.size, 2), dtype=complex)
    f[:, :m] += pn[:, m - 1::-1, :, None] * g0  # P^{m−1−l} G0_l
    f[:, 1:] += pn[:, m - 1::-1, :, None] * g1  # P^{m−l} G1_{l−1}
    f *= pf[:, None, :, None]
    f = f.transpose(0, 2, 1, 3).reshape(n_s, st.lam.size, 2 * (m + 1))  # (S, K, 2(m+1)): acts on U
    tau = 2 * np.pi / cutting.teeth / omega
    return Prepared(st, q.real, cm.reshape(n_s, m, 2, 2 * (m + 1)), h1[:, 0], f,
                    (pf * pn[:, m])[:, :, None] * w0[None], tau, st.lam[None, :] * tau[:, None])


def monodromy(prep: Prepared, depth) -> np.ndarray:
    """Real monodromy (S, D, D) at one depth (m) per speed, depth (S,); D = n_x + 2(m + 1).

    X = [Re w (K), Im w (pair states; n_x = K + pairs), q_0 … q_m (2 each)], q_j = q(t_j − τ) at the
    step ends t_j of the window; one period later q'_j = q(t_j). With U_l = u_l as maps of X:
        q(t_{j+1}) = Q_{j+1} + a Σ_{l≤j} Cm_{j,l} U_l + a S1_j U_{j+1},  U_{j+1} = q(t_{j+1}) − X_{q_{j+1}},
    solved for U_{j+1} (a 2×2 system), and w_end = W0 + a Σ_l F_l U_l.
    """
    st, m = prep.st, prep.m
    n_s, k, nx = prep.W0.shape
    dim = nx + 2 * (m + 1)
    a = np.asarray(depth, dtype=float)[:, None, None]
    out = np.zeros((n_s, dim, dim))
    u = np.zeros((n_s, 2 * (m + 1), dim))  # U_0 … U_m stacked
    out[:, nx:nx + 2, :nx] = prep.Q[:, 0]
    u[:, 0:2, :nx] = prep.Q[:, 0]
    u[:, 0:2, nx:nx + 2] = -np.eye(2)
    eye = np.eye(2)
    for j in range(m):
        c = nx + 2 * (j + 2)  # the columns reachable so far
        v = a * (prep.Cm[:, j, :, :2 * (j + 1)] @ u[:, :2 * (j + 1), :c])
        v[:, :, :nx] += prep.Q[:, j + 1]
        v[:, :, c - 2:c] -= eye
        r = 2 * (j + 1)
        u[:, r:r + 2, :c] = np.linalg.solve(eye - a * prep.S1[:, j], v)  # the implicit part
        out[:, nx + r:nx + r + 2, :c] = u[:, r:r + 2, :c]
        out[:, nx + r:nx + r + 2, c - 2:c] += eye
    w = a * (prep.F.real @ u + 1j * (prep.F.imag @ u))
    w[:, :, :nx] += prep.W0
    pair = np.flatnonzero(st.is_pair)
    out[:, :k] = w.real
    out[:, k:nx] = w.imag[:, pair]
    return out


def multipliers(prep: Prepared, depth) -> np.ndarray:
    """Floquet multipliers (S, D), sorted by decreasing modulus."""
    mu = np.linalg.eigvals(monodromy(prep, depth))
    return np.take_along_axis(mu, np.argsort(-np.abs(mu), axis=1), axis=1)


# ---------------- the affine form of the period map ----------------
@dataclass(frozen=True)
class AffineForm:
    """The period map of Prepared as a matrix affine in the depth, for S speeds.

    The monodromy (monodromy()) is Φ(a) = (I − a M1)⁻¹ (M0 − I) + I with depth-free M0 = [[W0, 0],
    [Q, 0]] (the free response over the window and flight) and M1 = [[0, F], [0, C̃]] (what u = q' − q
    does; C̃ block lower triangular: the Markov blocks Cm and the implicit S1). Its inverse shifted,
        T(a) = (Φ(a) − I)⁻¹ = T0 − a T1,   T0 = (M0 − I)⁻¹,   T1 = (M0 − I)⁻¹ M1,
    is affine in a, and μ = 1 + 1/t maps its eigenvalues t onto the Floquet multipliers: |μ| < 1 ⇔
    Re t < −1/2. So a depth is one matrix T0 − a T1 (no step loop), a crossing of the unit circle is
    Re t = −1/2 (Newton on one eigenvalue costs two linear solves), and a flip (μ = −1, t = −1/2)
    solves det(T0 + I/2 − a T1) = 0, whose roots are the real eigenvalues ν = 1/a of the q×q matrix
        G = 2 [C̃ − Q diag(1/(1 + e^{λτ})) F]          (flip; q = 2(m + 1)),
    from eliminating the modal states, which are diagonal (e^{λτ}) over one period.
    T0, T1 (S, D, D) real, D = n_x + q; flip (S, q, q) real; prep the data they came from."""

    T0: np.ndarray
    T1: np.ndarray
    flip: np.ndarray
    prep: Prepared

    def at(self, depth) -> np.ndarray:
        """T(a) = T0 − a T1 (S, D, D) for depths (S,) m."""
        return self.T0 - np.asarray(depth, dtype=float)[:, None, None] * self.T1

    def at_rows(self, rows, depth) -> np.ndarray:
        """T(a) of the speeds rows (n,) at depths (n,) m."""
        return self.T0[rows] - np.asarray(depth, dtype=float)[:, None, None] * self.T1[rows]

    def take(self, sel) -> "AffineForm":
        return AffineForm(self.T0[sel], self.T1[sel], self.flip[sel], self.prep.take(sel))


def affine_form(prep: Prepared) -> AffineForm:
    """T0, T1 and the flip matrix of AffineForm from the per-speed step data."""
    st, m = prep.st, prep.m
    n_s, _, nx = prep.W0.shape
    q = 2 * (m + 1)
    pair = np.flatnonzero(st.is_pair)
    w0 = _w0(st)
    e = np.exp(prep.lam_tau)  # (S, K): e^{λτ}, the free decay over one period

    def real_rows(z):  # rows of complex modal states → the real state [Re w, Im w (pairs)]
        return np.concatenate([z.real, z.imag[:, pair]], axis=1)

    a_inv = real_rows((1.0 / (e - 1.0))[:, :, None] * w0[None])  # (W0 − I)⁻¹, (S, nx, nx)
    qr = prep.Q.reshape(n_s, q, nx)
    fr = real_rows(prep.F)  # (S, nx, q)
    ct = np.zeros((n_s, q, q))
    for j in range(m):  # q'_{j+1} = Q w + a (Σ_{l≤j} Cm_{j,l} u_l + S1_j u_{j+1}); q'_0 = Q_0 w
        ct[:, 2 * j + 2:2 * j + 4, :2 * j + 2] = prep.Cm[:, j, :, :2 * j + 2]
        ct[:, 2 * j + 2:2 * j + 4, 2 * j + 2:2 * j + 4] = prep.S1[:, j]
    dim = nx + q
    t0 = np.zeros((n_s, dim, dim))
    t1 = np.zeros((n_s, dim, dim))
    t0[:, :nx, :nx] = a_inv
    t0[:, nx:, :nx] = qr @ a_inv
    t0[:, nx:, nx:] = -np.eye(q)
    af = a_inv @ fr
    t1[:, :nx, nx:] = af
    t1[:, nx:, nx:] = qr @ af - ct
    flip = 2.0 * (ct - qr @ real_rows((1.0 / (1.0 + e))[:, :, None] * w0[None]) @ fr)
    return AffineForm(t0, t1, flip, prep)


def flip_depths(form: AffineForm, depth_max: float) -> np.ndarray:
    """The smallest depth (S,) m in (0, depth_max] at which a multiplier is −1 (inf if none): the
    first flip crossing, exact for the discretization (AffineForm)."""
    nu = np.linalg.eigvals(form.flip)
    # LAPACK returns the real eigenvalues of a real matrix with an imaginary part of exactly 0
    real = (nu.imag == 0) & (nu.real >= 1.0 / depth_max)
    top = np.where(real, nu.real, 0.0).max(axis=1)
    return np.where(top > 0, 1.0 / np.where(top > 0, top, 1.0), np.inf)


def affine_multipliers(form: AffineForm, depth) -> np.ndarray:
    """Floquet multipliers (S, D) at depths (S,) from T(a) (equal to multipliers(), without the
    step loop), unsorted."""
    return 1.0 + 1.0 / np.linalg.eigvals(form.at(depth))


def free_radius(prep: Prepared) -> np.ndarray:
    """Spectral radius at zero depth (S,): free decay over one period, max |e^{λτ}|."""
    return np.exp(prep.lam_tau.real).max(axis=1)
