"""Benchmark of the CSV trial-log reader (auvtui.logs.read_log): 1e6 rows x 16 columns.

Run: python benchmarks/bench_logs.py [--rows N] [--repeat K]

Writes (once, into a temporary folder) a canonical CSV of N rows (default 1,000,000) with the
13 canonical channels plus x, y, z (16 columns, 9 significant digits, ~150 MB), and a second
one whose time stamps jitter by +-20 % (so every channel is interpolated onto the grid). Then
prints, as the median of K runs (default 3):

1. the numbers alone: numpy.loadtxt of the 16 columns (numpy's C reader);
2. read_log on the uniform log: parse, checks, unwrap, (no-op) resample, summary;
3. read_log on the jittered log with dt = 0.01: the same plus linear interpolation of 15
   channels onto 1e6 grid points;
4. read_log on the uniform log with numpy's parser (pyarrow's turned off), and whether the two
   gave the same values to the bit;

and the targets: 1e6 x 16 read and resampled in <= 2 s wall, and read in <= 1.5 s CPU. Wall
clock and CPU time, on whatever the machine is doing at the time (2 shared cores): the load
average is printed beside them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from auvtui.logs import read_log
from auvtui.sessions.files import load_vehicle

NAMES = ("t", "u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "dr", "ds", "db", "x", "y", "z")


def make_log(path: Path, n: int, jitter: bool) -> None:
    rng = np.random.default_rng(7)
    dt = 0.01
    t = dt * np.arange(n)
    if jitter:
        t = t + rng.uniform(-0.2, 0.2, n) * dt
    cols = [t, 1.5 + 0.05 * np.sin(0.01 * t)]
    for k in range(7):  # v w p q r phi theta
        cols.append(0.01 * np.sin(0.3 * t + k) + 1e-4 * rng.standard_normal(n))
    cols.append(np.mod(0.05 * t, 2 * np.pi) - np.pi)  # wrapped heading
    for k in range(3):
        cols.append(0.1 * np.sign(np.sin(0.2 * t + k)))
    cols += [1.5 * t, 0.1 * t, 10 + 0.01 * np.sin(t)]
    np.savetxt(path, np.column_stack(cols), fmt="%.9g", delimiter=",", header=",".join(NAMES), comments="")


def median_time(fn, repeat: int) -> tuple[float, float, object]:
    """Median wall-clock and CPU seconds of ``repeat`` calls (CPU time is what another user's
    load on the shared cores changes least), and the last result."""
    wall, cpu = [], []
    out = None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    vehicle = load_vehicle("npsauv2")
    with tempfile.TemporaryDirectory() as tmp:
        uniform, jittered = Path(tmp) / "uniform.csv", Path(tmp) / "jittered.csv"
        t0 = time.perf_counter()
        make_log(uniform, args.rows, jitter=False)
        make_log(jittered, args.rows, jitter=True)
        print(
            f"wrote 2 logs of {args.rows:,} rows x {len(NAMES)} columns "
            f"({uniform.stat().st_size / 1e6:.0f} MB each) in {time.perf_counter() - t0:.1f} s"
        )
        t_np, c_np, _ = median_time(lambda: np.loadtxt(uniform, delimiter=",", skiprows=1), args.repeat)
        t_uni, c_uni, data = median_time(lambda: read_log(uniform, vehicle=vehicle), args.repeat)
        t_jit, c_jit, data_j = median_time(lambda: read_log(jittered, vehicle=vehicle, dt=0.01), args.repeat)
        import auvtui.logs.csvlog as csvlog

        fast_rows = csvlog.fast_rows
        csvlog.fast_rows = lambda *a: None  # numpy's parser
        try:
            t_old, c_old, data_old = median_time(lambda: read_log(uniform, vehicle=vehicle), args.repeat)
        finally:
            csvlog.fast_rows = fast_rows
        rec, rec_j = data.record, data_j.record
        same = all(
            np.array_equal(
                np.ascontiguousarray(getattr(rec, f)).view(np.int64),
                np.ascontiguousarray(getattr(data_old.record, f)).view(np.int64),
            )
            for f in ("t", "u", "states", "deflections")
        )
        parser = "pyarrow" if _has_pyarrow() else "numpy"
        print(
            f"median of {args.repeat} runs (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores):"
        )
        print("                                      wall      CPU")
        print(f"  numpy.loadtxt, 16 columns         {t_np:6.2f} s  {c_np:6.2f} s")
        print(
            f"  read_log, uniform stamps          {t_uni:6.2f} s  {c_uni:6.2f} s   "
            f"({rec.n:,} samples, dt {rec.dt:g} s)"
        )
        print(
            f"  read_log, jittered, dt = 0.01 s   {t_jit:6.2f} s  {c_jit:6.2f} s   "
            f"({rec_j.n:,} samples interpolated)"
        )
        print(
            f"  read_log, numpy's parser          {t_old:6.2f} s  {c_old:6.2f} s   "
            f"(values {'identical to the bit' if same else 'DIFFERENT'})"
        )
        worst = max(t_uni, t_jit)
        print(
            f"parser: {parser}; target: read + resample 1e6 x 16 in <= 2 s: {worst:.2f} s wall "
            f"({'met' if worst <= 2.0 else 'NOT met'}); read in <= 1.5 s CPU: {c_uni:.2f} s "
            f"({'met' if c_uni <= 1.5 else 'NOT met'}; numpy's parser {c_old:.2f} s)"
        )


def _has_pyarrow() -> bool:
    import importlib.util

    return importlib.util.find_spec("pyarrow") is not None


if __name__ == "__main__":
    main()
