"""One executor for the heavy loops: in this process, a local process pool, or Dask distributed.

The loops that repeat independent work (the ``--monte-carlo`` refits, several sessions in one
``--batch``) submit their tasks to a :class:`concurrent.futures.Executor` opened by
:func:`open_executor` from an :class:`ExecutorSpec`:

* ``workers=1``: :class:`InlineExecutor`, each task run in this process when submitted;
* ``workers=N`` (default: the cores this process may use): a
  :class:`~concurrent.futures.ProcessPoolExecutor` of N processes started with ``spawn``
  (no fork of a process whose numba and BLAS threads are running);
* ``scheduler="tcp://host:8786"``: ``dask.distributed.Client(address).get_executor()`` on
  that cluster (the ``auvtui[dask]`` extra); the same code runs on a laptop's
  ``LocalCluster`` and a real cluster.

Every worker runs :func:`warm_worker` once before its first task: it gives each worker its
share of the cores for numba's and OpenBLAS's threads (a local pool: cores / workers, at
least 1; a Dask worker: 1, one worker process per core being Dask's own layout) and
imports the kernel modules named. Their compiled code then comes from the disk cache
(:mod:`auvtui.sim.jitcache`) at the worker's first task, once per worker (a worker lives for
the whole loop), never once per task; the parent has compiled and cached them already when
the Monte Carlo loop starts.

A loop's results do not depend on the number of workers: each task gets its own random
stream (:func:`task_seeds`, one ``numpy.random.SeedSequence(seed).spawn`` child per task)
and results are gathered in submission order.

A Dask worker starts with ``MALLOC_TRIM_THRESHOLD_=65536`` in its environment (Dask's
``distributed.nanny.pre-spawn-environ``): glibc then hands every freed block above 64 kB
back to the system and maps it again at the next allocation, and a refit's arrays of a few
megabytes (a flight of coefficient sets, a Jacobian) page-fault afresh at every evaluation:
measured 110,000 page faults and 0.17 s of system time per Monte Carlo seed against 23,000
and 0.05 s in a plain process, 11-15 % more CPU per seed. :func:`call_pinned` therefore
runs each task with :func:`roomy_malloc` (blocks below 32 MB from the heap, 64 MB of free
heap kept) and puts the environment's settings back afterwards, the freed memory returned.

``run_tasks(..., timings=[])`` measures each task where it runs (:class:`TaskTiming`: its
worker, start, wall time and the worker process's CPU time over the task), to tell a
worker's own work from the time it waits for a core, a transfer or the scheduler.
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import importlib
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from .errors import Cancelled, InputError

#: the kernel modules a worker of the refinement loads before its first task
REFINE_KERNELS: tuple[str, ...] = ("auvtui.sim.replay", "auvtui.ident.refine.kernels")

DASK_EXTRA = "auvtui[dask]"


def available_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class ExecutorSpec:
    """Where the heavy loops run: ``workers`` local processes (None: one per core; 1: in
    this process), or the Dask scheduler at ``scheduler``. Plain data: it travels to a
    worker with a task."""

    workers: int | None = None
    scheduler: str | None = None

    @property
    def local_workers(self) -> int:
        return self.workers if self.workers is not None else available_cores()

    @property
    def inline(self) -> bool:
        return self.scheduler is None and self.local_workers <= 1

    def describe(self) -> str:
        if self.scheduler is not None:
            return f"Dask scheduler {self.scheduler}"
        n = self.local_workers
        return "this process" if n <= 1 else f"{n} local worker processes"


INLINE = ExecutorSpec(workers=1)


def check_workers(value: Any, field: str = "--workers") -> int:
    """A worker count from the command line: 1 .. 256."""
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 256:
        raise InputError(f"{value!r} workers", field=field, allowed="1 .. 256 (1: in this process)")
    return value


def task_seeds(seed: Any, n: int) -> list[Any]:
    """``n`` independent random streams for ``n`` tasks: the children of ``seed`` (an int, for
    ``numpy.random.SeedSequence(seed)``, or a SeedSequence), task k always the k-th (whatever
    runs it; ``seed`` itself is not advanced)."""
    import numpy as np

    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    return [
        np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, k), pool_size=root.pool_size)
        for k in range(n)
    ]


def warm_worker(modules: Sequence[str] = (), threads: int = 1) -> None:
    """A worker's start: ``threads`` for numba and OpenBLAS, and the kernel ``modules``
    imported (their cached compiled code is loaded at the first call, once per worker)."""
    threads = max(1, int(threads))
    os.environ["OMP_NUM_THREADS"] = os.environ["OPENBLAS_NUM_THREADS"] = str(threads)
    try:
        import numba

        numba.set_num_threads(min(threads, int(getattr(numba.config, "NUMBA_NUM_THREADS", threads))))
    except (ImportError, ValueError):
        pass
    for name in modules:
        importlib.import_module(name)


#: glibc's mallopt parameters
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
#: glibc's own values when its environment does not set them (bytes)
GLIBC_TRIM_THRESHOLD = GLIBC_MMAP_THRESHOLD = 128 * 1024
#: while a task runs: blocks below this come from the heap (glibc's largest dynamic value)...
TASK_MMAP_THRESHOLD = 32 * 1024 * 1024
#: ... and this much free memory stays at the heap's top
TASK_TRIM_THRESHOLD = 64 * 1024 * 1024
#: the environment variables that fix glibc's thresholds for the whole process
MALLOC_ENVIRONMENT = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_")

_MALLOC_LOCK = threading.Lock()
_MALLOC_DEPTH = 0


def _glibc() -> Any:
    """The process's glibc (mallopt, malloc_trim), or None elsewhere."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None)
        if not hasattr(libc, "mallopt") or not hasattr(libc, "malloc_trim"):
            return None
    except OSError:
        return None
    return libc


