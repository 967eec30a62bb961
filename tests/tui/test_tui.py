"""Pilot tests of the Textual front end (80x24)."""

from __future__ import annotations

import pytest

pytest.importorskip("textual")

from textual.widgets import Button, DataTable, Input, Select
from tui_helpers import SIZE, settle, short_session, until

from auvtui.model.maneuvers import MANEUVER_TYPES, MultiStep, Schedule, TurningCircle
from auvtui.progress import ProgressEvent
from auvtui.sessions.files import load_session, load_session_vehicle
from auvtui.sessions.session import default_session
from auvtui.tui.app import AuvApp, run_tui
from auvtui.tui.dialogs import (
    ChoiceDialog,
    ConfirmDialog,
    FieldError,
    ManeuverDialog,
    NumberDialog,
    SettingsDialog,
    field_text,
    maneuver_fields,
    parse_field,
)
from auvtui.tui.messages import RunFinished, RunProgress
from auvtui.tui.state.runs import RunRecord, runs_path, write_runs


def messages(app) -> list[str]:
    return [n.message for n in app._notifications]


def error_line(widget) -> str:
    return str(widget.query_one("#dialog-error").render())


async def test_edit_coefficient_marks_modified():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        table = app.query_one("#parameters-table", DataTable)
        assert table.row_count == 31 + 11  # the terms, then the added-mass values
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
        assert "0.05*" in str(table.get_row_at(1)[1])


async def test_bad_value_refused_dialog_stays_open():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        for text in ["abc", "inf", "nan", ""]:
            await pilot.press("e")
            dialog = app.screen
            assert isinstance(dialog, NumberDialog)
            dialog.query_one(Input).value = text
            await pilot.press("enter")
            await pilot.pause()
            assert app.screen is dialog, text
            assert str(dialog.query_one("#dialog-error").render()).strip(), text
            assert dialog.query_one(Input).value == text
            assert not app.modified, text
            await pilot.press("escape")
            await pilot.pause()
            assert not isinstance(app.screen, NumberDialog), text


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
        error = " ".join(str(app.screen.query_one("#dialog-error").render()).split())
        assert "not found" in error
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
        app.screen.query_one("#ok", Button).press()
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
        app.screen.query_one("#keep", Button).press()
        await pilot.pause()
        await pilot.pause()
        assert len(app.session.validation) == 2
        await pilot.press("d")
        app.screen.query_one("#delete", Button).press()
        await pilot.pause()
        await settle(app, pilot)
        assert len(app.session.validation) == 1
        assert app.modified


async def test_session_settings_dialog_validated():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "S")
        await pilot.pause()
        dialog = app.screen
        assert isinstance(dialog, SettingsDialog)
        speed = dialog.query_one("#setting-speed_kn", Input)
        speed.value = "-3"
        dialog.query_one("#ok", Button).press()
        await pilot.pause()
        assert app.screen is dialog and "speed_kn" in error_line(dialog)
        assert app.session.speed_kn == 6.0 and not app.modified
        speed.value = "5"
        dialog.query_one("#ok", Button).press()
        await settle(app, pilot)
        assert not isinstance(app.screen, SettingsDialog)
        assert app.session.speed_kn == 5.0
        assert app.modified
        assert "speed 5 kn" in str(app.query_one("#session-settings").render())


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
        assert app.ws.log_lines[-1].startswith("done in ")
        table = app.query_one("#parameters-table", DataTable)
        assert str(table.get_row_at(1)[2]) != "-"  # Y_r identified
        await pilot.press("4", "s", "m")
        await pilot.pause()
        assert "ref vs identified" in str(app.query_one("#plots-status").render())


async def test_cancel_run():
    s = default_session().replace(identification=default_session().identification.replace(solver="svr"))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("r")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)  # libsvm on 5,001 samples: asked first
        assert "libsvm" in str(app.screen.query_one(".dialog-title").render())
        app.screen.query_one("#run", Button).press()
        await pilot.pause(0.2)
        assert app.running
        await pilot.press("c")
        await settle(app, pilot)
        assert not app.running
        assert app.result is None
        assert app.ws.run_status == "cancelled"


