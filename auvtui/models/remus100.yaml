# REMUS 100 (Prestero 2001), stored in SI exactly as published; the loader converts every value
# to prime with 0.5 rho L^n (n as in docs/sessions.md, "Vehicle files") and the tests check the result.
name: remus100
description: >
  1.33 m, 0.191 m diameter torpedo AUV with cruciform tail fins (rudder pair, stern-plane pair).
  Semi-empirical coefficients of Prestero's MSc thesis, checked against sea trials.
sources:
  - citation: >
      T. Prestero (2001). Verification of a six-degree of freedom simulation model for the REMUS
      autonomous underwater vehicle. MSc thesis, MIT / WHOI. Tables 4.x and Appendix C.
    role: original publication
  - citation: W. Ariza Ramirez, REMUS.m, github.com/ArizaWilmerUTAS/Path-Following (commit 7fc6641)
    role: transcription (combined coefficients)
  - citation: GTRI SCRIMMAGE UUV6DOF parameters (commit 7d3c350)
    role: cross-check of mass, inertia and added mass
notes: >
  Y_vv uses -131 kg/m (the thesis prints -1310 but gives Z_ww = -131 for an axisymmetric hull; a
  cross-flow estimate gives about -125). K_pp (quadratic roll damping) and M_qq (quadratic pitch damping) are kept as extension terms.
  K_p is this project's choice, not a published value: without any linear roll damping the
  roll mode (Ix small, m g h = 5.9 N m) is undamped and a combined steering-and-diving input
  capsizes the model; K_p = -2 zeta sqrt(m g h (Ix - K_pdot)) / u with zeta = 0.3 at the design
  speed. Terms outside the seed model are left out: K_prop, M_ww, N_vv, Z_qq and the p-couplings other than Y_wp; the surge equation (Prestero's X terms and his constant thrust as X_T) is given for 6-DOF sessions. W = 299 N, B = 306 N in the thesis;
  the seed model assumes W = B and this file does too. With K_v = K_r = 0, Iy = Iz and no roll
  damping, roll is never excited (the seed's K equation is degenerate for REMUS). Fin limits of
  20 deg follow MSS remus100.m; rates and time constants are this project's choice.
units: SI
geometry:
  L: 1.33        # m
  rho: 1030.0
  g: 9.81
  mass: 30.48    # kg
  Ix: 0.177      # kg m^2
  Iy: 3.45
  Iz: 3.45
  h: 0.0196      # m, z_G - z_B
design_speed_m_s: 1.54
control_limits:
  rudder:      {max_deg: 20.0, rate_deg_s: 30.0, time_constant_s: 0.05}
  stern_plane: {max_deg: 20.0, rate_deg_s: 30.0, time_constant_s: 0.05}
  bow_plane:   {max_deg: 0.0, rate_deg_s: 30.0, time_constant_s: 0.05}   # no bow planes
added_mass:      # kg, kg m/rad, kg m^2/rad
  X_udot: -0.93  # the surge equation's (identification.model: 6dof)
  Y_vdot: -35.5
  Y_rdot: 1.93
  Z_wdot: -35.5
  Z_qdot: -1.93
  K_pdot: -0.0704
  M_wdot: -1.93
  M_qdot: -4.88
  N_vdot: 1.93
  N_rdot: -4.88
coefficients:
  Y_v: -28.6     # kg/m (Prestero Y_uv)
  Y_r: 5.22      # kg/rad (Y_ur)
  Y_vv: -131.0   # kg/m, v|v| (corrected, see notes)
  Y_rr: 0.632    # kg m/rad^2
  Y_wp: 35.5     # kg/rad
  Y_dr: 9.64     # kg/(m rad) (Y_uudr)
  Z_w: -28.6
  Z_q: -5.22
  Z_ww: -131.0
  Z_ds: -9.64
  M_w: 24.0      # kg (M_uw)
  M_q: -2.0      # kg m/rad (M_uq)
  M_ds: -6.15    # kg/rad (M_uuds)
  N_v: -24.0
  N_r: -2.0
  N_rr: -94.0
  N_dr: -6.15
  K_pp: -0.130   # kg m^2/rad^2, p|p| (extension term: the seed model has no roll damping)
  M_qq: -188.0   # kg m^2/rad^2, q|q| (extension term)
  K_p: -0.469    # kg m, u p: NOT from Prestero, see notes (roll damping ratio 0.3 at 1.54 m/s)
  # the surge equation (used with identification.model: 6dof only; Prestero's values)
  X_uu: -1.62    # kg/m, u|u|
  X_wq: -35.5    # kg/rad
  X_qq: -1.93    # kg m/rad
  X_vr: 35.5     # kg/rad
  X_rr: -1.93    # kg m/rad
  X_T: 0.2959    # kg/m: Prestero's constant thrust X_prop = 3.86 N over g L (regressor g L)
