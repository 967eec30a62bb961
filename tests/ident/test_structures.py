"""Model structures: the term sets of the session options, stepwise selection, and the new
terms recovered from data made with known coefficients (the replay flown with them)."""

import dataclasses

import numpy as np
import pytest

from auvtui.data.record import RECORD_STATES, Record
from auvtui.errors import InputError
from auvtui.ident.identify import IdentifyOptions, identify
from auvtui.ident.stepwise import effective_samples, stepwise
from auvtui.ident.termsets import candidate_term_sets, full_term_set, term_set
from auvtui.model.dynamics import BASE_TERMS, DOFS, TERMS
from auvtui.sim.replay import replay


def _inputs(t, k=0):
    dr = 0.20 * np.sin(0.21 * t + k) + 0.08 * np.sin(0.67 * t + 2 * k)
    ds = 0.10 * np.sin(0.29 * t + 1 + k) + 0.05 * np.sin(0.83 * t + k)
    db = 0.06 * np.sin(0.37 * t + 2 + k)
    return np.column_stack([dr, ds, db])


def fly(vehicle, u, seconds=200.0, dt=0.02, rpm=None, surge=False, k=0, u0=None):
    """A record of ``vehicle`` flown on smooth inputs (the replay: its states and its exact
    model accelerations); ``u`` a function of t (the logged surge), ``rpm`` one too."""
    n = int(round(seconds / dt)) + 1
    t = np.arange(n) * dt
    rec = Record(
        label=f"flown {k}",
        t=t,
        dt=dt,
        u=u(t),
        states=np.zeros((n, len(RECORD_STATES))),
        deflections=_inputs(t, k),
        L=vehicle.L,
        vehicle=vehicle.name,
        rpm=None if rpm is None else rpm(t),
    )
    x0 = np.zeros(12)
    x0[11] = rec.u[0] if u0 is None else u0
    out = replay(vehicle, rec, x0, surge=surge)
    return dataclasses.replace(out, source="simulated", meta={})


# ---- term sets ----------------------------------------------------------------------------


def test_default_term_set_is_the_seed_model():
    ts = term_set(IdentifyOptions(), propeller=False)
    assert ts.terms == tuple(t.name for t in TERMS) and ts.dofs == DOFS
    assert set(term_set(IdentifyOptions(constant_terms=True), True).terms) == {t.name for t in BASE_TERMS}


def test_term_set_of_each_option():
    o = IdentifyOptions(extra_terms=("propeller_torque", "biases", "speed_damping"))
    one = full_term_set(o, propeller=True, several_speeds=False)
    assert "K_nn" in one.terms and "K_un" not in one.terms and "K_0" not in one.terms
    assert {"Z_B", "M_B"} <= set(one.terms) and not {"Z_uu", "M_uu"} & set(one.terms)  # one speed
    assert not any(n.endswith("0") and n[2] in "vwpqru" for n in one.terms)  # no speed damping
    many = full_term_set(o, propeller=False, several_speeds=True)
    assert "K_0" in many.terms and "K_nn" not in many.terms
    assert {"Z_uu", "Z_B", "Y_v0", "N_r0", "K_p0"} <= set(many.terms) and "X_u0" not in many.terms
    six = full_term_set(IdentifyOptions(model="6dof"), propeller=True)
    assert six.dofs == DOFS + ("X",) and "X_nn" in six.terms and "X_T" not in six.terms
    assert (
        "X_un" not in six.terms
        and "X_un" in full_term_set(six_opts := IdentifyOptions(model="6dof"), True, candidates=True).terms
    )
    assert "X_T" in full_term_set(six_opts, propeller=False).terms
    sets = candidate_term_sets(o, propeller=True, several_speeds=True)
    assert sets[0].terms == tuple(t.name for t in TERMS) and len(sets) == 8
    cross = full_term_set(IdentifyOptions(extra_terms=("cross_flow",)), propeller=False)
    assert set(cross.terms) - {t.name for t in TERMS} == {"M_ww", "N_vv"}
    assert cross.of("N")[-1] == "N_vv" and "M_ww" in cross.of("M")
    assert len({s.terms for s in sets}) == len(sets)


