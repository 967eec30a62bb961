"""A SelectionList and a Checkbox whose unticked boxes are empty under NO_COLOR.

Textual draws every box ``▐X▌`` and tells ticked from unticked by colour only; with
NO_COLOR that colour is gone, so an unticked box is drawn ``▐ ▌`` there."""

from __future__ import annotations

from rich.segment import Segment
from textual.strip import Strip
from textual.widgets import Checkbox, SelectionList
from textual.widgets._toggle_button import ToggleButton

from .themes import no_color


class TickList(SelectionList):
    """SelectionList; under NO_COLOR an unticked entry's box is empty."""

    def render_line(self, y: int) -> Strip:
        strip = super().render_line(y)
        if not no_color():
            return strip
        index = self.scroll_offset.y + y
        if index >= self.option_count or self.get_option_at_index(index).value in self._selected:
            return strip
        segments = list(strip)
        if len(segments) > 1 and segments[1].text == ToggleButton.BUTTON_INNER:
            inner = segments[1]
            segments[1] = Segment(" " * len(inner.text), inner.style, inner.control)
            return Strip(segments, strip.cell_length)
        return strip


class TickBox(Checkbox):
    """Checkbox; under NO_COLOR an unset one's box is empty (``▐ ▌``)."""

    @property
    def BUTTON_INNER(self) -> str:  # type: ignore[override]
        return " " if no_color() and not self.value else ToggleButton.BUTTON_INNER
