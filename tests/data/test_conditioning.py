"""Tests of the Hampel despiking pre-filter and of the huber solver."""

from __future__ import annotations

import numpy as np
import pytest

from auvtui.data.conditioning import despike, hampel, is_measured
from auvtui.ident.identify import IdentifyOptions, identify
from auvtui.ident.solvers import fit_linear
from auvtui.model.maneuvers import Zigzag
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate


def test_hampel_by_hand():
    # one spike among constants: window median 0, MAD 0 -> replaced by 0
    y, bad = hampel(np.array([0.0, 0, 0, 10, 0, 0, 0, 0]), 7, 3.0)
    np.testing.assert_array_equal(y, [0, 0, 0, 0, 0, 0, 0, 0])
    assert bad.tolist() == [False, False, False, True, False, False, False, False]
    # window [1, 2, 3, 9, 5, 6, 7]: median 5, |x - 5| = 4 3 2 4 0 1 2 -> MAD 2, scaled 2.9652;
    # 9 is 4 from the median: 4 < 3 x 2.9652, kept. With a threshold of 1 (2.9652): 9 is
    # flagged, and so are the edge samples 1 and 2 (judged against the same, first full
    # window: 4 and 3 from 5); 9 becomes the chord (3 + 5) / 2, the edges the first good value
    # (floor 0: the window MAD alone; the default floor, noise_sigma(x), is tested below)
    x = np.array([1.0, 2, 3, 9, 5, 6, 7])
    assert not hampel(x, 7, 3.0, floor=0.0)[1].any()
    y, bad = hampel(x, 7, 1.0, floor=0.0)
    assert bad.tolist() == [True, True, False, True, False, False, False]
    np.testing.assert_array_equal(y, [3, 3, 3, 4, 5, 6, 7])
    # a monotone ramp and a smooth peak pass unchanged
    t = np.linspace(0, 20, 2001)
    assert not hampel(np.sin(t), 7, 3.0)[1].any()
    with pytest.raises(Exception, match="odd"):
        hampel(x, 6)


def test_noise_sigma_and_the_scale_floor():
    from auvtui.data.conditioning import noise_sigma

    rng = np.random.default_rng(1)
    e = 0.3 * rng.standard_normal(200_000)
    assert noise_sigma(e) == pytest.approx(0.3, rel=0.01)
    t = np.arange(2000) * 0.02
    assert noise_sigma(3.0 + 2.0 * t - 0.5 * t**2) == pytest.approx(0.0, abs=1e-12)  # d2 constant
    # a sine's curvature x dt^2 is far below the noise: it barely moves the estimate
    assert noise_sigma(np.sin(t) + 0.01 * rng.standard_normal(t.size)) == pytest.approx(0.01, rel=0.05)
    # on pure Gaussian noise the window MAD of 7 samples flags about 4.7 % (its own noise);
    # floored at the noise level, about the 3-sigma tail (0.27 %) is
    _, loose = hampel(e, 7, 3.0, floor=0.0)
    _, floored = hampel(e, 7, 3.0)
    assert loose.mean() > 0.03
    assert 0.001 < floored.mean() < 0.005


def test_hampel_finds_the_spikes():
    rng = np.random.default_rng(0)
    t = np.arange(5000) * 0.02
    x = np.sin(0.5 * t) + 1e-3 * rng.standard_normal(t.size)
    idx = rng.choice(t.size, 50, replace=False)
    spiked = x.copy()
    spiked[idx] += 10 * np.std(x) * rng.choice([-1, 1], 50)
    y, bad = hampel(spiked, 7, 3.0)
    assert bad[idx].all()
    assert np.max(np.abs(y - x)) < 0.02


@pytest.mark.slow
def test_despike_leaves_the_input_alone_and_counts(nps, U6):
    r = simulate(nps, Zigzag(duration_s=30), U6, 0.02)
    assert not is_measured(r)
    m = measure(r, MeasurementModel(outliers={"fraction": 0.02, "size": 10}), seed=2)
    assert is_measured(m)
    before = m.states.copy()
    clean, counts = despike(m)
    np.testing.assert_array_equal(m.states, before)
    n = len(m.t)
    for c in ("p", "q", "r"):
        assert counts[c] >= round(0.02 * n)  # every spike, and few others
        assert counts[c] <= round(0.02 * n) + 20
    assert counts["v"] <= 5
    np.testing.assert_allclose(clean["r"], r["r"], atol=0.05 * np.std(r["r"]))
    # a Record (what logs become) is despiked alike; its measured u is kept
    from auvtui.data.record import Record

    rec = Record.from_sim(m)
    assert is_measured(rec)
    clean_rec, counts_rec = despike(rec)
    assert {c: counts_rec[c] for c in counts} == counts
    np.testing.assert_array_equal(clean_rec["r"], clean["r"])
    np.testing.assert_array_equal(rec["u"], m["u"])


