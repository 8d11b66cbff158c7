"""Tool-tip FRF as a function of the bearings alone: the free–free rotor reduced to its bearing DOFs.

Structural modifications commute with receptance couplings (Özşahin et al. 2014, eqs. 73–79 after
eqs. 64–72), so the supported tool-tip receptance is one modification of the *free–free* receptance
of the whole rotor (spindle pieces + holder + tool, joints included) on the DOFs b the bearings act
on (eq. 77 with b = every bearing DOF):

    R_tt' = R_tt − R_tb (I + D R_bb)⁻¹ D R_bt,        D = K + iωC of all bearings on b.

R_tt, R_tb, R_bb do not depend on the bearings. They are computed once per (tool, speed, frequency
grid) by the same chain as ``Assembly`` (the bearing DOFs carried as retained DOFs through every
coupling, nothing modified), after which a new set of bearings costs one K×K solve per frequency
(K = 4 for translational bearings at two stations) instead of re-coupling every segment.

Reached as ``Assembly.bearing_reduction(tool, speed_rpm, frequency_hz)``; the calibration
(rotor_dynamics_ros/calibration) fits bearing values through it.
"""
from __future__ import annotations

import copy

import numpy as np

from ..beam import RPM_TO_RAD_S, prepare_sections, section_of
from ..numerics.batched import solve
from .bearings import bearing_whirl_stiffness_t
from ..numerics.scratch import scratch
from .family.chain_step import ChainState, as16, couple_step
from .joints import joint_compliance_t
from .family.family_coupling import family_transform

__all__ = ["BearingReduction", "GrowingReduction"]

_ROTATIONAL = ("k_theta_x", "k_theta_y", "c_theta_x", "c_theta_y")


def _joint_compliance(joint, f):
    """(ct, cr), each (n,): the isotropic joint's translational and rotational compliance 1/(k + iωc)."""
    C = joint_compliance_t(joint, f)
    return C[0, 0], C[1, 1]


