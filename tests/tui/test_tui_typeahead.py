"""Type-ahead: keys typed while a dialog opens go to that dialog, in order, on a loaded
machine too (a dialog that takes half a second to compose stands for one)."""

from __future__ import annotations

import time

import pytest

pytest.importorskip("textual")

from test_tui_fuzz import send_burst
from textual.widgets import Input
from tui_helpers import SIZE, settle, short_session

from auvtui.tui.app import AuvApp
from auvtui.tui.dialogs import NumberDialog, SettingsDialog
from auvtui.tui.panes import ParametersPane

LOAD_S = 0.5  # how long a dialog takes to compose on a loaded 2-core machine


def slow(cls, monkeypatch) -> None:
    """``cls`` composes as slowly as on a loaded machine (the event loop is blocked)."""
    compose = cls.compose

    def slow_compose(self):
        time.sleep(LOAD_S)
        yield from compose(self)

    monkeypatch.setattr(cls, "compose", slow_compose)


async def test_the_opener_pressed_twice_never_lands_in_a_number_field(tmp_path, monkeypatch):
    """``S S`` on the Maneuvers pane: the form opens once; the second S is refused by the
    speed field (it takes only a number's characters), which keeps its value."""
    monkeypatch.chdir(tmp_path)
    slow(SettingsDialog, monkeypatch)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2")
        await settle(app, pilot)
        send_burst(app, ["S", "S"])
        await settle(app, pilot)
        assert isinstance(app.screen, SettingsDialog)
        assert len(app.screen_stack) == 2
        speed = app.screen.query_one("#setting-speed_kn", Input)
        assert speed.value == "6"
        send_burst(app, ["enter"])  # accepted as it is: nothing changes
        await settle(app, pilot)
        assert len(app.screen_stack) == 1
        assert not app.modified


async def test_keys_typed_into_a_slow_dialog_go_to_its_fields_in_order(tmp_path, monkeypatch):
    """``S tab 0 . 0 5 enter`` in one burst while the form takes half a second to open:
    the tab moves to dt, the digits replace it, enter applies the form."""
    monkeypatch.chdir(tmp_path)
    slow(SettingsDialog, monkeypatch)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        await pilot.press("2")
        await settle(app, pilot)
        send_burst(app, ["S", "tab", "0", ".", "0", "5", "enter"])
        await settle(app, pilot)
        assert len(app.screen_stack) == 1
        assert app.session.dt == 0.05
        assert app.session.speed_kn == 6


async def test_e_5_enter_on_a_slow_dialog(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    slow(NumberDialog, monkeypatch)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        name = app.pane(ParametersPane).highlighted_name()
        send_burst(app, ["e", "5", "enter", "down", "e", "x", "7", "enter"])
        await settle(app, pilot)
        assert len(app.screen_stack) == 1
        assert app.vehicle.coefficients[name] == 5.0
        second = app.pane(ParametersPane).highlighted_name()
        assert second != name
        assert app.vehicle.coefficients[second] == 7.0  # the x was refused, the 7 kept


async def test_a_choice_picked_then_tab_and_digits_typed_fast_stay_in_the_next_field(tmp_path, monkeypatch):
    """In the identification form, ``enter down enter tab 1 0`` in one burst on the refine
    select: refine is none, C holds 10 and keeps the focus (the select, told late that a
    choice was picked, took the focus back, and the next enter reopened it)."""
    from textual.widgets import Select

    monkeypatch.chdir(tmp_path)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        app.edit_identification_settings()
        await settle(app, pilot)
        dialog = app.screen
        assert isinstance(dialog, SettingsDialog)
        refine = dialog.query_one("#setting-refine", Select)
        refine.focus()
        await settle(app, pilot)
        before = refine.value
        send_burst(app, ["enter", "down", "enter", "tab", "1", "0"])
        await settle(app, pilot)
        c_field = dialog.query_one("#setting-C", Input)
        assert refine.value != before
        assert not refine.expanded
        assert c_field.value == "10"
        assert app.focused is c_field, app.focused


@pytest.mark.parametrize("slow_dialog", [False, True])
async def test_a_key_right_after_the_accepting_enter_goes_to_the_screen_below(
    tmp_path, monkeypatch, slow_dialog
):
    """``e 5 enter r`` in one burst: the value is set and r runs the identification (the r
    went to the closing dialog's number field, which refused it, when the next key was
    sent as soon as the enter had bubbled up, before its Submitted closed the dialog)."""
    monkeypatch.chdir(tmp_path)
    if slow_dialog:
        slow(NumberDialog, monkeypatch)
    runs: list[int] = []
    monkeypatch.setattr(AuvApp, "start_run", lambda self: runs.append(1))
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        name = app.pane(ParametersPane).highlighted_name()
        send_burst(app, ["e", "5", "enter", "r"])
        await settle(app, pilot)
        for _ in range(50):  # a loaded machine: up to 5 s for the keys' trips
            if runs:
                break
            await pilot.pause(0.1)
        assert len(app.screen_stack) == 1
        assert app.vehicle.coefficients[name] == 5.0
        assert runs == [1]
