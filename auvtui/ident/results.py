"""What identification returns: a :class:`CoefficientResult` per coefficient (value,
share, VIF, interval and verdict), a :class:`DofResult` per equation and the whole
:class:`Identification`, which applies itself to a vehicle."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..model.vehicle import MAX_PRIME, Vehicle, plausible_prime
from .options import IdentifyOptions
from .solvers import FitDiagnostics
from .stepwise import StepwiseResult
from .termsets import SELECT, TermSet

if TYPE_CHECKING:  # pragma: no cover
    from .refine import RefineResult

VERDICTS = ("identified", "not identifiable", "not excited", "fit failed", "implausible")
EQUATION_VERDICTS = ("converged", "fallback", "failed", "not excited")
COLLINEAR_VIF = 10.0  # VIF above this is reported as collinear (a warning, not a verdict)


@dataclass
class CoefficientResult:
    name: str
    dof: str
    regressor: str
    reference: float | None
    identified: float | None  # None: not excited, nothing to identify
    share_pct: float
    vif: float
    excited: bool
    identifiable: bool
    reason: str
    # uncertainty: standard error and 95 % interval of ``identified``, and where they
    # come from (``uncertainty``: "equation-error" regression or "output-error");
    # ``start``: the equation-error value an output-error refinement started from;
    # ``stderr_mc``: the spread over Monte Carlo noise seeds (``--monte-carlo N``)
    stderr: float | None = None
    ci95: tuple[float, float] | None = None
    uncertainty: str = ""
    start: float | None = None
    stderr_mc: float | None = None
    # the outcome, one of VERDICTS: identified, not identifiable, not excited, fit failed,
    # implausible (only "identified" and "not identifiable" values enter the identified model)
    verdict: str = ""
    reference_is_truth: bool = True  # False for measured data: the reference is only the prior
    # after an output-error refinement: the refined model holds the prior (``reference``) for
    # this coefficient, not ``identified`` (pruned, not refined, or an implausible refit)
    kept_at_prior: bool = False
    # with ``terms: select``: whether stepwise selection kept the term (None: no selection)
    selected: bool | None = None
    # the value the identified model holds when it is neither the fit nor the prior (a rejected
    # coefficient holding a better-predicting candidate's value, or the chosen candidate model's)
    held: float | None = None

    @property
    def status(self) -> str:
        """The verdict as it stands now (a later refinement may change ``identified`` and
        ``identifiable``): one of VERDICTS."""
        if self.verdict in ("fit failed", "not excited"):
            return self.verdict
        if not self.excited:
            return "not excited"
        if self.identified is not None and not abs(self.identified) <= MAX_PRIME:
            return "implausible"
        if self.verdict == "implausible":
            return "implausible"
        return "identified" if self.identifiable else "not identifiable"

    @property
    def usable(self) -> bool:
        """The value is a real estimate (it enters the identified model)."""
        return self.status in ("identified", "not identifiable")

    @property
    def collinear(self) -> bool:
        """VIF above 10, the usual rule of thumb for strong collinearity: the value
        is fragile under noise even when noise-free data pins it down."""
        return bool(self.vif > COLLINEAR_VIF)

    @property
    def error_pct(self) -> float | None:
        """Error of the fit ``identified`` against the reference, only when the reference
        is the truth (simulated data)."""
        return self._error_of(self.identified)

    @property
    def model_value(self) -> float | None:
        """The value the identified model holds (what ``identified-model.yaml`` writes):
        the prior when :attr:`kept_at_prior`, else ``identified`` (None: not excited)."""
        if self.identified is None:
            return None
        if self.held is not None:
            return self.held
        return self.reference if self.kept_at_prior else self.identified

    @property
    def model_error_pct(self) -> float | None:
        """:attr:`error_pct` of :attr:`model_value`."""
        return self._error_of(self.model_value)

    def _error_of(self, value: float | None) -> float | None:
        if not self.reference_is_truth:
            return None
        if value is None or self.reference is None or self.reference == 0.0:
            return None
        return 100.0 * abs(value - self.reference) / abs(self.reference)


@dataclass
class DofResult:
    dof: str
    terms: tuple[str, ...]
    condition_number: float
    diagnostics: FitDiagnostics | None
    excited: bool
    note: str = ""
    # converged, fallback, failed or not excited (see EQUATION_VERDICTS)
    verdict: str = ""


@dataclass
class Identification:
    options: IdentifyOptions
    coefficients: dict[str, CoefficientResult]
    dofs: dict[str, DofResult]
    n_samples: int
    seconds: float
    warnings: list[str] = field(default_factory=list)
    refinement: RefineResult | None = None  # set by auvtui.ident.refine.refine_identification
    despiked: dict[str, int] | None = None  # channel: samples the Hampel filter replaced (None: off)
    derivatives_used: str = ""  # the method ``auto`` resolved to, e.g. "savgol 0.5 s"
    # the model the decision by prediction chose (:mod:`auvtui.ident.decisions`): its values
    # (put on the prior by apply_to) and its name; None: the fit's own model
    model_values: dict[str, float] | None = None
    decided_by: str = ""
    term_set: TermSet | None = None  # the model structure fitted (the selected one with ``select``)
    selection: dict[str, StepwiseResult] = field(default_factory=dict)  # per equation, ``select``
    # added-mass terms ``free`` names, estimated by the equation error too (prime; empty: none)
    added_mass: dict[str, float] = field(default_factory=dict)
    # geometry the equation error estimates with its terms (the strip cross-flow terms'
    # ``cross_flow_extent``); put on the prior with the coefficients
    geometry: dict[str, float] = field(default_factory=dict)

    def structure(self) -> dict[str, Any] | None:
        """The model structure when it is not the seed model's default (for results.yaml):
        the options that chose it, the term set fitted, and what the refinement compared
        and how it reconstructed the inputs. None for a default identification."""
        from .refine.options import CHANNELS
        from .termsets import full_term_set

        o = self.options
        out: dict[str, Any] = {}
        if o.model != "5dof":
            out["model"] = o.model
        if o.extra_terms:
            out["extra_terms"] = list(o.extra_terms)
        if o.terms == SELECT:
            out["terms"] = SELECT
            out["selected"] = {d: list(r.terms) for d, r in self.dofs.items() if d in self.selection}
        if o.free:
            out["free"] = list(o.free)
        out |= self.geometry
        ref = self.refinement
        if ref is not None and (ref.channels != CHANNELS or ref.reconstruction != "linear"):
            out["channels"] = list(ref.channels)
            out["inputs"] = ref.reconstruction
        if not out:
            return None
        default = full_term_set(IdentifyOptions(dofs=o.dofs, constant_terms=o.constant_terms), False)
        ts = self.term_set
        if ts is not None:
            out["term_set"] = {
                "name": ts.name,
                "added": [k for k in ts.terms if k not in default.terms],
                "without": [k for k in default.terms if k not in ts.terms],
            }
        return out

    def left_out(self) -> dict[str, float]:
        """The terms stepwise selection left out: 0 in the identified model."""
        return {k: 0.0 for k, c in self.coefficients.items() if c.selected is False}

    @property
    def usable(self) -> bool:
        """At least one coefficient was identified: the run produced a result."""
        return any(c.status == "identified" for c in self.coefficients.values())

    def kept_reference(self) -> list[str]:
        """Excited coefficients whose identified value was not used (fit failed or implausible)."""
        return [k for k, c in self.coefficients.items() if c.excited and not c.usable]

    def identified_values(self) -> dict[str, float]:
        return {k: c.identified for k, c in self.coefficients.items() if c.identified is not None}

    def apply_to(self, vehicle: Vehicle, name: str | None = None) -> Vehicle:
        """``vehicle`` with the identified coefficients (excited ones only; a term
        the data did not excite, whose fit failed or whose value is implausible keeps
        its reference value). After an output-error refinement: the refined model
        (coefficients not refined keep the value of ``vehicle``, the prior; an
        implausible refined value too). After a decision by prediction: the chosen model
        (its values hold the terms stepwise selection left out at 0, except the prior's)."""
        if self.model_values is not None:
            values = {k: v for k, v in self.model_values.items() if plausible_prime(v)}
            return vehicle.with_coefficients(values, name=name or f"{vehicle.name}-identified")
        left_out = self.left_out() | self.geometry
        if self.refinement is not None:
            values = {k: v for k, v in self.refinement.model_values.items() if plausible_prime(v)}
            return vehicle.with_coefficients(
                {**left_out, **values}, name=name or f"{vehicle.name}-identified"
            )
        updates = {
            k: c.identified
            for k, c in self.coefficients.items()
            if c.excited and c.usable and c.identified is not None
        }
        return vehicle.with_coefficients({**left_out, **updates}, name=name or f"{vehicle.name}-identified")
