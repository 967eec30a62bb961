"""How much of a multi-rate bag's difference from its CSV twin is the DVL's missing samples?

Run: python benchmarks/bench_dvl_phases.py [--foreign DIR] [--phases 0 1 2 3 4]

A bag with a 10 Hz DVL keeps one of the 50 Hz CSV's DVL samples in five; which one is chance.
For each phase k this writes every noisy CSV run of DIR (``tools/make_foreign_logs.py``; default
/work/foreign/pvs-remus100) as a ROS 2 bag (Imu 50 Hz, Odometry 10 Hz, JointState 25 Hz,
ENU/FLU; no noise added: the CSV's noisy samples) starting at the CSV's k-th sample, so that
the odometry holds samples k, k + 5, ... of the CSV, identifies the bag session of
bench_foreign_logs.py and prints the bag's fit % against the CSV's (the CSV identified once):
per channel the median and largest |difference| over the validation logs and the signed
difference on the log of the largest. The IMU and the fins are the CSV's own samples in every
phase (k of them dropped at the start); phase 0 is the bag of make_foreign_logs.py. The spread
over the phases is what the DVL's missing information alone does; no grid or weighting can
take it away.

Each phase runs about a minute on the two shared cores; the figures depend on no timing.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "tests"))

from bench_foreign_logs import sessions  # noqa: E402
from logs_helpers import write_ros_bag  # noqa: E402

from auvtui.pipeline import run_session  # noqa: E402
from auvtui.sessions.files import load_session  # noqa: E402

CHANNELS = ("psi", "r", "v", "p", "track")


def read_csv(path: Path, skip: int) -> dict[str, np.ndarray]:
    """The canonical CSV's columns from row ``skip`` on, time from 0."""
    lines = [line for line in path.read_text().splitlines() if line and not line.startswith("#")]
    names = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",")
    cols = {n: data[skip:, i] for i, n in enumerate(names)}
    cols["t"] = cols["t"] - cols["t"][0]
    return cols


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--foreign", type=Path, default=Path("/work/foreign/pvs-remus100"))
    ap.add_argument("--phases", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    args = ap.parse_args()
    src = args.foreign
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        res = run_session(load_session(sessions(src, root / "csv")["csv"]))
        csv = {v.maneuver: dict(v.fit_pct) for v in res.validation}
        quiet = {v.maneuver: set(v.quiet) for v in res.validation}
        largest: dict[str, list[float]] = {ch: [] for ch in CHANNELS}
        for k in args.phases:
            folder = root / f"phase{k}"
            (folder / "bags").mkdir(parents=True)
            (folder / "noisy").symlink_to(src / "noisy")
            (folder / "mat").symlink_to(src / "mat")
            for path in sorted((src / "noisy").glob("*.csv")):
                write_ros_bag(folder / "bags" / path.stem, read_csv(path, k), rates=(50, 10, 25))
            bag_res = run_session(load_session(sessions(folder, folder)["bags"]))
            bag = {v.maneuver: dict(v.fit_pct) for v in bag_res.validation}
            chosen = bag_res.candidates.chosen if bag_res.candidates is not None else "-"
            print(f"phase {k} (odometry at CSV samples {k}, {k + 5}, ...): chosen {chosen}")
            for ch in CHANNELS:
                diff = {
                    log: bag[log][ch] - csv[log][ch]
                    for log in csv
                    if ch in csv[log] and ch in bag.get(log, {}) and ch not in quiet[log]
                }
                worst = max(diff, key=lambda log: abs(diff[log]))
                largest[ch].append(diff[worst])
                print(
                    f"    {ch:6s} median |diff| {statistics.median(map(abs, diff.values())):5.2f}  "
                    f"largest {diff[worst]:+7.2f} ({worst})"
                )
            sys.stdout.flush()
    if len(args.phases) > 1:
        print("the signed largest difference over the phases (mean, sd, range):")
        for ch, vals in largest.items():
            print(
                f"    {ch:6s} {statistics.mean(vals):+6.2f}  sd {statistics.stdev(vals):5.2f}  "
                f"{min(vals):+6.2f} .. {max(vals):+6.2f}"
            )


if __name__ == "__main__":
    main()