async def test_quit_mid_run_sets_cancel():
    s = default_session().replace(identification=default_session().identification.replace(solver="svr"))
    app = AuvApp(s)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("r")
        await pilot.pause()
        app.screen.query_one("#run", Button).press()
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
        # save as onto an existing file asks first, naming the run history it replaces
        other = tmp_path / "other.yaml"
        other.write_bytes(path.read_bytes())
        write_runs(runs_path(other), [RunRecord(k, "t", {}, {}, {}) for k in (1, 2)])
        await pilot.press("W")
        await pilot.pause()
        app.screen.query_one(Input).value = str(other)
        await pilot.press("enter")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)
        question = str(app.screen.query_one(".dialog-title").render())
        assert f"{other} exists. Overwrite it?" in question
        assert "other.runs.yaml is replaced too: its 2 runs are lost" in question
        app.screen.query_one("#cancel", Button).press()
        await pilot.pause()
        await pilot.pause()
        await pilot.press("escape")
        await pilot.pause()
        # open it again
        app.change_session(app.session.replace(dt=0.01))
        await pilot.press("o")
        await pilot.pause()
        assert isinstance(app.screen, ConfirmDialog)  # unsaved changes
        app.screen.query_one("#discard", Button).press()
        await pilot.pause()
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
        assert load_session_vehicle(reopened).coefficients["N_r"] == -0.02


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
        app.screen.query_one("#cancel", Button).press()
        await pilot.pause()
        await pilot.pause()
        assert app.is_running and app.modified
        await pilot.press("q")
        await pilot.pause()
        app.screen.query_one("#discard", Button).press()
        await pilot.pause()
        await pilot.pause()
    assert app.return_code == 0


async def test_theme_cycle_and_no_color(monkeypatch):
    monkeypatch.setenv("NO_COLOR", "1")
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        assert app.theme == "no-color"
        await pilot.press("T")
        assert app.theme == "textual-dark"
        await pilot.press("T")
        assert app.theme == "ansi-dark"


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
    assert err.startswith("auvtui: error: ")  # as the batch commands say it


# ---- user-test fixes ------------------------------------------------------------------


async def test_vehicle_change_clears_reference_edits():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.set_reference("Y_r", 0.005)
        await pilot.pause()
        # the same vehicle again keeps the edit
        await pilot.press("V")
        app.screen.query_one(Input).value = "npsauv2"
        app.screen.query_one(Input).focus()
        await pilot.press("enter")
        await pilot.pause()
        assert app.overrides == {"Y_r": 0.005}
        await pilot.press("V")
        app.screen.query_one(Input).value = "remus100"
        app.screen.query_one(Input).focus()
        await pilot.press("enter")
        await settle(app, pilot)
        assert app.session.vehicle == "remus100"
        assert app.overrides == {} and app.session.coefficient_overrides == {}
        assert any("1 edited reference value cleared" in m for m in messages(app))
        table = app.query_one("#parameters-table", DataTable)
        assert not any("*" in str(table.get_row_at(k)[1]) for k in range(table.row_count))
        assert "edited" not in str(app.query_one("#parameters-head").render())


async def test_unchanged_reference_value_is_no_edit():
    app = AuvApp(short_session().replace(vehicle="remus100"))
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        full = app.vehicle.coefficients["Y_rr"]
        await pilot.press("e")  # Y_rr, first row
        inp = app.screen.query_one(Input)
        assert inp.value == repr(full) and float(inp.value) == full
        await pilot.press("enter")
        await pilot.pause()
        assert not isinstance(app.screen, NumberDialog)
        assert app.overrides == {} and not app.modified
        assert "*" not in str(app.query_one("#parameters-table", DataTable).get_row_at(0)[1])
        # an edit, then the file's value again: no edit left
        app.set_reference("Y_rr", 0.001)
        app.set_reference("Y_rr", full)
        assert app.overrides == {}


