"""Numerical core of the modal fit (modal_fit.py): the frequencies fitted and their weights, relaxed
vector fitting, a variable-projection refinement of the poles, and pruning.

Model fitted, on normalized Laplace variable s = iω/ω0 and normalized data:
    F_e(s) ≈ Σ_pairs [c'(1/(s−p) + 1/(s−p̄)) + c''(i/(s−p) − i/(s−p̄))] + Σ_real c/(s−a) − i g
one real coefficient vector x_e per present FRF entry e, common poles. The pair columns give the
residue r = c' + i c'' at p and r̄ at p̄, i.e. a real (causal) system; −i g is the hysteretic
background (frequency domain only, see modal_fit.py).

Cost of refine, needed and residues, the coefficients solved exactly for fixed poles:
    cost(poles) = ½ Σ_e min_x ‖w_e ⊙ (F_e − B x)‖² + λ‖x‖²        (B: basis(), w_e: weights())
The ridge λ = RIDGE only keeps the least squares full rank when two poles nearly coincide (so that
R⁻¹ exists for needed() and _gauss_newton()); a coefficient of 1 costs 1e-11 against a fit's ~1e-6.

The frequencies (fit_frequencies): a few hundred nodes, dense in each peak's half-power band where
the FRF changes, thinning with the distance from it, a few per cent of f apart elsewhere, placed by
the peaks and not by the data's sampling; the √Δf in the weights makes the cost a quadrature of an
integral over frequency. So two samplings of one FRF give one fit, and a few hundred nodes do what
thousands of samples did (the poles agree to 2e-5 between 0.5 Hz and 0.02 Hz data).

Vector fitting: Gustavsen & Semlyen (1999), IEEE Trans. Power Deliv. 14:1052, with the relaxed
non-triviality constraint of Gustavsen (2006), IEEE Trans. Power Deliv. 21:1587, and the QR
("fast VF") reduction of Deschrijver et al. (2008), iterated until the modes stop moving.
Refinement: variable projection (Golub & Pereyra 1973) with the full Golub–Pereyra Jacobian, poles
parametrized by (ln ωn, ln ζ) within bounds, minimized by a bounded Levenberg–Marquardt (Nielsen's
damping update, a step-length cap) on the Gauss–Newton matrix. refine_reference minimizes the same
cost with scipy's least_squares and a finite-difference Jacobian: slow, and there to check refine.

Speed: one Householder QR (R only) of the weighted basis per entry and pole set gives the
coefficients, the residual, the Gauss–Newton matrix (_gauss_newton, with Qᵀ = R⁻ᵀAᵀ) and, by
downdating, the cost without any subset of the poles (needed): no re-solve per trial.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from ..numerics.peaks import peak_widths, prominent_maxima  # scipy.signal: 0.6 s to import

RIDGE = 1e-11  # λ of the cost (module docstring), on coefficients of data normalized to 1


def basis(s, cp, rp, hysteretic: bool) -> np.ndarray:
    """Columns (n, 2·len(cp) + len(rp) + hysteretic), complex; see the module docstring."""
    a = np.reciprocal(s[:, None] - cp[None, :])
    b = np.reciprocal(s[:, None] - np.conj(cp)[None, :])
    pair = np.empty((s.size, 2 * cp.size), dtype=complex)
    pair[:, 0::2] = a + b
    pair[:, 1::2] = 1j * (a - b)
    cols = [pair, np.reciprocal(s[:, None] - rp[None, :])]
    if hysteretic:
        cols.append(np.full((s.size, 1), -1j))
    return np.hstack(cols)


def _realify(a: np.ndarray) -> np.ndarray:
    """Complex rows (n, …) → real rows (2n, …): real parts over imaginary parts."""
    return np.concatenate([a.real, a.imag], axis=0)


# ---------------- vector fitting ----------------
def relocate(s, F, w, cp, rp, hysteretic: bool, fixed=np.zeros(0)):
    """One relaxed VF pole relocation. s (n,), F (n, E) data, w (n, E) real weights; poles cp (Nc,)
    with Im > 0, rp (Nr,) real < 0; fixed: real poles that take part in the fit but are not
    relocated (in the numerator's basis, not in σ's). Returns the new (cp, rp); unstable poles are
    reflected."""
    n, n_e = F.shape
    phi = basis(s, cp, rp, False)
    n2 = phi.shape[1]
    num = np.hstack([phi, np.reciprocal(s[:, None] - np.asarray(fixed, float)[None, :]), np.ones((n, 1))]
                    + ([np.full((n, 1), -1j)] if hysteretic else []))
    sig = np.hstack([phi, np.ones((n, 1))])
    k0 = num.shape[1]
    num_r, wr = _realify(num), np.concatenate([w, w])
    rows = []
    a = np.empty((2 * n, k0 + n2 + 1))
    for e in range(n_e):
        a[:, :k0] = wr[:, e, None] * num_r
        a[:, k0:] = wr[:, e, None] * _realify(-F[:, e, None] * sig)
        r = scipy.linalg.lapack.dgeqrf(a)[0]
        rows.append(np.triu(r[k0:k0 + n2 + 1, k0:k0 + n2 + 1]))
    # Relaxation (Gustavsen 2006): Re Σ σ(s_i) = n replaces σ(∞) = 1, scaled like the data rows.
    scale = np.linalg.norm(w * F) / n
    relax = np.concatenate([phi.real.sum(axis=0), [n]]) * scale
    a = np.vstack(rows + [relax[None, :]])
    rhs = np.zeros(a.shape[0])
    rhs[-1] = n * scale
    x = np.linalg.lstsq(a, rhs, rcond=None)[0]
    c, d = x[:-1], x[-1]
    if abs(d) < 1e-8:
        d = 1e-8 if d >= 0 else -1e-8
    # Zeros of σ = eigenvalues of A − b cᵀ/d, real realization of the pole set.
    am = np.zeros((n2, n2))
    bv = np.zeros(n2)
    for j, p in enumerate(cp):
        am[2 * j:2 * j + 2, 2 * j:2 * j + 2] = [[p.real, p.imag], [-p.imag, p.real]]
        bv[2 * j] = 2.0
    for j, p in enumerate(rp):
        am[2 * cp.size + j, 2 * cp.size + j] = p
        bv[2 * cp.size + j] = 1.0
    z = np.linalg.eigvals(am - np.outer(bv, c) / d)
    z = np.where(z.real > 0, -z.real + 1j * z.imag, z)  # reflect unstable poles
    z = np.where(z.real == 0, -1e-6 * np.abs(z) + 1j * z.imag, z)
    is_real = np.abs(z.imag) <= 1e-9 * np.abs(z)
    return np.sort_complex(z[(~is_real) & (z.imag > 0)]), np.sort(z[is_real].real)


def vector_fit(s, F, w, cp, rp, hysteretic: bool, band=(0.0, np.inf), max_iterations: int = 12,
               tol: float = 1e-4, fixed=np.zeros(0)):
    """Relocate (cp, rp) until the lightly damped poles (ζ < 0.05) inside band (lo, hi) (|p|,
    normalized), the modes, move by no more than tol relative to their size, at most max_iterations
    times. The other poles (residual terms) are left to the refinement: VF moves them on, or turns a
    heavily damped pair into two real poles and back, long after the modes have settled.
    Returns (cp, rp, iterations)."""
    def modes(p):
        return p[(np.abs(p) >= band[0]) & (np.abs(p) <= band[1]) & (-p.real < 0.05 * np.abs(p))]

    for it in range(1, max_iterations + 1):
        new_cp, rp = relocate(s, F, w, cp, rp, hysteretic, fixed)
        old, now = modes(cp), modes(new_cp)
        cp = new_cp
        if old.size == now.size and (old.size == 0 or np.all(
                np.min(np.abs(now[:, None] - old[None, :]), axis=1) <= tol * np.abs(now))):
            break
    return cp, rp, it


# ---------------- the linear least squares for fixed poles ----------------
@dataclass(frozen=True)
class FitData:
    """What the poles are fitted to: s (n,) normalized iω, F (n, E) data, w (n, E) real row weights;
    wr (E, 2n) the weights per realified row, yr (E, 2n) the realified weighted data."""

    s: np.ndarray
    F: np.ndarray
    w: np.ndarray
    wr: np.ndarray
    yr: np.ndarray

    @classmethod
    def of(cls, s, F, w) -> "FitData":
        s, F, w = np.asarray(s), np.asarray(F), np.asarray(w, float)
        return cls(s, F, w, np.concatenate([w, w]).T.copy(), _realify(w * F).T.copy())


@dataclass(frozen=True)
class Projection:
    """The ridge least squares of every entry for one pole set (module docstring), E entries, Nb
    basis columns, m = 2n + Nb rows: a (E, m, Nb) the realified weighted basis [w_e ⊙ B; √λ I];
    rinv (E, Nb, Nb) the inverse of its R factor; x (E, Nb) the coefficients; res (E, m) the residual;
    cost = ½ Σ‖res‖²."""

    a: np.ndarray
    rinv: np.ndarray
    x: np.ndarray
    res: np.ndarray
    cost: float


def project(data: FitData, b, ridge: float = RIDGE) -> Projection:
    """Projection for the basis b (n, Nb). Per entry one Householder QR of [A_e | y_e] (R only: its
    last column is Qᵀy, so no Q is formed); the residual is then y − A x."""
    n_e, n_b = data.yr.shape[0], b.shape[1]
    br = _realify(b)
    a = np.empty((n_e, br.shape[0] + n_b, n_b))
    a[:, :br.shape[0]] = data.wr[:, :, None] * br[None]
    a[:, br.shape[0]:] = np.sqrt(ridge) * np.eye(n_b)
    y = np.zeros((n_e, a.shape[1]))
    y[:, :br.shape[0]] = data.yr
    rinv = np.empty((n_e, n_b, n_b))
    qty = np.empty((n_e, n_b))
    for e in range(n_e):
        qr = scipy.linalg.lapack.dgeqrf(np.column_stack([a[e], y[e]]))[0]
        rinv[e] = scipy.linalg.solve_triangular(np.triu(qr[:n_b, :n_b]), np.eye(n_b), check_finite=False)
        qty[e] = qr[:n_b, n_b]
    x = np.matmul(rinv, qty[:, :, None])[:, :, 0]
    res = y - np.matmul(a, x[:, :, None])[:, :, 0]
    return Projection(a, rinv, x, res, 0.5 * float(np.sum(res * res)))


def residues(data: FitData, cp, rp, hysteretic: bool, ridge: float = RIDGE):
    """Coefficients with fixed poles, per entry: (X (E, Nb) real, model (n, E) complex)."""
    b = basis(data.s, cp, rp, hysteretic)
    x = project(data, b, ridge).x
    return x, b @ x.T


# ---------------- refinement of the poles ----------------
def _unpack(theta):
    """θ = (ln ωn, ln ζ) per complex pole → poles (Nc,)."""
    wn, zeta = np.exp(theta[0::2]), np.exp(theta[1::2])
    return wn * (-zeta + 1j * np.sqrt(1 - zeta**2))


def _pack(cp):
    th = np.empty(2 * cp.size)
    th[0::2] = np.log(np.abs(cp))
    th[1::2] = np.log(-cp.real / np.abs(cp))
    return th


def _gauss_newton(data: FitData, theta, proj: Projection):
    """(gradient (P,), Gauss–Newton matrix (P, P)) of the cost over θ (P = 2 Nc) at the projection
    proj of the poles _unpack(θ): Jᵀres and JᵀJ with the full Golub–Pereyra Jacobian
    J_e = −(P⊥ D x_e + Q R⁻ᵀ Dᵀ res_e), D = ∂[w_e ⊙ B]/∂θ, summed over the entries e:
        JᵀJ = (Dx)ᵀ(Dx) − (QᵀDx)ᵀ(QᵀDx) + (R⁻ᵀDᵀres)ᵀ(R⁻ᵀDᵀres)   (P⊥Q = 0),   Jᵀres = −(Dx)ᵀres,
    with Qᵀ = R⁻ᵀAᵀ. Each θ_k moves only the two columns of its pole, so D x_e and Dᵀ res_e are
    column scalings of the derivative columns."""
    cp = _unpack(theta)
    n2 = data.yr.shape[1]
    pole = np.repeat(np.arange(cp.size), 2)  # the pole of each θ_k
    zeta = np.exp(theta[1::2])
    # ∂p/∂ln ωn = p; ∂p/∂ln ζ = ωn ζ (−1 − iζ/√(1−ζ²))
    dp = np.stack([cp, np.abs(cp) * zeta * (-1 - 1j * zeta / np.sqrt(1 - zeta**2))], axis=1).ravel()
    s = data.s[:, None]
    a2 = dp / (s - cp[pole]) ** 2  # ∂/∂θ of 1/(s − p)
    b2 = np.conj(dp) / (s - np.conj(cp[pole])) ** 2  # of 1/(s − p̄)
    d_re, d_im = _realify(a2 + b2), _realify(1j * (a2 - b2))  # (2n, P): ∂θ of the pair's c', c''
    x, res = proj.x, proj.res[:, :n2]
    # D x_e = w_e ⊙ (∂c' x'_e + ∂c'' x''_e), column by column (its ridge rows are 0)
    u = data.wr[:, :, None] * (d_re[None] * x[:, None, 2 * pole] + d_im[None] * x[:, None, 2 * pole + 1])
    v = np.zeros((x.shape[0], x.shape[1], theta.size))  # Dᵀ res_e: rows 2j, 2j + 1 of θ_k's pole j
    wres = (data.wr * res).T  # (2n, E)
    cols = np.arange(theta.size)
    v[:, 2 * pole, cols] = (d_re.T @ wres).T
    v[:, 2 * pole + 1, cols] = (d_im.T @ wres).T
    rinv_t = np.swapaxes(proj.rinv, 1, 2)
    qu = np.matmul(rinv_t, np.matmul(np.swapaxes(proj.a[:, :n2], 1, 2), u))
    rv = np.matmul(rinv_t, v)
    ut = np.swapaxes(u, 1, 2)
    gn = (np.matmul(ut, u) - np.matmul(np.swapaxes(qu, 1, 2), qu) + np.matmul(np.swapaxes(rv, 1, 2), rv)).sum(axis=0)
    grad = -np.matmul(ut, res[:, :, None])[:, :, 0].sum(axis=0)
    return grad, 0.5 * (gn + gn.T)


@dataclass(frozen=True)
class RefineResult:
    """poles (Nc,) normalized; cost at them; evaluations (projections made); iterations (accepted
    steps); projection: the Projection at the poles (for the coefficients)."""

    poles: np.ndarray
    cost: float
    evaluations: int
    iterations: int
    projection: Projection


def refine(data: FitData, cp, rp, hysteretic: bool, lower, upper, *, ridge: float = RIDGE,
           max_evaluations: int = 40, ftol: float = 1e-2, xtol: float = 1e-8) -> RefineResult:
    """Variable projection: minimize the cost (module docstring) over the complex poles cp, the
    coefficients eliminated; the real poles rp stay fixed. lower, upper (Nc, 2): bounds on (ωn, ζ)
    of each pole. Unbounded, the poles the fit uses for its background run off to undamped poles
    just above the band.

    Bounded Levenberg–Marquardt on the Gauss–Newton matrix (_gauss_newton; Kaufman's approximation
    drops a term and stalls here: the residual of a viscous model of hysteretic data is not small).
    A parameter at its bound whose gradient points outward is held for the step. Stops when an
    accepted step lowers the cost by less than ftol (relative) or moves θ by less than xtol.
    """
    lo, hi = np.log(np.asarray(lower, float)).ravel(), np.log(np.asarray(upper, float)).ravel()
    theta = np.clip(_pack(cp), lo + 1e-9, hi - 1e-9)

    def evaluate(th):
        return project(data, basis(data.s, _unpack(th), rp, hysteretic), ridge)

    proj = evaluate(theta)
    evaluations, iterations = 1, 0
    grad, gn = _gauss_newton(data, theta, proj)
    mu, nu = 1e-3, 2.0
    radius, good = 1.0, 2
    while evaluations < max_evaluations:
        held = ((theta <= lo) & (grad > 0)) | ((theta >= hi) & (grad < 0))
        free = ~held
        h = gn[np.ix_(free, free)]
        diag = np.maximum(np.diag(h), 1e-12 * max(np.diag(h).max(), 1e-300))
        step = np.zeros_like(theta)
        try:
            # an ill-conditioned damped system is expected on the way (nearly repeated poles): the
            # step is judged by the cost below, and a bad one raises the damping, so SciPy's notice
            # says nothing a user can act on
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
                step[free] = scipy.linalg.solve(h + mu * np.diag(diag), -grad[free], assume_a="pos",
                                                check_finite=False)
        except np.linalg.LinAlgError:
            mu, nu = mu * nu, 2 * nu
            continue
        if np.max(np.abs(step)) > radius:
            step *= radius / np.max(np.abs(step))
        trial = np.clip(theta + step, lo, hi)
        step = trial - theta
        predicted = -(grad @ step + 0.5 * step @ gn @ step)
        if not predicted > 0:
            if np.max(np.abs(step)) < xtol:
                break
            mu, nu = mu * nu, 2 * nu
            continue
        new = evaluate(trial)
        evaluations += 1
        gain = (proj.cost - new.cost) / predicted
        if gain <= 0:
            radius, good = 0.5 * np.max(np.abs(step)), 0
        elif gain > 0.75:
            good += 1
            if good >= 2:  # not straight back to the step that failed
                radius = max(radius, 2 * np.max(np.abs(step)))
        if gain > 0:
            decrease = proj.cost - new.cost
            theta, proj = trial, new
            iterations += 1
            mu *= max(1 / 3, 1 - (2 * gain - 1) ** 3)
            nu = 2.0
            if decrease <= ftol * proj.cost or np.max(np.abs(step)) < xtol:
                break
            grad, gn = _gauss_newton(data, theta, proj)
        else:
            mu, nu = mu * nu, 2 * nu
    return RefineResult(_unpack(theta), proj.cost, evaluations, iterations, proj)


def refine_reference(data: FitData, cp, rp, hysteretic: bool, lower, upper, *, ridge: float = RIDGE) -> RefineResult:
    """Reference for refine, slow: the same cost minimized by scipy's trust-region reflective
    least_squares with a finite-difference Jacobian and tight tolerances."""
    from scipy.optimize import least_squares

    lo, hi = np.log(np.asarray(lower, float)).ravel(), np.log(np.asarray(upper, float)).ravel()

    def evaluate(theta):
        return project(data, basis(data.s, _unpack(theta), rp, hysteretic), ridge)

    sol = least_squares(lambda th: evaluate(th).res.ravel(), np.clip(_pack(cp), lo + 1e-9, hi - 1e-9),
                        method="trf", bounds=(lo, hi), xtol=1e-12, ftol=1e-12, gtol=1e-12, x_scale="jac",
                        max_nfev=3000)
    proj = evaluate(sol.x)
    return RefineResult(_unpack(sol.x), proj.cost, int(sol.nfev), int(sol.nfev), proj)


def cost_without(proj: Projection, columns) -> float:
    """The cost of proj's least squares with the basis columns `columns` left out, by downdating:
    the full cost plus ½ Σ_e x_S,eᵀ [(AᵀA)⁻¹]_SS⁻¹ x_S,e (S the columns, A the weighted basis with
    its ridge rows, (AᵀA)⁻¹ = R⁻¹R⁻ᵀ from the QR at hand); exact, without a new QR."""
    cols = np.sort(np.asarray(columns, dtype=int))
    rinv = proj.rinv[:, cols, :]  # rows S of R⁻¹: [(AᵀA)⁻¹]_SS = R⁻¹_S: (R⁻¹_S:)ᵀ
    block = rinv @ np.swapaxes(rinv, 1, 2)
    try:
        return proj.cost + 0.5 * float(sum(x @ np.linalg.solve(c, x) for x, c in zip(proj.x[:, cols], block)))
    except np.linalg.LinAlgError:
        # a singular block: R is rank-deficient in these columns (a pole on top of another). The
        # downdate is undefined there; an infinite cost keeps the poles, the safe side for `needed`
        return math.inf


def needed(data: FitData, cp, rp, hysteretic: bool, proj: Projection | None = None, tol: float = 0.01,
           ridge: float = RIDGE) -> np.ndarray:
    """(Nc,) bool: the complex poles the fit needs. One pass, weakest first; a pole goes if the cost
    without it (and without those gone before; cost_without) stays within (1 + tol) of the cost with
    all poles. Surplus starting poles (one mode seen as several peaks in different entries) end up as
    duplicates; each costs states in the SD. proj: the Projection at these poles, if at hand."""
    b = basis(data.s, cp, rp, hysteretic)
    proj = project(data, b, ridge) if proj is None else proj
    contrib = [np.max(np.abs(data.w * (b[:, 2 * j:2 * j + 2] @ proj.x[:, 2 * j:2 * j + 2].T)))
               for j in range(cp.size)]
    keep = np.ones(cp.size, bool)
    for k in np.argsort(contrib):
        gone = np.concatenate([np.flatnonzero(~keep), [k]])
        if cost_without(proj, np.concatenate([2 * gone, 2 * gone + 1])) <= proj.cost * (1 + tol):
            keep[k] = False
    return keep


# ---------------- data preparation for modal_fit ----------------
def envelope(f, mag, rel: float = 0.04) -> np.ndarray:
    """max of mag (n,) or (n, E) (per column) over [f/(1+rel), f(1+rel)] at each f (n,)."""
    lo = np.searchsorted(f, f / (1 + rel))
    hi = np.searchsorted(f, f * (1 + rel), side="right")
    length = np.maximum(hi - lo, 1)
    k = np.floor(np.log2(length)).astype(int)
    # A sparse table (maxima over 2^j samples) answers the n range-max queries in O(n log n).
    table = [mag]
    while len(table) <= k.max():
        prev, h = table[-1], 1 << (len(table) - 1)
        table.append(np.maximum(prev[:-h], prev[h:]))
    out = np.empty_like(mag)
    for kk in np.unique(k):
        sel = np.flatnonzero(k == kk)
        t = table[kk]
        out[sel] = np.maximum(t[lo[sel]], t[hi[sel] - (1 << kk)])
    return out


def peaks(f, mag, interpolate: bool = False):
    """(frequency, half-power width) of the resonance peaks of one entry's |H|: the sample maxima, or
    with interpolate the vertex of the parabola in ln|H| through each maximum and its neighbours
    (a peak's frequency independent of the sampling, for the fit's nodes)."""
    if mag.max() <= 0:
        return np.zeros(0), np.zeros(0)
    logm = np.log10(np.maximum(mag, mag.max() * 1e-12))
    idx = prominent_maxima(logm, 0.04)
    idx = idx[mag[idx] > 1e-3 * mag.max()]
    if idx.size == 0:
        return np.zeros(0), np.zeros(0)
    # half-power crossings interpolated between samples, so that a non-uniform grid gives widths in Hz
    _, _, left, right = peak_widths(mag, idx, rel_height=1 - 2 ** -0.5)
    at = np.arange(f.size)
    w = np.interp(right, at, f) - np.interp(left, at, f)
    fp = f[idx]
    if interpolate:
        inner = (idx > 0) & (idx < f.size - 1)
        i = idx[inner]
        x0, x1, x2 = f[i - 1] - f[i], 0.0, f[i + 1] - f[i]
        y0, y1, y2 = logm[i - 1], logm[i], logm[i + 1]
        # vertex of the parabola through (x0, y0), (0, y1), (x2, y2)
        num = x0**2 * (y1 - y2) + x2**2 * (y0 - y1)
        den = 2 * (x0 * (y1 - y2) + x2 * (y0 - y1))
        shift = np.where(den != 0, num / np.where(den != 0, den, 1), 0.0)
        fp = fp.copy()
        fp[inner] = f[i] + np.clip(shift, x0, x2)
    return fp, np.maximum(w, 2 * np.median(np.diff(f)))


# Node spacing of fit_frequencies: near a peak of half-power width b it is b / PER_WIDTH, growing as
# SPREAD × the distance from the peak, and at most BACKGROUND × f anywhere.
PER_WIDTH, SPREAD, BACKGROUND = 6.0, 0.3, 0.025
INTERPOLATE_BELOW = 1 / 16  # data spacing / node spacing under which the data is interpolated


def node_spacing(x, peak_f, peak_w) -> np.ndarray:
    """The fit's node spacing (Hz) at frequencies x (m,) Hz, given the peaks (peak_f, peak_w (k,) Hz)."""
    x = np.asarray(x, dtype=float)
    near = np.maximum(np.asarray(peak_w)[:, None] / PER_WIDTH, SPREAD * np.abs(x[None, :] - np.asarray(peak_f)[:, None]))
    return np.minimum(BACKGROUND * x, near.min(axis=0, initial=np.inf))


