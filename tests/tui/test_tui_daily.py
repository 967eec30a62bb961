"""Pilot tests of the TUI defects of the keyboard-only user test and of the daily-use
features: help, run history and comparison, export, autosave / recovery, settings
forms, long-work feedback, plots (80x24 unless said)."""

from __future__ import annotations

import dataclasses

import pytest

pytest.importorskip("textual")

from textual.widgets import Button, DataTable, Input, Select, TabbedContent
from tui_helpers import SIZE, screen_lines, screen_strips, screen_text, settle, short_session

from auvtui.errors import SimulationError
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.files import load_session, load_session_vehicle
from auvtui.sessions.session import default_session
from auvtui.tui.app import AuvApp, libsvm_estimate_s
from auvtui.tui.dialogs import (
    ChoiceDialog,
    ConfirmDialog,
    ManeuverDialog,
    SettingsDialog,
)
from auvtui.tui.format import fit_number, marked
from auvtui.tui.panes.parameters import COLUMNS
from auvtui.tui.panes.plots import bar_chart, downsample, equal_limits
from auvtui.tui.screens import CompareScreen, HelpScreen, HistoryScreen
from auvtui.tui.state.recovery import recovery_path
from auvtui.tui.state.runs import RunRecord, read_runs, runs_path


def messages(app) -> list[str]:
    return [n.message for n in app._notifications]


async def run_once(app, pilot):
    await pilot.press("r")
    await settle(app, pilot)
    assert app.result is not None, messages(app)


# ---- defect 1: NO_COLOR readable ----------------------------------------------------------


async def test_no_color_text_is_readable(monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        strips = screen_strips(app)
        visible = 0
        for strip in strips:
            for seg in strip:
                if not seg.text.strip() or seg.style is None:
                    continue
                visible += 1
                fg, bg = seg.style.color, seg.style.bgcolor
                # no colour at all: the terminal's own foreground on its own background
                assert fg is None or fg.is_default, (seg.text, seg.style)
                assert bg is None or bg.is_default, (seg.text, seg.style)
        assert visible > 50
        # the focused row (the cursor) is underlined and bold: Textual draws a cell's
        # "reverse" by swapping colours, which NO_COLOR drops
        table = app.query_one("#parameters-table", DataTable)
        row_y = table.region.y + 1 + table.cursor_row  # header line, then the rows
        cursor = [seg for seg in strips[row_y] if "Y_rr" in seg.text]
        assert cursor and cursor[0].style.underline and cursor[0].style.bold, [
            str(s.style) for s in strips[row_y]
        ]
        other = [seg for seg in strips[row_y + 1] if "Y_r " in seg.text]
        assert other and not other[0].style.underline


async def test_no_color_ticked_entries_differ_by_style(monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "enter")
        await pilot.pause()
        app.screen.query_one("#setting-dofs").deselect("K")
        await pilot.pause()
        marks = {}  # dof -> (the box's inner glyph, its style)
        for strip in screen_strips(app):
            segs = list(strip)
            text = "".join(seg.text for seg in segs)
            for dof in "YZKMN":
                for glyph in "X ":
                    if f"\u2590{glyph}\u258c {dof} " in text:
                        k = next(k for k, seg in enumerate(segs) if seg.text == "\u2590")
                        marks[dof] = (segs[k + 1].text, segs[k + 1].style)
        assert set("YZKM") <= set(marks), marks  # N is below the fold
        glyph, style = marks["K"]  # not ticked: an empty box, dim
        assert glyph == " " and style.dim and not style.bold
        assert all(marks[d][0] == "X" for d in "YZM")
        marks = {d: style for d, (_, style) in marks.items()}
        assert all(marks[d].bold and marks[d].underline for d in "YZM")  # ticked
        # a flag says its state in words
        box = app.screen.query_one("#setting-sensitivity")
        assert str(box.label) == "off"

        box.focus()  # scrolled into view
        await pilot.pause()

        def box_line():
            return screen_lines(app)[box.region.y]

        assert "\u2590 \u258c off" in box_line()  # and its box is empty
        box.toggle()
        await pilot.pause()
        assert str(box.label) == "on" and "\u2590X\u258c on" in box_line()


# ---- defect 2: numbers fit their column -----------------------------------------------------


def test_history_time_shows_the_date_of_an_older_run():
    from auvtui.tui.state.runs import RunRecord

    run = RunRecord(number=1, timestamp="2026-12-17T23:59:58Z", settings={}, coefficients={}, fits={})
    assert run.short_time(today="2026-12-17") == "23:59:58"
    assert run.short_time(today="2026-12-18") == "12-17 23:59"
    assert len(run.short_time(today="2027-01-01")) <= 11


def test_fit_number_keeps_value_and_mark():
    assert fit_number(5.72e5, 8) == "5.72e5"
    assert fit_number(5.72e5, 7) == "5.72e5"
    assert fit_number(-1.235e-4, 9) == "-0.000123"  # the binary value is -0.00012349...
    assert marked(-1.235e-4, 10, True) == "-0.000123*"
    assert marked(-1.235e-4, 8, True) == "-1.2e-4*"  # narrower: fewer digits, mark kept
    assert fit_number(123456789.0, 5) == "1.2e8"
    assert fit_number(0.0, 6) == "0" and fit_number(None, 5) == "-"
    assert fit_number(float("nan"), 5) == "-" and fit_number(float("inf"), 5) == "inf"
    for value in (-9.87654e-12, 3.3e33, -0.000999, 12345.6, -1.0):
        for width in (6, 7, 8, 9, 10):
            text = fit_number(value, width)
            assert len(text) <= width
            assert float(text) == pytest.approx(value, rel=0.06)  # never another value


async def test_edit_mark_and_cells_never_cut():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("K_p", -0.0001235)
        await run_once(app, pilot)
        table = app.query_one("#parameters-table", DataTable)
        widths = [w for _, w in COLUMNS]
        row = table.get_row("K_p")
        assert str(row[1]) == "-0.000123*"
        for k in range(table.row_count):
            for cell, width in zip(table.get_row_at(k), widths):
                assert len(str(cell)) <= width, (k, cell, width)


# ---- defect 3: the cursor row stays visible after a run -------------------------------------


async def test_cursor_row_stays_visible_after_run():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        table = app.query_one("#parameters-table", DataTable)
        table.move_cursor(row=19, scroll=True)  # far down the table (keys: one row each)
        await pilot.press("down")
        await pilot.pause()
        assert table.cursor_row == 20
        height_before = table.size.height
        await run_once(app, pilot)
        await pilot.press("1")
        await settle(app, pilot)
        # the detail area may take a line or two more (the whole text shows), the cursor row stays
        assert height_before - 3 <= table.size.height <= height_before
        visible_rows = table.size.height - 1  # the header
        top = int(table.scroll_y)
        assert top <= 20 < top + visible_rows, (top, visible_rows)


async def test_parameters_detail_shows_the_whole_text_and_keeps_the_cursor_row():
    """A long explanation (a refined run's reason and interval) shows whole at 80x24,
    on every row, and the cursor row stays in view."""
    import dataclasses

    from auvtui.model.dynamics import TERMS

    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        await pilot.press("1")
        await settle(app, pilot)
        coefs = app.result.identification.coefficients
        coefs["N_dr"] = dataclasses.replace(
            coefs["N_dr"], stderr=0.0012345, ci95=(-0.0163412, -0.0111987), reason="identified to 3.1 %"
        )
        coefs["Y_rr"] = dataclasses.replace(
            coefs["Y_rr"],
            identifiable=False,
            reason="interval wider than 5 % of the value; kept at the prior in the refined model; "
            "Monte Carlo spread 0.00213 disagrees with the stderr 0.000412",
        )
        # a refined model keeps Y_wp at the prior: the table shows the model's value, marked
        coefs["Y_wp"] = dataclasses.replace(
            coefs["Y_wp"],
            identified=-0.934,
            identifiable=False,
            stderr=0.00714,
            ci95=(-0.00754, 0.0204),
            reason="95 % interval [-0.00754, 0.0204] includes zero; kept at the prior in the refined model",
            kept_at_prior=True,
        )
        pane = app.query_one("ParametersPane")
        pane.refresh_view()
        await settle(app, pilot)
        prior = coefs["Y_wp"].reference
        assert prior == 0.23
        row = next(r for r in pane._rows if r[0] == "Y_wp")
        assert row[2:4] == ("0.23p", "0"), row
        words = pane.detail_text("Y_wp")
        assert "fit -0.934, model 0.23 (the prior, p)" in words and words.count("-0.00754") == 1, words
        assert "0.23p" in screen_text(app)  # the cell shows whole at 80 columns
        chart = bar_chart(app.result, 80).plain.splitlines()
        assert chart[0].endswith("ref # id = (p: prior)")
        k = next(i for i, line in enumerate(chart) if line.startswith("Y_wp "))
        assert chart[k + 1].rstrip().endswith("id  0.23p not ident."), chart[k + 1]
        record = RunRecord.from_result(9, app.ws.session, app.result)
        await app.push_screen(CompareScreen(record, record))
        await pilot.pause()
        cells = [str(x) for x in app.screen.query_one(DataTable).get_row("Y_wp")]
        assert cells[2:4] == ["0.23p", "0.23p"] and cells[5] == "0", cells
        assert "p: the model keeps the prior's value" in screen_text(app)
        await pilot.press("escape")
        await pilot.pause()
        table = app.query_one("#parameters-table", DataTable)
        names = [t.name for t in TERMS]
        heights = set()
        for name in ("Y_rr", "N_dr"):
            while table.cursor_row != names.index(name):
                await pilot.press("down" if table.cursor_row < names.index(name) else "up")
            await settle(app, pilot)
            words = pane.detail_text(name)
            assert ("-0.01634" in words and "-0.0112]" in words) or "disagrees" in words
            assert words in screen_text(app), (words, screen_text(app))
            top = int(table.scroll_y)
            assert top <= table.cursor_row < top + table.size.height - 1, (name, top, table.size.height)
            heights.add(table.size.height)
        assert len(heights) == 1  # the table does not jump while the cursor moves
        assert table.size.height >= 10


# ---- defect 4: the footer reads cleanly at 80 columns ---------------------------------------


async def test_footer_at_80_columns_every_pane():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        for key, must in (
            ("1", ("e Edit ref", "V Vehicle")),
            ("2", ("a Add", "S Session")),
            ("3", ("enter Settings",)),
            ("4", ("s Signal", "d Diff")),
        ):
            await pilot.press(key)
            await settle(app, pilot)
            footer = screen_lines(app)[-1]
            assert len(footer.rstrip()) <= 80
            for text in must + ("r Run", "? Help", "q Quit"):
                assert text in footer, (key, footer)
            assert "Panesr" not in footer and "W Save" not in footer and "palette" not in footer


# ---- defect 5: whole error messages ----------------------------------------------------------


async def test_run_error_shown_whole(monkeypatch):
    long = (
        "simulation diverged at t = 12.34 s in training maneuver 1 (zigzag 20/20 stbd): "
        "|w| exceeded 50 m/s; the reference model cannot fly this maneuver at this speed, "
        "try a smaller amplitude, a lower speed or a finer time step (dt); the vehicle file "
        "may also hold a coefficient with the wrong sign (check the edited values marked *)"
    )

    def fail(*args, **kwargs):
        raise SimulationError(long)

    monkeypatch.setattr("auvtui.pipeline.run_session", fail)
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "r")
        await settle(app, pilot)
        app.clear_notifications()
        await pilot.pause()
        assert long in screen_text(app)


