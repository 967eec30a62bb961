"""Model adequacy: residuals at the noise floor pass; cost, colour, cross-correlation and
equation fits far from it give the mismatch verdict and name what fits poorly."""

from __future__ import annotations

import numpy as np

from auvtui.evaluate.adequacy import (
    COST_FAR,
    Consistency,
    add_consistency,
    autocorrelation,
    equation_adequacy,
    inflation,
    residual_adequacy,
)

CHANNELS = ("psi", "r", "v", "p")


def windows_of(columns: dict[str, np.ndarray], n_windows: int = 4) -> list[np.ndarray]:
    W = np.column_stack([columns[c] for c in CHANNELS])
    return np.array_split(W, n_windows)


def ar1(rng, n: int, rho: float) -> np.ndarray:
    e = rng.standard_normal(n)
    x = np.empty(n)
    x[0] = e[0]
    for k in range(1, n):
        x[k] = rho * x[k - 1] + np.sqrt(1 - rho**2) * e[k]
    return x


def run(columns, source="given"):
    noise = dict.fromkeys(CHANNELS, 0.01)
    rms = {c: 0.01 * float(np.sqrt(np.mean(columns[c] ** 2))) for c in CHANNELS}
    return residual_adequacy(windows_of(columns), CHANNELS, noise, dict.fromkeys(CHANNELS, source), rms, 20)


def test_white_noise_is_adequate():
    rng = np.random.default_rng(1)
    res = run({c: rng.standard_normal(8000) for c in CHANNELS})
    assert res.verdict == "adequate" and not res.failed and not res.mismatch
    assert abs(res.normalized_cost - 1.0) < 0.05
    assert all(abs(f.inflation - 1.0) < 0.2 and abs(f.lag1) < 0.05 for f in res.channels.values())
    assert res.intervals == "Cramer-Rao" and res.reason == ""
    assert res.summary().startswith("model adequacy: adequate")


def test_the_variance_inflation_of_an_ar1_residual():
    # 1 + 2 sum_k (1 - k/(L+1)) rho^k, typed out for rho = 0.5, L = 3: 1 + 2 (0.75 * 0.5 +
    # 0.5 * 0.25 + 0.25 * 0.125) = 2.0625
    assert abs(inflation(np.array([1.0, 0.5, 0.25, 0.125])) - 2.0625) < 1e-12
    rng = np.random.default_rng(2)
    rho, n = autocorrelation([ar1(rng, 20000, 0.8)], 3)
    assert n == 20000 and abs(rho[1] - 0.8) < 0.02 and abs(rho[2] - 0.64) < 0.03


def test_coloured_residuals_fail_the_whiteness_test_and_name_the_channel():
    rng = np.random.default_rng(3)
    cols = {c: rng.standard_normal(8000) for c in CHANNELS}
    cols["r"] = ar1(rng, 8000, 0.9)
    res = run(cols)
    assert "whiteness" in res.failed and "r" in res.failed["whiteness"]
    assert res.channels["r"].lag1 > 0.8
    # colour alone at unit variance: the verdict is a mismatch (far from white) naming r and N
    assert res.channels["r"].inflation > 3.0
    assert res.mismatch and res.poor_channels == ["r"] and "N" in res.poor_equations
    assert "r" in res.summary() and "whiteness" in res.reason


def test_a_cost_far_above_one_is_a_mismatch_naming_channels_and_equations():
    rng = np.random.default_rng(4)
    cols = {c: rng.standard_normal(8000) for c in CHANNELS}
    cols["p"] = 3.0 * rng.standard_normal(8000)  # the model leaves 3 x the noise in roll rate
    res = run(cols)
    assert res.channels["p"].cost > COST_FAR and res.mismatch
    assert res.poor_channels == ["p"] and res.poor_equations == ["K"]
    assert "cost" in res.failed and "p" in res.failed["cost"]
    assert "worst p: residual RMS 2.9" in res.summary() or "worst p: residual RMS 3.0" in res.summary()


def test_the_cost_test_allows_an_estimated_sigma_its_error():
    # 10 % above 1: far outside the spread sqrt(2/n) of a given sigma, inside the tolerance of
    # a sigma estimated from the data
    rng = np.random.default_rng(5)
    cols = {c: np.sqrt(1.1) * rng.standard_normal(8000) for c in CHANNELS}
    assert "cost" in run(cols, "given").failed
    assert "cost" not in run(cols, "estimated").failed


def test_channels_that_err_together_fail_the_cross_correlation_test():
    rng = np.random.default_rng(6)
    common = rng.standard_normal(8000)
    cols = {c: rng.standard_normal(8000) for c in CHANNELS}
    cols["psi"] = (common + rng.standard_normal(8000)) / np.sqrt(2)
    cols["v"] = (common + rng.standard_normal(8000)) / np.sqrt(2)
    res = run(cols)
    assert "cross-correlation" in res.failed
    (a, b, rho), *_ = res.cross
    assert {a, b} == {"psi", "v"} and abs(rho - 0.5) < 0.05


def test_inconsistent_maneuvers_fail_and_decide_the_intervals():
    rng = np.random.default_rng(7)
    res = run({c: rng.standard_normal(8000) for c in CHANNELS})
    add_consistency(
        res, [Consistency("zigzag", 30.0, 26, 0.26), Consistency("turn", 95.0, 18, 1e-12, "N_r", 6.1)]
    )
    assert set(res.failed) == {"consistency"} and "turn" in res.failed["consistency"]
    assert "N_r off by 6.1 sd" in res.failed["consistency"]
    # consistency alone is no mismatch verdict (the residuals are at the noise floor)
    assert res.verdict == "adequate"


def test_equation_error_fits_decide_without_output_error_residuals():
    # the foreign-vehicle case: Z and K equations at R^2 0.62
    res = equation_adequacy({"Y": 0.998, "Z": 0.62, "K": 0.62, "M": 0.997, "N": 0.967})
    assert res.mismatch and res.poor_equations == ["Z", "K"]
    assert "Z (R^2 0.62)" in res.summary() and "K (R^2 0.62)" in res.summary()
    assert equation_adequacy({"Y": 0.999, "N": 0.995}).verdict == "adequate"
