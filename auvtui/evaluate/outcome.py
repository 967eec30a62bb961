"""The outcome of a run, judged by prediction, and the exit code of ``--batch``.

``outcome`` is one of:

* ``ok``: something was identified, every equation's fit converged (directly or through its
  fallback), no value is implausible, the identified model flies every validation entry, and
  on measured validation logs it predicts better than the prior on each of them;
* ``partial``: something usable, but some of that fails: an equation's fit failed, a value is
  implausible, the identified model diverges on a validation entry (never ``ok`` then), or it
  predicts worse than the prior on some validation log (:class:`LogOutcome` says which);
* ``nothing usable``: with measured training data and a candidate comparison, no candidate
  model predicts the held-out data better than the prior (by more than one standard error of
  the score: :func:`auvtui.evaluate.candidates.choose`; the prior is then what
  identified-model.yaml holds); without a comparison (simulated data, or nothing held out),
  no coefficient could be identified.

``--batch`` exits 1 for ``nothing usable`` and 0 otherwise (docs/batch.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from .candidates import CHANNELS, FIT_FLOOR, CandidateTable
from .validate import ValidationResult

if TYPE_CHECKING:  # pragma: no cover
    from ..ident.identify import Identification

OUTCOMES = ("ok", "partial", "nothing usable")


def mean_fit(fits: dict[str, float]) -> float:
    """Mean over the candidate channels of a fit table, each clipped at FIT_FLOOR."""
    vals = [max(fits[c], FIT_FLOOR) for c in CHANNELS if c in fits and math.isfinite(fits[c])]
    return sum(vals) / len(vals) if vals else math.nan


@dataclass(frozen=True)
class LogOutcome:
    """One validation log: the mean fit % (psi, r, v, p, theta, w, clipped) of the identified
    model and of the prior, and whether the identified one predicts better (None when neither
    flew it)."""

    label: str
    identified: float
    prior: float
    diverged: bool
    prior_diverged: bool

    @property
    def better(self) -> bool | None:
        if self.diverged:
            return False
        if self.prior_diverged:
            return True
        if not (math.isfinite(self.identified) and math.isfinite(self.prior)):
            return None
        return self.identified > self.prior

    def text(self) -> str:
        if self.diverged:
            return f"{self.label}: the identified model diverges"
        verdict = {True: "better than", False: "worse than", None: "not compared with"}[self.better]
        prior = "diverges" if self.prior_diverged else f"{self.prior:.1f} %"
        return f"{self.label}: {verdict} the prior (mean fit {self.identified:.1f} % against {prior})"

    def to_dict(self) -> dict:
        return {
            "log": self.label,
            "better_than_prior": self.better,
            "mean_fit_pct": self.identified,
            "prior_mean_fit_pct": self.prior,
            "diverged": self.diverged,
            "prior_diverged": self.prior_diverged,
        }


@dataclass
class Outcome:
    """``status`` (one of :data:`OUTCOMES`), the reasons, and per validation log whether the
    identified model predicts better than the prior."""

    status: str
    reasons: list[str] = field(default_factory=list)
    logs: list[LogOutcome] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        return 1 if self.status == "nothing usable" else 0

    def line(self) -> str:
        return f"outcome: {self.status}" + (f" ({'; '.join(self.reasons)})" if self.reasons else "")

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "reasons": list(self.reasons),
            "validation_logs": [lo.to_dict() for lo in self.logs],
        }


def log_outcomes(validation: Sequence[ValidationResult]) -> list[LogOutcome]:
    """The identified model against the prior on every measured validation log."""
    out = []
    for v in validation:
        if not v.measured:
            continue
        out.append(
            LogOutcome(
                v.maneuver,
                mean_fit(v.fit_pct) if not v.error else math.nan,
                mean_fit(v.fit_prior_pct) if not v.prior_error else math.nan,
                v.error is not None,
                v.prior_error is not None,
            )
        )
    return out


def decide_outcome(
    identification: Identification,
    validation: Sequence[ValidationResult],
    candidates: CandidateTable | None = None,
    measured: bool = False,
) -> Outcome:
    """The outcome (module docstring) of an identification, its validation and, with measured
    training data, the candidate comparison."""
    logs = log_outcomes(validation)
    judged = measured and candidates is not None and candidates.score_of("prior") is not None
    if judged and candidates is not None and candidates.chosen == "prior":
        # the one-standard-error rule keeps the prior when no candidate beats it by more
        # than the spread of the held-out score (the table's reason then says so)
        margin = " by more than one standard error" if candidates.reason.startswith("fewest changed") else ""
        return Outcome(
            "nothing usable",
            [
                f"no candidate model predicts the held-out data ({candidates.mode}) better than the prior{margin}"
            ],
            logs,
        )
    # judged by prediction, a model that beats the prior is usable even when no single
    # coefficient's interval is narrow enough to flag it identifiable
    if not judged and not identification.usable:
        return Outcome("nothing usable", ["no coefficient could be identified"], logs)
    reasons = []
    failed = [d for d, r in identification.dofs.items() if r.verdict == "failed"]
    if failed:
        reasons.append(f"fit failed for {', '.join(failed)}")
    implausible = [k for k, c in identification.coefficients.items() if c.status == "implausible"]
    if implausible:
        reasons.append(f"implausible values for {', '.join(implausible)}")
    kept = [k for k in identification.kept_reference() if k not in implausible]
    if kept and not failed:
        reasons.append(f"the identified model keeps the reference value of {', '.join(kept)}")
    diverged = [v.maneuver for v in validation if v.error]
    if diverged:
        reasons.append(f"the identified model diverges on {', '.join(diverged)}")
    worse = [lo.label for lo in logs if lo.better is False and not lo.diverged]
    if worse:
        reasons.append(f"it predicts worse than the prior on {', '.join(worse)}")
    return Outcome("partial" if reasons else "ok", reasons, logs)
