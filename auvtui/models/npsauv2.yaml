# NPS AUV II (Swimmer Delivery Vehicle data of Healey & Lienard 1993), the default vehicle.
#
# Schema: see docs/sessions.md, "Vehicle files". Coefficients are prime (SNAME / Gertler-Hagen):
# force = 0.5 rho L^(2+k) C' (product), moment = 0.5 rho L^(3+k) C' (product),
# k = number of angular rates in the product (u^2 and u^2 delta count 0).
name: npsauv2
description: >
  Torpedo-shaped 5.3 m vehicle with rudder, stern planes and bow planes. Prime (SNAME) set of
  the seed paper's 5-DOF constant-surge model, from the most complete public 6-DOF set.
sources:
  - citation: >
      A. J. Healey and D. Lienard (1993). Multivariable sliding mode control for autonomous
      diving and steering of unmanned underwater vehicles. IEEE J. Oceanic Eng. 18(3):327-339.
    role: original publication of the coefficient table
  - citation: T. I. Fossen, Marine Systems Simulator (MSS), CRAFT/AUV/models/npsauv.m (commit 736a3d1)
    role: transcription the numbers were read from (rho = 1025, mass = W/g)
notes: >
  The seed model's quadratic terms (Y_vv, Z_ww, N_rr, N_vr, M_wq, Y_vr, Y_rr) are not tabulated
  for this vehicle; MSS integrates a strip cross-flow drag instead (Cdy = 0.5, Cdz = 0.6, section
  0.53 m x 0.53 m). The values below are that strip integral in the seed's term forms, derived for
  this project: Y_vv = -Cdy h/L, Z_ww = -Cdz b/L, N_rr = -Cdy h/(32 L), N_vr = -Cdy h/(6 L),
  M_wq = -Cdz b/(6 L); a symmetric hull gives Y_vr = Y_rr = 0. Bow planes: MSS drives two bow
  planes with per-plane coefficients; this file has one bow-plane input whose coefficients are
  both planes together (Z_db = 2 x -0.013, M_db = 2 x 0.0035). Z_uu = M_uu = 0 (trim terms absent).
  K_p (roll damping) and K_pdot are extensions beyond the seed model (set them to 0 for the paper's
  exact Eq. 1-6). Products of inertia and the z_G coupling of the mass matrix are left out, as in
  the seed. Control limits: MSS saturates the planes at 20 deg; the rudder here allows 30 deg
  because the seed paper's validation turns at 25 deg. Rates are this project's choice (the
  sources give none).
units: prime
geometry:
  L: 5.3          # m
  rho: 1025.0     # kg/m^3
  g: 9.81         # m/s^2
  m_prime: 0.0713426    # mass 5443.4 kg = W/g, / (0.5 rho L^3)
  Ix_prime: 0.000950891 # 2038 kg m^2 / (0.5 rho L^5)
  Iy_prime: 0.00633943  # 13587 kg m^2
  Iz_prime: 0.00633943  # 13587 kg m^2
  h: 0.061        # m, metacentric height z_G - z_B (neutrally buoyant, W = B)
design_speed_m_s: 1.885
control_limits:
  rudder:      {max_deg: 30.0, rate_deg_s: 20.0, time_constant_s: 0.1}
  stern_plane: {max_deg: 20.0, rate_deg_s: 20.0, time_constant_s: 0.1}
  bow_plane:   {max_deg: 20.0, rate_deg_s: 20.0, time_constant_s: 0.1}
added_mass:
  Y_vdot: -5.5e-2
  Y_pdot: 1.2e-4
  Y_rdot: 1.2e-3
  Z_wdot: -2.4e-1
  Z_qdot: -6.8e-3
  K_vdot: 1.2e-4
  K_pdot: -1.0e-3   # extension: roll added inertia (not in the seed's Eq. 1)
  M_wdot: -6.8e-3
  M_qdot: -1.7e-2
  N_vdot: 1.2e-3
  N_rdot: -3.4e-3
coefficients:
  # sway, Eq. (2)
  Y_rr: 0.0
  Y_r: 3.0e-2
  Y_wp: 2.3e-1
  Y_vr: 0.0
  Y_v: -1.0e-1
  Y_vv: -5.0e-2
  Y_dr: 2.7e-2
  # heave, Eq. (3)
  Z_q: -1.4e-1
  Z_uu: 0.0
  Z_w: -3.0e-1
  Z_ww: -6.0e-2
  Z_vv: -6.8e-2
  Z_ds: -7.3e-2
  Z_db: -2.6e-2
  # roll, Eq. (4) (+ K_p extension)
  K_r: -8.4e-4
  K_v: 3.1e-3
  K_p: -1.1e-2
  # pitch, Eq. (5)
  M_q: -6.8e-2
  M_wq: -1.0e-2
  M_uu: 0.0
  M_w: 1.0e-1
  M_vv: -2.6e-2
  M_ds: -4.1e-2
  M_db: 7.0e-3
  # yaw, Eq. (6)
  N_rr: -1.56e-3
  N_r: -1.6e-2
  N_vr: -8.33e-3
  N_v: -7.4e-3
  N_dr: -1.3e-2