def fit_frequencies(f, peak_f, peak_w) -> np.ndarray:
    """The frequencies (m,) the fit uses on the data's f (n,), and so the quadrature of its cost: in
    steps of node_spacing, dense at the peaks where the FRF changes and sparse elsewhere (a few
    hundred nodes), marched out from each peak (peak_f, peak_w (k,) Hz) to the midpoints between
    peaks, and from the outer peaks to the band's edges. The nodes so depend on the nearby peaks only,
    not on how the data is sampled, where the data is fine enough to be interpolated there (its
    spacing ≤ INTERPOLATE_BELOW × the node spacing); elsewhere (near a narrow peak on a coarse grid)
    a node moves to the nearest sample. Two samplings of one FRF are so fitted at the same
    frequencies: the split of a close pair (x and y modes 9 Hz apart, 112 Hz wide) moved by 1.4e-4
    between a 0.5 Hz and a 0.02 Hz grid when each kept samples of its own."""
    lo, hi = float(f[0]), float(f[-1])
    inside = (np.asarray(peak_f) > lo) & (np.asarray(peak_f) < hi)
    pf, pw = np.asarray(peak_f, float)[inside], np.asarray(peak_w, float)[inside]
    # every march at once: from each peak up and down to the midpoints, from the outer ones to the edges
    anchors = np.concatenate([[lo], np.sort(pf), [hi]])
    mids = 0.5 * (anchors[1:] + anchors[:-1])
    mids[0], mids[-1] = lo, hi
    start = np.concatenate([anchors[1:-1], anchors[1:-1]])
    stop = np.concatenate([mids[1:], mids[:-1]])
    direction = np.concatenate([np.ones(pf.size), -np.ones(pf.size)])
    if pf.size == 0:
        start, stop, direction = np.array([lo]), np.array([hi]), np.ones(1)
    nodes, x = [lo, hi, *start], start.copy()
    while x.size:
        x = x + direction * node_spacing(x, pf, pw)
        going = direction * (x - stop) < 0
        x, stop, direction = x[going], stop[going], direction[going]
        nodes.extend(x)
    nodes = np.sort(np.array(nodes))
    k = np.clip(np.searchsorted(f, nodes), 1, f.size - 1)
    fine = f[k] - f[k - 1] <= INTERPOLATE_BELOW * node_spacing(nodes, pf, pw)
    nearest = np.where(nodes - f[k - 1] < f[k] - nodes, f[k - 1], f[k])
    return np.unique(np.where(fine, nodes, nearest))


