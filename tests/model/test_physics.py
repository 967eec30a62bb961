"""The model's physics against textbook formulas typed into the test, not computed by
the code under test.

* rigid-body Coriolis and centripetal forces: Fossen's C_RB(nu) nu, from the
  Lagrangian parametrisation of C_RB (Fossen 2011, Thm 3.2; MSS ``m2c``) and, as a
  second form, the component equations of Fossen's 6-DOF rigid-body model;
* the Eq. (1) mass matrix of npsauv2 typed in from its vehicle table;
* hydrostatic restoring forces at a rolled and pitched attitude from Fossen's g(eta).

``tools/mutation_check.py`` reintroduces known sign and placement errors and checks
that these tests fail.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from auvtui.model.dynamics import N_TERMS, KernelParams, rates_many, rigid_body_restoring
from auvtui.model.vehicle import kernel_params, mass_matrix_prime, mass_matrix_si
from auvtui.sessions.files import load_vehicle, models_dir


def S(a):
    """Fossen's skew-symmetric matrix: S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def M_RB(m, Ix, Iy, Iz, z_G=0.0):
    """Fossen's 6x6 rigid-body mass matrix about the body origin, r_G = (0, 0, z_G),
    principal inertias about the origin."""
    rg = np.array([0.0, 0.0, z_G])
    M = np.zeros((6, 6))
    M[:3, :3] = m * np.eye(3)
    M[:3, 3:] = -m * S(rg)
    M[3:, :3] = m * S(rg)
    M[3:, 3:] = np.diag([Ix, Iy, Iz])
    return M


def C_RB(M, nu):
    """C_RB(nu) of Fossen 2011 Thm 3.2 (velocity-independent M_RB parametrisation)."""
    nu1, nu2 = nu[:3], nu[3:]
    a1 = M[:3, :3] @ nu1 + M[:3, 3:] @ nu2
    a2 = M[3:, :3] @ nu1 + M[3:, 3:] @ nu2
    C = np.zeros((6, 6))
    C[:3, 3:] = -S(a1)
    C[3:, :3] = -S(a1)
    C[3:, 3:] = -S(a2)
    return C


def fossen_components(m, Ix, Iy, Iz, nu, z_G=0.0):
    """The velocity terms of Fossen's rigid-body equations (x_G = y_G = 0, principal
    axes), Y, Z, K, M, N rows, as they stand on the left-hand side."""
    u, v, w, p, q, r = nu
    zg = z_G
    return np.array(
        [
            m * (-w * p + u * r + zg * q * r),  # Y
            m * (-u * q + v * p - zg * (p * p + q * q)),  # Z
            (Iz - Iy) * q * r - m * zg * (-w * p + u * r),  # K
            (Ix - Iz) * r * p + m * zg * (-v * r + w * q),  # M
            (Iy - Ix) * p * q,  # N
        ]
    )


# models/npsauv2.yaml: m' = 0.0713426, Ix' = 0.000950891, Iy' = Iz' = 0.00633943;
# Y_vdot = -5.5e-2, Y_pdot = 1.2e-4, Y_rdot = 1.2e-3, Z_wdot = -2.4e-1, Z_qdot = -6.8e-3,
# K_vdot = 1.2e-4, K_pdot = -1.0e-3, M_wdot = -6.8e-3, M_qdot = -1.7e-2, N_vdot = 1.2e-3,
# N_rdot = -3.4e-3. Rows Y, Z, K, M, N; columns v_dot, w_dot, p_dot, q_dot, r_dot.
NPS_M_PRIME = np.array(
    [
        [0.0713426 + 0.055, 0.0, -1.2e-4, 0.0, -1.2e-3],
        [0.0, 0.0713426 + 0.24, 0.0, 6.8e-3, 0.0],
        [-1.2e-4, 0.0, 0.000950891 + 1.0e-3, 0.0, 0.0],
        [0.0, 6.8e-3, 0.0, 0.00633943 + 1.7e-2, 0.0],
        [-1.2e-3, 0.0, 0.0, 0.0, 0.00633943 + 3.4e-3],
    ]
)
NPS_SI_POWER = np.array([[3, 3, 4, 4, 4], [3, 3, 4, 4, 4], [4, 4, 5, 5, 5], [4, 4, 5, 5, 5], [4, 4, 5, 5, 5]])

# three non-trivial states (u, v, w, p, q, r), SI
STATES = [
    (2.0, 0.3, -0.2, 0.05, -0.04, 0.12),
    (1.5, -0.4, 0.25, -0.1, 0.08, -0.2),
    (3.1, 0.05, 0.6, 0.3, 0.2, 0.07),
]
# a rigid body with three different inertias (so no product of rates drops out)
BODY = dict(m=5443.4, Ix=2038.0, Iy=13587.0, Iz=11000.0)


