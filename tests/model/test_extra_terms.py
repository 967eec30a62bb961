"""The terms beyond the seed model: regressors typed by hand, prime units, and the steady
states they must give (a heel from propeller torque, a trim from the pitch bias, the speed at
which thrust equals drag), each computed independently of the simulator."""

import math

import numpy as np
import pytest

from auvtui.data.record import RECORD_STATES, Record
from auvtui.model.dynamics import (
    BASE_TERMS,
    EXTRA_GROUP_TERMS,
    EXTRA_TERMS,
    TERM_BY_NAME,
    all_regressors,
    rates_many,
)
from auvtui.model.vehicle import coefficient_matrix_si, kernel_params, mass_matrix6, vehicle_from_dict
from auvtui.sim.replay import replay

# one state, typed: u v w p q r dr ds db, the propeller n (rev/s), phi, theta, c = sqrt(g L)
S = dict(
    u=2.0,
    v=0.1,
    w=-0.05,
    p=0.02,
    q=0.03,
    r=-0.04,
    dr=0.1,
    ds=-0.05,
    db=0.02,
    n=20.0,
    phi=0.1,
    theta=-0.05,
    c=3.6,
)
HS = 3.6**2 * math.cos(-0.05) * math.cos(0.1)
BY_HAND = {
    "K_nn": 400.0,
    "K_un": 40.0,
    "Z_B": HS,
    "M_B": HS,
    "Y_v0": 0.36,
    "Y_r0": -0.144,
    "Z_w0": -0.18,
    "Z_q0": 0.108,
    "K_p0": 0.072,
    "M_w0": -0.18,
    "M_q0": 0.108,
    "N_v0": 0.36,
    "N_r0": -0.144,
    "X_u0": 7.2,
    "X_uu": 4.0,
    "X_vv": 0.01,
    "X_ww": 0.0025,
    "X_rr": 0.0016,
    "X_qq": 0.0009,
    "X_vr": -0.004,
    "X_wq": -0.0015,
    "X_drdr": 0.04,
    "X_dsds": 0.01,
    "X_dbdb": 0.0016,
    "X_nn": 400.0,
    "X_un": 40.0,
    "X_T": 12.96,
    "M_ww": -0.05 * 0.11180339887498948,  # w V, V = sqrt(0.1^2 + 0.05^2)
    "N_vv": 0.1 * 0.11180339887498948,  # v V
    # strip cross-flow, L = 1: v + x r and w - x q keep their sign along the hull here, so
    # int |s| s dx = sign (a^2 L + b^2 L^3 / 12) and int x |s| s dx = sign a b L^3 / 6
    "Y_cf": 0.01 + 0.0016 / 12,  # v = 0.1, r = -0.04, s > 0
    "N_cf": 0.1 * -0.04 / 6,
    "Z_cf": -(0.0025 + 0.0009 / 12),  # w = -0.05, -q = -0.03, s < 0
    "M_cf": -(-(-0.05 * -0.03) / 6),  # minus int x |s| s dx
}


def test_every_extra_regressor_typed_by_hand():
    assert set(BY_HAND) == {t.name for t in EXTRA_TERMS}
    reg = all_regressors(*S.values())
    for t in EXTRA_TERMS:
        assert reg[t.index] == pytest.approx(BY_HAND[t.name], rel=1e-12), t.name
        assert TERM_BY_NAME[t.name].function(*S.values()) == pytest.approx(BY_HAND[t.name], rel=1e-12)
    # the seed model's regressors keep their place in front
    assert [t.index for t in BASE_TERMS] == list(range(len(BASE_TERMS)))
    assert EXTRA_GROUP_TERMS["propeller_torque"] == ("K_nn", "K_un")


