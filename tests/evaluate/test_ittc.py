"""Tests of auvtui.evaluate.ittc: maneuver figures checked against signals with known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from auvtui.errors import InputError
from auvtui.evaluate.ittc import (
    TurningFigures,
    ZigzagFigures,
    fit_circle,
    fit_percent,
    track_fit_percent,
    turning_figures,
    zigzag_figures,
)

DEG = math.pi / 180.0


def wrap(a):
    """Angles wrapped to [-pi, pi), as a logger would store them."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


# ---------------------------------------------------------------------------
# exact first-order Nomoto zigzag: T r' + r = K delta, psi' = r
# ---------------------------------------------------------------------------


class NomotoZigzag:
    """Zigzag of a first-order Nomoto model, solved in closed form per rudder step.

    The rudder switches exactly when the deviation reaches +-switch (event
    located with brentq to ~1e-13 s), so the true executes and extremes are
    known to machine precision and the run can be sampled on any time grid.
    """

    def __init__(
        self,
        K=0.45,
        T=6.7,
        delta_deg=20.0,
        switch_deg=20.0,
        psi0=0.3,
        t_exec=5.0,
        t_end=120.0,
        first_sign=1.0,
    ):
        self.K, self.T, self.psi0, self.t_exec = K, T, psi0, t_exec
        self.sw = switch_deg * DEG
        d0 = delta_deg * DEG
        # segments: (t_start, psi_start, r_start, delta)
        self.segments = [(-np.inf, psi0, 0.0, 0.0)]
        self.executes = [t_exec]
        self.extremes = []  # (time, deviation) with r = 0, one per segment after execute 2
        ts, ps, rs, sign = t_exec, psi0, 0.0, first_sign
        while ts < t_end:
            delta = sign * d0
            self.segments.append((ts, ps, rs, delta))
            kd = K * delta
            tau0 = 0.0
            if rs * kd < 0.0:  # yaw rate opposes the rudder: an extreme comes first
                tau0 = T * math.log(1.0 - rs / kd)
                self.extremes.append((ts + tau0, self._psi(ps, rs, kd, tau0) - psi0))
            target = psi0 + sign * self.sw
            g = lambda tau: sign * (self._psi(ps, rs, kd, tau) - target)  # noqa: E731
            hi = tau0 + 1.0
            while g(hi) < 0.0:
                hi *= 2.0
            tau = brentq(g, tau0, hi, xtol=1e-14, rtol=1e-15)
            rs = kd + (rs - kd) * math.exp(-tau / T)
            ts, ps = ts + tau, target
            self.executes.append(ts)
            sign = -sign

    def _psi(self, ps, rs, kd, tau):
        return ps + kd * tau + self.T * (rs - kd) * (1.0 - math.exp(-tau / self.T))

    def sample(self, t):
        starts = np.array([s[0] for s in self.segments])
        psi = np.empty_like(t)
        cmd = np.empty_like(t)
        for i, ti in enumerate(t):
            k = int(np.searchsorted(starts, ti, side="right")) - 1
            ts, ps, rs, delta = self.segments[k]
            if delta == 0.0:
                psi[i], cmd[i] = ps, 0.0
            else:
                psi[i] = self._psi(ps, rs, self.K * delta, ti - ts)
                cmd[i] = delta
        return psi, cmd

    def figures(self):
        e, x = self.executes, self.extremes
        sw = self.sw / DEG
        return dict(
            initial_turning_time=e[1] - e[0],
            time_to_check_yaw=x[0][0] - e[1],
            first_overshoot_deg=abs(x[0][1]) / DEG - sw,
            second_overshoot_deg=abs(x[1][1]) / DEG - sw,
            period=e[3] - e[1],
        )


def grid(t0, t1, dt, t_exec, jitter=False, seed=0):
    """Time grid with t_exec on it; uniform, or with random steps in [0.4, 1] dt."""
    if not jitter:
        before = t_exec - dt * np.arange(int((t_exec - t0) / dt), 0, -1)
        after = t_exec + dt * np.arange(0, int((t1 - t_exec) / dt) + 1)
        return np.concatenate([before, after])
    rng = np.random.default_rng(seed)
    steps = rng.uniform(0.4 * dt, dt, size=int(2 * (t1 - t0) / dt))
    before = t_exec - np.cumsum(steps)[::-1]
    before = before[before >= t0]
    after = t_exec + np.concatenate([[0.0], np.cumsum(steps)])
    after = after[after <= t1]
    return np.concatenate([before, after])


