"""Identification must recover known coefficients and say honestly what it cannot."""

import dataclasses
import math
import threading
import time

import numpy as np
import pytest

from auvtui.errors import Cancelled, InputError
from auvtui.evaluate.sensitivity import sensitivity
from auvtui.ident.identify import IdentifyOptions, identify, prime_data, regressor_matrix, targets, vif
from auvtui.model.dynamics import DOFS, TERMS_BY_DOF
from auvtui.model.maneuvers import MultiStep, TurningCircle, VerticalZigzag, Zigzag
from auvtui.sim.simulate import simulate


@pytest.fixture(scope="module")
def zigzag20(nps, U6):
    return [simulate(nps, Zigzag(amplitude_deg=20, duration_s=100), U6, 0.02)]


@pytest.fixture(scope="module")
def rich(nps, U6):
    ms = [
        Zigzag(amplitude_deg=20, duration_s=60),
        Zigzag(amplitude_deg=10, first="port", duration_s=60),
        TurningCircle(rudder_deg=25, side="port", duration_s=40),
        VerticalZigzag(amplitude_deg=15, switch_deg=10, duration_s=60),
        VerticalZigzag(amplitude_deg=10, plane="bow_plane", first="rise", duration_s=60),
        MultiStep(surfaces=("rudder", "stern_plane"), amplitude_deg=15, duration_s=80, seed=2),
    ]
    return [simulate(nps, m, U6, 0.02) for m in ms]


def test_equation_7_balances_exactly_with_true_coefficients(nps, zigzag20):
    # left side of Eq. (7) minus regressors x reference coefficients is zero to round-off
    data = prime_data(zigzag20, "measured")
    T = targets(data, nps, zigzag20[0].speed)
    for dof, terms in ((d, TERMS_BY_DOF[d]) for d in DOFS):
        names = [t.name for t in terms]
        X = regressor_matrix(data, names)
        c = np.array([nps.coefficients[n] for n in names])
        assert np.abs(T[dof] - X @ c).max() < 1e-12 * max(1.0, np.abs(T[dof]).max()) + 1e-15


def test_measured_accelerations_recover_every_excited_coefficient(nps, zigzag20):
    res = identify(zigzag20, nps, IdentifyOptions(derivatives="measured", solver="ols"))
    for c in res.coefficients.values():
        if c.excited and c.reference:
            assert c.error_pct < 1e-4, (c.name, c.error_pct)  # 1e-6 relative


def test_rich_training_recovers_every_nonzero_coefficient(nps, rich):
    res = identify(rich, nps, IdentifyOptions(derivatives="measured", solver="ols"))
    for c in res.coefficients.values():
        if c.reference:
            assert c.excited and c.error_pct < 1e-4, (c.name, c.error_pct)


def test_not_excited_terms_are_reported_not_errors(nps, zigzag20):
    res = identify(zigzag20, nps, IdentifyOptions(derivatives="central", solver="ols"))
    for name in ("Z_ds", "M_ds", "Z_db", "M_db"):
        c = res.coefficients[name]
        assert not c.excited and not c.identifiable and c.identified is None
        assert "not excited" in c.reason and c.error_pct is None


def test_collinearity_flags_fire_on_a_single_zigzag(nps, zigzag20):
    res = identify(zigzag20, nps, IdentifyOptions(derivatives="central", solver="ols"))
    sway = [res.coefficients[n] for n in ("Y_v", "Y_r")]
    assert all(c.collinear and c.vif > 10 for c in sway)
    assert res.dofs["Y"].condition_number > 10
    # a tighter threshold turns them into "not identifiable" with the reason
    strict = identify(zigzag20, nps, IdentifyOptions(derivatives="central", solver="ols", vif_threshold=100))
    assert not strict.coefficients["Y_v"].identifiable
    assert "collinear" in strict.coefficients["Y_v"].reason


