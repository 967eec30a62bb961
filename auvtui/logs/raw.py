"""What a reader hands over: each channel's own time stamps and values, in the file's units."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Series:
    """One channel as found in the file: time stamps, values (file units), where it came from.

    Channels that share one time column (CSV, MAT) share one ``t`` array object."""

    channel: str
    t: np.ndarray
    values: np.ndarray
    where: str  # "column 'yaw_rate'", "/imu/data:angular_velocity.z"
    locate: Callable[[int], str]  # names sample i in the file: "line 12", "message 3"


@dataclass
class RawLog:
    """A log as read, before unit conversion, checks and resampling."""

    source: str  # the file path, as given
    format: str  # csv, mat, mat73, rosbag1, rosbag2
    series: dict[str, Series]  # canonical channel -> series
    time_where: str  # where the time stamps come from
    samples: int  # rows / messages read
    time_in_seconds: bool = False  # bags: stamps already converted from ns
    columns: dict[str, str] = field(default_factory=dict)  # channel -> file column / field
    available: tuple[str, ...] = ()  # what the file offers (for "unknown column" messages)
    notes: list[str] = field(default_factory=list)  # what the file's reader library warned of


def row_locator(
    first_line: int, lines: Callable[[], np.ndarray | None] | None = None, word: str = "line"
) -> Callable[[int], str]:
    """``i -> "line N"``: data row i is file line ``first_line + i`` (1-based), or ``lines()[i]``
    when comment or blank lines sit among the data; ``lines`` is called only when a message
    needs a line number (the first time), so reading a good file never pays for it."""
    cache: list[np.ndarray | None] = []

    def locate(i: int) -> str:
        if lines is not None and not cache:
            cache.append(lines())
        table = cache[0] if cache else None
        if table is None:
            return f"{word} {first_line + int(i)}"
        return f"{word} {int(table[int(i)])}"

    return locate