def _errors(runs, nps, **kw):
    res = identify(runs, nps, IdentifyOptions(derivatives="savgol", solver="ols", dofs=("Y", "K", "N"), **kw))
    e = [c.error_pct for c in res.coefficients.values() if c.identifiable and c.error_pct is not None]
    return float(np.median(e)), res


def test_rate_spikes_barely_move_the_errors_with_the_filter(nps, U6):
    truth = [
        simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=100), U6, 0.02),
        simulate(nps, Zigzag(amplitude_deg=10, switch_deg=10, first="port", duration_s=80), U6, 0.02),
    ]
    clean = [measure(r, MeasurementModel(preset="low"), seed=k) for k, r in enumerate(truth)]
    spiked = [
        measure(r, MeasurementModel(preset="low", outliers={"fraction": 0.01, "size": 10}), seed=k)
        for k, r in enumerate(truth)
    ]
    base, res0 = _errors(clean, nps)
    assert res0.despiked is not None  # auto: on for measured data
    filtered, res1 = _errors(spiked, nps)
    unfiltered, _ = _errors(spiked, nps, despike="off")
    assert filtered <= 1.2 * base, (filtered, base)
    assert unfiltered > 3 * base, (unfiltered, base)
    assert sum(res1.despiked.values()) > sum(res0.despiked.values())
    # noise-free simulated runs are not filtered under auto
    assert identify(truth, nps, IdentifyOptions(dofs=("N",))).despiked is None


def test_huber_resists_outliers_in_the_target():
    rng = np.random.default_rng(5)
    X = rng.standard_normal((2000, 3))
    w_true = np.array([1.5, -0.7, 0.2])
    y = X @ w_true + 0.01 * rng.standard_normal(2000)
    w, _, diag = fit_linear(X, y, solver="huber")
    np.testing.assert_allclose(w, w_true, atol=2e-3)
    bad = rng.choice(2000, 60, replace=False)
    y[bad] += 50.0
    wh, _, _ = fit_linear(X, y, solver="huber")
    wo, _, _ = fit_linear(X, y, solver="ols")
    assert np.max(np.abs(wh - w_true)) < 5e-3 < np.max(np.abs(wo - w_true))


# ---- one rule for "measured": records, runs and the session agree ----------------------

MODELS = {
    "noise-free": {},
    "rate only": {"rate_hz": 10},
    "white noise": {"preset": "low"},
    "bias only": {"bias": {"r": 0.002, "psi": 0.01}},
    "drift only": {"drift": {"psi": 1e-3}},
    "quantization only": {"quantization": {"psi": 1.745e-3, "r": 3.49e-4}},
    "latency only": {"latency_s": 0.1},
    "outliers only": {"outliers": {"fraction": 0.01, "size": 10}},
}


@pytest.mark.parametrize("name", list(MODELS))
def test_records_sessions_and_auto_choices_agree_on_measured(name):
    from auvtui.ident.identify import condition, resolve_derivatives, resolve_refine
    from auvtui.pipeline import training_data
    from auvtui.sessions.files import load_session_vehicle
    from auvtui.sessions.session import session_from_dict

    s = session_from_dict(
        {
            "version": 1,
            "training": [{"type": "zigzag", "amplitude_deg": 20, "duration_s": 20}],
            "validation": [],
            "measurement": MODELS[name],
        }
    )
    noisy = s.measurement.is_noisy
    assert noisy == (name not in ("noise-free", "rate only"))
    _, runs, records, _ = training_data(s, s.check_maneuvers(load_session_vehicle(s)))
    assert s.refines_training == noisy
    assert resolve_refine("auto", records) == ("output-error" if noisy else "none")
    assert resolve_derivatives("auto", records) == ("savgol" if noisy else "central")
    _, despiked = condition(records, IdentifyOptions())
    assert (despiked is not None) == noisy
    if name in ("bias only", "quantization only", "latency only"):
        # nothing to despike: despiking a measured run must not eat its rounding or its offset
        assert not any(despiked.values()), despiked
    assert [is_measured(r) for r in runs] == [noisy] and [is_measured(r) for r in records] == [noisy]
    # the Record's own answer is the same rule; a simulated run is no log, however measured
    assert [r.is_measured for r in records] == [noisy] and not records[0].is_log


