"""The executor of the heavy loops: the same numbers in this process, on a local pool and on a
Dask cluster (a LocalCluster on the loopback interface); --workers, --scheduler and several
sessions in one --batch."""

import math
import os
import subprocess
import sys
import threading

import numpy as np
import pytest

from auvtui.cli import main, session_folders
from auvtui.errors import Cancelled, InputError
from auvtui.executor import (
    INLINE,
    ExecutorSpec,
    InlineExecutor,
    TaskTiming,
    check_workers,
    open_executor,
    run_tasks,
    task_seeds,
)
from auvtui.ident.refine import monte_carlo, refine
from auvtui.ident.refine.options import RefineOptions
from auvtui.model.maneuvers import MultiStep, Zigzag
from auvtui.sim.simulate import simulate

LATERAL = ("Y_v", "Y_r", "N_v", "N_r", "Y_dr", "N_dr")
CHANNELS = ("psi", "r", "v", "p", "phi")


def draw(stream) -> float:
    return float(np.random.default_rng(stream).standard_normal())


def square(x: int) -> int:
    return x * x


def pid_and_spin(k: int) -> tuple[int, int]:
    """(this process's id, k) after about k x 20 ms of CPU work."""
    import os
    import time

    end = time.thread_time() + 0.02 * k
    while time.thread_time() < end:
        pass
    return os.getpid(), k


def test_task_seeds_are_the_spawned_children_whatever_runs_them():
    a, b = task_seeds(7, 5), task_seeds(7, 5)
    assert [draw(s) for s in a] == [draw(s) for s in b]
    direct = [draw(s) for s in np.random.SeedSequence(7).spawn(5)]
    assert [draw(s) for s in a] == direct
    assert len(set(direct)) == 5  # independent streams
    assert [draw(s) for s in task_seeds(7, 3)] == direct[:3]  # task k keeps its stream as n grows


def test_results_come_back_in_submission_order_on_a_pool():
    with open_executor(ExecutorSpec(workers=2), warm=()) as pool:
        assert not isinstance(pool, InlineExecutor)
        assert run_tasks(pool, square, [(k,) for k in range(9)]) == [k * k for k in range(9)]


def test_each_task_is_timed_where_it_ran_in_the_order_of_its_arguments():
    import os

    for spec in (INLINE, ExecutorSpec(workers=2)):
        timings: list[TaskTiming] = []
        with open_executor(spec, warm=()) as pool:
            out = run_tasks(pool, pid_and_spin, [(k,) for k in (5, 0, 3)], timings=timings)
        assert [k for _, k in out] == [5, 0, 3] and len(timings) == 3
        for (pid, k), t in zip(out, timings):
            assert t.worker.endswith(f":{pid}")  # measured in the process that ran it
            # the spin is CPU time of the task's own thread (0.1 s for k = 5, none for k = 0)
            assert 0.02 * k <= t.thread_cpu <= t.cpu + 1e-3 and t.thread_cpu <= t.wall + 0.05
            assert t.thread_cpu < 0.02 * k + 0.05
        assert (out[0][0] == os.getpid()) == (spec is INLINE)


