"""Data compatibility (flight-path reconstruction): sensor biases, scale factors and time
delays estimated from the kinematics alone, with intervals, and the records corrected.

A record's channels describe one motion only if they satisfy the kinematic equations, which
hold whatever the vehicle's hydrodynamics are (Morelli and Klein, *Aircraft System
Identification*, "data compatibility"; Jategaonkar, *Flight Vehicle System Identification*,
"flight path reconstruction"). Two groups are fitted, each by output error on the kinematic
equations only:

* ``attitude``: the Euler angles integrated from the rate gyros,
  phi_dot = p + tan(theta) (q sin phi + r cos phi), theta_dot = q cos phi - r sin phi,
  psi_dot = (q sin phi + r cos phi) / cos theta (:func:`euler_rates`), against the measured
  phi, theta, psi. Each gyro c of p, q, r is modelled as
  ``c_logged(t) = k_c c(t - tau_c) + b_c``: bias ``b_c`` (rad/s), scale factor ``k_c`` and
  delay ``tau_c`` (s) relative to the attitude (the attitude is the time reference: an
  attitude logged late shows as a negative gyro delay);
* ``depth``: the depth z integrated from the DVL velocities and the attitude,
  z_dot = -u sin theta + v cos theta sin phi + w cos theta cos phi (:func:`ned_velocity`),
  against the measured z: a bias, a scale factor of w and a delay of the DVL (u, v, w together)
  relative to the depth cell.

Each record is cut into windows of ``window_s`` seconds (shorter, down to 3 s, when the
records hold fewer than 3 windows per parameter); in each window the integration
starts from the measured value plus an offset that is eliminated (its least-squares value is
the window mean of the residual), so a slowly drifting reference or gyro noise integrated
over a whole record cannot pull the estimate. The trigonometric terms use the measured
attitude. Residuals are weighted by each channel's own RMS; the covariance is the
cluster-robust sandwich over windows, ``(J^T J)^-1 [sum_w J_w^T r_w r_w^T J_w] (J^T J)^-1 x
W / (W - n_par)``, honest for any correlation inside a window (integrated gyro noise, a
drifting reference). A parameter is *significant* when it is farther from the null value (0
for a bias or a delay, 1 for a scale factor) than a family-wise 95 % level allows (Bonferroni
over the parameters estimated, with Student's t for the windows left: 2.87 stderr for 12
parameters and many windows), so data without sensor errors have a 5 % chance of any
correction at all; :meth:`Compatibility.correct` applies the significant ones,
``c(t) = (c_logged(t + tau_c) - b_c) / k_c``. The reported intervals are the individual 95 %
ones.

A parameter is estimated only when the data can determine it: its channel is present and
moves (the scale factor and the delay need the channel to vary; the delay its derivative).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from .conditioning import despike, noise_sigma
from .record import DEFLECTION_DELAYS, DEFLECTIONS, LOGGED_DEFLECTIONS, RECORD_INDEX, Record

Z95 = 1.959963984540054
#: the session option's values (``logs: {compatibility: ...}``)
MODES = ("estimate", "correct", "off")
DEFAULT_MODE = "estimate"
WINDOW_S = 10.0
MIN_WINDOW_S = 3.0
MAX_DELAY_S = 0.5  # delays are searched within +- this
#: the groups, each: (reference channel(s), input channels whose errors are estimated)
ATTITUDE_ANGLES = ("phi", "theta", "psi")
GYROS = ("p", "q", "r")
#: a rate moves enough to fit its scale factor and delay when its std exceeds this (rad/s)
MIN_RATE_STD = 2e-3
#: w moves enough for its scale factor and the DVL delay when its std exceeds this (m/s)
MIN_W_STD = 5e-3
MIN_DEPTH_CHANGE_M = 0.2
MIN_SNR = 3.0  # signal std / white-noise sigma for a scale factor and a delay
#: sensor errors too small to matter whatever their interval: a gyro bias of 0.0006 deg/s, a
#: DVL bias of 0.1 mm/s, a scale factor within 0.1 %, a delay of 1 ms or 5 % of the sample
#: interval (noise-free records have standard errors of ~0, and the trapezoidal integration
#: of their samples is off the simulator's by about a millisecond's delay at 20 Hz)
NEGLIGIBLE = {"bias": 1e-5, "w bias": 1e-4, "scale": 1e-3, "delay": 1e-3}
DELAY_FLOOR_DT = 0.05
SMOOTH_S = 0.7  # s: the zero-phase smoothing of what a delay shifts


class Channels(Protocol):
    """What the kinematic formulas read: channels by name, ``has`` and ``n``."""

    n: int

    def has(self, name: str) -> bool: ...
    def __getitem__(self, name: str) -> np.ndarray: ...


def euler_rates(rec: Channels) -> dict[str, np.ndarray]:
    """phi_dot, theta_dot, psi_dot from p, q, r and the attitude (ZYX)."""
    phi, theta = rec["phi"], rec["theta"]
    p, q, r = rec["p"], rec["q"], rec["r"]
    sp, cp = np.sin(phi), np.cos(phi)
    ct = np.cos(theta)
    ct = np.where(np.abs(ct) < 1e-6, 1e-6, ct)  # theta is within +-90 deg (checked)
    qr = q * sp + r * cp
    return {"phi": p + np.sin(theta) / ct * qr, "theta": q * cp - r * sp, "psi": qr / ct}


def ned_velocity(rec: Channels) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x_dot, y_dot, z_dot) in NED: R(phi, theta, psi) (u, v, w), absent v, w taken as 0."""
    phi, theta, psi = rec["phi"], rec["theta"], rec["psi"]
    u = rec["u"]
    v = np.nan_to_num(rec["v"]) if rec.has("v") else np.zeros(rec.n)
    w = np.nan_to_num(rec["w"]) if rec.has("w") else np.zeros(rec.n)
    sf, cf = np.sin(phi), np.cos(phi)
    st, ct = np.sin(theta), np.cos(theta)
    ss, cs = np.sin(psi), np.cos(psi)
    xd = u * cs * ct + v * (cs * st * sf - ss * cf) + w * (cs * st * cf + ss * sf)
    yd = u * ss * ct + v * (ss * st * sf + cs * cf) + w * (ss * st * cf - cs * sf)
    zd = -u * st + v * ct * sf + w * ct * cf
    return xd, yd, zd


