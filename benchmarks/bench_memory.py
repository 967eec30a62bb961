"""Benchmark of the memory estimate (auvtui.sessions.footprint) against the peak RSS it predicts.

Run: python benchmarks/bench_memory.py [--work DIR] [--only NAME,...] [--quick]

Each case is run in a child process (``python -m auvtui --batch ...`` or ``--export-logs``);
its peak resident memory is the child's ru_maxrss (os.wait4). The estimate is computed in this
process from the session alone, before anything runs (it reads no sample). Prints per case the
estimate, the peak, their ratio, the child's exit code and wall time; the target is an
estimate within 30 % of the peak on every case that runs, and a one-line refusal (exit 2,
before reading the data) for the case that cannot fit.

Cases (the logs are made once into --work, default a folder in the temporary directory):

* default: ``auvtui --batch`` on the embedded default session;
* rich-training: the bundled example;
* trial-logs: the bundled example (CSV logs, output-error refinement);
* log-5hz-dt0.001: a 5 Hz, 300 s log (medium noise) read with ``dt: 0.001`` (200x the rows):
  refused in one line by the grid rule (a ``dt`` more than 4 times finer than the log);
* log-50hz-dt0.005: a 50 Hz, 600 s log read with ``dt: 0.005`` (4x the rows, the finest
  allowed: 120,001 grid samples, refined);
* log-1e7-rows-window: a 1e7-row, 16-column CSV (about 1.2 GB) with ``end_s: 600``: the whole
  file is parsed, 600 s are identified;
* log-1e7-rows: the same log whole, with RLIMIT_AS at 16 GB: refused before reading;
* mat73-unused-5e8: a v7.3 file (a few kB) with the channels and an unused 5e8-double dataset
  (4 GB when read);
* export-1.1e6: ``--export-logs`` of 1.1e6 simulated samples;
* log-20hz-mc4: a 20 Hz, 1,200 s log, refined, ``--monte-carlo 4``;
* rich-x4 refine output-error / none: rich-training's maneuvers 4 x as long at `medium` noise
  (152,000 samples at 50 Hz), refined and not; their peak ratio is printed (target <= 1.5);
* held out (the bytes per sample were not fitted on them): a 50 Hz log, 400 s for training
  and 200 s for validation; the default session with ``--sensitivity``; rich-training with
  the output-error refinement (simulated noisy runs).

``--quick`` leaves out the 1e7-row and 5e8-double cases (minutes of writing, gigabytes).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auvtui.data.record import Record
from auvtui.model.maneuvers import MultiStep, Zigzag
from auvtui.sessions.files import load_session, load_vehicle
from auvtui.sessions.footprint import estimate_session
from auvtui.sessions.logexport import log_columns
from auvtui.sessions.session import default_session
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate

CANON = ("t", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db", "x", "y", "z")


def simulated_log(duration_s: float, rate_hz: float, seed: int = 1) -> dict[str, np.ndarray]:
    """A multi-step maneuver of npsauv2 at 6 kn with medium noise, sampled at ``rate_hz``,
    started at 200 m depth (npsauv2 rises in it: z stays positive, a depth)."""
    vehicle = load_vehicle("npsauv2")
    m = MultiStep(surfaces=("rudder", "stern_plane"), amplitude_deg=15, duration_s=duration_s, seed=seed)
    run = simulate(vehicle, m, 3.087, dt=0.01)
    run = measure(run, MeasurementModel.from_dict({"preset": "medium"}), seed=seed)
    cols = log_columns(Record.from_sim(run))
    cols["z"] = cols["z"] + 200.0
    every = max(1, round(1.0 / (rate_hz * 0.01)))
    return {k: v[::every] for k, v in cols.items() if k in CANON}


def write_csv(path: Path, cols: dict[str, np.ndarray], repeat: int = 1) -> None:
    """``cols`` as a canonical CSV; ``repeat`` > 1 appends copies with the time running on
    (the rows past the first copy only have to parse: a window keeps the first)."""
    names = [c for c in CANON if c in cols]
    block = np.column_stack([cols[c] for c in names])
    span = float(block[-1, 0] - block[0, 0]) + float(block[1, 0] - block[0, 0])
    part = path.with_name(path.name + ".part")  # renamed when complete: no half file is reused
    with open(part, "w") as f:
        f.write(",".join(names) + "\n")
        for k in range(repeat):
            b = block.copy()
            b[:, 0] += k * span
            np.savetxt(f, b, fmt="%.9g", delimiter=",")
    part.replace(path)


def write_mat73(path: Path, cols: dict[str, np.ndarray], unused: int) -> None:
    """A MATLAB v7.3 file: a 512-byte header, one n x 1 double per channel, and an unused
    dataset of ``unused`` doubles that is never written (its chunks stay unallocated)."""
    import h5py

    part = path.with_name(path.name + ".part")
    with h5py.File(part, "w", userblock_size=512) as f:
        for name, v in cols.items():
            ds = f.create_dataset(name, data=np.asarray(v, float)[None, :])
            ds.attrs["MATLAB_class"] = np.bytes_("double")
        ds = f.create_dataset("calibration_table", shape=(1, unused), dtype="f8", chunks=(1, 1 << 20))
        ds.attrs["MATLAB_class"] = np.bytes_("double")
    with open(part, "r+b") as f:
        f.write(b"MATLAB 7.3 MAT-file, written by auvtui benchmarks".ljust(128, b" "))
    part.replace(path)


def session_yaml(path: Path, training: list[str], validation: list[str] = (), extra: str = "") -> Path:
    lines = ["version: 1", f"name: {path.stem}", "vehicle: npsauv2", "speed_kn: 6", "training:"]
    lines += [f"  - {t}" for t in training]
    lines += ["validation:" + (" []" if not validation else "")] + [f"  - {v}" for v in validation]
    path.write_text("\n".join(lines) + "\n" + extra)
    return path


def run_measured(argv: list[str], limit_as: int | None = None) -> tuple[int, float, float, str]:
    """(exit code, peak RSS bytes, wall s, last stderr line): the child reaped by os.wait4."""

    def limit() -> None:
        if limit_as:
            resource.setrlimit(resource.RLIMIT_AS, (limit_as, limit_as))

    with tempfile.TemporaryFile("w+") as err:
        started = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-m", "auvtui", *argv],
            stdout=subprocess.DEVNULL,
            stderr=err,
            preexec_fn=limit,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        wall = time.perf_counter() - started
        err.seek(0)
        lines = err.read().strip().splitlines()
    return proc.returncode, usage.ru_maxrss * 1024.0, wall, lines[-1] if lines else ""


def build_cases(work: Path, quick: bool) -> list[tuple[str, list[str], object, dict, int | None]]:
    """(name, argv, session, estimate keywords, RLIMIT_AS) of every case."""
    work.mkdir(parents=True, exist_ok=True)
    cases = []
    cases.append(("default", ["--batch", "--quiet", "--no-plots"], default_session(), {}, None))
    for name in ("rich-training", "trial-logs"):
        cases.append((name, ["--batch", "--quiet", "--no-plots", name], load_session(name), {}, None))

    five = work / "log-5hz.csv"
    if not five.exists():
        write_csv(five, simulated_log(300.0, 5.0))
    s = session_yaml(work / "log-5hz-dt0.001.yaml", [f"{{type: log, file: {five.name}, dt: 0.001}}"])
    cases.append(("log-5hz-dt0.001", ["--batch", "--quiet", "--no-plots", str(s)], load_session(s), {}, None))
    fifty = work / "log-50hz.csv"
    if not fifty.exists():
        write_csv(fifty, simulated_log(600.0, 50.0, seed=5))
    s = session_yaml(work / "log-50hz-dt0.005.yaml", [f"{{type: log, file: {fifty.name}, dt: 0.005}}"])
    cases.append(
        ("log-50hz-dt0.005", ["--batch", "--quiet", "--no-plots", str(s)], load_session(s), {}, None)
    )

    twenty = work / "log-20hz.csv"
    if not twenty.exists():
        write_csv(twenty, simulated_log(1200.0, 20.0, seed=2))
    s = session_yaml(work / "log-20hz-mc.yaml", [f"{{type: log, file: {twenty.name}}}"])
    cases.append(
        (
            "log-20hz-mc4",
            ["--batch", "--quiet", "--no-plots", "--monte-carlo", "4", str(s)],
            load_session(s),
            {"monte_carlo": 4},
            None,
        )
    )

    # held out: cases the bytes per sample were not fitted on
    fifty = work / "log-50hz.csv"
    if not fifty.exists():
        write_csv(fifty, simulated_log(600.0, 50.0, seed=5))
    s = session_yaml(
        work / "log-50hz-validated.yaml",
        [f"{{type: log, file: {fifty.name}, end_s: 400}}"],
        [f"{{type: log, file: {fifty.name}, start_s: 400}}"],
    )
    cases.append(
        ("log-50hz+validation", ["--batch", "--quiet", "--no-plots", str(s)], load_session(s), {}, None)
    )
    cases.append(
        (
            "default --sensitivity",
            ["--batch", "--quiet", "--no-plots", "--sensitivity"],
            default_session(),
            {"with_sensitivity": True},
            None,
        )
    )
    rich = load_session("rich-training")
    from auvtui.sessions.files import save_session

    rich_oe = save_session(
        rich.replace(identification=rich.identification.replace(refine="output-error")),
        work / "rich-training-oe.yaml",
    )
    cases.append(
        (
            "rich-training refined",
            ["--batch", "--quiet", "--no-plots", str(rich_oe.source)],
            rich_oe,
            {},
            None,
        )
    )

    # the refinement's own memory: rich-training's maneuvers 4 x as long (152,000 samples at
    # 50 Hz, medium noise), refined and not (the target: refined within 1.5 x of refine: none)
    import dataclasses

    long = rich.replace(
        training=tuple(dataclasses.replace(m, duration_s=4 * m.duration_s) for m in rich.training),
        measurement=MeasurementModel(preset="medium"),
    )
    for method in ("output-error", "none"):
        sx = save_session(
            long.replace(identification=long.identification.replace(refine=method)),
            work / f"rich-x4-{method}.yaml",
        )
        cases.append(
            (f"rich-x4 refine {method}", ["--batch", "--quiet", "--no-plots", str(sx.source)], sx, {}, None)
        )

    exp = default_session().replace(
        dt=0.005,
        training=(Zigzag(amplitude_deg=20, duration_s=2750), Zigzag(amplitude_deg=15, duration_s=2000)),
        validation=(Zigzag(amplitude_deg=10, duration_s=750),),
    )
    exp = save_session(exp, work / "export-1.1e6.yaml")
    out = work / "export-out"
    cases.append(
        (
            "export-1.1e6",
            ["--export-logs", str(exp.source), "--out", str(out), "--force", "--quiet"],
            exp,
            {"export": True},
            None,
        )
    )
    if quick:
        return cases

    big = work / "log-1e7.csv"
    if not big.exists():
        base = simulated_log(600.0, 20.0, seed=3)  # 12,000 rows
        write_csv(big, base, repeat=834)  # 10,008,000 rows
    s = session_yaml(work / "log-1e7-window.yaml", [f"{{type: log, file: {big.name}, end_s: 600}}"])
    cases.append(
        ("log-1e7-rows-window", ["--batch", "--quiet", "--no-plots", str(s)], load_session(s), {}, None)
    )
    s = session_yaml(work / "log-1e7.yaml", [f"{{type: log, file: {big.name}}}"])
    cases.append(
        ("log-1e7-rows", ["--batch", "--quiet", "--no-plots", str(s)], load_session(s), {}, 16_000_000_000)
    )

    mat = work / "unused-5e8.mat"
    if not mat.exists():
        write_mat73(mat, simulated_log(300.0, 20.0, seed=4), 500_000_000)
    s = session_yaml(work / "mat73-unused.yaml", [f"{{type: log, file: {mat.name}}}"])
    cases.append(
        ("mat73-unused-5e8", ["--batch", "--quiet", "--no-plots", str(s)], load_session(s), {}, None)
    )
    return cases


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "auvtui-bench-memory")
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    cases = build_cases(args.work, args.quick)
    only = {n for n in args.only.split(",") if n}
    print(f"{'case':22s} {'estimate MB':>11s} {'peak MB':>9s} {'est/peak':>8s} {'exit':>4s} {'wall s':>7s}")
    worst = 0.0
    peaks: dict[str, float] = {}
    for name, argv, session, keywords, limit_as in cases:
        if only and name not in only:
            continue
        est = estimate_session(session, **keywords)
        code, peak, wall, last = run_measured(argv, limit_as)
        ratio = est.bytes / peak
        peaks[name] = peak
        if code == 0:
            worst = max(worst, abs(ratio - 1.0))
            shown, note = f"{ratio:8.2f}", ""
        else:  # refused before the run: its peak is the refusal's, not the session's
            shown, note = f"{'refused':>8s}", f"  {last[:150]}"
        print(
            f"{name:22s} {est.mb:11.0f} {peak / 1e6:9.0f} {shown} {code:4d} {wall:7.1f}{note}",
            flush=True,
        )
    print(f"largest |estimate / peak - 1| over the cases that ran: {100 * worst:.0f} % (target <= 30 %)")
    if {"rich-x4 refine output-error", "rich-x4 refine none"} <= set(peaks):
        r = peaks["rich-x4 refine output-error"] / peaks["rich-x4 refine none"]
        print(f"rich-training x4 peak, refined / refine none: {r:.2f} (target <= 1.5)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
