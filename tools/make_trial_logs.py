"""Make the ``trial-logs`` example: canonical CSV logs of a vehicle that is *not* npsauv2.

The "trial vehicle" is NPS AUV II with several hydrodynamic coefficients changed by 20-40 %
(the changes live only in this script, like the coefficients of a real vehicle that nobody
knows). Each maneuver is flown the way a sea trial would be logged:

1. simulate the maneuver at constant speed (rudder and planes through their servos);
2. let the surge drop in turns, as a real propeller-driven AUV's does:
   u(t) = U0 (1 - k r'(t)^2) with r' = r L / U0 the run's non-dimensional yaw rate
   (up to about 10 % slower in a 20/20 zigzag, 13 % in a 20 deg turn);
3. fly the trial vehicle again on that u(t) and the logged deflections (:func:`auvtui.sim.replay.replay`);
4. log it at ``--rate`` Hz through the measurement model: the ``--noise`` preset's white
   noise on the navigation channels, and the same multiple of the typical level
   (:data:`auvtui.sim.measurement.TYPICAL`) on the channels a preset leaves clean: surge u (DVL),
   x, y, z and the surface potentiometers dr, ds, db (a real log's inputs are noisy too);
5. write canonical CSV (t,u,v,w,p,q,r,phi,theta,psi,dr,ds,db,x,y,z; SI, rad) with a fixed
   number of decimals per channel (:data:`DECIMALS`, well below the noise), and a session file that identifies the trial vehicle from
   the training logs with npsauv2 as the prior and validates on the validation logs.

    python tools/make_trial_logs.py                          # the bundled example
    python tools/make_trial_logs.py --seed 7 --perturb-seed 3 --out /tmp/other-trial

``--perturb-seed N`` (N > 0) draws another trial vehicle: each changed coefficient scaled by
a random factor of 0.6-0.8 or 1.2-1.4 instead of the fixed ones below.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from auvtui.data.record import Record  # noqa: E402
from auvtui.evaluate.ittc import fit_percent  # noqa: E402
from auvtui.model.maneuvers import MultiStep, TurningCircle, VerticalZigzag, Zigzag  # noqa: E402
from auvtui.sessions.files import load_vehicle  # noqa: E402
from auvtui.sessions.logexport import write_log_csv  # noqa: E402
from auvtui.sim.measurement import PRESET_FACTOR, TYPICAL, MeasurementModel  # noqa: E402
from auvtui.sim.replay import replay  # noqa: E402
from auvtui.sim.simulate import simulate, speed_m_s  # noqa: E402

#: the trial vehicle: npsauv2 with these coefficients scaled (20-40 % changes)
CHANGES = {
    "Y_v": 1.30,
    "Y_r": 0.70,
    "Y_dr": 0.80,
    "N_v": 1.35,
    "N_r": 0.75,
    "N_dr": 1.25,
    "K_p": 1.40,
    "Z_w": 1.20,
    "M_q": 0.80,
    "M_w": 0.75,
}
SPEED_KN = 6.0
SPEED_LOSS = 0.4  # k of u = U0 (1 - k r'^2)
SIM_DT = 0.02

TRAINING = (
    ("zigzag-20-20", Zigzag(amplitude_deg=20, switch_deg=20, first="starboard", duration_s=60)),
    ("zigzag-15-15-port", Zigzag(amplitude_deg=15, switch_deg=15, first="port", duration_s=50)),
    (
        "multistep-rudder-sternplane",
        MultiStep(
            surfaces=("rudder", "stern_plane"),
            amplitude_deg=15,
            levels=3,
            hold_min_s=2.0,
            hold_max_s=5.0,
            seed=5,
            duration_s=60,
        ),
    ),
    ("dive-zigzag-15-10", VerticalZigzag(amplitude_deg=15, switch_deg=10, first="dive", duration_s=45)),
)
VALIDATION = (
    ("zigzag-15-15", Zigzag(amplitude_deg=15, switch_deg=15, first="starboard", duration_s=50)),
    ("zigzag-20-20-port", Zigzag(amplitude_deg=20, switch_deg=20, first="port", duration_s=50)),
    ("turn-20-port", TurningCircle(rudder_deg=20, side="port", duration_s=45)),
)
#: digits after the point per channel: well below the noise, and a compact file
DECIMALS = {
    "t": 2,
    "u": 4,
    "v": 4,
    "w": 4,
    "p": 5,
    "q": 5,
    "r": 5,
    "phi": 5,
    "theta": 5,
    "psi": 5,
    "dr": 5,
    "ds": 5,
    "db": 5,
    "x": 2,
    "y": 2,
    "z": 3,
}


def trial_vehicle(perturb_seed: int = 0):
    prior = load_vehicle("npsauv2")
    if perturb_seed:
        rng = np.random.default_rng(perturb_seed)
        factors = {k: float(rng.choice([-1, 1]) * rng.uniform(0.2, 0.4) + 1.0) for k in CHANGES}
    else:
        factors = dict(CHANGES)
    coefs = {k: prior.coefficients[k] * f for k, f in factors.items()}
    return prior.with_coefficients(coefs, name="trial-vehicle"), factors


def fly(vehicle, maneuver, speed: float) -> Record:
    """Steps 1-3: the trial vehicle on the maneuver, with surge lost in turns."""
    run = Record.from_sim(simulate(vehicle, maneuver, speed, SIM_DT))
    r_prime = run["r"] * vehicle.L / speed
    u = speed * (1.0 - SPEED_LOSS * r_prime**2)
    return replay(vehicle, replace(run, u=u), label=maneuver.label())


#: channels no preset makes noisy; a trial log has them noisy at the preset's multiple
INPUT_AND_POSITION = ("u", "x", "y", "z", "dr", "ds", "db")


def log(record: Record, model: MeasurementModel, seed: int) -> Record:
    """Step 4: what the sensors write."""
    chans = {"u": record.u}
    for name in ("v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi", "dr", "ds", "db"):
        chans[name] = record[name]
    t, out = model.apply(record.t, chans, record.dt, seed)
    states = np.column_stack(
        [out[c] for c in ("v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi")]
    )
    defl = np.column_stack([out[c] for c in ("dr", "ds", "db")])
    return Record(
        label=record.label,
        t=t,
        dt=float(t[1] - t[0]),
        u=out["u"],
        states=states,
        deflections=defl,
        L=record.L,
        vehicle=record.vehicle,
        source="trial",
        present=frozenset(
            {"t", "u", "v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi", "dr", "ds", "db"}
        ),
    )


SESSION = """\
# auvtui session: identify a vehicle from measured trial logs (docs/logs.md, "From a CSV log to an
# identified model"). The logs were made by tools/make_trial_logs.py from a vehicle that is not
# npsauv2; npsauv2 is only the prior: geometry, mass, added mass and the starting coefficients.
version: 1
name: trial-logs
description: >-
  Identification from {n_train} canonical CSV trial logs ({rate:g} Hz, '{noise}' sensor noise,
  surge dropping in turns) of an NPS-AUV-II-like vehicle whose coefficients are not npsauv2's;
  npsauv2 is the prior. Validated on {n_val} further logs: the identified and the prior model
  are flown on each log's own surge and deflections and compared with the measurement.
