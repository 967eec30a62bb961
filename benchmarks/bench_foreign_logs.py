"""The same foreign runs as CSV, MATLAB v7.3 and multi-rate ROS 2 bags (ENU/FLU): do they
identify alike, and is the bag's sensor noise found?

Run: python benchmarks/bench_foreign_logs.py [--foreign DIR ...] [--no-runs] [--spread N]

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
   logs, bag vs CSV and .mat vs CSV, the channels that hardly move (quiet) left out;
4. the same differences split in two (the log of the largest named): the bag's identified
   model replayed on the CSV logs against the CSV's own model (the models differ: what the
   identification made of the data), the same two models on the bag logs, and the CSV's
   model on the bag logs against the CSV logs (the validation data differ: the bag's DVL and
   position are compared at their own 10 Hz samples, the CSV's at 50 Hz; an explicit coarser
   grid would average the IMU, whose channels then carry less noise and fit higher);
5. with ``--spread N`` (printed first, also with --no-runs): for scale, N independent noise draws of the same runs as CSV (the
   ``pvs-noisy`` seeds of bench_foreign.py): per channel the largest spread of one log's fit %
   over the draws.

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
sys.path.insert(0, str(Path(__file__).resolve().parent))

from auvtui.errors import InputError
from auvtui.logs import read_log
from auvtui.pipeline import PipelineResult, run_session, validate_session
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


def fits(
    session_file: Path,
) -> tuple[dict[str, dict[str, float]], dict[str, set[str]], float, PipelineResult]:
    started = time.perf_counter()
    res = run_session(load_session(session_file))
    out = {v.maneuver: dict(v.fit_pct) for v in res.validation}
    quiet = {v.maneuver: set(v.quiet) for v in res.validation}
    return out, quiet, time.perf_counter() - started, res


def replayed(session_file: Path, res: PipelineResult) -> dict[str, dict[str, float]]:
    """The fit % of ``res``'s identified model on the validation logs of ``session_file``."""
    checks, _ = validate_session(load_session(session_file), res.vehicle, res.identified_vehicle)
    return {v.maneuver: dict(v.fit_pct) for v in checks}


def compare(a: dict, b: dict, quiet: dict) -> None:
    for ch in CHANNELS:
        diffs = [
            abs(b[log][ch] - a[log][ch])
            for log in a
            if ch in a[log] and ch in b.get(log, {}) and ch not in quiet.get(log, set())
        ]
        logs = [log for log in a if ch in a[log] and ch in b.get(log, {}) and ch not in quiet.get(log, set())]
        left = sum(1 for log in a if ch in quiet.get(log, set()))
        if not diffs:
            print(f"    {ch:6s} all {left} logs quiet")
            continue
        note = f" ({left} quiet logs left out)" if left else ""
        worst = logs[max(range(len(diffs)), key=diffs.__getitem__)]
        print(
            f"    {ch:6s} median |diff| {statistics.median(diffs):5.2f}  max {max(diffs):6.2f} ({worst}){note}"
        )


def spread(clean: Path, draws: int) -> None:
    """The largest spread of a log's fit % over ``draws`` noise draws of ``clean``'s runs."""
    import bench_foreign  # the noisy copies of the foreign-vehicle benchmark

    tables = []
    for seed in range(draws):
        with tempfile.TemporaryDirectory() as tmp:
            res = run_session(load_session(bench_foreign.noisy_copy(clean, Path(tmp), seed)))
        tables.append({v.maneuver: (dict(v.fit_pct), set(v.quiet)) for v in res.validation})
    print(f"  for scale: {draws} noise draws of the CSV runs, the largest spread of a log's fit %:")
    for ch in CHANNELS:
        spreads = []
        for log in tables[0]:
            vals = [t[log][0][ch] for t in tables if ch in t[log][0] and ch not in t[log][1]]
            if len(vals) == draws:
                spreads.append((max(vals) - min(vals), log))
        if spreads:
            worst, log = max(spreads)
            print(
                f"    {ch:6s} median {statistics.median(s for s, _ in spreads):5.2f}  max {worst:6.2f} ({log})"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--foreign", action="append", type=Path, help="a make_foreign_logs.py folder (repeatable)"
    )
    ap.add_argument("--no-runs", action="store_true", help="skip the three identifications")
    ap.add_argument("--spread", type=int, default=0, metavar="N", help="N noise draws of the CSV runs")
    args = ap.parse_args()
    for foreign in args.foreign or [Path("/work/foreign/pvs-remus100")]:
        print(f"{foreign}:")
        noise_figures(foreign)
        custom_type_figures(foreign)
        if args.spread > 1:
            spread(foreign / "clean", args.spread)
        if args.no_runs:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            paths = sessions(foreign, Path(tmp))
            results = {name: fits(path) for name, path in paths.items()}
            cross = {
                "bag model on csv": replayed(paths["csv"], results["bags"][3]),
                "csv model on bags": replayed(paths["bags"], results["csv"][3]),
            }
        for name, (_, _, seconds, res) in results.items():
            table = res.candidates
            chosen = table.chosen if table is not None else "-"
            print(f"  {name} session identified and validated in {seconds:.0f} s; chosen: {chosen}")
            if table is not None and table.reason.startswith("fewest"):  # the one-standard-error rule
                print(f"    ({table.reason.split(';')[0]})")
        csv_fits, csv_quiet, _, _ = results["csv"]
        for other in ("bags", "mat"):
            quiet = {k: csv_quiet[k] | results[other][1].get(k, set()) for k in csv_quiet}
            print(f"  fit % of the validation logs, {other} vs csv (identified model, default grid):")
            compare(csv_fits, results[other][0], quiet)
        quiet = {k: csv_quiet[k] | results["bags"][1].get(k, set()) for k in csv_quiet}
        print("  of which the models (the bag's model vs the csv's, both on the csv logs):")
        compare(csv_fits, cross["bag model on csv"], quiet)
        print("  the models on the bag logs (the bag's model vs the csv's, both on the bag logs):")
        compare(cross["csv model on bags"], results["bags"][0], quiet)
        print("  of which the validation data (the csv's model on the bag logs vs on the csv logs):")
        compare(csv_fits, cross["csv model on bags"], quiet)


if __name__ == "__main__":
    main()