async def test_settings_error_shown_whole():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "S")
        await pilot.pause()
        dialog = app.screen
        dialog.query_one("#setting-dt", Input).value = "0.1"
        dialog.query_one("#ok", Button).press()
        await pilot.pause()
        error = str(dialog.query_one("#dialog-error").render())
        assert "dt" in error and "(allowed:" in error
        assert " ".join(error.split()) in screen_text(app)


# ---- defect 6: a refused value cannot be left behind ------------------------------------------


async def test_refused_value_blocks_until_fixed_or_escaped(tmp_path):
    path = tmp_path / "s.yaml"
    app = AuvApp(short_session(), path=path)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "S")
        await pilot.pause()
        dialog = app.screen
        dialog.query_one("#setting-dt", Input).value = "0.5"
        await pilot.press("enter")
        await pilot.pause()
        assert app.screen is dialog and "dt" in str(dialog.query_one("#dialog-error").render())
        await pilot.press("r")  # typed into the form, not a run
        await pilot.press("w")
        await pilot.pause()
        assert not app.running and not path.exists()
        await pilot.press("escape")
        await pilot.pause()
        assert not isinstance(app.screen, SettingsDialog)
        assert app.session.dt == 0.02 and not app.modified
        assert "dt 0.02 s" in str(app.query_one("#session-settings").render())


# ---- defect 7: plots in a worker, downsampled -------------------------------------------------


async def test_long_validation_plot_is_downsampled_and_does_not_block():
    s = short_session(validation=(Zigzag(amplitude_deg=10, duration_s=1500),))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("4")
        await settle(app, pilot)
        pane = app.query_one("#plots-pane")
        assert len(app.ws.reference_sims[0].t) == 75001
        assert 0 < pane.last_points <= 4 * SIZE[0]
        pane.refresh_view()  # the UI thread only starts the drawing: a worker draws
        assert pane.drawing
        await settle(app, pilot)
        assert not pane.drawing
        assert "x-y track" in screen_text(app)


async def test_hidden_plots_pane_draws_nothing_until_shown():
    """At 80x24 the Plots pane draws only when it is on screen: a run made from another
    pane leaves it stale, and showing it again (same size, no resize) draws the run."""
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("4")
        await settle(app, pilot)
        assert "reference only" in screen_text(app)
        await pilot.press("1")
        await settle(app, pilot)
        pane = app.query_one("#plots-pane")
        token = pane.token
        await run_once(app, pilot)
        assert pane.stale and not pane.drawing  # redrawn for the run, but hidden: nothing drawn
        assert pane.token > token
        await pilot.press("4")
        await settle(app, pilot)
        assert not pane.stale
        assert "ref vs identified" in screen_text(app)


def test_downsample_and_equal_limits():
    idx = downsample(75001, 160)
    assert len(idx) == 160 and idx[0] == 0 and idx[-1] == 75000
    assert list(downsample(5, 160)) == [0, 1, 2, 3, 4]
    import numpy as np

    xs = np.array([0.0, 100.0])  # 100 m wide
    ys = np.array([0.0, 10.0])  # 10 m tall
    (x0, x1), (y0, y1) = equal_limits(xs, ys, cols=50, rows=20)
    # metres per column = metres per row / 2 (a cell is twice as tall as wide)
    assert (x1 - x0) / 50 == pytest.approx((y1 - y0) / 20 / 2)
    assert x0 <= 0 and x1 >= 100 and y0 <= 0 and y1 >= 10


# ---- defect 8: digits always switch panes -------------------------------------------------------


