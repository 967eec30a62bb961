"""The key footer: Textual's Footer, rebuilt only when the keys it shows change.

Textual's Footer throws its keys away and mounts new ones each time the screen's
bindings may have changed: every focus move (each tab through a dialog, each pane
switch) and every ``refresh_bindings``. Most of those leave the shown keys as they
were; this footer compares what it would show with what it shows and skips the
rebuild then, so moving the focus costs a comparison, not a remount and restyle."""

from __future__ import annotations

from typing import Any

from textual.dom import NoScreen
from textual.widgets import Footer


class KeyFooter(Footer):
    """A compact Footer that rebuilds only when its keys, labels or enabled states change."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("compact", True)
        super().__init__(**kwargs)
        self._shown: tuple[tuple[Any, ...], ...] | None = None

    def shown_keys(self) -> tuple[tuple[Any, ...], ...]:
        """What the footer would show now: each shown binding's key, label, action,
        enabled state and tooltip, in order (with the palette key when it is shown)."""
        if not self._bindings_ready:
            return ()
        return tuple(
            (binding.key, binding.key_display, binding.description, binding.action, enabled, tooltip)
            for _, binding, enabled, tooltip in self.screen.active_bindings.values()
            if binding.show or binding.key == self.app.COMMAND_PALETTE_BINDING
        )

    async def recompose(self) -> None:
        # Textual calls this after a refresh: by then the screen this footer sits on may
        # have been popped (an overlay opened and closed within one frame), and a footer
        # off the DOM has no screen to read bindings from. Widget.recompose makes the same
        # check before its own work; the comparison below must come after it.
        if not self.is_attached or self._pruning:
            return
        try:
            shown = self.shown_keys()
        except NoScreen:
            return
        if shown == self._shown:
            return
        self._shown = shown
        await super().recompose()
