"""Key fuzzing of the TUI: random key sequences at zero delay on every pane and overlay.

Keys go to the driver the way a terminal delivers them (tmux send-keys, a paste, a fast
typist over SSH): a burst of events with no wait for the app between them, then a short
random pause. Every key any screen binds is in the alphabet, with escape, tab, enter,
arrows, digits and letters, so overlays and dialogs open and close within a frame of
each other. After each burst the app must not have raised; at the end it must still
answer a key. ``q`` may end the app (nothing unsaved): a new one takes the remaining keys.

``AUVTUI_FUZZ_KEYS`` sets the number of keys (CI: 5,000 with the fixed seed below),
``AUVTUI_FUZZ_SEED`` the seed; a longer local run, e.g.
``AUVTUI_FUZZ_KEYS=50000 python -m pytest tests/test_tui_fuzz.py -n 0``."""

from __future__ import annotations

import asyncio
import os
import random
import string

import pytest

pytest.importorskip("textual")

from textual import events
from textual.widgets import TabbedContent
from tui_helpers import SIZE, settle, short_session

from auvtui.tui import dialogs, screens
from auvtui.tui.app import AuvApp
from auvtui.tui.panes import PANES

FUZZ_KEYS = int(os.environ.get("AUVTUI_FUZZ_KEYS", "5000"))
FUZZ_SEED = int(os.environ.get("AUVTUI_FUZZ_SEED", "20261219"))
BURST_MAX = 12
PAUSE_MAX_S = 0.03

NAMED = {"question_mark": "?", "space": " ", "enter": "\r", "tab": "\t", "escape": "\x1b"}


def bound_keys() -> set[str]:
    """Every key that the app, a pane, an overlay or a dialog binds."""
    classes: list[type] = [AuvApp, *PANES]
    classes += [c for c in vars(screens).values() if isinstance(c, type) and hasattr(c, "BINDINGS")]
    classes += [c for c in vars(dialogs).values() if isinstance(c, type) and hasattr(c, "BINDINGS")]
    keys: set[str] = set()
    for cls in classes:
        for binding in getattr(cls, "BINDINGS", []):
            key = binding.key if hasattr(binding, "key") else binding[0]
            keys.update(k.strip() for k in key.split(","))
    return keys


def alphabet() -> list[str]:
    keys = bound_keys()
    keys |= {"escape", "tab", "shift+tab", "enter", "space", "backspace"}
    keys |= {"up", "down", "left", "right", "pageup", "pagedown", "home", "end"}
    keys |= set(string.digits) | set(string.ascii_lowercase) | set("SVTW.-")
    return sorted(keys)


def key_event(key: str) -> events.Key:
    if key in NAMED:
        char: str | None = NAMED[key]
    elif len(key) == 1:
        char = key
    else:
        char = None
    return events.Key(key, char)


def send_burst(app: AuvApp, keys: list[str]) -> None:
    """The keys straight to the driver's queue, as a terminal sends them: no wait."""
    for key in keys:
        event = key_event(key)
        event.set_sender(app)
        app._driver.send_message(event)  # type: ignore[union-attr]


async def still_answers(app: AuvApp, pilot) -> None:
    """The app closes its overlays on escape and switches panes on a digit, unless a quit
    the fuzz typed (``q``, or a save that quits when it is written) takes effect first."""
    for _ in range(10):
        if len(app.screen_stack) == 1 or app.shutting_down:
            break
        await pilot.press("escape")
    if app.shutting_down:
        return
    assert len(app.screen_stack) == 1, [type(s).__name__ for s in app.screen_stack]
    await pilot.press("2")
    tabs = app.query_one(TabbedContent)
    for _ in range(100):  # a loaded machine: up to 5 s for the key's trip
        if tabs.active == "maneuvers" or app.shutting_down:
            break
        await asyncio.sleep(0.05)
    typeahead = getattr(app, "typeahead", None)
    assert tabs.active == "maneuvers" or app.shutting_down, (
        f"focused {app.focused!r}, keys held {len(typeahead) if typeahead is not None else 0}, "
        f"workers {list(app.workers)}, screen {app.screen!r}"
    )


async def fuzz(keys: list[str], rng: random.Random) -> int:
    """Run ``keys`` in bursts through as many apps as ``q`` needs; the number of apps."""
    apps = 0
    while keys:
        apps += 1
        app = AuvApp(short_session(), offer_recovery=False)
        async with app.run_test(size=SIZE) as pilot:
            await settle(app, pilot)
            while keys and app.is_running and app.return_code is None:
                n = rng.randint(1, BURST_MAX)
                burst, keys = keys[:n], keys[n:]
                send_burst(app, burst)
                await asyncio.sleep(rng.uniform(0.0, PAUSE_MAX_S))
                assert app._exception is None, f"after {burst}"
            if app.return_code is None:
                await settle(app, pilot)
            # a ``q`` of the last burst may take effect while it settles: a quit is an answer
            if app.return_code is None and app.is_running:
                await still_answers(app, pilot)
        assert app._exception is None
        assert app.crash is None
    return apps