def test_a_simulated_measured_run_still_has_the_truth_as_reference(nps, U6):
    from auvtui.data.record import Record

    run = simulate(nps, Zigzag(duration_s=30), U6, 0.02)
    rec = Record.from_sim(measure(run, MeasurementModel(bias={"r": 0.002}), seed=1))
    assert rec.is_measured and rec.meta["measured"] and not rec.is_log
    res = identify([rec], nps, IdentifyOptions(solver="ols", dofs=("N",)))
    assert res.derivatives_used.startswith("savgol") and res.despiked is not None
    identified = [c for c in res.coefficients.values() if c.identifiable]
    assert identified and all(c.reference_is_truth and c.error_pct is not None for c in identified)


def test_a_quantized_channel_is_not_despiked_and_has_its_rounding_noise():
    from auvtui.data.conditioning import noise_sigma, resolution

    t = np.arange(5000) * 0.02
    q = 1e-3
    x = np.round(0.05 * np.sin(0.3 * t) / q) * q  # a staircase: 4 of 7 samples share a level
    assert resolution(x) == pytest.approx(q)
    assert noise_sigma(x) == pytest.approx(q / np.sqrt(12))  # the second differences are 0s
    assert not hampel(x, 7, 3.0)[1].any()
    spiked = x.copy()
    spiked[[500, 2500]] += 20 * q
    assert hampel(spiked, 7, 3.0)[1].tolist().count(True) == 2
    # continuous data, a parabola (its changes are multiples of the least one, at the vertex)
    # and a flat channel with a few equal spikes are not quantized
    rng = np.random.default_rng(3)
    assert resolution(np.sin(t) + 1e-3 * rng.standard_normal(t.size)) == 0.0
    assert resolution(3.0 + 2.0 * t - 0.5 * t**2) == 0.0
    flat = np.zeros(200)
    flat[::20] = 1.0
    assert resolution(flat) == 0.0 and hampel(flat, 7, 3.0)[1].sum() == 10


def _noise_sigma_as_defined(x: np.ndarray) -> float:
    """The white-noise estimate as its docstring defines it, with numpy's median and no short
    cut: the finite samples, at most NOISE_SAMPLES of them in blocks, the MAD of their second
    differences / sqrt(6), at least the rounding error of a quantized channel."""
    from auvtui.data.conditioning import MAD_SCALE, NOISE_BLOCK, NOISE_SAMPLES, resolution

    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) < 5:
        return 0.0
    if x.size > NOISE_SAMPLES:
        starts = np.linspace(0, x.size - NOISE_BLOCK, NOISE_SAMPLES // NOISE_BLOCK).astype(np.intp)
        x = x[starts[:, None] + np.arange(NOISE_BLOCK)]
    with np.errstate(over="ignore", invalid="ignore"):
        d2 = (x[..., 2:] - 2.0 * x[..., 1:-1] + x[..., :-2]).ravel()
    d2 = d2[np.isfinite(d2)]
    if len(d2) < 3:
        return 0.0
    mad = float(MAD_SCALE * np.median(np.abs(d2 - np.median(d2))) / np.sqrt(6.0))
    return max(mad, resolution(x.ravel()) / float(np.sqrt(12.0)))


def test_noise_sigma_gives_the_bits_of_its_definition():
    """The estimate's short cuts (no copy of finite data, one partition per median, the
    rounding test skipped when it cannot win) change no bit of it."""
    from auvtui.data.conditioning import noise_sigma

    rng = np.random.default_rng(8)
    t = np.arange(300_000) * 0.01
    smooth = 0.3 * np.sin(0.2 * t)
    cases = [
        smooth + 1e-3 * rng.standard_normal(t.size),  # longer than NOISE_SAMPLES: blocks
        smooth[:5000] + 1e-3 * rng.standard_normal(5000),
        np.round(smooth / 1e-3) * 1e-3,  # quantized, second differences mostly 0
        0.1 * np.sign(np.sin(0.2 * t)),  # a fin's square wave
        1.5 * t,  # a ramp: exact zeros and rounding
        np.zeros(1000),
        np.arange(4.0),
        np.r_[smooth[:20000], np.full(10, 1e308), smooth[:20000]],  # differences overflow
    ]
    for step in (0.1, 0.15, 0.2, 0.25, 0.3, 0.5, 1.0, 2.0):  # noise against the step: either term wins
        q = 1e-3
        cases.append(np.round((smooth[:50000] + step * q * rng.standard_normal(50000)) / q) * q)
    holed = cases[1].copy()
    holed[[10, 200, 4000]] = (np.nan, np.inf, -np.inf)
    cases.append(holed)
    for k, x in enumerate(cases):
        assert np.float64(noise_sigma(x)).tobytes() == np.float64(_noise_sigma_as_defined(x)).tobytes(), k
