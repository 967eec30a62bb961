"""Progress of long operations as a small structured event.

Every long operation (simulation batches, identification, the SVR fit, the whole
pipeline) takes an optional ``progress`` callback and calls it with a
:class:`ProgressEvent`. Front ends read the fields; nobody parses the message.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

__all__ = ["ProgressEvent", "ProgressCallback", "STAGES", "emit"]

#: the stages of a pipeline run, in order
STAGES = ("simulate", "identify", "refine", "validate", "sensitivity", "fit", "done", "design")


@dataclass(frozen=True)
class ProgressEvent:
    """One progress report.

    ``stage``: what runs (``simulate``, ``identify``, ``validate``, ``sensitivity``,
    ``refine`` for the output-error refinement, ``fit`` for a single SVR fit, ``done`` at
    the end of a pipeline run, ``design`` for the maneuver designer after it);
    ``fraction``: 0..1 of the operation that reports (of the whole run when the
    pipeline relays it); ``message``: one line for a person to read; ``equation``:
    the DOF being identified (``Y`` ... ``N``) while the identification fits one,
    else None: the identification reports each equation as it starts it, and at the
    end one ``identify`` event with ``equation`` None (every equation is done)."""

    stage: str
    fraction: float
    message: str
    equation: str | None = None

    def rescaled(self, lo: float, hi: float, stage: str | None = None) -> ProgressEvent:
        """The event as a share ``lo..hi`` of a larger operation (optionally renamed)."""
        f = max(0.0, min(1.0, self.fraction))
        return replace(self, fraction=lo + (hi - lo) * f, stage=stage or self.stage)


ProgressCallback = Callable[[ProgressEvent], None]


def emit(
    progress: ProgressCallback | None, stage: str, fraction: float, message: str, equation: str | None = None
) -> None:
    """Call ``progress`` (if any) with a new event."""
    if progress is not None:
        progress(ProgressEvent(stage, float(fraction), message, equation))
