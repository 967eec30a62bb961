"""The headless --batch pipeline: end to end, outputs, exit codes, import hygiene."""

import subprocess
import sys
import textwrap

import pytest
import yaml

from auvtui.cli import main
from auvtui.model.maneuvers import TurningCircle, Zigzag
from auvtui.sessions.files import load_vehicle, save_session
from auvtui.sessions.session import default_session
from auvtui.sim.simulate import simulate

# child processes: the CLI end to end
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "out"
    code = main(["--batch", "--quiet", "--out", str(out)])
    return code, out


def test_default_batch_run_end_to_end(default_run, capsys):
    code, out = default_run
    assert code == 0
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    for expected in ("results.yaml", "identified-model.yaml", "session.yaml", "report.txt"):
        assert expected in names
    assert any(n.startswith("training/") and n.endswith(".csv") for n in names)
    assert sum(n.startswith("validation/") for n in names) == 4  # 2 maneuvers x 2 models


def test_results_yaml_schema_and_accuracy(default_run):
    _, out = default_run
    res = yaml.safe_load((out / "results.yaml").read_text())
    coefs = res["coefficients"]
    for c in coefs.values():
        assert {"reference", "identified", "error_pct", "share_pct", "vif", "identifiable"} <= set(c)
    # the paper's case: identifiable lateral coefficients within 0.5 %
    for name, c in coefs.items():
        if c["identifiable"] and c["error_pct"] is not None and name[0] in "YKN":
            assert c["error_pct"] < 0.5, name
    assert len(res["validation"]) == 2
    for v in res["validation"]:
        assert {"maneuver", "fit_pct", "ittc"} <= set(v)
        assert {"psi", "r", "v", "track"} <= set(v["fit_pct"])
        assert v["fit_pct"]["psi"] >= 99.0 and v["fit_pct"]["r"] >= 99.0


def test_identified_model_loads_and_resimulates(default_run, U6):
    _, out = default_run
    res = yaml.safe_load((out / "results.yaml").read_text())
    model = load_vehicle(str(out / "identified-model.yaml"))
    for name, c in res["coefficients"].items():
        if c["identified"] is not None:
            assert model.coefficients[name] == pytest.approx(c["identified"], rel=1e-12, abs=1e-300)
    run = simulate(model, Zigzag(amplitude_deg=10, duration_s=30), U6, 0.02)
    assert run.t[-1] == pytest.approx(30.0)


def test_resolved_session_reproduces_the_run(default_run, tmp_path):
    _, out = default_run
    again = tmp_path / "again"
    assert main(["--batch", "--quiet", str(out / "session.yaml"), "--out", str(again)]) == 0
    a = yaml.safe_load((out / "results.yaml").read_text())["coefficients"]
    b = yaml.safe_load((again / "results.yaml").read_text())["coefficients"]
    for name in a:
        assert a[name]["identified"] == b[name]["identified"]


def test_non_empty_out_dir_is_refused_and_untouched(tmp_path, capsys):
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["--batch", "--quiet", "--out", str(out)]) == 2
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    assert (out / "keep.txt").read_text() == "mine"
    err = capsys.readouterr().err
    assert "not empty" in err and "--force" in err


def short_session_file(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent(text))
    return path


BAD_SESSIONS = {
    "broken yaml": ("version: 1\ntraining: [\n", "YAML"),
    "not a mapping": ("- 1\n- 2\n", "not a mapping"),
    "unknown key": ("version: 1\nspeed_knots: 6\n", "speed_knots"),
    "missing vehicle file": ("version: 1\nvehicle: nowhere/auv.yaml\n", "vehicle"),
    "negative dt": ("version: 1\ndt: -0.01\n", "dt"),
    "unknown maneuver": ("version: 1\ntraining:\n  - {type: spiral}\n", "training[1].type"),
    "string for number": (
        "version: 1\ntraining:\n  - {type: zigzag, amplitude_deg: twenty}\n",
        "training[1].amplitude_deg",
    ),
    "wrong version": ("version: 2\n", "version"),
    "unknown solver": ("version: 1\nidentification: {solver: magic}\n", "identification.solver"),
    "unknown term": ("version: 1\nidentification: {terms: [Y_v, Y_q]}\n", "identification.terms"),
    "beyond the rudder limit": (
        "version: 1\ntraining:\n  - {type: zigzag, amplitude_deg: 40}\n",
        "training[1].amplitude_deg",
    ),
    "empty training": ("version: 1\ntraining: []\n", "training"),
    "bool for number": ("version: 1\ndt: true\n", "dt"),
    "unknown derivative": (
        "version: 1\nidentification: {derivatives: spline}\n",
        "identification.derivatives",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_SESSIONS))
