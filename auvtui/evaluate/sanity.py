"""Physics sanity of an identified model, and the fin sign convention of the logs.

A fit that matches the training data can still hold values no vehicle has. Checked here:

* **damping signs**: the terms that damp a motion (:data:`DAMPING_TERMS`: sway Y_v, Y_vv,
  heave Z_w, Z_ww, roll K_p, K_pp, pitch M_q, M_qq, yaw N_r, N_rr) must be negative (a
  force against the velocity); a positive one destabilises the motion it belongs to (a
  positive K_pp made the replay's roll diverge);
* **linear stability at trim**: the eigenvalues of the model linearised about its straight
  run at the design speed (states v, w, p, q, r, phi, theta; fins at zero); an eigenvalue with
  a positive real part is an unstable mode, reported with the states it moves and whether the
  prior has it too (some torpedoes are slightly unstable in yaw by design);
* **control derivatives against the prior's sign** (Y_dr, N_dr, Z_ds, M_ds, Z_db, M_db): a
  flipped sign is a reversed fin convention far more often than a discovery;
* **the fin sign convention of the logs, before the fit** (:func:`fin_signs`): the prior is
  flown on each training log in short windows from the measured state and the change of the
  yaw rate (pitch rate) it predicts from the logged rudder (stern and bow planes) is
  correlated with the measured change, once with the logged sign and once with it negated;
  when the negated sign fits clearly better the log's convention is the other one and the
  hint is the one line ``scale: {dr: -1}``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..model.dynamics import STATE_INDEX, rates_many
from ..model.vehicle import Vehicle, kernel_params, plausible_prime
from .validate import measured_initial_state, window_starts

#: damping terms: stability needs each of them negative
DAMPING_TERMS: dict[str, str] = {
    "Y_v": "sway",
    "Y_vv": "sway",
    "Z_w": "heave",
    "Z_ww": "heave",
    "K_p": "roll",
    "K_pp": "roll",
    "M_q": "pitch",
    "M_qq": "pitch",
    "N_r": "yaw",
    "N_rr": "yaw",
    "Y_cf": "sway",  # the strip cross-flow drag (strip_cross_flow)
    "Z_cf": "heave",
    "M_cf": "pitch",
    "N_cf": "yaw",
}
#: speed-independent rate damping (``constant_rate_damping``) and the u-proportional term it
#: stands for: checked like it where that term is 0 (with both, only their sum at a speed
#: must damp, so neither alone is checked)
SPEED_INDEPENDENT_DAMPING: dict[str, str] = {"K_p0": "K_p", "M_q0": "M_q", "N_r0": "N_r"}
DAMPING_TERMS.update({k: DAMPING_TERMS[v] for k, v in SPEED_INDEPENDENT_DAMPING.items()})
#: control derivatives and their surface
CONTROL_TERMS: dict[str, str] = {
    "Y_dr": "dr",
    "N_dr": "dr",
    "Z_ds": "ds",
    "M_ds": "ds",
    "Z_db": "db",
    "M_db": "db",
}
#: the states of the linearised model
LINEAR_STATES: tuple[str, ...] = ("v", "w", "p", "q", "r", "phi", "theta")
#: an eigenvalue is unstable when its real part exceeds this x U / L
UNSTABLE_TOL = 1e-3
#: fin sign check: each surface and the rate it drives
FIN_CHANNEL: dict[str, str] = {"dr": "r", "ds": "q", "db": "q"}
FIN_WINDOW_S = 10.0  # windows of the fin sign check (s)
FIN_MOVED_RAD = math.radians(0.5)  # a surface whose std is below this does not count
FIN_REVERSED_CORR = 0.5  # the negated sign correlates at least this well ...
FIN_MARGIN = 0.3  # ... and this much better than the logged one


@dataclass(frozen=True)
class FinSign:
    """The fin sign check of one surface over the training logs: the correlation of the
    measured rate change with the prior's prediction from the logged deflection and from the
    negated one, and the verdict."""

    surface: str
    channel: str
    corr: float
    corr_negated: float
    samples: int

    @property
    def reversed(self) -> bool:
        return self.corr_negated >= FIN_REVERSED_CORR and self.corr_negated - self.corr >= FIN_MARGIN

    @property
    def hint(self) -> str:
        return f"scale: {{{self.surface}: -1}}"

    def message(self, prior: str) -> str:
        return (
            f"fin sign: {self.surface} looks reversed against the prior {prior} (its {self.channel} "
            f"predicted from the logged {self.surface} correlates {self.corr:+.2f} with the measured "
            f"{self.channel}, {self.corr_negated:+.2f} with {self.surface} negated); if the logs use the "
            f"other convention, give their entries {self.hint}"
        )

    def to_dict(self) -> dict:
        return {
            "surface": self.surface,
            "channel": self.channel,
            "corr": self.corr,
            "corr_negated": self.corr_negated,
            "samples": self.samples,
            "reversed": self.reversed,
            "hint": self.hint if self.reversed else None,
        }


@dataclass(frozen=True)
class Mode:
    """An eigenvalue of the linearised model and the states its mode moves most."""

    real: float
    imag: float
    states: tuple[str, ...]

    def text(self) -> str:
        im = f" {'+' if self.imag >= 0 else '-'} {abs(self.imag):.3g}i" if abs(self.imag) > 1e-12 else ""
        return f"{self.real:+.3g}{im} 1/s ({', '.join(self.states)})"


@dataclass
class Stability:
    """Linear stability of a model at its trim: the eigenvalues, the unstable modes."""

    speed: float
    eigenvalues: list[complex]
    unstable: list[Mode]
    trim: dict[str, float]

    @property
    def stable(self) -> bool:
        return not self.unstable

    def to_dict(self) -> dict:
        return {
            "speed_m_s": self.speed,
            "stable": self.stable,
            "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues],
            "unstable": [m.text() for m in self.unstable],
            "trim": dict(self.trim),
        }


@dataclass
class Sanity:
    """Every finding about a model (see the module docstring); :meth:`warnings` gives the lines
    results.yaml's ``warnings`` carries."""

    model: str = ""
    prior: str = ""
    # (name, value, prior value, where: "model" (identified-model.yaml holds it) or "fit")
    damping: list[tuple[str, float, float, str]] = field(default_factory=list)
    control: list[tuple[str, float, float, str]] = field(default_factory=list)  # sign against the prior
    stability: Stability | None = None
    prior_stability: Stability | None = None
    fin_signs: list[FinSign] = field(default_factory=list)

    @property
    def less_stable_than_prior(self) -> bool:
        """The identified model has more unstable modes than the prior, or one growing more
        than twice as fast (a prior that is itself slightly unstable is no finding)."""
        st, pst = self.stability, self.prior_stability
        if st is None or st.stable:
            return False
        if pst is None or pst.stable or len(st.unstable) > len(pst.unstable):
            return True
        return st.unstable[0].real > 2.0 * pst.unstable[0].real

    @property
    def destabilising(self) -> bool:
        """A damping term of the identified model with the destabilising sign, or the model less
        stable at its trim than the prior."""
        return any(w == "model" for *_, w in self.damping) or self.less_stable_than_prior

    def warnings(self) -> list[str]:
        out = [f.message(self.prior) for f in self.fin_signs if f.reversed]
        for name, value, prior, where in self.damping:
            out.append(
                f"physics: {name} = {value * 1e5:+.6g}e-5 {_where(where)} destabilises "
                f"{DAMPING_TERMS[name]} (a damping term must be negative; prior {prior * 1e5:+.6g}e-5)"
            )
        for name, value, prior, where in self.control:
            surface = CONTROL_TERMS[name]
            out.append(
                f"physics: {name} = {value * 1e5:+.6g}e-5 {_where(where)} has the opposite sign of "
                f"the prior's {prior * 1e5:+.6g}e-5: a reversed {surface} convention? (scale: "
                f"{{{surface}: -1}} on the log entries)"
            )
        st, pst = self.stability, self.prior_stability
        if st is not None and not st.stable and self.less_stable_than_prior:
            prior_note = (
                "the prior is stable"
                if pst is not None and pst.stable
                else "the prior has unstable modes too"
                if pst is not None
                else ""
            )
            out.append(
                f"physics: the identified model is unstable at its trim ({st.speed:.3g} m/s): "
                + "; ".join(m.text() for m in st.unstable)
                + (f"; {prior_note}" if prior_note else "")
            )
        return out

    def to_dict(self) -> dict:
        return {
            "model": self.model,
            "prior": self.prior,
            "damping_sign": [{"name": n, "value": v, "prior": p, "in": w} for n, v, p, w in self.damping],
            "control_sign": [{"name": n, "value": v, "prior": p, "in": w} for n, v, p, w in self.control],
            "stability": self.stability.to_dict() if self.stability else None,
            "prior_stability": self.prior_stability.to_dict() if self.prior_stability else None,
            "fin_signs": [f.to_dict() for f in self.fin_signs],
            "warnings": self.warnings(),
        }