async def test_type_change_keeps_shared_fields():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "a")
        await pilot.pause()
        dialog = app.screen
        assert isinstance(dialog, ManeuverDialog)
        # the first tab goes from the type select to the first field: no hidden stop
        await pilot.press("tab")
        assert app.focused is dialog.query_one("#field-duration_s", Input)
        chain = dialog.focus_chain
        assert all(isinstance(w, (Select, Input, Button)) and w.display for w in chain), chain
        dialog.query_one("#field-duration_s", Input).value = "33"
        dialog.query_one("#field-start_s", Input).value = "4"
        dialog.query_one("#field-name", Input).value = "mine"
        dialog.query_one("#field-amplitude_deg", Input).value = "12"
        dialog.query_one("#maneuver-type", Select).value = "turning_circle"
        await until(
            pilot,
            lambda: (
                dialog.query("#field-side") and dialog.query_one("#field-side", Select).value != Select.NULL
            ),
            "the turning circle's side select",
        )
        values = {
            n: dialog.query_one(f"#field-{n}", Input).value
            for n in ("duration_s", "start_s", "name", "rudder_deg")
        }
        values["side"] = dialog.query_one("#field-side", Select).value
        assert values == {
            "duration_s": "33",
            "start_s": "4",
            "name": "mine",
            "rudder_deg": "25",
            "side": "starboard",
        }
        # a choice the new type does not allow is not carried: vertical zigzags dive/rise
        dialog.query_one("#maneuver-type", Select).value = "vertical_zigzag"
        await until(
            pilot,
            lambda: (
                dialog.query("#field-first") and dialog.query_one("#field-first", Select).value != Select.NULL
            ),
            "the vertical zigzag's first select",
        )
        assert dialog.query_one("#field-first", Select).value == "dive"
        assert dialog.query_one("#field-duration_s", Input).value == "33"
        # a list field is not a number field of the same name
        dialog.query_one("#maneuver-type", Select).value = "turning_circle"
        await pilot.pause()
        dialog.query_one("#maneuver-type", Select).value = "schedule"
        await pilot.pause()
        assert dialog.query_one("#field-rudder_deg", Input).value == ""
        assert dialog.query_one("#field-name", Input).value == "mine"
        # back to zigzag: its own typed amplitude comes back
        dialog.query_one("#maneuver-type", Select).value = "zigzag"
        await pilot.pause()
        assert dialog.query_one("#field-amplitude_deg", Input).value == "12"


async def test_maneuver_dialog_numbers_and_lists():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "a")
        await pilot.pause()
        dialog = app.screen
        dialog.query_one("#maneuver-type", Select).value = "schedule"
        await pilot.pause()
        times = dialog.query_one("#field-times_s", Input)
        assert "comma-separated" in times.placeholder
        duration = dialog.query_one("#field-duration_s", Input)
        duration.value = ""
        app.screen.query_one("#ok", Button).press()
        await pilot.pause()
        assert app.screen is dialog
        assert "duration_s: a value is required" in error_line(dialog)
        assert "NoneType" not in error_line(dialog)
        duration.value = "1e2"
        times.value = "0 1e1, 2e1"
        dialog.query_one("#field-rudder_deg", Input).value = "[5, -5, .5e1]"
        dialog.query_one("#field-stern_plane_deg", Input).value = " "
        await pilot.pause()  # the error line moved the buttons
        app.screen.query_one("#ok", Button).press()
        await settle(app, pilot)
        assert not isinstance(app.screen, ManeuverDialog), error_line(dialog)
        assert app.session.training[-1] == Schedule(
            times_s=(0.0, 10.0, 20.0), rudder_deg=(5.0, -5.0, 5.0), duration_s=100.0
        )


