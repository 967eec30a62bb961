"""Fixes for faults of the pinned Textual (8.2.8) that random keys reach.

Each patch is the smallest guard that keeps Textual's own behaviour wherever it worked,
and has a test in ``tests/test_tui_fuzz.py`` that fails without it. Applied once, on
import of the app."""

from __future__ import annotations

from typing import Any

from textual.widgets import OptionList

_original_move_page = OptionList._move_page


def _move_page(self: OptionList, direction: Any) -> None:
    """OptionList.page_up/page_down before the list has a size (a Select's overlay that
    is opening, a list not laid out yet) looked the highlight up in a line map that is
    filled only once the list has a size: KeyError. With no size there is no page to
    move by, so the key does nothing, as Textual's own ``scroll_to_highlight`` does."""
    if self._options and (self.highlighted or 0) not in self._index_to_line:
        return
    _original_move_page(self, direction)


def apply() -> None:
    OptionList._move_page = _move_page  # type: ignore[method-assign]
