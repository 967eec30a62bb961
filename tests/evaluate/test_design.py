"""The maneuver designer: its information matrix is the refinement's, its interval rule
is the refinement's, its criteria and greedy sequence follow hand-worked cases, its
limits refuse what breaks them, and the command line and the files it writes."""

import math

import numpy as np
import pytest

from auvtui.cli import main
from auvtui.data.record import Record
from auvtui.evaluate.design import (
    DesignBasis,
    DesignLimits,
    Flight,
    candidate_maneuvers,
    command_csv_text,
    fly_candidates,
    greedy_sequence,
    information_matrix,
    predicted_stderr,
    rank,
    score,
)
from auvtui.ident.refine import RefineOptions, refine
from auvtui.model.maneuvers import Step3211, TurningCircle, Zigzag
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate

LATERAL = ("Y_v", "Y_r", "Y_dr", "N_v", "N_r", "N_dr")
CHANNELS = ("psi", "r", "v", "p", "phi")


def test_information_is_the_refinements(nps, U6):
    # the white-noise standard errors the refinement reports on a noisy run equal those of
    # the designer's information of the same run flown noise-free (the same Jacobian)
    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=60), U6, 0.02)
    model = MeasurementModel(preset="low", rate_hz=10.0)
    noisy = Record.from_sim(measure(run, model, seed=4))
    clean = Record.from_sim(measure(run, MeasurementModel(preset="none", rate_hz=10.0)))
    opts = RefineOptions(channels=CHANNELS, prune=False)
    sig = {c: model.sigmas[c] for c in CHANNELS}
    res = refine([noisy], nps, {k: nps.coefficients[k] for k in LATERAL}, LATERAL, sig, opts)
    (M,) = information_matrix([clean], nps, LATERAL, sig, opts)
    se = np.sqrt(np.diag(np.linalg.inv(M)))
    for k, s in zip(LATERAL, se):
        assert s == pytest.approx(res.stderr_white[k], rel=0.1), k
    # the weights are 1 / sigma: twice the noise is a quarter of the information
    (M2,) = information_matrix([clean], nps, LATERAL, {c: 2 * s for c, s in sig.items()}, opts)
    assert np.allclose(M2, M / 4, rtol=1e-9)


def test_predicted_stderr_follows_the_pruning_rule():
    # independent: se (0.5, 1.0); the second (value 0.1) includes zero and is put at the
    # prior, keeping its full standard error; the first keeps 1 / sqrt(4)
    M = np.array([[4.0, 0.0], [0.0, 1.0]])
    assert predicted_stderr(M, ("a", "b"), np.array([1.0, 0.1])) == {"a": 0.5, "b": 1.0}
    # correlated: full se_a = sqrt(1 / (4 - 1.9^2)) = 1.6013; with b at the prior 0.5
    M = np.array([[4.0, 1.9], [1.9, 1.0]])
    full = predicted_stderr(M, ("a", "b"), np.array([10.0, 100.0]))  # both kept
    assert full["a"] == pytest.approx(math.sqrt(1 / (4 - 1.9**2)), rel=1e-9)
    kept = predicted_stderr(M, ("a", "b"), np.array([10.0, 0.1]))
    assert kept["a"] == pytest.approx(0.5, rel=1e-9)
    assert kept["b"] == pytest.approx(math.sqrt(4 / (4 - 1.9**2)), rel=1e-9)
    # nearly collinear: full se_a = sqrt(1 / (4 - 1.99^2)) = 5.006, so a = 3 would go with b if
    # judged at once; b goes first (the least determined) and a alone has 1 / sqrt(4)
    M = np.array([[4.0, 1.99], [1.99, 1.0]])
    one_by_one = predicted_stderr(M, ("a", "b"), np.array([3.0, 0.1]))
    assert one_by_one["a"] == pytest.approx(0.5, rel=1e-9)
    assert one_by_one["b"] == pytest.approx(math.sqrt(4 / (4 - 1.99**2)), rel=1e-9)
    # the refinement's own pruning, when given, instead of the rule
    given = predicted_stderr(M, ("a", "b"), np.array([30.0, 100.0]), pruned=("b",))
    assert given["a"] == pytest.approx(0.5, rel=1e-9)


def _basis(M0):
    n = len(M0)
    names = tuple("abcd"[:n])
    return DesignBasis(
        vehicle=None,  # type: ignore[arg-type]
        names=names,
        theta=np.full(n, 100.0),  # never pruned
        information=np.array(M0, float),
        prior_information=np.zeros((n, n)),
        stderr_now=dict.fromkeys(names, 1.0),
        judged=names,
        sigmas={},
        speed=1.0,
        sim_dt=0.02,
        rate_hz=None,
    )


def _flight(label, duration=100.0):
    return Flight(Zigzag(name=label, duration_s=duration), None, 0.0, 0.0, 0.0, 0.0, ())


