# auvtui session: the seed paper's experiment (this is auvtui's built-in default session).
# Format: see docs/sessions.md. Every key is written out; all but `version` are optional.
version: 1
name: paper-experiment
description: >-
  The seed paper's experiment: NPS AUV II at 6 kn, identified from one 20/20 zigzag and
  validated on a 10/10 zigzag and a 25 deg turning circle; automatic derivatives (central
  differences on noise-free runs, Savitzky-Golay on measured data) and least squares.
vehicle: npsauv2          # bundled vehicle name, or a path relative to this file
speed_kn: 6.0             # or speed_m_s (exactly one of the two)
dt: 0.02                  # s, 0 < dt <= 0.05
seed: 0                   # noise seed (multistep inputs have their own seeds)
measurement: {preset: none}  # what the sensors log (training runs only): docs/measurement.md

training:
  - {type: zigzag, amplitude_deg: 20.0, switch_deg: 20.0, first: starboard, executes: 0,
     start_s: 2.0, duration_s: 100.0}

validation:
  - {type: zigzag, amplitude_deg: 10.0, switch_deg: 10.0, first: starboard, executes: 0,
     start_s: 2.0, duration_s: 100.0}
  - {type: turning_circle, rudder_deg: 25.0, side: starboard, start_s: 2.0, duration_s: 100.0}

identification:
  derivatives: auto       # auto | paper | central | savgol | measured (auto: docs/measurement.md)
  solver: ols             # svr | svr-fast | ols | ridge | huber (ols: docs/measurement.md, "Noise and outliers")
  C: null                 # null = the solver's scale-free default
  epsilon: null           # null = default (relative to the target's std)
  ridge_alpha: 1.0e-6     # ridge only
  dofs: [Y, Z, K, M, N]
  terms: null             # null = every term of those DOFs
  share_threshold_pct: 1.0
  vif_threshold: 1000.0
  savgol_window_s: null   # savgol only; null = from the sample interval (docs/measurement.md)
  savgol_order: 3         # savgol only
  despike: auto           # Hampel pre-filter: auto (measured data only) | on | off
  despike_window: 7       # samples
  despike_threshold: 3.0  # scaled MADs