def test_small_force_share_is_flagged(nps, zigzag20):
    res = identify(zigzag20, nps, IdentifyOptions(derivatives="central", solver="ols"))
    c = res.coefficients["Y_wp"]
    assert c.share_pct < 1.0 and not c.identifiable and "share" in c.reason


def test_central_differences_beat_the_paper_forward_differences(nps, zigzag20):
    def worst(method):
        res = identify(zigzag20, nps, IdentifyOptions(derivatives=method, solver="ols"))
        return max(
            c.error_pct
            for c in res.coefficients.values()
            if c.identifiable and c.error_pct is not None and c.dof in "YKN"
        )

    assert worst("central") < 0.5
    assert worst("paper") > 10 * worst("central")


def test_svr_agrees_with_ols_on_noise_free_data(nps, U6):
    short = [simulate(nps, Zigzag(amplitude_deg=20, duration_s=30), U6, 0.05)]
    opts = dict(derivatives="measured", dofs=("Y", "N"))
    ols = identify(short, nps, IdentifyOptions(solver="ols", **opts))
    # libsvm's SMO (the paper's solver) with epsilon = 1e-4 rms: within 2 %;
    # the exact fast SVR with a tube 100 times thinner: within 0.1 %
    for solver, eps, rel in (("svr", 1e-4, 2e-2), ("svr-fast", 1e-6, 1e-3)):
        svr = identify(short, nps, IdentifyOptions(solver=solver, epsilon=eps, C=10.0, **opts))
        for name, c in svr.coefficients.items():
            o = ols.coefficients[name]
            if o.identifiable:
                assert c.identified == pytest.approx(o.identified, rel=rel), (solver, name)


def test_savgol_handles_noise_better_than_paper(nps, zigzag20):
    from auvtui.sim.measurement import measure

    noisy = [measure(zigzag20[0], {"v": 1e-4, "r": 1e-4, "p": 1e-4, "w": 1e-4, "q": 1e-4}, seed=1)]

    def err(method):
        res = identify(noisy, nps, IdentifyOptions(derivatives=method, solver="ols", dofs=("N",)))
        return abs(res.coefficients["N_dr"].error_pct)

    assert err("savgol") < err("paper")


def test_sensitivity_ranks_dominant_terms_above_negligible(nps, U6):
    res = sensitivity(
        nps, [Zigzag(amplitude_deg=20, duration_s=40)], U6, 0.05, names=["Y_v", "N_r", "Y_wp", "N_dr"]
    )
    rank = {t.name: t.rank for t in res.terms}
    assert rank["Y_v"] < rank["Y_wp"] and rank["N_r"] < rank["Y_wp"]
    assert "Y_v" in res.reduced_terms and "N_r" in res.reduced_terms


def test_cancel_stops_a_long_fit(nps, U6):
    runs = [simulate(nps, Zigzag(amplitude_deg=20, duration_s=100), U6, 0.02)]
    cancel = threading.Event()
    threading.Timer(0.5, cancel.set).start()
    started = time.perf_counter()
    with pytest.raises(Cancelled):
        identify(runs, nps, IdentifyOptions(solver="svr", derivatives="measured"), cancel=cancel)
    assert time.perf_counter() - started < 5.0


def test_progress_is_reported_per_dof(nps, zigzag20):
    seen = []
    identify(zigzag20, nps, IdentifyOptions(solver="ols"), progress=seen.append)
    assert [e.equation for e in seen] == ["Y", "Z", "K", "M", "N", None]
    assert all(e.stage == "identify" for e in seen)
    assert seen[-1].fraction == 1.0
    assert [e.fraction for e in seen] == sorted(e.fraction for e in seen)


def test_unknown_term_is_an_input_error(nps, zigzag20):
    with pytest.raises(InputError, match="unknown coefficient"):
        identify(zigzag20, nps, IdentifyOptions(terms=("Y_v", "Y_zz")))


