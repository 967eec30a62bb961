"""Shared fixtures: the bundled vehicles and the paper's speed."""

import os
from pathlib import Path

import pytest

from auvtui.sessions.files import load_vehicle
from auvtui.sim.simulate import speed_m_s


@pytest.fixture(scope="session")
def nps():
    return load_vehicle("npsauv2")


@pytest.fixture(scope="session")
def remus():
    return load_vehicle("remus100")


@pytest.fixture(scope="session")
def U6():
    """The seed paper's 6 knots in m/s."""
    return speed_m_s(6.0)


def pytest_xdist_auto_num_workers(config):
    """``-n auto`` (pyproject's addopts): one worker per core, and one more. Most TUI
    tests spend a third of their time in Pilot's idle waits (after each key it sleeps
    until a 20 ms slice passes with no work), which the extra worker fills; the core's
    tests are mostly single-threaded numerics. ``-n 0`` runs
    everything in this process (a debugger, ``-x`` on one test)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return cores + 1


def pytest_collection_finish(session):
    """Every test module is imported: numpy, scipy, numba, textual and hypothesis are a
    heap of some 10^5 long-lived objects that each full collection walked (0.12 s, a
    dozen times in a worker's TUI tests). Frozen, the collector skips them; the tests'
    own garbage (Textual's widget cycles) is collected as before, in larger batches."""
    import gc

    import hypothesis.internal.observability  # noqa: F401 - see pytest_sessionfinish

    gc.collect()
    gc.freeze()
    gc.set_threshold(*GC_THRESHOLDS)


@pytest.hookimpl(tryfirst=True)
def pytest_sessionfinish(session, exitstatus):
    """A worker must end within 5 s of its last test, or execnet sends it a SIGINT (the
    KeyboardInterrupt, raised in whatever runs then, hypothesis's gc callback say, ended
    the run with a traceback warning although every test passed). Its end was slow: the
    hypothesis plugin imported hypothesis for its summary (imported above, with the rest,
    before the first test), and pytest's last collections walked every object the tests
    left (frozen now: the process ends, nothing needs freeing). Then the controller checks
    that no test left files in the repository (see :func:`left_files_check`)."""
    import gc

    gc.freeze()
    left_files_check(session)


GC_THRESHOLDS = (50_000, 20, 10)  # CPython's are (700, 10, 10)

REPO = Path(__file__).resolve().parents[1]
LEFT_FILES = pytest.StashKey[set]()


def repo_files() -> set[str]:
    """The repository's top-level and tests/ entries a test could leave behind (hidden
    folders and caches aside)."""
    out = set()
    for folder in (REPO, REPO / "tests"):
        for name in os.listdir(folder):
            if not name.startswith(".") and name != "__pycache__":
                out.add(str((folder / name).relative_to(REPO)))
    return out


def pytest_sessionstart(session):
    if not hasattr(session.config, "workerinput"):  # the controller (or a run without xdist)
        session.config.stash[LEFT_FILES] = repo_files()


def left_files_check(session) -> None:
    """A test that leaves files in the repository is a defect: the run fails naming them."""
    if hasattr(session.config, "workerinput") or LEFT_FILES not in session.config.stash:
        return
    new = sorted(repo_files() - session.config.stash[LEFT_FILES])
    if new:
        session.config.get_terminal_writer().line()
        session.config.get_terminal_writer().line(
            f"tests left files in the repository (a test must write under tmp_path): {', '.join(new)}",
            red=True,
        )
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_collection_modifyitems(config, items):
    """The tests under ``tests/tui/`` carry the ``tui`` marker; long ones are marked
    ``@pytest.mark.slow`` where they stand: ``-m "not tui"`` is every core test,
    ``-m "not tui and not slow"`` the fast core."""
    for item in items:
        if TUI_TESTS in Path(str(item.fspath)).resolve().parents:
            item.add_marker(pytest.mark.tui)


TUI_TESTS = Path(__file__).resolve().parent / "tui"


@pytest.fixture(autouse=True)
def tui_without_animations(request, monkeypatch):
    """TUI tests run without animations: Pilot's key presses wait for every animation
    to end, and each pane switch would wait 0.3 s for the sliding tab underline (the
    frame after it is the same). ``TEXTUAL_ANIMATIONS=none`` as App reads it."""
    if request.node.get_closest_marker("tui") is None:
        return
    import textual.constants

    monkeypatch.setattr(textual.constants, "TEXTUAL_ANIMATIONS", "none")


@pytest.fixture(autouse=True)
def state_dir(tmp_path, monkeypatch):
    """Recovery files of sessions without a file go to a fresh folder per test (never the
    user's own state folder); NO_COLOR is unset unless a test sets it. Every test runs in its
    own tmp_path, so a relative path it writes (a TUI save-as or export typed by the key fuzz,
    a CLI ``--out``) never lands in the repository."""
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "state"
    monkeypatch.setenv("AUVTUI_STATE_DIR", str(folder))
    monkeypatch.delenv("NO_COLOR", raising=False)
    return folder
