"""Output-error refinement (auvtui.ident.refine) and the coloured-residual uncertainty (auvtui.ident.uncertainty)."""

import dataclasses
import math
import threading

import numpy as np
import pytest

from auvtui.data.record import Record
from auvtui.errors import Cancelled, InputError
from auvtui.ident.refine import RefineOptions, estimate_sigma, moved_surfaces, refine
from auvtui.ident.uncertainty import Z95, ci95, correlation_length, interval_verdict, sandwich
from auvtui.model.maneuvers import MultiStep, Zigzag
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate

LATERAL = ("Y_v", "Y_r", "Y_dr", "N_v", "N_r", "N_dr")


# ---- uncertainty -------------------------------------------------------------------------


def test_sandwich_equals_the_textbook_covariance_for_white_residuals():
    rng = np.random.default_rng(1)
    G = rng.normal(size=(4000, 3))
    e = rng.normal(scale=0.7, size=4000)
    unc = sandwich([(e, G)], max_lag=0)
    s2 = e @ e / (4000 - 3)
    textbook = np.sqrt(np.diag(s2 * np.linalg.inv(G.T @ G)))
    np.testing.assert_allclose(unc.stderr_white, textbook, rtol=1e-10)
    np.testing.assert_allclose(unc.stderr, textbook, rtol=1e-10)


def test_sandwich_inflates_for_ar1_residuals_like_the_variance_of_a_mean():
    # the mean of an AR(1) series x_k = rho x_{k-1} + n_k has the variance of the white
    # formula times (1 + rho) / (1 - rho) (long series): the standard error ratio is
    # sqrt((1 + rho) / (1 - rho)) = sqrt(1.8 / 0.2) = 3 for rho = 0.8
    rng = np.random.default_rng(2)
    n, rho = 200_000, 0.8
    x = np.empty(n)
    noise = rng.normal(size=n)
    x[0] = noise[0]
    for k in range(1, n):
        x[k] = rho * x[k - 1] + noise[k]
    unc = sandwich([(x - x.mean(), np.ones((n, 1)))], max_lag=200)
    assert unc.inflation[0] == pytest.approx(3.0, rel=0.05)
    # and the lag chosen from the data gets most of the way there
    auto = sandwich([(x - x.mean(), np.ones((n, 1)))])
    assert 2.7 < auto.inflation[0] < 3.2


def test_interval_rule():
    assert pytest.approx(1.96, abs=1e-3) == Z95
    assert ci95(2.0, 0.5) == pytest.approx((2.0 - 0.98, 2.0 + 0.98), abs=1e-3)
    assert interval_verdict(1.0, 0.1) == ""  # width 0.39 < 1
    assert "wider" in interval_verdict(1.0, 0.3)  # width 1.18 > 1, excludes zero
    assert "includes zero" in interval_verdict(-1.0, 0.6)  # [-2.18, 0.18]
    assert interval_verdict(1.0, math.nan) == "no interval"


def test_residual_blocks_span_at_least_the_block_length():
    """Rows are means over the fewest samples spanning 0.1 s, typed here: 5 at 50 Hz, 3 at
    25 Hz (rounding to the nearest gave 2: 0.08 s blocks, a quarter more rows), 2 at 20 Hz,
    1 at 10 Hz and coarser; the memory estimate counts the same rows."""
    from auvtui.ident.refine.options import block_samples
    from auvtui.sessions.footprint import refine_rows

    assert [block_samples(0.1, dt) for dt in (0.01, 0.02, 0.04, 0.05, 1 / 30, 0.1, 0.2)] == [
        10,
        5,
        3,
        2,
        3,
        1,
        1,
    ]
    assert refine_rows(1000, 0.04) == 334 * 8


def test_noise_level_from_second_differences():
    rng = np.random.default_rng(3)
    t = np.arange(0, 100, 0.02)
    y = 0.2 * np.sin(0.4 * t) + rng.normal(scale=1e-3, size=len(t))
    assert estimate_sigma(y) == pytest.approx(1e-3, rel=0.05)