ALLOCATIONS = """
import resource, numpy as np
from auvtui.executor import roomy_malloc

def faults():
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(40):
        np.ones(500_000).sum()  # 4 MB allocated, touched and freed
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before

plain = faults()
with roomy_malloc() as changed:
    faults()
    roomy = faults()
print(changed, plain, roomy, faults())
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_a_worker_whose_malloc_returns_every_block_keeps_them_while_a_task_runs():
    # a Dask worker's environment (MALLOC_TRIM_THRESHOLD_=65536) maps every 4 MB array afresh:
    # about 1,000 page faults each; inside roomy_malloc they come from the heap, and after it
    # the worker's own setting is back
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    out = subprocess.run(
        [sys.executable, "-c", ALLOCATIONS], env=env, capture_output=True, text=True, check=True
    )
    changed, plain, roomy, after = out.stdout.split()
    assert changed == "True"
    assert int(plain) > 40 * 500 and int(after) > 40 * 500  # every array faulted in again
    assert int(roomy) < 0.05 * int(plain)
    env.pop("MALLOC_TRIM_THRESHOLD_")
    env.pop("MALLOC_MMAP_THRESHOLD_", None)
    out = subprocess.run(
        [sys.executable, "-c", ALLOCATIONS], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split()[0] == "False"  # glibc's own dynamic thresholds are left alone


def test_inline_runs_one_at_a_time_and_stops_on_cancel():
    cancel = threading.Event()
    seen = []

    def task(k):
        seen.append(k)
        if k == 2:
            cancel.set()
        return k

    with open_executor(INLINE) as ex, pytest.raises(Cancelled):
        run_tasks(ex, task, [(k,) for k in range(6)], cancel=cancel)
    assert seen == [0, 1, 2]


def test_worker_counts_are_checked():
    assert check_workers(3) == 3
    for bad in (0, -1, 1000, True, 2.5):
        with pytest.raises(InputError, match="1 .. 256"):
            check_workers(bad)


@pytest.fixture(scope="module")
def refined(nps, U6):
    from auvtui.data.record import Record
    from auvtui.sim.measurement import MeasurementModel, measure

    runs = [
        simulate(nps, Zigzag(amplitude_deg=20, duration_s=40), U6, 0.05),
        simulate(nps, MultiStep(surfaces=("rudder",), amplitude_deg=20, seed=5, duration_s=40), U6, 0.05),
    ]
    model = MeasurementModel(preset="low", rate_hz=10.0)
    records = [Record.from_sim(measure(r, model, seed=k)) for k, r in enumerate(runs)]
    options = RefineOptions(channels=CHANNELS)
    res = refine(records, nps, {k: nps.coefficients[k] for k in LATERAL}, LATERAL, model.sigmas, options)
    return records, res, options


def _mc(nps, refined, spec):
    records, res, options = refined
    return monte_carlo(records, nps, res, 4, seed=3, options=options, executor=spec)


@pytest.mark.slow
def test_monte_carlo_gives_the_same_numbers_in_process_and_on_a_pool(nps, refined):
    serial = _mc(nps, refined, INLINE)
    pooled = _mc(nps, refined, ExecutorSpec(workers=2))
    assert serial["stderr"] == pooled["stderr"]  # bit for bit
    assert all(math.isfinite(v) and v > 0 for v in serial["stderr"].values())


@pytest.mark.slow
def test_monte_carlo_on_a_dask_local_cluster_gives_the_same_numbers(nps, refined):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        on_dask = _mc(nps, refined, ExecutorSpec(scheduler=cluster.scheduler_address))
    assert on_dask["stderr"] == _mc(nps, refined, INLINE)["stderr"]


def test_an_unreachable_scheduler_is_one_line(capsys):
    pytest.importorskip("distributed")
    code = main(
        ["--batch", "--quiet", "--scheduler", "tcp://127.0.0.1:9", "--monte-carlo", "2", "trial-logs"]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "--scheduler: cannot reach the Dask scheduler at 'tcp://127.0.0.1:9'" in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--batch", "--quiet", "--workers", "0"], "1 .. 256"),
        (["--batch", "--quiet", "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "not both"),
        (["--workers", "2"], "go with --batch"),
        (["a.yaml", "b.yaml"], "the TUI opens one session"),
    ],
)
def test_executor_flags_are_checked(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_session_folders_are_named_for_their_files_and_kept_apart():
    assert session_folders(["a/run.yaml", "b/run.yaml", "rich-training", "x/My Run.YML"]) == [
        "run",
        "run-2",
        "rich-training",
        session_folders(["My Run"])[0],
    ]


def test_several_sessions_in_one_batch_write_one_folder_each(tmp_path, capsys):
    from auvtui.sessions.files import save_session
    from auvtui.sessions.session import default_session

    paths = []
    for k, amp in enumerate((20, 15)):
        s = default_session().replace(
            name=f"s{k}", training=(Zigzag(amplitude_deg=amp, duration_s=30),), validation=()
        )
        paths.append(str(save_session(s, tmp_path / f"s{k}.yaml").source))
    out = tmp_path / "out"
    code = main(["--batch", "--no-plots", "--workers", "1", *paths, "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert sorted(p.name for p in out.iterdir()) == ["s0", "s1"]
    for k in range(2):
        assert (out / f"s{k}" / "manifest.json").exists()
        assert f"auvtui report: s{k}" in (out / f"s{k}" / "report.txt").read_text()
    assert captured.out.index("auvtui report: s0") < captured.out.index("auvtui report: s1")
    assert "2 of 2 sessions finished" in captured.err


def test_a_refused_session_stops_the_batch_before_any_work(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nspeed_kn: -3\n")
    out = tmp_path / "out"
    assert main(["--batch", "--quiet", "rich-training", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "bad.yaml" in err
    assert not out.exists()