def _threshold(environ: Any, name: str, default: int) -> int:
    try:
        return int(environ[name])
    except (KeyError, ValueError):
        return default


@contextmanager
def roomy_malloc(environ: Any = os.environ) -> Iterator[bool]:
    """Run the block with glibc's malloc keeping blocks below :data:`TASK_MMAP_THRESHOLD`
    on the heap and :data:`TASK_TRIM_THRESHOLD` of free heap, when ``environ`` fixed its
    thresholds for the process (a Dask worker's ``MALLOC_TRIM_THRESHOLD_``); afterwards
    the environment's thresholds are set again and the free memory returned
    (``malloc_trim``). Yields whether it changed anything (nothing elsewhere, nor in a
    process that keeps glibc's own dynamic thresholds). Nested and concurrent blocks (tasks
    in several threads of one worker) restore once, when the last one ends."""
    global _MALLOC_DEPTH
    libc = _glibc() if any(name in environ for name in MALLOC_ENVIRONMENT) else None
    if libc is None:
        yield False
        return
    with _MALLOC_LOCK:
        if _MALLOC_DEPTH == 0:
            libc.mallopt(M_MMAP_THRESHOLD, TASK_MMAP_THRESHOLD)
            libc.mallopt(M_TRIM_THRESHOLD, TASK_TRIM_THRESHOLD)
        _MALLOC_DEPTH += 1
    try:
        yield True
    finally:
        with _MALLOC_LOCK:
            _MALLOC_DEPTH -= 1
            if _MALLOC_DEPTH == 0:
                libc.mallopt(
                    M_TRIM_THRESHOLD, _threshold(environ, MALLOC_ENVIRONMENT[0], GLIBC_TRIM_THRESHOLD)
                )
                libc.mallopt(
                    M_MMAP_THRESHOLD, _threshold(environ, MALLOC_ENVIRONMENT[1], GLIBC_MMAP_THRESHOLD)
                )
                libc.malloc_trim(0)


