"""Error types shared by the core and both front ends.

Every error the user can cause is an :class:`InputError` whose ``str()`` is one
line: ``<file>[:<line>]: <field>: <problem> (allowed: <what is allowed>)``.
The front ends print that line and exit with code 2; they never show a
traceback for it.
"""

from __future__ import annotations

import re

from .text import printable_line

# maneuvers are counted from 1 wherever a user reads them (the TUI's tables, the
# batch errors); ``field`` keeps the YAML list index (from 0) for line lookups
_MANEUVER_INDEX = re.compile(r"\b(training|validation)\[(\d+)\]")


def shown_field(field: str) -> str:
    """``training[0].amplitude_deg`` as a user reads it: ``training[1].amplitude_deg``."""
    return _MANEUVER_INDEX.sub(lambda m: f"{m.group(1)}[{int(m.group(2)) + 1}]", field)


def _cut(text: str, limit: int) -> str:
    """No echoed value makes an error line huge (a 1 MB string in a file stays 1 line of ~100)."""
    text = str(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class AuvError(Exception):
    """Base class of every error auvtui raises on purpose."""


class InputError(AuvError, ValueError):
    """Bad input: names the source, the field, the problem and what is allowed."""

    def __init__(
        self,
        problem: str,
        *,
        source: str | None = None,
        field: str | None = None,
        allowed: str | None = None,
        line: int | None = None,
    ) -> None:
        self.problem = problem
        self.source = source
        self.field = field
        self.allowed = allowed
        self.line = line
        super().__init__(self._format())

    def _format(self) -> str:
        parts = []
        if self.source:
            parts.append(self.source if self.line is None else f"{self.source}:{self.line}")
        if self.field:
            parts.append(shown_field(self.field))
        if self.field:
            parts[-1:] = [_cut(parts[-1], 120)]
        text = ": ".join(parts + [_cut(self.problem, 300)])
        if self.allowed:
            text += f" (allowed: {_cut(self.allowed, 600)})"
        return printable_line(" ".join(text.split()))  # always one line, nothing a terminal obeys

    def with_context(
        self, *, source: str | None = None, field_prefix: str | None = None, line: int | None = None
    ) -> InputError:
        """A copy that also names the file and/or nests the field under a prefix."""
        field = self.field
        if field_prefix:
            field = f"{field_prefix}.{field}" if field else field_prefix
        return InputError(
            self.problem,
            source=source if source is not None else self.source,
            field=field,
            allowed=self.allowed,
            line=line if line is not None else self.line,
        )


class SimulationError(AuvError):
    """The simulation failed at run time (divergence, singular attitude, ...)."""


class Cancelled(AuvError):
    """A long operation was stopped through its cancel event."""