@pytest.mark.parametrize("z_G", [0.0, 0.08])
@pytest.mark.parametrize("nu", STATES)
def test_rigid_body_forces_are_fossens_C_RB_nu(nu, z_G):
    nu = np.array(nu)
    m, Ix, Iy, Iz = BODY["m"], BODY["Ix"], BODY["Iy"], BODY["Iz"]
    expected = -(C_RB(M_RB(m, Ix, Iy, Iz, z_G), nu) @ nu)[1:]  # moved to the right-hand side
    # the two textbook forms agree with each other
    np.testing.assert_allclose(-fossen_components(m, Ix, Iy, Iz, nu, z_G), expected, rtol=1e-12)
    u, v, w, p, q, r = nu
    got = rigid_body_restoring(u, v, w, p, q, r, 0.0, 0.0, m, Ix, Iy, Iz, 1234.0, m * z_G)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_z_G_terms_by_hand():
    # one state, the z_G terms of Fossen's rigid-body equations worked out by hand:
    # m z_G = 100 kg m, (u, v, w, p, q, r) = (2, 0.3, -0.2, 0.05, -0.04, 0.12)
    # Y: -m z_G q r = -100 (-0.04)(0.12) = 0.48; Z: m z_G (p^2 + q^2) = 100 (0.0025 + 0.0016) = 0.41
    # K: m z_G (u r - w p) = 100 (0.24 + 0.01) = 25; M: m z_G (v r - w q) = 100 (0.036 - 0.008) = 2.8
    nu = (2.0, 0.3, -0.2, 0.05, -0.04, 0.12)
    base = np.array(rigid_body_restoring(*nu, 0.0, 0.0, 1000.0, 10.0, 20.0, 30.0, 0.0, 0.0))
    with_zg = np.array(rigid_body_restoring(*nu, 0.0, 0.0, 1000.0, 10.0, 20.0, 30.0, 0.0, 100.0))
    np.testing.assert_allclose(with_zg - base, [0.48, 0.41, 25.0, 2.8, 0.0], rtol=1e-12, atol=1e-12)


def test_npsauv2_mass_matrix_of_eq_1_from_its_table():
    typed = NPS_M_PRIME
    nps = load_vehicle("npsauv2")
    np.testing.assert_allclose(mass_matrix_prime(nps), typed, rtol=1e-12, atol=1e-15)
    # SI: force rows x 0.5 rho L^3 (linear acceleration) or L^4 (angular), moment rows
    # x L^4 (linear) or L^5 (angular); rho = 1025, L = 5.3
    half_rho = 0.5 * 1025.0
    typed_si = typed * half_rho * 5.3**NPS_SI_POWER
    np.testing.assert_allclose(mass_matrix_si(nps), typed_si, rtol=1e-12)
    np.testing.assert_allclose(kernel_params(nps, 3.0).minv @ typed_si, np.eye(5), atol=1e-9)


def _with_z_G(tmp_path, z_G):
    text = (Path(models_dir()) / "npsauv2.yaml").read_text()
    assert text.count("  h: 0.061") == 1
    path = tmp_path / "nps-zg.yaml"
    path.write_text(text.replace("  h: 0.061", f"  h: 0.061\n  z_G: {z_G}"))
    return load_vehicle(str(path))


def test_z_G_in_the_mass_matrix(tmp_path):
    # Fossen's M_RB with r_G = (0, 0, z_G): -m z_G at (Y, p_dot) and (K, v_dot); in prime
    # m' z_G / L = 0.0713426 x 0.05 / 5.3
    nps = _with_z_G(tmp_path, 0.05)
    assert nps.z_G == 0.05
    typed = NPS_M_PRIME.copy()
    typed[0, 2] -= 0.0713426 * 0.05 / 5.3
    typed[2, 0] -= 0.0713426 * 0.05 / 5.3
    np.testing.assert_allclose(mass_matrix_prime(nps), typed, rtol=1e-12, atol=1e-15)
    typed_si = typed * 0.5 * 1025.0 * 5.3**NPS_SI_POWER
    np.testing.assert_allclose(mass_matrix_si(nps), typed_si, rtol=1e-12)
    # a file without z_G is the paper's body (z_G = 0) and a saved one keeps it
    assert load_vehicle("npsauv2").z_G == 0.0
    assert "z_G" not in load_vehicle("npsauv2").to_dict()["geometry"]
    assert nps.to_dict()["geometry"]["z_G"] == 0.05


