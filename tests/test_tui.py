"""Pilot tests of the Textual front end (80x24)."""

from __future__ import annotations

import pytest

pytest.importorskip("textual")

from textual.widgets import DataTable, Input, Select  # noqa: E402

from auvtui.maneuvers import TurningCircle, Zigzag  # noqa: E402
from auvtui.session import default_session, load_session  # noqa: E402
from auvtui.tui.app import AuvApp, run_tui  # noqa: E402
from auvtui.tui.dialogs import ChoiceDialog, ConfirmDialog, ManeuverDialog, NumberDialog  # noqa: E402

SIZE = (80, 24)


def short_session(solver: str = "ols"):
    s = default_session()
    return s.replace(training=(Zigzag(amplitude_deg=20, duration_s=40),),
                     validation=(Zigzag(amplitude_deg=10, duration_s=40),),
                     identification=s.identification.replace(solver=solver))


async def settle(app, pilot):
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()


async def test_edit_coefficient_marks_modified():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        table = app.query_one("#parameters-table", DataTable)
        assert table.row_count == 31
        await pilot.press("down")  # Y_r
        await pilot.press("e")
        assert isinstance(app.screen, NumberDialog)
        inp = app.screen.query_one(Input)
        inp.value = "0.05"
        await pilot.press("enter")
        await pilot.pause()
        assert not isinstance(app.screen, NumberDialog)
        assert app.vehicle.coefficients["Y_r"] == pytest.approx(0.05)
        assert app.modified and app.title.endswith("*")
        assert "0.05*" in str(table.get_row_at(1)[2])


@pytest.mark.parametrize("text", ["abc", "inf", "nan", ""])
async def test_bad_value_refused_dialog_stays_open(text):
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("e")
        dialog = app.screen
        assert isinstance(dialog, NumberDialog)
        dialog.query_one(Input).value = text
        await pilot.press("enter")
        await pilot.pause()
        assert app.screen is dialog
        assert str(dialog.query_one("#dialog-error").render()).strip()
        assert dialog.query_one(Input).value == text
        assert not app.modified
        await pilot.press("escape")
        await pilot.pause()
        assert not isinstance(app.screen, NumberDialog)


async def test_choose_vehicle():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("V")
        assert isinstance(app.screen, ChoiceDialog)
        app.screen.query_one(Input).value = "/no/such/vehicle.yaml"
        await pilot.press("tab")
        app.screen.query_one(Input).focus()
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog)  # stays open with the error
        assert "vehicle" in str(app.screen.query_one("#dialog-error").render()).lower() or \
            str(app.screen.query_one("#dialog-error").render()).strip()
        app.screen.query_one(Input).value = "remus100"
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.session.vehicle == "remus100"
        assert app.modified


async def test_add_maneuver_and_bad_field_keeps_typed_text():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2")
        await pilot.pause()
        await pilot.press("a")
        await pilot.pause()
        dialog = app.screen
        assert isinstance(dialog, ManeuverDialog)
        dialog.query_one("#maneuver-type", Select).value = "turning_circle"
        await pilot.pause()
        amp = dialog.query_one("#field-rudder_deg", Input)
        amp.value = "lots"
        dialog.query_one("#field-duration_s", Input).value = "30"
        await pilot.click("#ok")
        await pilot.pause()
        assert app.screen is dialog
        assert "rudder_deg" in str(dialog.query_one("#dialog-error").render())
        assert dialog.query_one("#field-rudder_deg", Input).value == "lots"
        assert dialog.query_one("#field-duration_s", Input).value == "30"
        amp.value = "15"
        amp.focus()
        await pilot.press("enter")
        await settle(app, pilot)
        assert not isinstance(app.screen, ManeuverDialog)
        assert app.session.training[-1] == TurningCircle(rudder_deg=15, duration_s=30)
        assert app.modified
        table = app.query_one("#maneuvers-table", DataTable)
        assert table.row_count == 2


async def test_delete_maneuver_confirm_and_toggle():
    s = short_session()
    s = s.replace(validation=s.validation + (TurningCircle(duration_s=30),))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "t")
        await pilot.pause()
        table = app.query_one("#maneuvers-table", DataTable)
        assert table.row_count == 2
        await pilot.press("d")
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.click("#keep")
        await pilot.pause()
        assert len(app.session.validation) == 2
        await pilot.press("d")
        await pilot.click("#delete")
        await settle(app, pilot)
        assert len(app.session.validation) == 1
        assert app.modified


async def test_speed_input_validated():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2")
        await pilot.pause()
        speed = app.query_one("#speed-input", Input)
        speed.focus()
        speed.value = "-3"
        await pilot.press("enter")
        await pilot.pause()
        assert app.session.speed_kn == 6.0
        assert not app.modified
        speed.value = "5"
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.session.speed_kn == 5.0
        assert app.modified