def test_malformed_sessions_exit_2_with_one_line(tmp_path, capsys, case):
    text, field = BAD_SESSIONS[case]
    path = short_session_file(tmp_path, text)
    assert main(["--batch", "--quiet", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and field in err
    assert "Traceback" not in err


def test_missing_session_file(capsys):
    assert main(["--batch", "no/such/session.yaml"]) == 2
    assert "no/such/session.yaml" in capsys.readouterr().err


def test_divergence_exits_1(tmp_path, capsys):
    s = default_session().replace(
        coefficient_overrides={"M_q": 0.2, "M_w": 0.6},
        training=(Zigzag(amplitude_deg=20, duration_s=100),),
        validation=(),
    )
    path = tmp_path / "unstable.yaml"
    save_session(s, path)
    assert main(["--batch", "--quiet", str(path)]) == 1
    err = capsys.readouterr().err
    assert "diverged" in err and "t = " in err and "Traceback" not in err


def test_batch_path_imports_no_textual(tmp_path):
    s = default_session().replace(
        training=(Zigzag(amplitude_deg=20, duration_s=30),),
        validation=(TurningCircle(rudder_deg=25, duration_s=30),),
    )
    path = tmp_path / "short.yaml"
    save_session(s, path)
    code = textwrap.dedent(f"""
        import sys
        from auvtui.cli import main
        rc = main(["--batch", "--quiet", {str(path)!r}])
        bad = sorted(m for m in sys.modules if m.split(".")[0] in ("textual", "textual_plotext", "auvtui.tui"))
        assert rc == 0, rc
        assert not bad, bad
        assert "auvtui.tui" not in sys.modules
        print("clean")
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "clean" in proc.stdout


def test_help_documents_outputs_and_exit_codes(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for word in (
        "--batch",
        "--out",
        "--force",
        "results.yaml",
        "identified-model.yaml",
        "session.yaml",
        "exit codes",
        "130",
    ):
        assert word in text


def test_out_into_an_impossible_place_is_refused_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["--batch", "--quiet", "--out", str(blocker / "sub")]) == 2
    assert "--out" in capsys.readouterr().err


def test_force_keeps_files_no_earlier_run_wrote(tmp_path):
    out = tmp_path / "out"
    (out / "training").mkdir(parents=True)
    (out / "training" / "99-old-run.csv").write_text("t\n0\n")
    s = default_session().replace(training=(Zigzag(amplitude_deg=20, duration_s=30),), validation=())
    path = tmp_path / "s.yaml"
    save_session(s, path)
    assert main(["--batch", "--quiet", "--force", "--no-plots", str(path), "--out", str(out)]) == 0
    # the stale CSV is in no manifest of an earlier run: it is the user's and stays
    assert sorted(p.name for p in (out / "training").iterdir()) == [
        "01-zigzag-20-20-stbd.csv",
        "99-old-run.csv",
    ]
    model = yaml.safe_load((out / "identified-model.yaml").read_text())
    assert "Z_ds" in model["notes"]  # not excited: kept at the reference value, and said so


def test_exponent_without_dot_is_a_number(tmp_path):
    from auvtui.sessions.files import load_session

    path = short_session_file(tmp_path, "version: 1\nidentification: {epsilon: 1e-5, C: 1e2}\n")
    s = load_session(str(path))
    assert s.identification.epsilon == 1e-5 and s.identification.C == 100.0
