"""Each channel at its own rate: noise taken and spikes judged on a channel's own samples
before resampling, the grid chosen from the channels' rates, the rate rules, the ``noise:``
key, the surge warning on smoothed surge, and a vehicle given by name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from logs_helpers import CANON, ROS_COLUMNS, kinematic_signals, signals, write_csv, write_ros_bag

from auvtui.data.conditioning import despike
from auvtui.errors import InputError
from auvtui.ident.refine.windows import channel_sigmas, input_noise_sigmas
from auvtui.logs import read_log

pytest.importorskip("rosbags", reason="the multi-rate bags need the 'ros' extra (rosbags)")

NOISE = {"u": 0.01, "v": 0.01, "w": 0.01, "dr": 0.0017, "ds": 0.0017, "r": 0.0017}


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """Imu 50 Hz, Odometry 10 Hz, JointState fins 25 Hz, ENU/FLU, white noise on each topic."""
    return write_ros_bag(tmp_path_factory.mktemp("rates") / "run", kinematic_signals(), noise=NOISE)


@pytest.fixture(scope="module")
def bag_data(bag):
    """The default grid: the IMU's 50 Hz, the DVL and the fins interpolated between their samples."""
    return read_log(bag, columns=ROS_COLUMNS, frame="enu-flu", vehicle="remus100")


@pytest.fixture(scope="module")
def bag_coarse(bag):
    """On the DVL's 10 Hz grid: the IMU and the fins averaged."""
    return read_log(bag, columns=ROS_COLUMNS, frame="enu-flu", vehicle="remus100", dt=0.1)


@pytest.mark.parametrize("grid", ["default", "coarse"])
def test_noise_is_estimated_on_each_channels_own_samples(bag_data, bag_coarse, grid):
    data = bag_data if grid == "default" else bag_coarse
    s = data.summary
    for ch in ("u", "v", "w", "dr", "ds", "r"):
        assert s.noise[ch] == pytest.approx(NOISE[ch], rel=0.2), ch
        assert s.noise_source[ch] == "estimated"
    rec = data.record
    assert rec.meta["sigma"] == s.noise and rec.meta["log_dt"]["v"] == pytest.approx(0.1)
    # the refinement's weights and input noise read the native-rate levels: on the 50 Hz grid
    # the 10 Hz DVL is interpolated and its samples look 100 times quieter than the sensor
    sig, src = channel_sigmas([rec], ["v", "w", "r"])
    assert sig["v"] == pytest.approx(0.01, rel=0.2) and sig["w"] == pytest.approx(0.01, rel=0.2)
    assert src == {"v": "estimated", "w": "estimated", "r": "estimated"}
    from auvtui.data.conditioning import noise_sigma

    if grid == "default":
        assert noise_sigma(rec["v"]) < 0.2 * NOISE["v"]  # what interpolated samples would say
    else:  # the IMU averaged onto 10 Hz: its grid values are quieter, its weight is the sensor's
        assert noise_sigma(rec["r"]) < 0.6 * NOISE["r"] and sig["r"] == pytest.approx(NOISE["r"], rel=0.2)
    assert input_noise_sigmas([rec])[0] == pytest.approx(NOISE["dr"], rel=0.2)


def test_despiking_judges_interpolated_channels_on_their_own_samples(bag_data):
    rec = bag_data.record
    reference, counts = despike(rec)
    # a Hampel filter on the interpolated grid flags the interpolation's kinks by the hundred;
    # on the channel's own samples only the Gaussian tail (about 0.3 %) is replaced
    for ch in ("v", "w", "dr", "ds"):
        own = rec.meta["native"][ch][0].size
        assert counts[ch] <= 0.02 * own, (ch, counts[ch], own)
    # a spike in one DVL message is replaced on the own samples, its neighbours untouched
    t, v = rec.meta["native"]["v"]
    spiked = v.copy()
    spiked[100] += 0.5
    grid = np.interp(rec.t, t, spiked)
    states = rec.states.copy()
    states[:, 0] = grid  # v is the first state column
    import dataclasses

    noisy = dataclasses.replace(
        rec, states=states, meta={**rec.meta, "native": {**rec.meta["native"], "v": (t, spiked)}}
    )
    clean, counts = despike(noisy)
    assert counts["v"] >= 1
    k = int(np.argmin(np.abs(rec.t - t[100])))
    assert abs(clean["v"][k] - 0.5 * (v[99] + v[101])) < 1e-12
    far = np.abs(rec.t - t[100]) > 0.25
    np.testing.assert_array_equal(clean["v"][far], reference["v"][far])


def test_the_default_grid_comes_from_the_rates_and_is_said(bag_data, bag_coarse):
    s = bag_data.summary
    imu = ("p", "q", "r", "phi", "theta", "psi")
    assert s.dt == pytest.approx(0.02) and s.grid_set_by == imu
    lines = "\n".join(s.lines())
    assert "grid 0.02 s (50 Hz, the rate of p, q, r, phi, theta, psi)" in lines
    assert "u, v, w, x, y, z 10 Hz (interpolated; fitted at its own samples)" in lines
    assert "dr, ds 25 Hz (interpolated; fitted at its own samples)" in lines
    assert s.to_dict()["grid"] == "the rate of p, q, r, phi, theta, psi"
    coarse = "\n".join(bag_coarse.summary.lines())
    assert "grid 0.1 s (10 Hz, dt given)" in coarse and "p, q, r, phi, theta, psi 50 Hz (averaged)" in coarse


