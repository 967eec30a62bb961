"""Decisions by prediction on a vehicle outside the model: logs of Fossen's
PythonVehicleSimulator remus100 (tests/fixtures/pvs-remus100: 40 s at 10 Hz of the foreign data)
identified with the bundled remus100 prior. The refinement must not end worse than its start,
the model written is the candidate that predicts the validation log best, and a mismatch, a
reversed rudder, a diverging model and a prior no candidate beats are each reported."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

import auvtui.pipeline as pipeline_mod
from auvtui.cli import main
from auvtui.evaluate.outcome import mean_fit
from auvtui.evaluate.validate import validate_log
from auvtui.ident.identify import identify
from auvtui.pipeline import run_session
from auvtui.report import output_files, text_report
from auvtui.sessions.files import load_session, load_vehicle

FIXTURES = Path(__file__).resolve().parent / "fixtures" / "pvs-remus100"
TRAINING = ("zigzag-20-20-stbd", "multistep-rudder-stern", "vertical-zigzag-10-10-dive")


def session_file(tmp_path: Path, refine: str = "auto", scale: bool = True) -> Path:
    s = ", scale: {dr: -1}" if scale else ""
    lines = [
        "version: 1",
        "name: pvs-fixture",
        "vehicle: remus100",
        "speed_m_s: 2",
        "training:",
        *(f"  - {{type: log, file: {FIXTURES / n}.csv, label: {n}{s}}}" for n in TRAINING),
        "validation:",
        f"  - {{type: log, file: {FIXTURES / 'zigzag-10-10-stbd'}.csv, label: zigzag 10/10{s}}}",
        f"identification: {{derivatives: savgol, solver: ols, refine: {refine}}}",
    ]
    path = tmp_path / "session.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def refined(tmp_path_factory):
    """The fixture session with the defaults (refine auto: output error on logs)."""
    s = load_session(session_file(tmp_path_factory.mktemp("pvs")))
    return s, run_session(s)


def test_the_model_written_is_the_candidate_that_predicts_best(refined):
    s, res = refined
    table = res.candidates
    assert table is not None and table.mode == "validation logs" and table.records == ["zigzag 10/10"]
    chosen = table.score_of(table.chosen)
    for name in ("prior", "equation error", "output error"):
        assert chosen.score >= table.score_of(name).score, name
    # what validation reports is the chosen candidate, and identified-model.yaml holds it
    (v,) = res.validation
    assert v.fit_pct["psi"] == pytest.approx(chosen.fits["zigzag 10/10"]["psi"], abs=1e-9)
    model = yaml.safe_load(output_files(res, text_report(res, plots=False))["identified-model.yaml"])
    expect = table.chosen_candidate.vehicle(res.vehicle)
    for name, value in model["coefficients"].items():
        assert value == pytest.approx(expect.coefficients[name], rel=1e-12, abs=1e-15), name
    # checked independently: the equation-error model flown on the validation log predicts no
    # better than the one chosen (before, the refinement ended below its own start: prior
    # values for every coefficient its intervals rejected)
    ee = identify(res.records, res.vehicle, s.identification, reference_is_truth=False).apply_to(res.vehicle)
    alone = validate_log(res.vehicle, ee, v.reference)
    assert mean_fit(alone.fit_pct) <= mean_fit(v.fit_pct) + 1e-9
    assert mean_fit(v.fit_pct) > mean_fit(v.fit_prior_pct) + 50
    assert res.outcome.status == "ok" and res.outcome.exit_code == 0
    assert res.outcome.logs[0].better is True


def test_the_refinement_cannot_lose(refined):
    _, res = refined
    ref = res.identification.refinement
    # the result's training cost is not above the equation-error start's (on the same weights)
    assert ref.costs[ref.kept if ref.kept in ref.costs else "first fit"] <= ref.costs["equation-error start"]
    # the noise of the channels the model cannot reach was re-estimated from the first fit
    assert ref.sigma_raised and all(ref.sigmas[c] > ref.noise_sigmas[c] for c in ref.sigma_raised)
    # rejected coefficients hold the best-predicting candidate's values, not the prior's
    assert ref.held_from != "prior"
    held = {c.name for c in res.identification.coefficients.values() if c.held is not None}
    assert ref.pruned and set(ref.pruned) & held


def test_a_mismatch_is_said_first_and_decides_the_intervals(refined):
    _, res = refined
    ad = res.adequacy
    assert ad.mismatch and "phi" in ad.poor_channels and "K" in ad.poor_equations
    assert {"cost", "whiteness"} <= set(ad.failed) and ad.intervals.startswith("a jackknife over the 3")
    assert ad.summary() in res.identification.warnings and ad.reason in res.identification.warnings
    coefs = [c for c in res.identification.coefficients.values() if c.uncertainty == "output-error jackknife"]
    assert coefs
    text = text_report(res, plots=False)
    head = text.split("Identified coefficients")[0]
    assert "model mismatch" in head and "intervals from a jackknife" in head
    results = yaml.safe_load(output_files(res, text)["results.yaml"])
    assert results["adequacy"]["verdict"] == "mismatch" and results["adequacy"]["intervals_reason"]
    table = results["candidates"]
    assert table["chosen"] == res.candidates.chosen and table["held_out"] == "validation logs"
    row = next(c for c in table["candidates"] if c["name"] == "prior")
    assert set(row["fit_pct"]["zigzag 10/10"]) >= {"psi", "r", "v", "p"}
    val = results["validation"][0]
    assert val["window_s"] == 20.0 and val["windows"] == 2 and "psi" in val["fit_window_pct"]


def test_the_tui_says_the_outcome_the_mismatch_and_the_chosen_model(refined):
    pytest.importorskip("textual")
    from auvtui.report import outcome_line
    from auvtui.tui.panes.identification import decision_log, summary_text, trust_text

    _, res = refined
    lines = summary_text(res).splitlines()
    # the run summary: counts, the sensor errors when there are any, then the validation logs
    # with their windowed fits
    rest = lines[1:]
    if res.compatibility is not None and res.compatibility.parameters:
        assert rest[0] == res.compatibility.summary()
        rest = rest[1:]
    assert rest[0].startswith("zigzag 10/10: fit psi") and "(20 s windows: psi" in rest[0]
    # the trust lines: the verdict, the outcome, why the intervals are resampled, the model kept
    trust = trust_text(res).splitlines()
    assert trust[0].startswith("adequacy: model mismatch")
    assert any(line.startswith("trust: " + outcome_line(res)) for line in trust), trust
    assert any(line.startswith("intervals:") and "jackknife" in line for line in trust), trust
    assert any(line.startswith(f"kept: {res.candidates.chosen}") for line in trust), (
        res.candidates.chosen,
        trust,
    )
    # the run log: the outcome, the comparison table and every warning once
    log = decision_log(res)
    assert log[0] == res.outcome.line()
    assert any(line.startswith("Candidate models, each flown on 1 held-out records") for line in log)
    text = " ".join(" ".join(log).split())  # paragraphs wrap at 80 columns
    assert f"chosen: {res.candidates.chosen} ({' '.join(res.candidates.reason.split())})" in text
    for w in res.identification.warnings:
        assert sum(line in (w, f"warning: {w}") for line in log) == 1, w


def test_a_reversed_rudder_is_reported_before_the_fit(tmp_path):
    res = run_session(load_session(session_file(tmp_path, refine="none", scale=False)))
    hints = [w for w in res.identification.warnings if w.startswith("fin sign")]
    assert len(hints) == 1 and "dr looks reversed" in hints[0] and "scale: {dr: -1}" in hints[0]
    assert [f.surface for f in res.sanity.fin_signs if f.reversed] == ["dr"]
    # and the identified rudder derivative, of the other sign than the prior's, says so too
    assert any(w.startswith("physics: N_dr") and "opposite sign" in w for w in res.identification.warnings)


def test_a_model_that_diverges_in_validation_is_never_ok(tmp_path, monkeypatch):
    # the identified model validated with a roll damping of the destabilising sign diverges on
    # the validation log: the outcome is partial, with a warning, and results.yaml says which
    real = pipeline_mod.validate_log

    def unstable(prior, identified, record, **kw):
        return real(prior, identified.with_coefficients({"K_p": 0.05, "K_pp": 0.5}), record, **kw)

    monkeypatch.setattr(pipeline_mod, "validate_log", unstable)
    res = run_session(load_session(session_file(tmp_path, refine="none")))
    (v,) = res.validation
    assert v.diverged and res.outcome.status == "partial" and res.outcome.exit_code == 0
    assert any("diverges on" in r for r in res.outcome.reasons)
    assert any("diverges on 1 validation entry" in w for w in res.identification.warnings)
    assert res.outcome.logs[0].to_dict()["diverged"] is True


def test_a_destabilising_damping_value_is_reported(tmp_path, monkeypatch):
    # the fit gives a roll damping of the destabilising sign (the foreign-vehicle case: K_pp =
    # +1400e-5): results.yaml's warnings and sanity and the report's first lines say so, whether
    # or not the chosen model holds it
    real = pipeline_mod.identify

    def positive_roll_damping(*args, **kwargs):
        res = real(*args, **kwargs)
        c = res.coefficients["K_pp"]
        c.identified, c.excited, c.identifiable, c.verdict = 0.014, True, True, "identified"
        c.stderr, c.ci95 = 0.0005, (0.013, 0.015)  # a sign the data give: the interval excludes 0
        return res

    monkeypatch.setattr(pipeline_mod, "identify", positive_roll_damping)
    out = tmp_path / "out"
    code = main(
        ["--batch", "--quiet", "--no-plots", str(session_file(tmp_path, refine="none")), "--out", str(out)]
    )
    assert code in (0, 1)
    results = yaml.safe_load((out / "results.yaml").read_text())
    said = [w for w in results["warnings"] if w.startswith("physics: K_pp = +1400e-5")]
    assert len(said) == 1 and "destabilises roll" in said[0]
    assert {"name": "K_pp", "value": 0.014, "prior": pytest.approx(-6.0657e-5, rel=1e-4), "in": "fit"} in (
        results["sanity"]["damping_sign"]
    )
    head = (out / "report.txt").read_text().split("\n\n")[:4]
    assert any("K_pp = +1400e-5" in part for part in head)


def test_nothing_usable_when_no_candidate_beats_the_prior(tmp_path, capsys):
    # own-model runs exported as logs: the prior made the data, so no identified candidate
    # predicts the validation log better; --batch exits 1 and identified-model.yaml holds it
    session = tmp_path / "own.yaml"
    session.write_text(
        "version: 1\nvehicle: npsauv2\nspeed_kn: 6\ndt: 0.05\nmeasurement: {preset: medium}\n"
        "training:\n  - {type: zigzag, amplitude_deg: 20, switch_deg: 20, duration_s: 40}\n"
        "  - {type: zigzag, amplitude_deg: 10, switch_deg: 10, first: port, duration_s: 30}\n"
        "validation:\n  - {type: zigzag, amplitude_deg: 15, switch_deg: 15, duration_s: 30}\n"
        "identification: {derivatives: savgol, solver: ols, refine: none, dofs: [Y, K, N]}\n"
    )
    logs = tmp_path / "logs"
    assert main(["--export-logs", str(session), "--out", str(logs), "--quiet"]) == 0
    out = tmp_path / "out"
    code = main(["--batch", "--quiet", "--no-plots", str(logs / "session.yaml"), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "no candidate model predicts the held-out data" in err
    res = yaml.safe_load((out / "results.yaml").read_text())
    assert res["outcome"] == "nothing usable" and res["candidates"]["chosen"] == "prior"
    model = yaml.safe_load((out / "identified-model.yaml").read_text())["coefficients"]
    prior = load_vehicle("npsauv2").coefficients
    assert all(model.get(k, 0.0) == pytest.approx(v, rel=1e-12, abs=1e-15) for k, v in prior.items())


def test_without_validation_logs_the_training_maneuvers_are_left_out_one_by_one(tmp_path):
    path = session_file(tmp_path, refine="none")
    text = (
        path.read_text().split("validation:")[0]
        + "validation: []\n"
        + ("identification: {derivatives: savgol, solver: ols, refine: none}\n")
    )
    path.write_text(text)
    res = run_session(load_session(path))
    table = res.candidates
    assert table.mode == "leave one maneuver out" and table.records == list(TRAINING)
    ee = table.candidates["equation error"]
    # each training record is flown by the equation error fitted without it
    assert set(ee.folds) == set(TRAINING) and all(ee.folds[k] != ee.values for k in TRAINING)
    assert table.score_of(table.chosen).score > table.score_of("prior").score
    assert res.outcome.status in ("ok", "partial") and res.outcome.logs == []
