"""Decisions by prediction: candidate models compared on held-out data.

For a vehicle outside the model class the output-error optimum, its intervals and a prior
that is only roughly right can each be the worst model at hand, and the training cost cannot
tell. What can is prediction on data the fit did not use, which is what a user wants anyway.
A :class:`Candidate` is a set of prime coefficients put on the prior: the prior itself, the
equation-error estimate, the output-error fit, its pruned refit, the estimates of other term
sets, and *hybrids* that take each group of equations (:data:`GROUPS`: sway and yaw, roll,
heave and pitch) from a different one of those. Every candidate is flown on the held-out
records (:class:`HeldOut`):

* the session's validation logs when it has them;
* otherwise leave-one-maneuver-out over the training records: each training record is flown
  by the candidate as fitted *without* it (:attr:`Candidate.folds`; the prior has none);
* with a single training record and no validation log, nothing: no comparison is made.

The score of a candidate is the mean over held-out records and channels (:data:`CHANNELS`,
those a record has) of the fit % (NRMSE, 100 = the measurement), each fit clipped at
:data:`FIT_FLOOR` so one wild channel cannot decide; a candidate that diverges on any
held-out record is chosen only when every candidate does. When the prior is a candidate, the
chosen model keeps to it: never more than :data:`PRIOR_MARGIN` point below the prior's fit %
on any held-out record in :data:`GUARD_CHANNELS` (:func:`guarded`; the prior keeps to itself).
Among those the choice follows the one-standard-error rule of model selection (:func:`choose`):
among the candidates whose score is within one standard error of the best one's (the standard
error of their paired per-record score difference, :func:`score_se`), the one that changes the
fewest coefficients of the prior; a richer model must predict better than a simpler one by
more than the spread of the held-out score, not by a lead one record gives. The table
(:class:`CandidateTable`, fit % per record and channel) is what results.yaml, the report and
the TUI show.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..data.record import RECORD_INDEX
from ..errors import InputError
from ..model.dynamics import TERM_BY_NAME
from ..model.vehicle import CROSS_FLOW_EXTENT, Vehicle, plausible_prime
from .validate import channel_fit_percent, flies_surge, measured_initial_state

#: the channels a candidate is scored on (those a held-out record has)
CHANNELS: tuple[str, ...] = ("psi", "r", "v", "p", "theta", "w")
#: each fit % is clipped at this before averaging (a diverged record scores it on every channel)
FIT_FLOOR = -100.0
#: groups of equations a hybrid candidate takes from different sources
GROUPS: dict[str, tuple[str, ...]] = {"sway-yaw": ("Y", "N"), "roll": ("K",), "heave-pitch": ("Z", "M")}
#: with the surge equation (a 6-DOF identification) it is a group of its own
SURGE_GROUPS: dict[str, tuple[str, ...]] = {**GROUPS, "surge": ("X",)}
#: hybrids are searched from the best candidate, group by group, for at most this many passes
HYBRID_PASSES = 3
#: the chosen model falls at most this many points below the prior's fit % on any held-out
#: record in any of :data:`GUARD_CHANNELS` (when the prior is a candidate: it keeps to itself)
PRIOR_MARGIN = 1.0
#: the channels of that guard: the heading and yaw rate the steering maneuvers are judged by and
#: the pitch angle of the diving ones. The small signals v, w and p count in the mean score only:
#: their fit % on a real log is set by DVL and gyro noise as much as by the model, and a guard on
#: them would let one such channel of one log veto a model that is better everywhere else
GUARD_CHANNELS: tuple[str, ...] = ("psi", "r", "theta")


@dataclass
class Candidate:
    """A model to compare: ``values`` (prime coefficients put on the prior; the prior holds
    every other one), ``folds`` (record label -> the values fitted without that record, for
    leave-one-maneuver-out; None: the same values for every record), and where it comes from
    (``kind``: prior, equation-error, output-error, pruned, terms, hybrid)."""

    name: str
    kind: str
    values: dict[str, float] = field(default_factory=dict)
    folds: dict[str, dict[str, float]] | None = None
    note: str = ""
    parts: dict[str, str] = field(default_factory=dict)  # hybrid: group -> source candidate

    def values_for(self, label: str | None) -> dict[str, float]:
        """The values to fly on held-out record ``label`` (its fold when there is one)."""
        if label is not None and self.folds is not None and label in self.folds:
            return self.folds[label]
        return self.values

    def vehicle(self, prior: Vehicle, label: str | None = None) -> Vehicle:
        """The prior with this candidate's values (implausible values keep the prior's)."""
        values = {k: v for k, v in self.values_for(label).items() if plausible_prime(v)}
        return prior.with_coefficients(values, name=f"{prior.name}-{slug(self.name)}")


def dof_of(name: str) -> str:
    """The equation a coefficient belongs to (a term's DOF; an added-mass name's first letter;
    the strip cross-flow extent goes with sway and yaw, the equations that estimate it best)."""
    if name == CROSS_FLOW_EXTENT:
        return "Y"
    term = TERM_BY_NAME.get(name)
    return term.dof if term is not None else name[:1]


def slug(text: str) -> str:
    return "-".join("".join(ch if ch.isalnum() else " " for ch in text.lower()).split())


@dataclass
class HeldOut:
    """The records candidates are judged on and how they were chosen (``mode``: ``validation
    logs``, ``leave one maneuver out`` or ``training (in sample)``)."""

    mode: str
    records: list
    by_fold: bool = False  # fly each record with the candidate's fold of that record
    # 6-DOF: every candidate but the prior flies u, the prior when it has a surge model for the
    # record (:func:`auvtui.evaluate.validate.flies_surge`), as the validation does
    surge: bool = False

    @property
    def groups(self) -> dict[str, tuple[str, ...]]:
        """The groups of equations hybrids take from different candidates."""
        return SURGE_GROUPS if self.surge else GROUPS

    @property
    def labels(self) -> list[str]:
        return [r.label for r in self.records]


@dataclass
class CandidateScore:
    """One candidate on the held-out records: fit % per record and channel, the records it
    diverged on, and the score (mean clipped fit %)."""

    name: str
    kind: str
    fits: dict[str, dict[str, float]]
    diverged: list[str]
    score: float
    changed: int  # coefficients that differ from the prior

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "kind": self.kind,
            "score": self.score,
            "changed": self.changed,
            "diverged": list(self.diverged),
            "fit_pct": {k: dict(v) for k, v in self.fits.items()},
        }


@dataclass
class CandidateTable:
    """The comparison: held-out mode and records, every candidate's score, the chosen one and
    why (see the module docstring)."""

    mode: str
    records: list[str]
    scores: list[CandidateScore]
    chosen: str
    reason: str
    candidates: dict[str, Candidate] = field(default_factory=dict)

    def score_of(self, name: str) -> CandidateScore | None:
        return next((s for s in self.scores if s.name == name), None)

    @property
    def chosen_candidate(self) -> Candidate:
        return self.candidates[self.chosen]

    def ranked(self) -> list[CandidateScore]:
        """Eligible (never diverged) first, then by score."""
        return sorted(self.scores, key=lambda s: (bool(s.diverged), -s.score))

    def to_dict(self) -> dict:
        return {
            "held_out": self.mode,
            "records": list(self.records),
            "chosen": self.chosen,
            "reason": self.reason,
            "channels": list(CHANNELS),
            "fit_floor_pct": FIT_FLOOR,
            "candidates": [s.to_dict() for s in self.ranked()],
        }


def fits_of(
    prior: Vehicle, candidate: Candidate, heldout: HeldOut
) -> tuple[dict[str, dict[str, float]], list[str]]:
    """Fit % per held-out record (label -> channel -> %) of ``candidate``, and the records it
    diverged on (fit :data:`FIT_FLOOR` there on every channel the record has)."""
    return fits_many(prior, [candidate], heldout)[0]


def fits_many(
    prior: Vehicle, candidates: Sequence[Candidate], heldout: HeldOut
) -> list[tuple[dict[str, dict[str, float]], list[str]]]:
    """:func:`fits_of` of several candidates, each held-out record flown by all of them in one
    compiled parallel call (:func:`auvtui.sim.replay.replay_many`)."""
    from ..sim.replay import replay_many

    out: list[tuple[dict[str, dict[str, float]], list[str]]] = [({}, []) for _ in candidates]
    if not candidates:
        return out
    for rec in heldout.records:
        label = rec.label if heldout.by_fold else None
        vehicles, unusable = [], set()
        for i, c in enumerate(candidates):
            try:
                vehicles.append(c.vehicle(prior, label))
            except InputError:  # e.g. a hybrid's added mass: a mass matrix not positive definite
                vehicles.append(prior)
                unusable.add(i)
        names = [c for c in CHANNELS if rec.has(c) and np.all(np.isfinite(rec[c]))]
        x0 = measured_initial_state(rec)
        # as in the validation: every identified candidate flies u, the prior when it can
        fly = [
            heldout.surge and (c.kind != "prior" or flies_surge(v, rec)) for c, v in zip(candidates, vehicles)
        ]
        for surge in sorted(set(fly)):
            idx = [i for i, f in enumerate(fly) if f == surge]
            X, status = replay_many([vehicles[i] for i in idx], rec, x0, surge=surge)
            for j, i in enumerate(idx):
                fits, diverged = out[i]
                if not status[j].ok or i in unusable:
                    diverged.append(rec.label)
                    fits[rec.label] = dict.fromkeys(names, FIT_FLOOR)
                    continue
                fits[rec.label] = {c: channel_fit_percent(rec, c, X[j, :, RECORD_INDEX[c]]) for c in names}
    return out


def score_of(fits: Mapping[str, Mapping[str, float]]) -> float:
    """Mean over records and channels of the fit %, each clipped at :data:`FIT_FLOOR`."""
    vals = [
        max(v, FIT_FLOOR) if math.isfinite(v) else FIT_FLOOR for row in fits.values() for v in row.values()
    ]
    return float(np.mean(vals)) if vals else math.nan


def changed(prior: Vehicle, candidate: Candidate) -> int:
    return sum(
        1 for k, v in candidate.values.items() if k in prior.coefficients and v != prior.coefficients[k]
    )


def score(prior: Vehicle, candidate: Candidate, heldout: HeldOut) -> CandidateScore:
    return score_many(prior, [candidate], heldout)[0]


def score_many(prior: Vehicle, candidates: Sequence[Candidate], heldout: HeldOut) -> list[CandidateScore]:
    """:func:`score` of several candidates at once (one flight per record)."""
    return [
        CandidateScore(c.name, c.kind, fits, diverged, score_of(fits), changed(prior, c))
        for c, (fits, diverged) in zip(candidates, fits_many(prior, candidates, heldout))
    ]


def best(scores: Sequence[CandidateScore]) -> CandidateScore:
    """The highest score among candidates that never diverged (among all when each did); the
    first listed wins a tie."""
    pool = [s for s in scores if not s.diverged] or list(scores)
    return max(pool, key=lambda s: s.score if math.isfinite(s.score) else -math.inf)


def below_prior(candidate: CandidateScore, prior: CandidateScore) -> float:
    """How far ``candidate`` falls below ``prior`` at worst: the largest drop of its fit % under
    the prior's over the held-out records and :data:`GUARD_CHANNELS` (each clipped at
    :data:`FIT_FLOOR`, a channel the candidate lacks at the floor; 0 when it is never below)."""
    drop = 0.0
    for label, row in prior.fits.items():
        for channel, base in row.items():
            if channel not in GUARD_CHANNELS:
                continue
            value = candidate.fits.get(label, {}).get(channel, math.nan)
            if math.isfinite(base) and math.isfinite(value):
                drop = max(drop, max(base, FIT_FLOOR) - max(value, FIT_FLOOR))
            elif math.isfinite(base):
                drop = max(drop, max(base, FIT_FLOOR) - FIT_FLOOR)
    return drop


def guarded(scores: Sequence[CandidateScore]) -> list[CandidateScore]:
    """The candidates that keep to the prior: never more than :data:`PRIOR_MARGIN` points below
    its fit % on any held-out record in :data:`GUARD_CHANNELS` (the prior keeps to itself). All of them
    when the prior is not a candidate (simulated training data)."""
    prior = next((s for s in scores if s.kind == "prior"), None)
    if prior is None:
        return list(scores)
    return [s for s in scores if below_prior(s, prior) <= PRIOR_MARGIN]


def record_scores(s: CandidateScore) -> dict[str, float]:
    """Per held-out record: the mean over its channels of the clipped fit % (the score's terms)."""
    return {label: score_of({label: row}) for label, row in s.fits.items()}


def score_se(a: CandidateScore, b: CandidateScore) -> float:
    """The standard error of ``a``'s score minus ``b``'s, from their paired per-record scores
    (the standard deviation of the per-record differences over the square root of the
    records): how far the mean difference would move with other held-out records of the same
    kind. 0 with fewer than two records in common (nothing to estimate it from)."""
    ra, rb = record_scores(a), record_scores(b)
    d = [ra[k] - rb[k] for k in ra if k in rb and math.isfinite(ra[k]) and math.isfinite(rb[k])]
    if len(d) < 2:
        return 0.0
    return float(np.std(d, ddof=1) / math.sqrt(len(d)))


def choose(scores: Sequence[CandidateScore]) -> tuple[CandidateScore, CandidateScore]:
    """The one-standard-error rule: among the candidates that never diverged (all when each
    did), those whose score is within :func:`score_se` of the best one's (:func:`best`), the
    one that changes the fewest coefficients of the prior (the higher score among equals, then
    the first listed). Returns the chosen and the best; a richer model is chosen only when it
    predicts better than a simpler one by more than the spread of the held-out score. The
    prior itself (kind ``prior``) is chosen only as the best: it is the absence of an
    identified model (``nothing usable``), not a simpler one; hybrids that keep some of its
    groups are simpler ones."""
    top = best(scores)
    pool = [s for s in scores if bool(s.diverged) == bool(top.diverged) and math.isfinite(s.score)]
    # the prior is no simpler model of the data but none identified: it wins only by its score
    rivals = [s for s in pool if s.kind != "prior" and s is not top]
    near = [top] + [s for s in rivals if top.score - s.score <= score_se(top, s)]
    win = min(near, key=lambda s: (s.changed, -s.score))
    if win.changed == top.changed and win.score == top.score:
        win = top
    return win, top


def hybrid(sources: Mapping[str, Candidate], prior: Vehicle) -> Candidate:
    """The candidate taking each group's coefficients from ``sources[group]`` (its folds too)."""
    values: dict[str, float] = {}
    labels: set[str] = set()
    for c in sources.values():
        if c.folds:
            labels |= set(c.folds)
    folds: dict[str, dict[str, float]] | None = {lab: {} for lab in labels} if labels else None
    for group, src in sources.items():
        dofs = SURGE_GROUPS[group]
        for k, v in src.values.items():
            if dof_of(k) in dofs:
                values[k] = v
        if folds is not None:
            for lab in folds:
                for k, v in src.values_for(lab).items():
                    if dof_of(k) in dofs:
                        folds[lab][k] = v
    names = {g: s.name for g, s in sources.items()}
    label = ", ".join(f"{''.join(SURGE_GROUPS[g])} {short(names[g])}" for g in sources)
    return Candidate(f"hybrid {label}", "hybrid", values, folds, parts=names)


#: short names of the base candidates in hybrid names
SHORT = {
    "prior": "prior",
    "equation error": "EE",
    "output error": "OE",
    "output error, first fit": "OE-first",
    "output error, pruned": "OE-pruned",
}


def short(name: str) -> str:
    """A base candidate's short name (``equation error, constant terms`` -> ``EE+constant terms``)."""
    if name in SHORT:
        return SHORT[name]
    if name.startswith("equation error, "):
        return "EE+" + name[len("equation error, ") :]
    return name


def compare(
    prior: Vehicle,
    candidates: Sequence[Candidate],
    heldout: HeldOut,
    hybrids: bool = True,
    progress: Callable[[str], None] | None = None,
) -> CandidateTable:
    """Score every candidate on ``heldout``, then search hybrids (each group of
    ``heldout.groups`` from another candidate) from the best one, group by group, keeping a change only when it
    raises the score, for at most :data:`HYBRID_PASSES` passes; returns the table with the
    winner (:func:`choose` over every candidate scored)."""
    cands = {c.name: c for c in candidates}
    scores = {s.name: s for s in score_many(prior, candidates, heldout)}
    if progress:
        progress(f"{len(scores)} candidates flown on {len(heldout.records)} held-out records")
    sources = [c for c in candidates]
    if hybrids and len(sources) > 1:
        top = best(list(scores.values()))
        groups = heldout.groups
        current = {g: cands[top.name] for g in groups}
        current_score = top
        for _ in range(HYBRID_PASSES):
            improved = False
            for g in groups:
                trials = []
                for src in sources:
                    if src.name == current[g].name:
                        continue
                    trial = dict(current)
                    trial[g] = src
                    cand = trial[g] if len({s.name for s in trial.values()}) == 1 else hybrid(trial, prior)
                    trials.append((trial, cand))
                new = [c for _, c in trials if c.name not in scores]
                for c, sc in zip(new, score_many(prior, new, heldout)):
                    cands[c.name], scores[c.name] = c, sc
                for trial, cand in trials:
                    s = scores[cand.name]
                    if best([current_score, s]) is s and s.score > current_score.score:
                        current, current_score, improved = trial, s, True
            if not improved:
                break
    table_scores = list(scores.values())
    kept = guarded(table_scores)
    win, top = choose(kept)
    n_div = sum(bool(s.diverged) for s in table_scores)
    reason = f"best mean fit % over {len(heldout.records)} held-out records ({heldout.mode})"
    if win is not top:
        reason = (
            f"fewest changed coefficients ({win.changed}) within one standard error "
            f"({score_se(top, win):.2f}) of the best mean fit % over {len(heldout.records)} held-out "
            f"records ({heldout.mode}; best: {top.name}, {top.score:.2f}, {top.changed} changed)"
        )
    reason += f"; {n_div} candidates diverged on some record" if n_div else ""
    overall = best(table_scores)
    prior_score = next((s for s in table_scores if s.kind == "prior"), None)
    if prior_score is not None and overall not in kept and not overall.diverged:
        reason += (
            f"; {len(table_scores) - len(kept)} candidates fell more than {PRIOR_MARGIN:g} point below"
            f" the prior in {'/'.join(GUARD_CHANNELS)} on some record (the best of them, {overall.name}, by"
            f" {below_prior(overall, prior_score):.1f})"
        )
    return CandidateTable(heldout.mode, heldout.labels, table_scores, win.name, reason, cands)


def table_text(table: CandidateTable, top: int = 8, channels: Sequence[str] = ("psi", "r")) -> str:
    """The comparison as a few lines of text: the best ``top`` candidates (the prior and the
    chosen always), their score and the fit % of ``channels`` per held-out record."""
    ranked = table.ranked()
    keep = ranked[:top]
    for name in (table.chosen, "prior"):
        s = table.score_of(name)
        if s is not None and s not in keep:
            keep.append(s)
    head = f"Candidate models on {len(table.records)} held-out records ({table.mode}): mean fit % (clipped at {FIT_FLOOR:g})"
    lines = [head]
    width = max(len(s.name) for s in keep) if keep else 10
    width = min(width, 60)
    for s in keep:
        mark = "*" if s.name == table.chosen else " "
        per = "  ".join(
            "/".join(f"{s.fits[r].get(c, math.nan):.0f}" for c in channels)
            for r in table.records
            if r in s.fits
        )
        name = s.name if len(s.name) <= width else s.name[: width - 3] + "..."
        note = f"  diverged on {len(s.diverged)}" if s.diverged else ""
        lines.append(f"{mark} {name:<{width}}  {s.score:8.2f}  {per}{note}")
    lines.append(
        f"  (per record: {'/'.join(channels)} fit %, in the order: " + ", ".join(table.records) + ")"
    )
    lines.append(f"chosen: {table.chosen} ({table.reason})")
    return "\n".join(lines)
