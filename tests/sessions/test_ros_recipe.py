"""The ROS recipe of docs/logs.md, worked: the same noisy runs as canonical CSV logs and as
multi-rate ROS 2 bags in REP 103/105 frames (Imu at the log's rate, Odometry at half of it,
JointState fins), read with ``frame: enu-flu`` and no ``scale:``, identify alike."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from logs_helpers import ROS_COLUMNS, write_ros_bag

pytest.importorskip("rosbags", reason="the bags need the 'ros' extra (rosbags)")

from auvtui.cli import main
from auvtui.logs import read_log
from auvtui.model.maneuvers import MultiStep, TurningCircle, VerticalZigzag, Zigzag
from auvtui.sessions.files import save_session
from auvtui.sessions.session import Session

MEDIUM_VW = 0.025  # m/s: the medium preset's v, w noise (docs/measurement.md)


@pytest.mark.slow
def test_csv_and_enu_flu_bags_of_the_same_runs_identify_alike(tmp_path):
    sim = Session(
        name="ros-recipe",
        speed_kn=6.0,
        dt=0.05,
        seed=4,
        measurement={"preset": "medium"},
        training=(
            Zigzag(amplitude_deg=20, duration_s=60),
            VerticalZigzag(amplitude_deg=15, switch_deg=10, duration_s=60),
            MultiStep(surfaces=("rudder", "stern_plane"), amplitude_deg=15, duration_s=60, seed=3),
        ),
        validation=(
            Zigzag(amplitude_deg=10, first="port", duration_s=60),
            TurningCircle(rudder_deg=25, duration_s=40),
        ),
    )
    save_session(sim, tmp_path / "sim.yaml")
    assert main(["--export-logs", str(tmp_path / "sim.yaml"), "--out", str(tmp_path / "csv"), "--quiet"]) == 0
    csv_session = yaml.safe_load((tmp_path / "csv" / "session.yaml").read_text())
    # each CSV log as a ROS 2 bag: Imu 20 Hz, Odometry 10 Hz (ENU position, FLU twist), fins 20 Hz
    bag_session = dict(csv_session, name="ros-recipe-bags")
    for group in ("training", "validation"):
        entries = []
        for entry in csv_session[group]:
            path = tmp_path / "csv" / entry["file"]
            rec = read_log(path).record
            s = {ch: np.asarray(rec[ch], float) for ch in ("t", "u", "v", "w", "p", "q", "r", "phi", "theta")}
            s.update(
                psi=rec["psi"], dr=rec["dr"], ds=rec["ds"], db=rec["db"], x=rec["x"], y=rec["y"], z=rec["z"]
            )
            bag = write_ros_bag(tmp_path / "bags" / path.stem, s, rates=(20, 10, 20))
            entries.append({"type": "log", "file": str(bag), "label": entry.get("label", path.stem)})
        bag_session[group] = entries
    bag_session["logs"] = {
        "frame": "enu-flu",
        "columns": dict(ROS_COLUMNS, db="/fins/joint_states:position[2]"),
    }
    (tmp_path / "bags.yaml").write_text(yaml.safe_dump(bag_session, sort_keys=False))
    for name, session in (("csv", tmp_path / "csv" / "session.yaml"), ("bags", tmp_path / "bags.yaml")):
        assert (
            main(["--batch", str(session), "--out", str(tmp_path / f"out-{name}"), "--quiet", "--no-plots"])
            == 0
        )
    res = {n: yaml.safe_load((tmp_path / f"out-{n}" / "results.yaml").read_text()) for n in ("csv", "bags")}
    log = res["bags"]["logs"][0]
    assert (
        log["frame"] == "enu-flu"
        and log["grid"] == "the rate of p, q, r, phi, theta, psi"
        and log["dt_s"] == pytest.approx(0.05)
    )  # the 20 Hz IMU sets the grid; the 10 Hz DVL is fitted at its own samples
    # the DVL's noise, estimated on its own 10 Hz samples
    assert log["noise"]["v"] == pytest.approx(MEDIUM_VW, rel=0.3) and log["noise_source"]["v"] == "estimated"
    assert res["bags"]["refinement"]["sigma"]["v"] == pytest.approx(MEDIUM_VW, rel=0.3)
    for a, b in zip(res["csv"]["validation"], res["bags"]["validation"]):
        for ch in ("psi", "r", "track"):
            assert abs(a["fit_pct"][ch] - b["fit_pct"][ch]) <= 3.0, (a["log"], ch, a["fit_pct"], b["fit_pct"])


def test_a_ros_bag_without_frame_is_refused_with_the_fix(tmp_path):
    from logs_helpers import kinematic_signals

    from auvtui.errors import InputError

    bag = write_ros_bag(tmp_path / "run", kinematic_signals(n=600))
    with pytest.raises(InputError, match=r"z is negative.*for a ROS log give frame: enu-flu"):
        read_log(bag, columns=ROS_COLUMNS, vehicle="remus100")
    rec = read_log(bag, columns=ROS_COLUMNS, vehicle="remus100", frame="enu-flu").record
    assert rec["z"].min() > 0 and math.isfinite(rec["psi"][0])
