"""Tests of auvtui.data.compat: sensor biases, scale factors and delays recovered from the
kinematics of records with known planted errors, within their intervals."""

from __future__ import annotations

import numpy as np
import pytest

from auvtui.data.compat import SensorParameter, apply_compatibility, estimate_compatibility
from auvtui.data.record import RECORD_INDEX, RECORD_STATES, Record
from auvtui.model.maneuvers import Zigzag
from auvtui.model.vehicle import Vehicle
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate

FINE = 0.005  # s: the truth is built on this grid and sampled


def truth(duration: float, seed: int) -> dict[str, np.ndarray]:
    """A consistent motion on a fine grid: attitude of a few sines, the body rates from the
    inverse Euler kinematics (p = phi' - sin(theta) psi', q = cos(phi) theta' + sin(phi)
    cos(theta) psi', r = -sin(phi) theta' + cos(phi) cos(theta) psi'), body velocities of
    sines and the depth integrated from z' = -u sin(theta) + v cos(theta) sin(phi) + w
    cos(theta) cos(phi) (typed from Fossen's rotation matrix, not the module's code)."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration + FINE / 2, FINE)

    def wave(amp: float, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
        f = rng.uniform(0.05, 0.4, n)
        ph = rng.uniform(0, 2 * np.pi, n)
        a = amp * rng.uniform(0.5, 1.0, n)
        x = sum(a[i] * np.sin(f[i] * t + ph[i]) for i in range(n))
        dx = sum(a[i] * f[i] * np.cos(f[i] * t + ph[i]) for i in range(n))
        return x, dx

    phi, dphi = wave(0.08)
    theta, dtheta = wave(0.1)
    psi, dpsi = wave(0.6)
    psi, dpsi = psi + 0.05 * t, dpsi + 0.05
    p = dphi - np.sin(theta) * dpsi
    q = np.cos(phi) * dtheta + np.sin(phi) * np.cos(theta) * dpsi
    r = -np.sin(phi) * dtheta + np.cos(phi) * np.cos(theta) * dpsi
    u = 1.5 + wave(0.1)[0]
    v = wave(0.05)[0]
    w = wave(0.08)[0]
    zd = -u * np.sin(theta) + v * np.cos(theta) * np.sin(phi) + w * np.cos(theta) * np.cos(phi)
    z = 5.0 + np.concatenate([[0.0], np.cumsum(0.5 * (zd[1:] + zd[:-1])) * FINE])
    return {
        "t": t,
        "u": u,
        "v": v,
        "w": w,
        "p": p,
        "q": q,
        "r": r,
        "phi": phi,
        "theta": theta,
        "psi": psi,
        "z": z,
    }


def logged(
    motion: dict[str, np.ndarray],
    dt: float,
    seed: int,
    bias: dict[str, float] | None = None,
    scale: dict[str, float] | None = None,
    delay: dict[str, float] | None = None,
    noise: float = 1.0,
) -> Record:
    """``motion`` sampled every ``dt`` with c_logged(t) = k c(t - tau) + b + white noise at
    the medium preset's levels (times ``noise``)."""
    bias, scale, delay = bias or {}, scale or {}, delay or {}
    rng = np.random.default_rng(seed + 100)
    t0 = 2.0  # the delays read the truth before the log starts
    t = np.arange(t0, motion["t"][-1] - 1.0, dt)
    sig = {"p": 1.75e-3, "q": 1.75e-3, "r": 1.75e-3, "phi": 4.4e-3, "theta": 4.4e-3, "psi": 8.7e-3}
    sig.update({"v": 0.025, "w": 0.025, "u": 0.005, "z": 0.01})
    ch = {}
    for c in ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "z"):
        x = np.interp(t - delay.get(c, 0.0), motion["t"], motion[c])
        ch[c] = scale.get(c, 1.0) * x + bias.get(c, 0.0) + noise * sig[c] * rng.normal(size=len(t))
    states = np.zeros((len(t), len(RECORD_STATES)))
    for c in RECORD_STATES:
        if c in ch:
            states[:, RECORD_INDEX[c]] = ch[c]
    states[:, RECORD_INDEX["x"]] = np.nan
    states[:, RECORD_INDEX["y"]] = np.nan
    present = frozenset(("t", "dr", "ds", "db", *ch))
    return Record(
        "planted",
        t - t0,
        dt,
        ch["u"],
        states,
        np.zeros((len(t), 3)),
        5.0,
        "test",
        present=present,
        meta={"measured": True},
    )


def within(prm: SensorParameter, truth_value: float) -> bool:
    lo, hi = prm.ci95
    return lo <= truth_value <= hi


