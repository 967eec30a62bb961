"""Benchmark of the executor on the Monte Carlo refits: serial against a 2-worker Dask
LocalCluster (and a 2-process local pool), the same seeds, in one run.

Run: python benchmarks/bench_executor.py [--seeds 64] [--session trial-logs] [--no-pool] [--with-profiler]

The session's training data are read, identified and refined once (as ``auvtui --batch``
does); then the ``--monte-carlo`` loop alone (:func:`auvtui.ident.refine.monte_carlo`) runs
on each executor and is timed by wall clock, the executor's start (connecting the client,
warming the workers, spawning the pool) included; the LocalCluster's start is not (a
cluster runs before the job comes), and its workers run without Dask's statistical profiler
(``distributed.worker.profile.enabled: false``, as a compute cluster would; ``--with-profiler``
adds a row with it on). Prints the seconds of each, the speed-up
over serial, whether the Monte Carlo standard errors are identical (they must be: each seed
has its own SeedSequence child), the CPU seconds per seed (this process's threads and its
reaped worker processes: on a loaded machine the wall time shows the share of the cores the
run got, the CPU time the work itself), and the load average before and after (the machine is
shared: the target, >= 1.6x on 2 cores, assumes they are idle).

Then, per executor, what its tasks took where they ran (``run_tasks(..., timings=...)``):
the median wall and CPU seconds of a seed inside a worker, the first task of each worker
(its compiled kernels loaded from the disk cache), the time from the loop's start to the
first task (connecting, warming the workers), the share of the loop the workers spent in
tasks, the worker's page faults per seed (memory mapped afresh: see auvtui.executor's
``roomy_malloc``), and the pickled size of a task's arguments (what travels to a worker
per seed).
"""

from __future__ import annotations

import argparse
import os
import pickle
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from auvtui.executor import INLINE, ExecutorSpec, TaskTiming
from auvtui.ident.identify import condition, identify
from auvtui.ident.refine import monte_carlo, monte_carlo_tasks, refine_identification
from auvtui.pipeline import REFINE_DESPIKE_THRESHOLD, training_data
from auvtui.sessions.files import load_session, load_session_vehicle


def prepared(name: str):
    """(records the refinement fits, the prior, the refined result) of a session."""
    session = load_session(name)
    vehicle = session.check_maneuvers(load_session_vehicle(session))
    _, _, records, logs = training_data(session, vehicle)
    ident = session.identification
    result = identify(records, vehicle, ident, reference_is_truth=not logs)
    fitted, _ = condition(
        records, ident.replace(despike_threshold=max(ident.despike_threshold, REFINE_DESPIKE_THRESHOLD))
    )
    model = session.measurement
    sigmas = {c: s for c, s in model.sigmas.items() if s > 0} if model.active and not logs else None
    refined = refine_identification(result, fitted, vehicle, sigmas)
    return fitted, vehicle, refined.refinement, session.seed + 1000


def monte_carlo_task_bytes(records, vehicle, res, seed: int) -> int:
    """Bytes of one Monte Carlo task's arguments as pickled for a worker."""
    _, _, tasks = monte_carlo_tasks(records, vehicle, res, 1, seed=seed)
    return len(pickle.dumps(tasks[0], protocol=pickle.HIGHEST_PROTOCOL))