class _View:
    """A record's channels with some replaced (the corrected inputs of one evaluation)."""

    def __init__(self, rec: Record, replaced: Mapping[str, np.ndarray]) -> None:
        self.rec = rec
        self.replaced = replaced
        self.n = rec.n

    def has(self, name: str) -> bool:
        return name in self.replaced or self.rec.has(name)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.replaced[name] if name in self.replaced else self.rec[name]


KIND_INDEX = {"bias": 0, "scale": 1, "delay": 2}
BIAS_UNITS = {"p": "rad/s", "q": "rad/s", "r": "rad/s", "w": "m/s"}


@dataclass(frozen=True)
class SensorParameter:
    """One estimated sensor error: ``kind`` bias, scale or delay of ``channel``."""

    group: str
    channel: str
    kind: str
    value: float
    stderr: float
    #: |value - null| / stderr beyond which the error is significant (family-wise 95 % over
    #: the parameters estimated together: Bonferroni)
    z_crit: float = Z95
    #: an error no larger than this is negligible whatever its interval (:data:`NEGLIGIBLE`)
    floor: float = 0.0

    @property
    def name(self) -> str:
        return f"{self.channel} {self.kind}"

    @property
    def null(self) -> float:
        """The value of a perfect sensor."""
        return 1.0 if self.kind == "scale" else 0.0

    @property
    def ci95(self) -> tuple[float, float]:
        return (self.value - Z95 * self.stderr, self.value + Z95 * self.stderr)

    @property
    def significant(self) -> bool:
        """Beyond the family-wise level and larger than :data:`NEGLIGIBLE` (noise-free data
        have standard errors of ~0: their integration error is no sensor error)."""
        off = abs(self.value - self.null)
        return math.isfinite(self.stderr) and off > self.z_crit * self.stderr and off > self.floor

    @property
    def unit(self) -> str:
        return {"bias": BIAS_UNITS.get(self.channel, ""), "scale": "", "delay": "s"}[self.kind]

    def describe(self) -> str:
        """``p delay +98.7 +- 10.3 ms *``: the value, its 95 % half-width, * when significant."""
        mark = " *" if self.significant else ""
        half = Z95 * self.stderr
        if self.kind == "delay":
            return f"{self.name} {1000 * self.value:+.1f} +- {1000 * half:.1f} ms{mark}"
        if self.kind == "scale":
            return f"{self.name} {self.value:.4f} +- {half:.4f}{mark}"
        return f"{self.name} {self.value:+.3g} +- {half:.2g} {self.unit}{mark}"

    def to_dict(self) -> dict[str, Any]:
        lo, hi = self.ci95
        return {
            "group": self.group,
            "channel": self.channel,
            "kind": self.kind,
            "value": self.value,
            "stderr": self.stderr,
            "ci95": [lo, hi],
            "unit": self.unit,
            "significant": self.significant,
        }


