"""Logs in sessions: the ``log`` entry, identification and validation from logs, --export-logs.

The round trip is the anchor: a session's simulated runs written as canonical CSV logs by
``--export-logs`` and read back as ``log`` entries must identify the same coefficients as
the simulated runs themselves (noise-free, to 1e-9 relative).
"""

import math

import numpy as np
import pytest
import yaml

from auvtui.cli import main
from auvtui.data.record import Record
from auvtui.errors import InputError
from auvtui.evaluate.validate import validate_log
from auvtui.model.maneuvers import MultiStep, TurningCircle, VerticalZigzag, Zigzag
from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session, load_vehicle, save_session
from auvtui.sessions.logentry import LogEntry, is_log
from auvtui.sessions.logexport import export_session_logs, log_csv_text
from auvtui.sessions.session import Session
from auvtui.sim.simulate import simulate


def small_session(tmp_path, **changes) -> Session:
    s = Session(
        name="round-trip",
        speed_kn=6.0,
        dt=0.05,
        training=(
            Zigzag(amplitude_deg=20, duration_s=40),
            VerticalZigzag(amplitude_deg=15, switch_deg=10, duration_s=40),
            MultiStep(surfaces=("rudder", "stern_plane"), amplitude_deg=15, duration_s=40, seed=3),
        ),
        validation=(
            Zigzag(amplitude_deg=10, first="port", duration_s=40),
            TurningCircle(rudder_deg=25, duration_s=30),
        ),
    )
    s = s.replace(**changes) if changes else s
    return save_session(s, tmp_path / "sim.yaml")


# ---- the entry --------------------------------------------------------------------------


def test_log_entry_reads_and_writes_its_keys():
    data = {
        "type": "log",
        "file": "trial-03.csv",
        "format": "csv",
        "columns": {"r": "yaw_rate"},
        "units": {"psi": "deg", "r": "deg/s"},
        "scale": {"dr": -1},
        "start_s": 10,
        "end_s": 190,
        "label": "zigzag 20/20 run 3",
    }
    e = LogEntry.from_dict(data)
    assert is_log(e) and e.label() == "zigzag 20/20 run 3" and e.start_s == 10.0
    assert e.to_dict() == data
    assert LogEntry.from_dict({"type": "log", "file": "a/b.csv"}).label() == "b.csv"


@pytest.mark.parametrize(
    "data, match",
    [
        ({"type": "log"}, "file: missing field"),
        ({"type": "log", "file": "x.csv", "colums": {}}, "unknown key 'colums'"),
        ({"type": "log", "file": "x.csv", "units": {"psi": "furlongs"}}, "psi"),
        ({"type": "log", "file": "x.csv", "columns": {"yaw": "r"}}, "unknown channel 'yaw'"),
        ({"type": "log", "file": "x.csv", "scale": {"dr": 0}}, "non-zero"),
        ({"type": "log", "file": "x.csv", "start_s": 20, "end_s": 10}, "end_s 10 is not after"),
        ({"type": "log", "file": "x.csv", "dt": 1.0}, "dt: 1 is too large"),
        ({"type": "log", "file": 3}, "expected a file name"),
    ],
)
def test_bad_log_entries_are_one_line_errors(data, match):
    with pytest.raises(InputError, match=match) as info:
        LogEntry.from_dict(data)
    assert "\n" not in str(info.value)


def test_session_file_with_a_missing_log_names_file_and_line(tmp_path):
    (tmp_path / "s.yaml").write_text("version: 1\ntraining:\n  - type: log\n    file: nowhere.csv\n")
    with pytest.raises(InputError) as info:
        load_session(tmp_path / "s.yaml")
    text = str(info.value)
    assert "s.yaml:4" in text and "training[1].file" in text and "nowhere.csv" in text
    assert "not found" in text and str(tmp_path) in text


