"""The multisine and the 3211 / 211 step sequences: their signals against values worked
out by hand, their session-file form, and their flights in the simulator."""

import math

import numpy as np
import pytest

from auvtui.errors import InputError
from auvtui.model.maneuvers import (
    Multisine,
    Step211,
    Step3211,
    maneuver_from_dict,
)
from auvtui.model.multisine import band_harmonics, design_multisine, relative_peak_factor
from auvtui.sim.simulate import simulate


def test_harmonics_dealt_out_in_turn_and_disjoint():
    # 60 s period: f0 = 1/60 Hz; 0.02 .. 0.25 Hz holds k = 2 .. 15 (1.2 .. 15 inclusive)
    sets = band_harmonics(2, 60.0, (0.02, 0.25))
    assert sets == [[2, 4, 6, 8, 10, 12, 14], [3, 5, 7, 9, 11, 13, 15]]
    sets = band_harmonics(3, 100.0, (0.0, 0.05))  # k = 1 .. 5
    assert sets == [[1, 4], [2, 5], [3]]


def test_band_too_narrow_is_refused():
    with pytest.raises(InputError, match="band_hz.*holds 1 harmonic"):
        band_harmonics(2, 10.0, (0.1, 0.15))


def test_single_sine_has_peak_factor_one():
    t = np.linspace(0, 1, 1000, endpoint=False)
    assert relative_peak_factor(np.sin(2 * math.pi * 3 * t)) == pytest.approx(1.0, abs=1e-4)
    # a square wave: peak 1, rms 1 -> 2 / (2 sqrt 2)
    assert relative_peak_factor(np.sign(np.sin(2 * math.pi * 3 * t + 0.1))) == pytest.approx(
        1 / math.sqrt(2), abs=1e-3
    )


def test_multisine_orthogonal_low_peak_factor_zero_start():
    d = design_multisine(3, 90.0, (0.01, 0.3))
    tau = np.linspace(0.0, d.period, 9000, endpoint=False)
    u = d.values(tau)
    # orthogonal over the period, zero mean
    gram = u.T @ u / len(tau)
    off = gram - np.diag(np.diag(gram))
    assert np.abs(off).max() < 1e-10
    assert np.abs(u.mean(axis=0)).max() < 1e-10
    # each starts (and, being periodic, ends) at zero, going up
    assert np.abs(u[0]).max() < 1e-9
    assert np.all(u[1] > 0)
    assert np.abs(u).max() <= 1.0
    # the optimised phases beat Schroeder's start, and stay near a single sine's 1
    for rpf, rpf0 in zip(d.rpf, d.rpf_schroeder):
        assert rpf < rpf0
        assert rpf < 1.25
    # the signal's spectrum is only its own harmonics, of equal amplitude
    spec = np.abs(np.fft.rfft(u[:, 0])) / len(tau) * 2
    ks = np.array(d.harmonics[0])
    assert np.allclose(spec[ks], 1 / d.peak[0], rtol=1e-6)
    others = np.delete(spec, ks)
    assert others.max() < 1e-9


def test_multisine_program_and_flight(nps, U6):
    m = Multisine(surfaces=("rudder", "stern_plane"), amplitude_deg=(8.0, 5.0), duration_s=62.0)
    prog = m.program(nps)
    assert prog.sched_n[0] == 600 and prog.sched_n[1] == 600  # 600 holds of 0.1 s to the end
    assert np.isclose(np.degrees(np.abs(prog.sched_v[0, : prog.sched_n[0]])).max(), 8.0, rtol=0.02)
    assert np.degrees(np.abs(prog.sched_v[1])).max() <= 5.0 + 1e-9
    r = simulate(nps, m, U6, 0.02)
    cmd = np.degrees(r.commands)
    assert np.abs(cmd[:, 0]).max() <= 8.0 + 1e-9
    assert np.abs(cmd[:, 2]).max() == 0.0  # bow planes untouched
    # the held command follows the signal within one hold step's change
    t = r.t[(r.t > 3) & (r.t < 60)]
    want = np.degrees(m.signals(t))
    got = cmd[(r.t > 3) & (r.t < 60)][:, :2]
    rate = np.array([8.0, 5.0]) * np.array([m.design().max_rate(0), m.design().max_rate(1)])
    assert np.all(np.abs(got - want) <= 0.05 * rate + 1e-9)


def test_multisine_amplitude_over_limit_refused(nps):
    with pytest.raises(InputError, match="amplitude_deg"):
        Multisine(surfaces=("stern_plane",), amplitude_deg=(40.0,)).program(nps)


def test_3211_schedule_by_hand(nps):
    m = Step3211(surface="stern_plane", amplitude_deg=6.0, step_s=1.5, first="negative", start_s=2.0)
    a = math.radians(6.0)
    assert m.steps() == [(2.0, -a), (6.5, a), (9.5, -a), (11.0, a), (12.5, 0.0)]
    assert Step211(amplitude_deg=6.0, step_s=2.0).steps() == [(2.0, a), (6.0, -a), (8.0, a), (10.0, 0.0)]
    prog = m.program(nps)
    assert prog.sched_n.tolist() == [0, 5, 0]


def test_3211_flight_holds_the_steps(nps, U6):
    m = Step3211(surface="rudder", amplitude_deg=10.0, step_s=2.0, duration_s=30.0)
    r = simulate(nps, m, U6, 0.02)
    cmd = np.degrees(r.commands[:, 0])
    at = {t: cmd[int(round(t / 0.02))] for t in (3.0, 9.0, 12.5, 15.0, 20.0)}
    assert at == {3.0: 10.0, 9.0: -10.0, 12.5: 10.0, 15.0: -10.0, 20.0: 0.0}


def test_3211_too_short_run_refused(nps):
    with pytest.raises(InputError, match="duration_s"):
        Step3211(step_s=5.0, duration_s=30.0).program(nps)


def test_session_form_round_trip():
    for m in (
        Multisine(surfaces=("rudder",), amplitude_deg=(7.0,), band_hz=(0.05, 0.3), duration_s=42.0),
        Step3211(surface="stern_plane", amplitude_deg=5.0),
        Step211(first="negative"),
    ):
        assert maneuver_from_dict(m.to_dict()) == m
    # YAML reads `type: 3211` as a number; a scalar amplitude means every surface
    assert maneuver_from_dict({"type": 3211}) == Step3211()
    assert maneuver_from_dict({"type": "multisine", "amplitude_deg": 6}).amplitude_deg == (6,)


@pytest.mark.parametrize(
    "data, field",
    [
        ({"type": "3211", "surface": "fin"}, "surface"),
        ({"type": "211", "first": "up"}, "first"),
        ({"type": "211", "step_s": 0.01}, "step_s"),
        ({"type": "multisine", "band_hz": [0.3, 0.1]}, "band_hz"),
        ({"type": "multisine", "band_hz": 0.3}, "band_hz"),
        ({"type": "multisine", "band_hz": [0.01, 5.0]}, "band_hz"),
        ({"type": "multisine", "amplitude_deg": [1, 2, 3]}, "amplitude_deg"),
        ({"type": "multisine", "surfaces": ["rudder", "rudder"]}, "surfaces"),
        ({"type": "multisine", "duration_s": 5.0, "band_hz": [0.01, 0.1]}, "band_hz"),
    ],
)
def test_bad_fields_named(data, field):
    with pytest.raises(InputError) as exc:
        maneuver_from_dict(data)
    assert exc.value.field is not None and exc.value.field.startswith(field)