@dataclass
class Compatibility:
    """The sensor errors of a set of records and how well the kinematics then close."""

    parameters: tuple[SensorParameter, ...]
    residual_rms: dict[str, float] = field(default_factory=dict)  # per reference channel, SI
    windows: dict[str, int] = field(default_factory=dict)  # per group
    skipped: dict[str, str] = field(default_factory=dict)  # group -> why not fitted
    mode: str = DEFAULT_MODE
    applied: tuple[str, ...] = ()  # names of the parameters the correction applied

    def get(self, channel: str, kind: str) -> SensorParameter | None:
        for prm in self.parameters:
            if prm.channel == channel and prm.kind == kind:
                return prm
        return None

    def parameter(self, channel: str, kind: str) -> SensorParameter:
        """The estimate of ``kind`` (bias, scale, delay) of ``channel``; KeyError if none."""
        prm = self.get(channel, kind)
        if prm is None:
            raise KeyError(f"{channel} {kind} (not estimated)")
        return prm

    @property
    def significant(self) -> tuple[SensorParameter, ...]:
        return tuple(p for p in self.parameters if p.significant)

    def errors(self, only_significant: bool = True) -> dict[str, tuple[float, float, float]]:
        """(bias, scale factor, delay) per channel the parameters act on (a DVL delay acts on
        u, v and w), the null values where a parameter is not estimated (or, with
        ``only_significant``, not significant)."""
        out: dict[str, list[float]] = {}
        for prm in self.parameters:
            if only_significant and not prm.significant:
                continue
            targets = ("u", "v", "w") if (prm.group == "depth" and prm.kind == "delay") else (prm.channel,)
            for c in targets:
                e = out.setdefault(c, [0.0, 1.0, 0.0])
                e[KIND_INDEX[prm.kind]] = prm.value
        return {c: (e[0], e[1], e[2]) for c, e in out.items()}

    def correct(self, rec: Record) -> Record:
        """``rec`` with the significant errors removed: c(t) = (c_logged(t + tau) - b) / k."""
        states = np.array(rec.states, dtype=float)
        u = np.array(rec.u, dtype=float)
        for ch, (b, k, tau) in self.errors().items():
            if ch == "u":
                u = _corrected_array(rec.t, u, b, k, tau)
            elif rec.has(ch):
                j = RECORD_INDEX[ch]
                states[:, j] = _corrected_array(rec.t, states[:, j], b, k, tau)
        meta = dict(rec.meta)
        meta["compatibility"] = [p.name for p in self.significant]
        return replace(rec, states=states, u=u, meta=meta)

    def summary(self) -> str:
        """One line: what is significant (or that the sensors agree)."""
        if not self.parameters:
            why = "; ".join(f"{g}: {w}" for g, w in self.skipped.items()) or "no channels to compare"
            return f"data compatibility: not estimated ({why})"
        sig = self.significant
        if not sig:
            return (
                f"data compatibility: the kinematics close within the noise ({len(self.parameters)} "
                "sensor errors estimated, none significant)"
            )
        verb = "corrected" if self.mode == "correct" else "found (not corrected)"
        return f"data compatibility: {verb} " + ", ".join(p.describe() for p in sig)

    def to_dict(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "parameters": [p.to_dict() for p in self.parameters],
            "residual_rms": dict(self.residual_rms),
            "windows": dict(self.windows),
            "skipped": dict(self.skipped),
            "applied": list(self.applied),
        }


