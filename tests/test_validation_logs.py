"""A validation log that cannot be replayed (its surge not positive) is refused before any
work, naming the log and the sample; validate_log itself records it as the log's result."""

import dataclasses
import shutil
import time
from pathlib import Path

import numpy as np

from auvtui.cli import main
from auvtui.evaluate.validate import validate_log
from auvtui.sessions.files import load_session

EXAMPLES = Path(__file__).resolve().parents[1] / "auvtui" / "examples"


def _negate_u(src: Path, dst: Path, from_row: int = 0) -> None:
    lines = src.read_text().splitlines()
    head = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    iu = lines[head].split(",").index("u")
    out = lines[: head + 1]
    for k, line in enumerate(lines[head + 1 :]):
        cells = line.split(",")
        if k >= from_row:
            cells[iu] = repr(-abs(float(cells[iu])))
        out.append(",".join(cells))
    dst.write_text("\n".join(out) + "\n")


def _session_with_bad_validation_log(tmp_path: Path, from_row: int = 0) -> Path:
    shutil.copytree(EXAMPLES / "trial-logs", tmp_path / "trial-logs")
    _negate_u(tmp_path / "trial-logs" / "zigzag-15-15.csv", tmp_path / "trial-logs" / "neg.csv", from_row)
    text = (EXAMPLES / "trial-logs.yaml").read_text()
    text = text.replace("file: trial-logs/zigzag-15-15.csv", "file: trial-logs/neg.csv")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


def test_validation_log_with_negative_surge_is_refused_before_any_work(tmp_path, capsys):
    path = _session_with_bad_validation_log(tmp_path)
    started = time.perf_counter()
    code = main(["--batch", "--quiet", str(path)])
    seconds = time.perf_counter() - started
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1
    # a log backwards throughout is the reader's own refusal (any log, training too)
    assert "neg.csv" in err and "u (column 'u')" in err and "scale: {u: -1}" in err
    assert "at or below 0 in 100 % of the samples" in err
    # nothing was identified: the whole identification takes several seconds more than this
    assert seconds < 5.0, seconds


def test_a_stretch_of_negative_surge_is_named_with_its_time(tmp_path, capsys):
    path = _session_with_bad_validation_log(tmp_path, from_row=800)  # 20 Hz: from t = 40 s
    assert main(["--batch", "--quiet", str(path)]) == 2
    err = capsys.readouterr().err
    assert "validation[1].u" in err and "at t = 40.00 s" in err and "201 of 1001 samples <= 0" in err
    assert "start_s / end_s" in err


def test_validate_log_records_a_log_no_model_can_fly(nps):
    session = load_session("trial-logs")
    rec = session.validation[0].read(session.base_dir, nps).record
    bad = dataclasses.replace(rec, u=np.where(np.arange(rec.n) > 10, rec.u, -1.0))
    out = validate_log(nps, nps, bad)
    assert out.identified is None and out.measured
    assert "positive, finite surge" in out.error and out.prior_error == out.error
    assert out.fit_pct == {}