@pytest.mark.slow
async def test_random_keys_never_crash_the_tui(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # export and save-as write relative paths here
    rng = random.Random(FUZZ_SEED)
    pool = alphabet()
    keys = [rng.choice(pool) for _ in range(FUZZ_KEYS)]
    await fuzz(keys, rng)


async def test_overlays_opened_and_closed_within_a_frame(tmp_path, monkeypatch):
    """The help and history overlays and a dialog, each opened and closed at once, 50
    times with pauses around a frame (the race of the key footer on a popped screen)."""
    monkeypatch.chdir(tmp_path)
    rng = random.Random(FUZZ_SEED)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        for opener in ("question_mark", "h", "e", "V"):
            for _ in range(50):
                send_burst(app, [opener])
                await asyncio.sleep(rng.uniform(0.0, 0.05))
                send_burst(app, ["escape"])
                await asyncio.sleep(rng.uniform(0.0, 0.05))
            await settle(app, pilot)
            assert app._exception is None, opener
        await still_answers(app, pilot)
    assert app._exception is None


def test_the_alphabet_has_every_bound_key():
    keys = alphabet()
    for key in ("question_mark", "escape", "h", "r", "x", "e", "V", "a", "t", "S", "s", "m", "q", "1", "4"):
        assert key in keys, key


async def test_page_keys_on_an_option_list_without_a_size():
    """Textual 8.2.8's OptionList raised KeyError on page down before it had a size (a
    Select's overlay that is opening): :mod:`auvtui.tui.compat` makes it do nothing."""
    from textual.app import App
    from textual.widgets import OptionList

    import auvtui.tui.app  # noqa: F401 - applies the patch

    class Tiny(App):
        def compose(self):
            yield OptionList("a", "b", "c", id="hidden")

    app = Tiny()
    async with app.run_test(size=SIZE) as pilot:
        options = app.query_one(OptionList)
        options.styles.display = "none"
        options.highlighted = 1
        await pilot.pause()
        options._clear_caches()
        options.action_page_down()
        options.action_page_up()
        assert options.highlighted == 1


async def test_keys_typed_while_a_dialog_opens_go_to_it_in_order(tmp_path, monkeypatch):
    """``e 5 enter`` in one burst: the 5 waits for the dialog's field, enter accepts it."""
    from auvtui.tui.panes import ParametersPane

    monkeypatch.chdir(tmp_path)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        name = app.pane(ParametersPane).highlighted_name()
        send_burst(app, ["e", "5", "enter"])
        await settle(app, pilot)
        assert len(app.screen_stack) == 1
        assert app.vehicle.coefficients[name] == 5.0
        # and a burst that opens, types into and cancels a dialog changes nothing
        send_burst(app, ["down", "e", "7", "escape", "e", "escape"])
        await settle(app, pilot)
        assert len(app.screen_stack) == 1
        assert app.vehicle.coefficients[name] == 5.0
        assert app.overrides == {name: 5.0}


async def test_keys_after_quit_go_nowhere(tmp_path, monkeypatch):
    """``q`` then more keys at once: the app quits cleanly, no dialog mounts into it."""
    monkeypatch.chdir(tmp_path)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        send_burst(app, ["q", "question_mark", "h", "e", "V", "2", "a"])
        await asyncio.sleep(0.3)
    assert app._exception is None
    assert app.return_code == 0


async def test_a_dialog_dismissed_twice_closes_only_itself(tmp_path, monkeypatch):
    """A button press queued behind an escape dismisses the dialog a second time: that
    must not pop the screen under it."""
    from auvtui.tui.dialogs import ConfirmDialog

    monkeypatch.chdir(tmp_path)
    app = AuvApp(short_session(), offer_recovery=False)
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        outer = ConfirmDialog("outer", [("a", "A"), ("b", "B")])
        inner = ConfirmDialog("inner", [("a", "A"), ("b", "B")])
        app.push_screen(outer)
        await settle(app, pilot)
        app.push_screen(inner)
        await settle(app, pilot)
        inner.dismiss("a")
        inner.dismiss("b")
        await settle(app, pilot)
        assert app.screen is outer
        inner.dismiss("a")  # no longer on top: nothing happens
        await settle(app, pilot)
        assert app.screen is outer
    assert app._exception is None