async def test_digits_switch_panes_from_every_focus_stop():
    # every focus stop of every pane (its focus chain, reached with tab from where the
    # pane's key puts the focus) is visited once; from each, the next pane's digit must
    # switch panes. The steps go round the panes, so a step's digit also brings the app
    # to the pane of the next step (one pane switch per focus stop, 9 at 80x24).
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        tabs = app.query_one(TabbedContent)
        before = app.session
        keys = {"parameters": "1", "maneuvers": "2", "identification": "3", "plots": "4"}
        chains: dict[str, list] = {}  # each pane's focus chain, read on its first visit
        visited: dict[str, set] = {pane_id: set() for pane_id in keys}

        def steps():
            k = 0
            while k == 0 or any(k < len(c) for c in chains.values()):
                for pane_id in keys:
                    if pane_id not in chains or k < len(chains[pane_id]):
                        yield pane_id, k
                k += 1

        plan = steps()
        step = next(plan)
        while step is not None:
            pane_id, tabs_pressed = step
            if tabs.active != pane_id:
                await pilot.press(keys[pane_id])
                await pilot.pause()
            assert tabs.active == pane_id
            if pane_id not in chains:
                chains[pane_id] = list(app.screen.focus_chain)
                assert len(chains[pane_id]) >= 2, (pane_id, chains[pane_id])
            for _ in range(tabs_pressed):
                await pilot.press("tab")
            assert app.focused in chains[pane_id], (pane_id, tabs_pressed, app.focused)
            visited[pane_id].add(app.focused)
            step = next(plan, None)
            following = step[0] if step is not None else "parameters"
            if following == pane_id:
                following = next(p for p in keys if p != pane_id)
            await pilot.press(keys[following])
            await pilot.pause()
            assert tabs.active == following, (pane_id, tabs_pressed, app.focused)
        for pane_id, chain in chains.items():  # every focus stop was tried
            assert visited[pane_id] == set(chain), (pane_id, chain, visited[pane_id])
        assert not app.screen.query(Input)  # no inline input a digit could land in
        assert app.session == before and not app.modified


# ---- defect 9: each maneuver type's own defaults ---------------------------------------------


async def test_type_change_uses_the_new_types_defaults():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "a")
        await pilot.pause()
        dialog = app.screen
        assert isinstance(dialog, ManeuverDialog)
        dialog.query_one("#maneuver-type", Select).value = "straight"
        await pilot.pause()
        assert dialog.query_one("#field-duration_s", Input).value == "30"
        dialog.query_one("#maneuver-type", Select).value = "multistep"
        await pilot.pause()
        assert dialog.query_one("#field-duration_s", Input).value == "120"
        # a value the user typed is carried
        dialog.query_one("#field-duration_s", Input).value = "77"
        dialog.query_one("#maneuver-type", Select).value = "turning_circle"
        await pilot.pause()
        assert dialog.query_one("#field-duration_s", Input).value == "77"


# ---- defect 10: header during a run, counting from 1, real limits ------------------------------


async def test_parameters_header_during_a_run():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.ws.start_run()
        app.refresh_panes()
        head = str(app.query_one("#parameters-head").render())
        assert "press r" not in head and "run in progress" in head
        app.ws.stop_run("cancelled", "cancelled")


async def test_parameters_header_while_a_run_is_going(monkeypatch):
    """Defect 10 through the keys only: r starts a run that the test holds open."""
    import threading

    gate = threading.Event()

    def held(*args, **kwargs):
        gate.wait(10)
        raise SimulationError("stopped by the test")

    monkeypatch.setattr("auvtui.pipeline.run_session", held)
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("r")
        await pilot.pause()
        head = str(app.query_one("#parameters-head").render())
        gate.set()
        await settle(app, pilot)
    assert "press r" not in head and "run in progress" in head, head


def test_errors_count_maneuvers_from_one(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        "version: 1\ntraining:\n  - {type: zigzag, amplitude_deg: 20}\n"
        "  - {type: zigzag, amplitude_deg: 40}\n"
    )
    with pytest.raises(Exception) as info:
        load_session(bad)
    text = str(info.value)
    assert "training[2].amplitude_deg" in text and "training[1]" not in text
    assert info.value.field == "training[1].amplitude_deg"  # the YAML list index inside


def test_duration_limit_names_the_real_limit():
    s = default_session().replace(training=(Zigzag(duration_s=100000),))
    with pytest.raises(Exception) as info:
        s.check_maneuvers(load_session_vehicle(s))
    text = str(info.value)
    assert "duration_s" in text and "20000" in text  # 1e6 steps at dt 0.02 s


def test_readme_dt_bounds_are_the_apps():
    """Defect 10: the documented dt bounds (docs/sessions.md) are the ones the session applies."""
    import re
    from pathlib import Path

    from auvtui.errors import InputError

    readme = (Path(__file__).resolve().parents[2] / "docs" / "sessions.md").read_text()
    row = next(line for line in readme.splitlines() if line.startswith("| `dt` |"))
    lo, hi = (float(x) for x in re.search(r"([0-9.]+) <= dt <= ([0-9.]+)", row).groups())
    for dt in (lo, hi):
        assert default_session().replace(dt=dt).dt == dt
    for dt in (lo * 0.99, hi * 1.01):
        with pytest.raises(InputError) as info:
            default_session().replace(dt=dt)
        assert f"{lo:g} <= dt <= {hi:g}" in str(info.value)


# ---- 11: help ---------------------------------------------------------------------------------


async def test_help_lists_pane_and_global_keys_and_escape_closes():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "question_mark")
        await pilot.pause()
        assert isinstance(app.screen, HelpScreen)
        text = app.screen.text
        for line in (
            "Maneuvers pane:",
            "a  add a maneuver",
            "S  session settings",
            "r  run the",
            "q  Quit",
            "?  this help",
        ):
            assert line in text, line
        await pilot.press("escape")
        await pilot.pause()
        assert not isinstance(app.screen, HelpScreen)
        await pilot.press("4", "f1")
        await pilot.pause()
        assert "Plots pane:" in app.screen.text and "d  difference" in app.screen.text
        await pilot.press("escape")
        # the keys panel of the palette closes with escape too
        app.action_show_help_panel()
        await pilot.pause()
        assert app.screen.query("HelpPanel")
        await pilot.press("escape")
        await pilot.pause()
        assert not app.screen.query("HelpPanel")


async def test_help_follows_a_remapped_key():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_keymap({"app.history": "H"})
        await pilot.press("question_mark")
        await pilot.pause()
        assert "H  run history" in app.screen.text


# ---- 12, 13: selects and settings forms ---------------------------------------------------------


async def test_identification_settings_form():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "enter")
        await pilot.pause()
        dialog = app.screen
        assert isinstance(dialog, SettingsDialog)
        assert isinstance(dialog.query_one("#setting-solver"), Select)
        assert isinstance(dialog.query_one("#setting-derivatives"), Select)
        dialog.query_one("#setting-solver", Select).value = "ridge"
        dialog.query_one("#setting-derivatives", Select).value = "savgol"
        dialog.query_one("#setting-epsilon", Input).value = "0.05"
        dofs = dialog.query_one("#setting-dofs")
        dofs.deselect("K")
        dialog.query_one("#setting-vif_threshold", Input).value = "500"
        dialog.query_one("#ok", Button).press()
        await settle(app, pilot)
        assert app.screen is not dialog, str(dialog.query_one("#dialog-error").render())
        ident = app.session.identification
        assert (ident.solver, ident.derivatives, ident.epsilon, ident.vif_threshold) == (
            "ridge",
            "savgol",
            0.05,
            500.0,
        )
        assert ident.dofs == ("Y", "Z", "M", "N") and ident.terms is None
        assert app.modified
        assert "solver ridge" in screen_text(app)


async def test_dialog_buttons_left_right_and_vehicle_is_picked():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.ws.set_reference("Y_r", 0.01)
        await pilot.press("o")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog) and app.focused.id == "cancel"
        await pilot.press("left")
        assert app.focused.id == "discard"
        await pilot.press("right")
        assert app.focused.id == "cancel"
        await pilot.press("escape")
        await pilot.press("1", "V")
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog)
        await pilot.press("down", "enter")  # the second bundled vehicle, picked from the list
        await settle(app, pilot)
        assert app.session.vehicle == "remus100" or isinstance(app.screen, ConfirmDialog)


