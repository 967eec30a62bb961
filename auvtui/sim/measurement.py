"""What the sensors log: a measurement model applied to a simulated (true) run.

The model of one channel c (SI units) at logging instant t_k::

    y_c(t_k) = quantize( x_c(t_k - latency_c) + bias_c + drift_c(t_k) + n_c(k) + spike_c(k) )

* ``x_c`` the simulated truth, read at ``t_k - latency_c`` (linear interpolation between
  simulation steps; the first value is held before the run starts);
* ``bias_c`` a constant offset;
* ``drift_c`` a random walk starting at 0 whose standard deviation after 1 s is ``drift[c]``
  (units per sqrt(s)): increments of std ``drift[c] * sqrt(T)`` per logging interval T;
* ``n_c`` white Gaussian noise of standard deviation ``noise[c]``;
* ``spike_c`` outliers: in ``fraction`` of the samples (chosen at random, exactly
  ``round(fraction * n)`` of them) a spike of ``size`` times the channel's signal std over
  the run, random sign (a channel whose true signal is constant gets no spikes);
* ``quantize`` rounding to a multiple of ``quantization[c]`` (an LSB), applied last.

The logged record has its own grid: ``rate_hz`` (None = the simulation rate) between 5 Hz
and the simulation rate, e.g. simulate at 0.02 s and log at 10 Hz.

Presets (1 sigma white noise, SI; ``medium`` = 5 x ``low``, ``high`` = 20 x ``low``) are
exactly the noise issue's navigation-suite levels and nothing else: p, q, r 3.49e-4 rad/s
(0.02 deg/s), phi, theta 8.73e-4 rad (0.05 deg), psi 1.745e-3 rad (0.1 deg), v, w 0.005 m/s
v_dot, w_dot 0.005 m/s^2 and, for the depth the output-error fit compares, z 0.002 m (a depth
cell; medium 0.01 m). Surge u, the positions x, y, the angular accelerations and
the deflections dr, ds, db are noise-free under a preset (:data:`TYPICAL` lists levels to give
them explicitly, e.g. ``noise: {u: 0.005, dr: 1.745e-3}``: noise on the regressors' inputs is
an errors-in-variables problem that biases every equation-error estimate). Presets set white
noise only; bias, drift, quantization, latency and outliers are given explicitly. Per-channel
entries override the preset.

Everything is seeded: the same model and seed give the same record bit for bit. The true
run is never changed. A session's seed feeds independent streams (:func:`noise_streams`):
training run k of seed s draws from child (0, k) of ``numpy.random.SeedSequence(s)``, so no
two runs or seeds share a stream.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import checks
from ..errors import InputError
from ..fields import Check, Field, check_all, check_mapping, names

if TYPE_CHECKING:
    from .simulate import SimResult

#: every channel the model knows, in the fixed order random numbers are drawn
CHANNELS = (
    "u",
    "v",
    "w",
    "p",
    "q",
    "r",
    "x",
    "y",
    "z",
    "phi",
    "theta",
    "psi",
    "v_dot",
    "w_dot",
    "p_dot",
    "q_dot",
    "r_dot",
    "dr",
    "ds",
    "db",
)

#: the navigation-suite levels of a small AUV, 1 sigma white noise in SI, exactly the noise
#: issue's table; channels it does not name (u, x, y, z, p_dot .. r_dot, the deflections) are
#: noise-free in every preset and given explicitly when wanted (``noise: {u: 0.005, dr: 1.7e-3}``)
_LOW = {
    "v": 0.005,  # DVL, m/s
    "w": 0.005,
    "p": 3.49e-4,  # gyro, 0.02 deg/s
    "q": 3.49e-4,
    "r": 3.49e-4,
    "phi": 8.73e-4,  # AHRS attitude, 0.05 deg
    "theta": 8.73e-4,
    "psi": 1.745e-3,  # AHRS heading, 0.1 deg
    "v_dot": 0.005,  # accelerometer, m/s^2
    "w_dot": 0.005,
    "z": 0.002,  # depth cell, m (medium 0.01 m: the output-error fit compares depth too)
}
#: a typical 1 sigma for every channel: the low preset's, and for the channels no preset sets,
#: u 0.005 m/s (the DVL of v, w), x, y 0.1 m and z 0.01 m (a depth cell), p_dot .. r_dot
#: 4.94e-3 rad/s^2 (a gyro differenced over 0.1 s: no sensor measures angular acceleration),
#: dr, ds, db 1.745e-3 rad (0.1 deg, a potentiometer on the surface shaft). It scales the
#: bound on explicit levels; docs/measurement.md suggests these values for explicit entries.
TYPICAL: dict[str, float] = {
    "u": 0.005,
    "x": 0.1,
    "y": 0.1,
    "p_dot": 4.94e-3,
    "q_dot": 4.94e-3,
    "r_dot": 4.94e-3,
    "dr": 1.745e-3,
    "ds": 1.745e-3,
    "db": 1.745e-3,
    **_LOW,
    "z": 0.01,  # a depth cell (the low preset's 0.002 m is a good one)
}
#: each preset as a multiple of ``low``
PRESET_FACTOR: dict[str, float] = {"none": 0.0, "low": 1.0, "medium": 5.0, "high": 20.0}
PRESETS: dict[str, dict[str, float]] = {
    name: {c: f * _LOW.get(c, 0.0) for c in CHANNELS} for name, f in PRESET_FACTOR.items()
}
PRESET_NAMES = tuple(PRESETS)

# noise, bias, drift and quantization beyond this many times the low preset are refused: the
# signal would drown (1e308 gave -inf in the CSVs)
NOISE_BOUND_FACTOR = 10000.0
MIN_RATE_HZ = 5.0  # sample intervals up to 0.2 s
DEFAULT_OUTLIER_CHANNELS = ("p", "q", "r")
MAX_LATENCY_S = 5.0


def _describe(value: Any) -> str:
    return checks.describe(value)


def _num(
    value: Any, where: str, *, lo: float, lo_open: bool = False, hi: float | None = None, allowed: str
) -> float:
    return checks.number(
        value, where, lo=None if lo == -math.inf else lo, lo_open=lo_open, hi=hi, allowed=allowed
    )


def _channel_map(
    value: Any, where: str, *, allowed: str, signed: bool = False, hi: float | None = None
) -> dict[str, float]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise InputError(
            f"expected a mapping channel: value, got {_describe(value)}",
            field=where,
            allowed="channel: value entries, channels " + " ".join(CHANNELS),
        )
    out: dict[str, float] = {}
    for key, v in value.items():
        if not isinstance(key, str) or key not in CHANNELS:
            raise InputError(
                f"unknown channel {str(key)!r}", field=f"{where}.{key}", allowed=" ".join(CHANNELS)
            )
        out[key] = _num(v, f"{where}.{key}", lo=-math.inf if signed else 0.0, hi=hi, allowed=allowed)
    return out


#: how a per-channel mapping is typed (the TUI's session form): channel value pairs
CHANNEL_VALUES_EXAMPLE = "r 0.001, psi 0.01"
_PAIR = re.compile(r"([^\s=:]+)\s*(?:[=:]\s*|\s+)(\S+)")


def _exact(value: float) -> str:
    """A number as typed back: short when that is exact, else at full precision."""
    return f"{value:g}" if float(f"{value:g}") == value else repr(value)


def channel_values_text(values: Mapping[str, float]) -> str:
    """A per-channel mapping as :func:`parse_channel_values` reads it back exactly:
    ``r 0.001, psi 0.01``; an empty mapping is blank."""
    return ", ".join(f"{k} {_exact(float(v))}" for k, v in values.items())


def parse_channel_values(text: str, where: str, allowed: str = "") -> dict[str, float]:
    """``r 0.001, psi 0.01`` (``r=0.001`` and ``r: 0.001`` read too) as a mapping; blank is
    empty. Only the syntax is checked here: the channel names and the limits are the
    :class:`MeasurementModel`'s, as for the session file. InputError naming ``where`` (and
    the channel) otherwise."""
    allowed = allowed or f"channel value pairs, e.g. {CHANNEL_VALUES_EXAMPLE}; blank: none"
    out: dict[str, float] = {}
    items = [item.strip() for item in text.strip().strip("{}").split(",")]
    for k, item in enumerate(items):
        if not item:
            continue
        match = _PAIR.fullmatch(item)
        if match is None:
            raise InputError(
                f"entry {k + 1} {item!r} is not a channel and a value", field=where, allowed=allowed
            )
        channel, number = match.groups()
        try:
            value = float(number)
        except ValueError:
            raise InputError(
                f"{number!r} is not a number", field=f"{where}.{channel}", allowed=allowed
            ) from None
        if channel in out:
            raise InputError(
                f"channel {channel} is given twice", field=f"{where}.{channel}", allowed="each channel once"
            )
        out[channel] = value
    return out


def parse_latency(text: str, where: str = "measurement.latency_s") -> float | dict[str, float]:
    """One delay in s (blank: 0, none) or per-channel delays as :func:`parse_channel_values`."""
    text = text.strip()
    if not text:
        return 0.0
    try:
        return float(text)
    except ValueError:
        pass
    return parse_channel_values(
        text, where, allowed="one delay in s, or channel delay pairs, e.g. r 0.05, psi 0.1; 0: none"
    )


@dataclass(frozen=True)
class Outliers:
    """Spikes of ``size`` x the channel's signal std in ``fraction`` of the samples."""

    fraction: float = 0.01
    size: float = 10.0
    channels: tuple[str, ...] = DEFAULT_OUTLIER_CHANNELS

    @classmethod
    def from_value(cls, value: Any, where: str = "measurement.outliers") -> Outliers | None:
        if value is None:
            return None
        if isinstance(value, Outliers):
            return value
        if not isinstance(value, Mapping):
            raise InputError(
                f"expected a mapping, got {_describe(value)}",
                field=where,
                allowed="null or {fraction: 0.01, size: 10, channels: [p, q, r]}",
            )
        v = check_mapping(OUTLIER_FIELDS, value, where)
        return cls(v["fraction"], v["size"], v["channels"])

    def to_dict(self) -> dict[str, Any]:
        return {"fraction": self.fraction, "size": self.size, "channels": list(self.channels)}


