"""Snapshot tests of every pane at 80x24 and of the wide 2x2 layout (160x48).

Deterministic: the cursor does not blink, the data come from a short seeded ols
run (or the reference simulation), and nothing shows a time. Regenerate with
``pytest tests/test_tui_snapshots.py --snapshot-update``."""

from __future__ import annotations

import pytest

pytest.importorskip("pytest_textual_snapshot")

from textual.widgets import Input
from tui_helpers import settle as app_settled

from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.session import default_session
from auvtui.tui.app import AuvApp


@pytest.fixture(autouse=True)
def no_blink(monkeypatch, tmp_path):
    # the blink cycle is a timer: with blinking off the cursor is always drawn
    monkeypatch.setattr(Input.cursor_blink, "_default", False)
    monkeypatch.delenv("NO_COLOR", raising=False)
    monkeypatch.setenv("AUVTUI_STATE_DIR", str(tmp_path / "state"))
    # elapsed times on screen: a clock that stands still
    monkeypatch.setattr("auvtui.tui.state.workspace.clock", lambda: 100.0)


def short_app() -> AuvApp:
    s = default_session()
    s = s.replace(
        training=(Zigzag(amplitude_deg=20, duration_s=40),),
        validation=(Zigzag(amplitude_deg=10, duration_s=40),),
        identification=s.identification.replace(solver="ols"),
    )
    return AuvApp(s)


async def settle(pilot):
    await app_settled(pilot.app, pilot)
    await tables_settled(pilot)


async def tables_settled(pilot):
    """DataTable sizes its columns when the app is idle; on a loaded machine a
    snapshot could otherwise catch the columns of the previous contents."""
    from textual.widgets import DataTable

    for _ in range(200):
        pending = [
            t for t in pilot.app.screen.query(DataTable) if getattr(t, "_require_update_dimensions", False)
        ]
        if not pending:
            break
        await pilot.pause(0.02)
    await pilot.pause()


def after_run(*keys, runs=1):
    async def run_before(pilot):
        await settle(pilot)
        for k in range(runs):
            if k:  # a second run with other derivatives, to compare
                pilot.app.ws.set_identification("derivatives", "savgol")
                pilot.app.session_changed()
            await pilot.press("r")
            await settle(pilot)
        for record in pilot.app.ws.runs:  # nothing on screen shows a clock time
            record.timestamp = f"2026-01-01T12:00:0{record.number}Z"
            record.seconds = 1.0
        pilot.app.clear_notifications()
        for key in keys:
            await pilot.press(key)
        await settle(pilot)

    return run_before


def before_run(*keys):
    async def run_before(pilot):
        await settle(pilot)
        for key in keys:
            await pilot.press(key)
        await settle(pilot)

    return run_before


def test_parameters_pane(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("1"))


def test_maneuvers_pane(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run("2"))


def test_identification_pane(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("3"))


def test_plots_pane(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("4"))


def test_plots_pane_reference_only(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run("4"))


def test_edit_dialog(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run("e"))


def test_wide_layout(snap_compare):
    assert snap_compare(short_app(), terminal_size=(160, 48), run_before=after_run())


def test_maneuver_dialog(snap_compare):
    # a schedule: list fields show their placeholders; the first tab reaches a field
    async def run_before(pilot):
        await settle(pilot)
        await pilot.press("2", "a")
        await settle(pilot)
        pilot.app.screen.query_one("#maneuver-type").value = "schedule"
        await settle(pilot)
        await pilot.press("tab")
        await settle(pilot)

    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=run_before)


def test_help_screen(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run("2", "question_mark"))


def test_compare_screen(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("h", "enter", runs=2))


def test_history_screen(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("h", runs=2))


def test_plots_residual(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("4", "s", "d"))


def test_plots_coefficient_chart(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("4", "b"))


def test_plots_turning_circle_ittc(snap_compare):
    from auvtui.model.maneuvers import TurningCircle

    app = short_app()
    app.ws.session = app.ws.session.replace(validation=(TurningCircle(duration_s=60),))
    assert snap_compare(app, terminal_size=(80, 24), run_before=after_run("4"))


def test_no_color_parameters(snap_compare, monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("1"))


def test_no_color_plots(snap_compare, monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=after_run("4"))


def test_settings_dialog(snap_compare):
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run("3", "enter"))


def test_session_settings_dialog(snap_compare):
    # the measurement model in the session form
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run("2", "S"))


def test_add_log_dialog_refuses_a_bad_file(snap_compare):
    async def run_before(pilot):
        await settle(pilot)
        await pilot.press("2", "l")
        await settle(pilot)
        pilot.app.screen.query_one("#log-file", Input).value = "/nonexistent/trial-3.csv"
        await pilot.press("enter")
        await settle(pilot)

    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=run_before)


def log_app() -> AuvApp:
    from auvtui.sessions.files import example_path
    from auvtui.sessions.logentry import LogEntry

    log = example_path("trial-logs").parent / "trial-logs" / "zigzag-15-15.csv"
    app = short_app()
    app.ws.session = app.ws.session.replace(validation=(LogEntry(file=str(log), name="zigzag 15/15"),))
    return app


def measured_run(*keys):
    """The Plots pane on a measured log: measured, identified (a model with N_r 30 %
    larger, replayed on the log's inputs, no identification run) and prior."""

    async def run_before(pilot):
        from types import SimpleNamespace

        from auvtui.evaluate.validate import validate_log

        await pilot.press("4")
        await settle(pilot)
        app = pilot.app
        rec = app.ws.reference_sims[0].reference
        vehicle = app.vehicle
        identified = vehicle.with_coefficients({"N_r": vehicle.coefficients["N_r"] * 1.3})
        app.ws.result = SimpleNamespace(validation=[validate_log(vehicle, identified, rec)])
        app.query_one("#plots-pane").refresh_view()
        await settle(pilot)
        for key in keys:
            await pilot.press(key)
        await settle(pilot)

    return run_before


def test_plots_measured_log_before_run(snap_compare):
    assert snap_compare(log_app(), terminal_size=(80, 24), run_before=before_run("4"))


def test_plots_measured_identified_prior(snap_compare):
    assert snap_compare(log_app(), terminal_size=(80, 24), run_before=measured_run())


def test_no_color_plots_measured(snap_compare, monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    assert snap_compare(log_app(), terminal_size=(80, 24), run_before=measured_run("s"))


def test_no_color_select_dropdown(snap_compare, monkeypatch):
    # the solver's dropdown open, the highlight moved one down: that row reverse, bold, underlined
    monkeypatch.setenv("NO_COLOR", "1")
    keys = ("3", "enter", "enter", "down")
    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=before_run(*keys))


def test_no_color_selection_list(snap_compare, monkeypatch):
    # the DOFs list: Y unticked (an empty box), the cursor on Z
    monkeypatch.setenv("NO_COLOR", "1")

    async def run_before(pilot):
        await settle(pilot)
        await pilot.press("3", "enter")
        await settle(pilot)
        pilot.app.screen.query_one("#setting-dofs").focus()
        await pilot.press("space", "down")
        await settle(pilot)

    assert snap_compare(short_app(), terminal_size=(80, 24), run_before=run_before)
