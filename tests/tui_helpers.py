"""What the TUI pilot tests share: the screen size, a short session and a settle step."""

from __future__ import annotations

from typing import Any

from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.session import Session, default_session

SIZE = (80, 24)
SETTLE_TIMEOUT_S = 30.0


def short_session(solver: str = "ols", **changes: Any) -> Session:
    """The default session cut to one 40 s zigzag each way (a run takes well under 1 s)."""
    s = default_session()
    s = s.replace(
        training=(Zigzag(amplitude_deg=20, duration_s=40),),
        validation=(Zigzag(amplitude_deg=10, duration_s=40),),
        identification=s.identification.replace(solver=solver),
    )
    return s.replace(**changes) if changes else s


def _busy(app) -> bool:
    """A worker still to finish, or a plot still to draw (a resized Plots pane waits
    out its debounce timer, then draws in a worker)."""
    from textual.worker import WorkerState

    if any(w.state in (WorkerState.PENDING, WorkerState.RUNNING) for w in app.workers):
        return True
    typeahead = getattr(app, "typeahead", None)
    if typeahead is not None and len(typeahead):
        return True  # keys still held for a dialog that opens
    from auvtui.tui.panes import PlotsPane

    return any(pane.busy for pane in app.query(PlotsPane))


def held_keys(app) -> int:
    typeahead = getattr(app, "typeahead", None)
    return len(typeahead) if typeahead is not None else 0


async def settle(app, pilot) -> None:
    """Let the app and every worker it started (and the ones those start) finish, and
    every plot due be drawn: waits on those conditions, no fixed sleep."""
    import contextlib
    import time

    from textual.worker import WorkerCancelled

    await pilot.pause()
    deadline = time.monotonic() + SETTLE_TIMEOUT_S
    held = held_keys(app)
    while _busy(app):
        if held_keys(app) < held:  # keys typed ahead still going in: busy, not stuck
            held = held_keys(app)
            deadline = time.monotonic() + SETTLE_TIMEOUT_S
        if time.monotonic() > deadline:
            from auvtui.tui.panes import PlotsPane

            typeahead = getattr(app, "typeahead", None)
            plots = [(p._pending_resize, p.drawing) for p in app.query(PlotsPane)]
            raise TimeoutError(
                f"the app is still busy after {SETTLE_TIMEOUT_S:.0f} s: workers {list(app.workers)}, "
                f"keys held {len(typeahead) if typeahead is not None else 0} "
                f"(in flight {getattr(typeahead, 'in_flight', None)}, armed {getattr(app, 'release_armed', None)}, "
                f"screen {type(app.screen).__name__}), plots (resize timer, drawing) {plots}"
            )
        with contextlib.suppress(WorkerCancelled):  # an exclusive worker replaced by a newer one
            await app.workers.wait_for_complete()
        await pilot.pause()
    await pilot.pause()


def screen_strips(app) -> list:
    """The screen as drawn, one Strip (of segments) per line."""
    return [line[0] for line in app.screen._compositor.render_full_update(simplify=True).strips]


def screen_lines(app) -> list[str]:
    return ["".join(seg.text for seg in strip) for strip in screen_strips(app)]


def screen_text(app) -> str:
    """The screen's words in reading order, frames and blocks dropped (wrapped lines joined)."""
    import re

    text = re.sub(r"[\u2500-\u259f]", " ", " ".join(screen_lines(app)))
    return " ".join(text.split())


async def until(pilot, condition, what: str, timeout_s: float = 10.0) -> None:
    """Wait (a frame at a time) until ``condition()`` holds: a widget mounted by a handler
    sets its value on its own mount, a frame or more later on a loaded machine."""
    import time

    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"not after {timeout_s:g} s: {what}")
        await pilot.pause(0.02)
