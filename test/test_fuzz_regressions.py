"""What bench/bench_fuzz.py and the suite's fuzz set found (issue 14), each kept as a plain regression
test with the case hypothesis reported."""
from __future__ import annotations

import io
import math

import numpy as np
import pytest

from rotor_dynamics_ros.io.frf_files import FrfFileError, read_frf
from rotor_dynamics_ros.model import load_model
from rotor_dynamics_ros.pipeline import Pipeline, Settings


@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
def test_integer_setting_that_is_not_finite(value):
    """Settings(teeth=inf) raised OverflowError (int(inf)); nan raised a ValueError about a float."""
    for name in ("teeth", "boundary_points"):
        with pytest.raises(ValueError, match=f"{name}: "):
            Settings(**{name: value})


def test_broken_deflate_data_in_an_npz(tmp_path):
    """A corrupted deflated member raised zlib.error (neither OSError nor ValueError) out of read_frf."""
    f = np.arange(1.0, 41.0)
    buf = io.BytesIO()
    np.savez_compressed(buf, frequency_hz=f, H=np.ones((40, 2, 2), complex))
    raw = bytearray(buf.getvalue())
    start = raw.index(b"frequency_hz.npy") + len("frequency_hz.npy")
    for k in range(start + 20, start + 60):  # inside the first member's deflate stream
        raw[k] ^= 0x5A
    path = tmp_path / "broken.npz"
    path.write_bytes(bytes(raw))
    with pytest.raises(FrfFileError, match="broken.npz: "):
        read_frf(path)


def test_complex_frequency_axis_is_refused(tmp_path):
    """A complex frequency_hz was cast to float with only a ComplexWarning (the imaginary part dropped)."""
    path = tmp_path / "c.npz"
    f = np.arange(1.0, 41.0)
    np.savez(path, frequency_hz=f.astype(complex), H=np.ones((40, 2, 2), complex))
    with pytest.raises(FrfFileError, match="frequency_hz: must be real"):
        read_frf(path)


def test_a_vanishing_speed_min_is_refused_by_the_lobe_count():
    """speed_min_rpm 5e-324 is inside its range (0, 200 000] but asks for infinitely many lobes:
    int(inf) raised OverflowError in the check, and zoa_lobes would have too. Now a ValueError naming
    the settings, from the pipeline as from the node's check."""
    s = Settings(speed_min_rpm=5e-324, method="exact")
    with pytest.raises(ValueError, match="speed_min_rpm: .* lobe points per FRF"):
        Pipeline(load_model(), s).compute(20000.0, "T1")


def test_a_nul_in_a_tool_id_behind_another_encapsulation_header():
    """The raw checks skipped a ToolChange whose encapsulation said PL_CDR_LE (0x0003): Fast CDR still
    decodes it as little-endian CDR, so a NUL in its id was cut again, and its segment count was not
    read before decoding. The low bit of the header is the endianness, as Fast CDR reads it."""
    import rotor_dynamics_msgs.msg as msgs
    from rclpy.serialization import deserialize_message, serialize_message

    from rotor_dynamics_ros.messages.guards import raw_segment_count, tool_id_nul_problem

    data = bytearray(serialize_message(msgs.ToolChange(tool_id="T2yx", segments=[msgs.ToolSegment()] * 3)))
    data[1] = 0x03
    data[data.index(b"T2yx") + 2] = 0
    assert deserialize_message(bytes(data), msgs.ToolChange).tool_id == "T2"  # what the node would see
    assert "NUL byte at index 2" in tool_id_nul_problem(bytes(data))
    assert raw_segment_count(bytes(data)) == 3
