"""The candidate models of an identification and the decision between them.

:mod:`auvtui.evaluate.candidates` flies and scores candidates on held-out data; this module
makes them from what identification produced:

* ``prior``: the session's vehicle (only for measured training data: for simulated runs the
  prior is the model that made the data, so it is not offered, and the coefficients the
  intervals reject go back to it as before);
* ``equation error``: the regression estimate;
* one equation-error estimate per *term set* of :data:`TERM_SETS` the session does not use
  already (e.g. the constant terms Y_0, K_0, N_0, a propeller's roll torque): each is an
  identification with other terms, offered as a candidate (a term set is one entry, so new
  model terms become candidates by adding one);
* ``output error``: the refined model, and beside it the first fit (every free coefficient)
  and the pruned refit when those differ;
* hybrids of all of these, group of equations by group (:func:`auvtui.evaluate.candidates.compare`).

Held-out data: the session's validation logs; else leave-one-maneuver-out over the training
records (each candidate also carries its values fitted without each record: exact
equation-error refits, one Gauss-Newton step for output error); with one training
record and no validation log nothing is held out and nothing is compared (the fit's own model
stays). :func:`decide` returns the table and :func:`hold` makes the identification hold the
chosen model.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..data.record import Record
from ..errors import InputError
from ..evaluate.candidates import Candidate, CandidateTable, HeldOut, best, compare, score_many
from ..model.vehicle import Vehicle, plausible_prime
from ..progress import ProgressCallback, emit
from .identify import Identification, IdentifyOptions, condition, identify


@dataclass(frozen=True)
class TermSet:
    """Another set of model terms to identify and offer as a candidate: ``overrides`` of the
    identification options and ``groups`` of :data:`~auvtui.ident.termsets.EXTRA_TERM_GROUPS`
    added to the session's ``extra_terms`` (applied only when they change the options)."""

    name: str
    description: str
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)
    groups: tuple[str, ...] = ()
    free: tuple[str, ...] = ()  # added to the session's ``free`` (the equation error's added mass)

    def options(self, options: IdentifyOptions) -> IdentifyOptions | None:
        """The session's ``options`` with this term set, None when that changes nothing (the
        session uses these terms already) or when the session lists its terms."""
        if isinstance(options.terms, (list, tuple)):
            return None
        groups = tuple(options.extra_terms) + tuple(g for g in self.groups if g not in options.extra_terms)
        free = tuple(options.free) + tuple(f for f in self.free if f not in options.free)
        same = all(getattr(options, k, None) == v for k, v in self.overrides.items())
        if same and groups == tuple(options.extra_terms) and free == tuple(options.free):
            return None
        return dataclasses.replace(options, **self.overrides, extra_terms=groups, free=free)

    def applies(self, options: IdentifyOptions) -> bool:
        return self.options(options) is not None