def test_structure_options_are_checked():
    with pytest.raises(InputError, match="model"):
        IdentifyOptions(model="7dof")
    with pytest.raises(InputError, match=r"extra_terms\[1\]"):
        IdentifyOptions(extra_terms=("biases", "propeller"))
    with pytest.raises(InputError, match=r"free\[0\]"):
        IdentifyOptions(free=("mass",))
    with pytest.raises(InputError, match="u only with model: 6dof"):
        IdentifyOptions(output_channels=("psi", "u"))
    with pytest.raises(InputError, match="inputs"):
        IdentifyOptions(inputs="cubic")
    assert IdentifyOptions(free=("h", "added_mass", "Y_vdot")).free == ("h", "added_mass", "Y_vdot")


# ---- stepwise regression --------------------------------------------------------------------


def test_stepwise_keeps_the_true_regressors_only():
    rng = np.random.default_rng(7)
    n = 4000
    X = rng.normal(size=(n, 6))
    X[:, 4] = 0.9 * X[:, 0] + 0.1 * rng.normal(size=n)  # collinear with a true one
    y = 2.0 * X[:, 0] - 3.0 * X[:, 1] + 0.05 * X[:, 2] + 0.5 + 0.2 * rng.normal(size=n)
    sel = stepwise(X, y, intercept=True)
    assert sel.selected == (0, 1, 2)  # x2 explains 0.05^2 / 0.04: partial F about 250
    assert sel.path[0][:2] == ("enter", 1)  # the largest partial F first
    assert sel.n_eff == pytest.approx(n, rel=0.05)  # white residuals
    # the partial F of entry of the first term, by hand: t^2 of its single regression
    A = np.column_stack([X[:, 1], np.ones(n)])
    beta, res, *_ = np.linalg.lstsq(A, y, rcond=None)
    s2 = res[0] / (n - 2)
    cov = s2 * np.linalg.inv(A.T @ A)
    assert sel.path[0][2] == pytest.approx(beta[0] ** 2 / cov[0, 0], rel=1e-3)


def test_stepwise_counts_coloured_residuals_as_fewer_samples():
    rng = np.random.default_rng(1)
    n = 20000
    e = np.zeros(n)
    for k in range(1, n):  # AR(1), rho = 0.95: 1 + 2 sum rho^k = 39 samples per independent one
        e[k] = 0.95 * e[k - 1] + rng.normal()
    assert effective_samples(e) == pytest.approx(n / 39.0, rel=0.25)
    X = rng.normal(size=(n, 4)).cumsum(axis=0) / 50.0  # slow regressors, as a maneuver's are
    y = 1.5 * X[:, 0] + e
    naive = stepwise(X, y, intercept=False, f_in=4.0)
    assert naive.selected[0] == 0 and naive.n_eff < n / 10
    assert naive.selected == (0,)


def test_select_on_noise_free_data_keeps_the_model_and_drops_the_absent_terms(nps, U6):
    from auvtui.model.maneuvers import Zigzag
    from auvtui.sim.simulate import simulate_many

    runs = simulate_many(
        [
            (nps, Zigzag(amplitude_deg=a, first=f, duration_s=80), U6)
            for a, f in ((20, "starboard"), (10, "port"))
        ]
    )
    recs = [Record.from_sim(r) for r in runs]
    res = identify(recs, nps, IdentifyOptions(terms="select", dofs=("Y", "N")))
    kept = {k for k, c in res.coefficients.items() if c.selected}
    dropped = {k for k, c in res.coefficients.items() if c.selected is False}
    assert {"Y_v", "Y_r", "Y_dr", "N_v", "N_r", "N_dr"} <= kept
    assert {"Y_rr", "Y_vr"} <= dropped  # zero in npsauv2: nothing to explain
    assert all(res.coefficients[k].identified == 0.0 for k in dropped)
    # 0 in the identified model even where the vehicle it is applied to has a value
    ident = res.apply_to(nps.with_coefficients({k: 1e-3 for k in dropped}))
    assert all(ident.coefficients[k] == 0.0 for k in dropped)
    assert res.term_set.name == "selected" and set(res.term_set.terms) == kept
    assert set(res.selection) == {"Y", "N"}