def _shifted(t: np.ndarray, x: np.ndarray, tau: float) -> np.ndarray:
    """x read at t + tau (linear interpolation; the end values held beyond the record)."""
    if tau == 0.0:
        return x
    ok = np.isfinite(x)
    if not ok.all():
        out = np.full_like(x, np.nan)
        if ok.sum() >= 2:
            out = np.interp(t + tau, t[ok], x[ok])
        return out
    return np.interp(t + tau, t, x)


def shift_channels(rec: Record, delays: Mapping[str, float]) -> Record:
    """``rec`` with each channel c of ``delays`` read ``delays[c]`` seconds later: a channel
    logged tau late, c_logged(t) = c(t - tau), gives c(t) = c_logged(t + tau) (linear
    interpolation, the end values held). Any state, ``u`` or deflection channel."""
    if not any(delays.values()):
        return rec
    states = np.array(rec.states, dtype=float)
    defl = np.array(rec.deflections, dtype=float)
    u = np.array(rec.u, dtype=float)
    meta = dict(rec.meta)
    logged = meta.get(LOGGED_DEFLECTIONS)
    total = dict(meta.get(DEFLECTION_DELAYS, {}))
    if logged is None:
        logged = np.array(rec.deflections, dtype=float)
    for ch, tau in delays.items():
        if tau == 0.0:
            continue
        if ch == "u":
            u = _shifted(rec.t, u, tau)
        elif ch in DEFLECTIONS:
            j = DEFLECTIONS.index(ch)
            total[ch] = total.get(ch, 0.0) + float(tau)
            defl[:, j] = _shifted(rec.t, logged[:, j], total[ch])
        else:
            j = RECORD_INDEX[ch]
            states[:, j] = _shifted(rec.t, states[:, j], tau)
    if total:
        # the samples as logged and each deflection's delay: the servo reconstruction reads
        # the servo path between the logged samples at the shifted instants
        # (auvtui.sim.inputs.input_arrays), which the linear interpolation above cannot
        meta[LOGGED_DEFLECTIONS] = logged
        meta[DEFLECTION_DELAYS] = total
    return replace(rec, states=states, deflections=defl, u=u, meta=meta)


def _window_slices(n: int, dt: float, window_s: float) -> list[slice]:
    m = max(3, round(window_s / dt))
    out = []
    for a in range(0, n, m):
        b = min(n, a + m)
        if b - a >= max(3, m // 2):
            out.append(slice(a, b))
        elif out:
            out[-1] = slice(out[-1].start, b)
    return out


def _cumtrapz(y: np.ndarray, dt: float) -> np.ndarray:
    out = np.zeros_like(y)
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]), axis=0) * dt
    return out


def _corrected_array(t: np.ndarray, x: np.ndarray, b: float, k: float, tau: float) -> np.ndarray:
    return (_shifted(t, x, tau) - b) / k


def _gains(rec: Record, refs: tuple[str, ...], inputs: tuple[str, ...]) -> np.ndarray:
    """(n, refs, inputs): the kinematic formulas are linear in their inputs (the rates of
    :func:`euler_rates`, the velocities of :func:`ned_velocity`), so each reference rate is
    sum_c g_ac(attitude) c; g_ac is the formula evaluated with input c at 1, the others at 0."""
    n = rec.n
    out = np.zeros((n, len(refs), len(inputs)))
    for j, c in enumerate(inputs):
        unit = {i: (np.ones(n) if i == c else np.zeros(n)) for i in inputs}
        view = _View(rec, unit)
        if refs == ATTITUDE_ANGLES:
            er = euler_rates(view)
            out[:, :, j] = np.stack([er[a] for a in refs], axis=1)
        else:
            out[:, 0, j] = ned_velocity(view)[2]
    return out


