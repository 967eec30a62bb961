"""The TUI's own files: run histories appended under a lock, runs kept with their results
(shown and exported again after a relaunch), one recovery file per process, a session
changed on disk never overwritten without asking."""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("textual")

from textual.widgets import Button, DataTable, Input
from tui_helpers import SIZE, settle, short_session

from auvtui.sessions.files import load_session, save_session
from auvtui.tui.app import AuvApp
from auvtui.tui.dialogs import ChoiceDialog, ConfirmDialog
from auvtui.tui.state.recovery import recovery_path, state_runs_path
from auvtui.tui.state.runs import RunRecord, append_run, read_runs, runs_path
from auvtui.tui.state.workspace import Workspace


def record(number: int) -> RunRecord:
    return RunRecord(number, "2026-12-18T10:00:00Z", {"solver": "ols", "derivatives": "paper"}, {}, {})


def dead_pid() -> int:
    """The PID of a process that has ended."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def files_of(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def same_files(a: Path, b: Path) -> list[str]:
    """The files of ``a`` and ``b`` that differ (manifest.json holds times: left out)."""
    assert files_of(a) == files_of(b)
    return [n for n in files_of(a) if n != "manifest.json" and not filecmp.cmp(a / n, b / n, shallow=False)]


# ---- the run history -------------------------------------------------------------------------


def test_two_workspaces_on_one_session_keep_both_histories(tmp_path):
    """Two TUIs on one session each append their runs; neither replaces the other's (the
    history was written whole from each process's own list: one lost the other's runs)."""
    path = tmp_path / "mine.yaml"
    save_session(short_session(), path)
    a, b = Workspace(load_session(path)), Workspace(load_session(path))
    a.runs.append(record(1))
    assert a.save_history() is None
    b.runs.append(record(1))  # b's first run: number 1 is taken, it becomes 2
    assert b.save_history() is None
    assert [r.number for r in b.runs] == [1, 2]  # a's run joins b's list
    a.runs.append(record(2))  # a did not see b's run 2: its next run becomes 3
    assert a.save_history() is None
    assert [r.number for r in read_runs(runs_path(path))] == [1, 2, 3]
    assert sorted(r.number for r in a.runs) == [1, 2, 3]


def test_append_refuses_a_file_that_is_no_history(tmp_path):
    target = tmp_path / "mine.runs.yaml"
    target.write_text(
        "version: 1\nruns:\n- number: 1\n  timestamp: x\n  settings: {}\n"
        "  coefficients: {}\n  fits: {}\nnotes: a user's key after the list\n"
    )
    before = target.read_text()
    with pytest.raises(Exception, match="does not end with its list of runs"):
        append_run(target, record(2))
    assert target.read_text() == before


def test_a_history_append_is_locked_against_another_process(tmp_path):
    """While another process holds the history's lock, an append waits for it."""
    target = tmp_path / "mine.runs.yaml"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, sys, time\n"
            f"f = open({str(target)!r}, 'a+')\n"
            "fcntl.flock(f, fcntl.LOCK_EX)\n"
            "print('locked', flush=True)\n"
            "time.sleep(0.6)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
    start = time.monotonic()
    append_run(target, record(1))
    waited = time.monotonic() - start
    holder.wait()
    assert waited > 0.3
    assert [r.number for r in read_runs(target)] == [1]


# ---- the session file changed on disk --------------------------------------------------------


def test_a_session_changed_on_disk_is_not_overwritten_without_asking(tmp_path):
    path = tmp_path / "mine.yaml"
    save_session(short_session(), path)
    ws = Workspace(load_session(path))
    assert ws.changed_on_disk() is None
    os.utime(path, ns=(time.time_ns(), time.time_ns() + 10**9))  # touched, same content: fine
    assert ws.changed_on_disk() is None
    text = path.read_text().replace("seed: 0", "seed: 7")
    assert text != path.read_text()
    path.write_text(text)
    question = ws.changed_on_disk()
    assert question is not None and "changed on disk since it was opened" in question
    assert ws.overwrite_question(path) == question  # save as onto it asks the same
    assert ws.save_to(path) is None  # once the user said so
    assert ws.changed_on_disk() is None


