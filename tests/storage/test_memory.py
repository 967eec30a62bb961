"""Memory: a session's peak is estimated from its runs and logs before the run (no sample of a
log parsed) and refused in one line when it cannot fit; the report and results.yaml give the
measured peak. benchmarks/bench_memory.py measures the estimate against peak RSS."""

import re
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml
from logs_helpers import signals, write_csv

from auvtui.cli import main
from auvtui.errors import InputError
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions import footprint
from auvtui.sessions.files import load_session, save_session
from auvtui.sessions.footprint import (
    IDENTIFY_BYTES,
    SIM_TRAINING_BYTES,
    check_session_memory,
    estimate_session,
    probe_log,
)
from auvtui.sessions.logentry import LogEntry
from auvtui.sessions.session import default_session


def test_estimate_is_linear_in_the_simulated_steps():
    short = default_session().replace(training=(Zigzag(duration_s=100),), validation=())
    long = default_session().replace(training=(Zigzag(duration_s=1100),), validation=())
    steps = (1100 - 100) / short.dt
    grown = estimate_session(long).bytes - estimate_session(short).bytes
    assert grown == pytest.approx((SIM_TRAINING_BYTES + IDENTIFY_BYTES) * steps)


def _log_session(tmp_path, n: int, dt_log: float, **entry) -> object:
    write_csv(tmp_path / "log.csv", signals(n=n, dt=dt_log))
    text = yaml.safe_dump(
        {
            "version": 1,
            "name": "log",
            "vehicle": "npsauv2",
            "speed_kn": 6,
            "training": [{"type": "log", "file": "log.csv", **entry}],
            "validation": [],
        }
    )
    (tmp_path / "s.yaml").write_text(text)
    return load_session(tmp_path / "s.yaml")


def test_a_log_counts_its_samples_at_the_grid_used_not_the_session_dt(tmp_path):
    own = _log_session(tmp_path, 501, 0.2)  # 5 Hz, 100 s
    assert estimate_session(own).training_steps == 501
    fine = _log_session(tmp_path, 501, 0.2, dt=0.001)  # the same log on a 1 ms grid
    assert estimate_session(fine).training_steps == 100_001
    assert estimate_session(fine).bytes > estimate_session(own).bytes + 8e7  # refined, 100k samples
    window = _log_session(tmp_path, 501, 0.2, dt=0.001, start_s=10, end_s=30)
    assert estimate_session(window).training_steps == 20_001


def test_the_probe_parses_no_sample(tmp_path, monkeypatch):
    session = _log_session(tmp_path, 2001, 0.05)

    def refuse(*args, **kwargs):
        raise AssertionError("a sample was parsed")

    monkeypatch.setattr(np, "loadtxt", refuse)
    monkeypatch.setattr(np, "genfromtxt", refuse)
    probe = probe_log(session.training[0], session.base_dir)
    assert probe.rows == 2001 and probe.duration_s == pytest.approx(100.0)
    assert probe.values == 2001 * 13  # the 13 canonical columns the reader parses


def test_a_mat73_probe_sees_every_dataset_without_reading_it(tmp_path):
    h5py = pytest.importorskip("h5py")
    cols = signals(n=1001, dt=0.02)
    path = tmp_path / "log.mat"
    with h5py.File(path, "w", userblock_size=512) as f:
        for name, v in cols.items():
            f.create_dataset(name, data=v[None, :]).attrs["MATLAB_class"] = np.bytes_("double")
        big = f.create_dataset("unused", shape=(1, 50_000_000), dtype="f8", chunks=(1, 1 << 20))
        big.attrs["MATLAB_class"] = np.bytes_("double")
    with open(path, "r+b") as f:
        f.write(b"MATLAB 7.3 MAT-file".ljust(128))
    assert path.stat().st_size < 1_000_000  # 400 MB declared, nothing written
    probe = probe_log(LogEntry(file=str(path)), None)
    assert probe.rows == 1001 and probe.duration_s == pytest.approx(20.0)
    if footprint.MAT73_READS_EVERY_DATASET:
        assert probe.read_bytes >= 8 * 50_000_000
    else:
        assert probe.read_bytes < 8 * 50_000_000


