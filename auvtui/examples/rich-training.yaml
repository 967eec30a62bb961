# auvtui session: a richer training set than the paper's single zigzag, so that every
# term (heave, pitch and the bow planes included) is excited. Format: docs/sessions.md.
version: 1
name: rich-training
description: >-
  NPS AUV II at 6 kn trained on horizontal zigzags (20/20 starboard, 10/10 port), turning circles
  (25 deg starboard, 15 deg port), vertical zigzags 20/15 with the stern planes both ways, a
  three-level multi-step input on the bow planes and two fast binary multi-step inputs on rudder
  and stern planes together (combined steering and diving: they excite the w p coupling);
  validated as in the paper (10/10 zigzag, 25 deg turning circle). The force-share threshold is
  0.5 %: Z_ww (w V) carries only about 0.55 % of the heave force in every maneuver the 20 deg
  plane limit allows (measured with vertical zigzags up to 20/35 and with stern and bow planes
  driven together), while noise-free data still pins it to 0.05 %.
vehicle: npsauv2
speed_kn: 6.0
dt: 0.02
seed: 0
measurement: {preset: none}

training:
  - {type: zigzag, amplitude_deg: 20.0, switch_deg: 20.0, first: starboard, duration_s: 100.0}
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: port, duration_s: 80.0}
  - {type: turning_circle, rudder_deg: 25.0, side: starboard, duration_s: 60.0}
  - {type: turning_circle, rudder_deg: 15.0, side: port, duration_s: 60.0}
  - {type: vertical_zigzag, plane: stern_plane, amplitude_deg: 20.0, switch_deg: 15.0,
     first: dive, duration_s: 80.0}
  - {type: vertical_zigzag, plane: stern_plane, amplitude_deg: 20.0, switch_deg: 15.0,
     first: rise, duration_s: 80.0}
  # The bow planes' pitch response of this vehicle reverses after about 2 s (their heave force
  # and the hull's Munk moment outweigh their own pitch moment), so a bow-plane zigzag would
  # stop reversing; a seeded multi-step input on the bow planes excites them instead.
  - {type: multistep, surfaces: [bow_plane], amplitude_deg: 15.0, levels: 3,
     hold_min_s: 1.5, hold_max_s: 4.0, seed: 3, duration_s: 60.0}
  - {type: multistep, surfaces: [rudder, stern_plane], amplitude_deg: 20.0, levels: 2,
     hold_min_s: 0.5, hold_max_s: 1.5, seed: 11, duration_s: 120.0}
  - {type: multistep, surfaces: [rudder, stern_plane], amplitude_deg: 20.0, levels: 2,
     hold_min_s: 0.5, hold_max_s: 1.5, seed: 12, duration_s: 120.0}

validation:
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: starboard, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 25.0, side: starboard, duration_s: 100.0}

identification:
  derivatives: auto
  solver: ols
  C: null
  epsilon: null
  ridge_alpha: 1.0e-6
  dofs: [Y, Z, K, M, N]
  terms: null
  share_threshold_pct: 0.5      # see the description
  vif_threshold: 1000.0
  savgol_window_s: null
  savgol_order: 3
  despike: auto
  despike_window: 7
  despike_threshold: 3.0