# errors measured at dt = 0.05 s: times <= 6e-5 s, overshoots <= 6e-7 deg
FIG_TOL = dict(
    initial_turning_time=1.5e-4,
    time_to_check_yaw=1e-4,
    first_overshoot_deg=1e-5,
    second_overshoot_deg=1e-5,
    period=1e-4,
)


def assert_figures(fig: ZigzagFigures, truth: dict, tol=FIG_TOL):
    for name, value in truth.items():
        got = getattr(fig, name)
        assert got is not None, (name, fig.notes)
        assert abs(got - value) <= tol[name], (name, got, value)


@pytest.fixture(scope="module")
def nomoto():
    return NomotoZigzag()


def test_nomoto_zigzag_figures_uniform_grid(nomoto):
    t = grid(0.0, 120.0, 0.05, nomoto.t_exec)
    psi, cmd = nomoto.sample(t)
    fig = zigzag_figures(t, wrap(psi), cmd, 20.0)
    assert_figures(fig, nomoto.figures())
    assert fig.switch_deg == 20.0
    assert fig.notes == ()
    assert fig.executes[0] == pytest.approx(nomoto.t_exec, abs=1e-12)
    n = min(len(fig.executes), len(nomoto.executes))
    assert n >= 8
    np.testing.assert_allclose(fig.executes[:n], nomoto.executes[:n], atol=2e-4)
    # sanity of the reference itself: a real overshoot, a real check time
    truth = nomoto.figures()
    assert truth["first_overshoot_deg"] > 1.0 and truth["time_to_check_yaw"] > 1.0


def test_nomoto_zigzag_nonuniform_grid(nomoto):
    t = grid(0.0, 120.0, 0.05, nomoto.t_exec, jitter=True, seed=3)
    assert np.ptp(np.diff(t)) > 0.02
    psi, cmd = nomoto.sample(t)
    fig = zigzag_figures(t, psi, cmd, 20.0)
    assert_figures(fig, nomoto.figures())


def test_nomoto_zigzag_error_shrinks_with_step(nomoto):
    truth = nomoto.figures()
    errs = []
    for dt in (0.1, 0.025):
        t = grid(0.0, 60.0, dt, nomoto.t_exec)
        psi, cmd = nomoto.sample(t)
        fig = zigzag_figures(t, psi, cmd, 20.0)
        errs.append(
            abs(fig.time_to_check_yaw - truth["time_to_check_yaw"])
            + abs(fig.initial_turning_time - truth["initial_turning_time"])
        )
    assert errs[1] < errs[0] / 4.0


def test_heading_across_180_deg_and_explicit_angle0():
    zz = NomotoZigzag(psi0=math.pi - 5 * DEG)  # the zigzag crosses +-180 deg
    t = grid(0.0, 80.0, 0.05, zz.t_exec)
    psi, cmd = zz.sample(t)
    logged = wrap(psi)
    assert logged.max() - logged.min() > math.pi  # the log really wraps
    fig = zigzag_figures(t, logged, cmd, 20.0)
    assert_figures(fig, zz.figures())
    fig0 = zigzag_figures(t, logged, cmd, 20.0, angle0=zz.psi0 - 2 * math.pi)
    assert_figures(fig0, zz.figures())


def test_port_first_mirror_gives_same_figures():
    stbd = NomotoZigzag(first_sign=1.0, psi0=0.2)
    port = NomotoZigzag(first_sign=-1.0, psi0=0.2)
    t = grid(0.0, 90.0, 0.04, stbd.t_exec)
    psi_s, cmd_s = stbd.sample(t)
    psi_p, cmd_p = port.sample(t)
    np.testing.assert_allclose(psi_p - 0.2, -(psi_s - 0.2), atol=1e-12)
    fs = zigzag_figures(t, psi_s, cmd_s, 20.0)
    fp = zigzag_figures(t, psi_p, cmd_p, 20.0)
    # mirroring the logged data directly, too
    fm = zigzag_figures(t, 2 * 0.2 - psi_s, -cmd_s, 20.0)
    for name in FIG_TOL:
        assert getattr(fp, name) == pytest.approx(getattr(fs, name), abs=1e-9)
        assert getattr(fm, name) == pytest.approx(getattr(fs, name), abs=1e-9)
    np.testing.assert_allclose(fp.executes, fs.executes, atol=1e-9)


