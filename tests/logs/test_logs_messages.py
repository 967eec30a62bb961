"""Refusals that used to mislead or crash: each names the file, the channel and the real cause."""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from logs_helpers import BAG_COLUMNS, CANON, signals, write_csv

from auvtui.errors import InputError
from auvtui.logs import read_log


def _error(path, **kw) -> str:
    with pytest.raises(InputError) as info:
        read_log(path, **kw)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


def _cols(n=600, dt=0.02, **changes):
    s = signals(n=n, dt=dt)
    cols = {c: s[c] for c in CANON}
    cols.update(changes)
    return cols


def test_a_long_comment_preamble_and_a_long_header_are_read(tmp_path, nps):
    cols = _cols()
    path = write_csv(tmp_path / "p.csv", cols)
    body = path.read_text()
    preamble = "".join(f"# calibration line {k}: " + "x" * 60 + "\n" for k in range(2000))  # ~150 kB
    (tmp_path / "pre.csv").write_text(preamble + body)
    assert read_log(tmp_path / "pre.csv", vehicle=nps).record.n == 600
    # a header longer than 64 KiB (thousands of extra columns)
    header, *rows = body.splitlines()
    extra = [f"aux_channel_{k:05d}" for k in range(5000)]
    wide = [",".join([header, *extra])] + [",".join([row, *("0" for _ in extra)]) for row in rows[:300]]
    (tmp_path / "wide.csv").write_text("\n".join(wide) + "\n")
    assert read_log(tmp_path / "wide.csv", vehicle=nps).record.n == 300


def test_cr_only_line_ends_are_read_with_their_line_numbers(tmp_path, nps):
    body = write_csv(tmp_path / "lf.csv", _cols()).read_text()
    cr = tmp_path / "cr.csv"
    cr.write_bytes(body.replace("\n", "\r").encode())
    assert read_log(cr, vehicle=nps).record.n == 600
    bad = body.splitlines()
    bad[11] = bad[11].replace(bad[11].split(",")[3], "oops", 1)
    cr.write_bytes("\r".join(bad).encode())
    assert f"{cr}:12: w (column 'w')" in _error(cr, vehicle=nps) or ":12:" in _error(cr, vehicle=nps)


def test_time_in_ms_declared_on_a_seconds_log_names_t_not_psi(tmp_path, nps):
    msg = _error(write_csv(tmp_path / "s.csv", _cols()), vehicle=nps, units={"t": "ms"})
    assert "t (column 't'): median sample interval 2e-05 s is finer than 0.001 s" in msg
    assert "s suspected: declare units: {t: s}" in msg and "psi" not in msg


def test_surge_at_or_below_zero_names_the_log_and_u(tmp_path, nps):
    cols = _cols()
    cols["u"] = -cols["u"]
    msg = _error(write_csv(tmp_path / "back.csv", cols), vehicle=nps)
    assert "u (column 'u'): surge u is at or below 0 in 100 % of the samples" in msg
    assert "scale: {u: -1}" in msg


def test_bag_topics_without_time_overlap_say_so(tmp_path, nps):
    pytest.importorskip("rosbags")
    from logs_helpers import ROS_COLUMNS, kinematic_signals, write_ros_bag

    bag = write_ros_bag(tmp_path / "apart", kinematic_signals(n=600), odom_offset_ns=400 * 10**9)
    msg = _error(bag, columns=ROS_COLUMNS, frame="enu-flu", vehicle="remus100")
    assert "time stamps share no time span: /odom 400 to 411.9 s" in msg
    assert "/imu/data 0 to 11.98 s" in msg and "-4" not in msg.split("span:")[1]


def test_one_row_and_empty_logs_are_refused_cleanly(tmp_path, nps):
    cols = _cols(n=1)
    msg = _error(write_csv(tmp_path / "one.csv", cols), vehicle=nps)
    assert "only 1 sample in the log" in msg
    import scipy.io

    scipy.io.savemat(tmp_path / "empty.mat", {c: np.zeros(0) for c in CANON})
    assert "no samples in the log (empty channels)" in _error(tmp_path / "empty.mat", vehicle=nps)
    from logs_helpers import write_mat73

    write_mat73(tmp_path / "e73.mat", {c: np.zeros((0,)) for c in CANON})
    assert "no samples" in _error(tmp_path / "e73.mat", vehicle=nps)


def test_a_lone_huge_value_is_refused_with_its_line(tmp_path, nps):
    cols = _cols()
    cols["v"] = cols["v"].copy()
    cols["v"][100] = 1e308
    msg = _error(write_csv(tmp_path / "huge.csv", cols), vehicle=nps)
    assert f"{tmp_path / 'huge.csv'}: v (column 'v'): value 1e+308 m/s at line 102 is no v reading" in msg
    cols = _cols()
    cols["t"] = cols["t"].copy()
    cols["t"][-1] = 1.7e308
    cols["t"][-2] = 1e308
    msg = _error(write_csv(tmp_path / "t.csv", cols), vehicle=nps, units={"t": "min"})
    assert "time stamp is inf at line" in msg


def test_a_fifo_named_as_a_log_is_refused_at_once(tmp_path, nps):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    for name, kw in (("pipe.csv", {}), ("pipe.mat", {}), ("pipe.bag", {"columns": BAG_COLUMNS})):
        os.mkfifo(tmp_path / name)
        started = time.monotonic()
        msg = _error(tmp_path / name, vehicle=nps, **kw)
        assert "a FIFO (named pipe), not a regular file" in msg
        assert time.monotonic() - started < 10  # never blocks waiting for a writer


def test_a_fifo_inside_a_bag_folder_is_refused(tmp_path, nps):
    pytest.importorskip("rosbags")
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs here")
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    os.mkfifo(folder / "bag_0.db3")
    msg = _error(folder, vehicle=nps, columns=BAG_COLUMNS)
    assert "bag_0.db3 in the bag folder is a FIFO (named pipe)" in msg