def test_scores_by_hand():
    b = _basis(np.eye(2))
    s = score(b, _flight("x"), np.diag([3.0, 0.0]))
    assert s.d_gain == pytest.approx(math.log(4.0))
    assert s.a_ratio == pytest.approx((0.25 + 1.0) / 2)
    assert s.stderr_after == pytest.approx({"a": 0.5, "b": 1.0})
    focus = score(b, _flight("x"), np.diag([3.0, 0.0]), focus=("b",))
    assert focus.a_ratio == pytest.approx(1.0)


def test_greedy_picks_given_the_picks_before():
    # alone, A and its near twin B rank first and second; given A, B adds little and the
    # greedy sequence takes C (independent information) instead
    b = _basis(np.eye(2))
    infos = {"A": np.diag([100.0, 0.0]), "B": np.diag([99.0, 0.0]), "C": np.diag([0.0, 50.0])}
    sugg = [score(b, _flight(k), M) for k, M in infos.items()]
    assert [s.maneuver.name for s in rank(sugg)] == ["A", "B", "C"]
    seq = greedy_sequence(b, rank(sugg), budget_s=200.0)
    assert [s.maneuver.name for s in seq] == ["A", "C"]
    assert seq[1].d_gain == pytest.approx(math.log(51.0))
    # the budget counts: 150 s holds one 100 s maneuver
    assert len(greedy_sequence(b, rank(sugg), budget_s=150.0)) == 1


def test_focus_ranks_by_the_focus():
    b = _basis(np.eye(2))
    sugg = [score(b, _flight("A"), np.diag([100.0, 0.0])), score(b, _flight("C"), np.diag([0.0, 3.0]))]
    assert [s.maneuver.name for s in rank(sugg)] == ["A", "C"]
    focused = [score(b, s.flight, s.information, focus=("b",)) for s in sugg]
    assert [s.maneuver.name for s in rank(focused, ("b",))] == ["C", "A"]


def test_candidates_and_limits(nps, U6):
    lim = DesignLimits(duration_s=60.0)
    cands = candidate_maneuvers(nps, lim)
    assert len(cands) >= 50
    assert {c.type for c in cands} >= {
        "zigzag",
        "turning_circle",
        "vertical_zigzag",
        "3211",
        "211",
        "multisine",
    }
    assert all(c.duration_s == 60.0 for c in cands)
    tight = DesignLimits(
        max_deflection_deg=10.0, max_rate_deg_s=5.0, depth_band_m=1.0, max_pitch_deg=5.0, duration_s=60
    )
    assert all(
        getattr(c, "amplitude_deg", 0) in ((), 0) or max(np.atleast_1d(c.amplitude_deg)) <= 10
        for c in candidate_maneuvers(nps, tight)
    )
    flights = fly_candidates(
        nps,
        [
            TurningCircle(rudder_deg=25, duration_s=60),
            Step3211(surface="stern_plane", amplitude_deg=8, duration_s=60),
        ],
        U6,
        0.02,
        10.0,
        tight,
    )
    turn, steps = flights
    assert not turn.ok and any("rudder 25.0 deg > 10" in v for v in turn.violations)
    assert any("depth change" in v for v in turn.violations)
    assert any("stern_plane rate" in v for v in steps.violations)  # steps at the servo's 20 deg/s
    assert any("pitch" in v for v in steps.violations)
    # the record is logged at the data's rate
    assert steps.record.dt == pytest.approx(0.1)


def test_command_series_csv(nps, U6):
    (f,) = fly_candidates(
        nps,
        [Step3211(surface="rudder", amplitude_deg=6, step_s=1.0, duration_s=20)],
        U6,
        0.02,
        10.0,
        DesignLimits(duration_s=20),
    )
    text = command_csv_text(f, "npsauv2")
    lines = [x for x in text.splitlines() if not x.startswith("#")]
    assert lines[0] == "t,dr,ds,db"
    rows = np.array([[float(v) for v in x.split(",")] for x in lines[1:]])
    assert rows.shape == (1001, 4)
    a = math.radians(6)
    at = {t: rows[int(round(t / 0.02)), 1] for t in (1.0, 3.0, 6.0, 7.5, 8.5, 12.0)}
    assert at == pytest.approx({1.0: 0.0, 3.0: a, 6.0: -a, 7.5: a, 8.5: -a, 12.0: 0.0})
    assert np.all(rows[:, 2:] == 0.0)


def test_suggest_refuses_bad_arguments_before_running(capsys):
    assert main(["--suggest", "rich-training", "--focus", "Y_vv,X_uu"]) == 2
    assert "--focus" in capsys.readouterr().err
    assert main(["--suggest", "rich-training", "--max-pitch-deg", "-3"]) == 2
    assert main(["--suggest", "rich-training", "--budget-s", "10"]) == 2
    assert main(["--suggest", "rich-training", "--top", "0"]) == 2
    assert main(["--batch", "--budget-s", "100"]) == 2
    assert "go with --suggest" in capsys.readouterr().err