def at(f, values, x) -> np.ndarray:
    """values (n, …) sampled at f (n,), linearly interpolated at x (m,) (exact at samples): (m, …)."""
    v = np.asarray(values)
    flat = v.reshape(v.shape[0], -1)
    out = np.empty((x.size, flat.shape[1]), dtype=v.dtype)
    for c in range(flat.shape[1]):
        col = flat[:, c]
        out[:, c] = np.interp(x, f, col.real) + (1j * np.interp(x, f, col.imag) if np.iscomplexobj(v) else 0)
    return out.reshape((x.size,) + v.shape[1:])


def weights(fs, env, peak_f, peak_w, floor):
    """Row weights (m, E) per entry at the fitted frequencies fs (m,): √(Δf / the band) (an integral,
    whatever the sampling) / the entry's envelope env (m, E) (envelope(); each peak counts, however
    small) × √(0.1 + Σ Lorentzians 3 half-power widths wide around every entry's peaks: chatter
    happens near any mode, and every entry enters the stability), so that the peaks, not the static
    region or the band edge, decide. floor (E,): the smallest envelope counted."""
    dfw = np.gradient(fs)
    lor = sum(1.0 / (1.0 + ((fs - a) / (3.0 * b)) ** 2) for a, b in zip(peak_f, peak_w))
    return np.sqrt(dfw / (fs[-1] - fs[0]) * (0.1 + lor))[:, None] / np.maximum(env, floor[None, :])


