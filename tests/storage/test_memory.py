"""Memory: a session's peak is estimated before the run and refused when it cannot fit;
the report and results.yaml give the measured peak."""

import subprocess
import sys
import textwrap

import yaml

from auvtui.cli import main
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.files import save_session
from auvtui.sessions.session import default_session
from auvtui.storage.memory import TRAINING_BYTES_PER_STEP, estimate


def test_estimate_is_linear_in_the_steps():
    short = default_session().replace(training=(Zigzag(duration_s=100),), validation=())
    long = default_session().replace(training=(Zigzag(duration_s=1100),), validation=())
    steps = (1100 - 100) / short.dt
    assert estimate(long).bytes - estimate(short).bytes == TRAINING_BYTES_PER_STEP * steps


def test_session_that_cannot_fit_is_refused_in_one_line(tmp_path):
    s = default_session().replace(dt=0.001, training=tuple(Zigzag(duration_s=1000) for _ in range(8)))
    path = tmp_path / "big.yaml"
    save_session(s, path)
    code = textwrap.dedent(f"""
        import resource, sys
        from auvtui.cli import main
        resource.setrlimit(resource.RLIMIT_AS, (3_000_000_000, 3_000_000_000))
        sys.exit(main(["--batch", "--quiet", {str(path)!r}]))
    """)
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1 and str(path) in err
    assert "needs about 7.5 GB" in err and "GB are available" in err


def test_report_and_results_give_the_peak(tmp_path, capsys):
    s = default_session().replace(training=(Zigzag(duration_s=20),), validation=())
    path = tmp_path / "s.yaml"
    save_session(s, path)
    out = tmp_path / "out"
    assert main(["--batch", "--quiet", "--no-plots", str(path), "--out", str(out)]) == 0
    assert "memory: peak" in capsys.readouterr().out
    peak = yaml.safe_load((out / "results.yaml").read_text())["peak_memory_mb"]
    assert 50 < peak < 100_000