def test_log_paths_are_relative_to_the_session_file_and_rebased_on_save(tmp_path):
    sub = tmp_path / "trials"
    sub.mkdir()
    rec = Record.from_sim(simulate(load_vehicle("npsauv2"), Zigzag(duration_s=10), 3.0, 0.05))
    (sub / "run.csv").write_text(log_csv_text(rec))
    (sub / "s.yaml").write_text("version: 1\ntraining:\n  - {type: log, file: run.csv}\n")
    s = load_session(sub / "s.yaml")
    assert s.training[0].path(s.base_dir) == sub / "run.csv" and s.has_logs
    (tmp_path / "elsewhere").mkdir()
    saved = save_session(s, tmp_path / "elsewhere" / "copy.yaml")
    text = (tmp_path / "elsewhere" / "copy.yaml").read_text()
    assert "file: ../trials/run.csv" in text
    again = load_session(tmp_path / "elsewhere" / "copy.yaml")
    assert again.training[0].path(again.base_dir).resolve() == (sub / "run.csv").resolve()
    assert saved == again


# ---- round trip ----------------------------------------------------------------------------


def _identified(res):
    return {k: c.identified for k, c in res.identification.coefficients.items() if c.identified is not None}


@pytest.mark.parametrize("derivatives", ["auto", "central", "measured"])
def test_round_trip_exported_logs_identify_like_the_simulated_runs(tmp_path, derivatives):
    sim = small_session(
        tmp_path,
        # refine none: auto would refine the logs (measured data) but not the simulated runs
        identification=small_session(tmp_path).identification.replace(
            derivatives=derivatives, solver="ols", refine="none"
        ),
    )
    direct = run_session(sim)
    done = export_session_logs(sim, tmp_path / "logs")
    assert len(done.logs) == 5
    logged = load_session(done.session_file)
    assert all(is_log(m) for m in logged.maneuvers)
    again = run_session(logged)
    a, b = _identified(direct), _identified(again)
    assert set(a) == set(b) and len(a) >= 20
    for name in a:
        assert b[name] == pytest.approx(a[name], rel=1e-9, abs=1e-15), name
    # measured data: the reference is the prior, not a truth
    assert all(c.error_pct is None for c in again.identification.coefficients.values())
    assert any(c.error_pct is not None for c in direct.identification.coefficients.values())
    # the validation logs are replayed by both models against the (noise-free) measurement
    val = [v for v in again.validation if v.measured]
    assert len(val) == 2
    for v in val:
        # (the replay takes the logged deflections as inputs, the simulator its servo states)
        assert v.fit_prior_pct["psi"] > 99.9 and v.fit_prior_pct["r"] > 99.9
        assert v.fit_pct["psi"] > 99.9 and v.fit_pct["track"] > 99.9


def test_round_trip_with_medium_noise_uses_the_same_noisy_samples(tmp_path):
    sim = small_session(
        tmp_path,
        measurement={"preset": "medium"},
        # refine none: the refinement of simulated runs is given the measurement model's noise
        # levels, that of logs estimates them, so refined values differ by design
        identification=small_session(tmp_path).identification.replace(solver="ols", refine="none"),
    )
    direct = run_session(sim)
    again = run_session(load_session(export_session_logs(sim, tmp_path / "logs").session_file))
    a, b = _identified(direct), _identified(again)
    for name in a:
        assert b[name] == pytest.approx(a[name], rel=1e-7, abs=1e-12), name


# ---- validation against a log -----------------------------------------------------------------


def test_validation_against_a_measured_log_scores_the_right_model_higher(nps, U6):
    truth = nps.with_coefficients(
        {"N_r": 1.35 * nps.coefficients["N_r"], "N_dr": 0.75 * nps.coefficients["N_dr"]}
    )
    run = simulate(truth, Zigzag(amplitude_deg=20, duration_s=60), U6, 0.05)
    rec = Record.from_sim(run)
    measured = Record(
        **{**rec.__dict__, "source": "trial.csv", "present": frozenset(rec.present) - {"x", "y", "z"}}
    )
    v = validate_log(nps, truth, measured)
    assert v.measured and v.error is None and "track" not in v.fit_pct
    assert v.fit_pct["psi"] > 99.5 and v.fit_pct["r"] > 99.5
    assert v.fit_prior_pct["psi"] < v.fit_pct["psi"] - 5
    # the fit is computed against the measurement, by the NRMSE formula
    y, yhat = measured["r"], v.identified["r"]
    expect = 100 * (1 - np.linalg.norm(y - yhat) / np.linalg.norm(y - y.mean()))
    assert v.fit_pct["r"] == pytest.approx(expect, abs=1e-9)


