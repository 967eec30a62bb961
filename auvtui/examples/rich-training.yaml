# auvtui session: a richer training set than the paper's single zigzag, so that every
# term (heave, pitch and the bow planes included) is excited. Format: README, "Session files".
version: 1
name: rich-training
description: >-
  NPS AUV II at 6 kn trained on horizontal zigzags 10/10 and 20/20 to both sides, turning
  circles at 15 and 25 deg to both sides, vertical zigzags with the stern planes both ways, a
  bow-plane vertical zigzag and a multi-step input on rudder and stern planes together;
  validated as in the paper (10/10 zigzag, 25 deg turning circle).
vehicle: npsauv2
speed_kn: 6.0
dt: 0.02
seed: 0
noise: {}

training:
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: starboard, duration_s: 80.0}
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: port, duration_s: 80.0}
  - {type: zigzag, amplitude_deg: 20.0, switch_deg: 20.0, first: starboard, duration_s: 100.0}
  - {type: zigzag, amplitude_deg: 20.0, switch_deg: 20.0, first: port, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 15.0, side: starboard, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 15.0, side: port, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 25.0, side: starboard, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 25.0, side: port, duration_s: 100.0}
  - {type: vertical_zigzag, plane: stern_plane, amplitude_deg: 15.0, switch_deg: 10.0,
     first: dive, duration_s: 80.0}
  - {type: vertical_zigzag, plane: stern_plane, amplitude_deg: 15.0, switch_deg: 10.0,
     first: rise, duration_s: 80.0}
  # The bow planes' pitch response of this vehicle reverses after about 2 s (their heave force
  # and the hull's Munk moment outweigh their own pitch moment), so only a small switch angle
  # keeps this zigzag reversing; it switches for about 35 s, then holds 20 deg to the end.
  - {type: vertical_zigzag, plane: bow_plane, amplitude_deg: 20.0, switch_deg: 0.5,
     first: dive, duration_s: 60.0}
  - {type: multistep, surfaces: [rudder, stern_plane], amplitude_deg: 10.0, levels: 2,
     hold_min_s: 2.0, hold_max_s: 6.0, seed: 7, duration_s: 120.0}

validation:
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: starboard, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 25.0, side: starboard, duration_s: 100.0}

identification:
  derivatives: central
  solver: svr-fast
  C: null
  epsilon: null
  ridge_alpha: 1.0e-6
  dofs: [Y, Z, K, M, N]
  terms: null
  share_threshold_pct: 1.0
  vif_threshold: 1000.0
  savgol_window_s: 0.5
  savgol_order: 4
