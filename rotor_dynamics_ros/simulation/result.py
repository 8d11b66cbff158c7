"""The result of one simulated cut (milling.py): the tool-tip vibration, the cutting force, the chips and
the sensor's signal, with its figure and its files."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

import numpy as np

from ..io import figures
from .sensors import Sensor

CSV_COLUMNS = ("time_s", "x_m", "y_m", "fx_n", "fy_n")


@dataclass(frozen=True)
class MillingSimulation:
    """One simulated cut. Machine (FRF) frame, SI units.

    time_s (n,): the simulation's steps, Δt = τ / steps_per_tooth, τ = 60 / (N speed_rpm);
    displacement_m (n, 2): tool tip (x, y); workpiece_displacement_m (n, 2) or None (rigid workpiece);
    force_n (n, 2): cutting force on the tool, the mean over the step that ends at time_s (row 0: 0);
    chip_thickness_m (n, N): each tooth's chip at the middle of that step, 0 out of the cut;
    signal_time_s (n_s,), signal (n_s, channels): what `sensor` records (sensor.unit), on its clock.
    The cut: cutting (CuttingConditions), speed_rpm, depth_m (axial, m; depth_after_m from
    depth_step_s on), feed_per_tooth_m, runout_m (per tooth), nonlinear (teeth leave the cut).
    """

    cutting: object
    speed_rpm: float
    depth_m: float
    depth_after_m: float
    depth_step_s: float
    feed_per_tooth_m: float
    runout_m: tuple
    nonlinear: bool
    steps_per_tooth: int
    time_s: np.ndarray = field(repr=False)
    displacement_m: np.ndarray = field(repr=False)
    force_n: np.ndarray = field(repr=False)
    chip_thickness_m: np.ndarray = field(repr=False)
    workpiece_displacement_m: np.ndarray | None = field(repr=False)
    sensor: Sensor = field(repr=False)
    signal_time_s: np.ndarray = field(repr=False)
    signal: np.ndarray = field(repr=False)

    @property
    def teeth(self) -> int:
        return self.cutting.teeth

    @property
    def tooth_period_s(self) -> float:
        """τ = 60 / (N n), s."""
        return 60.0 / (self.teeth * self.speed_rpm)

    @property
    def tooth_frequency_hz(self) -> float:
        return 1.0 / self.tooth_period_s

    @property
    def sample_rate_hz(self) -> float:
        return self.sensor.sample_rate_hz

    def depth_at(self, time_s) -> np.ndarray:
        """The axial depth (m) in force at time_s (any shape)."""
        return np.where(np.asarray(time_s) < self.depth_step_s, self.depth_m, self.depth_after_m)

    def amplitude_per_period(self) -> np.ndarray:
        """Largest |displacement| (m) in each whole tooth period, (periods,): its log slope is the
        growth per period of a linear cut (the Floquet multiplier's modulus)."""
        m = self.steps_per_tooth
        k = (self.time_s.size - 1) // m
        mag = np.linalg.norm(self.displacement_m[1:1 + k * m], axis=1).reshape(k, m)
        return mag.max(axis=1)

    def metadata(self) -> dict:
        """The cut's settings as plain JSON-able values."""
        c = self.cutting
        return {"speed_rpm": self.speed_rpm, "depth_m": self.depth_m, "depth_after_m": self.depth_after_m,
                "depth_step_s": self.depth_step_s if math.isfinite(self.depth_step_s) else None,
                "feed_per_tooth_m": self.feed_per_tooth_m, "runout_m": list(self.runout_m),
                "nonlinear": self.nonlinear, "steps_per_tooth": self.steps_per_tooth,
                "teeth": c.teeth, "diameter_m": c.diameter, "radial_depth_m": c.radial_depth,
                "milling": c.milling, "kt_pa": c.kt, "kr_pa": c.kr, "feed_angle_deg": c.feed_angle_deg,
                "sensor": {"kind": self.sensor.kind, "unit": self.sensor.unit,
                           "sample_rate_hz": self.sensor.sample_rate_hz,
                           "directions_deg": list(self.sensor.directions_deg), "noise_rms": self.sensor.noise_rms}}

    # ---------------------------------------------------------------- figure and files
    def plot(self, axes=None):
        """Tool-tip displacement (µm), force (N) and the sensor's signal over time, and the signal's
        spectrum with the tooth-passing harmonics marked; axes: 4 matplotlib axes or None (a new figure).
        Returns the axes."""
        return figures.draw_milling(self, axes)

    def to_csv(self, path) -> None:
        """The simulation's steps as CSV (CSV_COLUMNS: s, m, m, N, N), the settings in a comment line."""
        cols = np.column_stack([self.time_s, self.displacement_m, self.force_n])
        header = "# " + json.dumps(self.metadata()) + "\n" + ",".join(CSV_COLUMNS)
        np.savetxt(path, cols, delimiter=",", header=header, comments="", fmt="%.10g")

    def to_npz(self, path) -> None:
        """Every array (the field names) and the settings (JSON string `metadata`)."""
        arrays = {k: getattr(self, k) for k in ("time_s", "displacement_m", "force_n", "chip_thickness_m",
                                                "signal_time_s", "signal")}
        if self.workpiece_displacement_m is not None:
            arrays["workpiece_displacement_m"] = self.workpiece_displacement_m
        np.savez(path, metadata=np.str_(json.dumps(self.metadata())), **arrays)

    def to_wav(self, path) -> None:
        """The sensor's signal as a WAV file (32-bit float, one channel per sensor direction, scaled to
        peak 1), to listen to: chatter is audible as a tone that is not the tooth-passing one."""
        from scipy.io import wavfile

        peak = float(np.abs(self.signal).max()) or 1.0
        wavfile.write(path, int(round(self.sample_rate_hz)), (self.signal / peak).astype(np.float32))