def beyond_band(n_entries: int, weight: float):
    """Points above the band, normalized (s = iω/ω_max): iω from 1.05 to 30 × the band's top, 10 %
    apart, data 0, each weighted √(weight · Δ ln ω). Returns s (K,), F (K, E), w (K, E)."""
    x = np.geomspace(1.05, 30.0, 36)
    w = np.sqrt(weight * np.gradient(np.log(x)))
    return 1j * x, np.zeros((x.size, n_entries)), np.repeat(w[:, None], n_entries, axis=1)


def merge_peaks(peak_f, peak_w, f):
    """One starting pole per mode: peaks of different entries within 2.5 samples (the grid's median
    spacing, so that a grid refined near the peaks merges as its base grid does) or 2 % of their
    half-power width are the same mode. Close x and y modes (8 Hz apart, 90 Hz wide) stay apart; a
    surplus pole ends up as a residual term or with a negligible residue."""
    out_f, out_w = [], []
    df = np.median(np.diff(f))
    for fp, w in zip(peak_f, peak_w):
        if out_f and fp - out_f[-1] < max(0.02 * min(w, out_w[-1]), 2.5 * df):
            continue
        out_f.append(fp)
        out_w.append(w)
    return np.array(out_f), np.array(out_w)


def adjust_count(start_f, start_w, n, f):
    if start_f.size >= n:
        keep = np.sort(np.argsort(start_w / start_f)[:n])  # the sharpest peaks first
        return start_f[keep], start_w[keep]
    extra = np.linspace(f[0], f[-1], n - start_f.size + 2)[1:-1]
    return np.concatenate([start_f, extra]), np.concatenate([start_w, 0.02 * extra])
