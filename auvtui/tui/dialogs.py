"""Modal dialogs. Each validates through a callback that returns an error text
(or None) so the dialog stays open, with what the user typed, until the input
is accepted or the user cancels (escape)."""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from typing import Any, get_args, get_origin, get_type_hints

from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import (
    Button,
    Checkbox,
    Input,
    Label,
    OptionList,
    Select,
    SelectionList,
    Static,
)

from ..model.dynamics import DOFS, SURFACES, TERMS
from ..errors import InputError
from ..ident.identify import DESPIKE_MODES, REFINE_METHODS
from ..model.maneuvers import MANEUVER_TYPES, PITCH_FIRST, SIDES, Maneuver, VerticalZigzag
from ..sim.measurement import CHANNELS as MEASUREMENT_CHANNELS
from ..sim.measurement import (
    CHANNEL_VALUES_EXAMPLE,
    DEFAULT_OUTLIER_CHANNELS,
    MIN_RATE_HZ,
    PRESET_NAMES,
    PRESETS,
    channel_values_text,
    parse_channel_values,
    parse_latency,
)
from ..sessions.session import DERIVATIVE_METHODS, SOLVERS
from .state.workspace import parse_number
from .ticklist import TickBox, TickList
from .typeahead import OpensForKeys

Check = Callable[[Any], "str | None"]


class Dialog(OpensForKeys, ModalScreen):
    """Base: escape cancels (dismisses with None); an error line at the bottom;
    left / right move between the buttons."""

    BINDINGS = [Binding("escape", "cancel", "Cancel", id="dialog.cancel")]

    def on_key(self, event) -> None:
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
        error = self.query_one("#dialog-error", Static)
        error.update(text or "")
        error.set_class(bool(text), "-shown")
        if text:  # the error line takes rows from the fields: keep the focused one in view
            self.call_after_refresh(self._keep_focus_visible)

    def _keep_focus_visible(self) -> None:
        if self.focused is not None:
            self.focused.scroll_visible(animate=False)

    def error_line(self) -> Static:
        return Static("", id="dialog-error", classes="dialog-error", markup=False)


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
            yield Label(self.title_text, classes="dialog-title", markup=False)
            if self.help_text:
                yield Static(self.help_text, classes="dialog-help", markup=False)
            yield Input(value=repr(float(self.initial)), id="number-input")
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
    """A question with buttons; dismisses with the chosen button's id (escape: None).

    As in every dialog, the confirming action comes first (the primary button)
    and the way out last. ``focus`` names the button focused at the start (the
    first by default; give the safe one where the action loses data)."""

    def __init__(self, question: str, buttons: Sequence[tuple[str, str]], focus: str | None = None) -> None:
        super().__init__()
        self.question = question
        self.buttons = list(buttons)
        self.initial_focus = focus

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Static(self.question, classes="dialog-title", markup=False)
            with Horizontal(classes="dialog-buttons"):
                for k, (ident, label) in enumerate(self.buttons):
                    yield Button(label, id=ident, variant="primary" if k == 0 else "default")

    def on_mount(self) -> None:
        if self.initial_focus is not None:
            self.query_one(f"#{self.initial_focus}", Button).focus()
        else:
            self.query(Button).first().focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        event.stop()
        self.dismiss(event.button.id)


# ---- maneuvers -------------------------------------------------------------------

# field kinds: how a maneuver field's text is read (see field_spec)
NUMBER, INTEGER, TEXT, NUMBERS, WORDS = "number", "integer", "text", "numbers", "words"
PLANES = ("stern_plane", "bow_plane")
LIST_PLACEHOLDER = {
    NUMBERS: "comma-separated, e.g. 0, 10, 20",
    WORDS: "comma-separated, e.g. " + ", ".join(SURFACES[:2]),
}


class FieldError(ValueError):
    """A field's text cannot be read; the message names the field."""


@dataclass(frozen=True)
class FieldSpec:
    """How one maneuver field is edited: ``kind`` (see above), whether it may be
    left blank (``optional``), the allowed words of a choice, a placeholder."""

    name: str
    kind: str
    optional: bool
    default: Any
    choices: tuple[str, ...] = ()
    placeholder: str = ""


def _choices(cls: type[Maneuver], name: str) -> tuple[str, ...]:
    if name == "first":
        return PITCH_FIRST if issubclass(cls, VerticalZigzag) else SIDES
    if name == "side":
        return SIDES
    if name == "plane":
        return PLANES
    return ()


