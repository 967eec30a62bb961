"""Numbers that fit their table column: never cut into a different value."""

from __future__ import annotations

import math
import re

_EXP = re.compile(r"e([+-])0*(\d+)")


def _short_exp(text: str) -> str:
    """``5.72e+05`` -> ``5.72e5``, ``1.2e-04`` -> ``1.2e-4`` (the exponent is kept)."""
    return _EXP.sub(lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), text)


def fit_number(value: float | None, width: int, digits: int = 3) -> str:
    """``value`` in at most ``width`` characters: ``digits`` significant digits,
    fewer only when the column is too narrow, the exponent always kept
    ('-' for None / NaN, 'inf' for infinities)."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        text = str(value)
        if len(text) <= width:
            return text
        value = float(value)
    x = float(value)
    if math.isnan(x):
        return "-"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    for d in range(digits, 0, -1):
        text = _short_exp(f"{x:.{d}g}")
        if len(text) <= width:
            return text
        # a plain decimal too long (0.000123): the exponent form is shorter
        text = _short_exp(f"{x:.{max(d - 1, 0)}e}")
        if len(text) <= width:
            return text
    return _short_exp(f"{x:.0e}")


#: the trailing mark of a value the identified model holds at the prior (the fit was not kept)
PRIOR_MARK = "p"


def marked(value: float | None, width: int, mark: bool, digits: int = 3, char: str = "*") -> str:
    """``fit_number`` with a trailing ``char`` (``*``: edited) when ``mark``, the mark never cut."""
    if not mark:
        return fit_number(value, width, digits)
    return fit_number(value, width - len(char), digits) + char
