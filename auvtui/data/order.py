"""Order statistics of long channels as numpy gives them, to the bit, in less time.

``numpy.median`` partitions its copy at the one or two middle ranks and at the last one (to
find a NaN), which runs numpy's generic selection; a partition at one rank runs its vectorised
one, 5-7x faster on 2**18 noise-like values (the noise estimates of a long log: each channel's
second differences and their deviations). :func:`median` partitions once, takes the middle
pair's lower value as the maximum of the lower part and averages the pair as ``numpy.median``
does; where the vectorised partition is slow (one value dominating) it calls numpy's.
"""

from __future__ import annotations

import numpy as np


def median(x: np.ndarray) -> float:
    """``float(numpy.median(x))`` of a 1-D array, the same to the bit (NaN when ``x`` holds a
    NaN). ``numpy.median`` itself for short arrays, an empty one or one whose sum is NaN, for
    values most of which are one number (the second differences of a quantized channel, mostly
    0: there the vectorised partition is the slower one) and when the median is 0."""
    a = np.asarray(x)
    n = a.size
    if a.dtype != np.float64 or a.ndim != 1 or n < _LONG or _has_nan(a) or _one_value_dominates(a):
        return float(np.median(a))
    m = n // 2
    part = np.partition(a, m)
    mid = float(part[m]) if n % 2 else float((np.max(part[:m]) + part[m]) / 2.0)
    # equal order statistics are equal bits but for 0 and -0.0, whose order a partition
    # leaves open: numpy's own then says which sign
    return mid if mid != 0.0 else float(np.median(a))


#: arrays shorter than this go to numpy.median (the partition saves little there)
_LONG = 1 << 12
_SAMPLE = 512


def _has_nan(a: np.ndarray) -> bool:
    """A NaN in ``a``, or +inf and -inf, or a sum that overflows both ways (one pass, no copy)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return bool(np.isnan(np.add.reduce(a)))


def _one_value_dominates(a: np.ndarray) -> bool:
    """One value makes up more than a fifth of an evenly spaced sample of ``a``."""
    s = np.sort(a[:: max(1, a.size // _SAMPLE)])
    edges = np.flatnonzero(s[1:] != s[:-1])
    runs = np.diff(np.concatenate(([-1], edges, [s.size - 1])))
    return int(runs.max()) * 5 > s.size


def exceeds_quantile(x: np.ndarray, q: float, bound: float) -> bool:
    """False when the ``q`` quantile of 1-D ``x`` (numpy's linear rule) is surely at most
    ``bound``, found by counting (no sort): fewer than ``n - j`` values exceed ``bound``, with
    ``j`` an index at or above the upper neighbour of the quantile's position (n - 1) q. True
    means that the quantile itself must be computed to tell."""
    a = np.asarray(x)
    n = a.size
    if n == 0:
        return True
    j = min(int(np.floor(q * (n - 1))) + 2, n - 1)
    above = int(np.count_nonzero(a > bound))
    return above >= n - j
