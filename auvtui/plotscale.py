"""Axis limits of an x-y track drawn in character cells at equal scales (numpy only: the
TUI's Plots pane imports it before the first paint, the text report too)."""

from __future__ import annotations

import numpy as np


def equal_limits(
    xs: np.ndarray, ys: np.ndarray, cols: int, rows: int
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Axis limits giving one metre the same length on both axes of a plot of
    ``cols`` x ``rows`` character cells (a cell is about twice as tall as wide)."""
    finite_x = xs[np.isfinite(xs)]
    finite_y = ys[np.isfinite(ys)]
    if not finite_x.size or not finite_y.size:
        return (-1.0, 1.0), (-1.0, 1.0)
    x0, x1 = float(finite_x.min()), float(finite_x.max())
    y0, y1 = float(finite_y.min()), float(finite_y.max())
    cols, rows = max(cols, 4), max(rows, 2)
    scale = max((x1 - x0) / cols, (y1 - y0) / (2.0 * rows), 1e-6) * 1.05  # metres per column
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    half_w, half_h = scale * cols / 2.0, scale * 2.0 * rows / 2.0
    return (cx - half_w, cx + half_w), (cy - half_h, cy + half_h)