# ---- the new terms recovered --------------------------------------------------------------


def _rpm(t):
    return 1200.0 + 400.0 * np.tanh((t - 80.0) / 10.0) + 60.0 * np.sin(0.13 * t)


def test_propeller_torque_recovered_from_an_rpm_channel(remus):
    truth = remus.with_coefficients({"K_nn": 8e-8, "K_un": -3e-6})
    recs = [fly(truth, lambda t: 1.5 + 0.3 * np.tanh((t - 80.0) / 20.0), rpm=_rpm, k=k) for k in range(2)]
    o = IdentifyOptions(terms=tuple(t.name for t in TERMS if t.dof == "K") + ("K_nn", "K_un"), dofs=("K",))
    res = identify(recs, truth, dataclasses.replace(o, derivatives="measured"))
    for k in ("K_nn", "K_un", "K_p", "K_pp"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-6), k


def test_biases_and_speed_damping_recovered_at_two_speeds(nps):
    truth = nps.with_coefficients({"Z_B": 2e-5, "M_B": -1e-6, "Y_v0": -2e-3, "N_r0": -5e-4, "K_p0": -1e-4})
    recs = [fly(truth, lambda t, u=u: u + 0.2 * np.sin(0.05 * t), k=k) for k, u in enumerate((2.0, 3.5))]
    o = IdentifyOptions(extra_terms=("biases", "speed_damping"), derivatives="measured")
    res = identify(recs, truth, o)
    assert res.term_set.of("Z")[-2:] == ("Z_B", "Z_w0") or "Z_B" in res.term_set.of("Z")
    for k in ("Z_B", "M_B", "Y_v0", "N_r0", "K_p0", "Y_v", "N_r", "Z_w", "M_q"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-6, abs=1e-12), k


def test_cross_flow_moments_recovered(nps, U6):
    """M_ww w V and N_vv v V flown with known values come back exactly; without the group the
    yaw equation cannot fit the same data (its residual is far above round-off)."""
    truth = nps.with_coefficients({"M_ww": 3e-3, "N_vv": -2e-2})
    recs = [fly(truth, lambda t: np.full_like(t, U6), k=k) for k in range(2)]
    o = IdentifyOptions(extra_terms=("cross_flow",), derivatives="measured")
    res = identify(recs, truth, o)
    for k in ("M_ww", "N_vv", "N_vr", "N_v", "M_w", "M_wq"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-6), k
    seed = identify(recs, truth, dataclasses.replace(o, extra_terms=()))
    assert "N_vv" not in seed.coefficients
    assert seed.dofs["N"].diagnostics.r2 < 1 - 1e-6 < res.dofs["N"].diagnostics.r2


STRIP_REPLACED = ("Y_vv", "Y_vr", "Y_rr", "N_vr", "N_rr", "Z_ww", "M_wq", "M_qq")


