"""What the TUI pilot tests share: the screen size, a short session and a settle step."""

from __future__ import annotations

from typing import Any

from auvtui.maneuvers import Zigzag
from auvtui.session import Session, default_session

SIZE = (80, 24)


def short_session(solver: str = "ols", **changes: Any) -> Session:
    """The default session cut to one 40 s zigzag each way (a run takes well under 1 s)."""
    s = default_session()
    s = s.replace(
        training=(Zigzag(amplitude_deg=20, duration_s=40),),
        validation=(Zigzag(amplitude_deg=10, duration_s=40),),
        identification=s.identification.replace(solver=solver),
    )
    return s.replace(**changes) if changes else s


async def settle(app, pilot) -> None:
    """Let the app and every worker it started (and the ones those start) finish."""
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()
    await app.workers.wait_for_complete()
    await pilot.pause()