class BearingReduction:
    """Free–free receptances of the rotor with ``tool`` among its tool tip (U of both whirl
    families) and the bearing DOFs, at one speed on one grid f > 0 (n,) Hz.

    ``assembly``: an Assembly of the model whose segment and station layout (and private chain
    helpers) the reduction uses; ``Assembly.bearing_reduction`` passes a cacheless one. (It takes
    the instance rather than the model so that this module never imports assembly.py, which
    imports it.)

    ``rotational``: also carry the Ψ DOFs at the bearing stations (needed when any bearing has, or
    a fit will give it, rotational stiffness or damping); by default only if the model's bearings
    have any. ``tip_frf(bearings)`` -> (n, 2, 2) m/N for bearings at the same positions.
    """

    def __init__(self, assembly, tool, speed_rpm: float, frequency_hz, method: str = "analytical",
                 rotational: bool | None = None):
        asm, model = assembly, assembly.model
        tool = asm._tool(tool)
        f = np.array(frequency_hz, dtype=float)
        if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise ValueError("frequency_hz: must be a non-empty 1-D array of finite frequencies > 0 Hz "
                             "(free–free receptances are singular at 0 Hz)")
        asm._method(method)
        if rotational is None:
            rotational = any(getattr(b, k) != 0 for b in model.bearings for k in _ROTATIONAL)
        self.model, self.tool, self.method = model, tool, method
        self.speed_rpm = float(speed_rpm)
        self.frequency_hz = f
        self.n = n = f.size
        self._omega = 1j * 2.0 * np.pi * f  # iω
        self._names = [[b.name for b in st] for st in asm._stations]
        self._positions = {b.name: b.position for b in model.bearings}
        locals_ = (0, 1) if rotational else (0,)
        keys = [(s, l) for s, st in enumerate(asm._stations) if st for l in locals_]
        self._build_chain(asm, tool, keys)
        # the transform of the tip's (U, U) family entries to station (ux, uy), as family_coupling._h_map
        T, Ti = family_transform(np.sign(self.speed_rpm))
        u = [0, 2]
        self._hmap = np.kron(Ti[np.ix_(u, u)], T[np.ix_(u, u)].T)

    def _build_chain(self, asm, tool, keys):
        """The spindle_chain.chain_free_end loop with every bearing DOF retained and none modified,
        continued through the tool's segments (coupled at the holder end through tool.joint)."""
        model, f, n, speed, method = self.model, self.frequency_hz, self.n, self.speed_rpm, self.method
        pieces = (*asm._pieces, *model.holder_segments, *tool.segments)
        joints = {}
        if model.holder_joint is not None and model.holder_segments:
            joints[len(asm._pieces)] = _joint_compliance(model.holder_joint, f)
        if tool.joint is not None:
            joints[len(asm._pieces) + len(model.holder_segments)] = _joint_compliance(tool.joint, f)
        prepare_sections([section_of(p, asm._material(p)) for p in pieces], 2.0 * np.pi * f,
                         speed * RPM_TO_RAD_S, method)
        N, K = 2 * n, len(keys)
        grid = asm._grid_key(f)
        buf = scratch("assembly-segment", (32 * n,))
        rows = lambda i: asm._family_rows(pieces[i], f, speed, method, buf, grid)  # noqa: E731
        K0 = K + 2  # the first piece's end 1 takes two rows' worth before the drop
        st = ChainState(N, K0, rows=np.empty((3 + 2 * K0 + K0 * (K0 + 1) // 2, N), dtype=complex))
        h = rows(0)
        st.start(as16(h))
        st.drop({key for key in keys if key[0] == 0})
        ws = scratch("chain-work", (11 + 2 * max(1, K), N))
        for s in range(1, len(pieces) + 1):
            if s > 1:
                cj = joints.get(s - 1)
                couple_step(st, rows(s - 1), None if cj is None else tuple(np.concatenate([c, c]) for c in cj), ws)
            for l in sorted(l for (s2, l) in keys if s2 == s and s < len(asm._stations)):
                st.retain((s, l), (st.E(l, 0), st.E(l, 1)), [c[l] for c in st.c], st.E(l, l))
        # family-coordinate DOF i of station s: family i // 2, local DOF i % 2 (0 = U, 1 = Ψ)
        order = [(s, 2 * fam + l) for fam in (0, 1) for (s, l) in st.keys]
        self._index = {key: a for a, key in enumerate(order)}
        Kf = len(order)
        pos = {key: k for k, key in enumerate(st.keys)}
        half = lambda fam: slice(fam * n, (fam + 1) * n)  # noqa: E731
        # frequency last; the free–free rotor is family-diagonal, so entries between families are 0
        self._P = np.zeros((Kf, Kf, n), dtype=complex)  # R_bb
        self._C = np.zeros((Kf, 2, n), dtype=complex)   # R_bt to the tip's U of each family
        for a, (sa, ia) in enumerate(order):
            fam, ka = ia // 2, pos[(sa, ia % 2)]
            for b, (sb, ib) in enumerate(order):
                if ib // 2 == fam:
                    self._P[a, b] = st.p[ka][pos[(sb, ib % 2)]][half(fam)]
            self._C[a, fam] = st.c[ka][0][half(fam)]
        self._E = np.zeros((2, 2, n), dtype=complex)  # R_tt (U, U) per family
        for fam in (0, 1):
            self._E[fam, fam] = st.E(0, 0)[half(fam)]
        fam_of = [i // 2 for _, i in order]
        self._p_cols = [[c for c in range(Kf) if fam_of[c] == fam_of[b]] for b in range(Kf)]
        self._c_cols = [[fam_of[b]] for b in range(Kf)]
        self._c_rows = [[a for a in range(Kf) if fam_of[a] == t] for t in range(2)]

    @property
    def dofs(self) -> int:
        """K: bearing DOFs carried (both families)."""
        return self._P.shape[0]

    def stiffness(self, bearings):
        """Dynamic stiffness of ``bearings`` (model.Bearing, same names and positions as the
        model's) on the carried DOFs in family coordinates, frequency last: {(a, b): (n,) row}
        of its nonzero entries."""
        by_name = {b.name: b for b in bearings}
        if set(by_name) != set(self._positions):
            raise ValueError(f"bearings: must be {sorted(self._positions)} (the reduction's), got {sorted(by_name)}")
        D = {}
        for s, names in enumerate(self._names):
            if not names:
                continue
            st = [by_name[nm] for nm in names]
            for b in st:
                if b.position != self._positions[b.name]:
                    raise ValueError(f"bearings[{b.name!r}].position: changed from {self._positions[b.name]!r}; "
                                     f"a reduction holds for fixed positions")
            # K and C in family coordinates from D at ω = 0 and ω = 1 rad/s (D = K + iωC), then
            # only the nonzero entries are formed over the grid
            D01, idx = bearing_whirl_stiffness_t(st, _OMEGA_01_HZ, self.speed_rpm)
            kw, cw = D01[:, :, 0], (D01[:, :, 1] - D01[:, :, 0]) / 1j
            try:
                at = [self._index[(s, i)] for i in idx]
            except KeyError:
                raise ValueError(f"bearings {names}: rotational terms need a reduction built with "
                                 f"rotational=True") from None
            for x, a in enumerate(at):
                for y, b in enumerate(at):
                    if kw[x, y] != 0 or cw[x, y] != 0:
                        D[a, b] = kw[x, y] + cw[x, y] * self._omega
        return D

    def tip_frf(self, bearings) -> np.ndarray:
        """(n, 2, 2) tool-tip receptance m/N (H[:, i, j] displacement i per force j) with these
        bearings: eq. 77 on the free–free rotor, R_tt − R_tb (I + D R_bb)⁻¹ D R_bt."""
        D = self.stiffness(bearings)
        K, n = self.dofs, self.n
        A = np.zeros((K, K, n), dtype=complex)  # I + D R_bb, frequency last (batched.py layout)
        B = np.zeros((K, 2, n), dtype=complex)  # D R_bt
        for (a, b), d in D.items():
            for c in self._p_cols[b]:
                A[a, c] += d * self._P[b, c]
            for t in self._c_cols[b]:
                B[a, t] += d * self._C[b, t]
        for a in range(K):
            A[a, a] += 1.0
        X = solve(A, B)
        Hw = self._E.copy()  # (2, 2, n): the families' tip U
        for t in range(2):
            for u in range(2):
                for a in self._c_rows[t]:
                    Hw[t, u] -= self._C[a, t] * X[a, u]
        u = np.stack([Hw[0, 0], Hw[0, 1], Hw[1, 0], Hw[1, 1]], axis=1)
        return (u @ self._hmap.T).reshape(n, 2, 2)


    def _merged(self, other: "BearingReduction") -> "BearingReduction":
        """A reduction over the frequencies of both (same rotor, speed, tool), sorted."""
        f = np.concatenate([self.frequency_hz, other.frequency_hz])
        order = np.argsort(f, kind="stable")
        out = copy.copy(self)
        out.frequency_hz, out.n = f[order], f.size
        for name in ("_omega", "_P", "_C", "_E"):
            setattr(out, name, np.concatenate([getattr(self, name), getattr(other, name)], axis=-1)[..., order])
        return out

    def _rows(self, index) -> "BearingReduction":
        """The reduction at frequency_hz[index] only."""
        out = copy.copy(self)
        out.frequency_hz, out.n = self.frequency_hz[index], len(index)
        for name in ("_omega", "_P", "_C", "_E"):
            setattr(out, name, getattr(self, name)[..., index])
        return out


class GrowingReduction:
    """A BearingReduction at one speed over whatever frequencies are asked for: the bearing-free
    part at a frequency is computed once (one chain for the new frequencies of a call) and kept.
    For many bearing sets on overlapping grids, such as the samples of a parameter band, each with
    its own lobe refinement (whose added frequencies are midpoints of the same base grid, so they
    recur from sample to sample). ``tip_frf(bearings, frequency_hz)`` -> (n, 2, 2) m/N."""

    def __init__(self, assembly, tool, speed_rpm: float, method: str = "analytical", rotational: bool | None = None):
        self._args = (assembly, tool, float(speed_rpm), method, rotational)
        self._red = None

    @property
    def size(self) -> int:
        """Frequencies held."""
        return 0 if self._red is None else self._red.n

    def tip_frf(self, bearings, frequency_hz) -> np.ndarray:
        f = np.asarray(frequency_hz, dtype=float)
        have = np.empty(0) if self._red is None else self._red.frequency_hz
        new = np.setdiff1d(f, have)
        if new.size:
            asm, tool, speed, method, rotational = self._args
            add = BearingReduction(asm, tool, speed, new, method, rotational)
            self._red = add if self._red is None else self._red._merged(add)
        return self._red._rows(np.searchsorted(self._red.frequency_hz, f)).tip_frf(bearings)


_OMEGA_01_HZ = np.array([0.0, 1.0 / (2.0 * np.pi)])  # ω = 0 and 1 rad/s