def test_parse_field_rules():
    specs = {s.name: s for s in maneuver_fields(MultiStep)}
    assert parse_field(specs["seed"], "1e1") == 10 and isinstance(parse_field(specs["seed"], "1e1"), int)
    assert parse_field(specs["amplitude_deg"], ".5e2") == 50.0
    assert parse_field(specs["surfaces"], "rudder stern_plane") == ("rudder", "stern_plane")
    assert parse_field(specs["surfaces"], "") == ()
    assert parse_field(specs["name"], "  ") is None
    for name, text in (
        ("amplitude_deg", ""),
        ("amplitude_deg", "lots"),
        ("seed", "2.5"),
        ("hold_min_s", "inf"),
    ):
        with pytest.raises(FieldError, match=name):
            parse_field(specs[name], text)
    zz = {s.name: s for s in maneuver_fields(MANEUVER_TYPES["zigzag"])}
    assert parse_field(zz["switch_deg"], "") is None  # optional: same as the amplitude
    with pytest.raises(FieldError, match="a value is required"):
        parse_field(zz["first"], "")
    assert field_text(0.0003921961132264113) == "0.0003921961132264113"
    assert field_text((0.0, 10.0)) == "0, 10"


def test_input_design_maneuver_fields():
    steps = {s.name: s for s in maneuver_fields(MANEUVER_TYPES["3211"])}
    assert steps["first"].choices == ("positive", "negative")
    assert steps["surface"].choices == ("rudder", "stern_plane", "bow_plane")
    ms = {s.name: s for s in maneuver_fields(MANEUVER_TYPES["multisine"])}
    assert parse_field(ms["band_hz"], "0.02, 0.3") == (0.02, 0.3)
    assert parse_field(ms["amplitude_deg"], "8") == (8.0,)
    assert parse_field(ms["surfaces"], "rudder, stern_plane") == ("rudder", "stern_plane")


async def test_delete_only_training_maneuver_refused_up_front():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2", "d")
        await pilot.pause()
        assert not isinstance(app.screen, ConfirmDialog)
        assert any("a session needs at least one training maneuver" in m for m in messages(app))
        assert len(app.session.training) == 1


async def test_cosmetics_header_title_columns_buttons(tmp_path):
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        assert "(new session)" in app.title and "*" not in app.title
        assert str(app.query_one("#parameters-head").render()).startswith("vehicle npsauv2 -")
        table = app.query_one("#parameters-table", DataTable)
        assert [str(c.label) for c in table.columns.values()][-1] == "rank"
        assert table.virtual_size.width <= table.scrollable_content_region.width
        await pilot.press("4")
        await pilot.pause()
        status = str(app.query_one("#plots-status").render()).rstrip()
        assert len(status) <= SIZE[0] - 2, status
        app.change_session(app.session.replace(dt=0.01))
        assert app.title.endswith("*")
        await pilot.press("o")
        await pilot.pause()
        # the confirming action first, the way out last; focus on the safe one
        buttons = [b.id for b in app.screen.query(Button)]
        assert buttons == ["save", "discard", "cancel"]
        assert app.focused.id == "cancel"
        # save first (a new session: save as), then the open dialog follows
        app.screen.query_one("#save", Button).press()
        await pilot.pause()
        assert isinstance(app.screen, ChoiceDialog) and "Save session as" in app.screen.title_text
        app.screen.query_one(Input).value = str(tmp_path / "before-open.yaml")
        await pilot.press("enter")
        await pilot.pause()
        assert (tmp_path / "before-open.yaml").is_file() and not app.modified
        assert isinstance(app.screen, ChoiceDialog) and "Open a session" in app.screen.title_text


async def test_cancel_keeps_finished_dofs_done():
    app = AuvApp(short_session())
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        # a run's messages, without the run
        run_id = app.ws.start_run()
        for dof in ("Y", "Z"):
            event = ProgressEvent("identify", 0.2, f"identifying {dof} (7 terms)", equation=dof)
            app.post_message(RunProgress(event, run_id))
        app.post_message(RunFinished(None, "cancelled", run_id))
        await pilot.press("3")
        await pilot.pause()
        ws = app.ws
        assert ws.dof_state["Y"] == "done" and ws.dof_state["Z"] == "cancelled"
        assert ws.dof_state["N"] == "not run"
        line = str(app.query_one("#dof-status").render())
        assert "Y done" in line and "Z cancelled" in line
