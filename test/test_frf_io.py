"""FRF files: npz, CSV and UFF dataset 58 (test files written with numpy, csv and pyuff themselves)."""
from __future__ import annotations

import csv

import numpy as np
import pytest
import pyuff

from rotor_dynamics_ros.io.frf_files import FrfFileError, read_frf, write_frf_csv

F = np.arange(0.0, 2000.0, 2.0)
W = 2 * np.pi * F


def reference_H(f=F):
    """A two-mode FRF with all four terms distinct, built from M, C, K (m/N)."""
    w = 2 * np.pi * f
    M = np.diag([0.5, 0.6])
    K = np.array([[2e7, 4e6], [4e6, 3e7]])
    C = np.array([[90.0, 30.0], [-30.0, 120.0]])
    return np.linalg.inv(K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None])


def write_uff(path, entries, f=F):
    """entries: (rsp_dir, ref_dir, ordinate_spec_data_type, data); node 7 is the tool point."""
    sets = [pyuff.prepare_58(func_type=4, rsp_node=7, rsp_dir=r, ref_node=7, ref_dir=q, id1="tool point",
                             ordinate_spec_data_type=kind, orddenom_spec_data_type=13, abscissa_spec_data_type=18,
                             data=np.asarray(d, dtype=complex), x=f)
            for r, q, kind, d in entries]
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")


def test_npz_as_written_by_the_frf_command(tmp_path):
    H = reference_H()
    p = tmp_path / "frf.npz"
    np.savez(p, frequency_hz=F[1:], H=H[1:], speed_rpm=np.float64(20000), tool_id=np.str_("T1"))
    m = read_frf(p)
    np.testing.assert_array_equal(m.frequency_hz, F[1:])
    np.testing.assert_array_equal(m.H, H[1:])
    assert m.missing == () and m.note == ""


def test_npz_leading_zero_hz_row_is_dropped(tmp_path):
    H = reference_H()
    H[0] = np.nan  # free-free receptances are singular at 0 Hz
    p = tmp_path / "frf.npz"
    np.savez(p, frequency_hz=F, H=H)
    m = read_frf(p)
    assert m.frequency_hz[0] == F[1] and np.all(np.isfinite(m.H))


def test_csv_round_trip_and_column_layout(tmp_path):
    H = reference_H()[1:]
    p = tmp_path / "frf.csv"
    write_frf_csv(p, F[1:], H)
    with open(p) as fh:
        header = fh.readline().strip()
    assert header == "frequency_hz,Hxx_re,Hxx_im,Hxy_re,Hxy_im,Hyx_re,Hyx_im,Hyy_re,Hyy_im"
    m = read_frf(p)
    np.testing.assert_allclose(m.H, H, rtol=1e-15)
    assert m.missing == ()


def test_csv_without_cross_terms_reads_them_as_zero_and_says_so(tmp_path):
    H = reference_H()[1:]
    p = tmp_path / "direct.csv"
    with open(p, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["frequency_hz", "Hxx_re", "Hxx_im", "Hyy_re", "Hyy_im"])
        for f, h in zip(F[1:], H):
            w.writerow([repr(float(v)) for v in (f, h[0, 0].real, h[0, 0].imag, h[1, 1].real, h[1, 1].imag)])
    m = read_frf(p)
    assert m.missing == ("Hxy", "Hyx")
    assert "Hxy, Hyx" in m.note and "zero" in m.note
    assert np.all(m.H[:, 0, 1] == 0) and np.all(m.H[:, 1, 0] == 0)
    np.testing.assert_allclose(m.H[:, 1, 1], H[:, 1, 1], rtol=1e-15)


def test_uff58_receptance_mobility_and_accelerance(tmp_path):
    H = reference_H()
    p = tmp_path / "impact.uff"
    # Hxx as receptance, Hxy as mobility (v/F = iω x/F), Hyx as accelerance (a/F = −ω² x/F),
    # Hyy measured with the accelerometer along −Y (rsp_dir = −2): the file holds −Hyy.
    write_uff(p, [(1, 1, 8, H[:, 0, 0]), (1, 2, 11, 1j * W * H[:, 0, 1]), (2, 1, 12, -W**2 * H[:, 1, 0]),
                  (-2, 2, 8, -H[:, 1, 1])])
    m = read_frf(p)
    np.testing.assert_allclose(m.frequency_hz, F[1:])  # 0 Hz dropped (mobility/accelerance singular)
    np.testing.assert_allclose(m.H, H[1:], rtol=1e-6)  # pyuff writes ASCII with ~7 significant digits
    assert m.missing == ()


def test_uff58_without_cross_terms(tmp_path):
    H = reference_H()
    p = tmp_path / "direct.unv"
    write_uff(p, [(1, 1, 8, H[:, 0, 0]), (2, 2, 8, H[:, 1, 1])])
    m = read_frf(p)
    assert m.missing == ("Hxy", "Hyx") and "taken as zero" in m.note