def test_strip_cross_flow_recovered(nps, U6):
    """A hull whose cross-flow drag is the strip integral (Y_cf, N_cf, Z_cf, M_cf, the seed's
    quadratic damping at 0) flown with known values: the group recovers them exactly in the
    prime system and reports the quadratic terms as replaced; the seed's polynomial terms fit
    the same data worse in each of the four equations (pivot point on the hull in part)."""
    truth = nps.with_coefficients({k: 0.0 for k in STRIP_REPLACED})
    truth = truth.with_coefficients({"Y_cf": -0.08, "N_cf": -0.05, "Z_cf": -0.07, "M_cf": -0.03})
    recs = [fly(truth, lambda t: np.full_like(t, U6), k=k) for k in range(2)]
    o = IdentifyOptions(extra_terms=("strip_cross_flow",), derivatives="measured")
    ts = full_term_set(o, propeller=False)
    assert {"Y_cf", "N_cf", "Z_cf", "M_cf"} <= set(ts.terms) and not set(STRIP_REPLACED) & set(ts.terms)
    res = identify(recs, nps, o)
    for k in ("Y_cf", "N_cf", "Z_cf", "M_cf", "Y_v", "N_v", "N_r", "Z_w", "M_w", "M_q"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-6), k
    assert res.left_out() == {k: 0.0 for k in STRIP_REPLACED}
    assert "replaced by N_cf" in res.coefficients["N_rr"].reason
    seed = identify(recs, nps, dataclasses.replace(o, extra_terms=()))
    for dof in ("Y", "Z", "M", "N"):
        # unexplained share: round-off with the group, far above it without
        left, left_seed = (1 - f.dofs[dof].diagnostics.r2 for f in (res, seed))
        assert left < 1e-10 and left_seed > 1e-8 and left_seed > 1e3 * left, (dof, left, left_seed)


def test_strip_cross_flow_extent_estimated(nps, U6):
    """A hull whose cross-flow acts over 1.32 L (the strip integrals' stations -0.66 L .. 0.66 L,
    off the grid of extents tried): the equation error finds the extent by profile least
    squares and then the coefficients (which the nominal extent 1 biases); the identified
    model (and a vehicle file of it) flies with that extent."""
    from auvtui.ident.decisions import equation_error_values
    from auvtui.ident.identify import STRIP_EXTENTS, strip_extent
    from auvtui.model.vehicle import vehicle_from_dict

    assert not any(abs(e - 1.32) < 1e-9 for e in STRIP_EXTENTS)
    truth = nps.with_coefficients({k: 0.0 for k in STRIP_REPLACED})
    truth = truth.with_coefficients({"Y_cf": -0.08, "N_cf": -0.05, "cross_flow_extent": 1.32})
    assert truth.cross_flow_extent == 1.32
    recs = [fly(truth, lambda t: np.full_like(t, U6), k=k) for k in range(2)]
    o = IdentifyOptions(dofs=("Y", "N"), extra_terms=("strip_cross_flow",), derivatives="measured")
    res = identify(recs, nps, o)
    assert res.geometry["cross_flow_extent"] == pytest.approx(1.32, abs=1e-5)
    for k in ("Y_cf", "N_cf", "Y_v", "N_v", "N_r"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-4), k
    model = res.apply_to(nps)
    assert model.cross_flow_extent == pytest.approx(1.32, abs=1e-5)
    assert equation_error_values(res)["cross_flow_extent"] == res.geometry["cross_flow_extent"]
    again = vehicle_from_dict(model.to_dict())
    assert again.cross_flow_extent == model.cross_flow_extent
    assert strip_extent(None, full_term_set(IdentifyOptions(), False), {}, DOFS, nps) is None