def call_pinned(fn: Callable[..., Any], threads: int, *args: Any) -> Any:
    """``fn(*args)`` with numba on ``threads`` threads in the calling thread (numba's count is
    per thread, and a Dask worker runs its tasks in threads of its own, not in the thread
    :func:`warm_worker` ran in), under :func:`roomy_malloc`."""
    try:
        import numba

        numba.set_num_threads(min(max(1, threads), int(getattr(numba.config, "NUMBA_NUM_THREADS", threads))))
    except (ImportError, ValueError):
        pass
    with roomy_malloc():
        return fn(*args)


@dataclass(frozen=True)
class TaskTiming:
    """One task as its worker saw it: ``worker`` (host:pid), ``start`` (epoch seconds, the
    same clock for every process on a host), ``wall`` seconds, ``cpu`` seconds of the worker
    process over the task (every thread: numba's and BLAS's too), ``thread_cpu`` of the
    thread that ran it and the worker process's minor ``page_faults`` over the task (memory
    mapped afresh; -1 where unknown)."""

    worker: str
    start: float
    wall: float
    cpu: float
    thread_cpu: float
    page_faults: int = -1


def timed_call(fn: Callable[..., Any], *args: Any) -> tuple[Any, TaskTiming]:
    """``fn(*args)`` and its :class:`TaskTiming`, measured in the process that runs it."""
    import socket

    start, t0, c0, th0 = time.time(), time.perf_counter(), time.process_time(), time.thread_time()
    f0 = _minor_faults()
    out = fn(*args)
    timing = TaskTiming(
        f"{socket.gethostname()}:{os.getpid()}",
        start,
        time.perf_counter() - t0,
        time.process_time() - c0,
        time.thread_time() - th0,
        _minor_faults() - f0 if f0 >= 0 else -1,
    )
    return out, timing


def _minor_faults() -> int:
    try:
        import resource

        return int(resource.getrusage(resource.RUSAGE_SELF).ru_minflt)
    except (ImportError, OSError):
        return -1


class PinnedExecutor(concurrent.futures.Executor):
    """An executor whose every task runs through :func:`call_pinned` (a Dask cluster's, a local pool's)."""

    def __init__(self, inner: concurrent.futures.Executor, threads: int) -> None:
        self.inner = inner
        self.threads = threads

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> concurrent.futures.Future:
        if kwargs:
            raise TypeError("tasks take positional arguments only")
        return self.inner.submit(call_pinned, fn, self.threads, *args)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        if wait and not cancel_futures:
            self.inner.shutdown(wait=True)
        else:
            stop_pool(self.inner)


