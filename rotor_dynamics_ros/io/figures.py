"""Figures of the results, drawn on matplotlib axes the caller may pass in (matplotlib is imported only
when a figure is drawn). The result objects' ``plot`` methods and the command line use these."""
from __future__ import annotations

import numpy as np

FRF_ENTRIES = (("Hxx", 0, 0), ("Hyy", 1, 1), ("Hxy", 0, 1), ("Hyx", 1, 0))


def _pyplot():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline") \
            and not _has_display():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has_display() -> bool:
    import os

    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def new_axes(rows: int = 1, figsize=(8, 6), sharex=True):
    """A new figure with ``rows`` axes stacked vertically; returns (figure, axes tuple)."""
    plt = _pyplot()
    fig, axes = plt.subplots(rows, 1, sharex=sharex, figsize=figsize, squeeze=False)
    return fig, tuple(axes[:, 0])


def save(fig, path, dpi: int = 110) -> None:
    """Write ``fig`` to ``path`` (format from the extension) and release it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def draw_frf(frequency_hz, H, ax=None, *, entries=None, label: str = "", title: str = "", **style):
    """|H| (log scale, m/N) and phase (deg) of the entries of H (n, 2, 2) over frequency_hz (n,).

    ax: a pair (magnitude axes, phase axes), or None for a new figure; entries: names among Hxx, Hyy,
    Hxy, Hyx (default all four; absent entries of a measurement are skipped by the caller).
    Returns the pair of axes.
    """
    if ax is None:
        _, ax = new_axes(2)
    ax_mag, ax_ph = ax
    f = np.asarray(frequency_hz, dtype=float)
    H = np.asarray(H)
    for name, i, j in FRF_ENTRIES:
        if entries is not None and name not in entries:
            continue
        text = f"{label} {name}".strip()
        ax_mag.semilogy(f, np.abs(H[:, i, j]), label=text, **style)
        ax_ph.plot(f, np.degrees(np.angle(H[:, i, j])), label=text, **style)
    ax_mag.set_ylabel("|H| (m/N)")
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_xlabel("frequency (Hz)")
    ax_mag.legend(fontsize="small")
    if title:
        ax_mag.set_title(title)
    return ax


def draw_campbell(campbell, ax=None, title: str = ""):
    """Natural frequency (Hz) against speed (rpm), marked forward / backward / planar whirl."""
    if ax is None:
        _, (ax,) = new_axes(1)
    c = campbell
    style = {"forward": ("tab:red", "^"), "backward": ("tab:blue", "v"), "planar": ("tab:gray", "o")}
    for label, (color, marker) in style.items():
        mask = c.whirl == label
        s = np.broadcast_to(c.speed_rpm[:, None], c.frequency_hz.shape)[mask]
        ax.scatter(s, c.frequency_hz[mask], c=color, marker=marker, s=14, label=label)
    for j in range(c.frequency_hz.shape[1]):
        ax.plot(c.speed_rpm, c.frequency_hz[:, j], color="0.8", lw=0.8, zorder=0)
    ax.set_xlabel("spindle speed (rpm)")
    ax.set_ylabel("natural frequency (Hz)")
    if title:
        ax.set_title(title)
    ax.legend()
    return ax


def draw_lobes(lobes, ax=None, *, speed_range=None, depth_top=None, **style):
    """The individual lobes of a ZOA solution: depth (mm) against speed (rpm), thin grey by default."""
    if ax is None:
        _, (ax,) = new_axes(1, figsize=(9, 5))
    style = {"color": "0.75", "lw": 0.6, **style}
    lo, hi = speed_range if speed_range is not None else (-np.inf, np.inf)
    top = np.inf if depth_top is None else depth_top
    for k in range(lobes.lobe_index.size):
        for b in range(2):
            n = lobes.speed_rpm[k, b]
            a = np.where((n >= lo) & (n <= hi) & (lobes.depth_limit_m[b] < top), lobes.depth_limit_m[b], np.nan)
            if np.any(np.isfinite(a)):
                ax.plot(n, a * 1e3, **style)
    return ax


def draw_boundary(boundary, ax=None, *, label: str = "boundary", title: str = "", **style):
    """A stability boundary: the critical depth (mm) against speed (rpm)."""
    if ax is None:
        _, (ax,) = new_axes(1, figsize=(9, 5))
    s = np.asarray(boundary.speed_rpm)
    d = np.asarray(boundary.depth_limit_m)
    ax.plot(s, d * 1e3, label=label, **{"lw": 1.8, **style})
    ax.set_xlim(s[0], s[-1])
    ax.set_ylim(bottom=0)
    ax.set_xlabel("spindle speed (rpm)")
    ax.set_ylabel("axial depth limit (mm)")
    if title:
        ax.set_title(title)
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    return ax


def draw_band(speed_rpm, low_m, high_m, ax=None, *, label: str = "band", **style):
    """A band of critical depths (mm) against speed (rpm), shaded between low_m and high_m (s,) m
    (an infinite edge is clipped to the axes' top)."""
    if ax is None:
        _, (ax,) = new_axes(1, figsize=(9, 5))
    s = np.asarray(speed_rpm, dtype=float)
    lo, hi = (np.asarray(d, dtype=float) * 1e3 for d in (low_m, high_m))
    finite = hi[np.isfinite(hi)]
    top = 10 * float(finite.max()) if finite.size else 1.0
    ax.fill_between(s, np.minimum(lo, top), np.minimum(hi, top), label=label,
                    **{"color": "C1", "alpha": 0.3, "lw": 0, **style})
    ax.set_xlim(s[0], s[-1])
    ax.legend(loc="upper left")
    return ax


def draw_milling(sim, axes=None):
    """A simulated cut (simulation/result.py): tool-tip displacement (µm), cutting force (N) and the
    sensor's signal against time (s), and the signal's amplitude spectrum with the tooth-passing
    harmonics (dashed) and their halves (dotted) marked. axes: 4 axes or None (a new figure)."""
    if axes is None:
        _, axes = new_axes(4, figsize=(9, 10), sharex=False)
        for ax in axes[1:3]:
            ax.sharex(axes[0])
    ax_x, ax_f, ax_s, ax_p = axes
    t = sim.time_s
    for i, name in enumerate("xy"):
        ax_x.plot(t, sim.displacement_m[:, i] * 1e6, lw=0.6, label=name)
        ax_f.plot(t, sim.force_n[:, i], lw=0.6, label=f"F{name}")
    ax_x.set_ylabel("tool tip (µm)")
    ax_f.set_ylabel("force (N)")
    for i, d in enumerate(sim.sensor.directions_deg):
        ax_s.plot(sim.signal_time_s, sim.signal[:, i], lw=0.5, label=f"{d:g}°")
    ax_s.set_ylabel(f"{sim.sensor.kind} ({sim.sensor.unit})")
    ax_s.set_xlabel("time (s)")
    for ax in (ax_x, ax_f, ax_s):
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(alpha=0.3)
    s = sim.signal - sim.signal.mean(axis=0)
    win = np.hanning(s.shape[0])[:, None]
    spec = np.abs(np.fft.rfft(s * win, axis=0)).sum(axis=1) * 2 / win.sum()
    f = np.fft.rfftfreq(s.shape[0], 1.0 / sim.sample_rate_hz)
    ax_p.semilogy(f, np.maximum(spec, 1e-300), lw=0.6, color="k")
    ft = sim.tooth_frequency_hz
    for k in range(1, int(f[-1] / ft) + 1):
        ax_p.axvline(k * ft, color="tab:blue", ls="--", lw=0.5)
        ax_p.axvline((k - 0.5) * ft, color="tab:orange", ls=":", lw=0.5)
    ax_p.set_xlabel("frequency (Hz)")
    ax_p.set_ylabel(f"amplitude ({sim.sensor.unit})")
    ax_p.set_title(f"{sim.speed_rpm:g} rpm, depth {sim.depth_m * 1e3:.3g} mm; tooth passing {ft:.1f} Hz", fontsize="small")
    return axes
