"""The numba disk cache follows the physics sources: an edit of dynamics.py is compiled.

A copy of the package is run in a child process (so its cache is real and on disk),
its ``dynamics.py`` is edited, and a second child must see the edited physics
(numba's own cache would serve the first result again: it keys a kernel on the
kernel's file only).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import auvtui
from auvtui.sim import jitcache

PACKAGE = Path(auvtui.__file__).resolve().parent

# the right-hand side kernel of the simulator at one state: the servo rate of the rudder
# (index 11) comes from dynamics.servo_rate, which the kernel inlines
PROBE = """
import numpy as np
from auvtui.sim.simulate import rhs
x = np.zeros(14)
cmd = np.array([0.1, 0.0, 0.0])
C = np.zeros((5, 31))
minv = np.eye(5)
phys = np.array([2.0, 10.0, 1.0, 1.0, 1.0, 0.0, 5.0, 0.0, 7.0, 0.0, 5.0])  # every entry of PHYS
servo = np.array([[0.5, 0.4, 0.1]] * 3)
out = np.empty(14)
rhs(x, cmd, C, minv, phys, servo, out)
print(repr(float(out[11])))
"""


def _run(root: Path, cache: Path) -> float:
    env = {k: v for k, v in os.environ.items() if k not in ("AUVTUI_JIT_CACHE", "NUMBA_CACHE_DIR")}
    env["PYTHONPATH"] = str(root)
    env["NUMBA_CACHE_DIR"] = str(cache)
    out = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, cwd=root, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    return float(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_an_edit_of_the_inlined_physics_is_compiled(tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(PACKAGE, root / "auvtui", ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    first = _run(root, cache)
    # rate 0.4 rad/s x tanh(0.1 / (0.4 x 0.1)), by hand
    assert first == pytest.approx(0.4 * 0.9866142981514303, rel=1e-12)
    assert any(cache.rglob("*.nbi")), "the first run must have written a disk cache"
    again = _run(root, cache)
    assert again == first  # served from the cache (or compiled to the same)
    dynamics = root / "auvtui" / "model" / "dynamics.py"
    text = dynamics.read_text()
    old = "return rate_rad_s * np.tanh("
    assert text.count(old) == 1
    dynamics.write_text(text.replace(old, "return 2.0 * rate_rad_s * np.tanh("))
    edited = _run(root, cache)
    assert edited == pytest.approx(2.0 * first, rel=1e-12)


def test_every_kernel_module_keys_its_cache_on_dynamics():
    import auvtui.sim.replay
    import auvtui.sim.simulate  # noqa: F401

    dyn = str(PACKAGE / "model" / "dynamics.py")
    for name in ("sim/simulate.py", "sim/replay.py"):
        sources = jitcache.sources_of(str(PACKAGE / name))
        assert sources[0] == str(PACKAGE / name) and dyn in sources
    # every module of the package that compiles with numba goes through kernel_jit
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        if "numba.njit" in text or "@jit" in text:
            assert path.name == "jitcache.py", f"{path.name} compiles without the source-keyed cache"


def test_the_stamp_changes_with_any_listed_source(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    files = (str(a), str(b))
    stamp = jitcache.source_stamp(files)
    assert jitcache.source_stamp(files) == stamp
    b.write_text("y = 3\n")
    assert jitcache.source_stamp(files) != stamp


PROBE_KERNELS = """
from auvtui.sim.jitcache import kernel_jit

njit = kernel_jit(__file__)


@njit
def twice(x):
    return 2.0 * x
"""


def test_kernels_cached_follows_the_disk_cache_and_the_source(tmp_path):
    # what the TUI asks before its first simulation: is the compiled code there, or
    # will the first call compile (the "preparing the simulator" state)?
    import importlib.util

    if not jitcache.CACHE_ENABLED:
        pytest.skip("AUVTUI_JIT_CACHE=0: nothing is ever cached")
    path = tmp_path / "probe_kernels.py"
    path.write_text(PROBE_KERNELS)
    spec = importlib.util.spec_from_file_location("probe_kernels", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert not jitcache.kernels_cached(path)  # registered, never compiled
    assert module.twice(1.5) == 3.0  # compiles and writes numba's index and data
    assert jitcache.kernels_cached(path)
    path.write_text(PROBE_KERNELS + "# an edit\n")  # the index is now for other sources
    assert not jitcache.kernels_cached(path)
    assert not jitcache.kernels_cached(tmp_path / "not_registered.py")


def test_openmp_threads_wait_passively_unless_the_environment_says_otherwise():
    """Idle OpenMP threads sleep at once after each parallel call (the refinement's
    thousands of short ones: spinning threads cost a third of a Monte Carlo refit's CPU); a
    wait policy the user set is kept."""
    env: dict[str, str] = {}
    assert jitcache.quiet_openmp_threads(env) and env == {"OMP_WAIT_POLICY": "PASSIVE"}
    for name, value in (("OMP_WAIT_POLICY", "ACTIVE"), ("GOMP_SPINCOUNT", "100000"), ("KMP_BLOCKTIME", "5")):
        env = {name: value}
        assert not jitcache.quiet_openmp_threads(env) and env == {name: value}
    # a fresh process: set by the import, before numba starts its threads (the first
    # parallel call), and handed to the workers it spawns
    clean = {k: v for k, v in os.environ.items() if k not in jitcache.OPENMP_WAIT}
    probe = (
        "import os; from auvtui.sim.simulate import simulate_many; import numba;"
        "print(os.environ.get('OMP_WAIT_POLICY'))"
    )
    out = subprocess.run([sys.executable, "-c", probe], env=clean, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["PASSIVE"]