def test_vif_of_independent_and_collinear_columns():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 2000))
    assert vif(np.column_stack([a, b])) == pytest.approx([1, 1], abs=0.01)
    c = a + 0.01 * rng.normal(size=2000)
    assert vif(np.column_stack([a, c])).min() > 1000


def test_validation_exposes_a_wrong_control_sign(nps, U6):
    from auvtui.evaluate.validate import compare_models

    flipped = nps.with_coefficients({"Y_dr": -nps.coefficients["Y_dr"], "N_dr": -nps.coefficients["N_dr"]})
    res = compare_models(nps, flipped, [TurningCircle(rudder_deg=25, duration_s=40)], U6, 0.05)
    assert res[0].fit_pct["psi"] < 0.0  # it turns the other way, and the fit says so


def test_too_little_data_is_an_input_error(nps, U6):
    tiny = [simulate(nps, Zigzag(amplitude_deg=20, start_s=0.0, duration_s=0.2), U6, 0.02)]
    with pytest.raises(InputError, match="too few"):
        identify(tiny, nps, IdentifyOptions(solver="ols"))


# Eq. (2)-(6) and the named extensions, typed from the paper (prime, u' = 1):
# V = sqrt(v^2 + w^2)
PAPER_REGRESSORS = {
    "Y_rr": lambda v, w, p, q, r, dr, ds, db, V: r * abs(r),
    "Y_r": lambda v, w, p, q, r, dr, ds, db, V: r,
    "Y_wp": lambda v, w, p, q, r, dr, ds, db, V: w * p,
    "Y_vr": lambda v, w, p, q, r, dr, ds, db, V: math.copysign(1.0, v) * V * abs(r),
    "Y_v": lambda v, w, p, q, r, dr, ds, db, V: v,
    "Y_vv": lambda v, w, p, q, r, dr, ds, db, V: v * V,
    "Y_dr": lambda v, w, p, q, r, dr, ds, db, V: dr,
    "Z_q": lambda v, w, p, q, r, dr, ds, db, V: q,
    "Z_uu": lambda v, w, p, q, r, dr, ds, db, V: 1.0,
    "Z_w": lambda v, w, p, q, r, dr, ds, db, V: w,
    "Z_ww": lambda v, w, p, q, r, dr, ds, db, V: w * V,
    "Z_vv": lambda v, w, p, q, r, dr, ds, db, V: v * v,
    "Z_ds": lambda v, w, p, q, r, dr, ds, db, V: ds,
    "Z_db": lambda v, w, p, q, r, dr, ds, db, V: db,
    "K_r": lambda v, w, p, q, r, dr, ds, db, V: r,
    "K_v": lambda v, w, p, q, r, dr, ds, db, V: v,
    "K_p": lambda v, w, p, q, r, dr, ds, db, V: p,
    "K_pp": lambda v, w, p, q, r, dr, ds, db, V: p * abs(p),
    "M_q": lambda v, w, p, q, r, dr, ds, db, V: q,
    "M_wq": lambda v, w, p, q, r, dr, ds, db, V: V * q,
    "M_uu": lambda v, w, p, q, r, dr, ds, db, V: 1.0,
    "M_w": lambda v, w, p, q, r, dr, ds, db, V: w,
    "M_vv": lambda v, w, p, q, r, dr, ds, db, V: v * v,
    "M_ds": lambda v, w, p, q, r, dr, ds, db, V: ds,
    "M_db": lambda v, w, p, q, r, dr, ds, db, V: db,
    "M_qq": lambda v, w, p, q, r, dr, ds, db, V: q * abs(q),
    "N_rr": lambda v, w, p, q, r, dr, ds, db, V: r * abs(r),
    "N_r": lambda v, w, p, q, r, dr, ds, db, V: r,
    "N_vr": lambda v, w, p, q, r, dr, ds, db, V: V * r,
    "N_v": lambda v, w, p, q, r, dr, ds, db, V: v,
    "N_dr": lambda v, w, p, q, r, dr, ds, db, V: dr,
}


