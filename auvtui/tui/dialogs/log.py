"""The log form: a measured log as a session entry (file, format, mapping, units,
scale), checked with the real reader before it is added."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from textual import work
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.widgets import (
    Button,
    Input,
    Select,
)

from ..plain import Plain, PlainLabel
from .base import FieldError, FormDialog, number_input
from .maneuver import FieldList, field_text, parse_number_field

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
        out[key] = parse_number_field(f"{label}.{key}", value, False) if numbers else value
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
        from ...logs import FORMATS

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
                number_input(text("start_s"), id="log-start_s", placeholder="blank: the start", compact=True),
            ),
            (
                "end_s",
                number_input(text("end_s"), id="log-end_s", placeholder="blank: the end", compact=True),
            ),
            (
                "dt",
                number_input(
                    text("dt"), id="log-dt", placeholder="blank: the log's median interval", compact=True
                ),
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
            yield PlainLabel(self.title_text, classes="dialog-title")
            yield Plain(
                "the file is read on enter: a file the reader refuses is not added (its "
                "error shows here); a relative path is from the session file's folder "
                "(no file yet: the current folder)",
                classes="dialog-help",
                markup=False,
            )
            with FieldList(id="log-fields"):
                for label, widget in rows:
                    with Horizontal(classes="field-row"):
                        yield PlainLabel(label, classes="field-label")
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
                out[name] = parse_number_field(name, value(name), False)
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