def test_channels_that_hardly_move_are_marked_quiet(nps, U6):
    """A horizontal zigzag: theta (1.3 deg std, a 0.6 deg AHRS) and w move less than 3 noise
    sigmas (their fit % would be a huge negative number measuring the noise); psi, r, v move
    far more."""
    from auvtui.evaluate.validate import quiet_channels

    run = simulate(nps, Zigzag(amplitude_deg=20, duration_s=60), U6, 0.05)
    rec = Record.from_sim(run)
    rng = np.random.default_rng(3)
    states = rec.states.copy()
    sigma = {"theta": 0.01, "w": 0.01, "psi": 0.0087, "r": 0.0017, "v": 0.01, "p": 0.0017, "phi": 0.0044}
    from auvtui.data.record import RECORD_INDEX

    for ch, s in sigma.items():
        states[:, RECORD_INDEX[ch]] += s * rng.standard_normal(rec.n)
    measured = Record(
        **{
            **rec.__dict__,
            "states": states,
            "source": "trial.csv",
            "meta": {"sigma": sigma, "sigma_source": dict.fromkeys(sigma, "given")},
        }
    )
    assert float(np.std(rec["theta"])) < 3 * sigma["theta"] and float(np.std(rec["r"])) > 3 * sigma["r"]
    assert set(quiet_channels(measured)) == {"theta", "w"}
    v = validate_log(nps, nps, measured)
    assert v.quiet == ("theta", "w") and "theta" in v.fit_pct  # the number is kept for results.yaml


def test_a_diverging_model_is_an_error_note_not_a_crash(nps, U6):
    rec = Record.from_sim(simulate(nps, Zigzag(amplitude_deg=20, duration_s=30), U6, 0.05))
    unstable = nps.with_coefficients(
        {"N_r": -50 * nps.coefficients["N_r"], "Y_v": -5 * nps.coefficients["Y_v"]}
    )
    v = validate_log(nps, unstable, rec)
    assert v.error is not None and "diverged" in v.error and v.fit_pct == {}
    assert v.prior_error is None and v.fit_prior_pct["psi"] > 99.9


# ---- batch and CLI -----------------------------------------------------------------------------


def test_batch_on_exported_logs_writes_log_summaries_and_fits(tmp_path):
    sim = small_session(tmp_path)
    assert main(["--export-logs", str(sim.source), "--out", str(tmp_path / "logs"), "--quiet"]) == 0
    out = tmp_path / "out"
    assert (
        main(["--batch", str(tmp_path / "logs" / "session.yaml"), "--out", str(out), "--quiet", "--no-plots"])
        == 0
    )
    res = yaml.safe_load((out / "results.yaml").read_text())
    assert res["prior"] == "npsauv2" and res["reference_is_truth"] is False
    assert [lg["group"] for lg in res["logs"]] == ["training"] * 3 + ["validation"] * 2
    assert res["logs"][0]["duration_s"] == pytest.approx(40.0) and res["logs"][0]["rate_hz"] == 20
    c = res["coefficients"]["N_r"]
    assert c["reference"] == pytest.approx(load_vehicle("npsauv2").coefficients["N_r"])
    assert c["error_pct"] is None
    v = res["validation"][0]
    assert v["measured"] and v["fit_pct"]["psi"] > 99 and "fit_prior_pct" in v
    names = {p.name for p in (out / "validation").iterdir()}
    assert any(n.endswith("-measured.csv") for n in names) and any(n.endswith("-prior.csv") for n in names)
    report = (out / "report.txt").read_text()
    assert "Logs read" in report and "Validation against measured logs" in report
    # the written session.yaml still finds the logs (paths rebased to the output folder)
    assert load_session(out / "session.yaml").training[0].path(out).is_file()