async def test_run_identification_to_the_end():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("3", "r")
        await settle(app, pilot)
        assert app.result is not None
        assert not app.running
        summary = str(app.query_one("#run-summary").render())
        assert "identifiable" in summary and "fit psi" in summary
        assert "cond" in str(app.query_one("#dof-status").render())
        assert app.log_lines[-1] == "done"
        table = app.query_one("#parameters-table", DataTable)
        assert str(table.get_row_at(1)[3]) != "-"  # Y_r identified
        await pilot.press("4", "s", "m")
        await pilot.pause()
        assert "reference vs identified" in str(app.query_one("#plots-status").render())


async def test_cancel_run():
    s = default_session().replace(identification=default_session().identification.replace(
        solver="svr"))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("r")
        await pilot.pause(0.2)
        assert app.running
        await pilot.press("c")
        await settle(app, pilot)
        assert not app.running
        assert app.result is None
        assert app.run_status == "cancelled"


async def test_quit_mid_run_sets_cancel():
    s = default_session().replace(identification=default_session().identification.replace(
        solver="svr"))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("r")
        await pilot.pause(0.2)
        event = app.cancel_event
        await pilot.press("q")
        await pilot.pause()
    assert event is not None and event.is_set()


async def test_save_and_reopen(tmp_path):
    path = tmp_path / "mine.yaml"
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("N_r", -0.02)
        await pilot.pause()
        assert app.modified
        await pilot.press("w")  # no file yet: save as
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog)
        app.screen.query_one(Input).value = str(path)
        await pilot.press("enter")
        await pilot.pause()
        assert path.exists()
        assert not app.modified and "mine.yaml" in app.title and "*" not in app.title
        # save as onto an existing file asks first
        await pilot.press("W")
        await pilot.pause()
        app.screen.query_one(Input).value = str(path)
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.click("#cancel")
        await pilot.pause()
        await pilot.press("escape")
        await pilot.pause()
        # open it again
        app.change_session(app.session.replace(dt=0.01))
        await pilot.press("o")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)  # unsaved changes
        await pilot.click("#discard")
        await pilot.pause()
        app.screen.query_one(Input).value = str(path)
        app.screen.query_one(Input).focus()
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.session.dt == 0.02 and not app.modified
    reopened = load_session(path)
    assert reopened == app.session
    if hasattr(reopened, "coefficient_overrides"):
        assert reopened.coefficient_overrides == {"N_r": -0.02}
        assert reopened.load_vehicle().coefficients["N_r"] == -0.02


async def test_open_bad_file_keeps_dialog(tmp_path):
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("o")
        await pilot.pause()
        app.screen.query_one(Input).value = str(tmp_path / "missing.yaml")
        app.screen.query_one(Input).focus()
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog)
        assert "not found" in str(app.screen.query_one("#dialog-error").render())


async def test_failed_save_keeps_modified_mark(tmp_path):
    target = tmp_path / "no-such-dir" / "s.yaml"
    app = AuvApp(short_session(), path=target)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.change_session(app.session.replace(dt=0.01))
        await pilot.pause()
        await pilot.press("w")
        await pilot.pause()
        assert app.modified and app.title.endswith("*")
        assert app.session.dt == 0.01
        assert not target.exists()
        assert any("cannot write" in n.message for n in app._notifications)


async def test_bundled_example_is_saved_as():
    app = AuvApp(load_session("paper-experiment"))
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("w")
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog)


async def test_unsaved_changes_prompt_on_quit():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.change_session(app.session.replace(dt=0.01))
        await pilot.press("q")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)
        await pilot.click("#cancel")
        await pilot.pause()
        assert app.is_running and app.modified
        await pilot.press("q")
        await pilot.pause()
        await pilot.click("#discard")
        await pilot.pause()
    assert app.return_code == 0


async def test_theme_cycle_and_no_color(monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        assert app.theme == "ansi-dark"
        await pilot.press("T")
        assert app.theme == "ansi-light"
        await pilot.press("T")
        assert app.theme == "textual-dark"


async def test_bindings_have_ids_and_palette_lists_actions():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        from auvtui.tui.panes import PANES
        for cls in (AuvApp, *PANES):
            for b in cls.BINDINGS:
                assert b.id, b
                for forbidden in ("ctrl+b", "ctrl+a", "ctrl+s", "ctrl+j"):
                    assert forbidden not in b.key
        names = [name for name, _, _ in app.palette_commands()]
        assert "Run identification" in names and "Save session as" in names
        app.set_keymap({"app.theme": "f6"})
        await pilot.press("f6")
        assert app.theme != "textual-dark"


async def test_wide_layout_shows_all_panes():
    app = AuvApp(short_session())
    async with app.run_test(size=(160, 48)) as pilot:
        await settle(app, pilot)
        assert app.wide
        assert all(p.display for p in app.query("TabPane"))
        await pilot.resize_terminal(80, 24)
        await pilot.pause()
        assert not app.wide
        assert sum(bool(p.display) for p in app.query("TabPane")) == 1


def test_run_tui_bad_session(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 7\n")
    assert run_tui(str(bad)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "version" in err