def test_each_term_has_the_papers_regressor(nps, zigzag20):
    from auvtui.model.dynamics import TERMS

    assert set(PAPER_REGRESSORS) == {t.name for t in TERMS}
    data = prime_data(zigzag20, "measured")
    X = regressor_matrix(data, [t.name for t in TERMS])
    rows = np.linspace(0, data.n - 1, 25).astype(int)
    for i in rows:
        s = [float(getattr(data, c)[i]) for c in ("v", "w", "p", "q", "r", "dr", "ds", "db")]
        V = math.hypot(s[0], s[1])
        for k, t in enumerate(TERMS):
            assert X[i, k] == pytest.approx(PAPER_REGRESSORS[t.name](*s, V), rel=1e-12, abs=1e-300), (
                t.name,
                i,
            )


# ---- defaults for measured data: refine auto, the precision of a flagged coefficient ----


def test_refine_auto_refines_measured_data_only(nps, zigzag20):
    from auvtui.data.record import Record
    from auvtui.ident.identify import resolve_refine
    from auvtui.sim.measurement import MeasurementModel, measure

    clean = Record.from_sim(zigzag20[0])
    noisy = Record.from_sim(measure(zigzag20[0], MeasurementModel(preset="low"), seed=1))
    logged = dataclasses.replace(clean, source="trial.csv")
    assert resolve_refine("auto", [clean]) == "none"
    assert resolve_refine("auto", [clean, noisy]) == "output-error"
    assert resolve_refine("auto", [logged]) == "output-error"
    assert resolve_refine("none", [noisy]) == "none"
    assert resolve_refine("output-error", [clean]) == "output-error"


def test_precision_verdict_is_the_95_percent_half_width():
    from auvtui.ident.uncertainty import precision_verdict

    # 1.96 x 0.002 = 0.00392: +-3.92 % of 0.1, inside +-5 %; 1.96 x 0.003 = +-5.88 %, outside
    assert precision_verdict(0.1, 0.002, 5.0) == ""
    assert precision_verdict(-0.1, 0.002, 5.0) == ""
    assert "+-5.88 %" in precision_verdict(0.1, 0.003, 5.0)
    assert "wider than +-5 %" in precision_verdict(-0.1, 0.003, 5.0)
    assert precision_verdict(0.1, 0.003, 6.0) == ""
    assert precision_verdict(0.0, 1e-9, 5.0) != ""


@pytest.mark.parametrize("bad", [0, -1, 1001, "5", True, float("nan")])
def test_interval_pct_is_checked(bad):
    from auvtui.sessions.session import IdentificationSettings

    with pytest.raises(InputError, match="interval_pct"):
        IdentificationSettings.from_dict({"interval_pct": bad})
    assert IdentificationSettings().interval_pct == 5.0
    assert IdentificationSettings.from_dict({"interval_pct": 12.5}).interval_pct == 12.5


def test_a_coefficient_known_to_worse_than_interval_pct_is_not_flagged(nps, zigzag20):
    from auvtui.data.record import Record
    from auvtui.sim.measurement import MeasurementModel, measure

    rec = Record.from_sim(measure(zigzag20[0], MeasurementModel(preset="low"), seed=3))
    loose = identify([rec], nps, IdentifyOptions(solver="ols", interval_pct=1000.0))
    tight = identify([rec], nps, IdentifyOptions(solver="ols", interval_pct=5.0))
    dropped = [
        k for k, c in loose.coefficients.items() if c.identifiable and not tight.coefficients[k].identifiable
    ]
    assert dropped, "expected a coefficient with a 95 % interval wider than +-5 %"
    for k in dropped:
        c = tight.coefficients[k]
        assert 1.96 * c.stderr > 0.05 * abs(c.identified) and "wider than +-5 %" in c.reason
    for c in tight.coefficients.values():
        if c.identifiable:
            assert 1.96 * c.stderr <= 0.05 * abs(c.identified)