ATTITUDES = [(math.radians(20.0), math.radians(10.0)), (math.radians(-35.0), math.radians(-25.0))]


@pytest.mark.parametrize("phi, theta", ATTITUDES)
def test_restoring_forces_at_a_rolled_and_pitched_attitude(phi, theta):
    # Fossen's g(eta) for W = B, r_G = (0, 0, z_G), r_B = (0, 0, z_B), moved to the right-hand
    # side: K = -(z_G W - z_B B) cos(theta) sin(phi), M = -(z_G W - z_B B) sin(theta), no force
    W = 5443.4 * 9.81
    z_G, z_B = 0.061, 0.0
    K = -(z_G * W - z_B * W) * math.cos(theta) * math.sin(phi)
    M = -(z_G * W - z_B * W) * math.sin(theta)
    if phi == ATTITUDES[0][0]:
        # by hand: W h = 3257.4 N m; cos 10 sin 20 = 0.336824; sin 10 = 0.173648
        assert pytest.approx(-3257.37 * 0.336824, rel=1e-5) == K
        assert pytest.approx(-3257.37 * 0.173648, rel=1e-5) == M
    m, Ix, Iy, Iz = BODY["m"], BODY["Ix"], BODY["Iy"], BODY["Iz"]
    got = rigid_body_restoring(
        0.0, 0.0, 0.0, 0.0, 0.0, 0.0, phi, theta, m, Ix, Iy, Iz, m * 9.81 * (z_G - z_B), m * z_G
    )
    np.testing.assert_allclose(got, [0.0, 0.0, K, M, 0.0], rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("z_G", [0.0, 0.05])
@pytest.mark.parametrize("nu", STATES)
def test_accelerations_solve_eq_1_with_the_textbook_terms(nu, z_G, tmp_path):
    """The whole right-hand side with every hydrodynamic coefficient 0: the typed mass
    matrix times the model's accelerations equals C_RB nu and g(eta) moved right."""
    nps = _with_z_G(tmp_path, z_G)
    u, v, w, p, q, r = nu
    phi, theta = math.radians(12.0), math.radians(-8.0)
    params = kernel_params(nps, u)
    bare = KernelParams(np.zeros((5, N_TERMS)), params.minv, params.phys, params.servo)
    state = np.zeros(14)
    state[[0, 1, 2, 3, 4, 8, 9]] = v, w, p, q, r, phi, theta
    acc = rates_many(state[None, :], np.zeros((1, 3)), bare)[0, :5]
    s3, s5 = 0.5 * 1025.0 * 5.3**3, 0.5 * 1025.0 * 5.3**5
    m, Ix, Iy, Iz = 0.0713426 * s3, 0.000950891 * s5, 0.00633943 * s5, 0.00633943 * s5
    nu6 = np.array(nu)
    forces = -(C_RB(M_RB(m, Ix, Iy, Iz, z_G), nu6) @ nu6)[1:]
    W = m * 9.81
    forces[2] += -W * 0.061 * math.cos(theta) * math.sin(phi)
    forces[3] += -W * 0.061 * math.sin(theta)
    typed = NPS_M_PRIME.copy()
    typed[0, 2] -= 0.0713426 * z_G / 5.3
    typed[2, 0] -= 0.0713426 * z_G / 5.3
    typed_si = typed * 0.5 * 1025.0 * 5.3**NPS_SI_POWER
    np.testing.assert_allclose(typed_si @ acc, forces, rtol=1e-9)


def test_identification_moves_the_z_G_terms_to_the_left(tmp_path):
    """Eq. (7) with z_G: a run of a vehicle whose centre of gravity is 0.15 m below the
    origin identifies every excited coefficient exactly when the targets know z_G, and
    not when they leave it out (so the z_G terms really are on the left)."""
    from auvtui.ident.identify import IdentifyOptions, identify
    from auvtui.model.maneuvers import Zigzag
    from auvtui.sim.simulate import simulate, speed_m_s

    heavy = _with_z_G(tmp_path, 0.15)
    runs = [simulate(heavy, Zigzag(amplitude_deg=20, duration_s=60), speed_m_s(6.0), 0.02)]
    options = IdentifyOptions(derivatives="measured", solver="ols", dofs=("Y", "K", "N"))

    def worst(vehicle):
        res = identify(runs, vehicle, options, reference=heavy)
        return max(
            abs(c.error_pct) for c in res.coefficients.values() if c.excited and c.reference and c.dof == "K"
        )

    assert worst(heavy) < 1e-4  # 1e-6 relative: the model of the data
    assert worst(load_vehicle("npsauv2")) > 1.0  # without z_G the roll equation is off


@pytest.mark.parametrize("z_G", [0.0, 0.08])
@pytest.mark.parametrize("nu", STATES)
def test_surge_rigid_body_terms_are_row_X_of_fossens_C_RB_nu(nu, z_G):
    from auvtui.model.dynamics import surge_rigid_body

    nu = np.array(nu)
    m, Ix, Iy, Iz = BODY["m"], BODY["Ix"], BODY["Iy"], BODY["Iz"]
    expected = -(C_RB(M_RB(m, Ix, Iy, Iz, z_G), nu) @ nu)[0]
    assert surge_rigid_body(*nu, m, m * z_G) == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("nu", STATES)
def test_six_dof_accelerations_solve_fossens_equations(nu, tmp_path):
    """The 6-DOF right-hand side with every hydrodynamic coefficient 0: Fossen's M_RB
    (reordered Y Z K M N X) plus the typed added mass (X_udot = -7.6e-3, NPS AUV II's) times
    the accelerations equals C_RB nu and g(eta) moved right, in all six rows."""
    from auvtui.model.dynamics import accelerations6

    z_G = 0.05
    nps = _with_z_G(tmp_path, z_G).with_coefficients({"X_udot": -7.6e-3})
    params = kernel_params(nps, 1.0)
    u, v, w, p, q, r = nu
    phi, theta = math.radians(12.0), math.radians(-8.0)
    C = np.zeros((6, N_TERMS))
    ph = params.phys
    acc = np.array(
        accelerations6(
            v, w, p, q, r, phi, theta, 0.0, 0.0, 0.0, u, 0.0, C, params.minv6, *ph[1:6], ph[7], ph[8], ph[6]
        )
    )
    s3, s4, s5 = (0.5 * 1025.0 * 5.3**k for k in (3, 4, 5))
    m, Ix, Iy, Iz = 0.0713426 * s3, 0.000950891 * s5, 0.00633943 * s5, 0.00633943 * s5
    nu6 = np.array(nu)
    forces6 = -(C_RB(M_RB(m, Ix, Iy, Iz, z_G), nu6) @ nu6)  # X Y Z K M N
    W = m * 9.81
    forces6[3] += -W * 0.061 * math.cos(theta) * math.sin(phi)
    forces6[4] += -W * 0.061 * math.sin(theta)
    order = [1, 2, 3, 4, 5, 0]  # Y Z K M N X, as the model's rows and columns
    M6 = M_RB(m, Ix, Iy, Iz, z_G)[np.ix_(order, order)]
    added = -(NPS_M_PRIME - np.diag([0.0713426, 0.0713426, 0.000950891, 0.00633943, 0.00633943]))
    M6[:5, :5] -= added * 0.5 * 1025.0 * 5.3**NPS_SI_POWER
    M6[5, 5] += 7.6e-3 * s3
    np.testing.assert_allclose(M6 @ acc, forces6[order], rtol=1e-9, atol=1e-9 * s4)


@pytest.mark.parametrize("phi, theta, psi", [(0.5, 0.3, 2.0), (-0.2, -0.6, -1.1)])
def test_kinematics_are_the_rotation_and_euler_rate_matrices(phi, theta, psi):
    # Fossen Eq. 2.18 and 2.29 built as matrices (R = Rz(psi) Ry(theta) Rx(phi), T(phi, theta))
    # and applied to a body velocity; attitude_rates is the same without x_dot and y_dot
    from auvtui.model.dynamics import attitude_rates, kinematics

    u, v, w, p, q, r = 1.5, 0.2, -0.1, 0.03, -0.05, 0.08
    cf, sf, ct, st, cp, sp = (
        math.cos(phi),
        math.sin(phi),
        math.cos(theta),
        math.sin(theta),
        math.cos(psi),
        math.sin(psi),
    )
    Rz = np.array([[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]])
    T = np.array([[1.0, sf * st / ct, cf * st / ct], [0.0, cf, -sf], [0.0, sf / ct, cf / ct]])
    expect = np.concatenate([Rz @ Ry @ Rx @ [u, v, w], T @ [p, q, r]])
    got = kinematics(u, v, w, p, q, r, phi, theta, psi)
    np.testing.assert_allclose(got, expect, rtol=1e-13, atol=1e-15)
    trig = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta))
    assert attitude_rates(u, v, w, p, q, r, *trig) == got[2:]
