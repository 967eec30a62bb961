"""Type-ahead: keys pressed while a dialog or overlay opens go to it, in order.

Textual hands a key to the focused widget's queue and goes on with the next key at once;
the binding a key triggers runs only when the key has bubbled back up to the app, and a
pushed screen then takes a frame or more to mount and focus its first field (0.4-1.5 s
on a loaded machine). Keys typed meanwhile went to the old screen or a screen with
nothing focused (lost), or to whichever field the focus landed on first.

:class:`TypeAhead` delivers one key at a time: the next waits until the one before has
finished its trip (consumed by a widget, or back at the app with its binding run) and
until the screen on top is ready. A screen marks itself ready with :class:`OpensForKeys`
once its own ``on_mount`` has placed the focus. A key whose trip or screen takes longer
than :data:`HOLD_LIMIT_S` is delivered all the same: late, never lost."""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Awaitable, Callable
from typing import Any

HOLD_LIMIT_S = 2.0
RETRY_S = 0.02


class OpensForKeys:
    """Mixin for a dialog or overlay Screen.

    Not ready for keys until its ``on_mount`` handlers ran and the focus they asked for
    was set (focus is set by a callback the app runs later, so the ready mark is queued
    behind it). Dismissed once, and only while it is the screen on top: Textual's
    ``dismiss`` pops whatever screen is on top, so a second dismiss (a button press
    queued behind an escape) or one of a screen no longer on top would close another."""

    keys_ready = False
    dismissed = False

    def on_mount(self) -> Any:  # Any: a subclass's own on_mount may be async
        # Textual calls every class's on_mount along the MRO, subclass first: this one
        # runs after the dialog's own, whose focus() queued its callback on the app.
        self.app.call_later(self._now_ready_for_keys)  # type: ignore[attr-defined]

    def _now_ready_for_keys(self) -> None:
        self.keys_ready = True

    def dismiss(self, result: Any = None) -> Any:
        from textual.await_complete import AwaitComplete

        if self.dismissed or self.app.screen is not self:  # type: ignore[attr-defined]
            return AwaitComplete()
        self.dismissed = True
        return super().dismiss(result)  # type: ignore[misc]


def screen_ready(screen: Any) -> bool:
    return bool(getattr(screen, "keys_ready", True))


class TypeAhead:
    """The keys of one app, delivered one trip at a time.

    ``deliver(event)`` is the app's own key handling (priority bindings, then the event
    forwarded to the focused widget); ``ready()`` says whether the screen on top takes
    keys; ``wake()`` asks the app to call :meth:`release` again soon."""

    def __init__(
        self,
        app: Any,
        deliver: Callable[[Any], Awaitable[None]],
        ready: Callable[[], bool],
    ) -> None:
        self.app = app
        self.deliver = deliver
        self.ready = ready
        self.pending: deque[Any] = deque()
        self.in_flight: Any = None
        self.hop: Any = None  # the node the key in flight waits in
        self.since = 0.0

    def __len__(self) -> int:
        return len(self.pending)

    def clear(self) -> None:
        self.pending.clear()
        self.in_flight = None

    def free(self) -> bool:
        """Whether the next key may go: the one before has landed and the screen on top
        is ready, or the wait has lasted :data:`HOLD_LIMIT_S`."""
        if self.in_flight is not None and self.hop is not None and not self.hop.is_attached:
            self.in_flight = None  # its node was removed (a dialog closed): the key is gone
        if self.in_flight is None and self.ready():
            return True
        if time.monotonic() - self.since >= HOLD_LIMIT_S:
            self.in_flight = None
            return True
        return False

    def holds(self, event: Any) -> bool:
        """Whether ``event`` must wait (behind held keys, a key on its way, or for the
        screen on top); a key that may go at once is left to the caller to deliver."""
        if not self.pending and self.free():
            return False
        if not self.pending and self.in_flight is None:
            self.since = time.monotonic()
        self.pending.append(event)
        return True

    async def send(self, event: Any) -> None:
        """Deliver ``event`` now and follow its trip."""
        target = self.app.focused or self.app.screen
        # in a dialog, what a key sets off may close it: the next key waits for that too
        settle = target if isinstance(self.app.screen, OpensForKeys) else None
        self.since = time.monotonic()
        await self.deliver(event)
        if event.is_forwarded:  # on its way through the widgets' queues
            self.in_flight = event
            self._follow(event, target, settle)

    async def release(self) -> bool:
        """Deliver held keys while they may go; whether some are still held."""
        while self.pending and self.free():
            await self.send(self.pending.popleft())
        return bool(self.pending)

    def _follow(self, event: Any, node: Any, origin: Any, settling: bool = False) -> None:
        """A probe queued behind ``event`` at ``node``: when it runs, the node has handled
        the key. Consumed there (stopped below the screen), or at the app (its binding run):
        the key is handled. In a dialog (``origin``, the widget it was sent to) what it set
        off is followed too: the messages it or its binding posted at the focused widget (an
        Input's Submitted, a Button's Pressed) bubble up the same chain to the screen, whose
        handler may close the dialog, so a second probe (``settling``) follows them hop by
        hop from ``origin`` up to the app; the next key then goes to the screen on top after
        that (``e 5 enter r``: the r runs the identification, it does not land in the closing
        dialog's number field). Otherwise the key went on to the parent, and so does the
        probe. A screen stops every key it passes to the app (the app sent it), so a stop
        there means nothing."""
        app = self.app
        self.hop = node

        def probe() -> None:
            if self.in_flight is not event:
                return
            parent = node.parent
            handled = node is app or (not settling and event._stop_propagation and parent is not app)
            if not node.is_attached or (parent is None and node is not app):
                self._landed()
            elif handled and not settling and origin is not None and origin.is_attached:
                self._follow(event, origin, None, settling=True)
            elif handled:
                self._landed()
            else:
                self._follow(event, parent, origin, settling)

        node.call_later(probe)

    def _landed(self) -> None:
        self.in_flight = None
        self.since = time.monotonic()
        self.app.call_later(self.app.release_keys)