def field_spec(cls: type[Maneuver], f) -> FieldSpec:
    """The FieldSpec of dataclass field ``f`` of maneuver type ``cls``."""
    hint = get_type_hints(cls)[f.name]
    args = [a for a in get_args(hint) if a is not type(None)]
    optional = type(None) in get_args(hint)
    if optional and len(args) == 1:
        hint = args[0]
    default = (
        f.default
        if f.default is not MISSING
        else (f.default_factory() if f.default_factory is not MISSING else None)
    )
    if get_origin(hint) is tuple:
        kind = WORDS if get_args(hint)[0] is str else NUMBERS
        return FieldSpec(f.name, kind, True, default, placeholder=LIST_PLACEHOLDER[kind])
    if hint is int:
        return FieldSpec(f.name, INTEGER, optional, default, placeholder="a whole number")
    if hint is float:
        placeholder = "blank: same as amplitude_deg" if f.name == "switch_deg" else "a number"
        return FieldSpec(f.name, NUMBER, optional, default, placeholder=placeholder)
    choices = _choices(cls, f.name)
    placeholder = " or ".join(choices) if choices else ("optional label" if f.name == "name" else "")
    return FieldSpec(f.name, TEXT, optional, default, choices, placeholder)


def maneuver_fields(cls: type[Maneuver]) -> list[FieldSpec]:
    """The FieldSpec of every field of a maneuver type, ``name`` last."""
    out = [field_spec(cls, f) for f in fields(cls)]
    out.sort(key=lambda spec: spec.name == "name")
    return out


def field_text(value: Any) -> str:
    """How a maneuver field value is shown in its input (numbers at full precision)."""
    if value is None:
        return ""
    if isinstance(value, tuple):
        return ", ".join(field_text(v) for v in value)
    if isinstance(value, float):
        return f"{value:g}" if float(f"{value:g}") == value else repr(value)
    return str(value)


