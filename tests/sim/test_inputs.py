"""Inputs between samples: the servo path reconstructed from the logged deflections, against
paths known in closed form and against the simulator's own servo."""

import math

import numpy as np
import pytest

from auvtui.data.record import Record
from auvtui.errors import InputError
from auvtui.model.maneuvers import MultiStep, Zigzag
from auvtui.sim.inputs import input_arrays, servo_midpoints, servo_shifted
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate

# a servo that never reaches its rate limit is a first-order lag: with rate R >> |e| / tau,
# R tanh(e / (R tau)) = e / tau to (e / (R tau))^2 / 3 relative
LIM, RATE, TAU = math.radians(30.0), 1e6, 0.1


def _lag_path(t, c0, c1, ts, tau=TAU):
    """Deflection of a first-order lag at rest on c0 whose command steps to c1 at ts."""
    return np.where(t < ts, c0, c1 + (c0 - c1) * np.exp(-(t - ts) / tau))


def _lag_mean(a, b, c0, c1, ts, tau=TAU):
    """Mean of :func:`_lag_path` over [a, b], in closed form."""
    if b <= ts:
        return c0
    lo = max(a, ts)
    tail = c1 * (b - lo) + (c0 - c1) * tau * (math.exp(-(lo - ts) / tau) - math.exp(-(b - ts) / tau))
    return (c0 * max(ts - a, 0.0) + tail) / (b - a)


def test_first_order_lag_step_between_samples_is_reconstructed():
    """A command step at 0.237 s between 0.1 s samples: every interval's impulse-preserving
    midpoint (6 mean - d0 - d1) / 4, the mean taken in closed form."""
    dt, ts = 0.1, 0.237
    t = np.arange(0.0, 1.5 + 1e-9, dt)
    d = _lag_path(t, 0.0, 0.2, ts)
    mid = servo_midpoints(d, dt, LIM, RATE, TAU)
    want = np.array(
        [(6 * _lag_mean(t[k], t[k + 1], 0.0, 0.2, ts) - d[k] - d[k + 1]) / 4 for k in range(len(t) - 1)]
    )
    np.testing.assert_allclose(mid, want, atol=2e-8)  # RK4 of the servo, 16 steps per tau
    linear = 0.5 * (d[:-1] + d[1:])
    k = 2  # the interval with the step: linear interpolation misses its impulse
    assert abs(linear[k] - want[k]) > 1e-2 and abs(mid[k] - want[k]) < 5e-8
    # where the lag settles smoothly the effective midpoint is the path's midpoint value
    tm = t[:-1] + 0.5 * dt
    smooth = tm > ts + dt  # (Simpson's error with an interval as long as the lag's tau: 3e-5)
    np.testing.assert_allclose(mid[smooth], _lag_path(tm[smooth], 0.0, 0.2, ts), atol=5e-5)


def test_rate_limited_ramp_and_its_corners():
    """A rate-limited servo (20 deg/s) reverses from +10 to -10 deg: the ramp is linear, its
    corners are not; each interval's mean (from a fine integration of the same servo) is kept."""
    from auvtui.model.dynamics import servo_rate

    lim, rate, tau = math.radians(20.0), math.radians(20.0), 0.1
    fine = 1e-4
    tf = np.arange(0.0, 3.0 + 1e-9, fine)
    d = np.empty_like(tf)
    d[0] = math.radians(10.0)
    for i in range(1, len(tf)):  # RK4 of the servo, command -10 deg from t = 0.4133 s
        c = math.radians(10.0) if tf[i - 1] < 0.4133 else math.radians(-10.0)
        x = d[i - 1]
        k1 = servo_rate(x, c, lim, rate, tau)
        k2 = servo_rate(x + 0.5 * fine * k1, c, lim, rate, tau)
        k3 = servo_rate(x + 0.5 * fine * k2, c, lim, rate, tau)
        k4 = servo_rate(x + fine * k3, c, lim, rate, tau)
        d[i] = x + fine / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    step = 1000  # samples at 0.1 s
    ds = d[::step]
    mid = servo_midpoints(ds, 0.1, lim, rate, tau)
    means = [np.trapezoid(d[k * step : (k + 1) * step + 1], dx=fine) / 0.1 for k in range(len(ds) - 1)]
    want = (6 * np.array(means) - ds[:-1] - ds[1:]) / 4
    assert np.abs(mid - want).max() < 2e-6  # rad: the command and its change are found
    assert np.abs(0.5 * (ds[:-1] + ds[1:]) - want).max() > 1e-3  # linear interpolation is not


