"""Messages the background workers post to the app (thread-safe ``post_message``)."""

from __future__ import annotations

from textual.message import Message


class RunProgress(Message):
    """Progress of an identification run: ``fraction`` 0..1 and a message."""

    def __init__(self, fraction: float, text: str, run_id: int) -> None:
        super().__init__()
        self.fraction = fraction
        self.text = text
        self.run_id = run_id


class RunFinished(Message):
    """An identification run ended: ``result`` (None unless it completed) and a status."""

    def __init__(self, result, status: str, run_id: int, error: bool = False) -> None:
        super().__init__()
        self.result = result
        self.status = status
        self.run_id = run_id
        self.error = error


class ReferenceReady(Message):
    """Reference simulations of the validation maneuvers (before any run)."""

    def __init__(self, sims: list, error: str | None, token: int) -> None:
        super().__init__()
        self.sims = sims
        self.error = error
        self.token = token


class StateChanged(Message):
    """The session, the result or the reference simulations changed: panes redraw."""
