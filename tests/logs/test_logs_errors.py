"""Bad trial logs: each refusal is one InputError line naming the file, the row or channel,
the problem and what is allowed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from logs_helpers import CANON, signals, write_csv

from auvtui.errors import InputError
from auvtui.logs import read_log


def _csv(tmp_path, name="bad.csv", n=600, dt=0.02, **changes):
    s = signals(n=n, dt=dt)
    cols = {c: s[c] for c in CANON}
    cols.update(changes)
    return write_csv(tmp_path / name, cols)


def _error(path, **kw) -> str:
    with pytest.raises(InputError) as info:
        read_log(path, **kw)
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(str(path)), text
    return text


def test_missing_required_channel(tmp_path, nps):
    s = signals(n=400)
    path = write_csv(tmp_path / "m.csv", {c: s[c] for c in CANON if c != "q"})
    msg = _error(path, vehicle=nps)
    assert "required channel 'q' is missing" in msg and "columns: {q: NAME}" in msg and "theta" in msg


def test_missing_time_column(tmp_path, nps):
    s = signals(n=400)
    path = write_csv(tmp_path / "no-t.csv", {c: s[c] for c in CANON if c != "t"})
    msg = _error(path, vehicle=nps)
    assert ":1: t: required channel 't' is missing" in msg and "columns: {t: NAME}" in msg and "psi" in msg


def test_unknown_column_and_channel_in_columns(tmp_path, nps):
    path = _csv(tmp_path)
    msg = _error(path, vehicle=nps, columns={"r": "yawrate"})
    assert "columns.r: unknown column 'yawrate'" in msg and "allowed: a column of the header: t, u," in msg
    msg = _error(path, vehicle=nps, columns={"yaw": "r"})
    assert "unknown channel 'yaw'" in msg and "psi" in msg


def test_time_going_backwards_names_the_line(tmp_path, nps):
    s = signals(n=600)
    t = s["t"].copy()
    t[300] = t[298]
    path = _csv(tmp_path, t=t)
    msg = _error(path, vehicle=nps)
    # header on line 1, sample i on line i + 2
    assert ":line 302" not in msg and "line 302" in msg and "goes backwards" in msg
    assert "strictly increasing" in msg


def test_duplicated_time_stamp(tmp_path, nps):
    s = signals(n=600)
    t = s["t"].copy()
    t[101] = t[100]
    msg = _error(_csv(tmp_path, t=t), vehicle=nps)
    assert "duplicated" in msg and "line 103" in msg and "line 102" in msg


@pytest.mark.parametrize("bad,word", [(math.nan, "NaN"), (math.inf, "infinite")])
def test_nan_and_inf_values_name_row_and_channel(tmp_path, nps, bad, word):
    s = signals(n=600)
    r = s["r"].copy()
    r[250] = bad
    msg = _error(_csv(tmp_path, r=r), vehicle=nps)
    assert f"r (column 'r'): {word} value at line 252" in msg and "start_s/end_s" in msg


def test_nan_outside_the_window_is_cut_away(tmp_path, nps):
    s = signals(n=600)
    r = s["r"].copy()
    r[10] = math.nan
    rec = read_log(_csv(tmp_path, r=r), vehicle=nps, start_s=1.0).record
    assert np.isfinite(rec["r"]).all()


def test_log_shorter_than_5_s(tmp_path, nps):
    msg = _error(_csv(tmp_path, n=200, dt=0.02), vehicle=nps)  # 3.98 s
    assert "the log is 3.98 s long" in msg and "at least 5 s" in msg
    msg = _error(_csv(tmp_path, n=600), vehicle=nps, start_s=8.0)
    assert "after trimming" in msg


def test_only_short_stretches_between_gaps(tmp_path, nps):
    s = signals(n=1000, dt=0.01)
    keep = np.ones(1000, bool)
    keep[450:550] = False  # 0 .. 4.49 s and 5.5 .. 9.99 s
    path = write_csv(tmp_path / "g.csv", {c: s[c][keep] for c in CANON})
    msg = _error(path, vehicle=nps)
    assert "no stretch of at least 5 s without a gap" in msg and "1.01 s" in msg


@pytest.mark.parametrize(
    "channel,factor,declared,suspect",
    [
        ("r", 180 / math.pi, None, "deg/s"),  # deg/s declared (by default) as rad/s
        ("p", 180 / math.pi, "rad/s", "deg/s"),
        ("dr", 180 / math.pi, None, "deg"),
        ("theta", 180 / math.pi, None, "deg"),
        ("u", 100.0, None, "cm/s"),
    ],
)
def test_absurd_magnitudes_name_the_suspected_unit(tmp_path, nps, channel, factor, declared, suspect):
    s = signals(n=600)
    values = s[channel] * factor
    if channel == "p":
        values = values * 10  # a real roll rate: 0.18 rad/s = 10 deg/s
    msg = _error(
        _csv(tmp_path, **{channel: values}), vehicle=nps, units={channel: declared} if declared else None
    )
    assert f"{suspect} suspected: declare units: {{{channel}: {suspect}}}" in msg, msg
    assert f"{channel} (column '{channel}')" in msg and "more than an AUV" in msg


def test_heading_in_degrees_declared_as_radians(tmp_path, nps):
    s = signals(n=600)
    msg = _error(_csv(tmp_path, psi=np.degrees(s["psi"])), vehicle=nps)
    assert "deg suspected: declare units: {psi: deg}" in msg


def test_time_in_ms_declared_as_s(tmp_path, nps):
    s = signals(n=600)
    msg = _error(_csv(tmp_path, t=s["t"] * 1000), vehicle=nps)
    assert "median sample interval 20 s" in msg and "ms suspected: declare units: {t: ms}" in msg


def test_unknown_unit_and_unit_of_the_wrong_kind(tmp_path, nps):
    path = _csv(tmp_path)
    msg = _error(path, vehicle=nps, units={"r": "furlong/fortnight"})
    assert "units.r: unknown unit 'furlong/fortnight' (allowed: rad/s, deg/s)" in msg
    msg = _error(path, vehicle=nps, units={"r": "deg"})
    assert "'deg' is a angle unit, not a rate unit" in msg or "'deg' is an angle unit" in msg
    msg = _error(path, vehicle=nps, units={"yaw": "deg"})
    assert "unknown channel 'yaw'" in msg


def test_empty_header_only_and_comment_only_files(tmp_path, nps):
    empty = tmp_path / "e.csv"
    empty.write_text("")
    assert "the log is empty" in _error(empty, vehicle=nps)
    only = tmp_path / "h.csv"
    only.write_text("t,u,v\n")
    assert "header but no data rows" in _error(only, vehicle=nps)
    comments = tmp_path / "c.csv"
    comments.write_text("# nothing\n# here\n")
    assert "only comments" in _error(comments, vehicle=nps)
    numbers = tmp_path / "n.csv"
    numbers.write_text("0,1.5,0\n0.1,1.5,0\n")
    assert "first row holds numbers, not column names" in _error(numbers, vehicle=nps)


def test_binary_file(tmp_path, nps):
    path = tmp_path / "b.csv"
    path.write_bytes(bytes(range(256)) * 40)
    msg = _error(path, vehicle=nps)
    assert "binary file, not a text CSV log" in msg


def test_text_in_a_number_column_and_a_short_row(tmp_path, nps):
    path = _csv(tmp_path)
    lines = path.read_text().splitlines()
    fields = lines[40].split(",")
    fields[6] = "oops"  # column r of data row 39, file line 41
    lines[40] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n")
    msg = _error(path, vehicle=nps)
    assert f"{path}:41: column 'r': 'oops' is not a number" in msg
    lines[40] = "1,2,3"
    path.write_text("\n".join(lines) + "\n")
    msg = _error(path, vehicle=nps)
    assert f"{path}:41:" in msg and "fields" in msg


def test_unknown_format_and_extension_and_missing_file(tmp_path, nps):
    path = _csv(tmp_path)
    assert "unknown log format 'xls'" in _error(path, vehicle=nps, format="xls")
    odd = tmp_path / "run.xyz"
    odd.write_text(path.read_text())
    assert "cannot tell the log format from the extension '.xyz'" in _error(odd, vehicle=nps)
    assert read_log(odd, vehicle=nps, format="csv").record.n == 600
    assert "no such file" in _error(tmp_path / "nope.csv", vehicle=nps)


def test_bad_options(tmp_path, nps):
    path = _csv(tmp_path)
    assert "end_s 3 is not after start_s 4" in _error(path, vehicle=nps, start_s=4, end_s=3)
    assert "start_s 50 is beyond the log's end" in _error(path, vehicle=nps, start_s=50)
    assert "scale.dr: scale must be a finite non-zero number" in _error(path, vehicle=nps, scale={"dr": 0})
    assert "dt 0.0001 s is finer" in _error(path, vehicle=nps, dt=1e-4)
    assert "dt 1 s is coarser" in _error(path, vehicle=nps, dt=1.0)


def _slow_turn(n=1500, dt=0.02):
    """A gentle turn whose rates stay below 3.14 in any unit: r = 0.02 + 0.01 cos(0.3 t) rad/s
    (at most 1.7 deg/s), psi its integral; p, q likewise for phi, theta."""
    s = signals(n=n, dt=dt)
    t = s["t"]
    s["r"], s["psi"] = 0.02 + 0.01 * np.cos(0.3 * t), 0.02 * t + 0.01 / 0.3 * np.sin(0.3 * t)
    s["p"], s["phi"] = 0.015 * np.cos(0.3 * t), 0.05 * np.sin(0.3 * t)
    return s


@pytest.mark.parametrize("rate,angle", [("r", "psi"), ("p", "phi"), ("q", "theta")])
def test_small_rates_in_deg_per_s_caught_by_their_angle(tmp_path, nps, rate, angle):
    s = _slow_turn()
    s[rate] = np.degrees(s[rate])
    assert np.max(np.abs(s[rate])) < math.pi  # the magnitude alone looks plausible
    msg = _error(write_csv(tmp_path / "d.csv", s), vehicle=nps)
    assert f"deg/s suspected for {rate}: declare units: {{{rate}: deg/s}}" in msg
    assert f"{rate} (column '{rate}') and {angle} (column '{angle}')" in msg
    # declared: read, and equal to the rad/s values
    rec = read_log(tmp_path / "d.csv", vehicle=nps, units={rate: "deg/s"}).record
    np.testing.assert_allclose(rec[rate], np.radians(s[rate]), rtol=1e-12)


def test_small_heading_in_degrees_caught_by_r(tmp_path, nps):
    s = _slow_turn()
    s["psi"] = np.degrees(s["psi"])
    msg = _error(write_csv(tmp_path / "h.csv", s), vehicle=nps)
    assert "deg suspected for psi: declare units: {psi: deg}" in msg


def test_rate_with_the_opposite_sign_convention(tmp_path, nps):
    s = _slow_turn()
    s["r"] = -s["r"]
    msg = _error(write_csv(tmp_path / "s.csv", s), vehicle=nps)
    assert "psi turns against r" in msg and "scale: {r: -1}" in msg
    assert read_log(tmp_path / "s.csv", vehicle=nps, scale={"r": -1}).record["r"][0] > 0


def test_line_numbers_count_comment_and_blank_lines(tmp_path, nps):
    s = signals(n=600)
    r = s["r"].copy()
    r[300] = math.nan  # data row 300
    path = _csv(tmp_path, r=r)
    lines = path.read_text().splitlines()
    lines[100:100] = ["# operator note", "", "# another"]  # 3 lines before data row 99
    path.write_text("# file comment\n" + "\n".join(lines) + "\n")
    msg = _error(path, vehicle=nps)
    # header on line 2, data row i on line i + 3, plus 3 inserted lines from row 99 on
    assert "NaN value at line 306" in msg


def test_folder_and_misplaced_variable(tmp_path, nps):
    folder = tmp_path / "run.mat"
    folder.mkdir()
    assert "a folder, not a mat file" in _error(folder, vehicle=nps, format="mat")
    assert "a folder, not a log file" in _error(folder, vehicle=nps)
    assert "a folder, not a log file" in _error(tmp_path, vehicle=nps)
    assert "variable only with format: mat" in _error(_csv(tmp_path), vehicle=nps, variable="data")