def _short_session(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        "version: 1\nvehicle: npsauv2\nspeed_kn: 6\ndt: 0.05\n"
        "measurement: {preset: medium, rate_hz: 10}\n"
        "training:\n  - {type: zigzag, amplitude_deg: 15, duration_s: 60}\n"
        "validation: []\nidentification: {refine: output-error, dofs: [Y, N, K]}\n"
    )
    return path


@pytest.mark.slow
def test_suggest_end_to_end(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(
        ["--suggest", str(_short_session(tmp_path)), "--budget-s", "120", "--out", str(out), "--quiet"]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    assert "Maneuver design (D-optimal)" in text and "Greedy sequence within 120 s" in text
    files = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert "session.yaml" in files and "suggestions.txt" in files
    assert any(f.startswith("commands/seq-01-") for f in files)
    from auvtui.sessions.files import load_session

    s = load_session(str(out / "session.yaml"))
    assert len(s.training) == 3  # the zigzag and the greedy sequence of two 60 s maneuvers


def test_information_through_any_map_is_the_same(nps, U6):
    # the chunks go through a map-like callable: an executor's map gives the serial result,
    # and each chunk's job pickles (a process pool or a cluster can take it)
    import pickle
    from concurrent.futures import ThreadPoolExecutor

    from auvtui.evaluate.design import candidate_information

    lim = DesignLimits(duration_s=30.0)
    maneuvers = [
        Zigzag(amplitude_deg=10, duration_s=30),
        Step3211(surface="rudder", amplitude_deg=8, step_s=1.0, duration_s=30),
        TurningCircle(rudder_deg=10, duration_s=30),
    ]
    flights = fly_candidates(nps, maneuvers, U6, 0.05, 10.0, lim)
    b = _basis(np.eye(len(LATERAL)))
    b.vehicle, b.names, b.sigmas = nps, LATERAL, {c: 1e-3 for c in RefineOptions().channels}
    serial = candidate_information(b, flights, map, chunk=2)
    with ThreadPoolExecutor(2) as ex:
        pooled = candidate_information(b, flights, ex.map, chunk=2)
    assert all(a is not None and np.array_equal(a, p) for a, p in zip(serial, pooled))
    jobs = []
    candidate_information(b, flights, lambda f, js: (jobs.extend(js), map(f, js))[1], chunk=2)
    assert len(jobs) == 2
    assert pickle.loads(pickle.dumps(jobs[0]))[2] == LATERAL


@pytest.mark.parametrize("accelerometers", [False, True])
def test_the_basis_is_the_refinements_information_on_noisy_data(accelerometers: bool):
    # a vertical zigzag at `medium`, 10 Hz, depth z compared: the designer's standard errors of
    # the data flown (at the identified model, on the noisy records) are those the refinement
    # reports for the coefficients it kept (without z they were 1.2-3.6x wider, with the
    # smoothed start states uncorrected up to 1.7x). With the accelerometers compared too the
    # refit's restart from corrected start states ended 0.04 above the fit before it and was
    # dropped with its start states: the refinement reported Z_q 1.25x wider and a depth residual
    # of 0.13 m (13 sigma), linearised at start states the fit had not corrected
    from auvtui.evaluate.design import design_basis
    from auvtui.pipeline import run_session
    from auvtui.sessions.session import session_from_dict

    s = session_from_dict(
        {
            "version": 1,
            "vehicle": "npsauv2",
            "speed_kn": 6,
            "dt": 0.05,
            "measurement": {"preset": "medium", "rate_hz": 10},
            "training": [
                {"type": "vertical_zigzag", "amplitude_deg": 15, "switch_deg": 10, "duration_s": 60}
            ],
            "validation": [],
            "identification": {"refine": "output-error", "dofs": ["Z", "M"]}
            | (
                {"output_channels": ["psi", "r", "v", "p", "phi", "theta", "q", "w", "z", "v_dot", "w_dot"]}
                if accelerometers
                else {}
            ),
        }
    )
    res = run_session(s)
    ref = res.identification.refinement
    b = design_basis(res.identification, res.records, res.identified_vehicle, s.speed, s.dt)
    assert "z" in ref.channels and b.options.channels == ref.channels
    assert ("w_dot" in ref.channels) == accelerometers
    # the fit's own depth residual is at the depth cell's noise (0.01 m)
    assert ref.residual_rms["z"] < 1.5 * ref.sigmas["z"]
    kept = [k for k in ref.free if k not in ref.pruned]
    assert {"Z_w", "Z_q", "M_w", "M_q"} <= set(kept)
    for k in kept:
        assert b.stderr_model_now[k] == pytest.approx(ref.stderr_white[k], rel=0.05), k
