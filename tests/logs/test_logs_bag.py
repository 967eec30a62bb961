"""ROS 1 and ROS 2 bags (built here with rosbags' writers): topic:field mapping, quaternions,
channels at different rates on one grid, header stamps, bad bags."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="the ROS bag reader needs the 'ros' extra (rosbags)")

from logs_helpers import BAG_COLUMNS, write_bag

from auvtui.errors import InputError
from auvtui.logs import read_log
from auvtui.logs.baglog import quaternion_to_euler


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return {1: write_bag(root / "trial.bag", 1), 2: write_bag(root / "trial2", 2)}


def _mean5(omega: float) -> float:
    """The mean of cos(omega (t + d)) over the 5 IMU samples d = 0, +-0.02, +-0.04 s of a 0.1 s
    grid interval, over cos(omega t): what averaging a 50 Hz sinusoid onto 10 Hz keeps."""
    return (1 + 2 * math.cos(0.02 * omega) + 2 * math.cos(0.04 * omega)) / 5


@pytest.mark.parametrize("ros", [1, 2])
def test_bag_channels_on_one_grid(bags, nps, ros):
    data = read_log(bags[ros], vehicle=nps, columns=BAG_COLUMNS)
    rec = data.record
    t = rec.t
    # the 50 Hz IMU is the finest fitted channel: it sets the grid (no gyro sample averaged
    # away); the grid starts at the earliest stamp
    assert rec.dt == pytest.approx(0.02, rel=1e-9) and t[0] == 0.0 and t[-1] == pytest.approx(8.0)
    assert rec.n == 401 and data.summary.grid_set_by == ("p", "q", "r", "phi", "theta", "psi")
    # the IMU's samples sit on the grid: copied
    np.testing.assert_allclose(rec["p"], 0.05 * np.cos(t), atol=1e-12)
    np.testing.assert_allclose(rec["theta"], 0.03 * np.cos(t), atol=1e-9)
    # the 10 Hz DVL, the 20 Hz fins and the 5 Hz depth are interpolated (linear: exact), and the
    # grid instants of their own samples kept: every 5th and every 10th; of the fins' samples
    # (every 2.5 grid steps) those half a step off the grid are no grid instant's sample
    np.testing.assert_allclose(rec["u"], 1.5 + 0.01 * t, atol=1e-12)
    np.testing.assert_allclose(rec["v"], 0.02 - 0.001 * t, atol=1e-12)
    np.testing.assert_allclose(rec["w"], 0.005 * t, atol=1e-12)
    np.testing.assert_allclose(rec["dr"], 0.001 * t, atol=1e-12)
    np.testing.assert_allclose(rec["ds"], -0.002 * t, atol=1e-12)
    np.testing.assert_allclose(rec["db"], 0.0005 * t, atol=1e-12)
    np.testing.assert_allclose(rec["z"], 10 + 0.1 * t, atol=1e-12)
    from auvtui.data.record import sampled_at

    assert np.array_equal(np.flatnonzero(sampled_at(rec, "v")), np.arange(0, 401, 5))
    assert np.array_equal(np.flatnonzero(sampled_at(rec, "z")), np.arange(0, 401, 10))
    assert np.array_equal(np.flatnonzero(sampled_at(rec, "dr")), np.arange(0, 401, 5))
    assert sampled_at(rec, "r") is None
    # on a 0.1 s grid the 50 Hz IMU is averaged over each grid interval (5 samples): a sinusoid
    # keeps the factor _mean5(omega); the first and last grid points (their windows cut by the
    # log's ends) are interpolated, so exact
    rec = read_log(bags[ros], vehicle=nps, columns=BAG_COLUMNS, dt=0.1).record
    t = rec.t
    assert rec.n == 81 and sampled_at(rec, "v") is None and sampled_at(rec, "z").sum() == 41
    np.testing.assert_allclose(rec["dr"], 0.001 * t, atol=1e-12)  # 20 Hz averaged: linear, exact
    inner = slice(1, -1)
    for ch, want, omega in (
        ("p", 0.05 * np.cos(t), 1.0),
        ("q", -0.03 * np.sin(t), 1.0),
        ("phi", 0.05 * np.sin(t), 1.0),
        ("theta", 0.03 * np.cos(t), 1.0),
    ):
        np.testing.assert_allclose(rec[ch][inner], _mean5(omega) * want[inner], atol=1e-9, err_msg=ch)
        assert rec[ch][0] == pytest.approx(want[0], abs=1e-9)
    np.testing.assert_allclose(
        rec["r"][inner], (0.5 + 0.1 * _mean5(0.5) * np.sin(0.5 * t))[inner], atol=1e-12
    )
    # orientation quaternion -> ZYX Euler angles, heading unwrapped past +-pi
    psi = 0.5 * t + 0.2 * (1 - _mean5(0.5) * np.cos(0.5 * t))
    np.testing.assert_allclose(rec["psi"][inner], psi[inner], atol=1e-9)
    assert rec["psi"][-1] > math.pi
    summ = data.summary
    assert summ.format == f"rosbag{ros}"
    assert summ.log_dt["u"] == pytest.approx(0.1) and summ.log_dt["dr"] == pytest.approx(0.05)
    assert summ.log_dt["z"] == pytest.approx(0.2) and summ.columns["r"] == "/imu/data:angular_velocity.z"
    assert "x" not in rec.present and "z" in rec.present
    # the fit weights are the sensors' own noise, not the averages': time-rate independent
    assert set(rec.meta["native"]) == {"p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db", "z"}
    # an explicit dt on the IMU's rate interpolates the DVL instead
    fine = read_log(bags[ros], vehicle=nps, columns=BAG_COLUMNS, dt=0.02).record
    assert fine.n == 401
    np.testing.assert_allclose(fine["r"], 0.5 + 0.1 * np.sin(0.5 * fine.t), atol=1e-12)
    np.testing.assert_allclose(fine["u"], 1.5 + 0.01 * fine.t, atol=1e-12)


def test_header_stamps_used_not_bag_time(bags, nps):
    # the writer delays IMU and DVL messages by 3 ms: stamps, not bag times, set the grid
    rec = read_log(bags[1], vehicle=nps, columns=BAG_COLUMNS, dt=0.02).record
    np.testing.assert_allclose(rec["r"], 0.5 + 0.1 * np.sin(0.5 * rec.t), atol=1e-12)


def test_quaternion_to_euler_against_hand_values():
    # 90 deg yaw: q = (0, 0, sin 45, cos 45)
    s = math.sqrt(0.5)
    phi, theta, psi = quaternion_to_euler(*(np.array([v]) for v in (0.0, 0.0, s, s)))
    assert (
        psi[0] == pytest.approx(math.pi / 2) and phi[0] == pytest.approx(0) and theta[0] == pytest.approx(0)
    )
    # 30 deg roll: q = (sin 15, 0, 0, cos 15)
    phi, theta, psi = quaternion_to_euler(
        *(np.array([v]) for v in (math.sin(math.pi / 12), 0.0, 0.0, math.cos(math.pi / 12)))
    )
    assert phi[0] == pytest.approx(math.pi / 6) and psi[0] == pytest.approx(0)
    # pitch 20 deg, not normalised (x2): normalised first
    phi, theta, psi = quaternion_to_euler(
        *(np.array([v]) for v in (0.0, 2 * math.sin(math.pi / 18), 0.0, 2 * math.cos(math.pi / 18)))
    )
    assert theta[0] == pytest.approx(math.pi / 9)


def test_bag_gap_splits(tmp_path, nps):
    bag = write_bag(tmp_path / "gap.bag", 1, duration=14.0, skip_imu=(300, 330))  # 6.0 .. 6.6 s missing
    data = read_log(bag, vehicle=nps, columns=BAG_COLUMNS)
    assert len(data) == 2
    assert data.records[0].t[-1] == pytest.approx(5.98) and data.records[1].t[0] == pytest.approx(6.6)
    assert data.summary.gaps[0].channel == "p/q/r/phi/theta/psi"  # the IMU topic's channels


def test_bag_units_and_scale(bags, nps):
    cols = dict(BAG_COLUMNS)
    rec = read_log(
        bags[2], vehicle=nps, columns=cols, units={"dr": "deg"}, scale={"r": -1, "psi": -1}, dt=0.02
    ).record
    np.testing.assert_allclose(rec["dr"], 0.001 * rec.t * math.pi / 180, atol=1e-14)
    np.testing.assert_allclose(rec["r"], -0.5 - 0.1 * np.sin(0.5 * rec.t), atol=1e-12)


def _error(path, **kw) -> str:
    with pytest.raises(InputError) as info:
        read_log(path, **kw)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


@pytest.mark.parametrize("ros", [1, 2])
def test_bag_without_the_topic_or_field(bags, nps, ros):
    cols = dict(BAG_COLUMNS, r="/gyro:angular_velocity.z")
    msg = _error(bags[ros], vehicle=nps, columns=cols)
    assert "columns.r: no topic '/gyro' in the bag" in msg and "/imu/data" in msg
    cols = dict(BAG_COLUMNS, r="/imu/data:angular_velocity.yaw")
    msg = _error(bags[ros], vehicle=nps, columns=cols)
    assert "angular_velocity has no field 'yaw'" in msg and "allowed: one of: x, y, z" in msg
    msg = _error(bags[ros], vehicle=nps, columns=dict(BAG_COLUMNS, r="/imu/data:header"))
    assert "is a" in msg and "not a number" in msg
    msg = _error(bags[ros], vehicle=nps, columns=dict(BAG_COLUMNS, dr="/fins/feedback:data[7]"))
    assert "index [7] out of range" in msg
    msg = _error(bags[ros], vehicle=nps, columns=dict(BAG_COLUMNS, u="/imu/data:orientation"))
    assert "is a quaternion" in msg


def test_bag_needs_every_channel_mapped(bags, nps):
    cols = {k: v for k, v in BAG_COLUMNS.items() if k != "q"}
    msg = _error(bags[1], vehicle=nps, columns=cols)
    assert "required channel 'q' is missing" in msg and "TOPIC:FIELD" in msg and "/imu/data" in msg
    assert "not topic:field" in _error(bags[1], vehicle=nps, columns=dict(BAG_COLUMNS, r="yawrate"))


def test_bag_empty_corrupt_and_rosbags_missing(tmp_path, bags, nps, monkeypatch):
    empty = tmp_path / "e.bag"
    empty.write_bytes(b"")
    assert "the log is empty" in _error(empty, vehicle=nps, columns=BAG_COLUMNS)
    junk = tmp_path / "j.bag"
    junk.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)) * 4)
    assert "not a readable ROS bag" in _error(junk, vehicle=nps, columns=BAG_COLUMNS)
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    msg = _error(bags[1], vehicle=nps, columns=BAG_COLUMNS)
    assert "ROS bags need the rosbags package: pip install 'auvtui[ros]'" in msg


def test_bag_stamps_going_backwards_name_the_message(tmp_path, nps):
    bag = write_bag(tmp_path / "back.bag", 1, stamp_back_imu=120)
    msg = _error(bag, vehicle=nps, columns=BAG_COLUMNS)
    assert "goes backwards" in msg and "message 121 of /imu/data" in msg


def test_ros2_storage_file_path_reads_the_bag_folder(bags, nps):
    storage = next(bags[2].glob("*.db3"))
    rec = read_log(storage, vehicle=nps, columns=BAG_COLUMNS).record
    assert rec.n == 401  # the 50 Hz IMU sets the grid
