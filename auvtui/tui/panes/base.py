"""Base class of a pane: a view of the app state, redrawn by ``refresh_view``."""

from __future__ import annotations

from textual.containers import Vertical


class Pane(Vertical):
    """One pane. ``pane_id`` names its tab; ``title`` its tab label."""

    pane_id = ""
    title = ""
    can_focus = False

    def refresh_view(self) -> None:  # pragma: no cover - overridden
        """Redraw from ``self.app`` state."""

    def focus_main(self) -> None:
        """Focus the pane's main widget."""
        for widget in self.query("*"):
            if widget.focusable:
                widget.focus()
                return