async def test_vehicle_switch_offers_to_clamp(tmp_path):
    from auvtui.model.maneuvers import TurningCircle
    from auvtui.sessions.files import resolve_vehicle_path

    # a vehicle whose rudder stops at 18 deg (npsauv2's allows 30): typed here, not read back
    text = resolve_vehicle_path("npsauv2").read_text()
    line = "rudder:      {max_deg: 30.0,"
    assert line in text
    small = tmp_path / "small-rudder.yaml"
    small.write_text(text.replace(line, "rudder:      {max_deg: 18.0,"))
    s = short_session(
        training=(Zigzag(amplitude_deg=28, duration_s=40), Zigzag(amplitude_deg=10, duration_s=40)),
        validation=(TurningCircle(rudder_deg=25, duration_s=40),),
    )
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        for answer in ("cancel", "clamp"):
            await pilot.press("1", "V")
            await pilot.pause()
            assert isinstance(app.screen, ChoiceDialog)
            app.screen.query_one(Input).value = str(small)
            app.screen.query_one(Input).focus()
            await pilot.press("enter")
            await pilot.pause()
            assert isinstance(app.screen, ConfirmDialog)
            question = str(app.screen.query_one(".dialog-title").render())
            assert "2 maneuver(s) exceed" in question and "training 1, validation 1" in question
            assert app.focused.id == "cancel"  # the safe answer first
            if answer == "cancel":
                await pilot.press("enter")
                await pilot.pause()
                await pilot.press("escape")  # the vehicle dialog stays open: leave it
                await pilot.pause()
                assert app.session is s and not app.modified
                continue
            await pilot.press("left", "enter")  # to Clamp, keyboard only
            await settle(app, pilot)
        assert app.session.vehicle == str(small) and app.modified
        assert [m.amplitude_deg for m in app.session.training] == [18.0, 10.0]
        assert app.session.validation[0].rudder_deg == 18.0
        assert not isinstance(app.screen, (ChoiceDialog, ConfirmDialog))
        assert any("clamped" in m for m in messages(app))


async def test_added_mass_is_editable():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        table = app.query_one("#parameters-table", DataTable)
        name = list(app.vehicle.added_mass)[0]
        table.move_cursor(row=table.get_row_index(name))
        await pilot.press("e")
        await pilot.pause()
        value = app.vehicle.added_mass[name]
        app.screen.query_one(Input).value = repr(value * 1.1)
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.session.coefficient_overrides == {name: pytest.approx(value * 1.1)}
        assert str(table.get_row(name)[1]).endswith("*")


# ---- 14: long work shows life ------------------------------------------------------------------


async def test_running_stage_shows_elapsed_time():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3")
        ws = app.ws
        ws.start_run()
        ws.run_started -= 12.0
        ws.progress(0.3, "identify", "Y", "identifying Y")
        ws.stage_started -= 4.0
        app.tick()
        line = str(app.query_one("#run-stage").render())
        assert "identifying: 4 s (run 12 s)" in line
        # the refinement is a stage of its own; when it restarts its fit the bar stays put
        ws.progress(0.65, "refine", None, "refit")
        ws.progress(0.45, "refine", None, "start states again")
        app.tick()
        assert "output-error refinement: 0 s" in str(app.query_one("#run-stage").render())
        assert ws.run_fraction == 0.65
        # a long log line wraps at 80 columns: all of it is on screen
        words = "refit of 18 coefficients (9 at the prior): Jacobian 9 (18 columns), cost 1.234e+05 end"
        app.add_log(f" 64.8 %    7.3 s {words}")
        await pilot.pause()
        assert "cost 1.234e+05 end" in screen_text(app)
        ws.stop_run("cancelled", "cancelled")


def test_libsvm_estimate_grows_as_n_squared():
    assert libsvm_estimate_s(4000) == pytest.approx(4 * libsvm_estimate_s(2000))
    assert libsvm_estimate_s(2000) * 5 == pytest.approx(25.0)  # the README's 25 s, 5 equations


async def test_first_paint_does_not_wait_for_the_simulator():
    # the reference simulation starts after the first refresh, in a worker: the
    # first screen is there before it ends (the time is measured in tmux, see README)
    app = AuvApp(default_session())
    async with app.run_test(size=SIZE) as pilot:
        await pilot.pause()
        assert "vehicle npsauv2" in screen_text(app)
        await pilot.press("4")
        await pilot.pause()
        if not app.ws.simulator_ready and not app.ws.reference_sims:
            assert "preparing the simulator (first run only)" in screen_text(app)
        await settle(app, pilot)


# ---- 15: run history and comparison --------------------------------------------------------------


async def test_two_runs_compare_and_history_saved(tmp_path):
    path = tmp_path / "mine.yaml"
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        app.ws.set_identification("derivatives", "savgol")
        app.session_changed()
        await run_once(app, pilot)
        assert [r.number for r in app.ws.runs] == [1, 2]
        await pilot.press("h")
        await pilot.pause()
        assert isinstance(app.screen, HistoryScreen)
        await pilot.press("enter")  # the highlighted (latest) run against the one before
        await pilot.pause()
        assert isinstance(app.screen, CompareScreen)
        text = screen_text(app)
        first = app.ws.runs[0].settings["derivatives"]
        assert first != "savgol"
        assert f"A = run 1, B = run 2: derivatives {first} vs savgol" in text
        table = app.screen.query_one(DataTable)
        a = app.ws.runs[0].coefficients["Y_r"]["identified"]
        b = app.ws.runs[1].coefficients["Y_r"]["identified"]
        assert str(table.get_row("Y_r")[4]) == fit_number(b - a, 9)
        await pilot.press("escape", "escape")
        await pilot.pause()
        # no edit left (as if undone), but the runs are in no history file: q and o ask first
        app.ws.set_modified(False)
        for key in ("q", "o"):
            await pilot.press(key)
            await pilot.pause()
            assert isinstance(app.screen, ConfirmDialog), key
            question = str(app.screen.query_one(".dialog-title").render())
            assert question.startswith("2 runs of this session are in no history file and would be lost")
            app.screen.query_one("#cancel", Button).press()
            await pilot.pause()
            await pilot.pause()
        assert app.is_running and len(app.ws.runs) == 2
        app.ws.path = None
        await pilot.press("w")
        await pilot.pause()
        app.screen.query_one(Input).value = str(path)
        await pilot.press("enter")
        await settle(app, pilot)
        assert path.exists()
        await pilot.press("q")  # saved with its history: nothing to ask
        await pilot.pause()
    assert app.return_code == 0
    runs = read_runs(runs_path(path))
    assert [r.settings["derivatives"] for r in runs] == [first, "savgol"]
    assert runs[1].coefficients["Y_r"]["identified"] == pytest.approx(b)
    again = AuvApp(load_session(path))
    assert [r.number for r in again.ws.runs] == [1, 2]


# ---- 17: export ----------------------------------------------------------------------------------


async def test_export_writes_the_batch_files(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "results"
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("x")
        await pilot.pause()
        assert any("nothing to export" in m for m in messages(app))
        await run_once(app, pilot)
        await pilot.press("x")
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog)
        app.screen.query_one(Input).value = "results"  # relative: in the working folder
        await pilot.press("enter")
        await settle(app, pilot)
        assert any(m.endswith(f"files to {out}") for m in messages(app)), messages(app)
        names = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
        # the same files as the batch writes for the same session
        from auvtui.cli import main
        from auvtui.sessions.files import save_session

        save_session(app.session, tmp_path / "s.yaml")
        assert main(["--batch", "--quiet", "--out", str(tmp_path / "batch"), str(tmp_path / "s.yaml")]) == 0
        batch = tmp_path / "batch"
        assert names == sorted(str(p.relative_to(batch)) for p in batch.rglob("*") if p.is_file())
        assert {
            "identified-model.yaml",
            "report.txt",
            "results.yaml",
            "session.yaml",
            "training/01-zigzag-20-20-stbd.csv",
        } <= set(names)
        # a non-empty folder: asked first
        await pilot.press("x")
        await pilot.pause()
        app.screen.query_one(Input).value = str(out)
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog) and app.focused.id == "cancel"