#: the term sets tried beside the session's own (equation error, each one candidate): one
#: entry each, so that new model terms become candidates by adding one. (The equation error's
#: added mass, ``free=("added_mass",)``, is not among them: on NPS AUV II's logs it let the
#: mean score choose sway-yaw equations 14 points below the prior on the 10 deg turn's r.)
TERM_SETS: list[TermSet] = [
    TermSet(
        "constant terms",
        "the constant force and moment terms Y_0, K_0, N_0 (a trim offset, a propeller's roll torque)",
        {"constant_terms": True},
    ),
    TermSet(
        "cross-flow terms",
        "the cross-flow drag moments M_ww w V and N_vv v V of a torpedo hull (Prestero's M_w|w|, N_v|v|)",
        groups=("cross_flow",),
    ),
    TermSet(
        "cross-flow and constant terms",
        "the cross-flow drag moments M_ww, N_vv and the constant terms Y_0, K_0, N_0",
        {"constant_terms": True},
        groups=("cross_flow",),
    ),
    TermSet(
        "constant rate damping",
        "the rate damping K_p, M_q, N_r speed-independent (K_p0 c p, M_q0 c q, N_r0 c r)",
        groups=("constant_rate_damping",),
    ),
    TermSet(
        "cross-flow terms, constant rate damping",
        "the cross-flow drag moments M_ww, N_vv and speed-independent rate damping K_p0, M_q0, N_r0",
        groups=("cross_flow", "constant_rate_damping"),
    ),
    TermSet(
        "strip cross-flow",
        "the hull's cross-flow drag as strip integrals Y_cf, N_cf, Z_cf, M_cf in place of the quadratic damping",
        groups=("strip_cross_flow",),
    ),
    TermSet(
        "strip cross-flow, constant rate damping",
        "the strip cross-flow integrals Y_cf, N_cf, Z_cf, M_cf and speed-independent rate damping K_p0, M_q0, N_r0",
        groups=("strip_cross_flow", "constant_rate_damping"),
    ),
    TermSet(
        "strip cross-flow, constant rate damping, sway-yaw added mass",
        "the strip cross-flow integrals, speed-independent rate damping and the sway-yaw added-mass "
        "coupling N_vdot, Y_rdot estimated with them (the prior's coupling is rarely known)",
        groups=("strip_cross_flow", "constant_rate_damping"),
        free=("N_vdot", "Y_rdot"),
    ),
]


def equation_error_values(identification: Identification) -> dict[str, float]:
    """The values an equation-error identification puts in its model (usable and plausible;
    the terms stepwise selection left out at 0)."""
    return (
        identification.left_out()
        | dict(identification.added_mass)
        | dict(identification.geometry)
        | {
            k: float(c.identified)
            for k, c in identification.coefficients.items()
            if c.excited and c.usable and c.identified is not None and plausible_prime(c.identified)
        }
    )


def heldout_data(
    validation_records: Sequence[Record], training_records: Sequence[Record], surge: bool = False
) -> HeldOut | None:
    """The validation logs, else leave-one-maneuver-out over the training records; None with a
    single training record and no validation log (nothing is held out: an in-sample
    comparison would always favour the model with the most coefficients). ``surge``: a 6-DOF
    identification (candidates fly u where they can, the surge equation is a hybrid group)."""
    if validation_records:
        return HeldOut("validation logs", list(validation_records), surge=surge)
    if len(training_records) >= 2:
        return HeldOut("leave one maneuver out", list(training_records), by_fold=True, surge=surge)
    return None


def equation_error_folds(
    records: Sequence[Record],
    prior: Vehicle,
    options: IdentifyOptions,
    reference_is_truth: bool,
    cancel: threading.Event | None = None,
) -> dict[str, dict[str, float]]:
    """Per training record: the equation-error values fitted without it (a record whose
    removal leaves too little to fit keeps the full fit's values: no entry). The records are
    conditioned (despiked) once, not per fold."""
    out = {}
    clean, _ = condition(records, options)
    options = dataclasses.replace(options, despike="off")
    for k, rec in enumerate(records):
        rest = [r for j, r in enumerate(clean) if j != k]
        try:
            fold = identify(rest, prior, options, reference_is_truth=reference_is_truth, cancel=cancel)
        except InputError:
            continue
        out[rec.label] = equation_error_values(fold)
    return out


