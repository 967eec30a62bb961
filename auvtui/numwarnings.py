"""Python warnings during a run caught and counted, never printed.

numpy reports floating-point trouble (an overflow, 0/0) as a RuntimeWarning, and libraries
warn about their own matters; printed, each is a line on stderr (and on the TUI's screen)
that is not auvtui's. :func:`counted_warnings` catches every warning raised inside it and
counts them by message, so a run ends with one note ("3 numeric warnings: overflow
encountered in multiply (2), ...") in its report instead. Where a warning means a wrong
result, the code that computes it checks its values and raises a one-line error itself.
"""

from __future__ import annotations

import warnings
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TextIO


@dataclass
class WarningCount:
    """The warnings caught: ``counts`` by (category, message), in first-seen order."""

    counts: Counter[tuple[str, str]] = field(default_factory=Counter)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def add(self, category: type[Warning], message: str) -> None:
        self.counts[(category.__name__, " ".join(str(message).split())[:200])] += 1

    def note(self) -> str | None:
        """One line for the report, or None when nothing was caught."""
        if not self.counts:
            return None
        numeric = sum(n for (cat, _), n in self.counts.items() if cat == "RuntimeWarning")
        kind = "numeric warning" if numeric == self.total else "warning"
        shown = [f"{msg} ({n})" for (_, msg), n in self.counts.most_common(3)]
        more = len(self.counts) - len(shown)
        return (
            f"{self.total} {kind}{'' if self.total == 1 else 's'} caught: "
            + "; ".join(shown)
            + (f"; {more} other kind{'' if more == 1 else 's'}" if more > 0 else "")
        )


@contextmanager
def counted_warnings(into: WarningCount | None = None) -> Iterator[WarningCount]:
    """Count every warning raised inside the block (each occurrence) instead of printing it."""
    count = into if into is not None else WarningCount()

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        count.add(category, str(message))

    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        yield count