@pytest.mark.parametrize("tau", [0.02, 0.1])
def test_planted_gyro_bias_scale_and_delay_recovered_within_intervals(tau: float) -> None:
    m = truth(620.0, seed=1)
    recs = [logged(m, 0.1, seed=1, bias={"r": 2e-3, "p": -1e-3}, scale={"q": 1.05}, delay={"p": tau})]
    comp = estimate_compatibility(recs)
    b_r, b_p, k_q, d_p = (
        comp.parameter("r", "bias"),
        comp.parameter("p", "bias"),
        comp.parameter("q", "scale"),
        comp.parameter("p", "delay"),
    )
    assert within(b_r, 2e-3) and b_r.significant
    assert within(b_p, -1e-3) and b_p.significant
    assert within(k_q, 1.05) and k_q.significant
    assert within(d_p, tau) and d_p.significant
    assert abs(d_p.value - tau) < 5e-3
    # the errors not planted come out insignificant, or at least tiny
    for prm in comp.parameters:
        if prm.name not in ("r bias", "p bias", "q scale", "p delay"):
            assert abs(prm.value - prm.null) < 4 * prm.stderr, prm.describe()


def test_planted_dvl_bias_and_delay_against_depth() -> None:
    m = truth(620.0, seed=2)
    rec = logged(m, 0.1, seed=2, bias={"w": 0.02}, scale={"w": 0.9}, delay={"u": 0.1, "v": 0.1, "w": 0.1})
    comp = estimate_compatibility([rec])
    assert within(comp.parameter("w", "bias"), 0.02) and comp.parameter("w", "bias").significant
    assert within(comp.parameter("w", "scale"), 0.9)
    assert within(comp.parameter("w", "delay"), 0.1)


def test_consistent_data_give_insignificant_errors_and_no_correction() -> None:
    m = truth(620.0, seed=3)
    recs = [logged(m, 0.1, seed=3)]
    out, comp = apply_compatibility(recs, "correct")
    assert comp is not None
    bad = [p.describe() for p in comp.parameters if abs(p.value - p.null) > 3.5 * p.stderr]
    assert not bad
    # at most a chance 5 % interval misses; none applied beyond those
    assert len(comp.applied) <= 1


@pytest.mark.slow
def test_intervals_cover_over_seeds() -> None:
    """The cluster-robust intervals cover the planted values about 95 % of the time."""
    hits, total = 0, 0
    for seed in range(6):
        m = truth(320.0, seed=10 + seed)
        rec = logged(m, 0.1, seed=seed, bias={"q": 1e-3}, delay={"r": 0.05})
        comp = estimate_compatibility([rec], window_s=8.0)
        for prm in comp.parameters:
            value = {"q bias": 1e-3, "r delay": 0.05}.get(prm.name, prm.null)
            hits += within(prm, value)
            total += 1
    assert hits / total >= 0.85


def test_correction_removes_the_planted_errors() -> None:
    m = truth(620.0, seed=4)
    clean = logged(m, 0.1, seed=4, noise=0.0)
    rec = logged(m, 0.1, seed=4, bias={"r": 3e-3}, scale={"q": 1.05}, delay={"p": 0.1}, noise=0.3)
    out, comp = apply_compatibility([rec], "correct")
    assert comp is not None and {"r bias", "q scale", "p delay"} <= set(comp.applied)
    for c in ("p", "q", "r"):
        before = np.sqrt(np.mean((rec[c] - clean[c])[20:-20] ** 2))
        after = np.sqrt(np.mean((out[0][c] - clean[c])[20:-20] ** 2))
        assert after < 0.5 * before, c
    # estimate only: the records are unchanged, the errors still reported
    same, comp2 = apply_compatibility([rec], "estimate")
    assert same[0] is rec and comp2 is not None and comp2.significant and not comp2.applied
    assert apply_compatibility([rec], "off") == ([rec], None)


def test_measurement_model_latency_is_a_positive_delay(nps: Vehicle, U6: float) -> None:
    """The simulator's measurement model's latency_s on r is read as r delayed by it."""
    run = simulate(nps, Zigzag(amplitude_deg=20.0, duration_s=200.0), U6, dt=0.02)
    model = MeasurementModel(preset="low", rate_hz=10.0, latency_s={"r": 0.1}, bias={"q": 1e-3})
    rec = Record.from_sim(measure(run, model, seed=5))
    comp = estimate_compatibility([rec], window_s=8.0)
    assert within(comp.parameter("r", "delay"), 0.1) and comp.parameter("r", "delay").significant
    assert within(comp.parameter("q", "bias"), 1e-3)