def test_prime_units_of_the_new_terms(remus):
    """force = 0.5 rho L^(2 + k) C' x regressor, moment 0.5 rho L^(3 + k) (n counts as a rate)."""
    L, rho = remus.L, remus.rho
    v = remus.with_coefficients({"K_nn": 1e-3, "X_un": 2e-3, "Z_B": 3e-4, "Y_v0": -0.01})
    C = coefficient_matrix_si(v)
    assert C[2, TERM_BY_NAME["K_nn"].index] == pytest.approx(1e-3 * 0.5 * rho * L**5)  # K, n|n|: L^5
    assert C[5, TERM_BY_NAME["X_un"].index] == pytest.approx(2e-3 * 0.5 * rho * L**3)  # X, u|n|: L^3
    assert C[1, TERM_BY_NAME["Z_B"].index] == pytest.approx(3e-4 * 0.5 * rho * L**2)  # Z, g L: L^2
    assert C[0, TERM_BY_NAME["Y_v0"].index] == pytest.approx(-0.01 * 0.5 * rho * L**2)
    assert kernel_params(v, 1.5).phys[8] == pytest.approx(math.sqrt(remus.g * L))
    assert kernel_params(v, 1.5).phys[9] == 1.0 and kernel_params(remus, 1.5).phys[9] == 0.0


def test_extra_terms_at_zero_change_no_rate_bit_for_bit(remus):
    """The five seed equations with every extra term present but zero: the same rates."""
    p0 = kernel_params(remus, 1.5)
    rng = np.random.default_rng(3)
    X = rng.normal(scale=0.05, size=(50, 14))
    cmd = rng.normal(scale=0.1, size=(50, 3))
    on = kernel_params(remus, 1.5)
    on.phys[9] = 1.0  # forced through the extra path with all extra coefficients zero
    np.testing.assert_array_equal(rates_many(X, cmd, p0), rates_many(X, cmd, on))


def _straight(vehicle, u, seconds=200.0, dt=0.05, rpm=None, u0=None):
    n = int(round(seconds / dt)) + 1
    rec = Record(
        label="straight",
        t=np.arange(n) * dt,
        dt=dt,
        u=np.full(n, u),
        states=np.zeros((n, len(RECORD_STATES))),
        deflections=np.zeros((n, 3)),
        L=vehicle.L,
        vehicle=vehicle.name,
        rpm=None if rpm is None else np.full(n, rpm),
    )
    x0 = np.zeros(12)
    x0[11] = u if u0 is None else u0
    return rec, x0


def test_propeller_torque_heels_the_vehicle_until_the_restoring_moment_balances(remus):
    """K_nn n|n| = m g h cos(theta) sin(phi) in a straight run: phi = asin(Q / (m g h))."""
    rpm = 1200.0
    n = rpm / 60.0
    Q = 0.06  # N m, about PythonVehicleSimulator's remus100 torque at 2 m/s
    K_nn = Q / (0.5 * remus.rho * remus.L**5 * n * n)
    rec, x0 = _straight(remus, 1.5, rpm=rpm)
    flown = replay(remus.with_coefficients({"K_nn": K_nn}), rec, x0[:11])
    mgh = remus.mass_kg * remus.g * remus.h  # 30.48 kg x 9.81 x 0.0196 m = 5.86 N m
    assert mgh == pytest.approx(5.8605, rel=1e-4)
    assert flown["phi"][-1] == pytest.approx(math.asin(Q / mgh), rel=1e-6)
    assert math.degrees(flown["phi"][-1]) == pytest.approx(0.5866, abs=1e-3)
    # without the rpm channel there is no propeller: no heel
    rec0, _ = _straight(remus, 1.5)
    assert np.abs(replay(remus.with_coefficients({"K_nn": K_nn}), rec0)["phi"]).max() == 0.0


