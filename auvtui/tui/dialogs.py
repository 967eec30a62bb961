"""Modal dialogs. Each validates through a callback that returns an error text
(or None) so the dialog stays open, with what the user typed, until the input
is accepted or the user cancels (escape)."""

from __future__ import annotations

import math
from dataclasses import MISSING, fields
from typing import Any, Callable, Sequence

import yaml
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, OptionList, Select, Static

from ..maneuvers import MANEUVER_TYPES, Maneuver

Check = Callable[[Any], "str | None"]


class Dialog(ModalScreen):
    """Base: escape cancels (dismisses with None); an error line at the bottom."""

    BINDINGS = [Binding("escape", "cancel", "Cancel", id="dialog.cancel")]

    def action_cancel(self) -> None:
        self.dismiss(None)

    def show_error(self, text: str | None) -> None:
        error = self.query_one("#dialog-error", Static)
        error.update(text or "")
        error.set_class(bool(text), "-shown")

    def error_line(self) -> Static:
        return Static("", id="dialog-error", classes="dialog-error", markup=False)


def parse_number(text: str) -> float:
    """A finite real number from user text; ValueError with a one-line message otherwise."""
    stripped = text.strip()
    if not stripped:
        raise ValueError("enter a number")
    try:
        value = float(stripped)
    except ValueError:
        raise ValueError(f"{stripped!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{stripped!r} is not a finite number")
    return value


class NumberDialog(Dialog):
    """Edit one number. ``check(value)`` returns an error text or None."""

    def __init__(self, title: str, value: float, check: Check | None = None,
                 help_text: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.initial = value
        self.check = check
        self.help_text = help_text

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            if self.help_text:
                yield Static(self.help_text, classes="dialog-help", markup=False)
            yield Input(value=f"{self.initial:.6g}", id="number-input")
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    def on_mount(self) -> None:
        self.query_one(Input).focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.accept()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "ok":
            self.accept()
        else:
            self.dismiss(None)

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

    def __init__(self, title: str, choices: Sequence[str], placeholder: str,
                 check: Check | None = None, value: str = "", help_text: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.choices = list(choices)
        self.placeholder = placeholder
        self.check = check
        self.value = value
        self.help_text = help_text

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            if self.choices:
                yield OptionList(*self.choices, id="choices")
            yield Input(value=self.value, placeholder=self.placeholder, id="path-input")
            if self.help_text:
                yield Static(self.help_text, classes="dialog-help", markup=False)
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
    """A question with buttons; dismisses with the chosen button's id (escape: None)."""

    def __init__(self, question: str, buttons: Sequence[tuple[str, str]]) -> None:
        super().__init__()
        self.question = question
        self.buttons = list(buttons)

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Static(self.question, classes="dialog-title", markup=False)
            with Horizontal(classes="dialog-buttons"):
                for k, (ident, label) in enumerate(self.buttons):
                    yield Button(label, id=ident, variant="primary" if k == 0 else "default")

    def on_mount(self) -> None:
        self.query(Button).first().focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        self.dismiss(event.button.id)


# ---- maneuvers -------------------------------------------------------------------

TEXT_FIELDS = ("name", "first", "side", "plane")


def field_text(value: Any) -> str:
    """How a maneuver field value is shown in its input."""
    if value is None:
        return ""
    if isinstance(value, tuple):
        return ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def parse_field(name: str, default: Any, text: str) -> Any:
    """The value for ``maneuver_from_dict`` from an input's text."""
    text = text.strip()
    if name in TEXT_FIELDS:
        return text or None
    if text == "":
        return None
    if isinstance(default, tuple):
        body = text if text.startswith("[") else f"[{text}]"
        try:
            value = yaml.safe_load(body)
        except yaml.YAMLError:
            return text
        return value
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


def maneuver_fields(cls: type[Maneuver]) -> list[tuple[str, Any]]:
    """(name, default) of every field of a maneuver type, ``name`` last."""
    out = []
    for f in fields(cls):
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else None)  # type: ignore[misc]
        out.append((f.name, default))
    out.sort(key=lambda item: item[0] == "name")
    return out


class ManeuverDialog(Dialog):
    """Add or edit a maneuver: type select, then one input per field.

    ``check(data)`` gets the dict for ``maneuver_from_dict`` and returns an
    error text (the dialog stays open) or None (the dialog closes with the dict)."""

    def __init__(self, title: str, maneuver: Maneuver | None, check: Check) -> None:
        super().__init__()
        self.title_text = title
        self.maneuver = maneuver
        self.kind = maneuver.type if maneuver is not None else "zigzag"
        self.check = check
        self._typed: dict[str, dict[str, str]] = {}

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog dialog-wide"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            yield Select([(k, k) for k in MANEUVER_TYPES], value=self.kind, allow_blank=False,
                         id="maneuver-type", compact=True)
            yield VerticalScroll(id="maneuver-fields")
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    async def on_mount(self) -> None:
        await self.build_fields()
        self.query_one("#maneuver-type", Select).focus()

    def current_texts(self) -> dict[str, str]:
        return {inp.name: inp.value for inp in self.query("#maneuver-fields Input").results(Input)
                if inp.name}

    async def build_fields(self) -> None:
        box = self.query_one("#maneuver-fields", VerticalScroll)
        await box.remove_children()
        cls = MANEUVER_TYPES[self.kind]
        typed = self._typed.get(self.kind, {})
        source = self.maneuver if self.maneuver is not None and self.maneuver.type == self.kind else None
        rows = []
        for name, default in maneuver_fields(cls):
            if name in typed:
                text = typed[name]
            else:
                text = field_text(getattr(source, name) if source is not None else default)
            rows.append(Horizontal(Label(name, classes="field-label"),
                                   Input(value=text, name=name, id=f"field-{name}", compact=True),
                                   classes="field-row"))
        await box.mount_all(rows)

    async def on_select_changed(self, event: Select.Changed) -> None:
        event.stop()
        if event.value == self.kind or event.value is Select.BLANK:
            return
        self._typed[self.kind] = self.current_texts()
        self.kind = str(event.value)
        self.show_error(None)
        await self.build_fields()

    def data(self) -> dict[str, Any]:
        cls = MANEUVER_TYPES[self.kind]
        defaults = dict(maneuver_fields(cls))
        out: dict[str, Any] = {"type": self.kind}
        for name, text in self.current_texts().items():
            value = parse_field(name, defaults.get(name), text)
            if value is None and name == "name":
                continue
            out[name] = value
        return out

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        self.accept()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        if event.button.id == "ok":
            self.accept()
        else:
            self.dismiss(None)

    def accept(self) -> None:
        data = self.data()
        error = self.check(data)
        if error:
            self.show_error(error)
            return
        self.dismiss(data)
