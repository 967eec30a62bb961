"""First-run cost of ``auvtui --batch`` on the default session: cold and warm start.

Cold: a fresh, empty numba cache (``NUMBA_CACHE_DIR`` pointing at a new folder), so every
kernel the run needs is compiled. Warm: the same command again on that cache. Each run is
a child process timed from start to exit (Python start-up and imports included); the
script prints every repeat and the medians, and the import time alone for comparison.

    python benchmarks/bench_startup.py [--repeats 3] [--session NAME]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time


def timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall s, CPU s of the child): CPU time is what a busy shared machine inflates least."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    out = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return seconds, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--session", default=None, help="session (default: the embedded default)")
    args = parser.parse_args()
    batch = [sys.executable, "-m", "auvtui", "--batch", "--quiet"] + ([args.session] if args.session else [])
    base = {k: v for k, v in os.environ.items() if k not in ("AUVTUI_JIT_CACHE", "NUMBA_CACHE_DIR")}
    cold, warm, imports = [], [], []
    for k in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="auvtui-numba-") as cache:
            env = {**base, "NUMBA_CACHE_DIR": cache}
            imports.append(timed([sys.executable, "-c", "import auvtui.cli, auvtui.pipeline"], env))
            cold.append(timed(batch, env))
            warm.append(timed(batch, env))
        print(
            f"repeat {k + 1}: import {imports[-1][0]:.2f} s ({imports[-1][1]:.2f} s CPU), "
            f"cold {cold[-1][0]:.2f} s ({cold[-1][1]:.2f} s CPU), "
            f"warm {warm[-1][0]:.2f} s ({warm[-1][1]:.2f} s CPU)",
            flush=True,
        )

    def med(rows: list[tuple[float, float]], i: int) -> float:
        return statistics.median(r[i] for r in rows)

    load = os.getloadavg()[0]
    print(
        f"median over {args.repeats}: import {med(imports, 0):.2f} s wall / {med(imports, 1):.2f} s CPU, "
        f"cold {med(cold, 0):.2f} s / {med(cold, 1):.2f} s CPU (target <= 5 s), "
        f"warm {med(warm, 0):.2f} s / {med(warm, 1):.2f} s CPU (target <= 2 s); "
        f"{os.cpu_count()} CPUs, load average {load:.1f} at the end"
    )


if __name__ == "__main__":
    main()
