"""Plain-text tables and paragraphs that fit a width (80 columns: a terminal, a mail).

:func:`table` lays out rows in columns two spaces apart; when they would be wider than
``width``, the columns named in ``wrap`` (text: labels, notes, reasons) are narrowed and
their cells wrapped onto continuation lines, so no line is longer than ``width`` and no
number is ever cut. :func:`paragraph` wraps prose with a hanging indent; a word longer
than the line (a file path) is broken, never left sticking out."""

from __future__ import annotations

import textwrap
from collections.abc import Iterable, Sequence

WIDTH = 80
GAP = 2
MIN_WRAP = 12  # a wrapped column keeps at least this many characters


def paragraph(text: str, width: int = WIDTH, indent: str = "", hanging: str = "  ") -> list[str]:
    """``text`` as lines of at most ``width`` characters: the first with ``indent``, the
    others with ``indent + hanging``."""
    if not text:
        return [indent.rstrip()]
    return textwrap.wrap(
        text,
        width=width,
        initial_indent=indent,
        subsequent_indent=indent + hanging,
        break_long_words=True,
        break_on_hyphens=False,
    ) or [indent.rstrip()]


def _wrapped(cell: str, width: int) -> list[str]:
    if len(cell) <= width:
        return [cell]
    return textwrap.wrap(cell, width=width, break_long_words=True, break_on_hyphens=False) or [""]


def table(
    headers: Sequence[str],
    rows: Iterable[Sequence[str]],
    align: str | None = None,
    *,
    width: int = WIDTH,
    wrap: Sequence[int] = (),
) -> list[str]:
    """The lines of a table: a header, a rule, the rows. ``align``: one letter per column,
    ``l`` left or ``r`` right (default: the first left, the rest right). ``wrap``: the
    columns (indices) that may be narrowed and wrapped to keep within ``width``."""
    body = [[str(c) for c in r] for r in rows]
    n = len(headers)
    align = align or "l" + "r" * (n - 1)
    widths = [max([len(headers[i])] + [len(r[i]) for r in body]) for i in range(n)]
    total = sum(widths) + GAP * (n - 1)
    for i in sorted(wrap, key=lambda i: -widths[i]):
        if total <= width:
            break
        floor = max(MIN_WRAP, len(headers[i]))
        cut = min(widths[i] - floor, total - width)
        if cut > 0:
            widths[i] -= cut
            total -= cut

    def lines_of(cells: Sequence[str]) -> list[str]:
        parts = [_wrapped(c, widths[i]) if i in wrap else [c] for i, c in enumerate(cells)]
        height = max(len(p) for p in parts)
        out = []
        for k in range(height):
            row = []
            for i, p in enumerate(parts):
                text = p[k] if k < len(p) else ""
                row.append(text.ljust(widths[i]) if align[i] == "l" else text.rjust(widths[i]))
            out.append((" " * GAP).join(row).rstrip())
        return out

    out = lines_of(list(headers))
    out.append((" " * GAP).join("-" * w for w in widths))
    for r in body:
        out += lines_of(r)
    return out
