"""One channel's own samples onto a uniform grid: averaged where it is sampled faster than the
grid, interpolated where it is not.

A channel logged at least :data:`AVERAGE_RATIO` times faster than the grid is averaged over
each grid interval ``[t_k - dt/2, t_k + dt/2)`` (a centred boxcar: no delay, and its white
noise shrinks by the square root of the samples averaged, where picking one sample in k would
throw the other k - 1 away); a slower one is interpolated linearly (``numpy.interp``). The log
reader and the despiker (which filters a channel on its own samples, then puts it back on
the grid) resample through :func:`resample`, so both give the same values.
"""

from __future__ import annotations

import numpy as np

AVERAGE_RATIO = 1.5  # own interval this many times finer than the grid: averaged


def averages(own_dt: float, step: float) -> bool:
    """True when a channel sampled every ``own_dt`` is averaged onto a grid of ``step``."""
    return own_dt * AVERAGE_RATIO <= step


def _window_sums(a: np.ndarray, edges: np.ndarray, on_edge: np.ndarray, last_edge: bool) -> np.ndarray:
    """Sums of ``a`` over each window ``[edges[k], edges[k + 1])`` (the windows tile the
    samples), a sample on a window's left edge (``on_edge[k]``; ``last_edge``: on the last
    window's right edge) counted half there and half in the window before it. Exact sums
    (``reduceat`` of each window on its own), no running total."""
    n = edges.size - 1
    padded = np.concatenate([a, [0.0]])
    idx = np.empty(2 * n, dtype=np.intp)
    idx[0::2], idx[1::2] = edges[:-1], edges[1:]
    sums = np.add.reduceat(padded, idx)[0::2]
    sums[edges[:-1] == edges[1:]] = 0.0  # reduceat gives the start's value for an empty window
    half = np.where(on_edge, 0.5 * padded[edges[:-1]], 0.0)
    sums -= half
    sums[:-1] += half[1:]
    if last_edge:
        sums[-1] += 0.5 * padded[edges[-1]]
    return sums


def resample(t: np.ndarray, values: np.ndarray, grid: np.ndarray, step: float, own_dt: float) -> np.ndarray:
    """``values`` at times ``t`` on ``grid`` (uniform, ``step`` apart). Where the channel is
    faster than the grid (``own_dt``, its median interval), each grid value is the straight
    line fitted by least squares to the samples of ``[t_k - step/2, t_k + step/2]``, taken at
    ``t_k`` (a sample on an edge counting half in each window): on evenly spaced samples the
    plain mean, on jittered ones still centred, exact for a straight line. Elsewhere, and
    where a window holds fewer than two samples or is cut by the channel's first or last
    sample, linear interpolation."""
    out = np.interp(grid, t, values)
    if not averages(own_dt, step) or grid.size == 0 or t.size < 2:
        return out
    eps = 1e-6 * step
    lo = grid - 0.5 * step
    hi_last = grid[-1] + 0.5 * step
    edges = np.searchsorted(t, np.concatenate([lo, [hi_last]]) - eps, side="left")
    k = np.minimum(edges[:-1], t.size - 1)
    on_edge = (edges[:-1] < t.size) & (np.abs(t[k] - lo) <= eps)
    last_edge = bool(edges[-1] < t.size and abs(t[min(edges[-1], t.size - 1)] - hi_last) <= eps)
    tr = t - t[0]  # times from the first sample: sums of a few small numbers
    g = grid - t[0]
    w = _window_sums(np.ones_like(tr), edges, on_edge, last_edge)
    st = _window_sums(tr, edges, on_edge, last_edge)
    sx = _window_sums(values, edges, on_edge, last_edge)
    stt = _window_sums(tr * tr, edges, on_edge, last_edge)
    stx = _window_sums(tr * values, edges, on_edge, last_edge)
    inside = (lo >= t[0] - eps) & (grid + 0.5 * step <= t[-1] + eps) & (w >= 1.5)
    with np.errstate(invalid="ignore", divide="ignore"):
        tm = st / w
        xm = sx / w
        var = stt / w - tm * tm
        cov = stx / w - tm * xm
        slope = np.where(var > (1e-9 * step) ** 2, cov / var, 0.0)
        fitted = xm + slope * (g - tm)
    inside &= np.isfinite(fitted)
    out[inside] = fitted[inside]
    return out