# ---------------------------------------------------------------------------
# sinusoid-based deviation with known executes and peaks
# ---------------------------------------------------------------------------


def sine_run(amps_deg, omega=0.25, t1=3.3, dt=0.05, t_end=None, sign=1.0, theta0=0.05):
    """theta0 + sign * A_k sin(omega tau) with amplitude A_k in the k-th half cycle."""
    n_half = len(amps_deg)
    if t_end is None:
        t_end = t1 + n_half * math.pi / omega
    # t1 (the execute) is a sample; the peaks at t1 + (k + 1/2) pi / omega fall between samples
    t = t1 + dt * np.arange(-int(t1 / dt), int((t_end - t1) / dt) + 1)
    tau = np.clip(t - t1, 0.0, None)
    half = np.minimum((omega * tau // math.pi).astype(int), n_half - 1)
    amps = np.asarray(amps_deg)[half] * DEG
    theta = theta0 + sign * amps * np.sin(omega * tau)
    cmd = np.where(t >= t1, -sign * 0.2, 0.0)
    return t, theta, cmd, t1


def test_sinusoid_known_figures():
    amps, sw, w = [28.0, 31.0, 26.0, 30.0], 10.0, 0.25
    t, theta, cmd, t_exec = sine_run(amps, omega=w)
    fig = zigzag_figures(t, theta, cmd, sw)
    a1, a3 = math.asin(sw / amps[0]), math.asin(sw / amps[2])
    te1 = t_exec
    te2 = 3.3 + a1 / w
    assert fig.executes[0] == pytest.approx(te1, abs=1e-12)
    assert fig.initial_turning_time == pytest.approx(te2 - te1, abs=2e-4)
    assert fig.time_to_check_yaw == pytest.approx((math.pi / 2 - a1) / w, abs=1e-3)
    assert fig.first_overshoot_deg == pytest.approx(amps[0] - sw, abs=1e-4)
    assert fig.second_overshoot_deg == pytest.approx(amps[1] - sw, abs=1e-4)
    assert fig.period == pytest.approx((2 * math.pi + a3 - a1) / w, abs=2e-4)
    assert fig.executes[2] == pytest.approx(3.3 + (math.pi + math.asin(sw / amps[1])) / w, abs=2e-4)


def test_sinusoid_mirrored_is_identical():
    amps = [25.0, 27.0, 25.0, 27.0]
    up = zigzag_figures(*sine_run(amps, sign=1.0)[:3], 15.0)
    down = zigzag_figures(*sine_run(amps, sign=-1.0)[:3], 15.0)
    for name in FIG_TOL:
        assert getattr(down, name) == pytest.approx(getattr(up, name), abs=1e-9)
    assert down.executes == pytest.approx(up.executes, abs=1e-9)


def test_pure_sine_peak_refinement_coarse_grid():
    # coarse 0.5 s sampling of a slow sine: the parabola still finds the peak closely
    t, theta, cmd, _ = sine_run([40.0] * 4, omega=0.1, dt=0.5)
    fig = zigzag_figures(t, theta, cmd, 20.0)
    assert fig.first_overshoot_deg == pytest.approx(20.0, abs=1e-4)
    assert fig.time_to_check_yaw == pytest.approx((math.pi / 2 - math.asin(0.5)) / 0.1, abs=5e-3)


# ---------------------------------------------------------------------------
# too-short and degenerate zigzags
# ---------------------------------------------------------------------------


def _cut(nomoto, t_end):
    t = grid(0.0, t_end, 0.05, nomoto.t_exec)
    psi, cmd = nomoto.sample(t)
    return zigzag_figures(t, psi, cmd, 20.0)


def test_zigzag_too_short_stages(nomoto):
    e, x = nomoto.executes, nomoto.extremes
    # ends before the 2nd execute
    f = _cut(nomoto, e[1] - 0.5)
    assert f.initial_turning_time is None and f.period is None
    assert f.executes == pytest.approx((nomoto.t_exec,))
    assert any("initial turning time" in n for n in f.notes)
    # ends between the 2nd execute and the check of yaw
    f = _cut(nomoto, 0.5 * (e[1] + x[0][0]))
    assert f.initial_turning_time is not None
    assert f.time_to_check_yaw is None and f.first_overshoot_deg is None
    assert any("time to check yaw" in n for n in f.notes)
    # ends after the check of yaw but before the 3rd execute
    f = _cut(nomoto, x[0][0] + 1.0)
    assert f.time_to_check_yaw == pytest.approx(nomoto.figures()["time_to_check_yaw"], abs=2e-3)
    assert f.second_overshoot_deg is None and f.period is None
    assert any("3rd execute" in n for n in f.notes)
    # ends before the 4th execute, after the second check
    f = _cut(nomoto, x[1][0] + 1.0)
    assert f.second_overshoot_deg is not None and f.period is None
    assert any("period" in n for n in f.notes)


def test_zigzag_degenerate_inputs_give_notes_not_exceptions():
    t = np.linspace(0.0, 10.0, 201)
    f = zigzag_figures(t, np.zeros_like(t), np.zeros_like(t), 20.0)
    assert f.executes == () and f.initial_turning_time is None
    assert any("never departs" in n for n in f.notes)
    # switch angle never reached
    f = zigzag_figures(t, 0.1 * DEG * np.sin(t), np.ones_like(t), 20.0)
    assert f.initial_turning_time is None and f.executes == (0.0,)
    for n_samples in (0, 1, 2):
        f = zigzag_figures(t[:n_samples], np.zeros(n_samples), np.ones(n_samples), 10.0)
        assert f.period is None and f.notes


def test_zigzag_bad_input_raises():
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(InputError):
        zigzag_figures(t, np.zeros(10), np.zeros(11), 20.0)
    with pytest.raises(InputError):
        zigzag_figures(t[::-1], np.zeros(11), np.zeros(11), 20.0)
    with pytest.raises(InputError):
        zigzag_figures(t, np.full(11, np.nan), np.zeros(11), 20.0)
    with pytest.raises(InputError):
        zigzag_figures(t, np.zeros(11), np.zeros(11), 0.0)


def test_zigzag_as_dict_is_plain(nomoto):
    t = grid(0.0, 60.0, 0.05, nomoto.t_exec)
    d = zigzag_figures(t, *nomoto.sample(t), 20.0).as_dict()
    assert set(d) == {f.name for f in ZigzagFigures.__dataclass_fields__.values()}
    assert all(type(v) is float for k, v in d.items() if k not in ("executes", "notes"))
    assert all(type(v) is float for v in d["executes"])
    json.dumps(d)


# ---------------------------------------------------------------------------
# turning circle
# ---------------------------------------------------------------------------


def circle_run(
    R=15.0,
    U=2.0,
    psi0=0.6,
    t_straight=4.0,
    turn_deg=400.0,
    dt=0.05,
    side=1.0,
    beta_deg=0.0,
    jitter=False,
    R_after_360=None,
    x0=3.0,
    y0=-7.0,
):
    """Straight leg, then an ideal circle entered at the execute (heading = course).

    With R_after_360 the first full turn has radius R and the rest radius
    R_after_360 (both circles touch at the execute point, heading continuous).
    """
    R2 = R if R_after_360 is None else R_after_360
    phi_2pi_time = 2 * math.pi * R / U
    t_turn = (
        phi_2pi_time + (turn_deg * DEG - 2 * math.pi) * R2 / U if turn_deg > 360 else turn_deg * DEG * R / U
    )
    t = grid(0.0, t_straight + t_turn, dt, t_straight, jitter=jitter)
    tau = t - t_straight
    phi = np.where(
        tau < phi_2pi_time, U * np.clip(tau, 0, None) / R, 2 * math.pi + U * (tau - phi_2pi_time) / R2
    )
    rad = np.where(tau < phi_2pi_time, R, R2)
    along = np.where(tau < 0, U * tau, rad * np.sin(phi))
    lateral = side * np.where(tau < 0, 0.0, rad * (1 - np.cos(phi)))
    x = x0 + along * math.cos(psi0) - lateral * math.sin(psi0)
    y = y0 + along * math.sin(psi0) + lateral * math.cos(psi0)
    psi = wrap(psi0 + side * phi)
    r = np.where(tau < 0, 0.0, side * U / rad)
    b = beta_deg * DEG
    v = np.where(tau < 0, 0.0, -side * U * math.sin(b))
    u = U * math.cos(b)
    cmd = np.where(tau >= 0, side * 0.35, 0.0)
    return t, x, y, psi, r, v, u, cmd


@pytest.mark.parametrize("t_straight", [0.0, 4.0])
@pytest.mark.parametrize("jitter", [False, True])
def test_ideal_circle_figures(t_straight, jitter):
    R, U, L = 15.0, 2.0, 5.0
    run = circle_run(R=R, U=U, t_straight=t_straight, jitter=jitter, beta_deg=6.0)
    f = turning_figures(*run, L)
    assert f.side == "starboard"
    assert f.notes == ()
    assert f.advance == pytest.approx(R, abs=2e-4)
    assert f.transfer == pytest.approx(R, abs=2e-4)
    assert f.tactical_diameter == pytest.approx(2 * R, abs=2e-4)
    assert f.steady_diameter == pytest.approx(2 * R, rel=1e-9)
    assert f.steady_yaw_rate_deg_s == pytest.approx(U / R / DEG, rel=1e-12)
    assert f.drift_angle_deg == pytest.approx(6.0, rel=1e-12)
    lengths = f.in_lengths()
    assert lengths == pytest.approx(
        {
            "advance_L": R / L,
            "transfer_L": R / L,
            "tactical_diameter_L": 2 * R / L,
            "steady_diameter_L": 2 * R / L,
        },
        abs=1e-3,
    )


def test_port_circle_gives_identical_figures():
    stbd = turning_figures(*circle_run(side=1.0, beta_deg=4.0), 5.0)
    port = turning_figures(*circle_run(side=-1.0, beta_deg=4.0), 5.0)
    assert (stbd.side, port.side) == ("starboard", "port")
    for name in (
        "advance",
        "transfer",
        "tactical_diameter",
        "steady_diameter",
        "steady_yaw_rate_deg_s",
        "drift_angle_deg",
    ):
        assert getattr(port, name) == pytest.approx(getattr(stbd, name), rel=1e-9), name
    assert port.transfer > 0 and port.tactical_diameter > 0


def test_steady_part_excludes_first_turn():
    run = circle_run(R=15.0, R_after_360=11.0, turn_deg=600.0, U=1.5)
    f = turning_figures(*run, 5.0)
    assert f.advance == pytest.approx(15.0, abs=2e-3)
    assert f.tactical_diameter == pytest.approx(30.0, abs=2e-3)
    assert f.steady_diameter == pytest.approx(22.0, rel=1e-9)
    assert f.steady_yaw_rate_deg_s == pytest.approx(1.5 / 11.0 / DEG, rel=1e-9)
    # a later start of the steady part changes nothing here
    g = turning_figures(*run, 5.0, steady_after_deg=450.0)
    assert g.steady_diameter == pytest.approx(22.0, rel=1e-9)


def test_short_turns_fall_back_or_give_none():
    f = turning_figures(*circle_run(turn_deg=270.0), 5.0)
    assert f.steady_diameter == pytest.approx(30.0, rel=1e-9)
    assert any("last third" in n for n in f.notes)
    f = turning_figures(*circle_run(turn_deg=120.0), 5.0)
    assert f.advance == pytest.approx(15.0, abs=2e-3) and f.transfer is not None
    assert f.tactical_diameter is None and f.steady_diameter is None
    assert f.steady_yaw_rate_deg_s is None and f.drift_angle_deg is None
    assert any("180 deg" in n for n in f.notes)
    f = turning_figures(*circle_run(turn_deg=45.0), 5.0)
    assert f.advance is None and f.transfer is None and f.tactical_diameter is None
    assert any("90 deg" in n for n in f.notes)
    assert f.in_lengths() == {
        "advance_L": None,
        "transfer_L": None,
        "tactical_diameter_L": None,
        "steady_diameter_L": None,
    }
    # no execute at all, and empty runs
    t, x, y, psi, r, v, u, cmd = circle_run(turn_deg=90.0)
    f = turning_figures(t, x, y, psi, r, v, u, np.zeros_like(cmd), 5.0)
    assert f.advance is None and any("never departs" in n for n in f.notes)
    e = np.zeros(0)
    f = turning_figures(e, e, e, e, e, e, 1.0, e, 5.0)
    assert f.notes and f.steady_diameter is None


def test_turning_array_u_and_bad_input():
    t, x, y, psi, r, v, u, cmd = circle_run(beta_deg=3.0)
    f = turning_figures(t, x, y, psi, r, v, np.full_like(t, u), cmd, 5.0)
    assert f.drift_angle_deg == pytest.approx(3.0)
    with pytest.raises(InputError):
        turning_figures(t, x, y, psi, r, v, u, cmd, 0.0)
    with pytest.raises(InputError):
        turning_figures(t, x[:-1], y, psi, r, v, u, cmd, 5.0)


def test_turning_as_dict_is_plain():
    f = turning_figures(*circle_run(), 5.0)
    d = f.as_dict()
    for key in (
        "L",
        "advance",
        "transfer",
        "tactical_diameter",
        "steady_diameter",
        "steady_yaw_rate_deg_s",
        "drift_angle_deg",
        "side",
        "notes",
        "advance_L",
        "transfer_L",
        "tactical_diameter_L",
        "steady_diameter_L",
    ):
        assert key in d
    assert all(type(v) is float for k, v in d.items() if k not in ("side", "notes"))
    json.dumps(d)
    assert isinstance(f, TurningFigures)


def test_circle_fit_short_arc_far_from_origin():
    rng = np.random.default_rng(1)
    a = np.linspace(0.3, 0.3 + 25 * DEG, 60)
    x = 1e4 + 40.0 * np.cos(a)
    y = -2e4 + 40.0 * np.sin(a)
    cx, cy, R = fit_circle(x, y)
    assert (cx, cy, R) == pytest.approx((1e4, -2e4, 40.0), rel=1e-9)
    # with small noise the Taubin fit stays close on a short arc
    xn = x + rng.normal(0, 0.01, x.size)
    yn = y + rng.normal(0, 0.01, y.size)
    assert fit_circle(xn, yn)[2] == pytest.approx(40.0, rel=0.02)
    assert fit_circle(np.arange(5.0), 2 * np.arange(5.0)) is None


# ---------------------------------------------------------------------------
# fit figures
# ---------------------------------------------------------------------------


def test_fit_percent_basics():
    y = np.sin(np.linspace(0, 6, 100))
    assert fit_percent(y, y) == 100.0
    assert fit_percent(y, np.full_like(y, y.mean())) == pytest.approx(0.0, abs=1e-12)
    assert fit_percent([0.0, 2.0], [0.0, 1.0]) == pytest.approx(100 * (1 - 1 / math.sqrt(2)))
    assert fit_percent(y, -y + 2 * y.mean()) == pytest.approx(-100.0)
    # constant y
    assert fit_percent(np.full(5, 3.0), np.full(5, 3.0)) == 100.0
    assert fit_percent(np.full(5, 3.0), np.full(5, 3.0) + 1e-14) == 100.0
    assert fit_percent(np.full(5, 3.0), np.full(5, 3.1)) == 0.0
    with pytest.raises(InputError):
        fit_percent(y, y[:-1])


def test_track_fit_percent_basics():
    s = np.linspace(0, 5, 80)
    x, y = 10 * np.cos(s), 10 * np.sin(s)
    assert track_fit_percent(x, y, x, y) == 100.0
    assert track_fit_percent(x, y, np.full_like(x, x.mean()), np.full_like(y, y.mean())) == pytest.approx(
        0.0, abs=1e-12
    )
    xh, yh = x + 0.3, y - 0.2
    p = np.column_stack([x, y])
    expected = 100 * (1 - math.sqrt(80 * 0.13) / np.linalg.norm(p - p.mean(axis=0)))
    assert track_fit_percent(x, y, xh, yh) == pytest.approx(expected)
    # invariant to a rigid rotation of both tracks
    c, sn = math.cos(0.7), math.sin(0.7)
    rot = lambda a, b: (c * a - sn * b, sn * a + c * b)  # noqa: E731
    assert track_fit_percent(*rot(x, y), *rot(xh, yh)) == pytest.approx(expected)
    assert track_fit_percent([1.0, 1.0], [2.0, 2.0], [1.0, 1.0], [2.0, 2.0]) == 100.0
    with pytest.raises(InputError):
        track_fit_percent(x, y, xh[:-1], yh)


finite = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(
    data=st.lists(st.tuples(finite, finite), min_size=2, max_size=40),
    shift=st.floats(-1e3, 1e3),
    scale=st.floats(1e-3, 1e3),
    negate=st.booleans(),
)
def test_fit_percent_invariant_to_shift_and_scale(data, shift, scale, negate):
    y = np.array([a for a, _ in data])
    yhat = np.array([b for _, b in data])
    assume(np.ptp(y) > 1e-2)
    k = -scale if negate else scale
    base = fit_percent(y, yhat)
    moved = fit_percent(k * (y + shift), k * (yhat + shift))
    assert moved == pytest.approx(base, rel=1e-7, abs=1e-6)
    assert base <= 100.0
