"""MATLAB trial logs: v5 (scipy) and v7.3 (HDF5), arrays per channel or a matrix plus names."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.io
from logs_helpers import CANON, signals, write_mat73

from auvtui.errors import InputError
from auvtui.logs import read_log


@pytest.fixture
def sig():
    return signals(n=600, dt=0.02, t0=1.0)


def _check(rec, sig):
    for ch in CANON:
        np.testing.assert_allclose(rec[ch], sig[ch], rtol=0, atol=1e-14, err_msg=ch)
    assert rec.n == 600 and rec.dt == pytest.approx(0.02) and rec.t[0] == 1.0


def test_mat5_one_array_per_channel(tmp_path, nps, sig):
    path = tmp_path / "run.mat"
    scipy.io.savemat(path, {c: sig[c][:, None] for c in CANON} | {"comment": "tank run 4"})
    data = read_log(path, vehicle=nps)
    _check(data.record, sig)
    assert data.summary.format == "mat" and data.summary.columns["r"] == "r"


def test_mat5_struct_fields_mapped_with_units(tmp_path, nps, sig):
    path = tmp_path / "nav.mat"
    nav = {"time": sig["t"], "yaw_deg": np.degrees(sig["psi"]), "yawrate": np.degrees(sig["r"])}
    rest = {c: sig[c] for c in CANON if c not in ("t", "psi", "r")}
    scipy.io.savemat(path, {"nav": nav, **rest})
    rec = read_log(
        path,
        vehicle=nps,
        columns={"t": "nav.time", "psi": "nav.yaw_deg", "r": "nav.yawrate"},
        units={"psi": "deg", "r": "deg/s"},
    ).record
    _check(rec, sig)


def test_mat5_matrix_plus_column_list(tmp_path, nps, sig):
    path = tmp_path / "m.mat"
    order = ["t", "depth", *CANON[1:]]
    matrix = np.column_stack([sig["t"], np.full(600, 3.0)] + [sig[c] for c in CANON[1:]])
    scipy.io.savemat(path, {"data": matrix, "columns": np.array(order, dtype=object)})
    data = read_log(path, vehicle=nps, columns={"z": "depth"})
    _check(data.record, sig)
    assert (data.record["z"] == 3.0).all()
    # the matrix named explicitly, column list <name>_columns
    path2 = tmp_path / "m2.mat"
    scipy.io.savemat(
        path2, {"log": matrix, "other": np.ones((3, 3)), "log_columns": np.array(order, dtype=object)}
    )
    _check(read_log(path2, vehicle=nps, variable="log").record, sig)


def test_mat73_arrays_struct_and_matrix(tmp_path, nps, sig):
    path = tmp_path / "v73.mat"
    write_mat73(
        path, {c: sig[c] for c in CANON if c != "psi"} | {"ahrs": {"psi": sig["psi"]}, "note": "sea trial"}
    )
    data = read_log(path, vehicle=nps, columns={"psi": "ahrs.psi"})
    _check(data.record, sig)
    assert data.summary.format == "mat73"
    path2 = tmp_path / "v73m.mat"
    matrix = np.column_stack([sig[c] for c in CANON])
    write_mat73(path2, {"data": matrix, "names": list(CANON)})
    _check(read_log(path2, vehicle=nps).record, sig)


def test_mat73_plain_hdf5_without_header_also_read(tmp_path, nps, sig):
    path = tmp_path / "plain.mat"
    write_mat73(path, {c: sig[c] for c in CANON}, header=False)
    _check(read_log(path, vehicle=nps).record, sig)


def test_mat_units_and_gap_segments(tmp_path, nps):
    s = signals(n=1500, dt=0.01)
    keep = np.ones(1500, bool)
    keep[600:700] = False
    cols = {c: s[c][keep] for c in CANON}
    cols["t"] = cols["t"] * 1000.0
    path = tmp_path / "g.mat"
    scipy.io.savemat(path, cols)
    data = read_log(path, vehicle=nps, units={"t": "ms"})
    assert [r.n for r in data.records] == [600, 800]
    assert data.records[1].t[0] == pytest.approx(7.0)


def _error(path, **kw) -> str:
    with pytest.raises(InputError) as info:
        read_log(path, **kw)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


def test_mat_missing_named_variable(tmp_path, nps, sig):
    path = tmp_path / "a.mat"
    scipy.io.savemat(path, {c: sig[c] for c in CANON})
    msg = _error(path, vehicle=nps, columns={"r": "yawrate"})
    assert "columns.r: no variable or column 'yawrate' in the .mat file" in msg and "psi" in msg
    msg = _error(path, vehicle=nps, variable="data")
    assert "variable: no variable 'data' in the .mat file" in msg
    path73 = write_mat73(tmp_path / "b.mat", {c: sig[c] for c in CANON if c != "r"})
    msg = _error(path73, vehicle=nps)
    assert "required channel 'r' is missing" in msg


def test_mat_bad_contents(tmp_path, nps, sig):
    path = tmp_path / "a.mat"
    scipy.io.savemat(path, {c: sig[c] for c in CANON} | {"r": sig["r"][:-1]})
    assert "variable 'r' has 599 samples, 't' has 600" in _error(path, vehicle=nps)
    r = sig["r"].copy()
    r[10] = math.nan
    scipy.io.savemat(path, {c: sig[c] for c in CANON} | {"r": r})
    assert "r (variable 'r'): NaN value at index 11" in _error(path, vehicle=nps)
    matrix = np.column_stack([sig[c] for c in CANON])
    matrix[5, 0] = matrix[4, 0]
    scipy.io.savemat(path, {"data": matrix, "columns": np.array(CANON, dtype=object)})
    assert "duplicated" in _error(path, vehicle=nps) and "row 6 of 'data'" in _error(path, vehicle=nps)


def test_mat_empty_and_not_a_mat_file(tmp_path, nps):
    empty = tmp_path / "e.mat"
    empty.write_bytes(b"")
    assert "the log is empty" in _error(empty, vehicle=nps)
    junk = tmp_path / "j.mat"
    junk.write_bytes(b"this is not matlab\n" * 30)
    assert "not a readable MATLAB .mat file" in _error(junk, vehicle=nps)


def test_mat73_without_h5py_names_the_extra(tmp_path, nps, sig, monkeypatch):
    path = write_mat73(tmp_path / "v.mat", {c: sig[c] for c in CANON})
    import sys

    monkeypatch.setitem(sys.modules, "h5py", None)  # import h5py now raises ImportError
    msg = _error(path, vehicle=nps)
    assert "need h5py: pip install 'auvtui[mat73]'" in msg


def test_mat73_matrix_orientation_as_matlab_has_it(tmp_path):
    """MATLAB stores column-major: a 3x2 matrix is a 2x3 HDF5 dataset; read back as 3x2."""
    import h5py

    from auvtui.logs.matlog import h5_value

    m = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    path = write_mat73(tmp_path / "o.mat", {"m": m, "s": "abc", "names": ["t", "u"]})
    with h5py.File(path, "r") as f:
        assert f["m"].shape == (2, 3)
        np.testing.assert_array_equal(h5_value(f, f["m"]), m)
        assert h5_value(f, f["s"]) == "abc" and h5_value(f, f["names"]) == ["t", "u"]