def test_uff_without_frf_data_is_an_error(tmp_path):
    p = tmp_path / "nodes.uff"
    pyuff.UFF(str(p)).write_sets(
        [pyuff.prepare_15(node_nums=[1, 2], def_cs=[0, 0], disp_cs=[0, 0], color=[1, 1],
                          x=[0.0, 1.0], y=[0.0, 0.0], z=[0.0, 0.0])], mode="overwrite")
    with pytest.raises(FrfFileError, match="no dataset 58"):
        read_frf(p)
    q = tmp_path / "time.uff"
    pyuff.UFF(str(q)).write_sets(
        [pyuff.prepare_58(func_type=1, rsp_node=1, rsp_dir=1, ref_node=1, ref_dir=1, id1="time signal",
                          data=np.sin(np.arange(100.0)), x=np.arange(100.0) * 1e-3, abscissa_spec_data_type=17,
                          ordinate_spec_data_type=8, orddenom_spec_data_type=0)],
        mode="overwrite")
    with pytest.raises(FrfFileError, match="no FRF"):
        read_frf(q)


@pytest.mark.parametrize("first", [True, False])
def test_a_truncated_uff_dataset_is_named_as_itself(tmp_path, first):
    """A dataset cut short (a file copied while it was written) is reported as that dataset, by the
    count its header announces (num_pts); pyuff reads the values that are there, so the first one cut
    short used to be blamed on the second ("frequency axis differs from the first FRF's")."""
    H = reference_H()
    p = tmp_path / "tap.uff"
    write_uff(p, [(1, 1, 8, H[:, 0, 0]), (2, 2, 8, H[:, 1, 1])])
    lines = p.read_text().split("\n")
    ends = [i for i, line in enumerate(lines) if line.strip() == "-1"]  # each dataset: -1 ... -1
    end = ends[1] if first else ends[3]
    p.write_text("\n".join(lines[:end - 20] + lines[end:]))  # 20 of its data lines gone
    with pytest.raises(FrfFileError, match=rf"dataset 58 #{1 if first else 2}: truncated: its header announces "
                                           rf"num_pts {F.size} values, the file holds \d+"):
        read_frf(p)


def test_uff_missing_direct_term_is_an_error(tmp_path):
    H = reference_H()
    p = tmp_path / "x_only.uff"
    write_uff(p, [(1, 1, 8, H[:, 0, 0])])
    with pytest.raises(FrfFileError, match="Hyy"):
        read_frf(p)


def test_bad_frequency_axes(tmp_path):
    H = reference_H()[1:]
    f = F[1:].copy()
    f[10], f[11] = f[11], f[10]
    p = tmp_path / "swapped.csv"
    write = np.column_stack([f] + [x for i in range(2) for j in range(2) for x in (H[:, i, j].real, H[:, i, j].imag)])
    np.savetxt(p, write, delimiter=",", comments="",
               header="frequency_hz,Hxx_re,Hxx_im,Hxy_re,Hxy_im,Hyx_re,Hyx_im,Hyy_re,Hyy_im")
    with pytest.raises(FrfFileError, match="frequency_hz: not strictly increasing"):
        read_frf(p)
    q = tmp_path / "short.npz"
    np.savez(q, frequency_hz=F[1:6], H=H[:5])
    with pytest.raises(FrfFileError, match="frequency_hz: too short"):
        read_frf(q)
    r = tmp_path / "dup.uff"
    write_uff(r, [(1, 1, 8, H[:, 0, 0]), (2, 2, 8, H[:, 1, 1])], f=np.r_[F[1:-1], F[-2]])
    with pytest.raises(FrfFileError, match="frequency_hz"):
        read_frf(r)


def test_other_bad_files(tmp_path):
    with pytest.raises(FrfFileError, match="no such file"):
        read_frf(tmp_path / "missing.csv")
    p = tmp_path / "frf.txt"
    p.write_text("1,2\n")
    with pytest.raises(FrfFileError, match="unknown FRF file type"):
        read_frf(p)
    q = tmp_path / "cols.csv"
    q.write_text("frequency_hz,Hxx_re,Hxx_im,Hzz_re\n1,2,3,4\n")
    with pytest.raises(FrfFileError, match="Hzz_re"):
        read_frf(q)
    n = tmp_path / "noH.npz"
    np.savez(n, frequency_hz=F)
    with pytest.raises(FrfFileError, match="'H'"):
        read_frf(n)
    assert issubclass(FrfFileError, ValueError)


# ---- which entries a file holds, and where it was measured (docs/calibration.md, "Measured files") ----