# ---- refinement ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def lateral_runs(nps, U6):
    """A zigzag and a rudder multi-step, 60 s each, true runs."""
    return [
        simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=60), U6, 0.02),
        simulate(
            nps,
            MultiStep(
                surfaces=("rudder",),
                amplitude_deg=20,
                levels=2,
                hold_min_s=1.0,
                hold_max_s=3.0,
                seed=5,
                duration_s=60,
            ),
            U6,
            0.02,
        ),
    ]


def _records(runs, preset, seed, rate_hz=10.0):
    model = MeasurementModel(preset=preset, rate_hz=rate_hz)
    return [Record.from_sim(measure(r, model, seed=seed + k)) for k, r in enumerate(runs)], model


@pytest.mark.slow
def test_output_error_recovers_lateral_coefficients_from_a_bad_start(nps, lateral_runs):
    # start 25 % off every lateral coefficient; noisy 10 Hz logs at the `low` preset
    records, model = _records(lateral_runs, "low", seed=0)
    start = {k: 1.25 * nps.coefficients[k] for k in LATERAL}
    res = refine(
        records,
        nps,
        start,
        LATERAL,
        sigmas=model.sigmas,
        options=RefineOptions(channels=("psi", "r", "v", "p", "phi"), start_at_prior=False),
    )
    for k in LATERAL:
        truth = nps.coefficients[k]  # the model file's value
        assert abs(res.values[k] - truth) < 4 * res.stderr[k], k
        assert abs(res.values[k] - truth) < 0.04 * abs(truth), k
        lo, hi = res.ci95[k]
        assert hi - lo < abs(truth)
    assert 0.8 < res.normalized_cost < 1.25  # at the noise floor
    assert res.cost < 0.2 * res.cost_start


@pytest.mark.slow
def test_noise_free_refinement_is_exact_enough(nps, lateral_runs):
    records = [Record.from_sim(r) for r in lateral_runs]
    start = {k: 1.1 * nps.coefficients[k] for k in LATERAL}
    opts = RefineOptions(channels=("psi", "r", "v", "p"), start_at_prior=False)
    res = refine(records, nps, start, LATERAL, options=opts)
    for k in LATERAL:
        assert res.values[k] == pytest.approx(nps.coefficients[k], rel=2e-3), k
    assert all(src == "estimated" for src in res.sigma_source.values())


@pytest.mark.slow
def test_uninformative_coefficient_goes_back_to_the_prior(nps, lateral_runs):
    # the quadratic roll damping K_pp (p|p|, zero in this vehicle) and the quadratic pitch
    # damping M_qq (q|q|, zero too) carry no visible force in these maneuvers: their intervals
    # include zero, they go back to the prior and are reported so; the lateral ones stay refined
    records, model = _records(lateral_runs, "low", seed=1)
    free = LATERAL + ("K_pp", "M_qq")
    start = {k: nps.coefficients[k] * 1.05 for k in LATERAL} | {"K_pp": 4e-4, "M_qq": -4e-3}
    res = refine(records, nps, start, free, sigmas=model.sigmas)
    for k in ("K_pp", "M_qq"):
        assert k in res.pruned and "includes zero" in res.verdict[k]
        assert res.model_values[k] == nps.coefficients[k] == 0.0
    for k in LATERAL:
        assert not res.verdict[k]
        assert res.model_values[k] == res.values[k]


@pytest.mark.slow
def test_cancel_and_progress(nps, lateral_runs):
    records, model = _records(lateral_runs, "low", seed=2)
    events = []
    cancel = threading.Event()

    def progress(ev):
        events.append(ev)
        if len(events) >= 3:
            cancel.set()

    with pytest.raises(Cancelled):
        refine(
            records,
            nps,
            {k: nps.coefficients[k] for k in LATERAL},
            LATERAL,
            model.sigmas,
            progress=progress,
            cancel=cancel,
        )
    assert all(ev.stage == "refine" for ev in events)
    assert all(0.0 <= ev.fraction <= 1.0 for ev in events)


def test_nothing_to_refine_is_an_input_error(nps, lateral_runs):
    with pytest.raises(InputError, match="no coefficient to refine"):
        refine([Record.from_sim(lateral_runs[0])], nps, {}, ())


