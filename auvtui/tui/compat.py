"""Fixes for faults of the pinned Textual (8.2.8) that random keys reach.

Each patch is the smallest guard that keeps Textual's own behaviour wherever it worked,
and has a test in ``tests/tui/test_tui_fuzz.py`` or ``tests/tui/test_tui_typeahead.py`` that
fails without it. Applied once, on
import of the app."""

from __future__ import annotations

from typing import Any

from textual.widgets import OptionList, Select

_original_move_page = OptionList._move_page


def _move_page(self: OptionList, direction: Any) -> None:
    """OptionList.page_up/page_down before the list has a size (a Select's overlay that
    is opening, a list not laid out yet) looked the highlight up in a line map that is
    filled only once the list has a size: KeyError. With no size there is no page to
    move by, so the key does nothing, as Textual's own ``scroll_to_highlight`` does."""
    if self._options and (self.highlighted or 0) not in self._index_to_line:
        return
    _original_move_page(self, direction)


def _focus_is_inside(select: Select) -> bool:
    """Whether the focus is on ``select`` or its overlay (or nowhere)."""
    focused = select.screen.focused
    node: Any = focused
    while node is not None:
        if node is select:
            return True
        node = node.parent
    return focused is None


def _update_selection(self: Select, event: Any) -> None:
    """Select took the focus back when its overlay reported a choice, even when a key typed
    right after the choice (tab) had moved it on: digits typed next went to the next field,
    then the focus jumped back and enter reopened the select. The choice is kept; the
    focus comes back only from the overlay."""
    event.stop()
    value = self._options[event.option_index][1]
    if value != self.value:
        self.value = value
    if _focus_is_inside(self):
        self.focus()
    self.expanded = False


def _overlay_dismiss(self: Select, event: Any) -> None:
    """The same for escape in the overlay followed at once by tab."""
    event.stop()
    self.expanded = False
    if not event.lost_focus and _focus_is_inside(self):
        self.focus()


def _replace_handler(cls: type, old: Any, new: Any) -> None:
    """Swap the ``@on`` handler ``old`` of ``cls`` (the message it handles unchanged) for
    ``new``."""
    for handlers in cls.__dict__["_decorated_handlers"].values():
        for k, (method, selectors) in enumerate(handlers):
            if method is old:
                handlers[k] = (new, selectors)
                return
    raise RuntimeError(f"{cls.__name__} has no handler {old.__name__}")


def apply() -> None:
    OptionList._move_page = _move_page  # type: ignore[method-assign]
    if Select._update_selection is not _update_selection:
        _replace_handler(Select, Select._update_selection, _update_selection)
        _replace_handler(Select, Select._select_overlay_dismiss, _overlay_dismiss)
        Select._update_selection = _update_selection  # type: ignore[method-assign]
        Select._select_overlay_dismiss = _overlay_dismiss  # type: ignore[method-assign]
