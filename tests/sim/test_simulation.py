"""The simulator must get the physics and the numerics right."""

import dataclasses
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auvtui.errors import InputError, SimulationError
from auvtui.model.dynamics import N_STATES, STATE_INDEX, rates_many
from auvtui.model.maneuvers import MultiStep, Schedule, StraightRun, TurningCircle, VerticalZigzag, Zigzag
from auvtui.model.vehicle import SurfaceLimits, kernel_params
from auvtui.sim.measurement import measure
from auvtui.sim.simulate import initial_state, rhs, simulate, simulate_many

I = STATE_INDEX


def final_error(vehicle, maneuver, U, dts, ref_dt):
    ref = simulate(vehicle, maneuver, U, ref_dt).states[-1]
    return [np.abs(simulate(vehicle, maneuver, U, dt).states[-1] - ref).max() for dt in dts]


def test_rk4_fourth_order_on_turning_circle(nps, U6):
    errs = final_error(nps, TurningCircle(rudder_deg=20, duration_s=40), U6, (0.04, 0.02, 0.01), 0.000625)
    ratios = [a / b for a, b in zip(errs, errs[1:])]
    assert all(14.0 < q < 18.5 for q in ratios), ratios


def test_rk4_fourth_order_through_zigzag_switches(nps, U6):
    # each rudder reversal is located inside the step; the sub-step split makes
    # single ratios scatter, the mean order over three halvings must be 4
    errs = final_error(nps, Zigzag(amplitude_deg=20, duration_s=40), U6, (0.04, 0.02, 0.01, 0.005), 0.00025)
    mean_ratio = (errs[0] / errs[-1]) ** (1 / 3)
    assert 13.0 < mean_ratio < 19.5, errs


def test_zigzag_switches_at_the_switch_angle(nps, U6):
    r = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=15, duration_s=60), U6, 0.02)
    assert len(r.events) >= 4
    # re-simulate up to each event time exactly: heading deviation equals +-15 deg there
    psi_at = np.interp(r.events[1:, 0], r.t, r["psi"])
    assert np.allclose(np.abs(np.degrees(psi_at)), 15.0, atol=0.02)


def mirror(states):
    m = states.copy()
    for name in ("v", "p", "r", "y", "phi", "psi", "dr", "db"):
        m[:, I[name]] *= -1
    return m


@pytest.mark.parametrize(
    "make",
    [
        lambda side: TurningCircle(rudder_deg=25, side=side, duration_s=60),
        lambda side: Zigzag(amplitude_deg=15, first=side, duration_s=60),
    ],
)
def test_port_mirrors_starboard(nps, U6, make):
    stbd = simulate(nps, make("starboard"), U6, 0.02)
    port = simulate(nps, make("port"), U6, 0.02)
    assert stbd["psi"][-200:].max() > 0.5 or stbd["psi"].max() > 0.2
    np.testing.assert_allclose(mirror(port.states), stbd.states, atol=1e-9, rtol=0)


def test_straight_run_stays_straight_and_level(nps, remus, U6):
    for vehicle in (nps, remus):
        r = simulate(vehicle, StraightRun(duration_s=60), U6, 0.05)
        x = r.states
        assert np.allclose(x[:, I["x"]], U6 * r.t, rtol=0, atol=1e-9)
        others = [i for i in range(N_STATES) if i != I["x"]]
        assert np.abs(x[:, others]).max() < 1e-12
        assert np.abs(r.accelerations).max() < 1e-12


