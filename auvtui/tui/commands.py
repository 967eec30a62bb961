"""Command palette provider: every action of the app, by name."""

from __future__ import annotations

from functools import partial
from typing import TYPE_CHECKING, cast

from textual.command import DiscoveryHit, Hit, Hits, Provider

if TYPE_CHECKING:  # pragma: no cover
    from typing import Any


class ActionsProvider(Provider):
    """Lists ``app.palette_commands()``: (name, callback, help)."""

    def _commands(self) -> list[tuple[str, Any, str]]:
        from .host import Host

        return cast(Host, self.app).palette_commands()

    async def discover(self) -> Hits:
        for name, callback, help_text in self._commands():
            yield DiscoveryHit(name, callback, help=help_text)

    async def search(self, query: str) -> Hits:
        matcher = self.matcher(query)
        for name, callback, help_text in self._commands():
            score = matcher.match(name)
            if score > 0:
                yield Hit(score, matcher.highlight(name), callback, text=name, help=help_text)


__all__ = ["ActionsProvider", "partial"]
