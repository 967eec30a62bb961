"""The dialogs' common parts: escape cancels, an error line, left/right between the
buttons; a number, a choice (list or typed path) and a confirmation."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import (
    Button,
    Input,
    OptionList,
)

from ...text import printable_line
from ..plain import Plain, PlainLabel
from ..state.workspace import parse_number
from ..typeahead import OpensForKeys

if TYPE_CHECKING:  # pragma: no cover
    from textual import events

Check = Callable[[Any], "str | None"]

#: the characters a number field takes as they are typed (a letter typed ahead into a
#: dialog that opens, ``S`` pressed twice, never lands in the speed); the value is read
#: and checked when the form is accepted
NUMBER_CHARS = r"[-+0-9.eE_ ]*"
#: a list of numbers (``0, 10, 20`` or ``[0, 10]``)
NUMBER_LIST_CHARS = r"[-+0-9.eE_, \[\]]*"


def number_input(value: str, **options: Any) -> Input:
    """An Input that takes only the characters of a number."""
    return Input(value=value, restrict=NUMBER_CHARS, **options)


class Dialog(OpensForKeys, ModalScreen):
    """Base: escape cancels (dismisses with None); an error line at the bottom;
    left / right move between the buttons."""

    BINDINGS = [Binding("escape", "cancel", "Cancel", id="dialog.cancel")]

    def on_key(self, event: events.Key) -> None:
        focused = self.focused
        if isinstance(focused, Button) and event.key in ("left", "right"):
            buttons = [b for b in self.query(Button).results(Button) if b.display]
            k = buttons.index(focused)
            k = max(0, min(len(buttons) - 1, k + (1 if event.key == "right" else -1)))
            buttons[k].focus()
            event.stop()
            event.prevent_default()

    def action_cancel(self) -> None:
        self.dismiss(None)

    def show_error(self, text: str | None) -> None:
        error = self.query_one("#dialog-error", Plain)
        error.update(text or "")
        error.set_class(bool(text), "-shown")
        if text:  # the error line takes rows from the fields: keep the focused one in view
            self.call_after_refresh(self._keep_focus_visible)

    def _keep_focus_visible(self) -> None:
        if self.focused is not None:
            self.focused.scroll_visible(animate=False)

    def error_line(self) -> Plain:
        return Plain("", id="dialog-error", classes="dialog-error")


class FormDialog(Dialog):
    """A dialog with inputs and OK / Cancel: enter or OK calls :meth:`accept`."""

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.accept()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "ok":
            self.accept()
        else:
            self.dismiss(None)

    def accept(self) -> None:  # pragma: no cover - overridden
        raise NotImplementedError


class NumberDialog(FormDialog):
    """Edit one number, shown at full precision (``repr``). ``check(value)`` returns
    an error text or None. Dismisses with the number, or None on cancel; a value
    left as it was comes back equal to ``value``."""

    def __init__(self, title: str, value: float, check: Check | None = None, help_text: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.initial = value
        self.check = check
        self.help_text = help_text

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield PlainLabel(self.title_text, classes="dialog-title")
            if self.help_text:
                yield Plain(self.help_text, classes="dialog-help")
            yield number_input(repr(float(self.initial)), id="number-input")
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    def on_mount(self) -> None:
        self.query_one(Input).focus()

    def accept(self) -> None:
        try:
            value = parse_number(self.query_one(Input).value)
        except ValueError as exc:
            self.show_error(str(exc))
            return
        if self.check is not None:
            error = self.check(value)
            if error:
                self.show_error(error)
                return
        self.dismiss(value)


class ChoiceDialog(Dialog):
    """A list of choices plus a free text input (a path); ``check(text)`` validates."""

    def __init__(
        self,
        title: str,
        choices: Sequence[str],
        placeholder: str,
        check: Check | None = None,
        value: str = "",
        help_text: str = "",
    ) -> None:
        super().__init__()
        self.title_text = title
        self.choices = list(choices)
        self.placeholder = placeholder
        self.check = check
        self.value = value
        self.help_text = help_text

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield PlainLabel(self.title_text, classes="dialog-title")
            if self.choices:
                yield OptionList(*(printable_line(c) for c in self.choices), id="choices", markup=False)
            yield Input(value=self.value, placeholder=self.placeholder, id="path-input")
            if self.help_text:
                yield Plain(self.help_text, classes="dialog-help")
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    def on_mount(self) -> None:
        if self.choices and not self.value:
            self.query_one(OptionList).focus()
        else:
            self.query_one(Input).focus()

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        self.accept(self.choices[event.option_index])

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.accept(event.value)

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "ok":
            self.accept(self.query_one(Input).value)
        else:
            self.dismiss(None)

    def accept(self, text: str) -> None:
        text = text.strip()
        if not text:
            self.show_error("enter a path" + (" or choose from the list" if self.choices else ""))
            return
        if self.check is not None:
            error = self.check(text)
            if error:
                self.show_error(error)
                return
        self.dismiss(text)


class ConfirmDialog(Dialog):
    """A question with buttons; dismisses with the chosen button's id (escape: None).

    As in every dialog, the confirming action comes first (the primary button)
    and the way out last. ``focus`` names the button focused at the start: the
    last, the way out, unless given (a choice that loses nothing, such as Restore,
    may be given); so enter alone never saves, discards, deletes or replaces."""

    def __init__(self, question: str, buttons: Sequence[tuple[str, str]], focus: str | None = None) -> None:
        super().__init__()
        self.question = question
        self.buttons = list(buttons)
        self.initial_focus = focus

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Plain(self.question, classes="dialog-title")
            with Horizontal(classes="dialog-buttons"):
                for k, (ident, label) in enumerate(self.buttons):
                    yield Button(label, id=ident, variant="primary" if k == 0 else "default")

    def on_mount(self) -> None:
        if self.initial_focus is not None:
            self.query_one(f"#{self.initial_focus}", Button).focus()
        else:
            self.query(Button).last().focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        self.dismiss(event.button.id)


# field kinds: how a maneuver field's text is read (see field_spec)
NUMBER, INTEGER, TEXT, NUMBERS, WORDS = "number", "integer", "text", "numbers", "words"


class FieldError(ValueError):
    """A field's text cannot be read; the message names the field."""
