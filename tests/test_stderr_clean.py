"""stderr carries auvtui's own lines only: progress, the closing lines and one-line errors.

A numpy RuntimeWarning (an overflow on a hostile value, 0/0) is counted into a note of the
report, never printed. The runs go through a child process: pytest's own warning capture
would hide a printed warning in process."""

import os
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
import yaml
from logs_helpers import signals, write_csv

from auvtui.data.conditioning import noise_sigma, resolution
from auvtui.numwarnings import counted_warnings

#: what auvtui itself writes to stderr
OWN = re.compile(r"^(auvtui: |\[\s*\d+\.\d %\] |finished in \d|wrote \d+ (files|logs))")


def run_cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("PYTHONWARNINGS", None)
    return subprocess.run(
        [sys.executable, "-m", "auvtui", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
        env=env,
        check=False,
    )


def stray(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.strip() and not OWN.match(line)]


def hostile_session(tmp_path, channel: str, value: str = "1e308") -> str:
    cols = signals(n=1001, dt=0.05)
    path = write_csv(tmp_path / f"{channel}.csv", cols)
    lines = path.read_text().splitlines()
    j = lines[0].split(",").index(channel)
    cells = lines[300].split(",")
    cells[j] = value
    lines[300] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    session = {
        "version": 1,
        "name": f"hostile-{channel}",
        "vehicle": "npsauv2",
        "speed_kn": 6,
        "training": [{"type": "log", "file": path.name}],
        "validation": [{"type": "log", "file": path.name}],
        "identification": {"refine": "none"},
    }
    spath = tmp_path / f"{channel}.yaml"
    spath.write_text(yaml.safe_dump(session))
    return str(spath)


@pytest.mark.parametrize("channel", ["r", "dr"])
def test_a_hostile_log_gives_no_stray_stderr_line(tmp_path, channel):
    proc = run_cli("--batch", "--no-plots", hostile_session(tmp_path, channel))
    assert proc.returncode in (0, 1, 2), proc.stderr
    assert stray(proc.stderr) == []
    assert "Traceback" not in proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("example", ["paper-experiment", "rich-training", "trial-logs"])
def test_bundled_examples_give_only_auvtuis_lines(tmp_path, example):
    proc = run_cli("--batch", "--no-plots", example, "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert stray(proc.stderr) == []
    assert proc.stderr.splitlines()[-1].startswith("wrote ")


@pytest.mark.slow
def test_export_gives_only_auvtuis_lines(tmp_path):
    proc = run_cli("--export-logs", "rich-training", "--out", str(tmp_path / "logs"))
    assert proc.returncode == 0, proc.stderr
    assert stray(proc.stderr) == []


def test_counted_warnings_count_instead_of_printing(capsys):
    with counted_warnings() as caught:
        for _ in range(3):
            np.float64(1e308) * 10.0  # overflow
        warnings.warn("a library's own warning", UserWarning, stacklevel=1)
    assert caught.total == 4
    assert caught.note() == (
        "4 warnings caught: overflow encountered in scalar multiply (3); a library's own warning (1)"
    )
    assert capsys.readouterr().err == ""


def test_noise_level_of_a_channel_with_a_value_that_overflows():
    rng = np.random.default_rng(1)
    x = 0.01 * rng.standard_normal(2000)
    clean = noise_sigma(x)
    x[700] = 1e308  # its second differences overflow: a spike, left out
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert noise_sigma(x) == pytest.approx(clean, rel=0.01)
        q = np.round(x[:699] / 1e-3) * 1e-3
        assert resolution(np.append(q, 1e308)) == pytest.approx(1e-3)