async def test_no_color_dropdown_highlight_and_ticked_boxes_are_visible(monkeypatch):
    """NO_COLOR: the highlighted option of a select's dropdown and the cursor row of a
    tick list are styled (bold and underlined), and an unticked box is empty."""
    monkeypatch.setenv("NO_COLOR", "1")
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "enter")
        await settle(app, pilot)
        await pilot.press("enter", "down")  # the solver's dropdown, one down from ols
        await pilot.pause()
        overlay = app.focused
        assert type(overlay).__name__ == "SelectOverlay"
        highlighted = str(overlay.get_option_at_index(overlay.highlighted).prompt)

        def styled(word):
            return [
                seg
                for strip in screen_strips(app)
                for seg in strip
                if seg.text.strip() == word and seg.style is not None
            ]

        assert any(s.style.bold and s.style.underline for s in styled(highlighted)), styled(highlighted)
        await pilot.press("escape")
        await pilot.pause()
        dofs = app.screen.query_one("#setting-dofs")
        dofs.focus()
        await pilot.press("space", "down")  # untick Y, the cursor on Z
        await pilot.pause()
        assert "Y" not in dofs.selected
        lines = screen_lines(app)
        assert any("\u2590 \u258c Y " in line for line in lines), lines
        assert any("\u2590X\u258c Z " in line for line in lines), lines
        assert any(s.style.bold and s.style.underline for s in styled("Z")), styled("Z")


# ---- 18: autosave and recovery -----------------------------------------------------------------


async def test_recovery_file_written_offered_and_removed(tmp_path):
    path = tmp_path / "mine.yaml"
    from auvtui.sessions.files import save_session

    save_session(short_session(), path)
    app = AuvApp(load_session(path))
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("N_r", -0.02)
        app.autosave()  # the 2 s timer
        rec = recovery_path(path)
        assert rec.exists() and "N_r" in rec.read_text()
        # an SSH drop: the process dies without a clean quit
    assert rec.exists()
    app2 = AuvApp(load_session(path))
    async with app2.run_test(size=SIZE) as pilot:
        await settle(app2, pilot)
        assert isinstance(app2.screen, ConfirmDialog)
        app2.screen.query_one("#restore", Button).press()
        await settle(app2, pilot)
        assert app2.session.coefficient_overrides == {"N_r": -0.02} and app2.modified
        assert load_session(path).coefficient_overrides == {}  # the file itself untouched
        await pilot.press("q")
        await pilot.pause()
        app2.screen.query_one("#discard", Button).press()
        await pilot.pause()
    assert not rec.exists()


async def test_recovery_is_kept_per_session_and_names_it(state_dir):
    """An example's unsaved edits are never offered to the default session (nor to
    another example), and the offer names the session they belong to."""
    procedure = load_session("paper-procedure")
    app = AuvApp(procedure)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("N_r", -0.02)
        app.autosave()
        kept = app.workspace.recovery_file()
        assert kept.exists() and kept.parent == state_dir
        # killed: no clean quit
    assert kept.exists()
    for other in (default_session(), load_session("trial-logs")):
        app2 = AuvApp(other)
        async with app2.run_test(size=SIZE) as pilot:
            await settle(app2, pilot)
            assert not isinstance(app2.screen, ConfirmDialog), other.name
            assert app2.session.name == other.name and not app2.modified
    # an older shared file of the example: the default session does not offer it either
    legacy = state_dir / "new-session.recovery.yaml"
    legacy.write_text(kept.read_text())  # recovery_of: the example's file
    app3 = AuvApp(default_session())
    async with app3.run_test(size=SIZE) as pilot:
        await settle(app3, pilot)
        assert not isinstance(app3.screen, ConfirmDialog)
        assert app3.workspace.left_behind().recovery is None and not app3.modified
    app4 = AuvApp(load_session("paper-procedure"))
    async with app4.run_test(size=SIZE) as pilot:
        await settle(app4, pilot)
        assert isinstance(app4.screen, ConfirmDialog)
        assert "bundled example paper-procedure" in app4.screen.question
        app4.screen.query_one("#restore", Button).press()
        await settle(app4, pilot)
        assert app4.session.coefficient_overrides == {"N_r": -0.02}
        assert app4.session.name == "paper-procedure"


async def test_log_entry_detail_names_file_duration_rate_and_bad_files(tmp_path):
    import shutil

    from auvtui.sessions.files import example_path

    # the bundled trial-logs session and its logs, copied so one log can be broken
    src = example_path("trial-logs")
    shutil.copytree(src.parent / "trial-logs", tmp_path / "trial-logs")
    shutil.copy(src, tmp_path / "trial-logs.yaml")
    session = load_session(tmp_path / "trial-logs.yaml")
    first = session.training[0]
    app = AuvApp(session)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("2")
        await settle(app, pilot)
        text = str(app.query_one("#maneuver-detail").render())
        assert app.query_one("#maneuver-detail").display
        assert text.startswith("log ") and first.path(session.base_dir).name in text
        assert " s at 20 Hz" in text
        # a simulated maneuver has no detail line
        app.workspace.session = session.replace(training=(Zigzag(amplitude_deg=20, duration_s=40),))
        app.query_one("ManeuversPane").refresh_view()
        await pilot.pause()
        assert not app.query_one("#maneuver-detail").display
        # a log file that went missing is named, not a crash
        first.path(session.base_dir).unlink()
        app.workspace.session = session
        app.query_one("ManeuversPane").refresh_view()
        await pilot.pause()
        assert "cannot be read" in str(app.query_one("#maneuver-detail").render())
        assert "not found" in str(app.query_one("#maneuver-detail").render())


# ---- 13: the measurement model, refinement and Monte Carlo in the forms --------------------------


def form_error(dialog) -> str:
    return str(dialog.query_one("#dialog-error").render())


async def open_session_form(app, pilot):
    await pilot.press("2", "S")
    await pilot.pause()
    assert isinstance(app.screen, SettingsDialog)
    return app.screen