@dataclass
class _Prepared:
    """One record of a group: time, window index per sample, the measured references, and
    per (reference, input) the cumulative integrals G = int g c_logged dt and H = int g dt."""

    t: np.ndarray
    win: np.ndarray
    meas: np.ndarray  # (n, refs)
    G: np.ndarray  # (n, refs, inputs)
    H: np.ndarray
    g: np.ndarray  # (n, refs, inputs) the gains
    xs: np.ndarray  # (n, inputs) the inputs smoothed (what a delay shifts)
    dt: float


def _prepare(rec: Record, refs: tuple[str, ...], inputs: tuple[str, ...], window_s: float) -> _Prepared:
    g = _gains(rec, refs, inputs)
    x = np.stack([np.asarray(rec.u if c == "u" else rec[c], float) for c in inputs], axis=1)
    x = np.nan_to_num(x)
    win = np.full(rec.n, -1, dtype=np.int64)
    for k, sl in enumerate(_window_slices(rec.n, rec.dt, window_s)):
        win[sl] = k
    meas = np.stack([np.asarray(rec[a], float) for a in refs], axis=1)
    t = rec.t - rec.t[0]
    from scipy.signal import savgol_filter

    m = max(5, round(SMOOTH_S / rec.dt) | 1)
    xs = savgol_filter(x, m, 2, axis=0, mode="interp") if rec.n > m else x
    return _Prepared(t, win, meas, _cumtrapz(g * x[:, None, :], rec.dt), _cumtrapz(g, rec.dt), g, xs, rec.dt)


@dataclass
class _Group:
    """One kinematic group: the references integrated, the inputs integrated to them, and
    the parameters (input channel, kind); ``shared_delay`` makes one delay act on every
    input (the DVL's u, v, w)."""

    name: str
    refs: tuple[str, ...]
    inputs: tuple[str, ...]
    params: list[tuple[str, str]]
    shared_delay: bool = False

    def errors(self, x: np.ndarray) -> np.ndarray:
        """(inputs, 3): bias, scale, delay of each input for the parameter vector x."""
        E = np.tile(np.array([0.0, 1.0, 0.0]), (len(self.inputs), 1))
        for (ch, kind), v in zip(self.params, x):
            shared = kind == "delay" and self.shared_delay
            for i in range(len(self.inputs)) if shared else [self.inputs.index(ch)]:
                E[i, KIND_INDEX[kind]] = v
        return E

    def residuals(self, x: np.ndarray, prep: _Prepared, scale: np.ndarray) -> np.ndarray:
        """(samples in windows, refs) weighted: measured minus predicted, the window means
        removed: pred_a(t) = sum_c int g_ac (c_logged(s + tau_c) - b_c) / k_c ds, the gains
        g_ac (the attitude) unshifted. A delay shifts the smoothed input (zero phase,
        :data:`SMOOTH_S`) and leaves its noise where it was, c(s + tau) ~ c(s) + cs(s + tau)
        - cs(s): interpolating the noisy samples themselves changes the noise's weight in
        the residual with tau (to half its variance at half a sample)."""
        E = self.errors(x)
        pred = np.zeros_like(prep.meas)
        for j in range(len(self.inputs)):
            b, k, tau = E[j]
            G = prep.G[:, :, j]
            if tau != 0.0:
                xs = prep.xs[:, j]
                shift = np.interp(prep.t + tau, prep.t, xs) - xs
                G = G + _cumtrapz(prep.g[:, :, j] * shift[:, None], prep.dt)
            pred += (G - b * prep.H[:, :, j]) / k
        ok = prep.win >= 0
        e = (prep.meas - pred)[ok]
        wi = prep.win[ok]
        counts = np.bincount(wi)[:, None]
        means = np.stack([np.bincount(wi, weights=e[:, i]) for i in range(e.shape[1])], axis=1) / counts
        return (e - means[wi]) / scale