@dataclass(frozen=True)
class MeasurementModel:
    """The ``measurement:`` block of a session (see the module docstring).

    The fields keep what was written (the preset and the per-channel overrides), so a
    session round-trips; :meth:`sigma` etc. give the effective per-channel values."""

    preset: str = "none"
    rate_hz: float | None = None
    noise: Mapping[str, float] = field(default_factory=dict)
    bias: Mapping[str, float] = field(default_factory=dict)
    drift: Mapping[str, float] = field(default_factory=dict)
    quantization: Mapping[str, float] = field(default_factory=dict)
    latency_s: float | Mapping[str, float] = 0.0
    outliers: Outliers | None = None

    def __post_init__(self) -> None:
        check_all(MEASUREMENT_FIELDS, self, "measurement")

    # ---- effective values -------------------------------------------------------
    def sigma(self, channel: str) -> float:
        """White-noise standard deviation of ``channel`` (override, else the preset)."""
        return float(self.noise.get(channel, PRESETS[self.preset][channel]))

    def latency(self, channel: str) -> float:
        if isinstance(self.latency_s, Mapping):
            return float(self.latency_s.get(channel, 0.0))
        return float(self.latency_s)

    @property
    def sigmas(self) -> dict[str, float]:
        return {c: self.sigma(c) for c in CHANNELS}

    @property
    def is_noisy(self) -> bool:
        """True when the logged values differ from the truth at the logged instants
        (anything but a pure change of the logging rate)."""
        return (
            any(self.sigma(c) > 0 for c in CHANNELS)
            or any(self.bias.values())
            or any(self.drift.values())
            or any(self.quantization.values())
            or any(self.latency(c) > 0 for c in CHANNELS)
            or (self.outliers is not None and self.outliers.fraction > 0 and self.outliers.size > 0)
        )

    @property
    def active(self) -> bool:
        """True when the logged record differs from the simulated run at all."""
        return self.is_noisy or self.rate_hz is not None

    def interval(self, dt: float) -> float:
        """The logging interval for a simulation step ``dt``."""
        return dt if self.rate_hz is None else 1.0 / self.rate_hz

    def check_rate(self, dt: float) -> None:
        """Refuse a logging rate above the simulation rate."""
        if self.rate_hz is not None and 1.0 / self.rate_hz < dt * (1 - 1e-9):
            raise InputError(
                f"logging at {self.rate_hz:g} Hz is faster than the simulation "
                f"(dt = {dt:g} s, {1 / dt:g} Hz)",
                field="measurement.rate_hz",
                allowed=f"{MIN_RATE_HZ:g} Hz <= rate_hz <= {1 / dt:g} Hz, or a finer dt",
            )

    # ---- conversion --------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Any) -> MeasurementModel:
        if data is None:
            return cls()
        if isinstance(data, MeasurementModel):
            return data
        if not isinstance(data, Mapping):
            raise InputError(
                f"expected a mapping, got {_describe(data)}",
                field="measurement",
                allowed="{preset: none|low|medium|high, rate_hz: ..., noise: {...}, ...}",
            )
        keys = names(MEASUREMENT_FIELDS)
        checks.check_keys(data, keys, "measurement")
        kwargs = {k: data[k] for k in keys if k in data and data[k] is not None}
        if "latency_s" in data and data["latency_s"] is None:
            kwargs["latency_s"] = 0.0
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        lat = dict(self.latency_s) if isinstance(self.latency_s, Mapping) else self.latency_s
        return {
            "preset": self.preset,
            "rate_hz": self.rate_hz,
            "noise": dict(self.noise),
            "bias": dict(self.bias),
            "drift": dict(self.drift),
            "quantization": dict(self.quantization),
            "latency_s": lat,
            "outliers": None if self.outliers is None else self.outliers.to_dict(),
        }

    def describe(self) -> str:
        """One line for reports."""
        parts = [f"preset {self.preset}"]
        if self.rate_hz is not None:
            parts.append(f"logged at {self.rate_hz:g} Hz")
        for name in ("noise", "bias", "drift", "quantization"):
            entries = getattr(self, name)
            if entries:
                parts.append(name + " " + ", ".join(f"{k} {v:g}" for k, v in entries.items()))
        if isinstance(self.latency_s, Mapping):
            if self.latency_s:
                parts.append("latency " + ", ".join(f"{k} {v:g} s" for k, v in self.latency_s.items()))
        elif self.latency_s:
            parts.append(f"latency {self.latency_s:g} s")
        if self.outliers is not None:
            o = self.outliers
            parts.append(f"outliers {100 * o.fraction:g} % x {o.size:g} std in {' '.join(o.channels)}")
        return ", ".join(parts)

    # ---- application ---------------------------------------------------------------
    def apply(
        self,
        t: np.ndarray,
        channels: Mapping[str, np.ndarray],
        dt: float,
        seed: int | np.random.SeedSequence = 0,
    ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Log the true ``channels`` (each (n,) on the uniform grid ``t`` of step ``dt``):
        returns (logged times, logged channels), new arrays; the inputs are not changed."""
        self.check_rate(dt)
        t = np.asarray(t, dtype=float)
        n = len(t)
        T = self.interval(dt)
        ratio = T / dt
        duration = (n - 1) * dt
        m = int(math.floor(duration / T + 1e-9)) + 1
        # logging instants in units of simulation steps (exact integers when T is a multiple of dt)
        steps = np.arange(m) * (round(ratio) if abs(ratio - round(ratio)) < 1e-9 else ratio)
        t_log = t[0] + steps * dt
        rng = np.random.default_rng(seed)
        out: dict[str, np.ndarray] = {}
        for c in CHANNELS:  # fixed order: reproducible for a seed
            if c not in channels:
                continue
            x = np.asarray(channels[c], dtype=float)
            pos = steps - self.latency(c) / dt
            near = np.abs(pos - np.round(pos)) < 1e-9
            pos = np.where(near, np.round(pos), pos)
            pos = np.clip(pos, 0.0, n - 1.0)
            lo = np.floor(pos).astype(np.int64)
            hi = np.minimum(lo + 1, n - 1)
            frac = pos - lo
            y = np.where(frac == 0.0, x[lo], x[lo] + frac * (x[hi] - x[lo]))
            truth_std = float(np.std(y))
            # draws are made for every channel in a fixed pattern, so changing one channel's
            # level never changes another channel's noise
            white = rng.standard_normal(m)
            walk = rng.standard_normal(m)
            spike_u = rng.random(m)
            spike_s = rng.random(m)
            if c in self.bias:
                y = y + self.bias[c]
            if self.drift.get(c, 0.0) > 0:
                steps_w = walk * self.drift[c] * math.sqrt(T)
                steps_w[0] = 0.0
                y = y + np.cumsum(steps_w)
            sigma = self.sigma(c)
            if sigma > 0:
                y = y + sigma * white
            o = self.outliers
            if o is not None and c in o.channels and o.fraction > 0 and o.size > 0 and truth_std > 0:
                k = int(round(o.fraction * m))
                if k > 0:
                    idx = np.argsort(spike_u, kind="stable")[:k]
                    sign = np.where(spike_s[idx] < 0.5, -1.0, 1.0)
                    y = y.copy()
                    y[idx] += sign * o.size * truth_std
            q = self.quantization.get(c, 0.0)
            if q > 0:
                y = np.round(y / q) * q
            out[c] = y
        return t_log, out


def _check_preset(value: Any, where: str, done: Mapping[str, Any]) -> str:
    if not isinstance(value, str) or value not in PRESETS:
        raise InputError(f"unknown preset {value!r}", field=where, allowed=", ".join(PRESET_NAMES))
    return value


def _per_channel(allowed: str, signed: bool = False) -> Check:
    """The check of a per-channel mapping of SI values, each within NOISE_BOUND_FACTOR x a
    typical sensor's level."""

    def check(value: Any, where: str, done: Mapping[str, Any]) -> dict[str, float]:
        out = _channel_map(value, where, signed=signed, allowed=allowed)
        what = where.rsplit(".", 1)[-1]
        for channel, v in out.items():
            bound = NOISE_BOUND_FACTOR * TYPICAL[channel]
            if abs(v) > bound:
                raise InputError(
                    f"{v:g} is beyond any sensor ({NOISE_BOUND_FACTOR:g} x a typical sensor)",
                    field=f"{where}.{channel}",
                    allowed=f"|{what}| <= {bound:g} SI for {channel}",
                )
        return out

    return check


def _check_latency(value: Any, where: str, done: Mapping[str, Any]) -> float | dict[str, float]:
    allowed = f"a delay in s, 0 <= latency <= {MAX_LATENCY_S:g}"
    if isinstance(value, Mapping):
        return _channel_map(value, where, hi=MAX_LATENCY_S, allowed=allowed)
    return _num(value, where, lo=0.0, hi=MAX_LATENCY_S, allowed=allowed + ", or a mapping channel: delay")


def _check_channel_list(value: Any, where: str, done: Mapping[str, Any]) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise InputError(
            f"expected a list of channels, got {_describe(value)}", field=where, allowed=" ".join(CHANNELS)
        )
    for k, c in enumerate(value):
        if not isinstance(c, str) or c not in CHANNELS:
            raise InputError(f"unknown channel {c!r}", field=f"{where}[{k}]", allowed=" ".join(CHANNELS))
        if c in value[:k]:
            raise InputError(
                f"channel {c} is listed twice", field=f"{where}[{k}]", allowed="each channel at most once"
            )
    return tuple(value)


# fmt: off
#: The ``outliers:`` mapping of the ``measurement:`` block (the session form edits it as three
#: rows: ``outlier_fraction``, ``outlier_size``, ``outlier_channels``).
OUTLIER_FIELDS: tuple[Field, ...] = (
    Field("fraction", "number", default=0.01, lo=0.0, hi=0.5,
          allowed="a fraction of the samples, 0 <= fraction <= 0.5", label="outliers frac.",
          hint="blank: no outliers; e.g. 0.01 (1 % of samples)", help="the fraction of the samples spiked"),
    Field("size", "number", default=10.0, lo=0.0, hi=1e6, allowed="a multiple of the channel's signal std, >= 0",
          label="outlier size", hint="x the channel's signal std; blank: 10",
          help="a spike's size in multiples of the channel's signal std"),
    Field("channels", default=DEFAULT_OUTLIER_CHANNELS, choices=CHANNELS, check=_check_channel_list, form="multi",
          label="outlier chans", help="the channels spiked"),
)
#: The ``measurement:`` block, in the order of :class:`MeasurementModel`'s fields (and of
#: the file's keys). A new setting is a field of MeasurementModel and one line here.
MEASUREMENT_FIELDS: tuple[Field, ...] = (
    Field("preset", check=_check_preset, choices=PRESET_NAMES, form="choice", label="noise preset",
          help="white noise of a navigation suite (none, low, medium, high)"),
    Field("rate_hz", "number", nullable=True, lo=MIN_RATE_HZ, hi=1000.0,
          allowed=f"null (the simulation rate) or {MIN_RATE_HZ:g} Hz <= rate_hz <= the simulation rate 1/dt",
          unit="Hz", label="log rate Hz", hint=f"blank: the simulation rate 1/dt; {MIN_RATE_HZ:g} Hz or more",
          help="the logging rate; null: the simulation rate"),
    Field("noise", check=_per_channel("a standard deviation in SI >= 0"),
          help="white-noise standard deviation per channel (SI) over the preset"),
    Field("bias", check=_per_channel("an offset in SI", signed=True), form="channels", label="bias",
          hint=f"offset, SI: e.g. {CHANNEL_VALUES_EXAMPLE}; blank: none", help="a constant offset per channel (SI)"),
    Field("drift", check=_per_channel("a random-walk std after 1 s, SI per sqrt(s), >= 0"), form="channels",
          label="drift", hint="std after 1 s, SI: e.g. psi 1e-4; blank: none",
          help="a random walk's standard deviation after 1 s per channel (SI per sqrt(s))"),
    Field("quantization", check=_per_channel("a step (LSB) in SI >= 0, 0 = none"), form="channels",
          label="quantization", hint="step (LSB), SI: e.g. psi 0.0017; blank: none",
          help="the step (LSB) per channel (SI)"),
    Field("latency_s", check=_check_latency, unit="s", form="latency", label="latency s",
          hint="s: one delay, or per channel r 0.05, psi 0.1; 0: none",
          help="one delay for every channel, or a delay per channel"),
    Field("outliers", check=lambda value, where, done: Outliers.from_value(value, where),
          help="spikes: fraction, size, channels (null: none)"),
)
# fmt: on


#: the branches of a session's seed (the first index of :func:`noise_streams`)
STREAM_TRAINING, STREAM_VALIDATION, STREAM_MONTE_CARLO = 0, 1, 2


def noise_streams(seed: int, purpose: int, n: int) -> list[np.random.SeedSequence]:
    """``n`` independent noise streams of one ``purpose`` (:data:`STREAM_TRAINING`, ...) of a
    session's ``seed``: the children ``SeedSequence(seed).spawn(purpose + 1)[purpose].spawn(n)``.
    Run k of a purpose always gets the same stream, whatever the number of runs, and no two
    seeds, purposes or runs share one (``seed + k`` would give seeds 3 and 4 common runs)."""
    branch = np.random.SeedSequence(int(seed)).spawn(purpose + 1)[purpose]
    return branch.spawn(n)


def from_legacy_noise(noise: Mapping[str, float]) -> MeasurementModel:
    """The measurement model of an old top-level ``noise:`` mapping (white noise only,
    logged at the simulation rate)."""
    return MeasurementModel(noise=dict(noise))


def measure(
    result: SimResult, model: MeasurementModel | Mapping[str, float], seed: int | np.random.SeedSequence = 0
) -> SimResult:
    """What the sensors log of a simulated run (:class:`auvtui.sim.simulate.SimResult`): a new
    SimResult on the logging grid with the measured states, accelerations and deflections and
    a measured surge ``u`` array; commands and events are copied (they are not measured).
    A plain mapping is read as the old ``noise:`` (white noise per channel)."""
    from ..model.dynamics import ACCELERATIONS, STATE_INDEX
    from .simulate import SimResult

    if not isinstance(model, MeasurementModel):
        try:
            model = from_legacy_noise(model)
        except InputError as exc:
            raise InputError(
                exc.problem, field=(exc.field or "").replace("measurement.", ""), allowed=exc.allowed
            ) from None
    chans: dict[str, np.ndarray] = {"u": result["u"]}
    for c in CHANNELS:
        if c in STATE_INDEX:
            chans[c] = result.states[:, STATE_INDEX[c]]
        elif c in ACCELERATIONS:
            chans[c] = result.accelerations[:, ACCELERATIONS.index(c)]
    t_log, logged = model.apply(result.t, chans, result.dt, seed)
    # the commands are sampled on the logging grid (nearest earlier simulation step)
    idx = np.clip(np.round((t_log - result.t[0]) / result.dt).astype(np.int64), 0, len(result.t) - 1)
    states = result.states[idx].copy()
    for c, i in STATE_INDEX.items():
        states[:, i] = logged[c]
    acc = np.column_stack([logged[c] for c in ACCELERATIONS])
    out = SimResult(
        result.label,
        result.vehicle,
        result.speed,
        float(model.interval(result.dt)),
        result.L,
        t_log,
        states,
        result.commands[idx].copy(),
        acc,
        result.events.copy(),
        result.maneuver,
        {c: s for c, s in model.sigmas.items() if s > 0},
    )
    out.u = logged["u"]
    out.measurement = model
    return out