async def test_session_form_edits_the_measurement_model_and_saves_it(tmp_path):
    from auvtui.sim.measurement import MeasurementModel, Outliers

    path = tmp_path / "meas.yaml"
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        dialog = await open_session_form(app, pilot)
        assert isinstance(dialog.query_one("#setting-preset"), Select)  # picked, not typed
        from auvtui.sim.measurement import PRESETS

        assert dialog.query_one("#setting-noise-p", Input).placeholder == "blank: the preset's (0)"
        dialog.query_one("#setting-preset", Select).value = "medium"
        await pilot.pause()  # a blank noise field's help follows the preset picked
        p_help = dialog.query_one("#setting-noise-p", Input).placeholder
        assert p_help == f"blank: the preset's ({PRESETS['medium']['p']:g})" and PRESETS["medium"]["p"] > 0
        dialog.query_one("#setting-rate_hz", Input).value = "10"
        dialog.query_one("#setting-latency_s", Input).value = "0.04"
        dialog.query_one("#setting-outlier_fraction", Input).value = "0.02"
        dialog.query_one("#setting-outlier_size", Input).value = "8"
        chans = dialog.query_one("#setting-outlier_channels")
        chans.deselect("p")
        dialog.query_one("#setting-noise-r", Input).value = "1e-3"
        dialog.query_one("#setting-noise-psi", Input).value = "0"  # an override to none
        dialog.query_one("#ok", Button).press()
        await settle(app, pilot)
        assert app.screen is not dialog, form_error(dialog)
        expected = MeasurementModel(
            preset="medium",
            rate_hz=10.0,
            noise={"r": 1e-3, "psi": 0.0},
            latency_s=0.04,
            outliers=Outliers(0.02, 8.0, ("q", "r")),
        )
        assert app.session.measurement == expected and app.modified
        assert "meas. medium 10 Hz +noise,latency,outliers 2 %" in screen_text(app)
        # the form shows what the session holds when opened again
        from auvtui.tui.dialogs import session_settings, setting_text

        shown = {x.name: setting_text(x.value) for x in session_settings(app.session) if x.kind != "heading"}
        assert (shown["preset"], shown["rate_hz"], shown["noise-r"], shown["noise-v"]) == (
            "medium",
            "10",
            "0.001",
            "",
        )
        assert app.save_to(path) is None
        text = path.read_text()
        assert "preset: medium" in text and "rate_hz: 10" in text
        assert load_session(path).measurement == expected
        # blanking the outlier fraction removes the outliers; blank noise = the preset's
        dialog = await open_session_form(app, pilot)
        for name in ("outlier_fraction", "outlier_size", "noise-r", "rate_hz"):
            dialog.query_one(f"#setting-{name}", Input).value = ""
        dialog.query_one("#ok", Button).press()
        await settle(app, pilot)
        m = app.session.measurement
        assert m.outliers is None and dict(m.noise) == {"psi": 0.0} and m.rate_hz is None
        assert m.sigma("r") == pytest.approx(5 * 3.49e-4)
        assert app.save_to(path) is None
    assert load_session(path).measurement == m


def test_session_settings_refuse_bad_measurement_values_by_name():
    from auvtui.tui.dialogs import FieldError, read_setting, session_settings, setting_text
    from auvtui.tui.state.workspace import Workspace

    ws = Workspace(short_session())
    before = ws.session
    settings = {s.name: s for s in session_settings(before) if s.kind != "heading"}
    shown = {s.name: s.value for s in settings.values()}
    assert ws.apply_session_settings(shown) is None and ws.session is before  # unchanged: no edit
    assert [settings[k].kind for k in ("latency_s", "bias", "drift", "quantization")] == [
        "latency",
        "channels",
        "channels",
        "channels",
    ]

    def typed(name: str, text: str):
        return read_setting(settings[name], text)

    for field, value, named in (
        ("rate_hz", 2.0, "measurement.rate_hz"),  # below 5 Hz
        ("rate_hz", 100.0, "measurement.rate_hz"),  # faster than 1/dt = 50 Hz
        ("outlier_fraction", 0.7, "measurement.outliers.fraction"),
        ("outlier_size", 5.0, "measurement.outliers.fraction"),  # a size without a fraction
        ("latency_s", 9.0, "measurement.latency_s"),
        ("latency_s", typed("latency_s", "r 0.1, psi 9"), "measurement.latency_s.psi"),
        ("noise-r", -1.0, "measurement.noise.r"),
        ("noise-psi", 1e3, "measurement.noise.psi"),  # beyond any sensor
        ("bias", typed("bias", "r 1e3"), "measurement.bias.r"),  # beyond any sensor
        ("drift", typed("drift", "psi -1e-4"), "measurement.drift.psi"),  # a std >= 0
        ("quantization", typed("quantization", "r 1e-4, yaw 1"), "measurement.quantization.yaw"),
        ("preset", "extreme", "measurement.preset"),
        ("dt", 0.5, "dt"),
    ):
        error = ws.apply_session_settings({**shown, field: value})
        assert error is not None and f"{named}:" in error, (field, error)
        assert "allowed:" in error and "\n" not in error, error
        assert ws.session is before and not ws.modified
    error = ws.apply_session_settings({**shown, "bias": typed("bias", "yaw 1")})
    assert "unknown channel 'yaw' (allowed: u v w p q r x y z phi theta psi" in error
    for name, text, words in (  # what the form cannot read names the field and the entry
        ("bias", "r", "measurement.bias: entry 1 'r' is not a channel and a value"),
        ("drift", "psi 1e-4, r fast", "measurement.drift.r: 'fast' is not a number"),
        ("latency_s", "soon", "measurement.latency_s: entry 1 'soon'"),
    ):
        with pytest.raises(FieldError, match="allowed: .*e.g.") as err:
            typed(name, text)
        assert str(err.value).startswith(words), str(err.value)
    # the typed text of a session's values reads back as the same values: no spurious edit
    meas = dataclasses.replace(
        before.measurement,
        bias={"r": 1 / 3, "psi": -0.01},
        drift={"psi": 1e-4},
        quantization={"r": 2.5e-7},
        latency_s={"r": 0.05},
    )
    for latency in ({"r": 0.05}, {}, 0.0, 0.04):
        ws = Workspace(short_session(measurement=dataclasses.replace(meas, latency_s=latency)))
        session = ws.session
        values = {
            s.name: read_setting(s, setting_text(s.value)) if s.kind in ("channels", "latency") else s.value
            for s in session_settings(session)
            if s.kind != "heading"
        }
        assert ws.apply_session_settings(values) is None and ws.session is session, latency
        assert not ws.modified


async def test_session_form_keeps_a_refused_value_and_names_it():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        before = app.session
        dialog = await open_session_form(app, pilot)
        # a field far down the form, refused: the error line takes two rows at 80x24 and
        # the field typed in stays in view
        bias = dialog.query_one("#setting-bias", Input)
        bias.focus()
        await pilot.pause()
        fields = dialog.query_one("#settings-fields")
        bias.value = "yaw 1"
        await pilot.press("enter")  # (no error line shown yet)
        for _ in range(100):  # the field is scrolled into view after the next refresh (loaded: later)
            await pilot.pause(0.02)
            if fields.region.contains_region(bias.region):
                break
        assert "measurement.bias.yaw" in form_error(dialog)
        assert dialog.focused is bias and fields.region.contains_region(bias.region), (
            fields.region,
            bias.region,
            form_error(dialog),
            fields.scroll_y,
            fields.max_scroll_y,
            dialog.query_one("#dialog-error").region,
        )
        bias.value = ""
        for field, text, named in (
            ("noise-r", "abc", "noise r"),  # not a number: the form's own label
            ("rate_hz", "2", "measurement.rate_hz"),  # refused by the measurement model
        ):
            dialog.query_one("#setting-noise-r", Input).value = ""
            dialog.query_one(f"#setting-{field}", Input).value = text
            await pilot.press("enter")  # enter in any field is OK
            await pilot.pause()
            assert app.screen is dialog, field
            assert named in form_error(dialog), (field, form_error(dialog))
            assert dialog.query_one(f"#setting-{field}", Input).value == text
            assert app.session is before and not app.modified
        await pilot.press("escape")
        await pilot.pause()
        assert app.session is before and not app.modified and app.screen is not dialog