def test_a_surface_held_at_zero_but_logged_with_noise_does_not_move(lateral_runs):
    records, _ = _records(lateral_runs, "medium", seed=3)
    moved = moved_surfaces(records)
    assert moved == {"dr": True, "ds": False, "db": False}


# ---- in a session ---------------------------------------------------------------------------


def _session(refine_method, preset="low", rate_hz=10.0):
    from auvtui.sessions.session import Session

    return Session(
        name="refine-test",
        training=(
            Zigzag(amplitude_deg=20, switch_deg=20, duration_s=60),
            MultiStep(
                surfaces=("rudder",),
                amplitude_deg=20,
                levels=2,
                hold_min_s=1.0,
                hold_max_s=3.0,
                seed=5,
                duration_s=60,
            ),
        ),
        validation=(Zigzag(amplitude_deg=10, switch_deg=10, duration_s=60),),
        measurement=MeasurementModel(preset=preset, rate_hz=rate_hz),
        identification=_settings(
            refine=refine_method, derivatives="savgol", savgol_window_s=1.0, dofs=("Y", "N")
        ),
    )


def _settings(**kw):
    from auvtui.sessions.session import IdentificationSettings

    return IdentificationSettings(**kw)


def test_session_refine_key_is_checked():
    from auvtui.sessions.session import IdentificationSettings

    assert IdentificationSettings().refine == "auto"
    assert IdentificationSettings.from_dict({"refine": "output-error"}).refine == "output-error"
    with pytest.raises(InputError, match="refine"):
        IdentificationSettings.from_dict({"refine": "kalman"})


@pytest.mark.slow
def test_pipeline_with_refinement_reports_intervals(tmp_path):
    import yaml

    from auvtui.pipeline import run_session
    from auvtui.report import output_files, text_report

    res = run_session(_session("output-error"))
    ref = res.identification.refinement
    assert ref is not None and "refine" in res.timings
    coefs = res.identification.coefficients
    for k in LATERAL:
        c = coefs[k]
        assert c.uncertainty == "output-error" and c.identifiable
        assert c.ci95[0] < c.identified < c.ci95[1]
        assert c.error_pct < 5.0, k
        assert res.identified_vehicle.coefficients[k] == c.identified
    # not refined (the DOFs Z, K, M are not identified) -> the prior
    assert res.identified_vehicle.coefficients["Z_w"] == res.vehicle.coefficients["Z_w"]
    text = text_report(res, plots=False)
    assert "95 % interval" in text and "Output-error refinement" in text
    doc = yaml.safe_load(output_files(res, text)["results.yaml"])
    c = doc["coefficients"]["N_r"]
    assert c["uncertainty"] == "output-error" and len(c["ci95"]) == 2 and c["stderr"] > 0
    assert doc["refinement"]["free"] and doc["refinement"]["normalized_cost"] < 1.5
    assert min(v["fit_pct"]["psi"] for v in doc["validation"]) > 99.0


def test_equation_error_runs_give_labelled_regression_intervals():
    from auvtui.pipeline import run_session

    res = run_session(_session("none"))
    assert res.identification.refinement is None
    for k in LATERAL:
        c = res.identification.coefficients[k]
        assert c.uncertainty == "equation-error" and c.stderr > 0
        assert c.ci95 == pytest.approx((c.identified - Z95 * c.stderr, c.identified + Z95 * c.stderr))


@pytest.mark.slow
def test_monte_carlo_spread_agrees_with_the_stderr(nps, lateral_runs):
    from auvtui.ident.refine import monte_carlo

    records, model = _records(lateral_runs, "low", seed=4)
    res = refine(
        records,
        nps,
        {k: nps.coefficients[k] for k in LATERAL},
        LATERAL,
        model.sigmas,
        options=RefineOptions(channels=("psi", "r", "v", "p", "phi")),
    )
    mc = monte_carlo(
        records, nps, res, 8, seed=1, options=RefineOptions(channels=("psi", "r", "v", "p", "phi"))
    )
    assert mc["n"] == 8 and set(mc["stderr"]) == set(LATERAL)
    # 8 draws: the spread of a standard deviation is about 25 %; 0.5 .. 2 is the agreement rule
    assert 0.5 < mc["median_ratio"] < 2.0
    assert set(mc["disagree"]) <= set(LATERAL)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--batch", "--monte-carlo", "5"], "identification.refine: output-error"),
        (["--batch", "--monte-carlo", "1"], "0 (off) or 2..1000"),
        (["--monte-carlo", "5"], "go with --batch"),
    ],
)
def test_monte_carlo_flag_is_checked(argv, message, capsys):
    from auvtui.cli import main

    assert main(argv + ["--quiet"]) == 2
    assert message in capsys.readouterr().err