def test_constant_rate_damping_replaces_the_u_proportional_terms(nps, U6):
    """A vehicle whose rate damping does not scale with speed (K_p0 c p ... in place of K_p u p
    ...): at one training speed the group recovers it exactly, reports K_p, M_q, N_r as replaced
    (0 in the identified model, so a candidate flies them at 0), and predicts another speed as
    the truth does, where the seed's u-proportional fit of the same data does not."""
    c = np.sqrt(nps.g * nps.L)
    moved = {k: nps.coefficients[k] * U6 / c for k in ("K_p", "M_q", "N_r")}
    truth = nps.with_coefficients({"K_p0": moved["K_p"], "M_q0": moved["M_q"], "N_r0": moved["N_r"]})
    truth = truth.with_coefficients({"K_p": 0.0, "M_q": 0.0, "N_r": 0.0})
    recs = [fly(truth, lambda t: np.full_like(t, U6), k=k) for k in range(2)]
    o = IdentifyOptions(extra_terms=("constant_rate_damping",), derivatives="measured")
    ts = full_term_set(o, propeller=False)
    assert {"K_p0", "M_q0", "N_r0"} <= set(ts.terms) and not {"K_p", "M_q", "N_r"} & set(ts.terms)
    res = identify(recs, nps, o)
    for k in ("K_p0", "M_q0", "N_r0"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-6), k
    assert res.left_out() == {"K_p": 0.0, "M_q": 0.0, "N_r": 0.0}
    assert "replaced by N_r0" in res.coefficients["N_r"].reason
    seed = identify(recs, nps, dataclasses.replace(o, extra_terms=()))
    assert seed.coefficients["N_r"].identified == pytest.approx(nps.coefficients["N_r"], rel=1e-6)
    # at half the speed: the truth's prime rate damping doubles, the seed's stays
    slow = fly(truth, lambda t: np.full_like(t, 0.5 * U6), seconds=60.0)
    for model, err in ((res, 1e-6), (seed, 1e-2)):
        flown = fly(model.apply_to(nps), lambda t: np.full_like(t, 0.5 * U6), seconds=60.0)
        rel = np.linalg.norm(flown["r"] - slow["r"]) / np.linalg.norm(slow["r"])
        assert (rel < err) if model is res else (rel > err), rel


def test_freed_added_mass_is_estimated_by_the_equation_error(nps, U6):
    """The prior's cross-coupling added mass and roll / pitch inertia off: with ``free:
    [added_mass]`` the equation error estimates them along (their accelerations as regressors
    of their rows) and the coefficients come back exactly; without it they are biased. The
    Y, Z, N rows' own inertia is not estimated (its scale trades against the row's terms)."""
    off = {"N_vdot": 3.0, "Y_rdot": -2.0, "K_pdot": 1.5, "M_qdot": 1.2, "M_wdot": 0.5}
    truth = nps.with_coefficients({k: f * nps.added_mass[k] for k, f in off.items()})
    recs = [fly(truth, lambda t: np.full_like(t, U6), k=k) for k in range(2)]
    o = IdentifyOptions(free=("added_mass",), derivatives="measured")
    res = identify(recs, nps, o)
    assert not {"Y_vdot", "Z_wdot", "N_rdot"} & set(res.added_mass)
    for k in off:
        assert res.added_mass[k] == pytest.approx(truth.added_mass[k], rel=1e-6), k
    for k in ("N_r", "N_v", "N_dr", "Y_v", "Y_r", "K_p", "M_q", "M_w"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-6), k
    plain = identify(recs, nps, dataclasses.replace(o, free=()))
    assert plain.added_mass == {}
    assert plain.coefficients["N_r"].identified != pytest.approx(truth.coefficients["N_r"], rel=1e-3)
    from auvtui.ident.decisions import equation_error_values

    assert equation_error_values(res)["N_vdot"] == res.added_mass["N_vdot"]


def test_an_unusable_added_mass_estimate_falls_back_to_the_prior(nps, U6, monkeypatch):
    """An estimate whose mass matrix is not positive definite (NPS AUV II's logs gave one) is
    not used: the identification is the one with the prior's added mass, with a warning."""
    import auvtui.ident.identify as ident_module

    recs = [fly(nps, lambda t: np.full_like(t, U6), seconds=60.0)]
    real = ident_module.added_mass_corrected

    def too_large(data, dof, X, names, y, vehicle, freed):
        y, found = real(data, dof, X, names, y, vehicle, freed)
        return y, found | ({"K_pdot": 10.0} if dof == "K" else {})

    monkeypatch.setattr(ident_module, "added_mass_corrected", too_large)
    o = IdentifyOptions(free=("added_mass",), derivatives="measured")
    res = identify(recs, nps, o)
    assert res.added_mass == {} and res.options.free == ("added_mass",)
    assert "added-mass estimate is not usable" in res.warnings[0]
    plain = identify(recs, nps, dataclasses.replace(o, free=()))
    assert res.coefficients["K_p"].identified == plain.coefficients["K_p"].identified


