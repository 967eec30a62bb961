"""Widgets that show text as it is: no markup parsed, no control character obeyed.

What the TUI shows comes in good part from the user's files: session names and
descriptions, maneuver labels, log columns, file paths, error lines that quote them.
Textual parses a ``str`` given to a Static, a Label, a DataTable cell or a notification
as markup (``[/]`` raises, ``[draft]`` vanishes), and the terminal obeys an escape
sequence that reaches it. These widgets take plain text only, through
:func:`auvtui.text.printable`; every pane, dialog and overlay uses them for text."""

from __future__ import annotations

from typing import Any

from rich.text import Text
from textual.widgets import DataTable, Label, Static

from ..text import printable, printable_line


def plain(content: Any, *, newlines: bool = True) -> Any:
    """A ``str`` made printable; any other renderable (a drawn plot) as it is."""
    if isinstance(content, str):
        return printable(content, newlines=newlines)
    return content


class Plain(Static):
    """A Static for plain text (no markup; control characters escaped)."""

    def __init__(self, content: Any = "", **options: Any) -> None:
        options["markup"] = False
        super().__init__(plain(content), **options)

    def update(self, content: Any = "", *, layout: bool = True) -> None:
        super().update(plain(content), layout=layout)


class PlainLabel(Label):
    """A Label for plain text (no markup; control characters escaped)."""

    def __init__(self, content: Any = "", **options: Any) -> None:
        options["markup"] = False
        super().__init__(plain(content), **options)

    def update(self, content: Any = "", *, layout: bool = True) -> None:
        super().update(plain(content), layout=layout)


def cell(value: Any) -> Any:
    """A DataTable cell shown as typed: a ``str`` as one printable line of Text (the
    table would parse a str as markup)."""
    if isinstance(value, str):
        return Text(printable_line(value), end="")
    return value


class PlainTable(DataTable):
    """A DataTable whose ``str`` cells are plain text."""

    def add_row(self, *cells: Any, **options: Any) -> Any:
        return super().add_row(*(cell(c) for c in cells), **options)

    def update_cell(self, row_key: Any, column_key: Any, value: Any, **options: Any) -> None:
        super().update_cell(row_key, column_key, cell(value), **options)

    def update_cell_at(self, coordinate: Any, value: Any, **options: Any) -> None:
        super().update_cell_at(coordinate, cell(value), **options)
