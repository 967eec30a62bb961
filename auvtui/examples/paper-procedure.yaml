# auvtui session: the seed paper's own identification procedure, step by step.
# Format: see docs/sessions.md.
version: 1
name: paper-procedure
description: >-
  The paper's procedure as published: one 20/20 zigzag of NPS AUV II at 6 kn logged every
  0.05 s, accelerations by forward differences of the logged velocities ('paper'), and an
  epsilon-SVR with a linear kernel solved by SMO (scikit-learn libsvm, 'svr') for each of the
  Y, Z, K, M, N equations; the identified model is then checked on a 10/10 zigzag and a
  25 deg turning circle.
vehicle: npsauv2
speed_kn: 6.0
dt: 0.05                  # the paper gives no sampling interval; 20 Hz is assumed
seed: 0
measurement: {preset: none}

training:
  - {type: zigzag, amplitude_deg: 20.0, switch_deg: 20.0, first: starboard, duration_s: 100.0}

validation:
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: starboard, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 25.0, side: starboard, duration_s: 100.0}

identification:
  derivatives: paper      # forward difference, as in the paper
  solver: svr             # libsvm SMO, as in the paper
  C: null
  epsilon: null
  ridge_alpha: 1.0e-6
  dofs: [Y, Z, K, M, N]
  terms: null
  share_threshold_pct: 1.0
  vif_threshold: 1000.0
  savgol_window_s: 0.5
  savgol_order: 4
  despike: auto
  despike_window: 7
  despike_threshold: 3.0