def _number(name: str, text: str, integer: bool) -> float | int:
    """A number from ``text`` (``float()`` syntax: 1e2, .5e2, -3); an integer field
    takes a whole float (1e3). FieldError otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise FieldError(f"{name}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise FieldError(f"{name}: {text!r} is not a finite number")
    if integer:
        if not value.is_integer():
            raise FieldError(f"{name}: {text!r} is not a whole number")
        return int(value)
    return value


def parse_field(spec: FieldSpec, text: str) -> Any:
    """The value for ``maneuver_from_dict`` from an input's text (None: leave the
    field out, i.e. its default); FieldError with a one-line message otherwise."""
    text = text.strip()
    if spec.kind in (NUMBERS, WORDS):
        if text.startswith("[") and text.endswith("]"):
            text = text[1:-1]
        items = [item for item in re.split(r"[\s,]+", text) if item]
        if spec.kind == WORDS:
            return tuple(items)
        return tuple(_number(f"{spec.name}[{k}]", item, False) for k, item in enumerate(items))
    if text == "":
        if spec.optional:
            return None
        raise FieldError(
            f"{spec.name}: a value is required" + (f" ({' or '.join(spec.choices)})" if spec.choices else "")
        )
    if spec.kind in (NUMBER, INTEGER):
        return _number(spec.name, text, spec.kind == INTEGER)
    return text


class FieldList(VerticalScroll):
    """The scrolling list of field rows: scrolls to the focused input, is itself
    no focus stop (a tab there would land on nothing visible)."""

    can_focus = False


def _words(spec: FieldSpec) -> tuple[str, ...]:
    """The words a list-of-words field picks from (the surfaces)."""
    return tuple(SURFACES) if spec.kind == WORDS else ()


class ManeuverDialog(FormDialog):
    """Add or edit a maneuver: type select, then one widget per field: a select
    for a choice (side, first, plane), a selection list for the surfaces, an
    input for numbers and lists of numbers.

    A new type starts from its own defaults; what the user typed into a field the
    new type also has (same kind of value, a choice the new type allows) is kept.
    ``check(data)`` gets the dict for ``maneuver_from_dict`` and returns an
    error text (the dialog stays open) or None (the dialog closes with the dict)."""

    def __init__(self, title: str, maneuver: Maneuver | None, check: Check) -> None:
        super().__init__()
        self.title_text = title
        self.maneuver = maneuver
        self.kind = maneuver.type if maneuver is not None else "zigzag"
        self.check = check
        self._typed: dict[str, dict[str, str]] = {}
        self._specs: dict[str, FieldSpec] = {}
        self._shown: dict[str, str] = {}  # field -> the text it started with in this type

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog dialog-wide"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            with Horizontal(classes="field-row"):
                yield Label("type", classes="field-label")
                yield Select(
                    [(k, k) for k in MANEUVER_TYPES],
                    value=self.kind,
                    allow_blank=False,
                    id="maneuver-type",
                    compact=True,
                )
            yield FieldList(id="maneuver-fields")
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    async def on_mount(self) -> None:
        await self.build_fields()
        self.query_one("#maneuver-type", Select).focus()

    def current_texts(self) -> dict[str, str]:
        out: dict[str, str] = {}
        for name in self._specs:
            widgets = self.query(f"#field-{name}")
            if not widgets:
                continue
            widget = widgets.first()
            if isinstance(widget, Input):
                out[name] = widget.value
            elif isinstance(widget, Select):
                out[name] = "" if widget.value is Select.BLANK else str(widget.value)
            elif isinstance(widget, SelectionList):
                out[name] = ", ".join(str(v) for v in widget.selected)
        return out

    def _widget(self, spec: FieldSpec, text: str):
        ident = f"field-{spec.name}"
        if spec.choices:
            value = text.strip() if text.strip() in spec.choices else spec.choices[0]
            return Select(
                [(c, c) for c in spec.choices],
                value=value,
                allow_blank=False,
                id=ident,
                name=spec.name,
                compact=True,
            )
        words = _words(spec)
        if words:
            chosen = {w for w in re.split(r"[\s,]+", text) if w}
            return TickList(*[(w, w, w in chosen) for w in words], id=ident, name=spec.name, compact=True)
        return Input(value=text, name=spec.name, id=ident, placeholder=spec.placeholder, compact=True)

    async def build_fields(self, carried: dict[str, tuple[FieldSpec, str]] | None = None) -> None:
        """One row per field of the current type. ``carried``: name -> (spec, text)
        of the fields the user changed in the type switched from."""
        box = self.query_one("#maneuver-fields", FieldList)
        await box.remove_children()
        cls = MANEUVER_TYPES[self.kind]
        typed = self._typed.get(self.kind, {})
        source = self.maneuver if self.maneuver is not None and self.maneuver.type == self.kind else None
        carried = carried or {}
        rows = []
        self._specs = {}
        self._shown = {}
        for spec in maneuver_fields(cls):
            self._specs[spec.name] = spec
            start = field_text(getattr(source, spec.name) if source is not None else spec.default)
            self._shown[spec.name] = start
            old = carried.get(spec.name)
            if spec.name in typed:
                text = typed[spec.name]
            elif (
                old is not None
                and old[0].kind == spec.kind
                and (not spec.choices or old[1].strip() in spec.choices)
            ):
                text = old[1]
            else:
                text = start
            widget = self._widget(spec, text)
            tall = isinstance(widget, SelectionList)
            rows.append(
                Horizontal(
                    Label(spec.name, classes="field-label"),
                    widget,
                    classes="field-row" + (" -tall" if tall else ""),
                )
            )
        await box.mount_all(rows)

    async def on_select_changed(self, event: Select.Changed) -> None:
        if event.select.id != "maneuver-type":
            return
        event.stop()
        if event.value == self.kind or event.value is Select.BLANK:
            return
        texts = self.current_texts()
        self._typed[self.kind] = texts
        # carry only what the user changed: the old type's defaults are not the new one's
        carried = {
            name: (self._specs[name], text)
            for name, text in texts.items()
            if name in self._specs and text.strip() != self._shown.get(name, "").strip()
        }
        self.kind = str(event.value)
        self.show_error(None)
        await self.build_fields(carried)

    def data(self) -> dict[str, Any]:
        """The dict for ``maneuver_from_dict``; FieldError on a field it cannot read."""
        out: dict[str, Any] = {"type": self.kind}
        specs = {spec.name: spec for spec in maneuver_fields(MANEUVER_TYPES[self.kind])}
        for name, text in self.current_texts().items():
            value = parse_field(specs[name], text)
            if value is None:
                continue
            out[name] = value
        return out

    def accept(self) -> None:
        try:
            data = self.data()
        except FieldError as exc:
            self.show_error(str(exc))
            return
        error = self.check(data)
        if error:
            self.show_error(error)
            return
        self.dismiss(data)


# ---- settings forms ---------------------------------------------------------------------


@dataclass(frozen=True)
class Setting:
    """One field of a :class:`SettingsDialog`: ``kind`` number / integer / text /
    choice / flag / multi (a subset of ``choices``) / channels (a per-channel mapping
    of the measurement model typed ``r 0.001, psi 0.01``, blank: none) / latency (one
    delay in s or a channels mapping) / heading (a line of text between groups of
    fields, no value); ``optional``: blank allowed (a number left blank is None, e.g.
    the solver's default C). The name of a channels or latency setting is its
    ``measurement`` key (the errors name ``measurement.<name>.<channel>``)."""

    name: str
    label: str
    kind: str
    value: Any
    choices: tuple[str, ...] = ()
    optional: bool = False
    help: str = ""
    #: (name of a choice setting, its value -> this field's help): the help follows that choice
    help_follows: tuple[str, Callable[[str], str]] | None = None


def _flag_label(on: bool) -> str:
    return "on" if on else "off"


def setting_text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return field_text(value)
    if isinstance(value, Mapping):
        return channel_values_text(value)
    return str(value)


def read_setting(s: Setting, text: str) -> Any:
    """The value of a typed setting (number / integer / text / channels / latency) from
    its text; FieldError naming the field it cannot read (the channel names and limits
    are checked where the value is applied, by the measurement model)."""
    text = text.strip()
    if s.kind == "text":
        return text
    if s.kind in ("channels", "latency"):
        where = f"measurement.{s.name}"
        try:
            return parse_latency(text, where) if s.kind == "latency" else parse_channel_values(text, where)
        except InputError as exc:
            raise FieldError(str(exc)) from None
    if text == "":
        if not s.optional:
            raise FieldError(f"{s.label}: a value is required")
        return None
    return _number(s.label, text, s.kind == "integer")


class SettingsDialog(FormDialog):
    """A form of settings. OK (or enter) reads every field and calls
    ``check(values)`` (name -> value); an error text keeps the dialog open, with
    what was typed, naming the field; escape leaves everything as it was."""

    def __init__(self, title: str, settings: Sequence[Setting], check: Check, help_text: str = "") -> None:
        super().__init__()
        self.title_text = title
        self.settings = list(settings)
        self.check = check
        self.help_text = help_text

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog dialog-wide"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            if self.help_text:
                yield Static(self.help_text, classes="dialog-help", markup=False)
            with FieldList(id="settings-fields"):
                for s in self.settings:
                    if s.kind == "heading":
                        yield Static(s.label, classes="field-heading", markup=False)
                        continue
                    tall = s.kind == "multi"
                    with Horizontal(classes="field-row" + (" -tall" if tall else "")):
                        yield Label(s.label, classes="field-label")
                        yield self._widget(s)
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    def _widget(self, s: Setting):
        ident = f"setting-{s.name}"
        if s.kind == "choice":
            return Select(
                [(c, c) for c in s.choices], value=s.value, allow_blank=False, id=ident, compact=True
            )
        if s.kind == "flag":
            return TickBox(_flag_label(bool(s.value)), value=bool(s.value), id=ident, compact=True)
        if s.kind == "multi":
            chosen = set(s.value or ())
            return TickList(*[(c, c, c in chosen) for c in s.choices], id=ident, compact=True)
        placeholder = s.help or ("blank: default" if s.optional else "")
        return Input(value=setting_text(s.value), id=ident, placeholder=placeholder, compact=True)

    def on_checkbox_changed(self, event: Checkbox.Changed) -> None:
        event.checkbox.label = _flag_label(event.value)  # the word says the state, not only the colour

    def on_select_changed(self, event: Select.Changed) -> None:
        """A choice another field's help follows (the preset: what a blank noise field gives)."""
        name = (event.select.id or "").removeprefix("setting-")
        for s in self.settings:
            if s.help_follows is not None and s.help_follows[0] == name and event.value is not Select.BLANK:
                self.query_one(f"#setting-{s.name}", Input).placeholder = s.help_follows[1](str(event.value))

    def on_mount(self) -> None:
        first = self.query(
            "#settings-fields Input, #settings-fields Select, "
            "#settings-fields Checkbox, #settings-fields SelectionList"
        )
        if first:
            first.first().focus()

    def values(self) -> dict[str, Any]:
        """name -> value; FieldError naming the field it cannot read."""
        out: dict[str, Any] = {}
        for s in self.settings:
            if s.kind == "heading":
                continue
            widget = self.query_one(f"#setting-{s.name}")
            if s.kind == "choice":
                out[s.name] = str(widget.value)  # type: ignore[attr-defined]
            elif s.kind == "flag":
                out[s.name] = bool(widget.value)  # type: ignore[attr-defined]
            elif s.kind == "multi":
                out[s.name] = tuple(c for c in s.choices if c in widget.selected)  # type: ignore
            else:
                out[s.name] = read_setting(s, widget.value)  # type: ignore[attr-defined]
        return out

    def accept(self) -> None:
        try:
            values = self.values()
        except FieldError as exc:
            self.show_error(str(exc))
            return
        error = self.check(values)
        if error:
            self.show_error(error)
            return
        self.dismiss(values)


# ---- the session's settings as forms ----------------------------------------------------

KNOT = 1852.0 / 3600.0


def shown_speed_kn(session) -> float:
    """The speed as the session form shows it (knots)."""
    return session.speed_kn if session.speed_kn is not None else session.speed / KNOT


def session_settings(session) -> list[Setting]:
    """The session form: speed, dt, seed, name, description, then every setting of the
    measurement model (preset, logging rate, latency (one delay or per channel), bias,
    drift, quantization, outliers, white noise per channel over the preset)."""
    m = session.measurement
    o = m.outliers
    out = [
        Setting("speed_kn", "speed kn", "number", shown_speed_kn(session)),
        Setting("dt", "dt s", "number", session.dt),
        Setting("seed", "noise seed", "integer", session.seed),
        Setting("name", "name", "text", session.name),
        Setting("description", "description", "text", session.description),
        Setting("heading-measurement", "measurement: what the sensors log", "heading", None),
        Setting("preset", "noise preset", "choice", m.preset, PRESET_NAMES),
        Setting(
            "rate_hz",
            "log rate Hz",
            "number",
            m.rate_hz,
            optional=True,
            help=f"blank: the simulation rate 1/dt; {MIN_RATE_HZ:g} Hz or more",
        ),
        Setting(
            "latency_s",
            "latency s",
            "latency",
            m.latency_s,
            help="s: one delay, or per channel r 0.05, psi 0.1; 0: none",
        ),
        Setting(
            "bias", "bias", "channels", m.bias, help=f"offset, SI: e.g. {CHANNEL_VALUES_EXAMPLE}; blank: none"
        ),
        Setting(
            "drift",
            "drift",
            "channels",
            m.drift,
            help="std after 1 s, SI: e.g. psi 1e-4; blank: none",
        ),
        Setting(
            "quantization",
            "quantization",
            "channels",
            m.quantization,
            help="step (LSB), SI: e.g. psi 0.0017; blank: none",
        ),
        Setting(
            "outlier_fraction",
            "outliers frac.",
            "number",
            None if o is None else o.fraction,
            optional=True,
            help="blank: no outliers; e.g. 0.01 (1 % of samples)",
        ),
        Setting(
            "outlier_size",
            "outlier size",
            "number",
            None if o is None else o.size,
            optional=True,
            help="x the channel's signal std; blank: 10",
        ),
        Setting(
            "outlier_channels",
            "outlier chans",
            "multi",
            DEFAULT_OUTLIER_CHANNELS if o is None else o.channels,
            MEASUREMENT_CHANNELS,
        ),
        Setting("heading-noise", "white noise per channel (SI std. dev.) over the preset", "heading", None),
    ]
    out += [
        Setting(
            f"noise-{ch}",
            f"noise {ch}",
            "number",
            m.noise.get(ch),
            optional=True,
            help=preset_help(ch)(m.preset),
            help_follows=("preset", preset_help(ch)),
        )
        for ch in MEASUREMENT_CHANNELS
    ]
    return out


def preset_help(channel: str) -> Callable[[str], str]:
    """The help of a white-noise field under preset ``name``: what a blank gives."""
    return lambda name: f"blank: the preset's ({PRESETS[name][channel]:g})"


def identification_settings(ident, with_sensitivity: bool, monte_carlo: int) -> list[Setting]:
    """The identification form: every field of the ``identification:`` block, plus the two
    run options (sensitivity, Monte Carlo seeds) that are not saved in the session."""
    terms = tuple(t.name for t in TERMS)
    return [
        Setting("solver", "solver", "choice", ident.solver, SOLVERS),
        Setting("derivatives", "derivatives", "choice", ident.derivatives, DERIVATIVE_METHODS),
        Setting(
            "savgol_window_s",
            "savgol win. s",
            "number",
            ident.savgol_window_s,
            optional=True,
            help="blank: from the sample rate",
        ),
        Setting("savgol_order", "savgol order", "integer", ident.savgol_order),
        Setting("refine", "refine", "choice", ident.refine, REFINE_METHODS),
        Setting("C", "C", "number", ident.C, optional=True, help="blank: the solver's default"),
        Setting(
            "epsilon",
            "epsilon",
            "number",
            ident.epsilon,
            optional=True,
            help="blank: default; fraction of rms",
        ),
        Setting("ridge_alpha", "ridge alpha", "number", ident.ridge_alpha),
        Setting("dofs", "DOFs", "multi", ident.dofs, tuple(DOFS)),
        Setting("terms", "terms", "multi", ident.selected_terms, terms),
        Setting("constant_terms", "const. terms", "flag", ident.constant_terms),
        Setting("share_threshold_pct", "share thr. %", "number", ident.share_threshold_pct),
        Setting("vif_threshold", "VIF threshold", "number", ident.vif_threshold),
        Setting(
            "interval_pct",
            "interval %",
            "number",
            ident.interval_pct,
            help="flagged identifiable: 95 % interval within +- this % of the value",
        ),
        Setting("despike", "despike", "choice", ident.despike, DESPIKE_MODES),
        Setting("despike_window", "despike window", "integer", ident.despike_window, help="odd, samples"),
        Setting("despike_threshold", "despike thr.", "number", ident.despike_threshold, help="scaled MADs"),
        Setting("heading-run", "run options (not saved in the session file)", "heading", None),
        Setting("sensitivity", "sensitivity", "flag", with_sensitivity),
        Setting(
            "monte_carlo",
            "Monte Carlo N",
            "integer",
            monte_carlo,
            help="0: off; 2..1000 noise seeds (refine output-error or auto)",
        ),
    ]


# ---- log entries ------------------------------------------------------------------------

AUTO_FORMAT = "auto"
LOG_ROLES = ("training", "validation")


def parse_mapping(label: str, text: str, numbers: bool = False) -> dict[str, Any]:
    """``r=yaw_rate, psi=heading`` (or ``r: yaw_rate``) as a dict; blank is empty. A
    FieldError names the field and the entry it cannot read."""
    out: dict[str, Any] = {}
    text = text.strip().strip("{}")
    for k, item in enumerate(part.strip() for part in text.split(",")):
        if not item:
            continue
        sep = "=" if "=" in item else ":"
        key, _, value = item.partition(sep)
        key, value = key.strip(), value.strip()
        if not key or not value:
            raise FieldError(f"{label}: entry {k + 1} {item!r} is not channel=value (e.g. r=yaw_rate)")
        out[key] = _number(f"{label}.{key}", value, False) if numbers else value
    return out


def mapping_text(value: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={field_text(v)}" for k, v in value.items())


class LogDialog(FormDialog):
    """Add or edit a ``log`` entry: the file (required), the format (auto: from the
    extension), the list it goes to (training / validation), and the options of a
    session's log entry (label, window, grid step, column names, units, scale, the
    .mat variable). On enter ``read(data)`` reads the file in a thread (the dialog says
    so and takes no second enter meanwhile) and returns (entry, error); a refused file
    shows the reader's one-line error and the dialog stays open; else ``put(entry, role)``
    (on the UI thread) returns an error text or None, and the dialog closes."""

    def __init__(
        self,
        title: str,
        entry: Any,
        role: str,
        read: Callable[[dict], tuple[Any, str | None]],
        put: Callable[[Any, str], str | None],
    ) -> None:
        super().__init__()
        self.title_text = title
        self.entry = entry
        self.role = role
        self.read = read
        self.put = put
        self.reading = False

    def compose(self) -> ComposeResult:
        from ..logs import FORMATS

        e = self.entry

        def text(name: str) -> str:
            return "" if e is None else field_text(getattr(e, name))

        rows = [
            (
                "file",
                Input(text("file"), id="log-file", placeholder="path of a .csv, .mat or bag", compact=True),
            ),
            (
                "format",
                Select(
                    [(f, f) for f in (AUTO_FORMAT, *FORMATS)],
                    value=(e.format if e is not None and e.format else AUTO_FORMAT),
                    allow_blank=False,
                    id="log-format",
                    compact=True,
                ),
            ),
            (
                "list",
                Select(
                    [(r, r) for r in LOG_ROLES],
                    value=self.role,
                    allow_blank=False,
                    id="log-role",
                    compact=True,
                ),
            ),
            ("label", Input(text("name"), id="log-label", placeholder="blank: the file name", compact=True)),
            (
                "start_s",
                Input(text("start_s"), id="log-start_s", placeholder="blank: the start", compact=True),
            ),
            ("end_s", Input(text("end_s"), id="log-end_s", placeholder="blank: the end", compact=True)),
            (
                "dt",
                Input(text("dt"), id="log-dt", placeholder="blank: the log's median interval", compact=True),
            ),
            (
                "columns",
                Input(
                    "" if e is None else mapping_text(e.columns),
                    id="log-columns",
                    placeholder="channel=column, e.g. r=yaw_rate",
                    compact=True,
                ),
            ),
            (
                "units",
                Input(
                    "" if e is None else mapping_text(e.units),
                    id="log-units",
                    placeholder="channel=unit, e.g. psi=deg, r=deg/s",
                    compact=True,
                ),
            ),
            (
                "scale",
                Input(
                    "" if e is None else mapping_text(e.scale),
                    id="log-scale",
                    placeholder="channel=factor, e.g. dr=-1",
                    compact=True,
                ),
            ),
            (
                "variable",
                Input(text("variable"), id="log-variable", placeholder=".mat only: the matrix", compact=True),
            ),
        ]
        with Vertical(classes="dialog dialog-wide"):
            yield Label(self.title_text, classes="dialog-title", markup=False)
            yield Static(
                "the file is read on enter: a file the reader refuses is not added (its "
                "error shows here); a relative path is from the session file's folder "
                "(no file yet: the current folder)",
                classes="dialog-help",
                markup=False,
            )
            with FieldList(id="log-fields"):
                for label, widget in rows:
                    with Horizontal(classes="field-row"):
                        yield Label(label, classes="field-label")
                        yield widget
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    def on_mount(self) -> None:
        self.query_one("#log-file", Input).focus()

    def data(self) -> tuple[dict[str, Any], str]:
        """The ``type: log`` mapping and the list it goes to; FieldError naming the field."""

        def value(name: str) -> str:
            return self.query_one(f"#log-{name}", Input).value.strip()

        out: dict[str, Any] = {"type": "log"}
        if not value("file"):
            raise FieldError("file: a path is required")
        out["file"] = value("file")
        fmt = str(self.query_one("#log-format", Select).value)
        if fmt != AUTO_FORMAT:
            out["format"] = fmt
        if value("label"):
            out["label"] = value("label")
        for name in ("start_s", "end_s", "dt"):
            if value(name):
                out[name] = _number(name, value(name), False)
        for name in ("columns", "units", "scale"):
            mapping = parse_mapping(name, value(name), numbers=name == "scale")
            if mapping:
                out[name] = mapping
        if value("variable"):
            out["variable"] = value("variable")
        return out, str(self.query_one("#log-role", Select).value)

    def accept(self) -> None:
        if self.reading:
            return
        try:
            data, role = self.data()
        except FieldError as exc:
            self.show_error(str(exc))
            return
        self.reading = True
        self.show_error(f"reading {data['file']} ...")
        self.read_worker(data, role)

    @work(thread=True, exclusive=True, exit_on_error=False, group="log-read")
    def read_worker(self, data: dict, role: str) -> None:
        try:
            entry, error = self.read(data)
        except Exception as exc:  # noqa: BLE001 - shown in the dialog, never a traceback
            entry, error = None, f"{type(exc).__name__}: {exc}"
        self.app.call_from_thread(self.read_done, data, role, entry, error)

    def read_done(self, data: dict, role: str, entry: Any, error: str | None) -> None:
        self.reading = False
        if error is None:
            error = self.put(entry, role)
        if error:
            self.show_error(error)
            return
        self.dismiss((data, role))