def _ramp_path(fine, t_end=3.0, t_switch=0.4133):
    """A rate-limited servo (20 deg/s, tau 0.1 s) reversing from +10 to -10 deg at
    ``t_switch``, integrated finely (RK4, step ``fine``): (limit, rate, tau, t, path)."""
    from auvtui.model.dynamics import servo_rate

    lim, rate, tau = math.radians(20.0), math.radians(20.0), 0.1
    tf = np.arange(0.0, t_end + 1e-9, fine)
    d = np.empty_like(tf)
    d[0] = math.radians(10.0)
    for i in range(1, len(tf)):
        c = math.radians(10.0) if tf[i - 1] < t_switch else math.radians(-10.0)
        x = d[i - 1]
        k1 = servo_rate(x, c, lim, rate, tau)
        k2 = servo_rate(x + 0.5 * fine * k1, c, lim, rate, tau)
        k3 = servo_rate(x + 0.5 * fine * k2, c, lim, rate, tau)
        k4 = servo_rate(x + fine * k3, c, lim, rate, tau)
        d[i] = x + fine / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return lim, rate, tau, tf, d


@pytest.mark.parametrize("late_steps", [370, 1000, 1630, -250])
def test_a_late_deflection_is_read_on_the_servo_path(late_steps):
    """Deflections logged 37, 100, 163 ms late (and 25 ms early) at 10 Hz: read back at
    t_k + latency on the reconstructed servo path, the samples and every interval's
    impulse-preserving midpoint match the true path at t_k within 2e-6 rad; a linear
    interpolation of the logged samples (what a shift of the samples gives) cuts the
    reversal's corners by more than 1e-3 rad."""
    fine, step = 1e-4, 1000
    lim, rate, tau, tf, d = _ramp_path(fine, t_end=3.5, t_switch=0.9133)
    late = late_steps * fine
    k = np.arange(0, 3.0 / 0.1 + 1e-9).astype(int) * step
    logged = d[np.clip(k - late_steps, 0, None)]  # logged(t_k) = d(t_k - late)
    values, mids = servo_shifted(logged, 0.1, lim, rate, tau, late)
    truth = d[k]
    means = [np.trapezoid(d[a : a + step + 1], dx=fine) / 0.1 for a in k[:-1]]
    want = (6 * np.array(means) - truth[:-1] - truth[1:]) / 4
    inner = slice(3, len(k) - 3)  # away from the held ends
    assert np.abs(values - truth)[inner].max() < 2e-6
    assert np.abs(mids - want)[inner].max() < 2e-6
    linear = np.interp(0.1 * np.arange(len(k)) + late, 0.1 * np.arange(len(k)), logged)
    lin_mid = 0.5 * (linear[:-1] + linear[1:])
    assert max(np.abs(linear - truth)[inner].max(), np.abs(lin_mid - want)[inner].max()) > 1e-3
    # no shift: the samples as logged and the plain midpoints
    v0, m0 = servo_shifted(logged, 0.1, lim, rate, tau, 0.0)
    np.testing.assert_array_equal(v0, logged)
    np.testing.assert_allclose(m0, servo_midpoints(logged, 0.1, lim, rate, tau), atol=1e-12)


def test_a_shifted_records_replay_inputs_lie_on_the_servo_path(nps, U6):
    """shift_channels moves the rudder of a 10 Hz log by 30 ms: the record's samples are the
    linear interpolation, but the replay's inputs (servo reconstruction) are the simulator's
    servo at t_k + 30 ms, its impulses within 2e-5 rad of the exact ones."""
    from auvtui.data.compat import shift_channels

    m = MultiStep(surfaces=("rudder",), amplitude_deg=20.0, hold_min_s=0.5, hold_max_s=1.5, duration_s=20)
    run = simulate(nps, m, U6, 0.01)
    fine = Record.from_sim(measure(run, MeasurementModel()))
    rec = Record.from_sim(measure(run, MeasurementModel(rate_hz=10.0, latency_s={"dr": 0.03})))
    moved = shift_channels(rec, {"dr": 0.03})
    IN, INM = input_arrays(moved, "servo", nps)
    truth = fine.deflections[::10, 0][: rec.n]  # dr at t_k, from the 100 Hz run
    inner = slice(1, rec.n - 1)
    assert np.abs(IN[:, 1] - truth)[inner].max() < 2e-5
    assert np.abs(moved.deflections[:, 0] - truth)[inner].max() > 1e-3  # the linear shift
    lim = nps.limits["rudder"]
    means = _exact_means(
        m.program(nps),
        0,
        math.radians(lim.max_deg),
        math.radians(lim.rate_deg_s),
        lim.time_constant_s,
        20.0,
        0.1,
    )
    want = (6 * means - truth[:-1] - truth[1:]) / 4
    n = min(len(want), rec.n - 2)
    assert np.abs(INM[1:n, 1] - want[1:n]).max() < 2e-5
    # a window cut from the record keeps its own slice of the logged samples
    assert moved.slice(5, 50).meta["logged_deflections"].shape == (45, 3)