# ---- the fast paths agree with the plain ones ------------------------------------------------


def test_blas_runs_on_one_thread_inside_the_refinement_and_is_restored():
    from auvtui.ident.refine import openblas_handles, single_threaded_blas

    handles = openblas_handles()
    if not handles:
        pytest.skip("no OpenBLAS loaded in this process")
    before = [int(get()) for _, get in handles]
    with single_threaded_blas():
        assert [int(get()) for _, get in handles] == [1] * len(handles)
        with single_threaded_blas():  # nested (Monte Carlo refits inside)
            assert [int(get()) for _, get in handles] == [1] * len(handles)
        assert [int(get()) for _, get in handles] == [1] * len(handles)
    assert [int(get()) for _, get in handles] == before


def test_values_without_intervals_are_those_with_them(nps, lateral_runs):
    # the Monte Carlo refits skip the intervals (intervals=False): the fits must not depend on
    # them, only the stderr goes
    records, model = _records(lateral_runs[:1], "low", seed=5)
    records = [r.slice(0, 300) for r in records]  # 30 s at 10 Hz
    free = ("N_r", "N_dr", "Y_v")
    start = {k: 1.1 * nps.coefficients[k] for k in free}
    kw = {"prune": False, "max_nfev": 4, "channels": ("psi", "r", "v"), "start_at_prior": False}
    full = refine(records, nps, start, free, model.sigmas, options=RefineOptions(**kw))
    quick = refine(records, nps, start, free, model.sigmas, options=RefineOptions(intervals=False, **kw))
    assert quick.values == full.values and quick.cost == full.cost
    assert all(math.isnan(quick.stderr[k]) for k in free)
    assert all(full.stderr[k] > 0 for k in free)


def test_a_values_only_refit_skips_the_refits_jacobian_and_folds(nps, lateral_runs, monkeypatch):
    """A Monte Carlo refit (intervals=False) returns the values alone: the refit's final
    Jacobian, its sandwich and the leave-one-record-out folds of both fits (one Jacobian
    flight of every coefficient set, 5 % of a refit's CPU) are not computed; the values stay
    the same."""
    import auvtui.ident.refine.solver as solver

    records, model = _records(lateral_runs[:2], "low", seed=5)
    records = [r.slice(0, 300) for r in records]
    free = ("N_r", "N_dr", "Y_v")
    start = {k: 1.1 * nps.coefficients[k] for k in free}
    kw = {"prune": False, "max_nfev": 4, "channels": ("psi", "r", "v"), "start_at_prior": False}
    full = refine(records, nps, start, free, model.sigmas, options=RefineOptions(**kw))
    assert full.kept == "refit" and len(full.folds) == 2
    calls = []
    real = solver.FoldParts.of
    monkeypatch.setattr(solver.FoldParts, "of", lambda *a: calls.append(1) or real(*a))
    quick = refine(records, nps, start, free, model.sigmas, options=RefineOptions(intervals=False, **kw))
    assert quick.values == full.values and quick.kept == "refit"
    assert quick.folds == {} and calls == []


