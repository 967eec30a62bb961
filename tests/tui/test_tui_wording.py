"""Safe defaults and honest words: enter alone never saves, discards or deletes; a log
session names its vehicle the prior and reads (not simulates) its logs; every pane has a
title at every size; save as writes log paths a user can move."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("textual")

from textual.widgets import Button, DataTable
from tui_helpers import SIZE, screen_lines, settle, short_session

from auvtui.sessions.files import example_path, load_session, save_session
from auvtui.tui.app import AuvApp
from auvtui.tui.dialogs import ConfirmDialog
from auvtui.tui.panes.identification import stage_text


async def test_quit_and_open_with_unsaved_changes_focus_cancel():
    """The quit dialog focused Save, the open dialog Cancel: Left, Enter meant another
    button in each. Both focus Cancel; a dialog that names no focus starts on its way out."""
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("N_r", -0.02)
        for key in ("q", "o"):
            await pilot.press(key)
            await settle(app, pilot)
            assert isinstance(app.screen, ConfirmDialog), key
            assert app.focused is not None and app.focused.id == "cancel", key
            await pilot.press("enter")
            await settle(app, pilot)
            assert len(app.screen_stack) == 1 and app.is_running and app.modified, key
        app.push_screen(ConfirmDialog("a question", [("go", "Go"), ("stay", "Stay")]))
        await settle(app, pilot)
        assert isinstance(app.focused, Button) and app.focused.id == "stay"


async def test_a_log_session_calls_its_vehicle_the_prior(tmp_path):
    session = load_session("trial-logs")
    assert stage_text("simulate", session) == "reading the training logs"
    assert stage_text("simulate", short_session()) == "simulating the training maneuvers"
    app = AuvApp(session, offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        table = app.query_one("#parameters-table", DataTable)
        labels = [str(c.label) for c in table.columns.values()]
        assert labels[1] == "prior" and "reference" not in labels
        assert "the prior; measured logs" in str(app.query_one("#parameters-head").render())
    simulated = AuvApp(short_session(), offer_recovery=False)
    async with simulated.run_test(size=SIZE) as pilot:
        await settle(simulated, pilot)
        labels = [str(c.label) for c in simulated.query_one("#parameters-table", DataTable).columns.values()]
        assert labels[1] == "reference"


@pytest.mark.parametrize("size", [(160, 48), (200, 50)])
async def test_every_pane_has_its_title_in_the_grid(size):
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=size) as pilot:
        await settle(app, pilot)
        frames = " ".join(line for line in screen_lines(app) if "╭" in line)
        for title in ("1 Parameters", "2 Maneuvers", "3 Identification", "4 Plots"):
            assert title in frames, (size, frames)


def test_save_as_writes_log_paths_a_user_can_move(tmp_path):
    """A bundled example's logs, saved as the user's session: absolute (relative they
    climbed into the installation); the user's own logs: relative to the new file."""
    saved = tmp_path / "mine" / "trial.yaml"
    saved.parent.mkdir()
    save_session(load_session("trial-logs"), saved)
    files = [m.file for m in load_session(saved).training]
    assert all(Path(f).is_absolute() for f in files), files
    bundled = example_path("trial-logs").parent / "trial-logs"
    assert all(Path(f).parent == bundled for f in files)
    # the user's own logs stay relative, to the new file
    logs = tmp_path / "logs"
    logs.mkdir()
    for m in load_session("trial-logs").training[:1]:
        (logs / Path(m.file).name).write_bytes((bundled / Path(m.file).name).read_bytes())
    text = saved.read_text().replace(str(bundled), str(logs))
    own = tmp_path / "own.yaml"
    own.write_text(
        text.split("validation:")[0].split("training:")[0] + "training:\n"
        f"  - {{type: log, file: logs/{Path(files[0]).name}}}\nvalidation: []\n"
    )
    moved = tmp_path / "sessions" / "again.yaml"
    moved.parent.mkdir()
    save_session(load_session(own), moved)
    assert load_session(moved).training[0].file == f"../logs/{Path(files[0]).name}"