class InlineExecutor(concurrent.futures.Executor):
    """Runs each task in this process when it is submitted (``workers: 1``): the same code
    path as a pool, no process started."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> concurrent.futures.Future:
        future: concurrent.futures.Future = concurrent.futures.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            future.set_exception(exc)
        return future


def _dask_client(address: str) -> Any:
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError(
            f"a Dask scheduler needs dask.distributed: pip install '{DASK_EXTRA}'",
            field="--scheduler",
            allowed="an installed auvtui[dask], or leave --scheduler out (a local process pool)",
        ) from None
    try:
        return Client(address, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(
            f"cannot reach the Dask scheduler at {address!r}: {' '.join(str(exc).split())[:200]}",
            field="--scheduler",
            allowed="the address of a running scheduler, e.g. tcp://10.0.0.5:8786",
        ) from None


@contextmanager
def open_executor(
    spec: ExecutorSpec | None = None, warm: Sequence[str] = REFINE_KERNELS, tasks: int | None = None
) -> Iterator[concurrent.futures.Executor]:
    """The executor ``spec`` describes (default: one worker per core), each worker warmed by
    :func:`warm_worker`; shut down on leaving (running tasks of a local pool are stopped when
    the block is left by an exception). ``tasks``: at most that many local workers are
    started (a pool larger than the work only costs start-up)."""
    spec = spec or ExecutorSpec()
    if spec.scheduler is not None:
        client = _dask_client(spec.scheduler)
        try:
            # a cluster's worker has its own cores and task threads: one thread each for
            # numba and OpenBLAS (start one worker process per core, as LocalCluster does)
            client.run(warm_worker, tuple(warm), 1)
            executor = PinnedExecutor(client.get_executor(), 1)
            try:
                yield executor
            except BaseException:
                stop_pool(executor)  # the cluster keeps running; this run's tasks go
                raise
        finally:
            client.close()
        return
    n = spec.local_workers if tasks is None else min(spec.local_workers, max(1, tasks))
    if n <= 1:
        yield InlineExecutor()
        return
    threads = max(1, available_cores() // n)
    pool = concurrent.futures.ProcessPoolExecutor(
        max_workers=n,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=warm_worker,
        initargs=(tuple(warm), threads),
    )
    ok = False
    try:
        # each task through call_pinned too: roomy_malloc when the environment the workers
        # inherited fixed glibc's thresholds (a process that ran a LocalCluster has Dask's)
        yield PinnedExecutor(pool, threads)
        ok = True
    finally:
        if not ok:
            stop_pool(pool)
        pool.shutdown(wait=True, cancel_futures=True)


def stop_pool(pool: concurrent.futures.Executor) -> None:
    """Stop a local pool's worker processes now (Ctrl-C, SIGTERM, an error elsewhere):
    queued tasks are dropped and running ones killed, so no worker outlives its run."""
    pool = pool.inner if isinstance(pool, PinnedExecutor) else pool
    try:
        pool.shutdown(wait=False, cancel_futures=True)
    except TypeError:  # a Dask ClientExecutor: shutdown(wait=False) cancels its futures
        pool.shutdown(wait=False)
    processes = getattr(pool, "_processes", None) or {}  # the stdlib pool's own table
    for proc in list(processes.values()):
        if proc.is_alive():
            proc.terminate()


def run_tasks(
    executor: concurrent.futures.Executor,
    fn: Callable[..., Any],
    args: Iterable[tuple],
    *,
    cancel: Any = None,
    done: Callable[[int, int], None] | None = None,
    timings: list[TaskTiming] | None = None,
) -> list[Any]:
    """``[fn(*a) for a in args]`` on ``executor``, in the order of ``args`` whatever order
    they finish in; ``done(k, n)`` after each finished task; ``cancel`` (an Event) stops the
    loop with :class:`~auvtui.errors.Cancelled`. A task's exception is raised here.
    ``timings``: a list that gets each task's :class:`TaskTiming`, in the order of ``args``."""
    if timings is not None:
        pairs = run_tasks(
            executor, timed_call, [(fn, *a) for a in args], cancel=cancel, done=done, timings=None
        )
        timings.extend(t for _, t in pairs)
        return [out for out, _ in pairs]
    if isinstance(executor, InlineExecutor):  # one at a time: cancel and progress between tasks
        todo = list(args)
        out = []
        for k, a in enumerate(todo):
            if cancel is not None and cancel.is_set():
                raise Cancelled("cancelled")
            out.append(fn(*a))
            if done is not None:
                done(k + 1, len(todo))
        return out
    futures = [executor.submit(fn, *a) for a in args]
    n = len(futures)
    index = {f: k for k, f in enumerate(futures)}
    results: list[Any] = [None] * n
    pending = set(futures)
    finished = 0
    try:
        while pending:
            if cancel is not None and cancel.is_set():
                raise Cancelled("cancelled")
            ready, pending = concurrent.futures.wait(
                pending, timeout=0.2, return_when=concurrent.futures.FIRST_COMPLETED
            )
            for f in ready:
                results[index[f]] = f.result()
                finished += 1
                if done is not None:
                    done(finished, n)
    except BaseException:
        for f in pending:
            f.cancel()
        raise
    return results
