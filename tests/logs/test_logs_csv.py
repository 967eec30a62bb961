"""CSV trial logs: canonical layout, columns/units/scale, resampling, unwrap, gaps, trimming."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from logs_helpers import CANON, signals, write_csv

from auvtui.errors import InputError
from auvtui.logs import read_log


def test_canonical_csv_reads_every_channel_on_its_own_grid(tmp_path, nps):
    s = signals(n=1001, dt=0.02, t0=3.0)
    path = write_csv(tmp_path / "run.csv", {c: s[c] for c in CANON}, header_comment="trial 3")
    data = read_log(path, vehicle=nps)
    rec = data.record
    assert rec.n == 1001 and rec.dt == pytest.approx(0.02, rel=1e-12)
    assert rec.t[0] == 3.0 and rec.t[-1] == pytest.approx(23.0, abs=1e-12)
    for ch in CANON:
        np.testing.assert_allclose(rec[ch], s[ch], rtol=0, atol=1e-14, err_msg=ch)
    assert rec.vehicle == "npsauv2" and rec.L == nps.L and rec.source == str(path)
    assert rec.present == frozenset(CANON)
    assert np.isnan(rec["x"]).all() and rec.accelerations is None
    assert rec.label == "run.csv"
    summ = data.summary
    assert summ.samples == 1001 and summ.duration_s == pytest.approx(20.0)
    assert summ.rate_hz == pytest.approx(50.0) and summ.gaps == [] and len(summ.segments) == 1
    # u = 1.5 + 0.05 sin(0.2 t), t in [3, 23]: sin(0.2 t) reaches +1 at t = 7.85 and -1 at 23.56
    # (outside); the range is of u smoothed over 2 s (a moving mean: the sine times
    # sinc = sin(0.2) / 0.2), whose last value is centred 1 s before the end
    sinc = math.sin(0.2) / 0.2
    assert summ.surge["max"] == pytest.approx(1.5 + 0.05 * sinc, abs=1e-5)
    assert summ.surge["min"] == pytest.approx(1.5 + 0.05 * sinc * math.sin(0.2 * 22.0), abs=2e-4)
    assert summ.surge["mean"] == pytest.approx(float(np.mean(s["u"])), abs=1e-12)
    assert summ.ranges["psi"][0] == pytest.approx(0.6 + 0.5 * math.sin(0.9))
    d = summ.to_dict()
    assert d["units"]["r"] == "rad/s" and d["segments"] == [{"start_s": 0.0, "end_s": 20.0, "samples": 1001}]


def test_optional_position_and_accelerations(tmp_path, nps):
    s = signals(n=400)
    cols = {c: s[c] for c in CANON}
    cols["x"] = 1.5 * s["t"]
    cols["z"] = np.full(400, 10.0)
    cols["r_dot"] = 0.05 * np.cos(0.3 * s["t"] + 4)
    data = read_log(write_csv(tmp_path / "a.csv", cols), vehicle=nps)
    rec = data.record
    np.testing.assert_allclose(rec["x"], 1.5 * s["t"], atol=1e-13)
    assert np.isnan(rec["y"]).all() and (rec["z"] == 10.0).all()
    assert rec.accelerations is not None and np.isnan(rec["v_dot"]).all()
    np.testing.assert_allclose(rec["r_dot"], cols["r_dot"], atol=1e-15)
    assert {"x", "z", "r_dot"} <= rec.present and "y" not in rec.present


def test_propeller_rpm_passed_through_in_its_unit(tmp_path, nps):
    """rpm is an optional channel: absent it is None; logged (here in rev/s) it is held in
    rev/min, resampled like the others."""
    s = signals(n=400)
    cols = {c: s[c] for c in CANON}
    assert read_log(write_csv(tmp_path / "none.csv", cols), vehicle=nps).record.rpm is None
    cols["rpm"] = 20.0 + 0.5 * np.sin(0.1 * s["t"])  # rev/s
    rec = read_log(write_csv(tmp_path / "rpm.csv", cols), vehicle=nps, units={"rpm": "rev/s"}).record
    np.testing.assert_allclose(rec["rpm"], 60.0 * cols["rpm"], rtol=1e-13)
    assert "rpm" in rec.present and rec.slice(10, 20).rpm.shape == (10,)
    cols["rpm"] = np.full(400, 1e6)
    with pytest.raises(InputError, match="rpm"):
        read_log(write_csv(tmp_path / "bad.csv", cols), vehicle=nps)


@pytest.mark.parametrize("delimiter", [",", ";", "\t", "|", " "])
def test_delimiter_sniffed_and_comments_and_extra_columns(tmp_path, nps, delimiter):
    s = signals(n=300)
    path = tmp_path / "a.csv"
    write_csv(
        path,
        {c: s[c] for c in CANON},
        delimiter=delimiter,
        header_comment="made by hand",
        extra={"mode": ["auto"] * 300},
    )
    lines = path.read_text().splitlines()
    lines.insert(100, "# a comment among the data")
    lines.insert(50, "")
    path.write_text("\n".join(lines) + "\n")
    rec = read_log(path, vehicle=nps).record
    assert rec.n == 300
    np.testing.assert_allclose(rec["r"], s["r"], atol=1e-15)


def test_columns_units_and_scale(tmp_path, nps):
    s = signals(n=500)
    deg = 180.0 / math.pi
    cols = {
        "time_ms": s["t"] * 1000.0,
        "speed_kn": s["u"] / 0.5144444444444445,
        "v": s["v"] * 100.0,
        "w": s["w"],
        "p": s["p"] * deg,
        "q": s["q"],
        "yaw_rate": s["r"] * deg,
        "phi": s["phi"],
        "theta": s["theta"] * deg,
        "heading": s["psi"] * deg,
        "rudder": -s["dr"] * deg,
        "ds": s["ds"],
        "db": s["db"],
    }
    path = write_csv(tmp_path / "own.csv", cols)
    data = read_log(
        path,
        vehicle=nps,
        columns={"t": "time_ms", "u": "speed_kn", "r": "yaw_rate", "psi": "heading", "dr": "rudder"},
        units={
            "t": "ms",
            "u": "knots",
            "v": "cm/s",
            "p": "deg/s",
            "r": "deg/s",
            "theta": "deg",
            "psi": "deg",
            "dr": "deg",
        },
        scale={"dr": -1},
    )
    rec = data.record
    for ch in CANON:
        np.testing.assert_allclose(rec[ch], s[ch], rtol=1e-12, atol=1e-14, err_msg=ch)
    assert data.summary.units["u"] == "knots" and data.summary.columns["r"] == "yaw_rate"


def test_unit_factors_typed_from_tables(tmp_path, nps):
    """1 knot = 1852 m / 3600 s; 1 deg = pi/180 rad (typed, not taken from the code)."""
    s = signals(n=300)
    cols = {c: s[c] for c in CANON}
    cols["u"] = np.full(300, 3.0)  # knots
    cols["r"] = np.full(300, 10.0)  # deg/s
    cols["x"] = np.full(300, 250.0)  # cm
    rec = read_log(
        write_csv(tmp_path / "u.csv", cols), vehicle=nps, units={"u": "kn", "r": "deg/s", "x": "cm"}
    ).record
    assert rec["u"][0] == pytest.approx(1.5433333333, rel=1e-9)
    assert rec["r"][0] == pytest.approx(0.17453292519943295, rel=1e-12)
    assert rec["x"][0] == pytest.approx(2.5)


def test_heading_unwrapped(tmp_path, nps):
    s = signals(n=2000, dt=0.05)  # psi = 0.2 t: 20 rad over 100 s
    cols = {c: s[c] for c in CANON}
    cols["psi"] = np.degrees(np.mod(s["psi"] + math.pi, 2 * math.pi) - math.pi)  # wrapped to +-180 deg
    rec = read_log(write_csv(tmp_path / "h.csv", cols), vehicle=nps, units={"psi": "deg"}).record
    np.testing.assert_allclose(rec["psi"], s["psi"], atol=1e-12)


def test_irregular_time_stamps_resampled_linearly(tmp_path, nps):
    rng = np.random.default_rng(1)
    n = 1200
    t = np.cumsum(rng.uniform(0.008, 0.012, n))  # 10 ms median, jittered
    s = signals(n=n)
    cols = {c: s[c] for c in CANON}
    cols["t"] = t
    cols["r"] = 0.3 + 0.002 * t  # linear: interpolation is exact
    cols["psi"] = 0.3 * t
    data = read_log(write_csv(tmp_path / "j.csv", cols), vehicle=nps, dt=0.01)
    rec = data.record
    assert rec.dt == 0.01
    np.testing.assert_allclose(np.diff(rec.t), 0.01, rtol=1e-9)
    assert rec.t[0] == t[0] and rec.t[-1] <= t[-1] < rec.t[-1] + 0.01
    np.testing.assert_allclose(rec["r"], 0.3 + 0.002 * rec.t, atol=1e-15)
    np.testing.assert_allclose(rec["psi"], 0.3 * rec.t, atol=1e-13)
    # the default grid is the median interval
    assert read_log(write_csv(tmp_path / "j.csv", cols), vehicle=nps).record.dt == pytest.approx(
        float(np.median(np.diff(t))), rel=1e-9
    )


def test_coarser_grid_averages(tmp_path, nps):
    s = signals(n=1001, dt=0.01)
    cols = {c: s[c] for c in CANON}
    rec = read_log(write_csv(tmp_path / "c.csv", cols), vehicle=nps, dt=0.025).record
    assert rec.n == 401 and rec.t[-1] == pytest.approx(10.0)
    # each grid value is the line fitted to the 10 ms samples within +-12.5 ms (2 or 3 of them):
    # for a smooth signal off by at most its curvature x the samples' spread, 0.15 0.09 (0.01)^2
    exact = 0.2 + 0.15 * np.cos(0.3 * rec.t)  # r
    err = np.max(np.abs(rec["r"] - exact))
    assert 0 < err < 0.15 * 0.09 * 0.01**2
    # white noise is averaged down, not thrown away: 2.5 samples per grid value
    rng = np.random.default_rng(4)
    cols["r"] = 0.3 + 0.01 * rng.standard_normal(1001)
    noisy = read_log(write_csv(tmp_path / "n.csv", cols), vehicle=nps, dt=0.025).record
    assert np.std(noisy["r"][1:-1]) == pytest.approx(0.01 / math.sqrt(2.5), rel=0.15)


def test_gap_splits_into_segments_short_dropout_bridged(tmp_path, nps):
    s = signals(n=2001, dt=0.01)  # 0 .. 20 s
    keep = np.ones(2001, bool)
    keep[800:900] = False  # 1 s gap after t = 7.99
    keep[1500] = False  # one missing sample: bridged
    cols = {c: s[c][keep] for c in CANON}
    cols["r"] = 0.5 * cols["t"] / 20  # linear, so the bridged sample is exact
    data = read_log(write_csv(tmp_path / "g.csv", cols), vehicle=nps)
    assert len(data) == 2
    a, b = data.records
    assert a.t[0] == 0.0 and a.t[-1] == pytest.approx(7.99) and a.n == 800
    assert b.t[0] == pytest.approx(9.0) and b.t[-1] == pytest.approx(20.0) and b.n == 1101
    np.testing.assert_allclose(b["r"], 0.5 * b.t / 20, atol=1e-15)
    assert a.label == "g.csv [segment 1/2]" and b.meta["segment"] == 2
    g = data.summary.gaps
    assert len(g) == 1 and g[0].start_s == pytest.approx(7.99) and g[0].length_s == pytest.approx(1.01)
    with pytest.raises(ValueError, match="2 segments"):
        _ = data.record


def test_short_stretch_dropped_and_reported(tmp_path, nps):
    s = signals(n=2001, dt=0.01)
    keep = np.ones(2001, bool)
    keep[300:350] = False  # stretch 0 .. 2.99 s is too short
    data = read_log(write_csv(tmp_path / "g.csv", {c: s[c][keep] for c in CANON}), vehicle=nps)
    assert len(data) == 1 and data.record.t[0] == pytest.approx(3.5)
    assert data.summary.dropped == [{"start_s": 0.0, "end_s": pytest.approx(2.99)}]


def test_trimming_window(tmp_path, nps):
    s = signals(n=2001, dt=0.01, t0=100.0)
    data = read_log(
        write_csv(tmp_path / "w.csv", {c: s[c] for c in CANON}), vehicle=nps, start_s=2.5, end_s=12.5
    )
    rec = data.record
    assert rec.t[0] == pytest.approx(102.5) and rec.t[-1] == pytest.approx(112.5) and rec.n == 1001
    np.testing.assert_allclose(rec["q"], s["q"][250:1251], atol=1e-15)
    assert data.summary.window_s == (2.5, 12.5)


def test_surface_the_vehicle_lacks_may_be_absent(tmp_path, remus, nps):
    s = signals(n=400)
    cols = {c: s[c] for c in CANON if c != "db"}
    rec = read_log(write_csv(tmp_path / "r.csv", cols), vehicle=remus).record
    assert "db" not in rec.present and (rec["db"] == 0.0).all()
    with pytest.raises(InputError, match=r"required channel 'db' is missing; npsauv2 has a bow plane"):
        read_log(tmp_path / "r.csv", vehicle=nps)
    no_rudder = replace(nps, limits={**nps.limits, "rudder": replace(nps.limits["rudder"], max_deg=0.0)})
    cols = {c: s[c] for c in CANON if c != "dr"}
    assert "dr" not in read_log(write_csv(tmp_path / "n.csv", cols), vehicle=no_rudder).record.present


@pytest.mark.slow
def test_logs_package_loads_no_textual_and_no_optional_reader():
    import subprocess
    import sys

    code = (
        "import sys, auvtui.logs; bad = [m for m in ('textual', 'rich', 'h5py', 'rosbags') "
        "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr


def test_readme_documents_the_format_and_every_unit():
    """The log documentation (docs/logs.md) shows the canonical header and lists exactly the units read."""
    import re
    from pathlib import Path

    from auvtui.logs import UNITS

    text = Path(__file__).resolve().parents[2].joinpath("docs", "logs.md").read_text()
    section = text.split("\n# Trial log files", 1)[1]  # the file's last section
    assert "\n" + ",".join(CANON) + "\n" in section
    listed = section.split("Units: ", 1)[1].split("A unit of the wrong kind", 1)[0]
    names = set(re.findall(r"`([^`]+)`", listed))
    words = {w for group in names for w in group.split()} - {"kn", "kt"}
    assert words == {u for table in UNITS.values() for u in table}


def test_latin1_comment_crlf_bom_and_quoted_header(tmp_path, nps):
    s = signals(n=300)
    path = write_csv(tmp_path / "w.csv", s)
    lines = path.read_text().splitlines()
    lines[0] = "\ufeff" + ",".join(f'"{c}"' for c in CANON)
    body = ("\r\n".join(lines) + "\r\n").encode("utf-8")
    path.write_bytes(body[:3] + b"# heading in \xb0 (Latin-1)\r\n" + body[3:])  # BOM first
    rec = read_log(path, vehicle=nps).record
    np.testing.assert_allclose(rec["psi"], s["psi"], atol=1e-15)


def test_high_sensor_noise_at_100_hz_is_no_unit_error(tmp_path, nps):
    """The 'high' noise preset (20 x low: 0.007 rad/s gyro, 0.035 rad heading, 0.017 rad roll and
    pitch, 0.1 m/s velocities) at 100 Hz with a few spikes: read, not taken for a wrong unit."""
    rng = np.random.default_rng(3)
    s = signals(n=6001, dt=0.01)
    sigma = {
        "p": 6.98e-3,
        "q": 6.98e-3,
        "r": 6.98e-3,
        "phi": 1.75e-2,
        "theta": 1.75e-2,
        "psi": 3.49e-2,
        "v": 0.1,
        "w": 0.1,
    }
    for ch, sd in sigma.items():
        s[ch] = s[ch] + sd * rng.standard_normal(s[ch].size)
    s["r"][[100, 2500, 4000]] = 4.0  # gyro spikes above pi rad/s
    data = read_log(write_csv(tmp_path / "noisy.csv", s), vehicle=nps)
    assert data.record.n == 6001


@pytest.mark.parametrize(
    "channel,unit,factor",
    [
        ("t", "s", 1.0),
        ("t", "ms", 1e-3),
        ("t", "us", 1e-6),
        ("t", "ns", 1e-9),
        ("t", "min", 60.0),
        ("u", "m/s", 1.0),
        ("u", "cm/s", 0.01),
        ("v", "mm/s", 0.001),
        ("u", "knots", 0.5144444444444444),
        ("u", "kn", 0.5144444444444444),
        ("u", "kt", 0.5144444444444444),
        ("w", "km/h", 0.2777777777777778),
        ("u", "ft/s", 0.3048),
        ("r", "rad/s", 1.0),
        ("p", "deg/s", 0.017453292519943295),
        ("psi", "rad", 1.0),
        ("dr", "deg", 0.017453292519943295),
        ("theta", "degrees", 0.017453292519943295),
        ("x", "m", 1.0),
        ("y", "cm", 0.01),
        ("z", "mm", 0.001),
        ("x", "km", 1000.0),
        ("z", "ft", 0.3048),
        ("v_dot", "m/s^2", 1.0),
        ("w_dot", "cm/s^2", 0.01),
        ("v_dot", "g", 9.80665),
        ("r_dot", "rad/s^2", 1.0),
        ("q_dot", "deg/s^2", 0.017453292519943295),
    ],
)
def test_every_unit_factor_typed_from_tables(channel, unit, factor):
    from auvtui.logs.channels import unit_factor

    assert unit_factor(channel, unit)[1] == pytest.approx(factor, rel=1e-12)


def test_command_line_summary_and_error(tmp_path):
    import subprocess
    import sys

    s = signals(n=600)
    path = write_csv(tmp_path / "run.csv", {**s, "psi": np.degrees(s["psi"])})
    run = [sys.executable, "-m", "auvtui.logs", str(path)]
    ok = subprocess.run([*run, "--units", "psi=deg", "--yaml"], capture_output=True, text=True, check=False)
    assert ok.returncode == 0, ok.stderr
    assert "samples: 600" in ok.stdout and "psi: deg" in ok.stdout and "rate_hz: 50.0" in ok.stdout
    bad = subprocess.run(run, capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.startswith(f"auvtui: error: {path}: psi") and bad.stderr.count("\n") == 1


@pytest.mark.parametrize("rate_hz", [10.0, 5.0])
def test_ten_and_five_hz_logs_are_read(tmp_path, nps, rate_hz):
    # logs of small vehicles are often 5-10 Hz; the grid keeps the log's own step
    s = signals(n=int(60 * rate_hz) + 1, dt=1.0 / rate_hz)
    rec = read_log(write_csv(tmp_path / "slow.csv", {c: s[c] for c in CANON}), vehicle=nps).record
    assert rec.dt == pytest.approx(1.0 / rate_hz) and rec.duration == pytest.approx(60.0)
    np.testing.assert_allclose(rec["r"], 0.2 + 0.15 * np.cos(0.3 * rec.t), atol=1e-12)


def test_logs_coarser_than_five_hz_are_refused(tmp_path, nps):
    from auvtui.errors import InputError

    s = signals(n=121, dt=0.25)
    with pytest.raises(InputError, match=r"median sample interval 0.25 s is coarser.*every 0.2 s"):
        read_log(write_csv(tmp_path / "four.csv", {c: s[c] for c in CANON}), vehicle=nps)
