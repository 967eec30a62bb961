"""The replay simulator (a model flown on a record's own inputs) and Record."""

import dataclasses
import math

import numpy as np
import pytest

from auvtui.data.record import RECORD_STATES, Record
from auvtui.errors import SimulationError
from auvtui.evaluate.ittc import fit_percent
from auvtui.model.maneuvers import MultiStep, TurningCircle, Zigzag
from auvtui.sim.replay import replay, replay_many
from auvtui.sim.simulate import simulate


def _record(n, dt, u, L=5.3, phi0=0.0):
    states = np.zeros((n, len(RECORD_STATES)))
    states[0, RECORD_STATES.index("phi")] = phi0
    return Record(
        label="test",
        t=np.arange(n) * dt,
        dt=dt,
        u=np.full(n, u),
        states=states,
        deflections=np.zeros((n, 3)),
        L=L,
        vehicle="test",
    )


def test_record_from_sim_channels(nps, U6):
    sim = simulate(nps, Zigzag(amplitude_deg=20, duration_s=20), U6, 0.02)
    rec = Record.from_sim(sim)
    assert rec.n == len(sim.t) and rec.dt == 0.02
    for name in ("v", "r", "psi", "x", "dr", "ds", "db", "r_dot", "t", "cmd_rudder"):
        np.testing.assert_array_equal(rec[name], sim[name])
    np.testing.assert_array_equal(rec["u"], np.full(rec.n, U6))
    assert rec.speed == pytest.approx(U6) and not rec.is_measured
    with pytest.raises(KeyError):
        rec["nope"]


def test_record_refuses_wrong_shapes():
    with pytest.raises(ValueError, match="states has shape"):
        Record(
            label="x",
            t=np.arange(5.0),
            dt=1.0,
            u=np.ones(5),
            states=np.zeros((5, 10)),
            deflections=np.zeros((5, 3)),
            L=1.0,
            vehicle="v",
        )


def test_roll_oscillation_matches_pendulum_frequency(nps):
    # With every hydrodynamic coefficient and every off-diagonal added mass at
    # zero, roll decouples: (Ix - K_pdot) p_dot = -m g h cos(theta) sin(phi).
    # A small roll angle then swings as phi0 cos(omega t), omega^2 = m g h / Ix_total
    # (prime: everything is scaled alike, so omega in SI from the vehicle's SI values).
    veh = dataclasses.replace(
        nps,
        coefficients={k: 0.0 for k in nps.coefficients},
        added_mass={k: (v if k == "K_pdot" else 0.0) for k, v in nps.added_mass.items()},
    )
    U = 2.0
    s5 = 0.5 * veh.rho * veh.L**5
    Ix_si = (veh.Ix - veh.added_mass["K_pdot"]) * s5
    omega = math.sqrt(veh.mass_kg * veh.g * veh.h / Ix_si)
    dt = 0.01
    n = int(round(3 * 2 * math.pi / omega / dt))
    phi0 = 1e-3
    out = replay(veh, _record(n, dt, U, L=veh.L, phi0=phi0))
    expected = phi0 * np.cos(omega * out.t)
    np.testing.assert_allclose(out["phi"], expected, atol=1e-8)


def test_replay_of_a_simulated_run_follows_it(nps, U6):
    # the simulator integrates the servos; the replay takes the deflections as
    # inputs, interpolated linearly: the two agree closely on a 0.02 s grid
    for m in (
        Zigzag(amplitude_deg=20, duration_s=60),
        TurningCircle(rudder_deg=25, duration_s=60),
        MultiStep(surfaces=("rudder", "stern_plane"), amplitude_deg=10, duration_s=60, seed=3),
    ):
        sim = simulate(nps, m, U6, 0.02)
        rec = Record.from_sim(sim)
        out = replay(nps, rec)
        for name in ("psi", "r", "v", "p", "theta", "w"):
            assert fit_percent(rec[name], out[name]) > 99.99, (m.label(), name)
        np.testing.assert_array_equal(out["dr"], rec["dr"])
        assert out.meta["status"].ok


def test_replay_uses_the_time_varying_surge(nps, U6):
    sim = simulate(nps, TurningCircle(rudder_deg=20, duration_s=40), U6, 0.02)
    rec = Record.from_sim(sim)
    slow = dataclasses.replace(rec, u=np.linspace(U6, 0.5 * U6, rec.n))
    a, b = replay(nps, rec), replay(nps, slow)
    # a slower vehicle turns less far: heading change and track length shrink
    assert abs(b["psi"][-1]) < 0.9 * abs(a["psi"][-1])
    assert np.hypot(b["x"][-1], b["y"][-1]) < np.hypot(a["x"][-1], a["y"][-1])


def test_replay_many_equals_single_replays(nps, U6):
    sim = simulate(nps, Zigzag(amplitude_deg=20, duration_s=30), U6, 0.02)
    rec = Record.from_sim(sim)
    perturbed = dataclasses.replace(
        nps, coefficients={**nps.coefficients, "N_r": nps.coefficients["N_r"] * 1.3}
    )
    X, status = replay_many([nps, perturbed], rec)
    assert X.shape == (2, rec.n, 11) and all(s.ok for s in status)
    np.testing.assert_allclose(X[0], replay(nps, rec).states, rtol=0, atol=1e-12)
    np.testing.assert_allclose(X[1], replay(perturbed, rec).states, rtol=0, atol=1e-12)
    assert np.abs(X[0] - X[1]).max() > 1e-3


