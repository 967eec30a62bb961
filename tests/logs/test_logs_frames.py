"""Frames: ROS ENU/FLU logs converted to NED/FRD with ``frame: enu-flu`` (no scale hacks), and
the kinematic checks that catch a log in the wrong frame or with a channel of the wrong sign."""

from __future__ import annotations

import math

import numpy as np
import pytest
from logs_helpers import (
    R_FLU_FRD,
    R_NED_ENU,
    enu_flu,
    kinematic_signals,
    quaternion_of_rotation,
    rot_zyx,
    write_csv,
)

from auvtui.errors import InputError
from auvtui.logs import read_log
from auvtui.logs.baglog import quaternion_to_euler
from auvtui.logs.frames import rotate_quaternion, to_ned_frd


@pytest.fixture(scope="module")
def ned():
    return kinematic_signals()


def _euler_of(R: np.ndarray) -> tuple[float, float, float]:
    """ZYX angles of a rotation matrix (textbook: theta = -asin R31)."""
    return (
        math.atan2(R[2, 1], R[2, 2]),
        -math.asin(max(-1.0, min(1.0, R[2, 0]))),
        math.atan2(R[1, 0], R[0, 0]),
    )


def test_attitude_conversion_is_the_rotation_for_any_attitude():
    """phi, -theta, pi/2 - psi against R_NED<-FRD = R_NED<-ENU R_ENU<-FLU R_FLU<-FRD with
    matrices, on large angles (no small-angle sign flip would pass), and the quaternion path."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        phi, psi = rng.uniform(-math.pi, math.pi, 2)
        theta = rng.uniform(-1.4, 1.4)
        R_e = rot_zyx(phi, theta, psi)  # ENU <- FLU
        want = _euler_of(R_NED_ENU @ R_e @ R_FLU_FRD)
        got = (
            float(to_ned_frd("phi", np.array([phi]), "enu-flu")[0]),
            float(to_ned_frd("theta", np.array([theta]), "enu-flu")[0]),
            float(to_ned_frd("psi", np.array([psi]), "enu-flu")[0]),
        )
        for a, b in zip(got, want):
            assert math.remainder(a - b, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        q = [np.array([v]) for v in quaternion_of_rotation(R_e)]
        from_q = [float(v[0]) for v in quaternion_to_euler(*rotate_quaternion(*q))]
        for a, b in zip(from_q, want):
            assert math.remainder(a - b, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_enu_flu_csv_reads_as_the_ned_frd_log(tmp_path, ned, remus):
    reference = read_log(write_csv(tmp_path / "ned.csv", ned), vehicle=remus).record
    data = read_log(write_csv(tmp_path / "enu.csv", enu_flu(ned)), vehicle=remus, frame="enu-flu")
    rec = data.record
    for ch in ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "x", "y", "z", "dr", "ds"):
        np.testing.assert_allclose(rec[ch], reference[ch], rtol=0, atol=1e-12, err_msg=ch)
    assert data.summary.frame == "enu-flu" and rec.meta["frame"] == "enu-flu"
    # the keys name the file's own axes: its y (north) is the canonical x, its r the FLU one
    data = read_log(tmp_path / "enu.csv", vehicle=remus, frame="enu-flu", noise={"y": 0.5, "r": 0.01})
    assert data.summary.noise["x"] == 0.5 and data.summary.noise_source["x"] == "given"
    assert data.summary.noise_source["y"] == "estimated" and data.summary.noise["r"] == 0.01


def _error(path, **kw) -> str:
    with pytest.raises(InputError) as info:
        read_log(path, **kw)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path)), text
    return text


def test_enu_log_read_as_ned_is_refused_by_the_depth_sign(tmp_path, ned, remus):
    msg = _error(write_csv(tmp_path / "enu.csv", enu_flu(ned)), vehicle=remus)
    assert "z (column 'z'): z is negative" in msg and "frame: enu-flu" in msg


def test_the_old_sign_recipe_misses_theta_and_is_refused(tmp_path, ned, remus):
    """{v, w, q, r: -1} + {psi: -1} leaves theta in FLU (nose down positive) and z up."""
    path = write_csv(tmp_path / "enu.csv", enu_flu(ned))
    scale = {"v": -1, "w": -1, "q": -1, "r": -1, "psi": -1, "z": -1}
    msg = _error(path, vehicle=remus, scale=scale)
    assert "theta turns against q" in msg and "frame: enu-flu" in msg


@pytest.mark.parametrize(
    ("change", "expect"),
    [
        (lambda s: {"x": s["y"], "y": s["x"]}, "turns the other way than the heading psi"),
        (lambda s: {"psi": s["psi"] + math.pi / 2}, "runs -90 deg from the heading psi"),
        (lambda s: {"y": -s["y"]}, "turns the other way than the heading psi"),
        (lambda s: {"x": s["x"] / 0.3048, "y": s["y"] / 0.3048}, "3.28 times as long"),
        (lambda s: {"z": 40.0 - s["z"]}, "z changes -1 times what u, w and theta integrate to"),
        (lambda s: {"theta": -s["theta"], "q": -s["q"]}, "z changes -1 times"),
    ],
)
def test_kinematic_checks_name_the_channels_and_the_cause(tmp_path, ned, remus, change, expect):
    s = dict(ned)
    s.update(change(ned))
    msg = _error(write_csv(tmp_path / "k.csv", s), vehicle=remus)
    assert expect in msg, msg
    assert ("column 'x'" in msg and "column 'psi'" in msg) or "z (column 'z')" in msg


def test_consistent_logs_pass_the_checks_with_a_current_and_noise(tmp_path, ned, remus):
    """A 0.2 m/s current (track over ground vs the water-relative u, v) and white noise on
    every channel are no frame error."""
    rng = np.random.default_rng(5)
    s = dict(ned)
    s["x"] = ned["x"] + 0.2 * ned["t"]
    s["y"] = ned["y"] + 0.1 * ned["t"]
    for ch, sigma in {"u": 0.01, "v": 0.01, "w": 0.01, "p": 0.002, "q": 0.002, "r": 0.002}.items():
        s[ch] = ned[ch] + sigma * rng.standard_normal(ned[ch].size)
    for ch, sigma in {"phi": 0.004, "theta": 0.004, "psi": 0.009, "x": 0.1, "y": 0.1, "z": 0.01}.items():
        s[ch] = s[ch] + sigma * rng.standard_normal(ned[ch].size)
    assert read_log(write_csv(tmp_path / "c.csv", s), vehicle=remus).record.n == ned["t"].size


def test_unknown_frame_is_refused(tmp_path, ned, remus):
    msg = _error(write_csv(tmp_path / "f.csv", ned), vehicle=remus, frame="nwu")
    assert "frame: unknown frame 'nwu'" in msg and "ned-frd, enu-flu" in msg


def test_the_kinematic_checks_call_no_blas(tmp_path, ned, remus, monkeypatch):
    """Their sums of 20,000 points are numpy's own: multi-threaded BLAS calls (whose threads
    spin on after each call) cost more CPU than the sums on a busy machine, and their result
    would depend on the thread count. The refusals stay those above."""

    def no_blas(*a, **k):
        raise AssertionError("a BLAS call")

    for name in ("dot", "vdot", "corrcoef", "inner", "matmul"):
        monkeypatch.setattr(np, name, no_blas)
    monkeypatch.setattr(np.linalg, "norm", no_blas)
    assert read_log(write_csv(tmp_path / "ok.csv", ned), vehicle=remus).record.n == ned["t"].size
    s = dict(ned)
    s.update({"x": ned["y"], "y": ned["x"]})
    assert "turns the other way than the heading psi" in _error(
        write_csv(tmp_path / "k.csv", s), vehicle=remus
    )
