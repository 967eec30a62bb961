"""Messages the background workers post to the app (thread-safe ``post_message``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from textual.message import Message

from ..progress import ProgressEvent

if TYPE_CHECKING:  # pragma: no cover
    from ..pipeline import PipelineResult
    from .state.archive import StoredRun


class RunProgress(Message):
    """Progress of an identification run: the pipeline's event (fraction of the run,
    stage, equation being fitted, message)."""

    def __init__(self, event: ProgressEvent, run_id: int) -> None:
        super().__init__()
        self.event = event
        self.fraction = event.fraction
        self.text = event.message
        self.stage = event.stage
        self.dof = event.equation
        self.run_id = run_id


class RunFinished(Message):
    """An identification run ended: ``result`` (None unless it completed) and a status."""

    def __init__(
        self,
        result: PipelineResult | None,
        status: str,
        run_id: int,
        error: bool = False,
        report: str | None = None,
    ) -> None:
        super().__init__()
        self.result = result
        self.status = status
        self.run_id = run_id
        self.error = error
        self.report = report  # the report.txt text, made in the worker


class RunRebuilt(Message):
    """A run of the history read back and its series re-created (``stored`` None: failed)."""

    def __init__(self, stored: StoredRun | None, number: int, token: int, error: str | None) -> None:
        super().__init__()
        self.stored = stored
        self.number = number
        self.token = token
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