def test_pitch_bias_trims_the_vehicle(nps):
    """M_B g L cos(theta) = m g h sin(theta): tan(theta) = M_B' 0.5 rho L^4 g / (m g h).
    (npsauv2: the bundled remus100 oscillates in pitch with a constant surge of 1.5 m/s.)"""
    M_B = -2e-6
    rec, x0 = _straight(nps, 3.0, seconds=600.0, dt=0.1)
    flown = replay(nps.with_coefficients({"M_B": M_B}), rec)
    moment = M_B * 0.5 * nps.rho * nps.L**4 * nps.g  # per cos(theta): -7.934 N m
    mgh = nps.mass_kg * nps.g * nps.h  # 5443.4 kg x 9.81 x 0.061 m = 3257.4 N m
    assert moment == pytest.approx(-7.934, abs=1e-3) and mgh == pytest.approx(3257.4, abs=0.1)
    expect = math.atan(moment / mgh)
    assert flown["theta"][-1] == pytest.approx(expect, rel=1e-5)
    assert math.degrees(expect) == pytest.approx(-0.1396, abs=1e-4)


def _surge_vehicle(remus):
    return remus.with_coefficients({"X_T": 0.0, "X_nn": 4e-3, "X_un": -2e-2})


def test_steady_speed_where_thrust_equals_drag(remus):
    """6-DOF straight run: X_uu u^2 + X_nn n^2 L^2 + X_un u n L = 0 (prime, L the length of
    the n-terms' extra rates), solved by hand for u; from 1 m/s the vehicle speeds up to it."""
    v = _surge_vehicle(remus)
    L = v.L
    rpm = 600.0
    n = rpm / 60.0
    a, b, c = v.coefficients["X_uu"], v.coefficients["X_un"] * n * L, v.coefficients["X_nn"] * (n * L) ** 2
    u_star = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert 1.2 < u_star < 3.0
    rec, x0 = _straight(v, 1.0, seconds=600.0, dt=0.1, rpm=rpm, u0=1.0)
    flown = replay(v, rec, x0, surge=True)
    assert flown["u"][0] == 1.0
    assert flown["u"][-1] == pytest.approx(u_star, rel=1e-6)
    assert flown.meta["surge"] == "flown"


def test_constant_thrust_speed_of_the_bundled_remus(remus):
    """Prestero's X_prop = 3.86 N balances X_uu = -1.62 kg/m at sqrt(3.86 / 1.62) = 1.5436 m/s."""
    rec, x0 = _straight(remus, 1.0, seconds=600.0, dt=0.1, u0=1.2)
    flown = replay(remus, rec, x0, surge=True)
    assert flown["u"][-1] == pytest.approx(math.sqrt(3.86 / 1.62), rel=2e-4)


def test_surge_time_constant_from_the_mass_matrix(remus):
    """Near the steady speed u* the surge equation is (m - X_udot) du/dt = 2 X_uu u* (u - u*)
    (constant thrust): the speed error falls by e in (m - X_udot) / (2 |X_uu| u*) seconds."""
    c = remus.coefficients
    u_star = math.sqrt(-c["X_T"] * remus.g * remus.L / c["X_uu"])  # prime: X_uu u^2 + X_T g L = 0
    rec, x0 = _straight(remus, 1.0, seconds=60.0, dt=0.05, u0=u_star + 1e-3)
    flown = replay(remus, rec, x0, surge=True)
    tau = (30.48 + 0.93) / (2 * 1.62 * u_star)  # 6.3 s
    k = int(round(tau / 0.05))
    assert (flown["u"][k] - u_star) / 1e-3 == pytest.approx(math.exp(-flown.t[k] / tau), rel=1e-3)


def test_six_dof_mass_matrix_couples_surge_and_pitch(remus):
    v = remus.with_coefficients({"z_G": 0.02})
    M = mass_matrix6(v)
    m_zg = v.m * v.z_G / v.L
    assert M[5, 5] == pytest.approx(v.m - v.added_mass["X_udot"])
    assert M[5, 3] == pytest.approx(m_zg) and M[3, 5] == pytest.approx(m_zg)
    np.testing.assert_array_equal(M[:5, :5], mass_matrix6(v)[:5, :5])