vehicle: npsauv2
speed_kn: {speed_kn:g}
dt: 0.02

training:
{training}
validation:
{validation}
identification:
  derivatives: savgol
  savgol_window_s: 1.5
  savgol_order: 3
  solver: svr-fast
  dofs: [Y, Z, K, M, N]
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--out",
        type=Path,
        default=ROOT / "auvtui" / "examples",
        help="folder for the session file; the logs go to OUT/NAME/ (default: the bundled examples)",
    )
    ap.add_argument("--name", default="trial-logs", help="session and log-folder name")
    ap.add_argument("--noise", default="medium", help="measurement preset (none, low, medium, high)")
    ap.add_argument("--rate", type=float, default=20.0, help="logging rate, Hz")
    ap.add_argument("--seed", type=int, default=2026, help="noise seed")
    ap.add_argument(
        "--perturb-seed", type=int, default=0, help="0: the fixed trial vehicle; N > 0: another random one"
    )
    args = ap.parse_args(argv)

    vehicle, factors = trial_vehicle(args.perturb_seed)
    speed = speed_m_s(SPEED_KN)
    factor = PRESET_FACTOR[args.noise]
    model = MeasurementModel(
        preset=args.noise, rate_hz=args.rate, noise={c: factor * TYPICAL[c] for c in INPUT_AND_POSITION}
    )
    folder = args.out / args.name
    folder.mkdir(parents=True, exist_ok=True)
    lines: dict[str, list[str]] = {"training": [], "validation": []}
    total = 0
    seed = args.seed
    for group, items in (("training", TRAINING), ("validation", VALIDATION)):
        for slug, maneuver in items:
            true_run = fly(vehicle, maneuver, speed)
            rec = log(true_run, model, seed)
            seed += 1
            path = folder / f"{slug}.csv"
            header = (
                f"trial log '{maneuver.label()}', {args.rate:g} Hz, sensor noise '{args.noise}' "
                "(tools/make_trial_logs.py)\nSI units, angles in rad"
            )
            write_log_csv(path, rec, header=header, decimals=DECIMALS)
            total += path.stat().st_size
            u = rec.u
            lines[group].append(f"  - {{type: log, file: {args.name}/{slug}.csv, label: {maneuver.label()}}}")
            # the noise ceiling: the trial vehicle's own run against what its sensors logged
            ceiling = {
                c: fit_percent(rec[c], np.interp(rec.t, true_run.t, true_run[c])) for c in ("psi", "r")
            }
            print(
                f"{path.relative_to(args.out)}: {rec.n} samples, {rec.duration:.0f} s, surge "
                f"{u.min():.2f}-{u.max():.2f} m/s, {path.stat().st_size / 1024:.0f} kB; fit of the "
                f"true model psi {ceiling['psi']:.2f} %, r {ceiling['r']:.2f} %"
            )
    text = SESSION.format(
        n_train=len(TRAINING),
        n_val=len(VALIDATION),
        rate=args.rate,
        noise=args.noise,
        speed_kn=SPEED_KN,
        training="\n".join(lines["training"]),
        validation="\n".join(lines["validation"]),
    )
    (args.out / f"{args.name}.yaml").write_text(text)
    print(f"{args.name}.yaml; logs {total / 1024:.0f} kB in all")
    print(
        "trial vehicle (prime, x1e5): "
        + ", ".join(
            f"{k} {vehicle.coefficients[k] * 1e5:.1f} ({100 * (f - 1):+.0f} %)" for k, f in factors.items()
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
