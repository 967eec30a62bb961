"""Untrusted text shown to a person: control characters made visible, never obeyed.

A session name, a maneuver label, a CSV column or a .mat variable name comes from a file
the user may not have written. Printed as it is, an escape sequence in it is obeyed by
the terminal: a changed window title, a blanked screen, colours left on, a line that
overwrites the one before. :func:`printable` writes every control character (C0, DEL,
C1), the Unicode line and paragraph separators and the bidirectional overrides as its
Python escape (``\\x1b``, ``\\u202e``), so the text shows what the file holds. Applying it
twice changes nothing more: an escape it wrote is plain printable text.

Every front end prints through it: the CLI's stderr and stdout, report.txt, and the
TUI's notifications, titles, labels and tables."""

from __future__ import annotations

import re

#: C0 but newline, DEL, C1, line/paragraph separators, bidirectional embeddings,
#: overrides and isolates (they reorder what the terminal draws)
_CONTROL = re.compile("[\x00-\x09\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069]")
_CONTROL_OR_NEWLINE = re.compile(_CONTROL.pattern[:-1] + "\n]")


def _escape(match: re.Match[str]) -> str:
    code = ord(match.group())
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}"


def printable(text: object, *, newlines: bool = True) -> str:
    """``str(text)`` with its control characters written as escapes (``\\x1b``); a newline
    is kept where ``newlines`` (a report, a wrapped message), escaped otherwise (one line:
    a title, a table cell, a file name)."""
    text = str(text)
    pattern = _CONTROL if newlines else _CONTROL_OR_NEWLINE
    if pattern.search(text) is None:
        return text
    return pattern.sub(_escape, text)


def printable_line(text: object) -> str:
    """``text`` as one printable line (a newline is escaped too)."""
    return printable(text, newlines=False)