async def test_session_form_edits_bias_drift_quantization_and_latency_per_channel(tmp_path):
    from auvtui.sim.measurement import MeasurementModel

    path = tmp_path / "per-channel.yaml"
    meas = MeasurementModel(preset="low", bias={"r": 0.001}, drift={"psi": 1e-4}, latency_s={"r": 0.1})
    app = AuvApp(short_session(measurement=meas))
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        before = app.session
        dialog = await open_session_form(app, pilot)
        help_text = str(dialog.query_one(".dialog-help").render())
        assert "e.g. r 0.001, psi 0.01" in help_text and "kept as in the file" not in help_text
        field = lambda name: dialog.query_one(f"#setting-{name}", Input)  # noqa: E731
        assert [field(k).value for k in ("bias", "drift", "quantization", "latency_s")] == [
            "r 0.001",
            "psi 0.0001",
            "",
            "r 0.1",
        ]
        assert "blank: none" in field("quantization").placeholder
        await pilot.press("enter")  # OK with nothing edited changes nothing
        await settle(app, pilot)
        assert app.screen is not dialog and app.session is before and not app.modified
        dialog = await open_session_form(app, pilot)
        field("bias").value = "r 0.001, yaw 0.01"  # not a channel: named, with the channels
        await pilot.press("enter")
        await pilot.pause()
        assert app.screen is dialog and app.session is before and not app.modified
        error = form_error(dialog)
        assert "measurement.bias.yaw: unknown channel 'yaw' (allowed: u v w p q r" in error, error
        assert field("bias").value == "r 0.001, yaw 0.01"
        field("bias").value = "r -0.002, psi 0.01"
        field("drift").value = ""
        field("quantization").value = "psi 0.0017"
        field("latency_s").value = "r 0.05, psi 0.1"
        dialog.query_one("#setting-preset", Select).value = "high"
        dialog.query_one("#ok", Button).press()
        await settle(app, pilot)
        assert app.screen is not dialog, form_error(dialog)
        expected = MeasurementModel(
            preset="high",
            bias={"r": -0.002, "psi": 0.01},
            quantization={"psi": 0.0017},
            latency_s={"r": 0.05, "psi": 0.1},
        )
        assert app.session.measurement == expected and app.modified
        assert app.save_to(path) is None
    text = path.read_text()
    assert "quantization:\n    psi: 0.0017" in text and "drift: {}" in text, text
    assert load_session(path).measurement == expected


async def open_ident_form(app, pilot):
    await pilot.press("3", "enter")
    await pilot.pause()
    assert isinstance(app.screen, SettingsDialog)
    return app.screen


async def test_identification_form_refine_despike_and_monte_carlo(tmp_path, monkeypatch):
    path = tmp_path / "refine.yaml"
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        dialog = await open_ident_form(app, pilot)
        for name in ("refine", "despike", "derivatives", "solver"):
            assert isinstance(dialog.query_one(f"#setting-{name}"), Select), name
        # Monte Carlo without the refinement is refused, naming the field
        dialog.query_one("#setting-refine", Select).value = "none"
        dialog.query_one("#setting-monte_carlo", Input).value = "20"
        dialog.query_one("#ok", Button).press()
        await pilot.pause()
        assert app.screen is dialog and "Monte Carlo N" in form_error(dialog)
        dialog.query_one("#setting-refine", Select).value = "output-error"
        dialog.query_one("#setting-monte_carlo", Input).value = "1"
        dialog.query_one("#ok", Button).press()
        await pilot.pause()
        assert app.screen is dialog and "2..1000" in form_error(dialog)
        dialog.query_one("#setting-despike_window", Input).value = "8"
        dialog.query_one("#setting-monte_carlo", Input).value = "20"
        dialog.query_one("#ok", Button).press()
        await pilot.pause()
        assert app.screen is dialog and "despike_window" in form_error(dialog)
        dialog.query_one("#setting-despike_window", Input).value = "9"
        dialog.query_one("#setting-despike", Select).value = "on"
        dialog.query_one("#setting-derivatives", Select).value = "savgol"
        dialog.query_one("#setting-savgol_window_s", Input).value = "0.8"
        dialog.query_one("#setting-interval_pct", Input).value = "12"
        dialog.query_one("#ok", Button).press()
        await settle(app, pilot)
        assert app.screen is not dialog, form_error(dialog)
        ident = app.session.identification
        assert (ident.refine, ident.despike, ident.despike_window) == ("output-error", "on", 9)
        assert (ident.derivatives, ident.savgol_window_s, ident.interval_pct) == ("savgol", 0.8, 12.0)
        assert app.ws.monte_carlo == 20
        assert "refine output-error MC 20" in screen_text(app)
        # the run gets the Monte Carlo seeds (the pipeline itself is not run here)
        seen = {}

        def fake_run(session, **kwargs):
            seen.update(kwargs, refine=session.identification.refine)
            raise SimulationError("stopped by the test")

        monkeypatch.setattr("auvtui.pipeline.run_session", fake_run)
        await pilot.press("r")
        await settle(app, pilot)
        assert seen["monte_carlo"] == 20 and seen["refine"] == "output-error"
        assert app.save_to(path) is None
    again = load_session(path)
    assert again.identification == app.session.identification
    assert "refine: output-error" in path.read_text()


# ---- log entries: the add-log dialog and the measured vs identified vs prior plot ------------


def trial_log(tmp_path, name="zigzag-15-15.csv"):
    """A copy of one bundled trial log (50 s at 20 Hz, x and y logged)."""
    import shutil

    from auvtui.sessions.files import example_path

    src = example_path("trial-logs").parent / "trial-logs" / name
    dst = tmp_path / name
    shutil.copy(src, dst)
    return dst


async def test_add_log_dialog_reads_the_file_before_adding(tmp_path):
    from auvtui.sessions.logentry import is_log
    from auvtui.tui.dialogs import LogDialog

    good = trial_log(tmp_path)
    text = good.read_text()
    renamed = tmp_path / "renamed.csv"
    renamed.write_text(text.replace(",r,", ",yaw_rate,", 1))
    no_surge = tmp_path / "no-surge.csv"
    no_surge.write_text(text.replace(",u,", ",speed,", 1))
    path = tmp_path / "with-logs.yaml"
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        before = app.session
        await pilot.press("2", "l")
        await pilot.pause()
        dialog = app.screen
        assert isinstance(dialog, LogDialog) and app.focused.id == "log-file"
        for name in ("log-format", "log-role"):
            assert isinstance(dialog.query_one(f"#{name}"), Select)  # picked, not typed
        # the reader's own one-line errors, nothing added
        for file, columns, says in (
            (tmp_path / "missing.csv", "", "not found"),
            (no_surge, "", "required channel 'u' is missing"),
            (renamed, "", "required channel 'r' is missing"),
            (renamed, "r yaw_rate", "columns: entry 1"),  # not channel=column
        ):
            dialog.query_one("#log-file", Input).value = str(file)
            dialog.query_one("#log-columns", Input).value = columns
            await pilot.press("enter")
            await settle(app, pilot)
            assert app.screen is dialog and says in form_error(dialog), (file.name, form_error(dialog))
            assert "\n" not in form_error(dialog)
            assert app.session is before and not app.modified
        # with the column named, the file is read and the entry added to training
        dialog.query_one("#log-columns", Input).value = "r=yaw_rate"
        dialog.query_one("#log-label", Input).value = "renamed run"
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.screen is not dialog, form_error(dialog)
        entry = app.session.training[-1]
        assert is_log(entry) and entry.columns == {"r": "yaw_rate"} and entry.label() == "renamed run"
        table = app.query_one("#maneuvers-table", DataTable)
        assert table.cursor_row == len(app.session.training) - 1
        assert "50.0 s at 20 Hz" in str(app.query_one("#maneuver-detail").render())
        # a second log goes to validation by the list select, with an explicit format
        await pilot.press("l")
        await pilot.pause()
        dialog = app.screen
        dialog.query_one("#log-file", Input).value = str(good)
        dialog.query_one("#log-format", Select).value = "csv"
        dialog.query_one("#log-role", Select).value = "validation"
        dialog.query_one("#log-start_s", Input).value = "5"
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.screen is not dialog, form_error(dialog)
        added = app.session.validation[-1]
        assert is_log(added) and added.format == "csv" and added.start_s == 5.0
        assert "Validation maneuvers" in str(app.query_one("#maneuvers-head").render())
        # e on a log entry opens the log dialog with its values
        table.move_cursor(row=len(app.session.validation) - 1)
        await pilot.press("e")
        await pilot.pause()
        assert isinstance(app.screen, LogDialog)
        assert app.screen.query_one("#log-start_s", Input).value == "5"
        await pilot.press("escape")
        await pilot.pause()
        assert app.save_to(path) is None
    again = load_session(path)
    assert again.training[-1] == app.session.training[-1]
    assert again.validation[-1] == app.session.validation[-1]


