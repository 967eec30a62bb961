"""The TUI's start: the app-wide "preparing the simulator (first run only)" state
while numba compiles the simulator (a fresh install), and nothing of it on a warm
cache. The compile is stood in for by a simulation that waits for the test."""

from __future__ import annotations

import threading
import time

import pytest

pytest.importorskip("textual")

from tui_helpers import SIZE, settle, short_session

from auvtui.tui.app import PREPARING, AuvApp


def header(app) -> str:
    """The header line as drawn."""
    strips = app.screen._compositor.render_full_update(simplify=True).strips
    return "".join(seg.text for seg in strips[0][0])


async def wait_for(pilot, condition, timeout_s: float = 20.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        await pilot.pause()


async def test_preparing_the_simulator_shows_in_the_header_until_it_is_ready(monkeypatch):
    import auvtui.sim.simulate

    release = threading.Event()
    real = auvtui.sim.simulate.simulate

    def compiling(*args, **kwargs):  # the first call of a fresh install compiles
        assert release.wait(20), "the test never released the simulation"
        return real(*args, **kwargs)

    monkeypatch.setattr("auvtui.sim.jitcache.kernels_cached", lambda kernel_file: False)
    monkeypatch.setattr(auvtui.sim.simulate, "simulate", compiling)
    app = AuvApp(short_session())
    try:
        async with app.run_test(size=SIZE) as pilot:
            await wait_for(pilot, lambda: app.preparing_simulator)
            for key in ("1", "2", "3", "4"):  # app-wide: in the header of every pane
                await pilot.press(key)
                await pilot.pause()
                assert "preparing the simulator (first run only)" in header(app), (key, header(app))
            release.set()
            await settle(app, pilot)
            assert not app.preparing_simulator and app.ws.reference_sims
            line = header(app)
            assert "preparing" not in line and app.session.name in line, line
    finally:
        release.set()


async def test_a_warm_cache_shows_no_preparing_state(monkeypatch):
    shown = []
    monkeypatch.setattr("auvtui.sim.jitcache.kernels_cached", lambda kernel_file: True)
    app = AuvApp(short_session())
    real = app.set_preparing
    monkeypatch.setattr(app, "set_preparing", lambda flag: (shown.append(flag), real(flag)))
    async with app.run_test(size=SIZE) as pilot:
        await settle(app, pilot)
        assert app.ws.reference_sims and True not in shown
        assert PREPARING not in header(app) and app.session.name in header(app)
