"""Data compatibility in a session run: the sensor errors of the measured training data
estimated and reported (report, results.yaml, a warning by default) and, with
``correct``, removed."""

from __future__ import annotations

from typing import Any

import pytest

from auvtui.errors import InputError
from auvtui.pipeline import run_session
from auvtui.report import results_dict, text_report
from auvtui.sessions.session import Session, session_from_dict


def session(mode: str | None) -> Session:
    doc: dict[str, Any] = {
        "version": 1,
        "name": "planted",
        "vehicle": "npsauv2",
        "speed_kn": 6.0,
        "dt": 0.05,
        "seed": 3,
        "measurement": {"preset": "low", "rate_hz": 10.0, "bias": {"r": 3e-3}, "latency_s": {"p": 0.1}},
        "training": [
            {"type": "zigzag", "amplitude_deg": 20.0, "first": "starboard", "duration_s": 150.0},
            {"type": "vertical_zigzag", "amplitude_deg": 20.0, "switch_deg": 15.0, "duration_s": 100.0},
        ],
        "validation": [{"type": "zigzag", "amplitude_deg": 10.0, "duration_s": 40.0}],
        "identification": {"refine": "none"},
    }
    if mode is not None:
        doc["logs"] = {"compatibility": mode}
    return session_from_dict(doc)


def test_the_default_estimates_and_warns() -> None:
    s = session(None)
    assert s.logs.compatibility_mode == "estimate" and "logs" not in s.to_dict()


def test_correct_removes_the_planted_errors_and_reports_them() -> None:
    res = run_session(session("correct"))
    comp = res.compatibility
    assert comp is not None and comp.mode == "correct"
    b, d = comp.parameter("r", "bias"), comp.parameter("p", "delay")
    assert b.ci95[0] <= 3e-3 <= b.ci95[1] and b.significant
    assert d.ci95[0] <= 0.1 <= d.ci95[1] and d.significant
    assert {"r bias", "p delay"} <= set(comp.applied)
    # identification saw the corrected records: r's bias is gone
    raw = res.training[0]["r"]
    fixed = res.records[0]["r"]
    assert float((raw - fixed).mean()) == pytest.approx(3e-3, abs=4 * b.stderr)
    out = results_dict(res)["compatibility"]
    assert out["mode"] == "correct" and "r bias" in out["applied"]
    row = next(p for p in out["parameters"] if p["channel"] == "r" and p["kind"] == "bias")
    assert row["significant"] and row["ci95"][0] <= 3e-3 <= row["ci95"][1]
    text = text_report(res, plots=False)
    assert "data compatibility: corrected" in text and "r bias" in text
    assert not any("data compatibility" in w for w in res.identification.warnings)


def test_estimate_leaves_the_data_and_warns_off_does_nothing() -> None:
    res = run_session(session("estimate"))
    comp = res.compatibility
    assert comp is not None and comp.significant and not comp.applied
    assert (res.records[0]["r"] == res.training[0]["r"]).all()
    warning = next(w for w in res.identification.warnings if "data compatibility" in w)
    assert "r bias" in warning and "compatibility: correct" in warning
    off = run_session(session("off"))
    assert off.compatibility is None and "compatibility" not in results_dict(off)


def test_bad_mode_is_a_one_line_error() -> None:
    with pytest.raises(InputError, match="logs.compatibility.*estimate, correct, off"):
        session("fix")
