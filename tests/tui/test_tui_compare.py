"""Comparing runs at 80x24: what differs is on the first line, the history names every
setting that changed, the comparison scrolls."""

from __future__ import annotations

import pytest

pytest.importorskip("textual")

from textual.widgets import DataTable
from tui_helpers import SIZE, screen_lines, settle, short_session

from auvtui.tui.app import AuvApp
from auvtui.tui.screens import CompareScreen, HistoryScreen
from auvtui.tui.state.runs import RunRecord, settings_diff


async def two_runs(app, pilot, **second) -> None:
    await pilot.press("r")
    await settle(app, pilot)
    for name, value in second.items():
        assert app.workspace.set_identification(name, value) is None
    app.session_changed()
    await pilot.press("r")
    await settle(app, pilot)
    assert [r.number for r in app.workspace.runs] == [1, 2]


async def test_the_settings_that_differ_head_the_comparison_at_80x24(tmp_path):
    """Two runs that differ in refine and C: the first line of the comparison says so
    (it read "run 1 (ols, auto) vs run 2 (ols, auto)"); the history has a refine column
    and names what changed."""
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await two_runs(app, pilot, refine="none", C=10.0)
        await pilot.press("h")
        await settle(app, pilot)
        assert isinstance(app.screen, HistoryScreen)
        lines = screen_lines(app)
        head = next(k for k, line in enumerate(lines) if " refine " in line and " changed" in line)
        assert "none" in lines[head + 2] and "refine, C" in lines[head + 2], lines
        assert any("since run 1: refine auto -> none; C default -> 10" in line for line in lines), lines
        await pilot.press("enter")
        await settle(app, pilot)
        assert isinstance(app.screen, CompareScreen)
        lines = screen_lines(app)
        assert lines[0].strip() == "A = run 1, B = run 2: refine auto vs none; C default vs 10", lines[:3]
        table = app.screen.query_one(DataTable)
        assert str(table.get_row("setting:refine")[2]) == "auto"
        assert str(table.get_row("setting:refine")[3]) == "none"
        # the comparison scrolls: its last row (a validation fit) can be reached, the title stays
        await pilot.press("pagedown", "pagedown", "pagedown", "pagedown")
        await settle(app, pilot)
        assert table.cursor_row == table.row_count - 1
        assert str(table.get_row_at(table.cursor_row)[0]).startswith("fit ")
        assert screen_lines(app)[0].strip().startswith("A = run 1, B = run 2: refine auto vs none")
        assert any(line.strip().startswith("fit track") for line in screen_lines(app))


def test_settings_diff_names_every_setting_and_skips_unknown_ones():
    a = RunRecord(1, "t", {"solver": "ols", "refine": "auto", "C": None, "dt": 0.02}, {}, {})
    b = RunRecord(2, "t", {"solver": "ols", "refine": "none", "C": 10.0, "savgol_order": 3}, {}, {})
    assert settings_diff(a, b) == [("refine", "auto", "none"), ("C", "default", "10")]
    c = RunRecord(3, "t", {"solver": "ols", "refine": "none", "monte_carlo": 20}, {}, {})
    assert ("monte_carlo", "0", "20") in settings_diff(b, c)
