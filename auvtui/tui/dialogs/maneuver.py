"""The maneuver form: one field per maneuver parameter, read from the maneuver's own
dataclass fields, each refused value named in the error line."""

from __future__ import annotations

import math
import re
from dataclasses import MISSING, dataclass, fields
from typing import TYPE_CHECKING, Any, get_args, get_origin, get_type_hints

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.widgets import (
    Button,
    Input,
    Select,
    SelectionList,
)

from ...model.dynamics import SURFACES
from ...model.maneuvers import (
    MANEUVER_TYPES,
    PITCH_FIRST,
    SIDES,
    STEP_FIRST,
    Maneuver,
    Step3211,
    VerticalZigzag,
)
from ..plain import PlainLabel
from ..ticklist import TickList
from .base import (
    INTEGER,
    NUMBER,
    NUMBER_CHARS,
    NUMBER_LIST_CHARS,
    NUMBERS,
    TEXT,
    WORDS,
    Check,
    FieldError,
    FormDialog,
)

if TYPE_CHECKING:  # pragma: no cover
    import dataclasses

    from textual.widget import Widget

PLANES = ("stern_plane", "bow_plane")


LIST_PLACEHOLDER = {
    NUMBERS: "comma-separated, e.g. 0, 10, 20",
    WORDS: "comma-separated, e.g. " + ", ".join(SURFACES[:2]),
}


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


def choices_of(cls: type[Maneuver], name: str) -> tuple[str, ...]:
    if name == "first":
        if issubclass(cls, Step3211):
            return STEP_FIRST
        return PITCH_FIRST if issubclass(cls, VerticalZigzag) else SIDES
    if name == "surface":
        return tuple(SURFACES)
    if name == "side":
        return SIDES
    if name == "plane":
        return PLANES
    return ()


def field_spec(cls: type[Maneuver], f: dataclasses.Field) -> FieldSpec:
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
    choices = choices_of(cls, f.name)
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


def parse_number_field(name: str, text: str, integer: bool) -> float | int:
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
        return tuple(parse_number_field(f"{spec.name}[{k}]", item, False) for k, item in enumerate(items))
    if text == "":
        if spec.optional:
            return None
        raise FieldError(
            f"{spec.name}: a value is required" + (f" ({' or '.join(spec.choices)})" if spec.choices else "")
        )
    if spec.kind in (NUMBER, INTEGER):
        return parse_number_field(spec.name, text, spec.kind == INTEGER)
    return text


class FieldList(VerticalScroll):
    """The scrolling list of field rows: scrolls to the focused input, is itself
    no focus stop (a tab there would land on nothing visible). When it shrinks (an
    error line shows below it) the focused field is kept in view."""

    can_focus = False

    def on_resize(self) -> None:
        focused = self.screen.focused
        if focused is not None and self in focused.ancestors:
            self.call_after_refresh(focused.scroll_visible, animate=False)


def words_of(spec: FieldSpec) -> tuple[str, ...]:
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
            yield PlainLabel(self.title_text, classes="dialog-title")
            with Horizontal(classes="field-row"):
                yield PlainLabel("type", classes="field-label")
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

    def _widget(self, spec: FieldSpec, text: str) -> Widget:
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
        words = words_of(spec)
        if words:
            chosen = {w for w in re.split(r"[\s,]+", text) if w}
            return TickList(*[(w, w, w in chosen) for w in words], id=ident, name=spec.name, compact=True)
        restrict = {NUMBER: NUMBER_CHARS, INTEGER: NUMBER_CHARS, NUMBERS: NUMBER_LIST_CHARS}.get(spec.kind)
        return Input(
            value=text,
            name=spec.name,
            id=ident,
            placeholder=spec.placeholder,
            compact=True,
            restrict=restrict,
        )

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
                    PlainLabel(spec.name, classes="field-label"),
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
