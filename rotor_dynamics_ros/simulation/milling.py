"""Time-domain simulation of milling on the modal model of the tool-tip FRF: the regenerative cutting
force with the static chip, teeth leaving the cut, runout, and the surface left by earlier teeth.

Physics and frames are those of the semi-discretization (stability/sd_core.py), so that both solve the
same delay equation: feed frame x_f = feed, y_f = z × x_f, spin about +z, tooth angle θ from +x_f,
ê_r = (cos θ, sin θ), ê_t = (−sin θ, cos θ); the structure is sd_core.structure() of the model (diagonal
modal form ẇ = Λ w + B F, q = Re(C κ w), relative to a workpiece if one is given). Tooth j (angle
θ + 2πj/N, radial runout r_j) cuts, where the geometry puts it in the cut (sd_core.engagement), the chip

    h_j = min_k [ ê_r · (q(t) − q(t − kτ) + k f_z x̂_f) + r_j − r_{j−k} ],   k = 1 … 4N,   τ = 60/(N n)

(the material left at that angle by the passes k teeth ago, k up to four turns, is the nearest of them: a tooth that left the
cut leaves the surface of the one before it; Schmitz & Smith, Machining Dynamics, ch. 4). The force on
the tool is F = −a Kt Σ_j (ê_t,j + (Kr/Kt) ê_r,j) max(h_j, 0). With every tooth in the cut and no runout
it is the SD's F = a Kt A(t) (q − q(t − τ)) plus the static part a Kt A(t) (f_z, 0): the tooth-passing
forced response.

Discretization: a fixed step Δt = τ/m (m steps per tooth period, so the delays kτ are whole steps). Over
a step the modal part is integrated exactly, w' = e^{λΔt} w + φ0 B F0 + φ1 B (F1 − F0) with the force
linear in time between the step ends (φ0 = ∫₀^Δt e^{λ(Δt−s)} ds, φ1 = ∫₀^Δt e^{λ(Δt−s)} s/Δt ds). The
force's angular factors are integrated exactly over the step (sd_core.step_averages per tooth), the
displacements in it are linear between the step ends; the present end q(t + Δt) enters implicitly (a
2×2 solve per step). Which teeth cut, and from which pass, is decided at the step's middle. Steps with
no tooth in the cut are free flight, done in one vectorized block. Cuts of a batch (speeds, depths,
feeds, runouts) run together, each on its own step.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..numerics.limits import SIMULATION_MAX_STEPS
from ..stability import CuttingConditions
from ..stability.sd_core import Structure, combine, engagement, step_averages, structure
from .result import MillingSimulation
from .sensors import Sensor, sensor_signal

STEP_SHARE_OF_SENSOR_PERIOD = 1.0 / 3.0  # Δt ≤ this × 1/fs: the sensor signal interpolates the steps
MIN_STEPS_PER_TOOTH = 16
MIN_STEPS_IN_CUT = 8  # steps over the engaged arc, so entry and exit are resolved
# The surface a tooth meets is the nearest left by the passes of the last SURFACE_REVOLUTIONS turns: an
# older pass lies k f_z further out, beyond any vibration below ~(4 N − 1) f_z (with one turn only, a 3x
# overcut's chatter grew without bound, to 57 mm in 3 s, as teeth left the cut for whole turns).
SURFACE_REVOLUTIONS = 4


def simulate_milling(modal, cutting: CuttingConditions, speed_rpm: float, depth_m: float, *,
                     duration_s: float = 0.5, feed_per_tooth_m: float = 1e-4, **kwargs) -> MillingSimulation:
    """One cut: simulate_cuts with a single speed and depth (its docstring has the arguments)."""
    if np.ndim(speed_rpm) or np.ndim(depth_m):
        raise ValueError("speed_rpm, depth_m: one cut takes scalars (simulate_cuts takes arrays)")
    return simulate_cuts(modal, cutting, [speed_rpm], [depth_m], duration_s=duration_s,
                         feed_per_tooth_m=feed_per_tooth_m, **kwargs)[0]


def simulate_cuts(modal, cutting: CuttingConditions, speed_rpm, depth_m, *, duration_s: float = 0.5,
                  feed_per_tooth_m=1e-4, runout_m=None, sensor: Sensor | None = None, noise_seed=0,
                  depth_step=None, tap_n_s=(0.0, 0.0), nonlinear: bool = True,
                  steps_per_tooth: int | None = None, workpiece=None,
                  rank_tol: float = 5e-3) -> tuple[MillingSimulation, ...]:
    """Simulate B cuts at once; returns one MillingSimulation per cut.

    modal: the tool-tip structure in the FRF (machine) frame: a ModalModel (stability/modal_fit.py), an
    object with M, C, K (1-2 DOF), or (A, B, C) with A diagonal, as the SD takes it; workpiece: the
    same kind for a flexible workpiece (its own displacement per its own force) or None.
    cutting: CuttingConditions (teeth N, diameter, radial depth, milling, Kt, Kr in Pa, feed angle).
    speed_rpm, depth_m: (B,) rev/min and axial depth m (broadcast together); feed_per_tooth_m: f_z (m),
    scalar or (B,). runout_m: radial offsets of the teeth (N,) or (B, N), m (None: none).
    duration_s: simulated time per cut (s), scalar or (B,). depth_step: (time_s, depth_after_m (B,) or scalar): the
    axial depth changes at that time (the tool reaches a thicker part: the onset of chatter).
    tap_n_s: an impulse on the tool at t = 0 (2,), N·s, machine frame (the SD's linear problem has no
    forcing without the static chip). nonlinear: False gives the SD's linear force (every tooth in the
    geometric cut cuts, whatever the sign of its chip, from the last pass only).
    sensor: the measured signal (sensors.py; default Sensor(): a biaxial accelerometer at 20 kHz), or
    one Sensor per cut; noise_seed: seed of its noise (cut i uses noise_seed + i).
    steps_per_tooth: m (default: Δt ≤ 1/(3 fs), at least 16 per tooth period and 8 over the cut).
    rank_tol: the residues' rank truncation, as sd_boundary's (the same states as the SD).
    """
    if not isinstance(cutting, CuttingConditions):
        raise ValueError(f"cutting: must be CuttingConditions, got {type(cutting).__name__}")
    speed, depth = (np.atleast_1d(np.asarray(x, dtype=float)) for x in (speed_rpm, depth_m))
    try:
        speed, depth = np.broadcast_arrays(speed, depth)
    except ValueError:
        raise ValueError(f"speed_rpm, depth_m: shapes {speed.shape} and {depth.shape} do not broadcast") from None
    if speed.ndim != 1 or speed.size == 0:
        raise ValueError("speed_rpm: must be a scalar or a non-empty 1-D array")
    if not np.all(np.isfinite(speed)) or np.any(speed <= 0):
        raise ValueError("speed_rpm: must be finite and > 0 rev/min")
    if not np.all(np.isfinite(depth)) or np.any(depth < 0):
        raise ValueError("depth_m: must be finite and >= 0 m")
    n_cuts, teeth = speed.size, cutting.teeth
    sensors = _sensors(sensor, n_cuts)
    fz = _per_cut(feed_per_tooth_m, n_cuts, "feed_per_tooth_m")
    if np.any(fz < 0):
        raise ValueError("feed_per_tooth_m: must be >= 0 m")
    runout = np.zeros((n_cuts, teeth)) if runout_m is None else np.asarray(runout_m, dtype=float)
    if runout.shape == (teeth,):
        runout = np.broadcast_to(runout, (n_cuts, teeth))
    if runout.shape != (n_cuts, teeth) or not np.all(np.isfinite(runout)):
        raise ValueError(f"runout_m: must be finite, shape ({teeth},) or ({n_cuts}, {teeth})")
    duration = _per_cut(duration_s, n_cuts, "duration_s")
    if np.any(duration <= 0):
        raise ValueError(f"duration_s: must be > 0 s, got {duration_s!r}")
    step_time, depth_after = math.inf, depth
    if depth_step is not None:
        try:
            step_time = float(depth_step[0])
            depth_after = np.broadcast_to(np.asarray(depth_step[1], dtype=float), (n_cuts,))
        except (TypeError, ValueError, IndexError):
            raise ValueError("depth_step: must be (time_s, depth_after_m) with one depth or one per cut") from None
        if not (math.isfinite(step_time) and np.all(np.isfinite(depth_after)) and np.all(depth_after >= 0)):
            raise ValueError("depth_step: time and depths must be finite, depths >= 0 m")
    tap = np.asarray(tap_n_s, dtype=float)
    if tap.shape != (2,) or not np.all(np.isfinite(tap)):
        raise ValueError("tap_n_s: must be a finite (2,) impulse, N*s")

    tool = structure(modal, cutting.feed_angle_deg, rank_tol)
    st = tool if workpiece is None else combine(tool, structure(workpiece, cutting.feed_angle_deg, rank_tol))
    if np.any(st.lam.real >= 0):
        raise ValueError("modal: every pole must be stable")
    window = engagement(cutting)
    tau = 60.0 / (teeth * speed)
    m = _steps_per_tooth(steps_per_tooth, tau, max(x.sample_rate_hz for x in sensors), window, teeth)
    n_steps = np.ceil(duration / (tau / m) - 1e-9).astype(int)
    if int(n_steps.sum()) > SIMULATION_MAX_STEPS:
        raise ValueError(f"duration_s: {int(n_steps.sum())} steps over the {n_cuts} cuts exceed "
                         f"SIMULATION_MAX_STEPS = {SIMULATION_MAX_STEPS} (fewer cuts, a shorter duration, "
                         "or a lower sensor rate)")
    r = _rotation(cutting.feed_angle_deg)
    run = _integrate(st, tool.lam.size, cutting, tau, m, int(n_steps.max()), depth, depth_after, step_time, fz,
                     runout, tap @ r, nonlinear)
    out = []
    for i in range(n_cuts):
        n = int(n_steps[i]) + 1
        dt = tau[i] / m
        x_tool = run["q_tool"][i, :n] @ r.T  # feed frame -> machine frame
        x_work = None if workpiece is None else run["q_work"][i, :n] @ r.T
        force = run["force"][i, :n] @ r.T
        time_s = np.arange(n) * dt
        relative = x_tool if x_work is None else x_tool - x_work
        sig_t, sig = sensor_signal(sensors[i], time_s, relative, seed=int(noise_seed) + i)
        out.append(MillingSimulation(
            cutting=cutting, speed_rpm=float(speed[i]), depth_m=float(depth[i]),
            depth_after_m=float(depth_after[i]), depth_step_s=step_time, feed_per_tooth_m=float(fz[i]),
            runout_m=tuple(float(v) for v in runout[i]), nonlinear=bool(nonlinear), steps_per_tooth=m,
            time_s=time_s, displacement_m=x_tool, force_n=force, chip_thickness_m=run["chip"][i, :n],
            workpiece_displacement_m=x_work, sensor=sensors[i], signal_time_s=sig_t, signal=sig))
    return tuple(out)


def _sensors(sensor, n) -> tuple:
    if sensor is None:
        return (Sensor(),) * n
    if isinstance(sensor, Sensor):
        return (sensor,) * n
    out = tuple(sensor)
    if len(out) != n or not all(isinstance(x, Sensor) for x in out):
        raise ValueError(f"sensor: must be a Sensor or one Sensor per cut ({n})")
    return out


def _per_cut(value, n, name) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.ndim == 0:
        v = np.full(n, float(v))
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: must be finite, a scalar or one per cut ({n},)")
    return v


def _rotation(feed_angle_deg: float) -> np.ndarray:
    t = math.radians(feed_angle_deg)
    return np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])


def _steps_per_tooth(steps, tau, sample_rate_hz, window, teeth) -> int:
    share = (window[1] - window[0]) / (2 * math.pi / teeth)
    if steps is None:
        fine = math.ceil(float(tau.max()) * sample_rate_hz / STEP_SHARE_OF_SENSOR_PERIOD)
        return int(max(fine, MIN_STEPS_PER_TOOTH, math.ceil(MIN_STEPS_IN_CUT / max(share, 1e-3))))
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 4:
        raise ValueError(f"steps_per_tooth: must be an integer >= 4, got {steps!r}")
    return int(steps)


def _kernels(cutting, m):
    """Per step of one revolution (L = N m steps, tooth-0 angle iΔθ … (i+1)Δθ, θ = 0 at t = 0):
    A0 (L, 2, 2) the average of −(ê_t + kr ê_r) ê_rᵀ over the engaged part (sd_core.step_averages of
    one tooth), U0 (L, 2) that of −(ê_t + kr ê_r) (the runout term), ê_r at the step's middle (L, 2),
    and the engaged part's ends as fractions of the step, lo, hi (L,), with ê_r there (L, 2) each
    (lo = hi = 0.5 where the tooth is out of the cut)."""
    teeth = cutting.teeth
    n_rev = teeth * m
    dtheta = 2 * math.pi / n_rev
    one = dataclasses.replace(cutting, teeth=1)
    a0 = step_averages(0.0, dtheta, n_rev, one)
    enter, leave = engagement(cutting)
    ratio = cutting.kr / cutting.kt

    def prim(phi):  # ∫ (ê_t + kr ê_r) dφ = ê_r − kr ê_t
        return np.stack([np.cos(phi) + ratio * np.sin(phi), np.sin(phi) - ratio * np.cos(phi)], -1)

    start = dtheta * np.arange(n_rev)
    r0 = np.mod(start - enter, 2 * math.pi)
    u0 = np.zeros((n_rev, 2))
    lo_f, hi_f = np.full(n_rev, 0.5), np.full(n_rev, 0.5)
    for shift in (0.0, 2 * math.pi):  # the engaged arc [0, width] and its next turn
        lo = np.clip(r0, shift, shift + leave - enter)
        hi = np.clip(r0 + dtheta, shift, shift + leave - enter)
        seg = hi > lo
        u0[seg] -= prim(hi[seg] + enter) - prim(lo[seg] + enter)
        lo_f[seg], hi_f[seg] = (lo[seg] - r0[seg]) / dtheta, (hi[seg] - r0[seg]) / dtheta
    mid = start + dtheta / 2

    def radial(frac):
        a = start + frac * dtheta
        return np.stack([np.cos(a), np.sin(a)], -1)

    return a0, u0 / dtheta, radial(0.5), lo_f, hi_f, radial(lo_f), radial(hi_f)


def _integrate(st: Structure, n_tool, cutting, tau, m, n_max, depth, depth_after, step_time, fz, runout,
               tap_feed, nonlinear):
    """The time stepping (module docstring), all cuts at once. Returns dict of (B, n_max+1, …) arrays:
    q_tool, q_work (feed frame, m), force (N on the tool, feed frame; the step's mean, at its end) and
    chip (B, n_max+1, N) m, the chip of each tooth at the step's middle (0 out of the cut)."""
    n_cut, teeth = tau.size, cutting.teeth
    n_rev = teeth * m
    a0, u0, er_mid, lo_f, hi_f, er_lo, er_hi = _kernels(cutting, m)
    engaged0 = np.any(a0 != 0, axis=(1, 2)) | np.any(u0 != 0, axis=1)
    cutting_step = np.zeros(m, dtype=bool)  # which steps of a tooth period have a tooth in the cut
    for j in range(teeth):
        cutting_step |= engaged0[j * m:(j + 1) * m]
    dt = tau / m
    lam = st.lam
    x = lam[None, :] * dt[:, None]  # (B, K)
    small = np.abs(x) < 1e-4
    xs = np.where(small, 1.0, x)
    phi0 = dt[:, None] * np.where(small, 1 + x / 2 + x**2 / 6, np.expm1(x) / xs)
    phi1 = dt[:, None] * np.where(small, 0.5 + x / 6 + x**2 / 24, (np.expm1(x) - x) / xs**2)
    p = np.exp(x)
    e0, e1 = phi0 - phi1, phi1
    bt = st.b.T  # (2, K): F @ bt is B F per mode
    ck = st.c * st.kappa[None, :]  # (2, K)
    s1 = np.einsum("pk,bk,kq->bpq", ck, e1, st.b).real  # (B, 2, 2): q(t+Δt) per unit end force
    kt = cutting.kt
    passes = np.arange(1, SURFACE_REVOLUTIONS * teeth + 1)  # k
    pad = passes.size * m + 1  # q history before t = 0 is zero (the surface of an uncut, unvibrated workpiece)
    q = np.zeros((n_cut, pad + n_max + 1, 2))
    force = np.zeros((n_cut, n_max + 1, 2))
    chip = np.zeros((n_cut, n_max + 1, teeth))
    w = np.zeros((n_cut, lam.size), dtype=complex)
    w[:, :n_tool] = (tap_feed @ st.b[:n_tool].T)[None, :]  # an impulse on the tool: w jumps by B I
    q[:, pad] = (w @ ck.T).real
    # with a workpiece, the tool's own part of q (its states come first)
    q_tool = np.zeros((n_cut, n_max + 1, 2)) if n_tool < lam.size else None
    ck_tool = ck[:, :n_tool].T
    if q_tool is not None:
        q_tool[:, 0] = (w[:, :n_tool] @ ck_tool).real
    tooth = np.arange(teeth)
    fz_feed = np.zeros((n_cut, passes.size, 2))
    fz_feed[:, :, 0] = fz[:, None] * passes[None, :]  # k f_z x̂ per cut and pass
    dr = runout[:, :, None] - runout[:, (tooth[:, None] - passes[None, :]) % teeth]  # (B, N, k): r_j − r_{j−k}
    rows = np.arange(n_cut)[:, None]
    lag = passes * m  # q(t − kτ) is kτ/Δt = k m steps back
    p_pow = p[:, None, :] ** np.arange(m + 1)[None, :, None]  # (B, m+1, K): free flight over j steps
    eye = np.eye(2)[None]
    n_change = step_time / dt - 0.5 if math.isfinite(step_time) else np.full(n_cut, np.inf)
    a_before, a_after = depth * kt, depth_after * kt
    n = 0
    while n < n_max:
        if not cutting_step[n % m]:  # free flight to the next step with a tooth in the cut
            span = 1
            while n + span < n_max and span < m and not cutting_step[(n + span) % m]:
                span += 1
            ws = p_pow[:, 1:span + 1] * w[:, None, :]
            q[:, pad + n + 1:pad + n + span + 1] = (ws @ ck.T).real
            if q_tool is not None:
                q_tool[:, n + 1:n + span + 1] = (ws[:, :, :n_tool] @ ck_tool).real
            w = ws[:, -1]
            n += span
            continue
        a_now = np.where(n < n_change, a_before, a_after)  # (B,) a Kt at the step's middle
        idx = (n + tooth * m) % n_rev  # each tooth's step in the revolution tables
        aj, uj, er = a0[idx], u0[idx], er_mid[idx]  # (N, 2, 2), (N, 2), (N, 2)
        i0 = pad + n
        qn = q[:, i0]
        q_pred = 1.5 * qn - 0.5 * q[:, i0 - 1]  # q at the step's middle, extrapolated
        q_lag0, q_lag1 = q[:, i0 - lag], q[:, i0 + 1 - lag]  # (B, k, 2) at both step ends, k passes back
        chip_k = ((q_pred[:, None, :] - 0.5 * (q_lag0 + q_lag1) + fz_feed) @ er.T).transpose(0, 2, 1) + dr
        if nonlinear:
            best = np.argmin(chip_k, axis=2)  # (B, N): the pass whose surface this tooth meets
            h = chip_k[rows, tooth[None, :], best]
            # the share of the engaged part where the chip is positive, the chip taken linear between
            # its ends: the force then depends continuously on the motion (a tooth grazing the surface
            # does not switch on and off from step to step)
            lo, hi = lo_f[idx], hi_f[idx]  # (N,)
            q_next = 2 * qn - q[:, i0 - 1]
            l0, l1 = q_lag0[rows, best], q_lag1[rows, best]  # (B, N, 2)
            base = fz_feed[rows, best] + qn[:, None, :] - l0  # (B, N, 2): the chip vector at the step start
            slope = (q_next - qn)[:, None, :] - (l1 - l0)  # its change over the step
            rho_b = dr[rows, tooth[None, :], best]
            h_lo = ((base + lo[None, :, None] * slope) * er_lo[idx][None]).sum(-1) + rho_b
            h_hi = ((base + hi[None, :, None] * slope) * er_hi[idx][None]).sum(-1) + rho_b
            with np.errstate(divide="ignore", invalid="ignore"):
                share = np.where((h_lo > 0) & (h_hi > 0), 1.0, np.where(
                    (h_lo <= 0) & (h_hi <= 0), 0.0, np.maximum(h_lo, h_hi) / np.abs(h_lo - h_hi)))
            actf = np.where(engaged0[idx][None, :], np.nan_to_num(share), 0.0)
            act = actf > 0
        else:
            best = np.zeros((n_cut, teeth), dtype=int)
            h = chip_k[:, :, 0]
            act = np.broadcast_to(engaged0[idx][None, :], (n_cut, teeth))
            actf = act.astype(float)
        chip[:, n + 1] = np.where(act, np.maximum(h, 0.0), 0.0)
        a_act = (actf @ aj.reshape(teeth, 4)).reshape(n_cut, 2, 2)
        kernel = aj.transpose(0, 2, 1).reshape(2 * teeth, 2)  # Σ_j A_j v_j as one product
        const = fz_feed[rows, best]  # (B, N, 2): k f_z x̂ of each tooth's pass
        run_term = (actf * dr[rows, tooth[None, :], best]) @ uj
        g0 = ((const - q_lag0[rows, best]) * actf[:, :, None]).reshape(n_cut, -1) @ kernel + run_term
        g1 = ((const - q_lag1[rows, best]) * actf[:, :, None]).reshape(n_cut, -1) @ kernel + run_term
        f0 = a_now[:, None] * ((a_act @ qn[:, :, None])[:, :, 0] + g0)
        f1_known = a_now[:, None] * g1
        w_pre = p * w + e0 * (f0 @ bt) + e1 * (f1_known @ bt)
        q_new = _solve2(eye - a_now[:, None, None] * (s1 @ a_act), (w_pre @ ck.T).real)
        f_new = a_now[:, None] * (a_act @ q_new[:, :, None])[:, :, 0]
        w = w_pre + e1 * (f_new @ bt)
        q[:, i0 + 1] = q_new
        force[:, n + 1] = 0.5 * (f0 + f1_known + f_new)
        if q_tool is not None:
            q_tool[:, n + 1] = (w[:, :n_tool] @ ck_tool).real
        n += 1
    q_rel = q[:, pad:]
    if q_tool is None:
        return {"q_tool": q_rel, "q_work": None, "force": force, "chip": chip}
    return {"q_tool": q_tool, "q_work": q_tool - q_rel, "force": force, "chip": chip}


def _solve2(a, b):
    """x with a x = b for (B, 2, 2) and (B, 2) (closed-form 2×2 inverse)."""
    a00, a01, a10, a11 = a[:, 0, 0], a[:, 0, 1], a[:, 1, 0], a[:, 1, 1]
    out = np.empty_like(b)
    det = a00 * a11 - a01 * a10
    out[:, 0] = (a11 * b[:, 0] - a01 * b[:, 1]) / det
    out[:, 1] = (a00 * b[:, 1] - a10 * b[:, 0]) / det
    return out