def _fit_group(
    group: _Group, preps: Sequence[_Prepared], dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(values, stderr, residual RMS per reference) of the group's parameters."""
    from scipy.optimize import least_squares

    kinds = [k for _, k in group.params]
    x0 = np.array([1.0 if k == "scale" else 0.0 for k in kinds])
    lo = np.array([0.5 if k == "scale" else (-MAX_DELAY_S if k == "delay" else -np.inf) for k in kinds])
    hi = np.array([2.0 if k == "scale" else (MAX_DELAY_S if k == "delay" else np.inf) for k in kinds])
    scale = np.ones(len(group.refs))
    steps = np.array([0.05 * dt if k == "delay" else 1e-6 for k in kinds])

    def fun(x: np.ndarray) -> np.ndarray:
        return np.concatenate([group.residuals(x, p, scale).ravel() for p in preps])

    def jac(x: np.ndarray) -> np.ndarray:
        cols = []
        for j in range(len(x)):
            xp, xm = x.copy(), x.copy()
            xp[j] += steps[j]
            xm[j] -= steps[j]
            cols.append((fun(xp) - fun(xm)) / (2 * steps[j]))
        return np.stack(cols, axis=1)

    x = x0
    rms = np.ones(len(group.refs))
    for _ in range(2):  # the second pass with each reference weighted by its own RMS
        x = least_squares(fun, x, jac=jac, bounds=(lo, hi), x_scale="jac", method="trf").x
        E = np.concatenate([group.residuals(x, p, np.ones(len(group.refs))) for p in preps])
        rms = np.sqrt(np.mean(E**2, axis=0))
        scale = np.where(rms > 0, rms, 1.0)
    # the cluster-robust covariance over windows (module docstring)
    p = len(x)
    J = jac(x)
    r = fun(x)
    nref = len(group.refs)
    cluster = np.concatenate(
        [np.repeat(pr.win[pr.win >= 0] + 1_000_000 * i, nref) for i, pr in enumerate(preps)]
    )
    _, cl = np.unique(cluster, return_inverse=True)
    W = int(cl.max()) + 1
    scores = np.stack([np.bincount(cl, weights=J[:, j] * r, minlength=W) for j in range(p)], axis=1)
    Ainv = np.linalg.pinv(J.T @ J)
    cov = Ainv @ (scores.T @ scores) @ Ainv * (W / max(W - p, 1))
    return x, np.sqrt(np.maximum(np.diag(cov), 0.0)), rms


def _moves(recs: Sequence[Record], ch: str, least: float) -> bool:
    """The channel varies by more than ``least`` and by :data:`MIN_SNR` times its white noise
    (a scale factor fitted on a channel whose noise rivals its signal is pulled above 1: the
    larger k, the less of the input's integrated noise is left in the residual)."""
    for rec in recs:
        if not rec.has(ch):
            continue
        x = np.asarray(rec[ch], float)
        x = x[np.isfinite(x)]
        sd = float(np.std(x)) if len(x) else 0.0
        if sd > least and sd > MIN_SNR * noise_sigma(x):
            return True
    return False


def estimate_compatibility(
    records: Sequence[Record], window_s: float = WINDOW_S, mode: str = DEFAULT_MODE
) -> Compatibility:
    """The sensor errors of ``records`` (module docstring), fitted over all of them at once
    (one bias, scale factor and delay per sensor)."""
    params: list[SensorParameter] = []
    rms_out: dict[str, float] = {}
    n_windows: dict[str, int] = {}
    skipped: dict[str, str] = {}
    usable = [r for r in records if r.n >= 10 and r.dt > 0]

    def fit(group: _Group, recs: Sequence[Record]) -> tuple[int, np.ndarray, np.ndarray, np.ndarray] | None:
        # short data: shorter windows, down to MIN_WINDOW_S, for 3 windows per parameter
        total = sum(r.duration for r in recs)
        length = max(MIN_WINDOW_S, min(window_s, total / (3 * len(group.params))))
        preps = [_prepare(r, group.refs, group.inputs, length) for r in recs]
        windows = sum(int(p.win.max()) + 1 for p in preps)
        n_windows[group.name] = windows
        if windows <= 2 * len(group.params):
            skipped[group.name] = f"too short: {windows} windows of {length:g} s"
            return None
        dt = min(r.dt for r in recs)
        x, se, rms = _fit_group(group, preps, dt)
        floors = [
            max(NEGLIGIBLE.get(f"{c} {k}", NEGLIGIBLE[k]), DELAY_FLOOR_DT * dt if k == "delay" else 0.0)
            for c, k in group.params
        ]
        params.extend(
            SensorParameter(group.name, c, k, float(v), float(s), floor=f)
            for (c, k), v, s, f in zip(group.params, x, se, floors)
        )
        return windows, x, se, rms

    # attitude
    att = [r for r in usable if all(r.has(c) for c in ATTITUDE_ANGLES + GYROS)]
    if att:
        ps: list[tuple[str, str]] = []
        for c in GYROS:
            ps.append((c, "bias"))
            if _moves(att, c, MIN_RATE_STD):
                ps += [(c, "scale"), (c, "delay")]
        done = fit(_Group("attitude", ATTITUDE_ANGLES, GYROS, ps), att)
        if done is not None:
            rms_out.update({a: float(v) for a, v in zip(ATTITUDE_ANGLES, done[3])})
    else:
        skipped["attitude"] = "needs phi, theta, psi, p, q, r"
    # depth
    dep = [
        r
        for r in usable
        if all(r.has(c) for c in ("z", "u", "w", "phi", "theta", "psi"))
        and np.all(np.isfinite(np.asarray(r["z"], float)))
    ]
    if dep and any(float(np.ptp(np.asarray(r["z"], float))) > MIN_DEPTH_CHANGE_M for r in dep):
        ps = [("w", "bias")]
        if _moves(dep, "w", MIN_W_STD):
            ps += [("w", "scale"), ("w", "delay")]
        done = fit(_Group("depth", ("z",), ("u", "v", "w"), ps, shared_delay=True), dep)
        if done is not None:
            rms_out["z"] = float(done[3][0])
    else:
        skipped["depth"] = "needs z moving by more than 0.2 m, u, w and the attitude"
    if params:  # significance family-wise: a 5 % chance that any of them is flagged by chance,
        # with a t quantile for the group's windows (few clusters make the sandwich optimistic)
        from scipy.stats import t as student

        level = 1.0 - 0.025 / len(params)
        out = []
        for prm in params:
            dof = n_windows[prm.group] - sum(q.group == prm.group for q in params)
            out.append(replace(prm, z_crit=float(student.ppf(level, max(dof, 1)))))
        params = out
    return Compatibility(tuple(params), rms_out, n_windows, skipped, mode)


def apply_compatibility(
    records: Sequence[Record], mode: str = DEFAULT_MODE, window_s: float = WINDOW_S
) -> tuple[list[Record], Compatibility | None]:
    """The records as identification should see them under ``mode`` (``off``: unchanged, no
        estimate; ``estimate``: unchanged, the errors reported; ``correct``: the significant errors
        removed), and the estimate. The estimate sees the records despiked (a Hampel filter,
    :func:`auvtui.data.conditioning.despike`)."""
    if mode == "off" or not records:
        return list(records), None
    # estimated on despiked copies (a gyro spike pulls a least-squares fit), applied to the
    # records as they are (identification conditions them itself)
    comp = estimate_compatibility([despike(r)[0] for r in records], window_s, mode)
    if mode != "correct" or not comp.significant:
        return list(records), comp
    comp.applied = tuple(p.name for p in comp.significant)
    return [comp.correct(r) for r in records], comp