def test_uff58_id_lines_give_the_speed_and_the_tool(tmp_path):
    H = reference_H()
    p = tmp_path / "tap.uff"
    sets = [pyuff.prepare_58(func_type=4, rsp_node=7, rsp_dir=d, ref_node=7, ref_dir=d, id1="tap test",
                             id2="tool_id=T2 speed_rpm=15000", ordinate_spec_data_type=8, orddenom_spec_data_type=13,
                             abscissa_spec_data_type=18, data=H[:, d - 1, d - 1].astype(complex), x=F)
            for d in (1, 2)]
    pyuff.UFF(str(p)).write_sets(sets, mode="overwrite")
    m = read_frf(p)
    assert (m.speed_rpm, m.tool_id, m.entries) == (15000.0, "T2", ("Hxx", "Hyy"))
    sets[1]["id2"] = "tool_id=T1 speed_rpm=15000"  # the second dataset names another tool
    pyuff.UFF(str(p)).write_sets(sets, mode="overwrite")
    with pytest.raises(FrfFileError, match=r"tap\.uff: dataset 58 #2: tool_id 'T1' differs from 'T2'"):
        read_frf(p)


def test_a_file_that_says_nothing_has_no_speed_or_tool(tmp_path):
    H = reference_H()
    p = tmp_path / "plain.unv"
    write_uff(p, [(1, 1, 8, H[:, 0, 0]), (2, 2, 8, H[:, 1, 1])])  # id1 "tool point": no key=value
    m = read_frf(p)
    assert m.speed_rpm is None and m.tool_id is None


def test_csv_comment_lines_give_the_speed_and_the_tool(tmp_path):
    H = reference_H()[1:]
    p = tmp_path / "tap.csv"
    with open(p, "w", newline="") as fh:
        fh.write("# exported by the hammer software\n# speed_rpm: 0\n# tool_id: T1\n")
        w = csv.writer(fh)
        w.writerow(["frequency_hz", "Hxx_re", "Hxx_im", "Hyy_re", "Hyy_im"])
        for f, h in zip(F[1:], H):
            w.writerow([repr(float(v)) for v in (f, h[0, 0].real, h[0, 0].imag, h[1, 1].real, h[1, 1].imag)])
    m = read_frf(p)
    assert (m.speed_rpm, m.tool_id, m.missing) == (0.0, "T1", ("Hxy", "Hyx"))
    text = p.read_text().replace("# speed_rpm: 0", "# speed_rpm: fast")
    p.write_text(text)
    with pytest.raises(FrfFileError, match=r"tap\.csv: line 2: speed_rpm: not a finite number: 'fast'"):
        read_frf(p)


def direct_npz(path, speed_rpm, tool_id):
    """An npz with the direct entries only, as arrays Hxx, Hyy, and its speed and tool."""
    H = reference_H()[1:]
    np.savez(path, frequency_hz=F[1:], Hxx=H[:, 0, 0], Hyy=H[:, 1, 1], speed_rpm=np.float64(speed_rpm),
             tool_id=np.str_(tool_id))
    return path


def test_npz_with_some_entries_only(tmp_path):
    H = reference_H()[1:]
    m = read_frf(direct_npz(tmp_path / "tap.npz", 0.0, "T1"))
    assert (m.entries, m.speed_rpm, m.tool_id) == (("Hxx", "Hyy"), 0.0, "T1")
    np.testing.assert_array_equal(m.H[:, 1, 1], H[:, 1, 1])
    assert np.all(m.H[:, 0, 1] == 0) and "taken as zero" in m.note
    q = tmp_path / "named.npz"  # H with the entries not measured named in `missing`
    np.savez(q, frequency_hz=F[1:], H=H, missing=np.array(["Hxy", "Hyx"]))
    m = read_frf(q)
    assert m.missing == ("Hxy", "Hyx") and np.all(m.H[:, 1, 0] == 0)
    np.savez(q, frequency_hz=F[1:], H=H, missing=np.array(["Hxx"]))
    with pytest.raises(FrfFileError, match=r"missing: must name cross terms .*got \['Hxx'\]"):
        read_frf(q)
    np.savez(q, frequency_hz=F[1:], Hxx=H[:5, 0, 0], Hyy=H[:, 1, 1])
    with pytest.raises(FrfFileError, match=r"Hxx: must have the shape"):
        read_frf(q)


def test_measured_frf_round_trips_what_it_knows(tmp_path):
    m = read_frf(direct_npz(tmp_path / "direct.npz", 12000, "T2"))
    for name in ("again.npz", "again.csv"):
        getattr(m, "to_" + name.split(".")[1])(tmp_path / name)
        back = read_frf(tmp_path / name)
        assert (back.speed_rpm, back.tool_id) == (12000.0, "T2")
        np.testing.assert_allclose(back.H, m.H, rtol=1e-15)
        assert back.missing == ("Hxy", "Hyx")