def _where(where: str) -> str:
    if where == "model":
        return "in the identified model"
    return "in the fit (the identified model holds another value)"


def damping_signs(
    values: Mapping[str, float], prior: Vehicle, where: str = "model"
) -> list[tuple[str, float, float, str]]:
    """(name, value, prior value, ``where``) of every damping term in ``values`` that is positive."""
    out = []
    for name in DAMPING_TERMS:
        v = values.get(name)
        base = SPEED_INDEPENDENT_DAMPING.get(name)
        if base is not None and values.get(base, prior.coefficients.get(base, 0.0)) != 0.0:
            continue
        if v is not None and math.isfinite(v) and v > 0.0:
            out.append((name, float(v), float(prior.coefficients.get(name, 0.0)), where))
    return out


def control_signs(
    values: Mapping[str, float], prior: Vehicle, where: str = "model"
) -> list[tuple[str, float, float, str]]:
    """(name, value, prior value, ``where``) of every control derivative whose sign is the
    prior's opposite (both non-zero)."""
    out = []
    for name in CONTROL_TERMS:
        v, p = values.get(name), prior.coefficients.get(name, 0.0)
        if (
            v is not None
            and math.isfinite(v)
            and v != 0.0
            and p != 0.0
            and math.copysign(1.0, v) != math.copysign(1.0, p)
        ):
            out.append((name, float(v), float(p), where))
    return out


