"""The fields of the files auvtui reads, each declared once.

A file's fields are a table of :class:`Field` entries (the way scikit-learn's estimators
declare ``_parameter_constraints``): the key, its kind, range or choices, unit, default,
what it means, and how the TUI's forms show it. :func:`check` turns a value into the
field's value or raises the one-line :class:`~auvtui.errors.InputError` the front ends
print; :func:`check_all` runs a whole table over a frozen dataclass. Sessions
(:mod:`auvtui.sessions.session`), their ``identification:`` and ``measurement:`` blocks,
log entries and vehicle files declare their tables beside their dataclasses, and the
TUI's settings forms are built from the same tables.

A field whose check is more than a kind and a range (a list of distinct names, a mapping of
channels, a value whose range depends on another field) gives a ``check`` function as well:
``check(value, where, done)`` returns the value, ``done`` holds the fields checked before it.
Relations between fields (exactly one of two speeds) stay with the code that reads the file.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from . import checks
from .errors import InputError

__all__ = ["KINDS", "REQUIRED", "Check", "Field", "check", "check_all", "check_mapping", "names", "table"]

#: what a field holds; ``any`` is checked by its ``check`` function alone
KINDS = ("number", "integer", "text", "choice", "flag", "any")


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: the default of a field the file must give
REQUIRED: Any = _Required()

#: ``check(value, where, done)``: the rest of a field's check, after its kind's
Check = Callable[[Any, str, Mapping[str, Any]], Any]


@dataclass(frozen=True)
class Field:
    """One field of a file.

    ``kind`` is one of :data:`KINDS`; a number lies in ``[lo, hi]`` (``(lo, hi]`` with
    ``lo_open``), an integer in ``lo..hi``, a choice in ``choices``. ``nullable``: null
    (None) is a value of its own (a default chosen later, "none"). ``allowed`` replaces
    the error's generated "allowed" text. ``unit`` and ``help`` say what the value means
    (documentation); ``label`` and ``hint`` are the TUI form's row label and its
    placeholder (no label: not in a form); ``form`` the form's kind when it is not the
    field's (``multi``: a subset of choices, ``channels``: a per-channel mapping)."""

    name: str
    kind: str = "any"
    default: Any = None
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    nullable: bool = False
    allowed: str | None = None
    unit: str = ""
    help: str = ""
    label: str = ""
    hint: str = ""
    form: str = ""
    check: Check | None = None
    missing: str | None = None  # the "allowed" text of the error when a required field is missing
    attr: str = ""  # the dataclass attribute, when it is not named as the file's key

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"field {self.name}: kind {self.kind!r} is not one of {KINDS}")

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    @property
    def attribute(self) -> str:
        return self.attr or self.name

    @property
    def form_kind(self) -> str:
        """How a form edits it: ``form``, else the kind (a flag ticks, a choice selects)."""
        return self.form or self.kind


def check(f: Field, value: Any, where: str | None = None, done: Mapping[str, Any] | None = None) -> Any:
    """``value`` checked as field ``f`` (errors name ``where``, default the field's name)."""
    where = f.name if where is None else where
    if value is None and f.nullable:
        return None
    if f.kind == "number":
        value = checks.number(value, where, lo=f.lo, hi=f.hi, lo_open=f.lo_open, allowed=f.allowed)
    elif f.kind == "integer":
        value = checks.integer(value, where, lo=int(f.lo or 0), hi=None if f.hi is None else int(f.hi))
    elif f.kind == "text":
        value = checks.text(value, where)
    elif f.kind == "choice":
        value = checks.choice(value, where, f.choices)
    elif f.kind == "flag" and not isinstance(value, bool):
        raise InputError(
            f"expected true or false, got {checks.describe(value)}",
            field=where,
            allowed=f.allowed or "true or false",
        )
    if f.check is not None:
        value = f.check(value, where, done or {})
    return value


def check_all(table: Iterable[Field], obj: Any, prefix: str | None = None) -> None:
    """Check every field of ``table`` on the frozen dataclass ``obj`` in table order, and
    set each checked value back (a number given as an int becomes a float, a list a tuple)."""
    done: dict[str, Any] = {}
    for f in table:
        where = f"{prefix}.{f.name}" if prefix else f.name
        value = check(f, getattr(obj, f.attribute), where, done)
        object.__setattr__(obj, f.attribute, value)
        done[f.name] = value


def check_mapping(
    table: Iterable[Field], data: Mapping[Any, Any], prefix: str | None = None
) -> dict[str, Any]:
    """The mapping ``data`` of a file checked against ``table``: no unknown key, every
    required key given, each given value checked (in table order), each other one at its
    default. Returns name -> value. Errors name ``prefix.name``."""
    fields = tuple(table)
    checks.check_keys(data, names(fields), prefix)
    for f in fields:
        if f.required and f.name not in data:
            raise InputError(
                "missing field", field=f"{prefix}.{f.name}" if prefix else f.name, allowed=f.missing
            )
    done: dict[str, Any] = {}
    for f in fields:
        where = f"{prefix}.{f.name}" if prefix else f.name
        done[f.name] = check(f, data[f.name], where, done) if f.name in data else f.default
    return done


def names(table: Iterable[Field]) -> tuple[str, ...]:
    """The keys of a table, in its order (the keys a file may have)."""
    return tuple(f.name for f in table)


def table(fields: Iterable[Field]) -> dict[str, Field]:
    """name -> field; a name given twice is a programming error."""
    out: dict[str, Field] = {}
    for f in fields:
        if f.name in out:
            raise ValueError(f"field {f.name} is declared twice")
        out[f.name] = f
    return out