def _exact_means(program, surface, lim, rate, tau, t_end, dt, fine=1e-3):
    """Each dt interval's mean deflection of the servo driven by the program's own commands
    (their switch times exact: a fine RK4 split at every switch)."""
    from auvtui.model.dynamics import servo_rate

    n_sw = int(program.sched_n[surface])
    times = list(program.sched_t[surface, :n_sw])
    values = list(program.sched_v[surface, :n_sw])

    def command(t):
        c = 0.0
        for tk, vk in zip(times, values):
            if tk <= t + 1e-12:
                c = vk
        return c

    edges = sorted(
        set(np.arange(0.0, t_end + 1e-9, dt).round(12)) | {round(x, 12) for x in times if x < t_end}
    )
    d, out, area = 0.0, [], 0.0
    grid = np.arange(0.0, t_end + 1e-9, dt).round(12)
    k_next = 1
    for a, b in zip(edges[:-1], edges[1:]):
        c = command(a)
        m = max(1, int(math.ceil((b - a) / fine)))
        h = (b - a) / m
        for _ in range(m):
            k1 = servo_rate(d, c, lim, rate, tau)
            d2 = d + 0.5 * h * k1
            k2 = servo_rate(d2, c, lim, rate, tau)
            d3 = d + 0.5 * h * k2
            k3 = servo_rate(d3, c, lim, rate, tau)
            d4 = d + h * k3
            k4 = servo_rate(d4, c, lim, rate, tau)
            area += h / 6 * (d + 2 * d2 + 2 * d3 + d4)
            d = d + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if k_next < len(grid) and abs(b - grid[k_next]) < 1e-9:
            out.append(area / dt)
            area = 0.0
            k_next += 1
    return np.array(out)


def test_the_simulators_deflections_are_reconstructed_at_10_hz(nps, U6):
    """The simulator's servo, logged at 10 Hz: every interval's impulse within 2e-6 rad of the
    servo driven by the maneuver's own commands (switch times exact), linear interpolation
    hundreds of times further off."""
    m = MultiStep(
        surfaces=("rudder", "stern_plane"), amplitude_deg=20.0, hold_min_s=0.5, hold_max_s=1.5, duration_s=20
    )
    run = simulate(nps, m, U6, 0.01)
    rec = Record.from_sim(measure(run, MeasurementModel(rate_hz=10.0)))
    IN, INM = input_arrays(rec, "servo", nps)
    prog = m.program(nps)
    for j, surface in enumerate(("rudder", "stern_plane")):
        lim = nps.limits[surface]
        means = _exact_means(
            prog, j, math.radians(lim.max_deg), math.radians(lim.rate_deg_s), lim.time_constant_s, 20.0, 0.1
        )
        want = (6 * means - IN[:-1, 1 + j] - IN[1:, 1 + j]) / 4
        err = np.abs(INM[:-1, 1 + j] - want).max()
        lin = np.abs(0.5 * (IN[:-1, 1 + j] + IN[1:, 1 + j]) - want).max()
        assert err < 2e-6 and lin > 300 * err, (surface, err, lin)
    # the samples themselves are the log's, u and n linear
    np.testing.assert_array_equal(IN[:, 1:4], rec.deflections)
    np.testing.assert_array_equal(INM[:-1, 0], 0.5 * (rec.u[:-1] + rec.u[1:]))


def test_linear_reconstruction_is_the_mean_of_neighbours_and_unknown_names_refused(nps, U6):
    rec = Record.from_sim(simulate(nps, Zigzag(duration_s=10), U6, 0.02))
    IN, INM = input_arrays(rec, "linear")
    assert INM.shape == (0, 5)  # the replay takes the means itself
    _, SERVO = input_arrays(rec, "servo", nps)
    np.testing.assert_array_equal(SERVO[-1], IN[-1])
    # the replay with the servo's midpoints replaced by the means is the linear replay, bit for bit
    from auvtui.sim.replay import replay_kernel, replay_params

    C, minv, minv6, phys = replay_params(nps, rec.speed)
    runs = []
    for mids in (INM, np.vstack([0.5 * (IN[:-1] + IN[1:]), IN[-1:]])):
        X = np.empty((rec.n, 11))
        replay_kernel(
            np.append(rec.initial_state(), rec.u[0]), rec.dt, IN, mids, C, minv, minv6, phys, rec.speed, X
        )
        runs.append(X)
    np.testing.assert_array_equal(runs[0], runs[1])
    with pytest.raises(InputError, match="inputs"):
        input_arrays(rec, "spline")
