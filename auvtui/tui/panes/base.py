"""Base class of a pane: a view of the app state, redrawn by ``refresh_view``.

Setting inputs (speed, dt, C, epsilon) are applied on enter or when they lose
focus. A value the session refuses stays in its input, marked invalid, with the
error on the pane's error line, until the user fixes it; escape in an input goes
back to the pane's main widget so the global keys work again."""

from __future__ import annotations

from textual.binding import Binding
from textual.containers import Vertical
from textual.widgets import Input, Static


class Pane(Vertical):
    """One pane. ``pane_id`` names its tab; ``title`` its tab label."""

    pane_id = ""
    title = ""
    can_focus = False

    BINDINGS = [Binding("escape", "leave_input", "Back", id="pane.escape", show=False)]

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.invalid: dict[str, str] = {}  # input id -> error of the text it keeps

    def refresh_view(self) -> None:  # pragma: no cover - overridden
        """Redraw from ``self.app`` state."""

    def focus_main(self) -> None:
        """Focus the pane's main widget."""
        for widget in self.query("*"):
            if widget.focusable:
                widget.focus()
                return

    def action_leave_input(self) -> None:
        if isinstance(self.app.focused, Input):
            self.focus_main()

    # ---- setting inputs --------------------------------------------------------------
    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.apply_input(event.input)

    def on_input_blurred(self, event: Input.Blurred) -> None:
        self.apply_input(event.input)

    def apply_input(self, widget: Input) -> None:
        """Apply a setting input's text to the session (panes with inputs override)."""

    def show_setting(self, widget: Input, text: str) -> None:
        """Show the session's value in ``widget`` unless the user is typing there or
        it keeps a refused value."""
        if not widget.has_focus and widget.id not in self.invalid:
            widget.value = text

    def mark_setting(self, widget: Input, error: str | None) -> None:
        """Record the outcome of applying ``widget``'s text: an error keeps the
        text, marks the input invalid and shows the error."""
        if error:
            self.invalid[widget.id or ""] = error
        else:
            self.invalid.pop(widget.id or "", None)
        widget.set_class(bool(error), "-refused")
        self.show_setting_errors()

    def show_setting_errors(self) -> None:
        for line in self.query(".setting-error").results(Static):
            line.update("; ".join(self.invalid.values()))

    def reset_inputs(self) -> None:
        """Forget refused values (another session was opened)."""
        for ident in list(self.invalid):
            for widget in self.query(f"#{ident}").results(Input):
                widget.remove_class("-refused")
        self.invalid.clear()
        self.show_setting_errors()