def base_candidates(
    identification: Identification,
    records: Sequence[Record],
    prior: Vehicle,
    options: IdentifyOptions,
    heldout: HeldOut | None,
    measured: bool,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
) -> list[Candidate]:
    """The prior (measured data only), the equation-error estimate and the term sets'
    estimates (measured data only), with their leave-one-out folds when ``heldout`` needs them."""
    out = []
    if measured:
        out.append(Candidate("prior", "prior", {}, None, f"the session's vehicle {prior.name}"))
    truth = not measured
    by_fold = heldout is not None and heldout.by_fold
    folds = equation_error_folds(records, prior, options, truth, cancel) if by_fold else None
    out.append(Candidate("equation error", "equation-error", equation_error_values(identification), folds))
    if not measured:
        return out
    for ts in TERM_SETS:
        maybe = ts.options(options)
        if maybe is None:
            continue
        opts = maybe
        emit(progress, "identify", 1.0, f"identifying with {ts.name}")
        try:
            ident = identify(records, prior, opts, reference_is_truth=truth, cancel=cancel)
        except InputError:
            continue
        f = equation_error_folds(records, prior, opts, truth, cancel) if by_fold else None
        out.append(
            Candidate(f"equation error, {ts.name}", "terms", equation_error_values(ident), f, ts.description)
        )
    return out


def refinement_chooser(
    prior: Vehicle, base: Sequence[Candidate], heldout: HeldOut
) -> Callable[[list[Candidate]], Candidate]:
    """The chooser the refinement asks which candidate's values its rejected coefficients keep:
    the best-predicting of the prior, the equation-error estimate and what it offers."""
    pool = [c for c in base if c.kind in ("prior", "equation-error")]

    def choose(extra: list[Candidate]) -> Candidate:
        cands = pool + list(extra)
        scores = score_many(prior, cands, heldout)
        win = best(scores)
        return next(c for c in cands if c.name == win.name)

    return choose


def refined_candidates(identification: Identification) -> list[Candidate]:
    """The refinement's candidates: the refined model, and the first fit and the pruned refit
    when they differ from it."""
    ref = identification.refinement
    if ref is None:
        return []
    zero = identification.left_out() | identification.geometry  # as the refinement flew them
    out = [
        Candidate(
            "output error", "output-error", zero | ref.model_values, ref.folds or None, f"the {ref.kept}"
        )
    ]
    if ref.first_values and ref.first_values != ref.model_values:
        out.append(
            Candidate(
                "output error, first fit", "output-error", zero | ref.first_values, ref.first_folds or None
            )
        )
    if ref.pruned_values is not None and ref.pruned_values != ref.model_values:
        out.append(
            Candidate(
                "output error, pruned",
                "pruned",
                zero | ref.pruned_values,
                None,
                f"the rejected coefficients at the {ref.held_from}'s values",
            )
        )
    return out


def decide(
    prior: Vehicle,
    candidates: Sequence[Candidate],
    heldout: HeldOut,
    progress: ProgressCallback | None = None,
) -> CandidateTable:
    """The candidate table (hybrids searched) and its winner."""

    def say(message: str) -> None:
        emit(progress, "validate", 0.0, message)

    emit(
        progress,
        "validate",
        0.0,
        f"comparing {len(candidates)} candidate models on {len(heldout.records)} held-out records",
    )
    return compare(prior, candidates, heldout, hybrids=True, progress=say)


def hold(identification: Identification, table: CandidateTable, prior: Vehicle) -> Identification:
    """``identification`` holding the chosen candidate: its coefficients' model values (the
    value identified-model.yaml holds; ``kept_at_prior`` where that is the prior's) and
    :attr:`Identification.model_values`."""
    chosen = table.chosen_candidate
    values = {k: v for k, v in chosen.values.items() if plausible_prime(v)}
    coefs = {}
    for name, c in identification.coefficients.items():
        if c.identified is None:
            coefs[name] = c
            continue
        value = values.get(name, prior.coefficients.get(name))
        if value is None:
            coefs[name] = c
            continue
        at_prior = value == prior.coefficients.get(name)
        if value == c.identified:
            coefs[name] = dataclasses.replace(c, held=None, kept_at_prior=False)
        elif at_prior:
            coefs[name] = dataclasses.replace(c, held=None, kept_at_prior=True)
        else:
            coefs[name] = dataclasses.replace(c, held=float(value), kept_at_prior=False)
    return dataclasses.replace(
        identification, coefficients=coefs, model_values=values, decided_by=table.chosen
    )