async def test_add_log_reads_in_a_thread(tmp_path, monkeypatch):
    import threading

    import auvtui.tui.state.workspace as workspace

    good = trial_log(tmp_path)
    gate, calls = threading.Event(), []
    real = workspace.read_log_entry

    def held(*args, **kwargs):
        calls.append(threading.current_thread() is threading.main_thread())
        gate.wait(10)
        return real(*args, **kwargs)

    monkeypatch.setattr(workspace, "read_log_entry", held)
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "l")
        await pilot.pause()
        dialog = app.screen
        dialog.query_one("#log-file", Input).value = str(good)
        await pilot.press("enter")
        await pilot.pause()
        await pilot.press("enter")  # a second enter while reading: ignored
        await pilot.pause()
        assert "reading" in form_error(dialog) and app.screen is dialog
        gate.set()
        await settle(app, pilot)
        assert calls == [False]  # read once, not on the UI thread
        assert app.screen is not dialog and app.session.training[-1].label() == good.name


async def test_log_validation_plots_measured_identified_and_prior(tmp_path):
    from types import SimpleNamespace

    from auvtui.evaluate.validate import validate_log
    from auvtui.sessions.logentry import LogEntry

    log = trial_log(tmp_path)
    s = short_session(validation=(LogEntry(file=str(log)),))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("4")
        await settle(app, pilot)
        # before a run: the measured log and the prior flown on the log's own inputs
        (check,) = app.ws.reference_sims
        assert check.measured and check.identified is None
        rec, prior = check.reference, check.prior
        assert prior.deflections == pytest.approx(rec.deflections)
        assert prior["u"] == pytest.approx(rec["u"])
        assert 0 < check.fit_prior_pct["psi"] < 99  # the prior is not the logged vehicle
        text = screen_text(app)
        assert "measured vs prior (o)" in text and "meas" in text and "prior" in text
        assert f"psi - {check.fit_prior_pct['psi']:.1f}" in text
        # after a run: measured vs identified (x) vs prior (o), with both fits
        vehicle = app.vehicle
        identified = vehicle.with_coefficients({"N_r": vehicle.coefficients["N_r"] * 1.3})
        v = validate_log(vehicle, identified, rec)
        app.ws.result = SimpleNamespace(validation=[v])
        pane = app.query_one("#plots-pane")
        pane.refresh_view()
        await settle(app, pilot)
        text = screen_text(app)
        assert "measured vs identified (x) vs prior (o)" in text
        assert f"psi {v.fit_pct['psi']:.1f} {v.fit_prior_pct['psi']:.1f}" in text
        plot = "".join(screen_lines(app)[4:21])
        assert plot.count("x") > 5 and plot.count("o") > 5  # markers, not colours
        await pilot.press("d")
        await settle(app, pilot)
        assert "difference from measured" in screen_text(app) and "id - meas" in screen_text(app)


# ---- the user test at 80x24: runs, Monte Carlo, help words --------------------------------------


async def test_a_finished_run_is_in_the_history_file_without_a_save(tmp_path):
    from auvtui.sessions.files import save_session

    path = tmp_path / "my.yaml"
    save_session(short_session(), path)
    app = AuvApp(load_session(path))
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        assert not app.modified
        await pilot.press("q")  # no session edits: quits without asking
        await pilot.pause()
    assert app.return_code == 0
    runs = read_runs(runs_path(path))
    assert [r.number for r in runs] == [1]
    assert runs[0].coefficients == app.ws.runs[0].coefficients
    assert load_session(path).to_dict() == short_session().to_dict() | {"name": load_session(path).name}


async def test_monte_carlo_on_noise_free_data_refused_in_the_form_and_at_the_run(monkeypatch):
    calls = []
    monkeypatch.setattr("auvtui.pipeline.run_session", lambda *a, **k: calls.append(k))
    app = AuvApp(short_session())  # noise-free, refine auto
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        dialog = await open_ident_form(app, pilot)
        dialog.query_one("#setting-monte_carlo", Input).value = "20"
        dialog.query_one("#ok", Button).press()
        await pilot.pause()
        error = form_error(dialog)
        assert app.screen is dialog and error.startswith("Monte Carlo N needs refined training data"), error
        assert "output-error" in error and "noise" in error and "--monte-carlo" not in error
        await pilot.press("escape")
        await pilot.pause()
        # accepted earlier (say with noise that was then switched off): the run refuses to start
        app.ws.monte_carlo = 20
        await pilot.press("r")
        await settle(app, pilot)
        assert not calls and not app.ws.runs and not app.running
        assert any(m.startswith("Monte Carlo N needs refined training data") for m in messages(app))


async def test_a_cancelled_or_failed_rerun_keeps_the_last_results(tmp_path, monkeypatch):
    from auvtui.errors import Cancelled

    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await run_once(app, pilot)
        first = app.result
        table = app.query_one("#parameters-table", DataTable)
        identified = [str(table.get_row_at(k)[2]) for k in range(table.row_count)]
        assert identified[1] != "-"

        def wait_for_cancel(session, cancel=None, **kwargs):
            assert cancel is not None and cancel.wait(20)
            raise Cancelled()

        monkeypatch.setattr("auvtui.pipeline.run_session", wait_for_cancel)
        await pilot.press("r", "c")
        await settle(app, pilot)
        assert not app.running and app.result is first
        assert app.ws.log_lines[0].startswith("run 2: ")  # the number its record would get
        assert [str(table.get_row_at(k)[2]) for k in range(table.row_count)] == identified
        assert "the results of run 1 are kept" in str(app.query_one("#run-summary").render())

        def fail(*args, **kwargs):
            raise SimulationError("simulation diverged at t = 3 s")

        monkeypatch.setattr("auvtui.pipeline.run_session", fail)
        await pilot.press("r")
        await settle(app, pilot)
        assert app.result is first
        assert app.ws.log_lines[0].startswith("run 2: ")  # no run 2 in the history yet
        files, error = app.ws.export(tmp_path / "out")
        assert error is None and files
        # a session edit makes the kept results out of date: they go
        app.set_reference("N_r", -0.02)
        assert app.result is None


async def test_identification_help_names_the_keys_its_binding_has():
    app = AuvApp(short_session())
    app.set_keymap({"identification.settings": "enter,f2"})
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "question_mark")
        await pilot.pause()
        text = app.screen.text
        assert " or f2 opens the settings form" in text and " e opens" not in text, text
        await pilot.press("escape", "f2")
        await pilot.pause()
        assert isinstance(app.screen, SettingsDialog)
        await pilot.press("escape")
        await pilot.pause()
        await pilot.press("r")
        await settle(app, pilot)
        summary = str(app.query_one("#run-summary").render())
        assert "worst error among identifiable" in summary, summary


async def test_tab_in_a_burst_of_keys_moves_to_the_next_field_before_the_next_key():
    """Keys that arrive together (typed fast, sent by tmux) are posted one after the
    other without a pause, as the terminal driver does: a tab among them must move the
    focus before the characters after it are typed."""
    from textual import events

    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "l")
        await settle(app, pilot)
        burst = [("tab", "\t")] * 3 + [("a", "a"), ("b", "b"), ("c", "c"), ("tab", "\t"), ("5", "5")]
        burst += [("shift+tab", None), ("d", "d")]
        for key, char in burst:
            app.post_message(events.Key(key, char))
        await settle(app, pilot)
        dialog = app.screen
        values = {
            name: dialog.query_one(f"#log-{name}", Input).value for name in ("file", "label", "start_s")
        }
        # shift+tab went back to label before the d (a field selects its text on focus: d replaces it)
        assert values == {"file": "", "label": "d", "start_s": "5"}, values
