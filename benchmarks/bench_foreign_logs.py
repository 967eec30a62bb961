"""The same foreign runs as CSV, MATLAB v7.3 and multi-rate ROS 2 bags (ENU/FLU): do they
identify alike, and is the bag's sensor noise found?

Run: python benchmarks/bench_foreign_logs.py [--foreign DIR ...] [--no-runs]

DIR is a folder written by ``tools/make_foreign_logs.py`` (default /work/foreign/pvs-remus100:
PythonVehicleSimulator's REMUS 100, noisy CSV logs at 50 Hz, the same noisy runs as v7.3 structs
in degrees, and as ROS 2 bags with sensor_msgs/Imu at 50 Hz, nav_msgs/Odometry at 10 Hz and
sensor_msgs/JointState fins at 25 Hz in REP 103/105 frames). Give several DIRs (other
``--seed`` values) for independent noise draws. For each DIR it prints:

1. the v, w noise estimated on every bag (the truth is 0.01 m/s): median and worst error;
2. the custom-type bag (bags/custom-fins, auv_msgs/msg/FinAngles without its definition)
   read with ``msg_types`` and refused without it;
3. (unless --no-runs) the three sessions identified at the default grid, the bags with
   ``frame: enu-flu`` and no ``scale:`` but the fin sign (PVS's rudder turns the other way):
   per validation channel the median and largest |fit % difference| over the validation
   logs, bag vs CSV and .mat vs CSV, the channels that hardly move (quiet) left out.

Each session runs a few minutes on the two shared cores; the figures depend on no timing.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auvtui.errors import InputError
from auvtui.logs import read_log
from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session

BAG_COLUMNS = {
    "u": "/odom:twist.twist.linear.x",
    "v": "/odom:twist.twist.linear.y",
    "w": "/odom:twist.twist.linear.z",
    "p": "/imu/data:angular_velocity.x",
    "q": "/imu/data:angular_velocity.y",
    "r": "/imu/data:angular_velocity.z",
    "phi": "/imu/data:orientation",
    "theta": "/imu/data:orientation",
    "psi": "/imu/data:orientation",
    "dr": "/fins/joint_states:position[0]",
    "ds": "/fins/joint_states:position[1]",
    "x": "/odom:pose.pose.position.x",
    "y": "/odom:pose.pose.position.y",
    "z": "/odom:pose.pose.position.z",
}
CHANNELS = ("psi", "r", "v", "p", "theta", "w", "track")
TRUE_VW = 0.01


def sessions(foreign: Path, out: Path) -> dict[str, Path]:
    """The CSV, .mat and bag sessions of ``foreign`` with absolute paths, written to ``out``."""
    csv = (foreign / "noisy" / "session.yaml").read_text()
    mat = (foreign / "mat" / "session.yaml").read_text()
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "csv": out / "csv.yaml",
        "mat": out / "mat.yaml",
        "bags": out / "bags.yaml",
    }
    paths["csv"].write_text(csv.replace("file: ", f"file: {foreign / 'noisy'}/"))
    paths["mat"].write_text(mat.replace("file: ", f"file: {foreign / 'mat'}/"))
    bags = re.sub(r"file: ([\w.-]+)\.csv", lambda m: f"file: {foreign / 'bags' / m.group(1)}", csv)
    bags = bags.replace(", scale: {dr: -1}}", "}")
    defaults = [
        "logs:",
        "  frame: enu-flu",
        "  scale: {dr: -1}   # PVS's rudder: the one real sign",
        "  columns:",
    ]
    defaults += [f"    {k}: {v}" for k, v in BAG_COLUMNS.items()]
    paths["bags"].write_text(bags.replace("identification:", "\n".join(defaults) + "\nidentification:"))
    return paths


def noise_figures(foreign: Path) -> None:
    errors: dict[str, list[float]] = {"v": [], "w": []}
    bags = sorted(p for p in (foreign / "bags").iterdir() if (p / "metadata.yaml").exists())
    for bag in bags:
        s = read_log(bag, columns=BAG_COLUMNS, frame="enu-flu", scale={"dr": -1}, vehicle="remus100").summary
        for ch in errors:
            errors[ch].append(s.noise[ch] / TRUE_VW - 1.0)
    for ch, errs in errors.items():
        worst = max(errs, key=abs)
        print(
            f"  {ch} noise on {len(errs)} bags: median {TRUE_VW * (1 + statistics.median(errs)):.4g} m/s "
            f"(truth {TRUE_VW:g}; error median {statistics.median(errs):+.1%}, worst {worst:+.1%})"
        )


def custom_type_figures(foreign: Path) -> None:
    root = foreign / "bags" / "custom-fins"
    bag = next(p for p in root.iterdir() if (p / "metadata.yaml").exists())
    cols = dict(BAG_COLUMNS, dr="/fins:rudder", ds="/fins:stern")
    kw = dict(columns=cols, frame="enu-flu", scale={"dr": -1}, vehicle="remus100")
    try:
        read_log(bag, **kw)
        print("  without msg_types: read (unexpected)")
    except InputError as exc:
        print(f"  without msg_types: {exc}")
    data = read_log(bag, msg_types=[root / "auv_msgs"], **kw)
    print(
        f"  with msg_types: [{root / 'auv_msgs'}]: {data.record.n} samples, fins {data.summary.log_dt['dr']:g} s"
    )


def fits(session_file: Path) -> tuple[dict[str, dict[str, float]], dict[str, set[str]], float]:
    started = time.perf_counter()
    res = run_session(load_session(session_file))
    out = {v.maneuver: dict(v.fit_pct) for v in res.validation}
    quiet = {v.maneuver: set(v.quiet) for v in res.validation}
    return out, quiet, time.perf_counter() - started


def compare(a: dict, b: dict, quiet: dict) -> None:
    for ch in CHANNELS:
        diffs = [
            abs(b[log][ch] - a[log][ch])
            for log in a
            if ch in a[log] and ch in b.get(log, {}) and ch not in quiet.get(log, set())
        ]
        left = sum(1 for log in a if ch in quiet.get(log, set()))
        if not diffs:
            print(f"    {ch:6s} all {left} logs quiet")
            continue
        note = f" ({left} quiet logs left out)" if left else ""
        print(f"    {ch:6s} median |diff| {statistics.median(diffs):5.2f}  max {max(diffs):6.2f}{note}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--foreign", action="append", type=Path, help="a make_foreign_logs.py folder (repeatable)"
    )
    ap.add_argument("--no-runs", action="store_true", help="skip the three identifications")
    args = ap.parse_args()
    for foreign in args.foreign or [Path("/work/foreign/pvs-remus100")]:
        print(f"{foreign}:")
        noise_figures(foreign)
        custom_type_figures(foreign)
        if args.no_runs:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            paths = sessions(foreign, Path(tmp))
            results = {name: fits(path) for name, path in paths.items()}
        for name, (_, _, seconds) in results.items():
            print(f"  {name} session identified and validated in {seconds:.0f} s")
        csv_fits, csv_quiet, _ = results["csv"]
        for other in ("bags", "mat"):
            quiet = {k: csv_quiet[k] | results[other][1].get(k, set()) for k in csv_quiet}
            print(f"  fit % of the validation logs, {other} vs csv (identified model, default grid):")
            compare(csv_fits, results[other][0], quiet)


if __name__ == "__main__":
    main()
