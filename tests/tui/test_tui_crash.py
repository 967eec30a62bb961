"""A bug that escapes in the TUI: the user's work is kept, a crash log is written and
named in one line, the terminal is restored and the exit status is not 0."""

from __future__ import annotations

import os
import pty
import re
import select
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest

pytest.importorskip("textual")

from tui_helpers import SIZE, settle, short_session

from auvtui.tui.app import AuvApp
from auvtui.tui.panes import ParametersPane


def crash_logs(folder: Path) -> list[Path]:
    return sorted(folder.glob("crash-*.log"))


async def test_a_crash_keeps_the_edits_and_writes_a_crash_log(state_dir, monkeypatch, capsys):
    def broken(self) -> None:
        raise RuntimeError("forced for the test")

    monkeypatch.setattr(ParametersPane, "action_edit", broken)
    app = AuvApp(short_session(), offer_recovery=False)
    with pytest.raises(RuntimeError, match="forced"):
        async with app.run_test(size=SIZE) as pilot:
            await settle(app, pilot)
            assert app.workspace.set_reference("Y_r", 0.05) is None  # an unsaved edit
            await pilot.press("e")
            await pilot.pause()
    assert app.crash is not None and app.return_code == 1
    logs = crash_logs(state_dir)
    assert len(logs) == 1
    text = logs[0].read_text()
    assert "RuntimeError: forced for the test" in text and "in broken" in text
    recovery = app.workspace.recovery_file()
    assert recovery.is_file() and "0.05" in recovery.read_text()
    assert str(logs[0]) in app.crash_text and str(recovery) in app.crash_text
    assert app.crash_text.startswith("auvtui: internal error: RuntimeError: forced for the test")
    assert "\n" not in app.crash_text


CHILD = """
import sys
from auvtui.tui.panes import ParametersPane
from auvtui.tui.app import run_tui

def broken(self):
    raise RuntimeError("forced for the test")

ParametersPane.action_edit = broken
sys.exit(run_tui(None))
"""


def read_until(fd: int, done, timeout_s: float) -> bytes:
    out = b""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not done(out):
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
    return out


@pytest.mark.slow
def test_a_crash_in_a_real_terminal_restores_it_and_exits_1(tmp_path):
    """The TUI in a pseudo-terminal, a forced exception on ``e``: exit status 1, the
    alternate screen left, echo and line mode back on, then one line naming the crash
    log and no traceback."""
    primary, secondary = pty.openpty()
    before = termios.tcgetattr(secondary)
    env = dict(os.environ, AUVTUI_STATE_DIR=str(tmp_path / "state"), TERM="xterm-256color")
    env.pop("AUVTUI_DEBUG", None)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD],
        stdin=secondary,
        stdout=secondary,
        stderr=secondary,
        env=env,
        cwd=tmp_path,
        close_fds=True,
    )
    try:
        shown = read_until(primary, lambda out: b"Parameters" in out, 120)
        assert b"Parameters" in shown
        time.sleep(1.0)
        os.write(primary, b"e")
        shown += read_until(primary, lambda out: b"internal error" in out and out.endswith(b"\n"), 60)
        code = child.wait(timeout=60)
        shown += read_until(primary, lambda out: False, 0.3)
    finally:
        if child.poll() is None:
            child.kill()
    after = termios.tcgetattr(secondary)
    os.close(primary)
    os.close(secondary)
    assert code == 1
    assert after[3] == before[3]  # echo, line mode: as before the app started
    assert after[3] & termios.ECHO and after[3] & termios.ICANON
    leave_alt_screen = b"\x1b[?1049l"
    assert leave_alt_screen in shown
    tail = shown.rsplit(leave_alt_screen, 1)[1].decode(errors="replace")
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", tail).replace("\r", "")  # mode resets
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, tail
    assert lines[0].startswith("auvtui: internal error: RuntimeError: forced for the test")
    logs = crash_logs(tmp_path / "state")
    assert len(logs) == 1 and str(logs[0]) in lines[0]
    assert "Traceback" not in tail
