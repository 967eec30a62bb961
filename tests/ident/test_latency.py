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


@pytest.mark.parametrize("parameter", ["dr", "fins"])
def test_rudder_latency_estimated_within_5_ms(parameter: str) -> None:
    """The rudder alone moves: its latency, or the one latency all fins share, within 5 ms."""
    res = run_session(session(0.02, [parameter], small=True))
    ref = res.identification.refinement
    assert ref is not None and ref.latency is not None
    assert abs(ref.latency.values[parameter] + 0.02) < 5e-3
    assert 0 < ref.latency.stderr[parameter] < 5e-3
    lo, hi = ref.latency.ci95(parameter)
    assert lo <= -0.02 <= hi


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
    with pytest.raises(InputError, match=r"latency\[1\]: dr is listed twice"):
        session(0.0, ["fins", "dr"])
    with pytest.raises(InputError, match=r"unknown channel 'dr\+x'"):
        session(0.0, ["dr+x"])
    assert session(0.0, ["dr+ds", "db"]).identification.latency == ("dr+ds", "db")
    assert "latency" not in session(0.0, None).identification.to_dict()
    assert session(0.0, ["dr"]).identification.to_dict()["latency"] == ["dr"]


class _Delayed:
    """A maneuver whose bow-plane commands come ``delay`` s later: the servo is time
    invariant, so its deflection path is the original one ``delay`` s later."""

    def __init__(self, maneuver: Any, delay: float) -> None:
        self.maneuver, self.delay = maneuver, delay

    def __getattr__(self, name: str) -> Any:
        return getattr(self.maneuver, name)

    def program(self, vehicle: Any) -> Any:
        import dataclasses

        p = self.maneuver.program(vehicle)
        st = p.sched_t.copy()
        st[2, : p.sched_n[2]] += self.delay
        return dataclasses.replace(p, sched_t=st)


def test_the_latency_column_is_the_simulators_sensitivity_to_a_delay(nps: Any, U6: float) -> None:
    """The fit's latency column (the bow planes' samples read later on the servo path between
    them, 10 Hz) against the simulator flown with the bow-plane commands delayed by +-2 ms (a
    central difference of the true outputs, nothing of the replay or the reconstruction):
    the information of the latency, one window from the true start, agrees within 1 % and the
    column's direction within cos 0.9999. (With the samples shifted by linear interpolation
    the column is 7 % short.)"""

    import numpy as np

    from auvtui.data.record import Record
    from auvtui.ident.refine import RefineOptions
    from auvtui.ident.refine.latency import latency_jacobian
    from auvtui.ident.refine.problem import Problem
    from auvtui.ident.refine.windows import make_windows, measured_channel
    from auvtui.model.maneuvers import MultiStep
    from auvtui.sim.measurement import PRESETS, MeasurementModel, measure
    from auvtui.sim.simulate import simulate

    m = MultiStep(
        surfaces=("bow_plane",),
        amplitude_deg=15.0,
        levels=3,
        hold_min_s=1.5,
        hold_max_s=4.0,
        seed=3,
        duration_s=20.0,
    )

    def rec(man: Any) -> Record:
        return Record.from_sim(measure(simulate(nps, man, U6, 0.02), MeasurementModel(rate_hz=10.0)))

    channels = ("psi", "r", "v", "p", "phi", "theta", "q", "w", "z")
    sig = {c: PRESETS["medium"][c] for c in channels}
    options = RefineOptions(channels=channels, reconstruction="servo", window_s=100.0)
    r0 = rec(m)
    d = 2e-3
    late, early = rec(_Delayed(m, d)), rec(_Delayed(m, -d))
    # the deflections logged tau late, read at t + tau: as if the commands came tau earlier
    S = np.column_stack(
        [(measured_channel(early, c) - measured_channel(late, c)) / (2 * d) / sig[c] for c in channels]
    )
    P = Problem(
        nps, ("M_db",), make_windows([r0], sig, options, None, nps), options, None, None, (0.0, 1.0), "t", 1
    )
    theta = np.array([nps.coefficients["M_db"]])
    P.scale = np.abs(theta)
    col = latency_jacobian(P, [r0], nps, ("M_db",), theta, ("db",), np.zeros(1), sig, None, options)[:, -1]
    # the rows are the channels of each sample in turn; residuals are measured - flown
    assert np.linalg.norm(col) == pytest.approx(np.linalg.norm(S), rel=0.01)
    assert float(-col @ S.ravel()) / (np.linalg.norm(col) * np.linalg.norm(S)) > 0.9999
