"""Model structures: the session options that choose the terms, and the term set they give.

A *term set* (:class:`TermSet`) is the model structure an identification fits: a name and
the term names of every equation identified. It is a value of its own, so that a caller
can enumerate candidate structures (:func:`candidate_term_sets`), fit each and compare
them. The options that make it (the ``identification:`` block of a session):

* ``model``: ``5dof`` (the seed paper's constant-surge model, the default) or ``6dof``
  (with the surge equation: the replay flies u; thrust from the ``rpm`` channel, or a
  constant thrust ``X_T`` when no training log has one);
* ``extra_terms``: any of ``propeller_torque`` (``K_nn`` n|n| from the rpm channel when
  every training record has one, else the constant ``K_0`` u^2), ``biases`` (``Z_B``,
  ``M_B``) and ``speed_damping`` (the speed-independent linear damping ``Y_v0`` ... of the
  equations identified, ``X_u0`` in 6-DOF; only when the training spans several speeds),
  ``cross_flow`` (the cross-flow drag moments ``M_ww`` w V, ``N_vv`` v V),
  ``strip_cross_flow`` (the hull's cross-flow drag as the strip integrals ``Y_cf``, ``N_cf``,
  ``Z_cf``, ``M_cf`` in place of the quadratic damping terms they stand for) and
  ``constant_rate_damping`` (``K_p``, ``M_q``, ``N_r`` replaced by the speed-independent
  ``K_p0``, ``M_q0``, ``N_r0``); the last two replace seed terms: :data:`REPLACING_GROUPS`;
* ``terms``: null (every term of the above), a list (exactly these), or ``select``
  (stepwise selection among them, :mod:`auvtui.ident.stepwise`);
* ``free``: what the output-error refinement frees besides the coefficients: ``h`` (the
  metacentric height of the restoring moments), ``z_G`` (the centre of gravity's depth in
  the rigid-body terms), ``added_mass`` (every added-mass term the vehicle gives) or single
  added-mass names;
* ``inputs``: how the replay reconstructs the inputs between samples (``auto``, ``linear``,
  ``servo``: :mod:`auvtui.sim.inputs`);
* ``output_channels``: null (auto: psi r v p phi theta q w, u in 6-DOF, and z, v_dot ...
  r_dot when their noise level is given) or the list the refinement compares.

Every check raises :class:`~auvtui.errors.InputError` naming the field (relative to the
``identification`` block) and what is allowed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

from .. import checks
from ..errors import InputError
from ..model.dynamics import (
    ADDED_MASS_BY_NAME,
    DOFS,
    EXTRA_GROUP_TERMS,
    SURGE,
    TERM_BY_NAME,
    TERMS_BY_DOF,
)
from ..model.vehicle import PHYSICAL

MODELS = ("5dof", "6dof")
#: the groups ``extra_terms`` names (the surge group comes with ``model: 6dof``)
EXTRA_TERM_GROUPS = (
    "propeller_torque",
    "biases",
    "speed_damping",
    "cross_flow",
    "strip_cross_flow",
    "constant_rate_damping",
)
#: groups that replace seed terms instead of adding beside them: replaced term -> replacement
#: (``constant_rate_damping``: the rate damping of the moment equations does not scale with
#: the speed, as in models written with time constants, Fossen's D = M / T; at one training
#: speed it fits the same data as the seed's u-proportional K_p, M_q, N_r and predicts other
#: speeds differently, so held-out data at another speed decide between them)
#: ``strip_cross_flow``: the cross-flow drag of a slender hull summed over its stations (strip
#: theory: each station's drag -0.5 rho Cd D |v + x r| (v + x r) dx), one term per equation
#: in place of the polynomial quadratic terms that approximate it (Y_vv, Y_vr, Y_rr from the
#: same integral with the pivot point off the hull, N_vr, N_rr, N_vv likewise; Z_ww, M_wq,
#: M_qq, M_ww in the vertical plane); in a zigzag the pivot point lies on the hull and the
#: integral is not polynomial in v and r)
REPLACING_GROUPS: dict[str, dict[str, str]] = {
    "strip_cross_flow": {
        "Y_vv": "Y_cf",
        "Y_vr": "Y_cf",
        "Y_rr": "Y_cf",
        "N_vr": "N_cf",
        "N_rr": "N_cf",
        "N_vv": "N_cf",
        "Z_ww": "Z_cf",
        "M_wq": "M_cf",
        "M_qq": "M_cf",
        "M_ww": "M_cf",
    },
    "constant_rate_damping": {"K_p": "K_p0", "M_q": "M_q0", "N_r": "N_r0"},
}
SELECT = "select"
FREE_GROUPS = ("added_mass",)
#: what ``free`` may name: the physical parameters, the added-mass group or one added-mass term
FREE_NAMES = PHYSICAL + FREE_GROUPS + tuple(ADDED_MASS_BY_NAME)
INPUT_RECONSTRUCTIONS = ("auto", "linear", "servo")
#: channels ``output_channels`` may list
OUTPUT_CHANNELS = (
    "psi",
    "r",
    "v",
    "p",
    "phi",
    "theta",
    "q",
    "w",
    "u",
    "z",
    "v_dot",
    "w_dot",
    "p_dot",
    "q_dot",
    "r_dot",
)
#: the thrust terms of the surge equation: from the propeller speed, or a constant
THRUST_RPM = ("X_nn", "X_un")  # X_un only as a candidate (ADVANCE_RATIO_TERMS)
THRUST_CONSTANT = ("X_T",)
TORQUE_RPM = ("K_nn", "K_un")
TORQUE_CONSTANT = ("K_0",)


class TermSet(NamedTuple):
    """A model structure: its name and the term names identified (every equation's, in
    the registry's order)."""

    name: str
    terms: tuple[str, ...]

    def of(self, dof: str) -> tuple[str, ...]:
        """The terms of equation ``dof``."""
        return tuple(t.name for t in TERMS_BY_DOF[dof] if t.name in self.terms)

    @property
    def dofs(self) -> tuple[str, ...]:
        """The equations with at least one term."""
        return tuple(d for d in DOFS + (SURGE,) if self.of(d))


def _list(value: Any, field: str, allowed: str) -> tuple:
    if isinstance(value, str) or not isinstance(value, Sequence):
        raise InputError(f"expected a list, got {checks.describe(value)}", field=field, allowed=allowed)
    return tuple(value)


def check_structure(options: Any) -> dict[str, Any]:
    """The checked values of the structure options of ``options`` (an IdentifyOptions):
    ``model``, ``extra_terms``, ``free``, ``inputs``, ``output_channels`` (``terms`` is
    checked by the session: a list or ``select``)."""
    out: dict[str, Any] = {}
    checks.choice(options.model, "model", MODELS)
    groups = _list(options.extra_terms, "extra_terms", "a list of " + ", ".join(EXTRA_TERM_GROUPS))
    for k, g in enumerate(groups):
        checks.choice(g, f"extra_terms[{k}]", EXTRA_TERM_GROUPS)
        if g in groups[:k]:
            raise InputError(f"{g} is listed twice", field=f"extra_terms[{k}]", allowed="each group once")
    out["extra_terms"] = groups
    free = _list(
        options.free, "free", "a list of " + ", ".join(PHYSICAL + FREE_GROUPS) + " or added-mass names"
    )
    for k, name in enumerate(free):
        if not isinstance(name, str) or name not in FREE_NAMES:
            raise InputError(
                f"unknown parameter {checks.shown(name)}",
                field=f"free[{k}]",
                allowed=", ".join(PHYSICAL + FREE_GROUPS) + " or an added-mass name (Y_vdot, ...)",
            )
        if name in free[:k]:
            raise InputError(f"{name} is listed twice", field=f"free[{k}]", allowed="each parameter once")
    out["free"] = free
    checks.choice(options.inputs, "inputs", INPUT_RECONSTRUCTIONS)
    if options.output_channels is not None:
        chans = _list(
            options.output_channels,
            "output_channels",
            "null (auto) or a list of " + ", ".join(OUTPUT_CHANNELS),
        )
        if not chans:
            raise InputError("empty channel list", field="output_channels", allowed="null (auto) or channels")
        for k, c in enumerate(chans):
            checks.choice(c, f"output_channels[{k}]", OUTPUT_CHANNELS)
            if c in chans[:k]:
                raise InputError(f"{c} is listed twice", field=f"output_channels[{k}]", allowed="each once")
        if "u" in chans and options.model != "6dof":
            raise InputError(
                "u is an input of the 5-DOF model, not an output",
                field="output_channels",
                allowed="u only with model: 6dof",
            )
        out["output_channels"] = chans
    else:
        out["output_channels"] = None
    terms = options.terms
    if isinstance(terms, (list, tuple)):
        surge = [k for k, n in enumerate(terms) if n in TERM_BY_NAME and TERM_BY_NAME[n].dof == SURGE]
        if surge and options.model != "6dof":
            raise InputError(
                f"term {terms[surge[0]]} belongs to DOF X, the surge equation of model: 6dof",
                field=f"terms[{surge[0]}]",
                allowed="terms of the DOFs in dofs (X terms with model: 6dof)",
            )
        if options.model == "6dof" and terms and not surge:
            raise InputError(
                "no term of DOF X is listed",
                field="terms",
                allowed="at least one surge term (X_uu, X_nn, ...) with model: 6dof",
            )
    return out


def identified_dofs(options: Any) -> tuple[str, ...]:
    """The equations identified: ``options.dofs``, and surge in 6-DOF."""
    return tuple(options.dofs) + ((SURGE,) if getattr(options, "model", "5dof") == "6dof" else ())


#: a training set spans "several speeds" when its surge spread (max - min over the mean)
#: reaches this: only then are the speed-independent terms (speed_damping, biases) told apart
#: from the seed's u-proportional and u^2 terms (at one speed they are the same regressors)
SEVERAL_SPEEDS = 0.2
#: with the propeller speed logged: the advance-ratio parts u|n| of thrust and torque are
#: candidates of ``select`` and can be listed, but not in the default set (at a steady
#: operating point n is proportional to u, and n|n|, u|n| and u|u| are one regressor)
ADVANCE_RATIO_TERMS = ("X_un", "K_un")


def speed_spread(results: Sequence[Any]) -> float:
    """(max - min) / mean of the surge u over every sample of ``results`` (0 with none)."""
    import numpy as np

    us = [np.asarray(r["u"], dtype=float) for r in results]
    u = np.concatenate(us) if us else np.zeros(0)
    u = u[np.isfinite(u)]
    return float((u.max() - u.min()) / u.mean()) if len(u) and u.mean() > 0 else 0.0


def full_term_set(
    options: Any, propeller: bool, several_speeds: bool = False, candidates: bool = False
) -> TermSet:
    """Every term the options allow (what ``terms: null`` fits; with ``candidates`` what
    ``terms: select`` chooses from): the seed model's terms of the equations identified
    (the optional constants with ``constant_terms``), the groups of ``extra_terms``, and in
    6-DOF the surge equation. ``propeller``: every training record has the rpm channel
    (thrust X_nn and torque K_nn from it, else the constant X_T and K_0); ``several_speeds``:
    the training spans :data:`SEVERAL_SPEEDS` (else ``speed_damping`` adds nothing, and
    ``biases`` takes the place of the u^2 trim terms Z_uu, M_uu, which at one speed are the
    same constants); ``candidates`` adds the advance-ratio terms X_un, K_un."""
    dofs = identified_dofs(options)
    groups = tuple(getattr(options, "extra_terms", ()))
    replaced = replaced_terms(options)
    names: list[str] = []
    for dof in dofs:
        for t in TERMS_BY_DOF[dof]:
            if t.name in replaced:
                keep = False
            elif t.name in replaced.values():
                keep = True
            elif t.group == "seed" and t.is_constant and "biases" in groups and not several_speeds:
                keep = False  # Z_uu, M_uu: the biases Z_B, M_B stand for them at one speed
            elif t.group in ("seed", "extension"):
                keep = True
            elif t.group == "constant":
                keep = bool(options.constant_terms) or (
                    "propeller_torque" in groups and not propeller and t.name in TORQUE_CONSTANT
                )
            elif t.name in ADVANCE_RATIO_TERMS:
                keep = candidates and propeller and (t.group == "surge" or "propeller_torque" in groups)
            elif t.group == "propeller_torque":
                keep = "propeller_torque" in groups and propeller
            elif t.group == "speed_damping":
                keep = "speed_damping" in groups and several_speeds
            elif t.group == "surge":
                if t.name in THRUST_RPM:
                    keep = propeller
                elif t.name in THRUST_CONSTANT:
                    keep = not propeller
                else:
                    keep = True
            else:
                keep = t.group in groups
            if keep:
                names.append(t.name)
    label = [getattr(options, "model", "5dof")] + list(groups)
    if options.constant_terms:
        label.append("constant_terms")
    return TermSet("+".join(label), tuple(names))


def replaced_terms(options: Any) -> dict[str, str]:
    """The seed terms the groups of ``options.extra_terms`` replace (0 in the identified model)
    and their replacements, over the equations identified (none with a ``terms`` list; a
    term of another extra group only when that group is asked for too)."""
    if isinstance(getattr(options, "terms", None), (list, tuple)):
        return {}
    dofs = identified_dofs(options)
    groups = tuple(getattr(options, "extra_terms", ()))
    out: dict[str, str] = {}
    for g in groups:
        for k, v in REPLACING_GROUPS.get(g, {}).items():
            t = TERM_BY_NAME[k]
            if t.dof in dofs and (t.group in ("seed", "extension") or t.group in groups):
                out[k] = v
    return out


def term_set(options: Any, propeller: bool, several_speeds: bool = False) -> TermSet:
    """The structure ``options`` fits: a ``terms`` list as given, else
    :func:`full_term_set` (with ``select`` its candidates, chosen among later)."""
    terms = options.terms
    if terms is not None and terms != SELECT:
        return TermSet("listed", tuple(terms))
    return full_term_set(options, propeller, several_speeds, candidates=terms == SELECT)


def candidate_term_sets(options: Any, propeller: bool, several_speeds: bool = False) -> tuple[TermSet, ...]:
    """Candidate structures a comparison can fit one by one: the options' own model
    (5- or 6-DOF) with no extra group, with each group of :data:`EXTRA_TERM_GROUPS` alone,
    and with all of them."""
    import dataclasses

    out = []
    seen = set()
    for groups in [()] + [(g,) for g in EXTRA_TERM_GROUPS] + [EXTRA_TERM_GROUPS]:
        ts = full_term_set(
            dataclasses.replace(options, extra_terms=groups, terms=None), propeller, several_speeds
        )
        if ts.terms not in seen:
            seen.add(ts.terms)
            out.append(ts)
    return tuple(out)


def free_parameters(options: Any, vehicle: Any) -> tuple[str, ...]:
    """The physical parameters ``free`` names, the ``added_mass`` group expanded to every
    added-mass term the vehicle gives (non-zero)."""
    out: list[str] = []
    for name in getattr(options, "free", ()):
        if name == "added_mass":
            out += [k for k, v in vehicle.added_mass.items() if v != 0.0 and k not in out]
        elif name not in out:
            out.append(name)
    return tuple(out)


#: the groups' term names, for the documentation and the TUI
GROUP_TERMS = {
    g: EXTRA_GROUP_TERMS[g] if g in EXTRA_GROUP_TERMS else tuple(dict.fromkeys(REPLACING_GROUPS[g].values()))
    for g in EXTRA_TERM_GROUPS
}
