"""Every input limit of the package, each with its value and its reason, in one place.

Hostile or careless input (a ToolChange from any process on the DDS domain, a model or FRF file from a
user or another tool) must get a clear error, never a crash, a frozen node or unbounded memory. The
checks that enforce these limits live next to the code they protect (model/bounds.py, model/safe_yaml.py,
io/frf_files.py, beam/modes.py, pipeline/work.py, recording/writer.py, the node); the numbers live here,
so that docs/node.md and docs/model.md can list them and a test can check that they agree
(test/test_limits.py). The node exposes the ones a user may need to change as parameters (`parameter`).

`cap_text` is the one error-text cap used by /diagnostics, the node's log and the recordings.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["LIMITS", "Limit", "cap_text", "one_line", "ERROR_TEXT_MAX_CHARS", "MODEL_FILE_MAX_BYTES",
           "MODEL_MAX_DEPTH", "MODEL_MAX_ALIAS_NODES", "PART_MAX_SEGMENTS", "PART_MAX_LENGTH_M",
           "SEGMENT_LENGTH_M", "DIAMETER_M", "TOOL_ID_MAX_CHARS", "SEGMENT_MAX_MODES",
           "SEGMENT_MAX_MODE_FREQUENCIES", "FRF_FILE_MAX_BYTES", "FRF_MAX_POINTS", "CSV_LINE_MAX_CHARS",
           "MAX_FRF_EVALUATIONS", "MAX_LOBE_GRID", "MAX_LOBE_POINTS", "ASSEMBLY_CACHE_MAX_BYTES",
           "COMPUTE_BUDGET_S", "RECORD_TOTAL_MAX_MB", "CONFIG_COMPRESS_BYTES", "TOOL_LIBRARY_MAX_BYTES",
           "TOOL_LIBRARY_MAX_TOOLS", "BOUNDARY_STORE_MAX_MB", "BOUNDARY_FILE_MAX_BYTES",
           "CERTIFICATE_FILE_MAX_BYTES", "TOOL_NUMBER_MAX", "AGENT_DOCUMENT_MAX_S", "AGENT_RESTARTS_PER_MINUTE",
           "BRIDGE_LOG_INTERVAL_S", "MAX_SPEED_RPM", "MAX_FREQUENCY_POINTS", "SPEED_GRID_MAX_POINTS",
           "SIMULATION_MAX_STEPS", "VIBRATION_SAMPLE_RATE_HZ", "VIBRATION_MAX_CHANNELS", "VIBRATION_MESSAGE_MAX_SAMPLES",
           "VIBRATION_MAX_ABS", "CHATTER_SEGMENT_S", "CHATTER_HISTORY_MAX_VALUES", "CHATTER_EVENT_MAX_BYTES",
           "LEARNING_PARTICLES_MAX", "LEARNING_FORCE_POINTS_MAX", "CUT_OUTCOMES_MAX", "POSTERIOR_FILE_MAX_BYTES"]


@dataclass(frozen=True)
class Limit:
    """One limit: `value` in `unit`, why it is what it is, and the node parameter that changes it
    ('' when it is fixed)."""

    name: str
    value: float
    unit: str
    reason: str
    parameter: str = ""

    def describe(self) -> str:
        """The value with its unit as the docs write it: ``262144 bytes``, ``1e-05 to 2 m``."""
        if isinstance(self.value, tuple):
            return f"{self.value[0]:g} to {self.value[1]:g} {self.unit}"
        return f"{self.value:g} {self.unit}" if isinstance(self.value, float) else f"{self.value} {self.unit}"


LIMITS: dict[str, Limit] = {}


def _limit(name, value, unit, reason, parameter=""):
    LIMITS[name] = Limit(name, value, unit, reason, parameter)
    return value


# ---- text ---------------------------------------------------------------------------------------
ERROR_TEXT_MAX_CHARS = _limit(
    "ERROR_TEXT_MAX_CHARS", 400, "characters",
    "an error line stays readable, and no input can make every later /diagnostics message, log line "
    "and recorded message large (a rejected 100 000-segment ToolChange made each 1 Hz /diagnostics "
    "message 5.8 MB)")

# ---- model files ---------------------------------------------------------------------------------
MODEL_FILE_MAX_BYTES = _limit(
    "MODEL_FILE_MAX_BYTES", 256 * 1024, "bytes",
    "75x the shipped model (3.4 kB), room for ~1600 tools; the file is read and parsed inside the "
    "parameter callback (~1 s at this size on 2 shared cores, with libyaml), and a 50 MB file blocked "
    "the executor for 39 s",
    "model_file_max_kb")
MODEL_MAX_DEPTH = _limit(
    "MODEL_MAX_DEPTH", 16, "nesting levels",
    "the format needs 6 (tools, a tool, its segments, a segment, its material, a value); YAML "
    "composers recurse per level (1000 levels raised RecursionError in the parameter callback)")
MODEL_MAX_ALIAS_NODES = _limit(
    "MODEL_MAX_ALIAS_NODES", 100_000, "YAML nodes",
    "the nodes that all aliases of a file stand for, counted as if expanded: a shared material used by "
    "a thousand segments is 5000; a 4 kB alias bomb (9 levels x 10) stands for 10^9 and took 5 GB "
    "when an error message formatted it")

# ---- model geometry (model files and custom tools), checked before any computation ---------------
PART_MAX_SEGMENTS = _limit(
    "PART_MAX_SEGMENTS", 200, "segments",
    "per part (the spindle, the holder, each tool): ~2.7 ms per segment per FRF on the default grid, so "
    "~0.5 s per FRF and ~10 s for a tool's stability boundary at the cap; 10 000 segments blocked the "
    "worker for minutes. The node's parameter changes it for ToolChange messages", "tool_max_segments")
PART_MAX_LENGTH_M = _limit(
    "PART_MAX_LENGTH_M", 5.0, "m",
    "per part; the paper's rotor is 0.82 m end to end, and 5 m covers the longest spindles and boring "
    "bars (the FEM reference meshes every 10 mm)")
SEGMENT_LENGTH_M = _limit(
    "SEGMENT_LENGTH_M", (1e-5, 2.0), "m",
    "10 um is below any machined step; 2 m is longer than any single spindle, holder or tool section "
    "(a 1 km segment asked for a 196 GiB array)")
DIAMETER_M = _limit(
    "DIAMETER_M", (1e-5, 2.0), "m",
    "outer and tool diameters (an inner one may be 0): the smallest micro end mills are ~10 um, the "
    "largest spindles well under 2 m (a 1 nm diameter built a Gauss rule of 10^5 points and took 3-16 GB; "
    "a 1000 m one failed inside the root scan)")
TOOL_ID_MAX_CHARS = _limit(
    "TOOL_ID_MAX_CHARS", 64, "characters",
    "an id names a tool; it is repeated in every output message and /diagnostics (a 1 MB id made each "
    "of them 1 MB). Control characters are refused too: a NUL cut the id short in DDS")

# ---- work per computation -------------------------------------------------------------------------
SEGMENT_MAX_MODES = _limit(
    "SEGMENT_MAX_MODES", 200, "modes per whirl family",
    "as estimated in closed form (an over-estimate by ~30 %) below the modal sum's top frequency, 5x the "
    "highest requested one: the eigen-solution's cost grows with the square of the count (this cap: 1-5 s, "
    "with the load, and 180 MB for one segment on the default grid; 400 modes: 11 s and 370 MB; the default model's "
    "segments need fewer than 10)")
SEGMENT_MAX_MODE_FREQUENCIES = _limit(
    "SEGMENT_MAX_MODE_FREQUENCIES", 4_000_000, "modes x frequencies",
    "one segment's modal sum holds ~130 bytes per mode and frequency, so at most ~0.5 GB")
MAX_FRF_EVALUATIONS = _limit(
    "MAX_FRF_EVALUATIONS", 1_000_000, "frequencies x FRF speeds",
    "the FRFs behind one stability boundary: frequency points x FRF speed nodes; the defaults are "
    "9000 x 15 (3-7 s from cold), the worst accepted corners 9-40 s and under 700 MB "
    "(bench/bench_limits.py); 200 001 x 15 took 115 s and 4.8 GB")
MAX_LOBE_GRID = _limit(
    "MAX_LOBE_GRID", 200_000_000, "frequencies x boundary points",
    "the boundary of every FRF speed is evaluated at every boundary point; the defaults are 9000 x 701, "
    "the cap ~30x that (9000 x 22 000 took 16 s)")
MAX_LOBE_POINTS = _limit(
    "MAX_LOBE_POINTS", 4_000_000, "frequencies x lobes",
    "of one FRF: the lobes and the boundary taken from them hold ~190 bytes per point at their peak, so at "
    "most ~760 MB. The lobes reach down to 2000 rpm (the lowest speed answered from lobes), "
    "60 x frequency_max_hz / (teeth x 2000 rpm) of them: the defaults need 9000 x 69 = 621 000; "
    "50 kHz in 0.25 Hz steps needed 200 000 x 301 and took 2.6 GB with 5 FRF speeds")
ASSEMBLY_CACHE_MAX_BYTES = _limit(
    "ASSEMBLY_CACHE_MAX_BYTES", 512 * 2 ** 20, "bytes",
    "the per-speed spindle receptances (256 bytes per frequency each): the default grid keeps 64 of them "
    "in 147 MB, but a 200 001-point grid would have kept 64 x 51 MB")
COMPUTE_BUDGET_S = _limit(
    "COMPUTE_BUDGET_S", 15.0, "s",
    "a computation longer than this is reported as WARN on /diagnostics while it runs (a cold start-up "
    "boundary of the default model takes 3-6 s on 2 shared cores); it is not stopped, because within the "
    "limits above every computation ends, and a newer tool or setting abandons it at its next FRF",
    "compute_budget_s")

# ---- tool libraries (CAM exports) ----------------------------------------------------------------
TOOL_LIBRARY_MAX_BYTES = _limit(
    "TOOL_LIBRARY_MAX_BYTES", 16 * 2 ** 20, "bytes",
    "a Fusion 360 tool entry with its cutting presets is a few kB of JSON, so thousands of tools fit; "
    "parsed JSON takes ~10x its size in memory. The cap holds for the .json file, for a .tools archive and for the JSON inside "
    "it (checked from the zip header, then read with a bound: a small archive can inflate to gigabytes)")
TOOL_LIBRARY_MAX_TOOLS = _limit(
    "TOOL_LIBRARY_MAX_TOOLS", 5000, "entries",
    "entries of data[]; mapping and validating costs ~2 ms per tool, and the node precomputes each "
    "tool's boundary in the background (seconds each): 5000 is beyond any machine's magazine and a "
    "shop's whole library")

# ---- time-domain simulation ------------------------------------------------------------------
SIMULATION_MAX_STEPS = _limit(
    "SIMULATION_MAX_STEPS", 20_000_000, "steps x cuts",
    "of one simulate_cuts call: each step of each cut keeps ~100 bytes (displacement, force, chips, and the "
    "sensor's signal), so at most ~2 GB; a 0.5 s cut at 20 kHz sensor rate takes ~30 000 steps, so 600 "
    "such cuts fit in one call")

# ---- vibration signals and the chatter detector --------------------------------------------------
VIBRATION_SAMPLE_RATE_HZ = _limit(
    "VIBRATION_SAMPLE_RATE_HZ", (1000.0, 200_000.0), "Hz",
    "a VibrationSignal's sample rate: below 1 kHz no chatter above 400 Hz can be seen (the default "
    "model's chatter is at 260-2300 Hz); 200 kHz is beyond the DAQs used on machine tools, and each "
    "sample is analysed (the detector's cost and memory grow with the rate)")
VIBRATION_MAX_CHANNELS = _limit(
    "VIBRATION_MAX_CHANNELS", 8, "channels",
    "per VibrationSignal: a triaxial accelerometer and a microphone or two need 4; each channel is "
    "fitted and transformed every hop")
VIBRATION_MESSAGE_MAX_SAMPLES = _limit(
    "VIBRATION_MESSAGE_MAX_SAMPLES", 1 << 20, "values",
    "samples x channels of one VibrationSignal (4 MB as float32 on the wire, 8 MB as float64): a sensor publishes 10-100 chunks per "
    "second (1000 values each at 20 kHz); a larger chunk is refused before it is copied")
VIBRATION_MAX_ABS = _limit(
    "VIBRATION_MAX_ABS", 1e6, "signal unit",
    "a sample above it is absurd in any of the units used (m/s^2: 100 000 g, beyond accelerometers; "
    "Pa: 214 dB; m: 1 km): a broken sensor or a wrong unit, refused rather than judged")
CHATTER_SEGMENT_S = _limit(
    "CHATTER_SEGMENT_S", (0.02, 1.0), "s",
    "the detector's analysed segment: 20 ms still spans 3 tooth periods at 5000 rpm with 2 teeth; beyond "
    "1 s the frequency resolution gains nothing a spindle holds steady for, and the buffer (fs x channels "
    "x segment) grows to 1.6 M samples at 200 kHz x 8")
CHATTER_HISTORY_MAX_VALUES = _limit(
    "CHATTER_HISTORY_MAX_VALUES", 4_000_000, "spectrum values",
    "the residual spectra the detector keeps to follow a tone's growth (history_s / hop_s spectra up to "
    "the band, 4x zero-padded): 32 MB; the defaults at 20 kHz keep 41 x 3200")
CHATTER_EVENT_MAX_BYTES = _limit(
    "CHATTER_EVENT_MAX_BYTES", 65536, "bytes",
    "one ChatterEvent the main node takes (serialized): its numbers are ~200 bytes and its strings (tool "
    "id, reason, sensor, unit) each a line; a larger message is refused on its raw bytes, before it is "
    "decoded")

# ---- learning from cuts ---------------------------------------------------------------------------
LEARNING_PARTICLES_MAX = _limit(
    "LEARNING_PARTICLES_MAX", 256, "particles",
    "structural particles of a cut posterior: each holds the modal fits of its FRFs at the SD node speeds "
    "(8 on the default range, ~0.3 s and ~50 kB each) and its SD limits; 256 take ~80 s to fit from cold "
    "and ~13 MB")
LEARNING_FORCE_POINTS_MAX = _limit(
    "LEARNING_FORCE_POINTS_MAX", 401, "points",
    "the cutting-force scale's quadrature grid of a cut posterior (free to evaluate: a_lim/c); the default "
    "121 over +-4 sigma of a prior of sigma 0.3 in ln c step 0.02, below the likelihood's 0.05")
CUT_OUTCOMES_MAX = _limit(
    "CUT_OUTCOMES_MAX", 1000, "outcomes",
    "the cut outcomes a posterior keeps (its weights carry every outcome learned; the kept ones let it "
    "re-draw its particles and are recorded): a year of test cuts on one tool, ~200 kB of JSON")
POSTERIOR_FILE_MAX_BYTES = _limit(
    "POSTERIOR_FILE_MAX_BYTES", 16 * 2 ** 20, "bytes",
    "a saved cut posterior: 256 particles x 401 force points of log-likelihood in JSON is ~2.2 MB, "
    "1000 outcomes ~200 kB")

# ---- OPC UA security files ---------------------------------------------------------------------
CERTIFICATE_FILE_MAX_BYTES = _limit(
    "CERTIFICATE_FILE_MAX_BYTES", 2 ** 20, "bytes",
    "the OPC UA bridge's certificate, private key and server certificate files: an X.509 certificate "
    "or key is a few kB (PEM or DER); each file is checked to be a regular file under this size before "
    "it or asyncua reads it, so a FIFO or /dev/zero as a parameter cannot block the bridge's thread")

# ---- CNC bridges (what a controller or an MTConnect agent sends) ---------------------------------
TOOL_NUMBER_MAX = _limit(
    "TOOL_NUMBER_MAX", 2 ** 32 - 1, "(UInt32 maximum)",
    "the largest controller tool number: OPC 40502 gives the active tool as a UInt32 (CncChannelType.ToolId), "
    "the widest any standard defines; a larger number in a tool library, a model or from a controller "
    "is an error, not a tool (T9223372036854775808 was imported as a tool)")
AGENT_DOCUMENT_MAX_S = _limit(
    "AGENT_DOCUMENT_MAX_S", 15.0, "s",
    "the MTConnect bridge's deadline for one whole document (connect, headers, body) and for each part of "
    "a stream after the heartbeat: a 4 MiB document (max_document_bytes) needs 2.2 Mbit/s, the cppagent "
    "demo's 59 kB probe arrives in milliseconds on a LAN. The per-read timeout alone let a /probe that "
    "dripped a byte every 2 s hold the bridge in 'connecting' for ever; past the deadline it is an ERROR, "
    "retried with back-off", "document_timeout_s")
AGENT_RESTARTS_PER_MINUTE = _limit(
    "AGENT_RESTARTS_PER_MINUTE", 3, "restarts",
    "more MTConnect agent restarts (a new instanceId) than this within 60 s, or in a row without one "
    "usable /sample, are a WARN on /diagnostics (a crashing agent, or one whose instanceId changes in "
    "every answer: 103 probes in 10 s and an INFO line each, ~100 MB of log a day); the re-probes back off "
    "as reconnects do")
BRIDGE_LOG_INTERVAL_S = _limit(
    "BRIDGE_LOG_INTERVAL_S", 60.0, "s",
    "a bridge logs a repeated problem (a refused reading, a sequence gap, agent restarts) when it appears "
    "and then at most once per this interval, with the count since: a server that sends a wrong type at "
    "20 Hz, or an agent in a gap loop, must not fill the log (a WARN line per gap at 500 requests a "
    "second)")

# ---- speeds and grids ----------------------------------------------------------------------------
MAX_SPEED_RPM = _limit(
    "MAX_SPEED_RPM", 200_000.0, "rev/min",
    "the largest spindle speed taken (a speed input, speed_min_rpm, speed_max_rpm; the bridges refuse a "
    "reading beyond it): above the fastest milling spindles; a larger number is no spindle's speed")
MAX_FREQUENCY_POINTS = _limit(
    "MAX_FREQUENCY_POINTS", 200_001, "frequencies",
    "the node's largest published grid (frequency_max_hz / frequency_step_hz): 50 kHz in 0.25 Hz steps; "
    "finer grids within the two parameters' ranges reach 5 million points (one (4, 4) receptance on "
    "them: 1.3 GB)")
SPEED_GRID_MAX_POINTS = _limit(
    "SPEED_GRID_MAX_POINTS", 200_001, "speeds",
    "of the command line's boundary grid (--speed-min to --speed-max by --speed-step): MAX_SPEED_RPM in "
    "1 rev/min steps, finer than any lobe needs; every lobe is evaluated at every speed of it")

# ---- FRF files -------------------------------------------------------------------------------------
FRF_MAX_POINTS = _limit(
    "FRF_MAX_POINTS", MAX_FREQUENCY_POINTS, "frequencies",
    "the node's largest grid (50 kHz in 0.25 Hz steps); a 10^7-row CSV took 7.8 GB")
FRF_FILE_MAX_BYTES = _limit(
    "FRF_FILE_MAX_BYTES", 64 * 2 ** 20, "bytes",
    "a CSV of FRF_MAX_POINTS rows with 17 significant digits is ~45 MB, the npz 13 MB; an npz member "
    "is checked from its zip and npy headers before it is read (a 2 MB npz inflated to 2 GB)")
CSV_LINE_MAX_CHARS = _limit(
    "CSV_LINE_MAX_CHARS", 4096, "characters",
    "a row of 9 numbers needs ~250; a longer line is refused before it is split (a 128 kB field raised "
    "an uncaught csv error)")

# ---- recordings ------------------------------------------------------------------------------------
RECORD_TOTAL_MAX_MB = _limit(
    "RECORD_TOTAL_MAX_MB", 10_240.0, "MiB",
    "all of this node's session files in record_directory: past it the oldest are removed first, so a "
    "node left running never fills the disk (0 = no cap)", "record_total_max_mb")
BOUNDARY_STORE_MAX_MB = _limit(
    "BOUNDARY_STORE_MAX_MB", 256.0, "MiB",
    "the computed boundaries kept under $ROS_HOME/rotor_dynamics/boundaries (pipeline/boundary_store.py): "
    "~25 kB each on the default grid, so ~10 000 boundaries; past it the least recently used are removed "
    "first, so models and settings that come and go never fill the disk")
BOUNDARY_FILE_MAX_BYTES = _limit(
    "BOUNDARY_FILE_MAX_BYTES", 8 * 2 ** 20, "bytes",
    "one stored boundary: 5 arrays of the boundary's points (at most ~22 000 within MAX_LOBE_GRID) is "
    "under 1 MB; a larger or foreign file in the store is ignored (and recomputed), not read")
CONFIG_COMPRESS_BYTES = _limit(
    "CONFIG_COMPRESS_BYTES", 4096, "bytes",
    "a recorded model text at least this long is stored zstd-compressed (model_yaml_zstd); shorter ones "
    "stay readable in `ros2 bag info` and Foxglove. A configuration record repeats the text only when it "
    "changed (toggling record_enabled with a 50 MB model wrote 105 MB)")


def cap_text(text, limit: int = ERROR_TEXT_MAX_CHARS) -> str:
    """``text`` as a string of at most ``limit`` characters: longer ones keep their start and say how long
    they were; NUL (which ROS strings cannot hold) is shown as ``\\x00``."""
    text = str(text).replace("\x00", "\\x00")
    if len(text) <= limit:
        return text
    tail = f"... ({len(text)} characters)"
    if len(tail) >= limit:  # too short a cap to say it: cut
        return text[:limit]
    return text[:limit - len(tail)] + tail


def one_line(exc: BaseException, limit: int = 1000) -> str:
    """An exception as one line for a command line: its message with whitespace collapsed, the type in
    front unless it is a ValueError or OSError (whose messages say what is wrong with the input: ModelError,
    FrfFileError, ReplayError), capped at ``limit`` characters."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, (ValueError, OSError)):
        text = f"{type(exc).__name__}: {text}"
    return cap_text(text, limit)
