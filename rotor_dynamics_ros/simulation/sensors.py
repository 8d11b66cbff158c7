"""What a sensor on the machine would record of a simulated cut: an accelerometer, a microphone or a
displacement probe, sampled on its own clock with white noise.

The model (simple on purpose, and the same for every kind):
1. The tool-tip displacement relative to the workpiece, x(t) (machine frame, on the simulation's step),
   is projected on each measuring direction n̂_i (the channels): s_i = n̂_i · x.
2. Differentiated on the step by central differences: displacement (m) as is; accelerometer (m/s²) the
   second derivative; microphone (Pa) the sound pressure of a small vibrating surface in a baffle, a
   piston of area S = π a² (Rayleigh's integral at low frequency, Kinsler et al., Fundamentals of
   Acoustics): p(t) = ρ S s̈(t − r/c) / (2π r), with ρ = 1.2 kg/m³ and c = 343 m/s for air, a the
   radiating surface's radius and r the distance (the sound arrives r/c later).
3. Low-passed as an alias-free converter does (a delta-sigma DAQ: flat to 0.45 fs, 100 dB down from
   0.55 fs): an elliptic filter flat (0.01 dB) to bandwidth_hz and ALIAS_REJECTION_DB down from
   STOPBAND_SHARE × fs, run forward and backward (no phase shift), then interpolated onto the sensor's clock t_k = k / fs (a quintic
   spline: its error falls as (ωΔt)⁶, under 1e-5 at the band edge; a linear one's error beat with the
   two clocks' offset and showed as tones beside the strong high harmonics of an accelerometer).
4. White Gaussian noise of noise_rms (the sensor's unit) added to each channel.
The tool-tip placement is an idealization (a real accelerometer sits on the spindle housing, and sees
the tool through another FRF); the detector only needs the frequencies and growth, which both keep.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SENSOR_KINDS = ("accelerometer", "microphone", "displacement")
UNITS = {"accelerometer": "m/s^2", "microphone": "Pa", "displacement": "m"}
AIR_DENSITY = 1.2  # kg/m³
SOUND_SPEED = 343.0  # m/s
BANDWIDTH_SHARE = 0.4  # default bandwidth as a share of the sample rate (below Nyquist, 0.5)
# The anti-alias filter rejects by ALIAS_REJECTION_DB from STOPBAND_SHARE x fs: what lies above folds
# to below (1 - STOPBAND_SHARE) fs = 0.45 fs, outside the default band (0.4 fs) only up to there.
STOPBAND_SHARE = 0.55
ALIAS_REJECTION_DB = 100.0


@dataclass(frozen=True)
class Sensor:
    """kind: one of SENSOR_KINDS; sample_rate_hz: fs (Hz); directions_deg: measuring directions in the
    machine x-y plane from +x (deg), one channel each; noise_rms: white noise per channel (unit);
    bandwidth_hz: the anti-alias filter's flat band (default 0.4 fs; below 0.55 fs, where it stops); distance_m, radiator_radius_m: the
    microphone's distance r and the radiating surface's radius a (m)."""

    kind: str = "accelerometer"
    sample_rate_hz: float = 20000.0
    directions_deg: tuple = (0.0, 90.0)
    noise_rms: float = 0.0
    bandwidth_hz: float | None = None
    distance_m: float = 0.5
    radiator_radius_m: float = 0.05

    def __post_init__(self):
        if self.kind not in SENSOR_KINDS:
            raise ValueError(f"sensor.kind: must be one of {', '.join(SENSOR_KINDS)}, got {self.kind!r}")
        fs = self.sample_rate_hz
        if not (isinstance(fs, (int, float)) and 100.0 <= fs <= 1e6):
            raise ValueError(f"sensor.sample_rate_hz: must be in [100, 1e6] Hz, got {fs!r}")
        dirs = tuple(float(d) for d in np.atleast_1d(self.directions_deg))
        if not dirs or len(dirs) > 8 or not all(math.isfinite(d) for d in dirs):
            raise ValueError("sensor.directions_deg: 1 to 8 finite directions, deg")
        object.__setattr__(self, "directions_deg", dirs)
        if not (math.isfinite(self.noise_rms) and self.noise_rms >= 0):
            raise ValueError(f"sensor.noise_rms: must be finite and >= 0, got {self.noise_rms!r}")
        bw = self.bandwidth_hz
        if bw is not None and not (0 < bw < STOPBAND_SHARE * fs * 0.98):
            raise ValueError(f"sensor.bandwidth_hz: must be in (0, 0.54 fs), got {bw!r}")
        for name in ("distance_m", "radiator_radius_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"sensor.{name}: must be > 0 m, got {v!r}")

    @property
    def unit(self) -> str:
        return UNITS[self.kind]

    @property
    def channels(self) -> int:
        return len(self.directions_deg)

    @property
    def band_hz(self) -> float:
        return self.bandwidth_hz if self.bandwidth_hz is not None else BANDWIDTH_SHARE * self.sample_rate_hz


def sensor_signal(sensor: Sensor, time_s, displacement_m, seed: int = 0):
    """(t (n_s,) s, signal (n_s, channels) in sensor.unit) of a displacement (n, 2) m on the uniform
    step time_s (n,) (module docstring)."""
    from scipy.interpolate import make_interp_spline
    from scipy.signal import ellip, ellipord, sosfiltfilt

    t = np.asarray(time_s, dtype=float)
    x = np.asarray(displacement_m, dtype=float)
    dt = t[1] - t[0]
    ang = np.radians(np.asarray(sensor.directions_deg))
    s = x @ np.stack([np.cos(ang), np.sin(ang)])  # (n, channels)
    delay = 0.0
    if sensor.kind in ("accelerometer", "microphone"):
        s = _second_derivative(s, dt)
    if sensor.kind == "microphone":
        s = s * AIR_DENSITY * math.pi * sensor.radiator_radius_m**2 / (2 * math.pi * sensor.distance_m)
        delay = sensor.distance_m / SOUND_SPEED
    nyquist = 0.5 / dt
    stop = STOPBAND_SHARE * sensor.sample_rate_hz
    if stop < 0.95 * nyquist and s.shape[0] > 30:
        # each pass half the attenuation: forward and backward give ≥ ALIAS_REJECTION_DB and no phase
        order, wn = ellipord(sensor.band_hz / nyquist, stop / nyquist, 0.01, ALIAS_REJECTION_DB / 2)
        sos = ellip(order, 0.01, ALIAS_REJECTION_DB / 2, wn, output="sos")
        s = sosfiltfilt(sos, s, axis=0)
    n_s = int(math.floor(t[-1] * sensor.sample_rate_hz + 1e-9)) + 1
    ts = np.arange(n_s) / sensor.sample_rate_hz
    at = ts - delay
    out = np.zeros((ts.size, s.shape[1]))
    inside = at >= t[0]  # before the sound arrives: silence
    out[inside] = make_interp_spline(t, s, k=5, axis=0)(np.minimum(at[inside], t[-1]))
    if sensor.noise_rms > 0:
        out = out + sensor.noise_rms * np.random.default_rng(seed).standard_normal(out.shape)
    return ts, out.reshape(ts.size, sensor.channels)


def _second_derivative(s, dt):
    out = np.empty_like(s)
    out[1:-1] = (s[2:] - 2 * s[1:-1] + s[:-2]) / dt**2
    out[0], out[-1] = out[1], out[-2]
    return out
