"""Base class of a pane: a view of the workspace, redrawn by ``refresh_view``.

Panes hold no inline setting inputs: settings are edited in a form dialog, so a
digit key always switches panes and a refused value can never be left behind in
a field (the form names the field and stays open until it is fixed or escaped)."""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

from textual.containers import Vertical

if TYPE_CHECKING:
    from ..host import Host
    from ..state.workspace import Workspace


class Pane(Vertical):
    """One pane. ``pane_id`` names its tab; ``title`` its tab label; ``help`` what
    it is for (the help screen shows it with the pane's keys)."""

    pane_id = ""
    title = ""
    help = ""
    can_focus = False

    @property
    def auv(self) -> Host:
        """The app, typed: a pane only ever runs inside the auvtui app, and uses the
        part of it :class:`~auvtui.tui.host.Host` names (Textual's ``self.app`` is
        typed as the generic ``App``)."""
        return cast("Host", self.app)

    @property
    def ws(self) -> Workspace:
        return self.auv.workspace

    def refresh_view(self) -> None:  # pragma: no cover - overridden
        """Redraw from the workspace."""

    def focus_main(self) -> None:
        """Focus the pane's main widget."""
        for widget in self.query("*"):
            if widget.focusable:
                widget.focus()
                return

    def reset_inputs(self) -> None:
        """Another session was opened (panes with their own view state override)."""