def test_vehicle_file_reads_and_writes_the_new_terms(remus):
    d = remus.to_dict()
    assert d["coefficients"]["X_T"] == pytest.approx(remus.coefficients["X_T"])
    assert "X_udot" in d["added_mass"] and "K_nn" not in d["coefficients"]
    back = vehicle_from_dict(d)
    assert back.coefficients == remus.coefficients and back.added_mass == remus.added_mass
    d2 = back.with_coefficients({"K_nn": 1e-4, "X_udot": 0.0}).to_dict()
    assert d2["coefficients"]["K_nn"] == 1e-4 and "X_udot" not in d2["added_mass"]


# (a, b, h): cross-flow s = a + x b on stations -h..h; pivot on the hull (|a| < |b| h) in the
# first four, off it or without rotation in the rest
STRIP_CASES = [
    (0.1, 0.3, 0.8),
    (-0.05, 0.3, 0.5),
    (0.0, 0.3, 0.8),
    (0.02, -0.4, 0.665),
    (0.3, -0.1, 0.8),
    (-0.2, 0.05, 0.665),
    (0.2, 0.0, 0.8),
    (0.0, 0.0, 1.0),
]


@pytest.mark.parametrize("a,b,h", STRIP_CASES)
def test_strip_integrals_match_quadrature(a, b, h):
    """The closed form of the strip cross-flow integrals against scipy's adaptive quadrature
    (split at the pivot point, where |s| s has its kink)."""
    from scipy.integrate import quad

    from auvtui.model.dynamics import strip_integrals

    points = [-a / b] if b != 0.0 and abs(a / b) < h else None
    i0 = quad(lambda x: abs(a + x * b) * (a + x * b), -h, h, points=points, epsabs=1e-15)[0]
    i1 = quad(lambda x: x * abs(a + x * b) * (a + x * b), -h, h, points=points, epsabs=1e-15)[0]
    got0, got1 = strip_integrals(a, b, h)
    assert got0 == pytest.approx(i0, rel=1e-10, abs=1e-15)
    assert got1 == pytest.approx(i1, rel=1e-10, abs=1e-15)


def test_strip_cross_flow_regressors_in_si_and_prime(remus):
    """Y_cf, N_cf (and Z_cf, M_cf in the vertical plane, w - x q at station x) in SI with the
    hull length are U^2 times the prime regressors (v' = v / U, r' = r L / U, L' = 1): so the
    prime coefficient is force / (0.5 rho L^2 U^2 regressor'); the numpy arrays elementwise."""
    from scipy.integrate import quad

    L, U = remus.L, 1.7
    v, w, q, r = (
        np.array([0.05, -0.2]),
        np.array([-0.03, 0.01]),
        np.array([0.02, -0.1]),
        np.array([0.15, 0.1]),
    )
    si = all_regressors(U, v, w, 0.0, q, r, 0.0, 0.0, 0.0, length=L)
    prime = all_regressors(1.0, v / U, w / U, 0.0, q * L / U, r * L / U, 0.0, 0.0, 0.0, length=1.0)
    for name in ("Y_cf", "N_cf", "Z_cf", "M_cf"):
        k = TERM_BY_NAME[name].index
        np.testing.assert_allclose(si[k], U * U * prime[k], rtol=1e-12)
    # the sway force of sample 0 by quadrature over the hull: station x moves sideways at v + x r
    y = quad(lambda x: abs(v[0] + x * r[0]) * (v[0] + x * r[0]), -L / 2, L / 2, points=[-v[0] / r[0]])[0]
    n = quad(lambda x: x * abs(v[0] + x * r[0]) * (v[0] + x * r[0]), -L / 2, L / 2, points=[-v[0] / r[0]])[0]
    m = quad(lambda x: -x * abs(w[1] - x * q[1]) * (w[1] - x * q[1]), -L / 2, L / 2, points=[w[1] / q[1]])[0]
    assert si[TERM_BY_NAME["Y_cf"].index][0] == pytest.approx(y / L, rel=1e-10)
    assert si[TERM_BY_NAME["N_cf"].index][0] == pytest.approx(n / L**2, rel=1e-10)
    assert si[TERM_BY_NAME["M_cf"].index][1] == pytest.approx(m / L**2, rel=1e-10)
