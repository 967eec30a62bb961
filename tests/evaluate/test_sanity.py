"""Physics sanity: destabilising damping signs, linear stability at trim against a replay's
growth rate, control derivatives against the prior, and the fin sign convention of foreign
logs (PythonVehicleSimulator's rudder turns the other way)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auvtui.data.record import Record
from auvtui.evaluate.sanity import fin_signs, linear_stability, model_sanity
from auvtui.sessions.logentry import LogEntry
from auvtui.sim.replay import replay

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures" / "pvs-remus100"


def growth_rate(vehicle, x0_scale=1e-9, seconds=12.0, dt=0.005):
    """The replay's exponential growth rate of a tiny start perturbation (linear regime)."""
    U = vehicle.design_speed
    n = int(seconds / dt) + 1
    t = np.arange(n) * dt
    rec = Record("still", t, dt, np.full(n, U), np.zeros((n, 11)), np.zeros((n, 3)), vehicle.L, vehicle.name)
    x0 = np.zeros(11)
    x0[:5] = x0_scale * np.array([U, U, U / vehicle.L, U / vehicle.L, U / vehicle.L])
    X = replay(vehicle, rec, x0).states
    size = np.linalg.norm(X[:, :5] / np.array([U, U, U / vehicle.L, U / vehicle.L, U / vehicle.L]), axis=1)
    a, b = int(0.5 * n), n - 1
    return math.log(size[b] / size[a]) / (t[b] - t[a])


def test_linear_stability_matches_the_growth_of_a_small_perturbation(remus):
    # the bundled remus100 prior is straight-line unstable in yaw (its linear yaw damping is
    # small against the Munk moment): the largest real part of the eigenvalues must be the
    # rate at which a 1e-9 perturbation grows in the nonlinear replay
    st = linear_stability(remus)
    top = max(e.real for e in st.eigenvalues)
    assert not st.stable and st.unstable[0].real == pytest.approx(top)
    assert "r" in st.unstable[0].states
    assert growth_rate(remus) == pytest.approx(top, rel=0.03)


def test_a_positive_roll_damping_is_reported(nps):
    # the foreign-vehicle issue's case: K_pp = +1400e-5 (negative roll damping; the replay
    # diverged), K_p positive too
    bad = nps.with_coefficients({"K_pp": 0.014, "K_p": 0.004})
    found = model_sanity(bad, nps)
    assert [d[0] for d in found.damping] == ["K_p", "K_pp"] and found.destabilising
    assert any("K_pp = +1400e-5 in the identified model destabilises roll" in w for w in found.warnings())
    # the roll mode is unstable and the prior's is not
    assert found.prior_stability.stable and not found.stability.stable
    assert any("p" in m.states or "phi" in m.states for m in found.stability.unstable)
    assert any("unstable at its trim" in w and "the prior is stable" in w for w in found.warnings())
    # the prior itself passes
    assert model_sanity(nps, nps).warnings() == []


def test_a_fit_value_is_reported_apart_from_the_model(nps):
    found = model_sanity(nps, nps, fit={"N_r": 0.003})
    assert found.damping == [("N_r", 0.003, nps.coefficients["N_r"], "fit")]
    assert not found.destabilising
    assert "in the fit (the identified model holds another value)" in found.warnings()[0]


def test_a_sign_the_data_do_not_give_is_not_judged(nps):
    # the paper case: M_qq is 0 in the vehicle that made the data, fitted as +1.6e-8 with a 95 %
    # interval across zero; its sign says nothing, and warning of it is a false alarm
    tiny = nps.with_coefficients({"M_qq": 1.6e-8, "N_dr": -1e-9})
    assert {d[0] for d in model_sanity(tiny, nps).damping} == {"M_qq"}
    found = model_sanity(tiny, nps, sign_unknown={"M_qq", "N_dr"})
    assert found.damping == [] and found.control == [] and found.warnings() == []
    # a fit value of unknown sign neither
    assert model_sanity(nps, nps, fit={"N_r": 0.003}, sign_unknown={"N_r"}).damping == []
    # a sign the data give is still judged
    bad = nps.with_coefficients({"K_pp": 0.014})
    assert [d[0] for d in model_sanity(bad, nps, sign_unknown={"M_qq"}).damping] == ["K_pp"]


def test_a_control_derivative_of_the_other_sign_hints_at_the_convention(nps):
    flipped = nps.with_coefficients({"N_dr": -nps.coefficients["N_dr"], "Y_dr": -nps.coefficients["Y_dr"]})
    found = model_sanity(flipped, nps)
    assert {c[0] for c in found.control} == {"N_dr", "Y_dr"}
    assert all("scale: {dr: -1}" in w for w in found.warnings() if "opposite sign" in w)


def read_fixture(name: str, vehicle, scale=None):
    entry = LogEntry(file=str(FIXTURES / f"{name}.csv"), scale=scale or {})
    return entry.read(FIXTURES, vehicle).records


def test_the_fin_sign_check_finds_the_rudder_of_a_foreign_simulator_reversed(remus):
    # PythonVehicleSimulator's positive rudder turns to starboard, auvtui's remus100 prior's to
    # port: read without the session's scale the rudder is reversed; the stern plane is not
    raw = read_fixture("multistep-rudder-stern", remus) + read_fixture("zigzag-20-20-stbd", remus)
    found = {f.surface: f for f in fin_signs(raw, remus)}
    assert set(found) == {"dr", "ds"}
    assert found["dr"].reversed and found["dr"].corr_negated > 0.5 > found["dr"].corr
    assert found["dr"].hint == "scale: {dr: -1}" and "scale: {dr: -1}" in found["dr"].message("remus100")
    assert not found["ds"].reversed and found["ds"].corr > 0.5
    # with the scale the session gives, nothing is reversed
    scaled = read_fixture("multistep-rudder-stern", remus, {"dr": -1}) + read_fixture(
        "zigzag-20-20-stbd", remus, {"dr": -1}
    )
    assert not any(f.reversed for f in fin_signs(scaled, remus))