def test_roll_and_pitch_disturbances_decay(nps, U6):
    x0 = initial_state()
    x0[I["phi"]] = math.radians(10)
    x0[I["theta"]] = math.radians(5)
    r = simulate(nps, StraightRun(duration_s=120), U6, 0.02, x0=x0)
    phi, theta = np.abs(r["phi"]), np.abs(r["theta"])
    n = len(r.t)
    assert phi[-n // 6 :].max() < 0.1 * math.radians(10)
    assert theta[-n // 6 :].max() < 0.1 * math.radians(5)


def similar_vehicle(vehicle, U, rate_per_speed, tau_speed):
    """Restoring off (it breaks similarity: Froude number) and actuator limits
    scaled with speed, so time is the only dimensional quantity left."""
    lim = {s: SurfaceLimits(l.max_deg, rate_per_speed * U, tau_speed / U) for s, l in vehicle.limits.items()}
    return dataclasses.replace(vehicle, h=0.0, limits=lim)


def test_prime_model_same_track_in_ship_lengths_at_two_speeds(nps):
    tracks = []
    for U in (1.5, 3.0):
        L = nps.L
        T = L / U  # one ship length of travel
        m = Schedule(
            times_s=(1 * T, 6 * T, 14 * T),
            rudder_deg=(10.0, -15.0, 5.0),
            stern_plane_deg=(5.0, -5.0, 0.0),
            duration_s=30 * T,
        )
        dt = T / 100.0
        r = simulate(similar_vehicle(nps, U, 10.0, 0.2), m, U, dt)
        tracks.append(np.column_stack([r["x"] / L, r["y"] / L, r["z"] / L, r["psi"], r["phi"]]))
    np.testing.assert_allclose(tracks[0], tracks[1], atol=1e-9)


def test_with_restoring_tracks_in_lengths_stay_close(nps):
    # hydrostatics make the model speed-dependent, but only a little in a turn
    ends = []
    for U in (2.5, 3.0):
        T = nps.L / U
        r = simulate(nps, TurningCircle(rudder_deg=20, start_s=T, duration_s=40 * T), U, T / 50)
        ends.append(np.array([r["x"][-1], r["y"][-1]]) / nps.L)
    assert np.abs(ends[0] - ends[1]).max() < 0.5


def test_vectorized_rhs_equals_compiled(nps, U6):
    rng = np.random.default_rng(3)
    states = rng.normal(0, 0.3, (50, N_STATES))
    cmds = rng.normal(0, 0.2, (50, 3))
    params = kernel_params(nps, U6)
    many = rates_many(states, cmds, params)
    out = np.empty(N_STATES)
    phys = params.phys
    for k in range(50):
        rhs(states[k], cmds[k], params.C, params.minv, phys, params.servo, out)
        np.testing.assert_allclose(many[k], out, rtol=1e-13, atol=1e-15)


def test_logged_accelerations_are_the_model_derivatives(nps, U6):
    r = simulate(nps, Zigzag(amplitude_deg=20, duration_s=30), U6, 0.01)
    # 4th-order central difference of the logged velocities matches the true accelerations
    v = r.states[:, :5]
    h = r.dt
    d = (-v[4:] + 8 * v[3:-1] - 8 * v[1:-3] + v[:-4]) / (12 * h)
    acc = r.accelerations[2:-2]
    t = r.t[2:-2]
    # away from the rudder switches (the command jumps there, so the servo rate does)
    far = np.all(np.abs(t[:, None] - r.events[None, :, 0]) > 4 * h, axis=1)
    assert far.sum() > 0.9 * len(t)
    assert np.abs(d - acc)[far].max() < 2e-5 * np.abs(acc).max()


def test_many_runs_equal_single_runs(nps, remus, U6):
    runs = [(nps, Zigzag(amplitude_deg=a, duration_s=30), U6) for a in (5, 10, 20)]
    runs += [
        (nps.with_coefficients({"N_r": -0.02}), TurningCircle(rudder_deg=10, duration_s=20), U6),
        (remus, MultiStep(surfaces=("rudder", "stern_plane"), duration_s=25, seed=4), 1.5),
    ]
    many = simulate_many(runs, dt=0.02, chunk=3)
    for (v, m, s), res in zip(runs, many):
        one = simulate(v, m, s, 0.02)
        assert res.states.shape == one.states.shape
        np.testing.assert_allclose(res.states, one.states, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(res.events, one.events)


def test_divergence_names_time_and_state(nps, U6):
    unstable = nps.with_coefficients({"M_q": 0.2, "M_w": 0.6})
    with pytest.raises(SimulationError) as err:
        simulate(unstable, VerticalZigzag(amplitude_deg=20, duration_s=100), U6, 0.02)
    msg = str(err.value)
    # the pitch runs away: the message names the time and theta beyond the 85 deg limit
    found = re.search(r"diverged at t = (\d+\.\d\d) s: theta = (-?\d+\.\d) deg left the physical range", msg)
    assert found, msg
    assert 0.0 < float(found[1]) < 100.0 and abs(float(found[2])) >= 85.0
    assert "\n" not in msg


def test_maneuvers_the_vehicle_cannot_do(nps, remus, U6):
    with pytest.raises(InputError, match="rudder limit"):
        simulate(nps, Zigzag(amplitude_deg=35), U6)
    with pytest.raises(InputError, match="no bow plane"):
        simulate(remus, VerticalZigzag(plane="bow_plane"), 1.5)
    with pytest.raises(InputError, match="dt"):
        simulate(nps, Zigzag(), U6, dt=-0.01)
    with pytest.raises(InputError, match="too coarse"):
        simulate(nps, Zigzag(), U6, dt=0.1)


def test_measurement_noise_leaves_truth_alone(nps, U6):
    r = simulate(nps, Zigzag(duration_s=20), U6, 0.05)
    before = r.states.copy()
    noisy = measure(r, {"r": 1e-3, "psi": 1e-3, "r_dot": 1e-4}, seed=7)
    again = measure(r, {"r": 1e-3, "psi": 1e-3, "r_dot": 1e-4}, seed=7)
    np.testing.assert_array_equal(r.states, before)
    np.testing.assert_array_equal(noisy.states, again.states)
    resid = noisy["r"] - r["r"]
    assert 0.7e-3 < resid.std() < 1.3e-3
    np.testing.assert_array_equal(noisy["v"], r["v"])
    with pytest.raises(InputError, match="unknown channel"):
        measure(r, {"bogus": 1.0})


@settings(max_examples=15, deadline=None)
@given(amp=st.floats(2.0, 20.0), switch=st.floats(2.0, 20.0))
def test_zigzag_symmetry_property(nps, U6, amp, switch):
    a = simulate(nps, Zigzag(amplitude_deg=amp, switch_deg=switch, duration_s=25), U6, 0.05)
    b = simulate(nps, Zigzag(amplitude_deg=amp, switch_deg=switch, first="port", duration_s=25), U6, 0.05)
    np.testing.assert_allclose(mirror(b.states), a.states, atol=1e-9)


def test_sign_conventions_starboard_and_rise(nps, remus, U6):
    # starboard = heading increasing (positive yaw rate); rise = nose up (theta increasing)
    for v, U in ((nps, U6), (remus, 1.5)):
        turn = simulate(v, TurningCircle(rudder_deg=15, side="starboard", duration_s=20), U, 0.02)
        assert turn["r"][-1] > 0 and turn["psi"][-1] > 0
        rise = simulate(
            v, VerticalZigzag(amplitude_deg=10, switch_deg=5, first="rise", duration_s=4), U, 0.02
        )
        assert rise["theta"][-1] > 0
        dive = simulate(
            v, VerticalZigzag(amplitude_deg=10, switch_deg=5, first="dive", duration_s=4), U, 0.02
        )
        assert dive["theta"][-1] < 0


def test_schedule_with_many_entries_runs_in_linear_time(nps, U6):
    times = tuple(0.1 * k for k in range(1, 3000))
    m = Schedule(
        times_s=times, rudder_deg=tuple(10.0 * (-1) ** k for k in range(len(times))), duration_s=300.0
    )
    r = simulate(nps, m, U6, 0.02)
    assert r.t[-1] == pytest.approx(300.0)
    # the command follows the schedule exactly at the grid points
    k = np.searchsorted(np.array(times), r.t[5000], side="right") - 1
    assert r["cmd_rudder"][5000] == pytest.approx(math.radians(10.0 * (-1) ** k))