def test_term_set_candidates_add_their_groups_to_the_sessions():
    from auvtui.ident.decisions import TERM_SETS, TermSet

    by = {ts.name: ts for ts in TERM_SETS}
    cross, both = by["cross-flow terms"], by["cross-flow and constant terms"]
    o = IdentifyOptions(extra_terms=("biases",))
    assert cross.options(o).extra_terms == ("biases", "cross_flow") and not cross.options(o).constant_terms
    assert both.options(o).constant_terms and both.options(o).extra_terms == ("biases", "cross_flow")
    assert cross.options(IdentifyOptions(extra_terms=("cross_flow",))) is None  # the session's own
    assert not cross.applies(IdentifyOptions(terms=("Y_v", "N_r")))  # listed terms: no other set
    assert by["constant terms"].options(IdentifyOptions(constant_terms=True)) is None
    assert by["constant rate damping"].options(o).extra_terms == ("biases", "constant_rate_damping")
    mass = TermSet("added mass", "the equation error's added mass", free=("added_mass",))
    assert mass.options(IdentifyOptions(free=("h",))).free == ("h", "added_mass")
    assert mass.options(IdentifyOptions(free=("added_mass",))) is None


def test_speed_damping_is_not_added_at_one_speed(nps, U6):
    rec = fly(nps, lambda t: np.full_like(t, U6), seconds=100.0)
    res = identify([rec], nps, IdentifyOptions(extra_terms=("speed_damping",), derivatives="measured"))
    assert "Y_v0" not in res.coefficients
    assert any("speed_damping" in w and "several speeds" in w for w in res.warnings)


def test_surge_equation_recovered_from_an_rpm_step(nps):
    """Data of the 6-DOF model (the replay flies u) on an rpm step; the surge coefficients
    (NPS AUV II's published ones, a thrust made up) come back from the surge equation's left
    side (central differences of u)."""
    surge = {"X_uu": -2e-3, "X_nn": 2.5e-6, "X_un": -5e-5, "X_wq": -0.2, "X_vr": 0.02, "X_qq": -0.015}
    surge |= {"X_rr": 4e-3, "X_vv": 0.053, "X_ww": 0.17, "X_drdr": -0.01, "X_dsds": -0.01, "X_udot": -7.6e-3}
    truth = nps.with_coefficients(surge)
    recs = [fly(truth, lambda t: np.full_like(t, 2.6), rpm=_rpm, surge=True, k=k, u0=2.6) for k in range(2)]
    assert np.ptp(recs[0].u) > 0.5  # the speed really changes
    names = tuple(t.name for t in TERMS) + (
        "X_uu",
        "X_vv",
        "X_ww",
        "X_rr",
        "X_qq",
        "X_vr",
        "X_wq",
        "X_drdr",
        "X_dsds",
        "X_nn",
        "X_un",
    )
    res = identify(recs, truth, IdentifyOptions(model="6dof", terms=names, derivatives="central"))
    assert res.dofs["X"].diagnostics.r2 > 0.999999
    for k in ("X_uu", "X_nn", "X_un", "X_wq", "X_vr", "X_drdr", "X_vv"):
        assert res.coefficients[k].identified == pytest.approx(truth.coefficients[k], rel=1e-3), k
    # the flown speed of the identified model follows the data
    model = res.apply_to(truth)
    again = replay(model, recs[0], np.append(recs[0].initial_state(), 2.6), surge=True)
    assert np.abs(again.u - recs[0].u).max() < 1e-3