def test_the_value_shown_as_identified_is_the_exported_models():
    """After a refinement some coefficients are kept at the prior in the refined model:
    the value every view reports as identified (``model_value``, the Parameters pane,
    the bar chart, the run history and comparison, the report) is the one
    identified-model.yaml holds, marked as the prior; results.yaml keeps the fit in
    ``identified`` and adds ``model_value`` / ``kept_at_prior``."""
    import yaml

    from auvtui.pipeline import run_session
    from auvtui.report import output_files, text_report
    from auvtui.sessions.session import default_session
    from auvtui.tui.state.runs import RunRecord, compare_runs

    s = default_session()
    s = s.replace(
        training=(Zigzag(amplitude_deg=20, duration_s=40),),
        validation=(Zigzag(amplitude_deg=10, duration_s=40),),
        identification=s.identification.replace(solver="ols", refine="output-error"),
        measurement=MeasurementModel(preset="low", rate_hz=10.0),
    )
    res = run_session(s)
    text = text_report(res, plots=False)
    files = output_files(res, text)
    model = yaml.safe_load(files["identified-model.yaml"])["coefficients"]
    results = yaml.safe_load(files["results.yaml"])["coefficients"]
    run = RunRecord.from_result(1, s, res)
    rows = {r.name: r for r in compare_runs(run, run)[0]}
    coefs = res.identification.coefficients
    kept = [k for k, c in coefs.items() if c.kept_at_prior]
    assert "Y_wp" in kept and set(res.identification.refinement.pruned) <= set(kept)
    for name, c in coefs.items():
        if c.identified is None:  # not excited: no value reported, the model keeps the prior
            assert c.model_value is None and model[name] == res.vehicle.coefficients[name], name
            continue
        assert c.model_value == model[name] == results[name]["model_value"], name
        assert run.coefficients[name]["identified"] == rows[name].a == model[name], name
        assert (
            results[name]["identified"] == c.identified and results[name]["kept_at_prior"] == c.kept_at_prior
        )
        if c.kept_at_prior:
            assert c.model_value == c.reference and c.identified != c.reference, name
            assert c.model_error_pct in (0.0, None) and run.coefficients[name]["fit"] == c.identified
            assert run.coefficients[name]["kept_at_prior"] is True
        else:
            assert "kept_at_prior" not in run.coefficients[name] and c.model_error_pct == c.error_pct
    # the report's tables: the model's value with the prior mark, the fit in the identifiability row
    lines = text.splitlines()
    rows = [k for k, line in enumerate(lines) if line.startswith("Y_wp ")]
    assert f"{model['Y_wp'] * 1e5:.2f} p" in lines[rows[0]]
    why = " ".join(lines[rows[1] : rows[1] + 4])  # the reason, wrapped onto continuation lines
    assert f"fit {coefs['Y_wp'].identified * 1e5:.2f}" in " ".join(why.split())


# ---- a small refinement in the fast subset --------------------------------------------------


def test_small_refinement_sits_at_the_noise_floor_with_the_truth_in_its_intervals(nps, U6):
    # one 40 s zigzag logged at 10 Hz with white noise of the `low` preset; N_r and N_dr
    # start 20 % off. At the noise floor the residuals are the white noise: the normalized
    # cost (cost over N/2) is about 1 (a chi-square over N = 1203 rows: 1 +- 0.04; 0.93 to
    # 1.04 over seeds 0-7), and the true values lie within their 95 % intervals.
    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=40), U6, 0.02)
    model = MeasurementModel(preset="low", rate_hz=10.0)
    record = Record.from_sim(measure(run, model, seed=11))
    free = ("N_r", "N_dr")
    start = {k: 1.2 * nps.coefficients[k] for k in free}
    res = refine(
        [record],
        nps,
        start,
        free,
        sigmas=model.sigmas,
        options=RefineOptions(channels=("psi", "r", "v"), window_s=40.0, prune=False, start_at_prior=False),
    )
    assert 0.85 < res.normalized_cost < 1.15
    for k in free:
        truth = nps.coefficients[k]
        lo, hi = res.ci95[k]
        assert lo < truth < hi, (k, truth, lo, hi)
        assert hi - lo < 0.01 * abs(truth), k  # informative: 0.1 % of the value here
    assert res.cost < 0.1 * res.cost_start


