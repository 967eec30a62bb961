"""Untrusted text in the TUI: shown as typed, never parsed as markup, never obeyed as an
escape sequence (session names, maneuver labels, log columns, error lines)."""

from __future__ import annotations

import pytest

pytest.importorskip("textual")

from hostile_helpers import HOSTILE_LABEL, HOSTILE_NAME, hostile_session
from textual.widgets import DataTable
from textual.widgets._toast import Toast
from tui_helpers import SIZE, settle

from auvtui.sessions.files import load_session
from auvtui.tui.app import AuvApp


def shown(widget) -> str:
    return str(widget.render())


def toasts(app) -> list[str]:
    """Each notification as its toast draws it (markup parsed or not, as it says)."""
    return [str(Toast(n).render()) for n in app._notifications]


async def test_markup_and_escapes_in_user_text_are_shown_as_typed(tmp_path):
    session = load_session(str(hostile_session(tmp_path)))
    assert session.name == HOSTILE_NAME
    app = AuvApp(session, offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        header = app.title + " " + app.sub_title
        assert "\x1b" not in header and "\x07" not in header
        assert "[draft] \\x1b]2;pwned\\x07 [/]" in app.sub_title
        await pilot.press("2")
        await settle(app, pilot)
        table = app.query_one("#maneuvers-table", DataTable)
        label = str(table.get_row_at(0)[2])
        assert "zz [/] \\x1b[31m red [b]bold" in label  # the column is wide enough for it
        app.notify(f"column {HOSTILE_LABEL}")
        await settle(app, pilot)
        assert any("column zz [/] \\x1b[31m red [b]bold" in t for t in toasts(app)), toasts(app)
        await pilot.press("r")
        await settle(app, pilot)
        assert app.workspace.result is not None, app.workspace.run_status
        await pilot.press("3")
        await settle(app, pilot)
        log = "\n".join(str(line.text) for line in app.query_one("#run-log").lines)
        assert "\x1b" not in log
    assert app._exception is None
