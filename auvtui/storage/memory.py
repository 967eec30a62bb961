"""Memory: what this process may still use, its peak so far, and the shape of an estimate.

:func:`available_bytes` is ``MemAvailable``, the cgroup limit and RLIMIT_AS, whichever is
smallest; :func:`peak_bytes` the process's ru_maxrss. A session's estimate itself is made
from its runs and logs in :mod:`auvtui.sessions.footprint` (it needs the log readers).
"""

from __future__ import annotations

import os
import resource
from dataclasses import dataclass


@dataclass(frozen=True)
class MemoryEstimate:
    """An estimated peak (bytes) and the training and validation samples it counts."""

    bytes: float
    training_steps: int
    validation_steps: int

    @property
    def mb(self) -> float:
        return self.bytes / 1e6


def _read_int(path: str) -> int | None:
    try:
        with open(path, encoding="ascii") as handle:
            text = handle.read().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def available_bytes() -> float | None:
    """Memory this process may still use: MemAvailable, the cgroup v2 limit less its
    usage, and RLIMIT_AS less the current size, whichever is smallest (None: unknown)."""
    limits = []
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    limits.append(int(line.split()[1]) * 1024.0)
    except (OSError, ValueError, IndexError):
        pass
    cg_max = _read_int("/sys/fs/cgroup/memory.max")
    cg_now = _read_int("/sys/fs/cgroup/memory.current")
    if cg_max is not None and cg_now is not None:
        limits.append(float(max(cg_max - cg_now, 0)))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft not in (resource.RLIM_INFINITY, -1) and soft > 0:
        try:
            with open("/proc/self/statm", encoding="ascii") as handle:
                size = int(handle.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        except (OSError, ValueError, IndexError):
            size = 0
        limits.append(float(max(soft - size, 0)))
    return min(limits) if limits else None


def peak_bytes() -> float:
    """The peak resident memory of this process so far (ru_maxrss)."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return float(rss) * (1.0 if os.uname().sysname == "Darwin" else 1024.0)