def test_intervals_on_white_residuals_are_not_narrower_than_the_white_ones(nps, U6):
    """The zigzag of the small refinement logged at 25 Hz (seed 9): the sandwich's middle
    factor, built from residuals the fit has been fitted to, comes out below the white one
    (0.76 x it here; over 20 seeds 0.78 x it, while the estimates scattered by 1.2 x it); the reported
    standard errors are the white ones then, and the truth lies in the intervals."""
    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=40), U6, 0.02)
    model = MeasurementModel(preset="low", rate_hz=25.0)
    record = Record.from_sim(measure(run, model, seed=9))
    free = ("N_r", "N_dr")
    options = RefineOptions(channels=("psi", "r", "v"), window_s=40.0, prune=False, reconstruction="servo")
    res = refine([record], nps, {k: 1.2 * nps.coefficients[k] for k in free}, free, model.sigmas, options)
    for k in free:
        assert res.stderr[k] >= res.stderr_white[k] * (1 - 1e-12), k
        lo, hi = res.ci95[k]
        assert lo < nps.coefficients[k] < hi, k


def test_the_correction_lag_is_ten_times_the_residuals_1_over_e_lag():
    # AR(1) residuals with rho = 0.8: the autocorrelation 0.8^k first falls below 1/e at
    # k = 5 (0.8^4 = 0.41, 0.8^5 = 0.33), so the lag used is 50 (4 or 6 for the estimate)
    rng = np.random.default_rng(4)
    n, rho = 100_000, 0.8
    x = np.empty(n)
    noise = rng.normal(size=n)
    x[0] = noise[0]
    for k in range(1, n):
        x[k] = rho * x[k - 1] + noise[k]
    assert correlation_length([x], 400) in (40, 50, 60)
    assert correlation_length([x], 30) == 30  # the cap
    assert correlation_length([rng.normal(size=5000)], 400) == 10  # white: first lag 1


def test_the_first_fit_starts_where_the_records_are_fitted_better(nps, U6):
    # one 40 s zigzag at 10 Hz (`low`): with the vehicle file (the truth here) as the prior
    # and N_r, N_dr started 40 % off, the first fit starts at the prior; with a prior 40 %
    # off and the start at the truth, at the start. Either way it ends at the noise floor.
    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=40), U6, 0.02)
    model = MeasurementModel(preset="low", rate_hz=10.0)
    record = Record.from_sim(measure(run, model, seed=11))
    free = ("N_r", "N_dr")
    off = {k: 1.4 * nps.coefficients[k] for k in free}
    truth = {k: nps.coefficients[k] for k in free}
    opts = RefineOptions(channels=("psi", "r", "v"), window_s=40.0, prune=False, max_nfev=3)
    at_prior = refine([record], nps, off, free, sigmas=model.sigmas, options=opts)
    at_start = refine([record], nps.with_coefficients(off), truth, free, sigmas=model.sigmas, options=opts)
    assert at_prior.started_from == "prior"
    assert at_start.started_from == "equation-error estimate"
    for res in (at_prior, at_start):
        assert 0.85 < res.normalized_cost < 1.15
    fixed = refine([record], nps, off, free, model.sigmas, dataclasses.replace(opts, start_at_prior=False))
    assert fixed.started_from == "equation-error estimate"


def test_the_start_at_the_prior_is_for_logs_only(nps, U6):
    """A simulated record was made by the prior: a first fit started there starts at the
    answer, so the pipeline's refinement starts at the prior only on logs."""
    from auvtui.ident.options import IdentifyOptions
    from auvtui.ident.refine.solver import refine_options

    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=20), U6, 0.05)
    simulated = Record.from_sim(run)
    logged = dataclasses.replace(simulated, source="trial.csv")
    assert simulated.is_log is False and logged.is_log is True
    opts = IdentifyOptions()
    assert refine_options(opts, [simulated], None, RefineOptions()).start_at_prior is False
    assert refine_options(opts, [logged], None, RefineOptions()).start_at_prior is True
    assert refine_options(opts, [logged], None, RefineOptions(start_at_prior=False)).start_at_prior is False


