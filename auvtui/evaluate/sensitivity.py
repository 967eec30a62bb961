"""Sensitivity analysis, the paper's model-reduction step.

For a maneuver set and a vehicle, each non-zero coefficient is perturbed and the
maneuvers re-simulated (all runs in compiled batches):

* *zero-value* sensitivity: the coefficient set to zero;
* *change-value* sensitivity: the coefficient changed by +-``change_pct`` % (the
  larger of the two responses is kept).

The response change of a run is 100 - fit % of the perturbed response against
the unperturbed one, averaged over the signals psi, r, v, p, theta, w that move
(a signal whose unperturbed RMS variation is below 1e-9 is skipped), then over the
maneuvers; a maneuver whose run diverges counts 100 %. Ranking by zero-value sensitivity
gives the reduced model: the terms whose zero-value sensitivity reaches
``zero_threshold_pct`` (the zero-value model), plus those whose change-value
sensitivity reaches ``change_threshold_pct`` (the change-value additions).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..model.dynamics import TERMS
from ..model.maneuvers import Maneuver
from ..model.vehicle import Vehicle
from ..progress import ProgressCallback
from ..sim.simulate import SimResult, simulate_many
from .ittc import fit_percent

SIGNALS = ("psi", "r", "v", "p", "theta", "w")


@dataclass
class TermSensitivity:
    name: str
    dof: str
    value: float
    zero_pct: float
    change_pct: float
    rank: int = 0
    keep: str = ""  # "zero-value", "change-value" or "" (dropped)


@dataclass
class SensitivityResult:
    terms: list[TermSensitivity]
    zeros: list[str]  # coefficients that are zero in the vehicle (nothing to perturb)
    change_pct: float
    zero_threshold_pct: float
    change_threshold_pct: float

    @property
    def reduced_terms(self) -> list[str]:
        return [t.name for t in self.terms if t.keep]

    def rank_of(self, name: str) -> int | None:
        for t in self.terms:
            if t.name == name:
                return t.rank
        return None


def response_change(base: Sequence[SimResult], other: Sequence) -> float:
    """Mean over maneuvers of the mean over moving signals of 100 - fit %; a
    maneuver whose run diverged counts 100."""
    per_maneuver = []
    for b, o in zip(base, other):
        if not isinstance(o, SimResult):
            per_maneuver.append(100.0)
            continue
        values = []
        for name in SIGNALS:
            y = b[name]
            if np.sqrt(np.mean((y - y.mean()) ** 2)) < 1e-9:
                continue
            values.append(min(100.0, 100.0 - fit_percent(y, o[name])))
        per_maneuver.append(float(np.mean(values)) if values else 0.0)
    return float(np.mean(per_maneuver)) if per_maneuver else 0.0


def sensitivity(
    vehicle: Vehicle,
    maneuvers: Sequence[Maneuver],
    speed: float,
    dt: float,
    names: Sequence[str] | None = None,
    change_pct: float = 10.0,
    zero_threshold_pct: float = 1.0,
    change_threshold_pct: float = 0.5,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
) -> SensitivityResult:
    names = [t.name for t in TERMS] if names is None else list(names)
    active = [n for n in names if vehicle.coefficients[n] != 0.0]
    zeros = [n for n in names if vehicle.coefficients[n] == 0.0]
    variants = [vehicle]
    for n in active:
        c = vehicle.coefficients[n]
        variants += [
            vehicle.with_coefficients({n: 0.0}),
            vehicle.with_coefficients({n: c * (1 + change_pct / 100)}),
            vehicle.with_coefficients({n: c * (1 - change_pct / 100)}),
        ]
    # every variant follows the unperturbed vehicle's command program (same deflections)
    programs = [m.program(vehicle) for m in maneuvers]
    runs = [(v, m, speed, prog) for v in variants for m, prog in zip(maneuvers, programs)]
    k = len(maneuvers)
    sims = simulate_many(runs, dt=dt, progress=progress, cancel=cancel, errors="return")
    base = sims[:k]
    for b in base:
        if not isinstance(b, SimResult):
            raise b
    terms = []
    by_name = {t.name: t for t in TERMS}
    for i, n in enumerate(active):
        off = k * (1 + 3 * i)
        zero = response_change(base, sims[off : off + k])
        plus = response_change(base, sims[off + k : off + 2 * k])
        minus = response_change(base, sims[off + 2 * k : off + 3 * k])
        terms.append(TermSensitivity(n, by_name[n].dof, vehicle.coefficients[n], zero, max(plus, minus)))
    terms.sort(key=lambda t: (-t.zero_pct, -t.change_pct))
    for rank, t in enumerate(terms, 1):
        t.rank = rank
        if t.zero_pct >= zero_threshold_pct:
            t.keep = "zero-value"
        elif t.change_pct >= change_threshold_pct:
            t.keep = "change-value"
    return SensitivityResult(terms, zeros, change_pct, zero_threshold_pct, change_threshold_pct)