async def test_w_on_a_session_changed_on_disk_asks_and_cancel_keeps_it(tmp_path):
    path = tmp_path / "mine.yaml"
    save_session(short_session(), path)
    app = AuvApp(load_session(path), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("N_r", -0.02)
        edited = path.read_text().replace("seed: 0", "seed: 7")
        path.write_text(edited)
        await pilot.press("w")
        await settle(app, pilot)
        assert isinstance(app.screen, ConfirmDialog) and "changed on disk" in app.screen.question
        assert app.focused is not None and app.focused.id == "cancel"  # the safe choice
        await pilot.press("enter")
        await settle(app, pilot)
        assert path.read_text() == edited and app.modified
        await pilot.press("w")
        await settle(app, pilot)
        app.screen.query_one("#overwrite", Button).press()
        await settle(app, pilot)
        assert not app.modified and "N_r" in path.read_text()


# ---- recovery files: one per process -----------------------------------------------------------


def test_recovery_files_carry_the_pid_and_only_dead_ones_are_offered(tmp_path):
    path = tmp_path / "mine.yaml"
    save_session(short_session(), path)
    ws = Workspace(load_session(path))
    assert ws.recovery_file() == recovery_path(path) and f"-{os.getpid()}." in ws.recovery_file().name
    ws.set_reference("N_r", -0.02)
    assert ws.write_recovery() is None
    dead = recovery_path(path, pid=dead_pid())
    dead.write_text(ws.recovery_file().read_text())
    live = recovery_path(path, pid=os.getppid())  # the test runner's parent: alive
    live.write_text(ws.recovery_file().read_text())
    other = Workspace(load_session(path))
    found = other.left_behind()
    assert found.recovery == dead and found.session is not None
    assert found.session.coefficient_overrides == {"N_r": -0.02}
    other.discard_left(found)  # Discard removes only what it offered
    assert not dead.exists() and live.exists() and ws.recovery_file().exists()
    assert other.left_behind().recovery is None


@pytest.mark.parametrize(
    "content",
    [
        b"\xff\xfe not utf-8 \x80\x81",
        b"session:\n" + b"".join(b"  " * k + b"- \n" for k in range(1, 300)),
        b"a: &a [x, x, x, x, x, x, x, x, x]\n"
        + b"".join(
            f"{chr(98 + k)}: &{chr(98 + k)} [*{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}, *{chr(97 + k)}]\n".encode()
            for k in range(9)
        )
        + b"session: *j\n",
        b"recovery_of: null\nsession: 5\n",
        b"recovery_of: null\nsession: {training: not a list, vehicle: [1, 2]}\n",
        b"- just\n- a list\n",
    ],
    ids=["not-utf8", "deep", "alias-bomb", "session-a-number", "wrong-types", "a-list"],
)
def test_a_bad_recovery_file_is_set_aside_with_a_notice(state_dir, content):
    ws = Workspace(short_session())
    bad = recovery_path(None, pid=dead_pid())
    bad.parent.mkdir(parents=True, exist_ok=True)
    bad.write_bytes(content)
    start = time.monotonic()
    found = ws.left_behind()
    assert time.monotonic() - start < 10.0
    assert found.recovery is None and len(found.notices) == 1
    assert "could not be read" in found.notices[0] and "set aside as" in found.notices[0]
    assert not bad.exists()
    aside = [p for p in bad.parent.iterdir() if ".unreadable-" in p.name]
    assert len(aside) == 1 and aside[0].read_bytes() == content
    assert ws.left_behind().notices == []  # never read again


def test_a_huge_recovery_file_is_refused_at_once(state_dir):
    ws = Workspace(short_session())
    bad = recovery_path(None, pid=dead_pid())
    bad.parent.mkdir(parents=True, exist_ok=True)
    with open(bad, "wb") as out:
        out.truncate(300 * 1024 * 1024)  # 300 MB (sparse)
    start = time.monotonic()
    found = ws.left_behind()
    assert time.monotonic() - start < 10.0  # refused by its size (a freeze was minutes)
    assert "too large" in found.notices[0]


# ---- runs shown and exported after a relaunch ------------------------------------------------


async def run_once(app, pilot) -> None:
    await pilot.press("r")
    await settle(app, pilot)
    assert app.workspace.result is not None, app.workspace.run_status


async def export_to(app, pilot, folder: Path) -> None:
    await pilot.press("x")
    await settle(app, pilot)
    assert isinstance(app.screen, ChoiceDialog), [n.message for n in app._notifications]
    app.screen.query_one(Input).value = str(folder)
    await pilot.press("enter")
    await settle(app, pilot)
    assert folder.is_dir(), [n.message for n in app._notifications]


def identified_cells(app) -> list[str]:
    table = app.query_one("#parameters-table", DataTable)
    return [str(table.get_row_at(k)[2]) for k in range(table.row_count)]


async def test_a_run_is_shown_and_exported_again_after_a_relaunch(tmp_path):
    path = tmp_path / "mine.yaml"
    save_session(short_session(), path)
    app = AuvApp(load_session(path), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        cells = identified_cells(app)
        await export_to(app, pilot, tmp_path / "live")
        await pilot.press("q")
        await pilot.pause()
    assert app.return_code == 0
    kept = tmp_path / "mine.runs" / "run-0001"
    assert {"results.yaml", "identified-model.yaml", "report.txt", "session.yaml"} <= set(files_of(kept))
    assert sum(p.stat().st_size for p in kept.rglob("*")) < 200_000  # no time series kept

    again = AuvApp(load_session(path))
    async with again.run_test(size=SIZE) as pilot:
        await settle(again, pilot)
        assert again.workspace.result is not None and again.workspace.shown_run == 1
        assert identified_cells(again) == cells and "-" not in cells[:3]
        await export_to(again, pilot, tmp_path / "again")
        await pilot.press("4")
        await settle(again, pilot)
        assert "ref vs identified" in str(again.query_one("#plots-status").render())
    assert same_files(tmp_path / "live", tmp_path / "again") == []


async def test_a_run_picked_in_the_history_is_shown(tmp_path):
    path = tmp_path / "mine.yaml"
    save_session(short_session(), path)
    app = AuvApp(load_session(path), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        first = identified_cells(app)
        app.workspace.set_identification("solver", "ridge")
        app.session_changed()
        await run_once(app, pilot)
        assert identified_cells(app) != first
    again = AuvApp(load_session(path), offer_recovery=False)
    async with again.run_test(size=SIZE) as pilot:
        await settle(again, pilot)
        assert again.workspace.shown_run == 2
        await pilot.press("h")
        await settle(again, pilot)
        await pilot.press("up", "v")  # run 1
        await settle(again, pilot)
        assert again.workspace.shown_run == 1 and identified_cells(again) == first


async def test_runs_of_an_example_survive_a_dropped_connection(tmp_path):
    """A bundled example has no history file of the user's: its runs are kept in the state
    folder as they finish, offered on the next start, and then shown and exported."""
    session = load_session("paper-experiment")
    session = session.replace(training=short_session().training, validation=short_session().validation)
    app = AuvApp(session)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        cells = identified_cells(app)
        kept = state_runs_path(None, "paper-experiment")
        assert kept.is_file()
        # the connection drops: no clean quit
    assert kept.is_file()
    again = AuvApp(session)
    async with again.run_test(size=SIZE) as pilot:
        await settle(again, pilot)
        assert isinstance(again.screen, ConfirmDialog)
        assert "1 finished run" in again.screen.question
        await pilot.press("enter")  # Restore (the default here: nothing is lost by it)
        await settle(again, pilot)
        assert [r.number for r in again.workspace.runs] == [1]
        assert identified_cells(again) == cells
        assert again.workspace.history_file() == kept  # one process here: the file is the new app's
        await export_to(again, pilot, tmp_path / "out")
        assert "results.yaml" in files_of(tmp_path / "out")
        # quit: the runs are in no history file of the user's, so q asks
        await pilot.press("q")
        await settle(again, pilot)
        assert isinstance(again.screen, ConfirmDialog) and "1 run of this session" in again.screen.question
        again.screen.query_one("#discard", Button).press()
        await settle(again, pilot)
    assert not list(kept.parent.glob("example-paper-experiment-*.runs.yaml"))


def test_runs_left_by_a_dead_process_are_taken_over_and_its_files_removed(state_dir):
    """Another process (now dead) kept runs of the new session: offered, then taken into
    this process's own state history; Discard of a live process's files never happens."""
    dead = state_runs_path(None, pid=dead_pid())
    dead.parent.mkdir(parents=True)
    for k in (1, 2):
        append_run(dead, record(k))
    live = state_runs_path(None, pid=os.getppid())
    append_run(live, record(1))
    ws = Workspace(short_session())
    found = ws.left_behind()
    assert found.runs_file == dead and [r.number for r in found.runs] == [1, 2]
    assert ws.restore_left(found) is None
    assert [r.number for r in ws.runs] == [1, 2]
    assert not dead.exists() and live.exists()
    assert [r.number for r in read_runs(ws.history_file())] == [1, 2]
    assert ws.unsaved_runs == 2  # still in no history file of the user's: q asks
    assert ws.left_behind().runs_file is None