def test_the_jacobian_flown_in_chunks_is_the_same_to_the_bit(nps, lateral_runs, monkeypatch):
    # a long record's Jacobian flies its coefficient sets in chunks (at most FLIGHT_BYTES at
    # once): every column equals the one flight of all sets, and so does the fit
    import auvtui.ident.refine.problem as problem_module
    from auvtui.ident.refine.problem import Problem
    from auvtui.ident.refine.windows import make_windows

    records, model = _records(lateral_runs, "low", seed=2)
    opts = RefineOptions(channels=("psi", "r", "v", "p", "phi"), prune=False, max_nfev=3)
    sig = {c: model.sigmas[c] for c in opts.channels}
    theta = np.array([1.1 * nps.coefficients[k] for k in LATERAL])

    def jac():
        p = Problem(nps, LATERAL, make_windows(records, sig, opts), opts, None, None, (0, 1), "t", 1)
        p.scale = np.abs(theta)
        p.start_sensitivity(theta, update=False)
        return p.jacobian(theta), int(p.coarse.off[-1]) * p.ncol * 8

    whole, per_set = jac()
    start = {k: 1.1 * nps.coefficients[k] for k in LATERAL}
    fit = refine(records, nps, start, LATERAL, sig, opts)
    monkeypatch.setattr(problem_module, "FLIGHT_BYTES", 3 * per_set)  # two sets a flight
    chunked, _ = jac()
    assert np.array_equal(whole, chunked) and np.all(np.isfinite(whole))
    again = refine(records, nps, start, LATERAL, sig, opts)
    assert again.values == fit.values and again.stderr == fit.stderr


def test_a_start_the_equation_error_cannot_tell_from_zero_is_the_priors():
    # a horizontal zigzag barely moves heave and pitch: the equation error's Z_w is noise
    # around zero (its interval includes zero), so the refinement's first fit starts it at the
    # prior's -0.3 (npsauv2, typed from the vehicle file); N_r, well determined, starts at its
    # estimate
    from auvtui.ident.refine.solver import undetermined
    from auvtui.pipeline import run_session
    from auvtui.sessions.session import default_session

    s = default_session()
    s = s.replace(
        training=(Zigzag(amplitude_deg=20, duration_s=40),),
        validation=(),
        identification=s.identification.replace(solver="ols", refine="none"),
        measurement=MeasurementModel(preset="medium", rate_hz=10.0),
    )
    res = run_session(s)
    coefs = res.identification.coefficients
    zw, nr = coefs["Z_w"], coefs["N_r"]
    assert zw.identified - Z95 * zw.stderr <= 0.0 <= zw.identified + Z95 * zw.stderr
    assert abs(nr.identified) > 2 * Z95 * nr.stderr  # an informative interval
    found = undetermined(res.identification, ["Z_w", "N_r"])
    assert found == ("Z_w",)
    refined = run_session(s.replace(identification=s.identification.replace(refine="output-error")))
    start = refined.identification.refinement.start_values
    assert start["Z_w"] == pytest.approx(-0.3, rel=1e-12)
    assert start["N_r"] == pytest.approx(nr.identified, rel=1e-12)
    assert nr.identified != res.vehicle.coefficients["N_r"]


def test_the_sandwich_summed_block_by_block_is_the_sandwich():
    # coloured residuals in blocks of different lengths, one with a NaN row and one too short to
    # count: the parts summed one block at a time give block_information's sums (rows, e^T e
    # exactly; A and B to rounding) and the same covariance
    from auvtui.ident.uncertainty import block_information, covariance_of, summed_information

    rng = np.random.default_rng(7)
    blocks = []
    for m in (40, 75, 1, 120):
        G = rng.normal(size=(m, 3))
        e = np.convolve(rng.normal(size=m + 4), np.ones(5) / 5, mode="valid")[:m]
        blocks.append((e, G))
    blocks[1][0][3] = np.nan
    As, Bs, ss, ns, lag = block_information(blocks, max_lag=6)
    A, B, s2, n, lag2 = summed_information(iter(blocks), 6)
    assert n == sum(ns) == 40 + 74 + 120 and lag2 == lag == 6
    assert s2 == pytest.approx(sum(ss), rel=1e-14)
    np.testing.assert_allclose(A, np.sum(As, axis=0), rtol=1e-13)
    np.testing.assert_allclose(B, np.sum(Bs, axis=0), rtol=1e-12)
    one = covariance_of(A, B, s2, n, lag2)
    ref = sandwich(blocks, max_lag=6)
    np.testing.assert_allclose(one.stderr, ref.stderr, rtol=1e-12)
    np.testing.assert_allclose(one.stderr_white, ref.stderr_white, rtol=1e-12)