def test_export_logs_refuses_bad_use(tmp_path, capsys):
    sim = small_session(tmp_path)
    assert main(["--export-logs", str(sim.source)]) == 2
    assert "--out" in capsys.readouterr().err
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    assert main(["--export-logs", str(sim.source), "--out", str(tmp_path / "full")]) == 2
    assert (tmp_path / "full" / "keep.txt").read_text() == "mine"
    assert main(["--export-logs", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_canonical_csv_header_and_exact_digits(nps, U6):
    rec = Record.from_sim(simulate(nps, Zigzag(duration_s=5), U6, 0.05))
    text = log_csv_text(rec, header="a test log")
    lines = text.splitlines()
    assert lines[0] == "# a test log"
    assert lines[1] == ("t,u,v,w,p,q,r,phi,theta,psi,dr,ds,db,x,y,z,v_dot,w_dot,p_dot,q_dot,r_dot")
    row = np.array([float(x) for x in lines[-1].split(",")])
    assert row[0] == rec.t[-1] and row[9] == rec["psi"][-1] and row[20] == rec["r_dot"][-1]
    assert math.isclose(row[1], U6, rel_tol=0, abs_tol=0)


# ---- the trial-logs example -------------------------------------------------------------------


def test_trial_logs_example_identifies_a_foreign_vehicle(tmp_path):
    out = tmp_path / "out"
    assert main(["--batch", "trial-logs", "--out", str(out), "--quiet", "--no-plots"]) == 0
    res = yaml.safe_load((out / "results.yaml").read_text())
    assert res["prior"] == "npsauv2" and not res["reference_is_truth"]
    logs = res["logs"]
    assert len(logs) == 7 and all(lg["rate_hz"] == pytest.approx(20.0) for lg in logs)
    assert all(len(lg["segments"]) == 1 and lg["surge"]["min"] < lg["surge"]["max"] for lg in logs)
    val = res["validation"]
    assert len(val) == 3
    for v in val:
        assert v["measured"] and v["fit_pct"]["psi"] >= 95.0 and v["fit_pct"]["r"] >= 95.0, v
        assert v["fit_prior_pct"]["psi"] < v["fit_pct"]["psi"] - 20  # the prior is far off
    # the trial vehicle's changes (kept only in tools/make_trial_logs.py) are found
    c = res["coefficients"]
    for name, truth in (("N_r", -0.012), ("N_dr", -0.01625), ("Y_v", -0.13)):
        assert c[name]["identified"] == pytest.approx(truth, rel=0.1), name
    shipped = [p for p in load_session("trial-logs").base_dir.joinpath("trial-logs").iterdir()]
    assert sum(p.stat().st_size for p in shipped) < 1_000_000


def test_trial_logs_are_what_the_generator_makes(tmp_path):
    import importlib.util
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "tools" / "make_trial_logs.py"
    spec = importlib.util.spec_from_file_location("make_trial_logs", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--out", str(tmp_path)]) == 0
    shipped = load_session("trial-logs")
    for entry in shipped.maneuvers:
        made = tmp_path / entry.file
        assert made.read_bytes() == entry.path(shipped.base_dir).read_bytes(), entry.file
    assert (tmp_path / "trial-logs.yaml").read_text() == Path(shipped.source).read_text()


def test_log_entry_info_for_a_list_of_entries():
    s = load_session("trial-logs")
    e = s.training[0]
    info = e.info(s.base_dir)
    assert info.label == "zigzag 20/20 stbd" and info.duration_s == pytest.approx(60.0)
    assert info.rate_hz == pytest.approx(20.0) and info.segments == 1
    assert any("surge varies" in w for w in info.warnings)  # 15 % in this log
    assert e.duration_s == pytest.approx(60.0)  # like a maneuver's, from the resolved file
    assert math.isnan(LogEntry(file="nowhere.csv").duration_s)
    assert "60.0 s at 20 Hz" in info.line()


def test_report_of_a_mixed_session_has_both_validation_tables(tmp_path):
    from auvtui.report import text_report

    sim = small_session(tmp_path)
    done = export_session_logs(sim, tmp_path / "logs")
    logged = load_session(done.session_file)
    log = logged.validation[1]
    mixed = sim.replace(
        validation=(sim.validation[0], LogEntry(file=str(log.path(logged.base_dir)), name=log.label()))
    )
    text = text_report(run_session(mixed), plots=False)
    assert "Validation fit % (NRMSE, 100 = identical to the reference model)" in text
    assert "ITTC figures: 1 zigzag 10/10 port" in text  # maneuvers counted from 1
    assert "Validation against measured logs" in text and "2 turn 25 deg stbd" in text
    only_sim = text_report(run_session(sim), plots=False)
    assert "ITTC figures: 1 zigzag 10/10 port" in only_sim and "measured logs" not in only_sim
