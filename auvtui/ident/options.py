"""How to identify: the derivative, despiking and refinement choices and
:class:`IdentifyOptions`, the settings every identification step reads."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .. import checks
from ..errors import InputError
from ..fields import Field, check_all
from ..model.dynamics import ALL_TERMS, DOFS, TERM_BY_NAME, TERMS
from .refine.options import CHANNELS as REFINE_CHANNELS
from .refine.options import latency_channels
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
    solver: str = "ols"  # best with the despiking filter on (docs/measurement.md, "Noise and outliers")
    C: float | None = None
    epsilon: float | None = None
    ridge_alpha: float = 1e-6
    dofs: tuple[str, ...] = DOFS
    terms: tuple[str, ...] | str | None = None  # None: every term; a list; or "select" (stepwise)
    share_threshold_pct: float = 1.0
    vif_threshold: float = 1000.0
    savgol_window_s: float | None = None  # None: auto, from the sample interval
    savgol_order: int = 3  # cubic: better than quartic on noisy data (docs/measurement.md)
    constant_terms: bool = False
    refine: str = "auto"
    interval_pct: float = 5.0  # flagged identifiable only with a 95 % interval within +- this % of the value
    despike: str = "auto"  # auto (measured data only) | on | off: Hampel pre-filter
    despike_window: int = 7  # samples (odd)
    despike_threshold: float = 3.0  # scaled MADs
    # the model structure (auvtui.ident.termsets): 5dof or 6dof, extra term groups, what the
    # output error frees besides the coefficients, the inputs between samples, the channels
    model: str = "5dof"
    extra_terms: tuple[str, ...] = ()
    free: tuple[str, ...] = ()
    inputs: str = "auto"
    output_channels: tuple[str, ...] | None = None
    latency: tuple[str, ...] = ()  # channels whose latency the output-error fit estimates

    def __post_init__(self) -> None:
        """The solver, C, epsilon, refine and interval_pct, and the structure options, are
        checked here, once for every caller (:data:`CHECKED_BY_OPTIONS`); a session checks
        every field."""
        check_all((f for f in IDENTIFICATION_FIELDS if f.name in CHECKED_BY_OPTIONS), self)
        from .termsets import check_structure

        for key, value in check_structure(self).items():
            object.__setattr__(self, key, value)


#: the longest Savitzky-Golay window: on the 20/20 zigzag the worst identifiable error is
#: 0.07 % at 0.5 s, 0.8 % at 1 s, 26 % at 2 s and 256 % at 3 s (noise-free)
MAX_SAVGOL_WINDOW_S = 2.5


def _check_dofs(value: Any, where: str, done: Mapping[str, Any]) -> tuple[str, ...]:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise InputError(
            f"expected a list, got {checks.describe(value)}",
            field=where,
            allowed="a list of " + ", ".join(DOFS),
        )
    dofs = tuple(value)
    if not dofs:
        raise InputError("no DOF given", field=where, allowed="a non-empty list of " + ", ".join(DOFS))
    for k, d in enumerate(dofs):
        checks.choice(d, f"{where}[{k}]", DOFS)
        if d in dofs[:k]:
            raise InputError(
                f"{d} is listed twice",
                field=f"{where}[{k}]",
                allowed="each of " + ", ".join(DOFS) + " at most once",
            )
    return dofs


def _check_terms(value: Any, where: str, done: Mapping[str, Any]) -> tuple[str, ...] | str:
    """``select`` (stepwise selection), or a reduced model: term names of the DOFs in ``dofs``
    (and of the surge equation X: :func:`auvtui.ident.termsets.check_structure` checks those
    against ``model``), each once, at least one per DOF."""
    from .termsets import SELECT, SURGE

    if value == SELECT:
        return SELECT
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise InputError(
            f"expected a list, got {checks.describe(value)}",
            field=where,
            allowed="null (every term), select (stepwise selection) or a list of term names",
        )
    terms = tuple(value)
    dofs = tuple(done["dofs"]) + (SURGE,)
    names = ", ".join(t.name for t in ALL_TERMS if t.dof in dofs)
    if not terms:
        raise InputError("empty term list", field=where, allowed="null (every term) or a list of: " + names)
    for k, name in enumerate(terms):
        if not isinstance(name, str) or name not in TERM_BY_NAME:
            raise InputError(f"unknown term {checks.shown(name)}", field=f"{where}[{k}]", allowed=names)
        if TERM_BY_NAME[name].dof not in dofs:
            raise InputError(
                f"term {name} belongs to DOF {TERM_BY_NAME[name].dof}, which is not in dofs",
                field=f"{where}[{k}]",
                allowed=names,
            )
        if name in terms[:k]:
            raise InputError(
                f"term {name} is listed twice", field=f"{where}[{k}]", allowed="each term at most once"
            )
    for d in done["dofs"]:
        if not any(TERM_BY_NAME[n].dof == d for n in terms):
            raise InputError(
                f"no term of DOF {d} is listed",
                field=where,
                allowed=f"at least one term per DOF in dofs, or remove {d} from dofs",
            )
    return terms


def _check_odd(value: int, where: str, done: Mapping[str, Any]) -> int:
    if value % 2 == 0:
        raise InputError(
            f"{value} is even",
            field=where,
            allowed="an odd number of samples 3..101 (the sample in the middle)",
        )
    return value


#: the channels a latency can be estimated for (``identification.latency``): the deflections
#: and the fitted outputs (:mod:`auvtui.ident.refine.latency`)
LATENCY_CHANNELS: tuple[str, ...] = ("dr", "ds", "db") + REFINE_CHANNELS + ("u", "z")


def _check_latency(value: Any, where: str, done: Mapping[str, Any]) -> tuple[str, ...]:
    allowed = (
        "a list of " + ", ".join(LATENCY_CHANNELS) + ", fins (one latency of dr, ds, db together) "
        "or channels joined by + (one latency shared): the latencies estimated"
    )
    if value is None:
        return ()
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise InputError(f"expected a list, got {checks.describe(value)}", field=where, allowed=allowed)
    out: list[str] = []
    seen: set[str] = set()
    for k, c in enumerate(value):
        if not isinstance(c, str) or not all(x in LATENCY_CHANNELS for x in latency_channels(c)):
            raise InputError(f"unknown channel {checks.shown(c)}", field=f"{where}[{k}]", allowed=allowed)
        for x in latency_channels(c):
            if x in seen:
                raise InputError(f"{x} is listed twice", field=f"{where}[{k}]", allowed=allowed)
            seen.add(x)
        out.append(str(c))
    return tuple(out)


#: The ``identification:`` block, in the order of :class:`IdentifyOptions` (and of the file's
#: keys). A new setting is an attribute of IdentifyOptions and one line here: its check, its
#: error, the block's key list and the TUI's identification form follow.
# fmt: off
IDENTIFICATION_FIELDS: tuple[Field, ...] = (
    Field("derivatives", "choice", choices=DERIVATIVE_METHODS, label="derivatives",
          help="how accelerations are obtained from the logged states"),
    Field("solver", "choice", choices=SOLVERS, label="solver", help="the equation-error regression"),
    Field("C", "number", nullable=True, lo=0.0, lo_open=True, hi=checks.C_MAX,
          allowed=f"a number, 0 < C <= {checks.C_MAX:g}", label="C", hint="blank: the solver's default",
          help="the SVR's weight of the loss; null: the solver's scale-free default"),
    Field("epsilon", "number", nullable=True, lo=0.0, hi=checks.EPSILON_MAX,
          allowed=f"a fraction of the target's rms, 0 <= epsilon <= {checks.EPSILON_MAX:g}", label="epsilon",
          hint="blank: default; fraction of rms", help="the SVR's tube half-width as a fraction of the target's RMS"),
    Field("ridge_alpha", "number", lo=0.0, lo_open=True, allowed="a number > 0", label="ridge alpha",
          help="the ridge solver's penalty"),
    Field("dofs", choices=DOFS, check=_check_dofs, form="multi", label="DOFs", help="the equations identified"),
    Field("terms", nullable=True, choices=tuple(t.name for t in TERMS), check=_check_terms, form="multi",
          label="terms", help="null: every term of the DOFs; select: stepwise selection; else a reduced model"),
    Field("share_threshold_pct", "number", lo=0.0, hi=100.0, allowed="a percentage 0..100", unit="%",
          label="share thr. %", help="a coefficient under this share of its equation's force is not identifiable"),
    Field("vif_threshold", "number", lo=1.0, allowed="a number >= 1", label="VIF threshold",
          help="a coefficient whose variance inflation factor is above this is not identifiable"),
    Field("savgol_window_s", "number", nullable=True, lo=0.0, lo_open=True, hi=MAX_SAVGOL_WINDOW_S,
          allowed="null (auto, from the sample interval) or a "
          f"window length in s, > 2 dt and <= {MAX_SAVGOL_WINDOW_S:g}"
          " (longer windows smooth the maneuver itself away)",
          unit="s", label="savgol win. s", hint="blank: from the sample rate",
          help="the Savitzky-Golay window; null: from the sample interval"),
    Field("savgol_order", "integer", lo=2, hi=6, label="savgol order", help="the Savitzky-Golay polynomial order"),
    Field("constant_terms", "flag", allowed="true (also identify Y_0, K_0, N_0) or false", label="const. terms",
          help="also identify the constant terms Y_0, K_0, N_0"),
    Field("refine", "choice", choices=REFINE_METHODS, label="refine", help="the output-error refinement"),
    Field("interval_pct", "number", lo=0.0, lo_open=True, hi=1000.0,
          allowed="a half-width in % of the value, 0 < interval_pct <= 1000", unit="%", label="interval %",
          hint="flagged identifiable: 95 % interval within +- this % of the value",
          help="identifiable only with a 95 % interval within +- this % of the value"),
    Field("despike", "choice", choices=DESPIKE_MODES, label="despike", help="the Hampel pre-filter"),
    Field("despike_window", "integer", lo=3, hi=101, check=_check_odd, unit="samples", label="despike window",
          hint="odd, samples", help="the Hampel window (odd)"),
    Field("despike_threshold", "number", lo=0.0, lo_open=True, hi=100.0,
          allowed="a number of scaled MADs, 0 < threshold <= 100", label="despike thr.", hint="scaled MADs",
          help="the Hampel threshold in scaled MADs"),
    # the model structure: checked by IdentifyOptions (auvtui.ident.termsets.check_structure)
    Field("model", "choice", choices=("5dof", "6dof"),
          help="5dof: the seed's constant-surge model; 6dof: with the surge equation (logs only)"),
    Field("extra_terms", default=(), help="term groups: propeller_torque, biases, speed_damping, cross_flow, strip_cross_flow, constant_rate_damping"),
    Field("free", default=(), help="freed in the output-error fit: h, z_G, added_mass or added-mass names"),
    Field("inputs", "choice", choices=("auto", "linear", "servo"),
          help="the inputs between samples: auto, linear, servo"),
    Field("output_channels", nullable=True, help="the channels the output-error fit compares; null: auto"),
    Field("latency", check=_check_latency, default=(),
          help="channels (deflections, fitted outputs) whose latency the output-error fit estimates"),
)
# fmt: on
#: the fields IdentifyOptions checks itself (the solver's settings, for every caller)
CHECKED_BY_OPTIONS = (
    "solver",
    "C",
    "epsilon",
    "refine",
    "interval_pct",
    "model",
    "extra_terms",
    "free",
    "inputs",
    "output_channels",
)

#: the settings of the identification form and of a comparison of two runs, in their order
IDENTIFICATION_FORM = (
    "solver",
    "derivatives",
    "savgol_window_s",
    "savgol_order",
    "refine",
    "C",
    "epsilon",
    "ridge_alpha",
    "dofs",
    "terms",
    "constant_terms",
    "share_threshold_pct",
    "vif_threshold",
    "interval_pct",
    "despike",
    "despike_window",
    "despike_threshold",
)