def test_monte_carlo_and_sensitivity_add_to_the_estimate():
    s = load_session("rich-training").replace(
        identification=load_session("rich-training").identification.replace(refine="output-error")
    )
    assert estimate_session(s, monte_carlo=8).bytes > estimate_session(s).bytes
    sens = default_session()
    assert estimate_session(sens, with_sensitivity=True).bytes >= estimate_session(sens).bytes
    assert estimate_session(s, export=True).parts.keys() == {"export"}


def test_refusal_names_the_figures_and_the_largest_stage(tmp_path):
    session = _log_session(tmp_path, 501, 0.2, dt=0.001)
    with pytest.raises(InputError) as err:
        check_session_memory(session, free=100e6)
    text = str(err.value)
    assert len(text.splitlines()) == 1 and str(session.source) in text
    assert "100001 training" in text and "most for the output-error refinement" in text
    assert "0.1 GB are available" in text


def _limited_run(args: list[str]) -> subprocess.CompletedProcess:
    code = textwrap.dedent(f"""
        import resource, sys
        from auvtui.cli import main
        resource.setrlimit(resource.RLIMIT_AS, (3_000_000_000, 3_000_000_000))
        sys.exit(main({args!r}))
    """)
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )


@pytest.mark.slow
def test_session_that_cannot_fit_is_refused_in_one_line(tmp_path):
    s = default_session().replace(dt=0.001, training=tuple(Zigzag(duration_s=1000) for _ in range(8)))
    path = tmp_path / "big.yaml"
    save_session(s, path)
    proc = _limited_run(["--batch", "--quiet", str(path)])
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1 and str(path) in err
    assert re.search(r"needs about 8\.\d GB", err) and "GB are available" in err


@pytest.mark.slow
def test_an_export_that_cannot_fit_is_refused_in_one_line(tmp_path):
    s = default_session().replace(dt=0.001, training=tuple(Zigzag(duration_s=1000) for _ in range(4)))
    path = tmp_path / "big.yaml"
    save_session(s, path)
    proc = _limited_run(["--export-logs", str(path), "--out", str(tmp_path / "logs"), "--quiet"])
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1 and "this export needs about" in err and "CSV text" in err
    assert not (tmp_path / "logs").exists()


def test_report_and_results_give_the_peak(tmp_path, capsys):
    s = default_session().replace(training=(Zigzag(duration_s=20),), validation=())
    path = tmp_path / "s.yaml"
    save_session(s, path)
    out = tmp_path / "out"
    assert main(["--batch", "--quiet", "--no-plots", str(path), "--out", str(out)]) == 0
    assert "memory: peak" in capsys.readouterr().out
    peak = yaml.safe_load((out / "results.yaml").read_text())["peak_memory_mb"]
    assert 50 < peak < 100_000


def test_loading_a_log_session_parses_no_sample(tmp_path, monkeypatch):
    """Loading checks the savgol window against each run's duration: a log's duration comes
    from its probe, so a session with a 10 GB log loads (and is refused) without reading it."""
    write_csv(tmp_path / "log.csv", signals(n=2001, dt=0.05))
    (tmp_path / "s.yaml").write_text(
        yaml.safe_dump(
            {
                "version": 1,
                "name": "log",
                "vehicle": "npsauv2",
                "speed_kn": 6,
                "training": [{"type": "log", "file": "log.csv", "end_s": 60}],
                "validation": [],
                "identification": {"derivatives": "savgol", "savgol_window_s": 1.0},
            }
        )
    )

    def refuse(*args, **kwargs):
        raise AssertionError("a sample was parsed")

    monkeypatch.setattr(np, "loadtxt", refuse)
    session = load_session(tmp_path / "s.yaml")
    assert session.training[0].duration_s == pytest.approx(60.0)
