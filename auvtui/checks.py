"""Input checks shared by every public entry point: types, ranges, allowed keys.

Sessions, vehicle files, maneuvers, identification settings and the SVR all check
their inputs with these functions, so one kind of mistake gets one wording. Every
check raises :class:`~auvtui.errors.InputError` naming the field, the problem and
what is allowed; the caller adds the file and line.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from .errors import InputError

__all__ = [
    "C_MAX",
    "EPSILON_MAX",
    "check_keys",
    "choice",
    "describe",
    "expand_user",
    "integer",
    "mapping",
    "number",
    "shown",
    "svr_C",
    "svr_epsilon",
    "text",
]

C_MAX = 1e6  # SVR box constraint: the largest C a session or the SVR accepts
EPSILON_MAX = 0.5  # SVR tube half-width as a fraction of the target's rms (sessions)


def shown(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to about ``limit`` characters (what an error echoes)."""
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # an integer of more than 4300 digits, a deep list
        return f"<{type(value).__name__} too large to show>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe(value: Any) -> str:
    """``float 1.5``, ``str 'abc'``: a value as an error names it (cut to about 60
    characters: a file's 1 MB string is not echoed whole)."""
    return f"{type(value).__name__} {shown(value)}"


def _range_text(lo: float | None, hi: float | None, lo_open: bool) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"<= {hi:g}")
    return "a number " + " and ".join(parts) if parts else "a finite number"


def number(
    value: Any,
    name: str | None,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    allowed: str | None = None,
) -> float:
    """A finite real number in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``). Bools,
    strings and None are refused; numpy scalars are accepted."""
    allowed = allowed or _range_text(lo, hi, lo_open)
    if value is None:
        raise InputError("a value is required", field=name, allowed=allowed)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"expected a number, got {describe(value)}", field=name, allowed=allowed)
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{x!r} is not finite", field=name, allowed=allowed)
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise InputError(f"{x:g} is too small", field=name, allowed=allowed)
    if hi is not None and x > hi:
        raise InputError(f"{x:g} is too large", field=name, allowed=allowed)
    return x


def integer(value: Any, name: str | None, *, lo: int = 0, hi: int | None = None) -> int:
    """A whole number in ``[lo, hi]`` (bools refused)."""
    allowed = f"an integer {lo}..{hi}" if hi is not None else f"an integer >= {lo}"
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"expected a whole number, got {describe(value)}", field=name, allowed=allowed)
    if int(value) < lo or (hi is not None and int(value) > hi):
        raise InputError(f"{value} is out of range", field=name, allowed=allowed)
    return int(value)


def text(value: Any, name: str | None) -> str:
    """A string."""
    if not isinstance(value, str):
        raise InputError(
            f"expected text, got {describe(value)}",
            field=name,
            allowed="a string (quote it if it looks like a number)",
        )
    return value


def choice(value: Any, name: str | None, options: Sequence[str]) -> str:
    """One of ``options``. YAML reads an unquoted ``off`` / ``on`` as false / true: those
    are the choices ``off`` / ``on`` where the field has them (``despike: off``)."""
    if isinstance(value, bool):
        word = "on" if value else "off"
        if word in options:
            return word
    if not isinstance(value, str) or value not in options:
        raise InputError(f"{value!r} is not allowed", field=name, allowed=", ".join(options))
    return value


def mapping(value: Any, name: str | None) -> Mapping[Any, Any]:
    """A mapping (``key: value`` entries)."""
    if not isinstance(value, Mapping):
        raise InputError(
            f"expected a mapping, got {describe(value)}", field=name, allowed="key: value entries"
        )
    return value


def check_keys(data: Mapping[Any, Any], allowed: Sequence[str], prefix: str | None) -> None:
    """Every key of ``data`` is a string in ``allowed``; errors name ``prefix.key``."""
    for key in data:
        if not isinstance(key, str) or key not in allowed:
            shown = str(key) if len(str(key)) <= 60 else str(key)[:57] + "..."
            where = f"{prefix}.{shown}" if prefix else shown
            raise InputError(f"unknown key {shown!r}", field=where, allowed=", ".join(allowed))


def svr_C(value: Any, name: str | None = "C", *, hi: float = C_MAX) -> float:
    """The SVR box constraint: 0 < C <= ``hi``."""
    return number(value, name, lo=0.0, lo_open=True, hi=hi, allowed=f"a number, 0 < C <= {hi:g}")


def svr_epsilon(
    value: Any, name: str | None = "epsilon", *, hi: float | None = None, relative: bool = True
) -> float:
    """The SVR tube half-width: 0 <= epsilon (<= ``hi``)."""
    what = "a fraction of the target's rms" if relative else "a number"
    bound = f"0 <= epsilon <= {hi:g}" if hi is not None else "epsilon >= 0"
    return number(value, name, lo=0.0, hi=hi, allowed=f"{what}, {bound}")


def expand_user(path: Any, name: str | None = None) -> Path:
    """``Path(path).expanduser()``; a ``~user`` of no known user is an InputError,
    not the RuntimeError pathlib raises."""
    try:
        return Path(path).expanduser()
    except RuntimeError:
        head = str(path).split("/", 1)[0]
        raise InputError(
            f"cannot expand {shown(head)}: no such user or home folder",
            field=name,
            allowed="a path without ~, with ~/ (your home) or ~user of a real user",
        ) from None
