"""Time step and run length limits: what sessions check before any simulation (no numba
here: :mod:`auvtui.sim.simulate` re-exports these, and the speed units of :mod:`auvtui.units`)."""

from __future__ import annotations

import math

from ..errors import InputError
from ..units import KNOT, speed_m_s  # noqa: F401 - kept importable from here

DEFAULT_DT = 0.02


MIN_DT = 1e-4  # the engine's floor (convergence studies); sessions allow >= SESSION_MIN_DT
SESSION_MIN_DT = 0.001
MAX_DT = 0.05
MAX_STEPS = 1_000_000  # per run: 1e6 states x 14 channels x 8 bytes = 112 MB, and a few seconds


def check_steps(dt: float, duration: float) -> int:
    """Number of steps of a run; refuses time steps and runs the tool cannot serve."""
    allowed = f"{MIN_DT:g} s <= dt <= {MAX_DT:g} s"
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise InputError(f"time step must be positive, got {dt!r}", field="dt", allowed=allowed)
    if dt > MAX_DT + 1e-12:
        raise InputError(
            f"time step {dt:g} s is too coarse for the actuators and the derivative estimates",
            field="dt",
            allowed=allowed,
        )
    if dt < MIN_DT - 1e-15:
        raise InputError(
            f"time step {dt:g} s is finer than any sensor log and only costs memory",
            field="dt",
            allowed=allowed,
        )
    n = int(round(duration / dt))
    if n < 2:
        raise InputError(
            f"run of {duration:g} s has fewer than 2 steps of {dt:g} s",
            field="dt",
            allowed="dt well below duration_s",
        )
    if n > MAX_STEPS:
        raise InputError(
            f"{duration:g} s at dt = {dt:g} s is {n:,} steps, more than {MAX_STEPS:,}",
            field="dt",
            allowed="a coarser dt or a shorter run",
        )
    return n