def cpu_seconds() -> float:
    """CPU seconds of this process (every thread) and of its reaped children (the pool's and
    the LocalCluster's worker processes, once they have ended)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed(records, vehicle, res, n: int, seed: int, spec: ExecutorSpec) -> tuple[float, dict, dict]:
    timings: list[TaskTiming] = []
    epoch = time.time()
    started = time.perf_counter()
    mc = monte_carlo(records, vehicle, res, n, seed=seed, executor=spec, timings=timings)
    wall = time.perf_counter() - started
    return wall, mc, {"epoch": epoch, "wall": wall, "tasks": timings}


def task_line(name: str, run: dict) -> str:
    """Where one executor's loop went, from its tasks' own timings."""
    tasks: list[TaskTiming] = run["tasks"]
    workers = sorted({t.worker for t in tasks})
    firsts = [min((t for t in tasks if t.worker == w), key=lambda t: t.start) for w in workers]
    rest = [t for t in tasks if t not in firsts] or tasks
    busy = sum(t.wall for t in tasks) / (len(workers) * run["wall"])
    lead = min(t.start for t in tasks) - run["epoch"]
    return (
        f"{name:38s} {len(workers):3d} {np.median([t.wall for t in rest]):9.2f} "
        f"{np.median([t.cpu for t in rest]):8.2f} {np.median([t.thread_cpu for t in rest]):8.2f} "
        f"{np.mean([t.wall for t in firsts]):9.2f} {lead:7.2f} {100 * busy:6.0f} % "
        f"{np.median([t.page_faults for t in rest]):9.0f}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=64)
    ap.add_argument("--session", default="trial-logs")
    ap.add_argument("--no-pool", action="store_true", help="leave out the local process pool")
    ap.add_argument("--with-profiler", action="store_true", help="a Dask row with its profiler on too")
    args = ap.parse_args()
    import dask
    from distributed import LocalCluster

    load0 = os.getloadavg()
    records, vehicle, res, seed = prepared(args.session)
    samples = sum(r.n for r in records)
    print(f"session {args.session}: {len(records)} records, {samples} samples, {len(res.free)} coefficients")
    print(f"load average before: {load0[0]:.2f} (1 min), {load0[1]:.2f} (5 min); cores {os.cpu_count()}")
    rows = []
    c0 = cpu_seconds()
    t_serial, mc_serial, run = timed(records, vehicle, res, args.seeds, seed, INLINE)
    rows.append(("serial (this process)", t_serial, cpu_seconds() - c0, mc_serial, run))
    for profiler in (False, True) if args.with_profiler else (False,):
        c0 = cpu_seconds()
        # Dask's statistical profiler samples each task's stack 100 times a second (about 5 %
        # of a seed's CPU here): off, as for a compute cluster (--with-profiler: a row with it)
        with (
            dask.config.set({"distributed.worker.profile.enabled": profiler}),
            LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
            ) as cluster,
        ):
            t_dask, mc_dask, run = timed(
                records, vehicle, res, args.seeds, seed, ExecutorSpec(scheduler=cluster.scheduler_address)
            )
        name = "Dask LocalCluster, 2 workers" + (", profiler" if profiler else "")
        rows.append((name, t_dask, cpu_seconds() - c0, mc_dask, run))
    if not args.no_pool:
        c0 = cpu_seconds()
        t_pool, mc_pool, run = timed(records, vehicle, res, args.seeds, seed, ExecutorSpec(workers=2))
        rows.append(("local pool, 2 processes", t_pool, cpu_seconds() - c0, mc_pool, run))
    load1 = os.getloadavg()
    print(
        f"{'executor':38s} {'seconds':>8s} {'s/seed':>7s} {'speed-up':>8s} {'CPU s/seed':>10s}"
        "  same stderr as serial"
    )
    for name, t, cpu, mc, _ in rows:
        same = mc["stderr"] == mc_serial["stderr"]
        print(
            f"{name:38s} {t:8.1f} {t / args.seeds:7.2f} {t_serial / t:8.2f}x {cpu / args.seeds:10.2f}  {same}"
        )
    worst = max(
        abs(mc["stderr"][k] - mc_serial["stderr"][k]) / abs(mc_serial["stderr"][k])
        for _, _, _, mc, _ in rows
        for k in mc_serial["stderr"]
    )
    print(f"largest relative difference of a Monte Carlo stderr from serial: {worst:.3g}")
    print(
        "per task, measured in the worker (the first task of each worker apart; CPU: the worker "
        "process's, all threads):"
    )
    print(
        f"{'executor':38s} {'wkr':>3s} {'task wall':>9s} {'CPU':>8s} {'thread':>8s} "
        f"{'1st task':>9s} {'to 1st':>7s} {'busy':>8s} {'faults':>9s}"
    )
    for name, _, _, _, run in rows:
        print(task_line(name, run))
    one = monte_carlo_task_bytes(records, vehicle, res, seed)
    print(f"a task's pickled arguments: {one / 1e6:.2f} MB")
    print(f"median MC / analytic stderr ratio: {mc_serial['median_ratio']:.3f} over {args.seeds} seeds")
    print(f"load average after: {load1[0]:.2f} (1 min), {load1[1]:.2f} (5 min); target: Dask >= 1.6x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
