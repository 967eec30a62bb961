"""Small trial logs built by the tests: known signals, written as CSV, .mat or bags."""

from __future__ import annotations

from pathlib import Path

import numpy as np

CANON = ("t", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db")


def signals(n: int = 1001, dt: float = 0.02, t0: float = 0.0) -> dict[str, np.ndarray]:
    """Smooth, distinct signals in SI: each channel a different sine (values checked by hand)."""
    t = t0 + dt * np.arange(n)
    out = {"t": t, "u": 1.5 + 0.05 * np.sin(0.2 * t)}
    for k, ch in enumerate(("v", "w", "p", "q", "r", "phi", "theta")):
        out[ch] = 0.01 * (k + 1) * np.sin(0.3 * t + k)
    out["psi"] = 0.2 * t                      # steady turn, unwrapped
    for k, ch in enumerate(("dr", "ds", "db")):
        out[ch] = 0.1 * np.sin(0.5 * t + k)
    return out


def write_csv(path: Path, cols: dict[str, np.ndarray], *, delimiter: str = ",", header_comment: str = "",
              fmt: str = "{:.17g}", extra: dict[str, list[str]] | None = None) -> Path:
    """Columns as a CSV with a header row (``extra`` adds text columns)."""
    names = list(cols) + list(extra or {})
    n = len(next(iter(cols.values())))
    lines = []
    if header_comment:
        lines.append(f"# {header_comment}")
    lines.append(delimiter.join(names))
    for i in range(n):
        row = [fmt.format(float(cols[c][i])) for c in cols]
        row += [extra[c][i] for c in (extra or {})]
        lines.append(delimiter.join(row))
    path.write_text("\n".join(lines) + "\n")
    return path