def test_replay_divergence_is_named_or_nan(nps, U6):
    sim = simulate(nps, TurningCircle(rudder_deg=25, duration_s=30), U6, 0.02)
    rec = Record.from_sim(sim)
    # a yaw damping of the wrong sign makes the turn run away
    bad = dataclasses.replace(nps, coefficients={**nps.coefficients, "N_r": -20 * nps.coefficients["N_r"]})
    with pytest.raises(SimulationError, match=r"replay diverged at t = .* s: \w+"):
        replay(bad, rec)
    out = replay(bad, rec, errors="return")
    st = out.meta["status"]
    assert not st.ok and 0 < st.sample < rec.n
    assert np.isnan(out.states[st.sample :]).all() and np.isfinite(out.states[: st.sample]).all()


def test_replay_refuses_nonpositive_surge(nps):
    rec = _record(50, 0.02, 0.0)
    with pytest.raises(SimulationError, match="positive"):
        replay(nps, rec)


@pytest.mark.parametrize("terms", ["seed", "all"])
def test_a_replay_step_is_rk4_on_the_dense_numpy_right_hand_side(nps, U6, terms):
    # every term non-zero: the seed model's (no extra term: the kernel's default 5-DOF path,
    # its four stages in one loop body) or every term, zero-reference, constant and extra ones
    # too (the general kernel, each term summed in its own equation only); three RK4 steps done
    # by hand with dynamics.rates_many (numpy, the dense sum over the whole coefficient matrix),
    # the inputs at the half steps the means of their samples
    from auvtui.model.dynamics import ALL_TERMS, BASE_TERMS, rates_many
    from auvtui.model.vehicle import kernel_params

    chosen = BASE_TERMS if terms == "seed" else ALL_TERMS
    vehicle = nps.with_coefficients(
        {t.name: (nps.coefficients.get(t.name) or 0.0) + 1e-3 * (1 + k % 5) for k, t in enumerate(chosen)}
    )
    n, dt = 4, 0.05
    x0 = np.array([0.2, -0.1, 0.05, 0.04, -0.08, 1.0, 2.0, 3.0, 0.1, -0.05, 0.3])
    u = U6 * np.array([1.0, 0.98, 0.97, 0.99])
    D = np.radians([[10.0, -5.0, 3.0], [12.0, -4.0, 2.0], [14.0, -6.0, 1.0], [11.0, -3.0, 0.0]])
    rec = Record(
        label="steps",
        t=np.arange(n) * dt,
        dt=dt,
        u=u,
        states=np.tile(x0, (n, 1)),
        deflections=D,
        L=nps.L,
        vehicle="t",
    )
    params = kernel_params(vehicle, float(np.mean(u)))
    assert (params.phys[9] == 0.0) == (terms == "seed")  # the fast path, or the general one

    def f(x, uk, dk):
        phys = params.phys.copy()
        phys[0] = uk
        return rates_many(np.concatenate([x, dk])[None], dk[None], dataclasses.replace(params, phys=phys))[
            0, :11
        ]

    x = x0.copy()
    expect = [x.copy()]
    for k in range(n - 1):
        um, dm = 0.5 * (u[k] + u[k + 1]), 0.5 * (D[k] + D[k + 1])
        k1 = f(x, u[k], D[k])
        k2 = f(x + 0.5 * dt * k1, um, dm)
        k3 = f(x + 0.5 * dt * k2, um, dm)
        k4 = f(x + dt * k3, u[k + 1], D[k + 1])
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        expect.append(x.copy())
    np.testing.assert_allclose(replay(vehicle, rec, x0).states, np.array(expect), rtol=1e-12, atol=1e-14)


def test_a_flight_without_x_and_y_keeps_every_other_state_to_the_bit(nps, U6):
    # the refinement's flights leave x and y out (they feed nothing else): z, the angles and
    # the rates are the very same numbers as a full replay's, x and y stay at their start
    from auvtui.model.maneuvers import VerticalZigzag
    from auvtui.sim.inputs import input_arrays
    from auvtui.sim.replay import replay_kernel, replay_params

    rec = Record.from_sim(simulate(nps, VerticalZigzag(amplitude_deg=15, duration_s=40), U6, 0.05))
    rec = dataclasses.replace(rec, deflections=rec.deflections + np.radians([8.0, 0.0, 0.0]))  # turning too
    IN, INM = input_arrays(rec, "linear", nps)
    C, minv, minv6, phys = replay_params(nps, float(np.mean(rec.u)))
    assert phys[9] == 0.0
    x0 = np.append(rec.states[0], rec.u[0])
    x0[5:7] = [3.0, -4.0]
    full, part = np.empty((rec.n, 11)), np.empty((rec.n, 11))
    for X, xy in ((full, True), (part, False)):
        status = replay_kernel(x0, rec.dt, IN, INM, C, minv, minv6, phys, float(np.mean(rec.u)), X, xy)
        assert status[0] == 0
    others = [i for i in range(11) if i not in (5, 6)]
    np.testing.assert_array_equal(part[:, others], full[:, others])
    assert np.ptp(full[:, 7]) > 0.5 and np.ptp(full[:, 10]) > 0.5  # depth and heading moved
    np.testing.assert_array_equal(part[:, 5:7], np.tile([3.0, -4.0], (rec.n, 1)))
    assert np.hypot(*(full[-1, 5:7] - full[0, 5:7])) > 50.0  # the full replay did travel