def test_an_explicit_dt_finer_than_the_log_warns_and_beyond_4x_is_refused(tmp_path, nps):
    s = signals(n=1001, dt=0.05)
    path = write_csv(tmp_path / "l.csv", {c: s[c] for c in CANON})
    data = read_log(path, vehicle=nps, dt=0.02)
    assert data.record.dt == 0.02 and data.summary.grid_set_by == ()
    assert any("2.5 times finer than the log's finest channel" in w for w in data.summary.warnings)
    with pytest.raises(InputError, match=r"dt: dt 0.01 s is 5 times finer.*allowed: 0.0125 s <= dt"):
        read_log(path, vehicle=nps, dt=0.01)
    assert read_log(path, vehicle=nps, dt=0.1).summary.warnings == []


def test_a_coarse_log_is_refused_even_with_an_explicit_dt(tmp_path, nps):
    """2.5 Hz with dt 0.1 was upsampled 4x without a word."""
    s = signals(n=101, dt=0.4)
    path = write_csv(tmp_path / "c.csv", {c: s[c] for c in CANON})
    with pytest.raises(InputError, match=r"median sample interval 0.4 s is coarser.*every 0.2 s"):
        read_log(path, vehicle=nps, dt=0.1)


def test_log_entry_dt_has_the_readers_range():
    from auvtui.sessions.logentry import LogEntry

    assert LogEntry(file="a.csv", dt=0.001).dt == 0.001
    with pytest.raises(InputError, match=r"dt.*0.001 to 0.2 s"):
        LogEntry(file="a.csv", dt=0.0005)


def test_noise_key_in_the_files_units_overrides_the_estimate(tmp_path, nps):
    s = signals(n=1001)
    cols = {c: s[c] for c in CANON}
    cols["r"] = np.degrees(s["r"])
    path = write_csv(tmp_path / "n.csv", cols)
    data = read_log(path, vehicle=nps, units={"r": "deg/s"}, scale={"dr": -1}, noise={"r": 0.1, "dr": 0.2})
    summ, rec = data.summary, data.record
    assert summ.noise["r"] == pytest.approx(0.1 * math.pi / 180, rel=1e-12)
    assert summ.noise["dr"] == pytest.approx(0.2, rel=1e-12)  # |scale| times
    assert summ.noise_source["r"] == "given" and summ.noise_source["v"] == "estimated"
    assert rec.meta["sigma"]["r"] == summ.noise["r"] and rec.meta["sigma_source"]["r"] == "given"
    assert "given: r, dr, the rest estimated" in "\n".join(summ.lines())
    sig, src = channel_sigmas([rec], ["r", "v"])
    assert sig["r"] == summ.noise["r"] and src == {"r": "given", "v": "estimated"}
    with pytest.raises(InputError, match=r"noise.r: noise must be a positive number"):
        read_log(path, vehicle=nps, noise={"r": 0})


def test_surge_variation_is_judged_on_smoothed_surge(tmp_path, nps):
    """Raw noisy u spans 20 % of a constant 1.5 m/s; smoothed over 2 s, under 3 %."""
    rng = np.random.default_rng(2)
    s = signals(n=3001)
    cols = {c: s[c] for c in CANON}
    cols["u"] = 1.5 + 0.05 * rng.standard_normal(3001)
    data = read_log(write_csv(tmp_path / "q.csv", cols), vehicle=nps)
    assert data.summary.surge["variation_pct"] < 3.0 and data.summary.warnings == []
    cols["u"] = 1.5 + 0.15 * np.sin(0.1 * s["t"]) + 0.05 * rng.standard_normal(3001)
    data = read_log(write_csv(tmp_path / "v.csv", cols), vehicle=nps)
    assert data.summary.surge["variation_pct"] == pytest.approx(20.0, abs=1.5)
    variation = round(data.summary.surge["variation_pct"])
    assert any(w.startswith(f"surge varies by {variation} % (") for w in data.summary.warnings)


def test_a_vehicle_is_given_by_name(tmp_path):
    s = signals(n=600)
    path = write_csv(tmp_path / "r.csv", {c: s[c] for c in CANON if c != "db"})
    rec = read_log(path, vehicle="remus100").record  # REMUS has no bow planes: db may be absent
    assert rec.vehicle == "remus100" and pytest.approx(1.33) == rec.L
    with pytest.raises(InputError, match=r"vehicle: unknown vehicle 'nope'.*npsauv2, remus100"):
        read_log(path, vehicle="nope")
    with pytest.raises(InputError, match=r"required channel 'db' is missing; npsauv2 has a bow plane"):
        read_log(path, vehicle="npsauv2")
