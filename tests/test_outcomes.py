"""Fit outcomes are results: implausible or failed identifications are written with
their verdicts, the report says what happened, exit 1 only when nothing usable came out."""

import numpy as np
import pytest
import yaml

import auvtui.ident.identify as identify_mod
from auvtui.cli import main
from auvtui.ident import solvers
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.files import save_session
from auvtui.sessions.session import default_session


def noisy_session(tmp_path, sigma_v):
    path = tmp_path / "noisy.yaml"
    path.write_text(
        f"version: 1\nnoise: {{v: {sigma_v}}}\nvalidation: []\n"
        'identification: {derivatives: central, solver: svr-fast, despike: "off", refine: none}\n'
    )
    return path


def test_implausible_identified_value_is_a_result_not_an_input_error(tmp_path, capsys):
    # 3 cm/s of sway-velocity noise makes the w p regressor's coefficient absurd (|Y_wp'| ~ 48)
    out = tmp_path / "out"
    code = main(["--batch", "--quiet", "--no-plots", str(noisy_session(tmp_path, 0.03)), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    res = yaml.safe_load((out / "results.yaml").read_text())
    bad = {k: c for k, c in res["coefficients"].items() if c["verdict"] == "implausible"}
    assert bad, "expected an implausible coefficient"
    for c in bad.values():
        assert abs(c["identified"]) > 10 and not c["identifiable"] and "implausible" in c["reason"]
    assert res["outcome"] == "partial" and sorted(res["kept_reference"]) == sorted(bad)
    assert {c["verdict"] for c in res["coefficients"].values()} <= set(identify_mod.VERDICTS)
    model = yaml.safe_load((out / "identified-model.yaml").read_text())
    for name in bad:  # the identified model keeps the reference value, and says so
        assert model["coefficients"][name] == res["coefficients"][name]["reference"]
        assert name in model["notes"]
    assert "outcome: partial" in captured.out and "implausible values for" in captured.out


def test_svr_fast_that_does_not_converge_falls_back_and_says_so(monkeypatch):
    rng = np.random.default_rng(3)
    X = rng.standard_normal((5000, 4))
    y = X @ np.array([1.0, -2.0, 0.5, 3.0]) + 0.3 * rng.standard_normal(5000)
    from auvtui.ident import svr

    real = svr.fit_linear_svr
    monkeypatch.setattr(svr, "fit_linear_svr", lambda *a, **k: real(*a, **{**k, "max_iter": 2}))
    w, _, diag = solvers.fit_linear(X, y, solver="svr-fast")
    ols, *_ = np.linalg.lstsq(X, y, rcond=None)
    assert diag.fallback == "ols" and "did not converge in 2 iterations" in diag.fallback_reason
    np.testing.assert_allclose(w, ols, rtol=1e-10)
    assert diag.r2 > 0.9


def test_unconverged_svr_fast_returns_its_best_point_not_x_transpose_theta():
    # budget exhausted on a large noisy problem: the point returned must be at least as good
    # (primal objective) as the smoothed Newton iterate, never the far-off X^T theta
    from auvtui.ident.svr import fit_linear_svr, svr_objective

    rng = np.random.default_rng(0)
    n = 60_000
    X = rng.standard_normal((n, 5))
    y = X @ np.array([1.0, -0.5, 0.2, 2.0, -1.0]) + 1e-3 * rng.standard_normal(n)
    best = fit_linear_svr(X, y, C=10.0, epsilon=1e-6, fit_intercept=False)
    assert best.converged
    for budget in (3, 6, 10):
        res = fit_linear_svr(X, y, C=10.0, epsilon=1e-6, fit_intercept=False, max_iter=budget)
        assert not res.converged
        obj = svr_objective(X, y, res.coef, res.intercept, 10.0, 1e-6)
        obj_dual = svr_objective(X, y, X.T @ res.dual_coef, res.intercept, 10.0, 1e-6)
        assert obj <= obj_dual * (1 + 1e-12)
        assert obj <= 10 * best.objective, (budget, obj, best.objective)


def test_nothing_usable_exits_1_after_writing_the_verdicts(tmp_path, monkeypatch, capsys):
    from dataclasses import replace

    real = identify_mod.fit_linear

    def never_converges(*a, **k):
        w, c0, diag = real(*a, **k)
        return w, c0, replace(diag, converged=False)

    monkeypatch.setattr(identify_mod, "fit_linear", never_converges)
    s = default_session().replace(training=(Zigzag(amplitude_deg=20, duration_s=20),), validation=())
    path = tmp_path / "s.yaml"
    save_session(s, path)
    out = tmp_path / "out"
    assert main(["--batch", "--quiet", "--no-plots", str(path), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no coefficient could be identified" in err
    res = yaml.safe_load((out / "results.yaml").read_text())
    assert res["outcome"] == "nothing usable"
    assert {e["verdict"] for e in res["equations"].values()} == {"failed"}
    assert {c["verdict"] for c in res["coefficients"].values()} <= {"fit failed", "not excited"}


@pytest.mark.parametrize("verdict", ["identified", "not identifiable", "not excited"])
def test_default_run_verdicts_are_consistent(verdict, nps):
    from auvtui.sim.simulate import simulate, speed_m_s

    run = simulate(nps, Zigzag(amplitude_deg=20, duration_s=40), speed_m_s(6.0), 0.02)
    ident = identify_mod.identify([run], nps)
    coefs = [c for c in ident.coefficients.values() if c.status == verdict]
    assert coefs
    for c in coefs:
        assert c.identifiable == (verdict == "identified")
        assert c.excited == (verdict != "not excited")
    assert {r.verdict for r in ident.dofs.values()} == {"converged"}


def test_monte_carlo_on_noise_free_data_is_one_line_exit_2(capsys):
    # refine: auto does not refine noise-free runs, so there is no refinement to bootstrap
    code = main(["--batch", "--quiet", "--no-plots", "--monte-carlo", "3"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") <= 1 and "--monte-carlo" in err and "not refined" in err
    assert "Traceback" not in err