def _rates(vehicle: Vehicle, speed: float) -> Callable[[np.ndarray], np.ndarray]:
    params = kernel_params(vehicle, speed)
    idx = [STATE_INDEX[s] for s in LINEAR_STATES]
    n_states = len(STATE_INDEX)

    def f(x: np.ndarray) -> np.ndarray:
        full = np.zeros((1, n_states))
        full[0, idx] = x
        return rates_many(full, np.zeros((1, 3)), params)[0, idx]

    return f


def linear_stability(vehicle: Vehicle, speed: float | None = None) -> Stability:
    """Eigenvalues of ``vehicle`` linearised about its trim at ``speed`` (default: its design
    speed): the straight run with the fins at zero, found by Newton from the zero state (a
    constant force or moment, e.g. a propeller torque, heels it). Central differences."""
    from scipy.optimize import root

    U = float(speed if speed is not None else vehicle.design_speed)
    f = _rates(vehicle, U)
    x0 = np.zeros(len(LINEAR_STATES))
    try:
        sol = root(f, x0, method="hybr")
        trim = sol.x if sol.success and np.all(np.isfinite(sol.x)) and np.max(np.abs(sol.x[5:])) < 0.5 else x0
    except (ValueError, FloatingPointError):
        trim = x0
    scale = np.array([U, U, U / vehicle.L, U / vehicle.L, U / vehicle.L, 1.0, 1.0])
    h = 1e-6 * scale
    n = len(LINEAR_STATES)
    A = np.zeros((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h[j]
        A[:, j] = (f(trim + e) - f(trim - e)) / (2.0 * h[j])
    lam, V = np.linalg.eig(A)
    tol = UNSTABLE_TOL * U / vehicle.L
    unstable = []
    for k in np.argsort(-lam.real):
        if lam[k].real > tol:
            comp = np.abs(V[:, k]) * scale
            comp = comp / max(float(comp.max()), 1e-300)
            states = tuple(LINEAR_STATES[i] for i in np.argsort(-comp) if comp[i] > 0.3)
            unstable.append(Mode(float(lam[k].real), float(lam[k].imag), states))
    return Stability(U, [complex(x) for x in lam], unstable, dict(zip(LINEAR_STATES, map(float, trim))))


def model_sanity(
    model: Vehicle,
    prior: Vehicle,
    speed: float | None = None,
    fit: Mapping[str, float] | None = None,
    sign_unknown: Collection[str] = (),
) -> Sanity:
    """The damping and control signs and the linear stability of ``model`` (the identified
    vehicle) against ``prior``; ``fit``: further values to check the signs of (the fit's, when
    the model holds others). ``sign_unknown``: terms whose 95 % interval holds zero: the data do
    not give their sign (a zero term of the prior fitted as +1e-8), so it is not judged; the
    linear stability still judges the model as a whole."""
    values = {
        k: v
        for k, v in model.coefficients.items()
        if v != prior.coefficients.get(k) and k not in sign_unknown
    }
    # the fit's own values wherever the model holds another (the prior's or a candidate's)
    others = {
        k: v
        for k, v in (fit or {}).items()
        if plausible_prime(v) and v != model.coefficients.get(k) and k not in sign_unknown
    }
    out = Sanity(model=model.name, prior=prior.name)
    out.damping = damping_signs(values, prior)
    out.control = control_signs(values, prior)
    # a fit value is named only where the model's own value does not already say the same
    said = {d[0] for d in out.damping + out.control}
    others = {k: v for k, v in others.items() if k not in said}
    out.damping += damping_signs(others, prior, "fit")
    out.control += control_signs(others, prior, "fit")
    try:
        out.stability = linear_stability(model, speed)
        out.prior_stability = linear_stability(prior, speed)
    except (ValueError, np.linalg.LinAlgError):
        out.stability = None
    return out


def fin_signs(records: Sequence, prior: Vehicle, window_s: float = FIN_WINDOW_S) -> list[FinSign]:
    """The fin sign check (module docstring) of every surface that moves in ``records``."""
    from ..sim.replay import replay

    out = []
    for surface, channel in FIN_CHANNEL.items():
        col = ("dr", "ds", "db").index(surface)
        used = [
            r
            for r in records
            if r.has(channel)
            and np.all(np.isfinite(r.deflections[:, col]))
            and float(np.std(r.deflections[:, col])) > FIN_MOVED_RAD
        ]
        if not used:
            continue
        meas, pred, pred_neg = [], [], []
        for rec in used:
            starts = window_starts(rec.n, rec.dt, window_s) or [0]
            bounds = starts[1:] + [rec.n]
            negated = np.array(rec.deflections, dtype=float)
            negated[:, col] = -negated[:, col]
            flipped = replace(rec, deflections=negated)
            j = STATE_INDEX[channel]
            for s, e in zip(starts, bounds):
                if e - s < 5:
                    continue
                y = np.asarray(rec.states[s:e, j], float)
                runs = []
                for r in (rec, flipped):
                    sub = r.slice(s, e)
                    flown = replay(prior, sub, measured_initial_state(sub), errors="return")
                    runs.append(np.asarray(flown.states[:, j], float))
                ok = np.isfinite(y) & np.isfinite(runs[0]) & np.isfinite(runs[1])
                if ok.sum() < 5:
                    continue
                meas.append(y[ok] - y[ok][0])
                pred.append(runs[0][ok] - runs[0][ok][0])
                pred_neg.append(runs[1][ok] - runs[1][ok][0])
        if not meas:
            continue
        m, p, q = np.concatenate(meas), np.concatenate(pred), np.concatenate(pred_neg)
        out.append(FinSign(surface, channel, _corr(m, p), _corr(m, q), len(m)))
    return out


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    """Correlation about zero (the changes from each window's start)."""
    den = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / den if den > 0 else 0.0
