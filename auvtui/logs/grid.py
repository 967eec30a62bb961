"""The rate rules of a log, in one place: what each channel's own rate may be, which grid a
log is resampled onto, and what an explicit ``dt`` may ask for.

1. Every channel's own median sample interval (each time axis: a CSV's one, a bag's topics)
   lies between :data:`MIN_DT_S` and :data:`MAX_DT_S` (1 kHz to 5 Hz). Coarser is refused
   naming the channel (a time unit is suggested when one fits: ``units: {t: ms}``), with or
   without ``dt``; finer is refused unless ``dt`` resamples it.
2. The default grid is the finest own interval of the channels the model is fitted to
   (:data:`GRID_CHANNELS`: v, w, p, q, r, phi, theta, psi): a bag's 50 Hz IMU sets it, and no
   gyro or attitude sample is thrown away or averaged. A channel logged more slowly (a 10 Hz
   DVL, position, 25 Hz fins) is interpolated onto the grid for the model's inputs and start
   states, and the grid instants of its own samples are kept
   (:data:`auvtui.data.record.SAMPLED_AT`): the output-error fit, its noise levels and the
   validation fit % count a fitted channel only at those, so interpolated values are never
   taken for measurements. A channel faster than the grid (an input or optional channel) is
   averaged over each grid interval (:mod:`auvtui.data.resample`). The summary names the
   channels that set it. A log whose channels share one rate gives the grid of that rate,
   as before. (Measured: the coarsest rate instead, 10 Hz on those bags, averaged the IMU
   and gave other estimates than the 50 Hz CSV of the same runs; a 50 Hz grid on which the
   interpolated DVL counted as 50 Hz data gave wrong v fits.)
3. An explicit ``dt`` lies between :data:`MIN_DT_S` and :data:`MAX_DT_S`; finer than the
   log's own finest interval it only interpolates between samples: a warning up to
   :data:`MAX_UPSAMPLE` times finer, refused beyond.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from ..errors import InputError
from .channels import UNITS

MIN_DT_S = 0.001  # finest grid (a session's finest time step)
MAX_DT_S = 0.2  # coarsest grid and coarsest channel: 5 Hz (the simulation keeps its own step)
MAX_UPSAMPLE = 4.0  # an explicit dt at most this many times finer than the log's finest rate
#: the channels that set the default grid: the model's fitted outputs
GRID_CHANNELS = ("v", "w", "p", "q", "r", "phi", "theta", "psi")


@dataclass(frozen=True)
class Grid:
    """The grid a log is resampled onto, and why."""

    dt: float
    given: bool  # dt was asked for
    set_by: tuple[str, ...]  # the channels at the grid's rate (default grid), else ()
    log_dt: float  # the log's own finest interval (rule 2)
    warnings: tuple[str, ...] = field(default=())

    def reason(self) -> str:
        """``dt given`` or ``the rate of p, q, r``."""
        if self.given:
            return "dt given"
        return "the rate of " + ", ".join(self.set_by)


def time_unit_hint(interval: float, t_unit: str, coarser: bool) -> str:
    """``; ms suspected: declare units: {t: ms}`` when another time unit brings ``interval``
    (s, read with ``t_unit``) within the allowed rates, else ``""``."""
    table = UNITS["time"]
    here = table[t_unit]
    order = sorted(table.items(), key=lambda kv: kv[1] if coarser else -kv[1])
    for unit, factor in order:
        if (factor < here if coarser else factor > here) and MIN_DT_S <= interval * factor / here <= MAX_DT_S:
            return f"; {unit} suspected: declare units: {{t: {unit}}}"
    return ""


def check_interval(
    interval: float, channels: str, where: str, t_unit: str, dt: float | None, src: str
) -> None:
    """Rule 1 for one time axis (``channels`` names what it carries, "" for the log's one
    axis; ``where`` its column)."""
    of = f" of {channels}" if channels else ""
    if interval > MAX_DT_S * (1 + 1e-9):
        hint = time_unit_hint(interval, t_unit, coarser=True) if interval > 1.0 else ""
        raise InputError(
            f"median sample interval {interval:.4g} s{of} is coarser than the identification allows{hint}",
            source=src,
            field=f"t ({where})",
            allowed=f"every channel sampled every {MAX_DT_S:g} s or faster (5 Hz)",
        )
    if interval < MIN_DT_S and dt is None:
        hint = time_unit_hint(interval, t_unit, coarser=False)
        raise InputError(
            f"median sample interval {interval:.3g} s{of} is finer than {MIN_DT_S:g} s"
            f"{hint or '; give dt (>= 0.001 s) to resample it'}",
            source=src,
            field=f"t ({where})",
            allowed=f"samples every {MIN_DT_S:g} s or slower, or a dt",
        )


def choose_grid(
    intervals: Mapping[str, float], grid_channels: Sequence[str], dt: float | None, src: str
) -> Grid:
    """Rules 2 and 3: the grid step from the channels' own intervals (``intervals``: channel ->
    median interval, s) and the ``dt`` asked for (checked in range already)."""
    used = [c for c in grid_channels if c in intervals] or list(intervals)
    finest = min(intervals[c] for c in used)
    set_by = tuple(c for c in used if intervals[c] <= finest * (1 + 1e-6))
    if dt is None:
        return Grid(max(finest, MIN_DT_S), False, set_by, finest)
    warnings: list[str] = []
    if dt < finest * (1 - 1e-6):
        factor = finest / dt
        if factor > MAX_UPSAMPLE * (1 + 1e-9):
            raise InputError(
                f"dt {dt:g} s is {factor:.3g} times finer than the log's finest channel "
                f"({', '.join(set_by)} every {finest:.4g} s): the grid would only interpolate",
                source=src,
                field="dt",
                allowed=f"{finest / MAX_UPSAMPLE:.4g} s <= dt <= {MAX_DT_S:g} s, or leave dt out "
                f"(the log's own rate, {finest:.4g} s)",
            )
        warnings.append(
            f"dt {dt:g} s is {factor:.3g} times finer than the log's finest channel "
            f"({finest:.4g} s): the grid interpolates between samples"
        )
    return Grid(dt, True, (), finest, tuple(warnings))
