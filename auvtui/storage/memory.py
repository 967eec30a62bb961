"""Peak memory of a session: an estimate before the run, the measured peak after it.

The estimate is linear in the samples (time steps) a session simulates, with the bytes per
sample measured on this code (``--batch``, dt 0.005 s, a 1000 s zigzag: ru_maxrss 388 MB
against 215 MB for a 20 s one, i.e. about 880 bytes per training step; a validation maneuver
added 380 bytes per step for both models). :func:`check_memory` refuses a session whose
estimate does not fit in the memory available (``MemAvailable``, the cgroup limit and
RLIMIT_AS, whichever is smallest) with a one-line InputError naming both figures.
"""

from __future__ import annotations

import math
import os
import resource
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from ..errors import InputError

BASE_BYTES = 250e6  # interpreter, numpy, scipy, numba kernels
TRAINING_BYTES_PER_STEP = 900.0  # states, commands, derivatives, regressors, fit copies
VALIDATION_BYTES_PER_STEP = 400.0  # both models' runs and the comparison
SENSITIVITY_BYTES_PER_STEP = 400.0


@dataclass(frozen=True)
class MemoryEstimate:
    bytes: float
    training_steps: int
    validation_steps: int

    @property
    def mb(self) -> float:
        return self.bytes / 1e6


class Sized(Protocol):
    """What the estimate reads of a session (:class:`auvtui.sessions.session.Session`, a
    layer above): its maneuvers or log entries and the time step."""

    @property
    def training(self) -> Sequence[object]: ...
    @property
    def validation(self) -> Sequence[object]: ...
    @property
    def dt(self) -> float: ...


def _steps(maneuvers: Iterable[object], dt: float) -> int:
    total = 0
    for m in maneuvers:
        duration = getattr(m, "duration_s", None)
        if isinstance(duration, (int, float)) and math.isfinite(duration) and dt > 0:
            total += int(duration / dt) + 1
        else:  # a logged record: its own samples
            samples = getattr(m, "n_samples", None) or getattr(m, "samples", None)
            total += int(samples) if isinstance(samples, int) else 0
    return total


def estimate(session: Sized, with_sensitivity: bool = False) -> MemoryEstimate:
    """The estimated peak memory of running ``session`` (bytes)."""
    train = _steps(session.training, session.dt)
    val = _steps(session.validation, session.dt)
    total = BASE_BYTES + TRAINING_BYTES_PER_STEP * train + VALIDATION_BYTES_PER_STEP * val
    if with_sensitivity:
        total += SENSITIVITY_BYTES_PER_STEP * (train + val)
    return MemoryEstimate(total, train, val)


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


def check_memory(session: Sized, with_sensitivity: bool = False) -> MemoryEstimate:
    """Refuse (InputError, one line) a session whose estimated peak does not fit."""
    est = estimate(session, with_sensitivity)
    free = available_bytes()
    if free is not None and est.bytes > free:
        source = getattr(session, "source", None)
        raise InputError(
            f"this session needs about {est.bytes / 1e9:.2g} GB at its peak "
            f"({est.training_steps} training and {est.validation_steps} validation steps); "
            f"{free / 1e9:.2g} GB are available",
            field="training",
            source=str(source) if source is not None else None,
            allowed="shorter runs, a larger dt or fewer maneuvers (about "
            f"{TRAINING_BYTES_PER_STEP:g} bytes per training step)",
        )
    return est


def peak_bytes() -> float:
    """The peak resident memory of this process so far (ru_maxrss)."""
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return float(rss) * (1.0 if os.uname().sysname == "Darwin" else 1024.0)
