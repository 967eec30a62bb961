"""Custom ROS 2 message types recorded without their definitions (ROS 2 Humble's layout): read
with ``msg_types`` (a .msg file or a folder of them, per log or for the session), refused
without it by an error that names the type and the key."""

from __future__ import annotations

import numpy as np
import pytest
from logs_helpers import FIN_MSG, ROS_COLUMNS, kinematic_signals, write_ros_bag

pytest.importorskip("rosbags", reason="the bags need the 'ros' extra (rosbags)")

from auvtui.errors import InputError
from auvtui.logs import read_log
from auvtui.sessions.files import load_session

TYPE = "auv_msgs/msg/FinAngles"
COLUMNS = dict(ROS_COLUMNS, dr="/fins:rudder", ds="/fins:stern")


@pytest.fixture(scope="module")
def humble(tmp_path_factory):
    root = tmp_path_factory.mktemp("humble")
    bag = write_ros_bag(root / "run", kinematic_signals(n=600), custom_fins=TYPE)
    (root / "defs" / "auv_msgs" / "msg").mkdir(parents=True)
    (root / "defs" / "auv_msgs" / "msg" / "FinAngles.msg").write_text(FIN_MSG)
    return root, bag


def test_without_the_definition_the_error_names_the_type_and_the_key(humble):
    root, bag = humble
    with pytest.raises(InputError) as info:
        read_log(bag, columns=COLUMNS, frame="enu-flu", vehicle="remus100")
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(str(bag))
    assert f"topic '/fins' has the type '{TYPE}', whose definition the bag does not hold" in msg
    assert "msg_types:" in msg and "FinAngles.msg" in msg


@pytest.mark.parametrize("which", ["folder", "file"])
def test_the_msg_key_registers_the_type(humble, which):
    root, bag = humble
    path = root / "defs" if which == "folder" else root / "defs" / "auv_msgs" / "msg" / "FinAngles.msg"
    rec = read_log(bag, columns=COLUMNS, frame="enu-flu", vehicle="remus100", msg_types=[path]).record
    s = kinematic_signals(n=600)
    np.testing.assert_allclose(rec["dr"][1:-1], np.interp(rec.t, s["t"], s["dr"])[1:-1], atol=2e-3)


def test_bad_definitions_are_one_line_errors(humble, tmp_path):
    root, bag = humble
    bad = tmp_path / "auv_msgs" / "msg"
    bad.mkdir(parents=True)
    (bad / "FinAngles.msg").write_text("float64 rudder\nfloat64[ stern\n")
    with pytest.raises(
        InputError, match=r"FinAngles.msg: not a readable message definition of auv_msgs/msg/FinAngles"
    ):
        read_log(bag, columns=COLUMNS, frame="enu-flu", vehicle="remus100", msg_types=[bad.parent.parent])
    (bad / "FinAngles.msg").write_text(FIN_MSG + "auv_msgs/Trim trim\n")
    with pytest.raises(
        InputError, match=r"has the type 'auv_msgs/msg/FinAngles', which needs 'auv_msgs/msg/Trim'"
    ):
        read_log(bag, columns=COLUMNS, frame="enu-flu", vehicle="remus100", msg_types=[bad.parent.parent])
    with pytest.raises(InputError, match=r"msg_types: no such .msg file or folder"):
        read_log(bag, columns=COLUMNS, frame="enu-flu", vehicle="remus100", msg_types=[tmp_path / "nope"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match=r"msg_types: no .msg file in the folder"):
        read_log(bag, columns=COLUMNS, frame="enu-flu", vehicle="remus100", msg_types=[tmp_path / "empty"])
    with pytest.raises(InputError, match=r"msg_types define ROS message types, not of a csv log"):
        csv = tmp_path / "a.csv"
        csv.write_text("t,u\n0,1\n")
        read_log(csv, msg_types=[root / "defs"])


def test_a_session_gives_the_types_for_its_logs(humble, tmp_path):
    root, bag = humble
    text = f"""version: 1
name: humble
vehicle: remus100
speed_m_s: 1.5
logs:
  frame: enu-flu
  msg_types: [{root / "defs"}]
  columns: {dict(COLUMNS)}
training:
  - {{type: log, file: {bag}}}
validation: []
"""
    (tmp_path / "s.yaml").write_text(text)
    session = load_session(tmp_path / "s.yaml")
    entry = session.training[0]
    assert entry.effective()["msg_types"] == (str(root / "defs"),)
    data = entry.read(session.base_dir, None)
    assert data.summary.frame == "enu-flu" and "dr" in data.record.present
    # relative paths are the session folder's; the key is checked where it is written
    (tmp_path / "t.yaml").write_text(text.replace(str(root / "defs"), "nowhere"))
    s2 = load_session(tmp_path / "t.yaml")
    with pytest.raises(InputError, match=r"no such .msg file or folder .*nowhere"):
        s2.training[0].read(s2.base_dir, None)
    (tmp_path / "u.yaml").write_text(text.replace("msg_types:", "msg_typo:"))
    with pytest.raises(InputError, match=r"u.yaml:.*logs.msg_typo: unknown key 'msg_typo'"):
        load_session(tmp_path / "u.yaml")
