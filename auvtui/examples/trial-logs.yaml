# auvtui session: identify a vehicle from measured trial logs (docs/logs.md, "From a CSV log to an
# identified model"). The logs were made by tools/make_trial_logs.py from a vehicle that is not
# npsauv2; npsauv2 is only the prior: geometry, mass, added mass and the starting coefficients.
version: 1
name: trial-logs
description: >-
  Identification from 4 canonical CSV trial logs (20 Hz, 'medium' sensor noise,
  surge dropping in turns) of an NPS-AUV-II-like vehicle whose coefficients are not npsauv2's;
  npsauv2 is the prior. Validated on 3 further logs: the identified and the prior model
  are flown on each log's own surge and deflections and compared with the measurement.
vehicle: npsauv2
speed_kn: 6
dt: 0.02

training:
  - {type: log, file: trial-logs/zigzag-20-20.csv, label: zigzag 20/20 stbd}
  - {type: log, file: trial-logs/zigzag-15-15-port.csv, label: zigzag 15/15 port}
  - {type: log, file: trial-logs/multistep-rudder-sternplane.csv, label: multistep rudder+stern 15 deg seed 5}
  - {type: log, file: trial-logs/dive-zigzag-15-10.csv, label: vertical zigzag 15/10 dive}
validation:
  - {type: log, file: trial-logs/zigzag-15-15.csv, label: zigzag 15/15 stbd}
  - {type: log, file: trial-logs/zigzag-20-20-port.csv, label: zigzag 20/20 port}
  - {type: log, file: trial-logs/turn-20-port.csv, label: turn 20 deg port}
identification:
  derivatives: savgol
  savgol_window_s: 1.5
  savgol_order: 3
  solver: svr-fast
  dofs: [Y, Z, K, M, N]
