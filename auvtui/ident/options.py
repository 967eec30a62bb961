"""How to identify: the derivative, despiking and refinement choices and
:class:`IdentifyOptions`, the settings every identification step reads."""

from __future__ import annotations

from dataclasses import dataclass

from .. import checks
from ..model.dynamics import DOFS
from .solvers import SOLVERS

DERIVATIVE_METHODS = ("auto", "paper", "central", "savgol", "measured")
DESPIKE_MODES = ("auto", "on", "off")
#: ``identification.refine``: ``none`` keeps the equation-error estimate; ``output-error``
#: refines it against the measured trajectories (:mod:`auvtui.ident.refine`); ``auto`` (the default)
#: is ``output-error`` on measured data (a log, or a run with sensor noise) and ``none`` on
#: noise-free runs, where the equation error is already exact
REFINE_METHODS = ("auto", "none", "output-error")


@dataclass(frozen=True)
class IdentifyOptions:
    """How to identify: derivative method, solver and its settings, the equations
    and terms, and the identifiability thresholds. (Sessions use the checked
    subclass :class:`auvtui.sessions.session.IdentificationSettings`.)"""

    derivatives: str = "auto"
    solver: str = "ols"  # best with the despiking filter on (README, "Noise and outliers")
    C: float | None = None
    epsilon: float | None = None
    ridge_alpha: float = 1e-6
    dofs: tuple[str, ...] = DOFS
    terms: tuple[str, ...] | None = None
    share_threshold_pct: float = 1.0
    vif_threshold: float = 1000.0
    savgol_window_s: float | None = None  # None: auto, from the sample interval
    savgol_order: int = 3  # cubic: better than quartic on noisy data (README)
    constant_terms: bool = False
    refine: str = "auto"
    interval_pct: float = 5.0  # flagged identifiable only with a 95 % interval within +- this % of the value
    despike: str = "auto"  # auto (measured data only) | on | off: Hampel pre-filter
    despike_window: int = 7  # samples (odd)
    despike_threshold: float = 3.0  # scaled MADs

    def __post_init__(self) -> None:
        """The solver and its C and epsilon are checked here, once for every caller."""
        checks.choice(self.solver, "solver", SOLVERS)
        checks.choice(self.refine, "refine", REFINE_METHODS)
        object.__setattr__(
            self,
            "interval_pct",
            checks.number(
                self.interval_pct,
                "interval_pct",
                lo=0.0,
                lo_open=True,
                hi=1000.0,
                allowed="a half-width in % of the value, 0 < interval_pct <= 1000",
            ),
        )
        if self.C is not None:
            object.__setattr__(self, "C", checks.svr_C(self.C, "C"))
        if self.epsilon is not None:
            object.__setattr__(
                self, "epsilon", checks.svr_epsilon(self.epsilon, "epsilon", hi=checks.EPSILON_MAX)
            )
