"""Latency as an output-error parameter: motion sensors logged late against the fins give
the fins' latency (negative) within 5 ms and within its interval."""

from __future__ import annotations

from typing import Any

import pytest

from auvtui.errors import InputError
from auvtui.pipeline import run_session
from auvtui.report import results_dict, text_report
from auvtui.sessions.session import Session, session_from_dict

MOTION = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi")


def session(late_s: float, latency: list[str] | None, small: bool = False) -> Session:
    doc: dict[str, Any] = {
        "version": 1,
        "name": "late",
        "vehicle": "npsauv2",
        "speed_kn": 6.0,
        "dt": 0.02,
        "seed": 1,
        "measurement": {"preset": "low", "rate_hz": 10.0, "latency_s": dict.fromkeys(MOTION, late_s)},
        "training": [
            {"type": "zigzag", "amplitude_deg": 20.0, "first": "starboard", "duration_s": 60.0},
            {
                "type": "multistep",
                "surfaces": ["rudder", "stern_plane"],
                "amplitude_deg": 15.0,
                "levels": 2,
                "hold_min_s": 0.5,
                "hold_max_s": 1.5,
                "seed": 11,
                "duration_s": 60.0,
            },
        ],
        "validation": [{"type": "zigzag", "amplitude_deg": 10.0, "duration_s": 30.0}],
        "identification": {"refine": "output-error", "dofs": ["Y", "N", "Z", "M"]},
        "logs": {"compatibility": "off"},
    }
    if small:  # the yaw plane alone: one rudder multi-step input
        doc["training"] = doc["training"][1:]
        doc["training"][0]["surfaces"] = ["rudder"]
        doc["identification"]["dofs"] = ["Y", "N"]
    if latency is not None:
        doc["identification"]["latency"] = latency
    return session_from_dict(doc)


def test_rudder_latency_estimated_within_5_ms() -> None:
    res = run_session(session(0.02, ["dr"], small=True))
    ref = res.identification.refinement
    assert ref is not None and ref.latency is not None
    assert abs(ref.latency.values["dr"] + 0.02) < 5e-3
    assert 0 < ref.latency.stderr["dr"] < 5e-3


@pytest.mark.slow
@pytest.mark.parametrize("late_s", [0.02, 0.1])
def test_fin_latency_estimated_within_5_ms(late_s: float) -> None:
    res = run_session(session(late_s, ["dr", "ds"]))
    ref = res.identification.refinement
    assert ref is not None and ref.latency is not None
    for c in ("dr", "ds"):
        tau = ref.latency.values[c]
        assert abs(tau + late_s) < 5e-3, (c, tau)
    assert "latency (output-error parameters" in text_report(res, plots=False)
    out = results_dict(res)["refinement"]["latency"]
    assert out["dr"]["value_s"] == pytest.approx(ref.latency.values["dr"])


def test_latency_channels_are_checked() -> None:
    with pytest.raises(InputError, match=r"identification.latency\[0\].*dr, ds, db"):
        session(0.0, ["x"])
    with pytest.raises(InputError, match="listed twice"):
        session(0.0, ["dr", "dr"])
    assert "latency" not in session(0.0, None).identification.to_dict()
    assert session(0.0, ["dr"]).identification.to_dict()["latency"] == ["dr"]
