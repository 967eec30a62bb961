"""The settings forms of the session and of the identification: one row per setting
(number, choice, flag, per-channel values, ticks)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import (
    Button,
    Checkbox,
    Input,
    Select,
)

from ...errors import InputError
from ...fields import Field, table
from ...ident.options import IDENTIFICATION_FIELDS, IDENTIFICATION_FORM
from ...sessions.session import SESSION_FIELDS
from ...sim.measurement import CHANNELS as MEASUREMENT_CHANNELS
from ...sim.measurement import (
    DEFAULT_OUTLIER_CHANNELS,
    MEASUREMENT_FIELDS,
    OUTLIER_FIELDS,
    PRESETS,
    channel_values_text,
    parse_channel_values,
    parse_latency,
)
from ...units import KNOT, knots  # noqa: F401 - KNOT: kept importable from here
from ..plain import Plain, PlainLabel
from ..ticklist import TickBox, TickList
from .base import NUMBER_CHARS, Check, FieldError, FormDialog
from .maneuver import FieldList, field_text, parse_number_field

if TYPE_CHECKING:  # pragma: no cover
    from textual.widget import Widget

    from ...sessions.session import IdentificationSettings, Session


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


def flag_label(on: bool) -> str:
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
    return parse_number_field(s.label, text, s.kind == "integer")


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
            yield PlainLabel(self.title_text, classes="dialog-title")
            if self.help_text:
                yield Plain(self.help_text, classes="dialog-help")
            with FieldList(id="settings-fields"):
                for s in self.settings:
                    if s.kind == "heading":
                        yield Plain(s.label, classes="field-heading")
                        continue
                    tall = s.kind == "multi"
                    with Horizontal(classes="field-row" + (" -tall" if tall else "")):
                        yield PlainLabel(s.label, classes="field-label")
                        yield self._widget(s)
            yield self.error_line()
            with Horizontal(classes="dialog-buttons"):
                yield Button("OK", id="ok", variant="primary")
                yield Button("Cancel", id="cancel")

    def _widget(self, s: Setting) -> Widget:
        ident = f"setting-{s.name}"
        if s.kind == "choice":
            return Select(
                [(c, c) for c in s.choices], value=s.value, allow_blank=False, id=ident, compact=True
            )
        if s.kind == "flag":
            return TickBox(flag_label(bool(s.value)), value=bool(s.value), id=ident, compact=True)
        if s.kind == "multi":
            chosen = set(s.value or ())
            return TickList(*[(c, c, c in chosen) for c in s.choices], id=ident, compact=True)
        placeholder = s.help or ("blank: default" if s.optional else "")
        restrict = NUMBER_CHARS if s.kind in ("number", "integer") else None
        return Input(
            value=setting_text(s.value), id=ident, placeholder=placeholder, compact=True, restrict=restrict
        )

    def on_checkbox_changed(self, event: Checkbox.Changed) -> None:
        event.checkbox.label = flag_label(event.value)  # the word says the state, not only the colour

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


def shown_speed_kn(session: Session) -> float:
    """The speed as the session form shows it (knots)."""
    return session.speed_kn if session.speed_kn is not None else knots(session.speed)


def row(f: Field, value: Any, *, name: str | None = None, optional: bool | None = None) -> Setting:
    """The form row of table field ``f`` (its label, kind, choices and hint) showing ``value``;
    ``name`` when the row is not the field's own key, ``optional``: blank allowed, when that
    is not the field's null."""
    return Setting(
        name or f.name,
        f.label,
        f.form_kind,
        value,
        f.choices,
        f.nullable if optional is None else optional,
        f.hint,
    )


def session_settings(session: Session) -> list[Setting]:
    """The session form: speed, dt, seed, name, description, then every setting of the
    measurement model (preset, logging rate, latency (one delay or per channel), bias,
    drift, quantization, outliers, white noise per channel over the preset). Each row
    is a field of :data:`SESSION_FIELDS`, :data:`MEASUREMENT_FIELDS` or :data:`OUTLIER_FIELDS`."""
    top, meas, outl = table(SESSION_FIELDS), table(MEASUREMENT_FIELDS), table(OUTLIER_FIELDS)
    m = session.measurement
    o = m.outliers
    out = [
        row(top["speed_kn"], shown_speed_kn(session), optional=False),
        row(top["dt"], session.dt),
        row(top["seed"], session.seed),
        row(top["name"], session.name),
        row(top["description"], session.description),
        Setting("heading-measurement", "measurement: what the sensors log", "heading", None),
        row(meas["preset"], m.preset),
        row(meas["rate_hz"], m.rate_hz),
        row(meas["latency_s"], m.latency_s),
        row(meas["bias"], m.bias),
        row(meas["drift"], m.drift),
        row(meas["quantization"], m.quantization),
        # blank fraction: no outliers (the file's null outliers)
        row(outl["fraction"], None if o is None else o.fraction, name="outlier_fraction", optional=True),
        row(outl["size"], None if o is None else o.size, name="outlier_size", optional=True),
        row(outl["channels"], DEFAULT_OUTLIER_CHANNELS if o is None else o.channels, name="outlier_channels"),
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


#: the identification form's rows, in the form's order (each a field of IDENTIFICATION_FIELDS)


def identification_settings(
    ident: IdentificationSettings, with_sensitivity: bool, monte_carlo: int
) -> list[Setting]:
    """The identification form: every field of the ``identification:`` block
    (:data:`IDENTIFICATION_FORM`), plus the two run options (sensitivity, Monte Carlo seeds)
    that are not saved in the session."""
    fields = table(IDENTIFICATION_FIELDS)
    shown = {"terms": ident.selected_terms}  # null (every term): each term ticked
    out = [row(fields[name], shown.get(name, getattr(ident, name))) for name in IDENTIFICATION_FORM]
    return out + [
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
