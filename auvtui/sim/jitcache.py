"""A numba on-disk cache keyed on the physics sources, so an edit is always compiled.

numba's own cache (``cache=True``) keys a compiled function on its own source file
only: a kernel that inlines functions of another module (every kernel inlines the
``register_jitable`` physics of :mod:`auvtui.model.dynamics`) is served stale after an
edit of that module. A kernel module declares its kernels with the decorator this
module makes::

    from . import dynamics
    from .jitcache import kernel_jit

    njit = kernel_jit(__file__, dynamics)   # this file + the modules its kernels inline

    @njit
    def _step(...): ...

    @njit(parallel=True)
    def _many(...): ...

The cache entries of those kernels carry a SHA-256 of the kernel file and of every
listed module's file; when any of them changes the entry is stale and numba
compiles again (and replaces it). ``AUVTUI_JIT_CACHE=0`` turns caching off.
``NUMBA_CACHE_DIR`` moves the cache as for any numba cache; without it the cache
lives in the package's ``__pycache__`` or, when that is not writable, in
``~/.cache/auvtui/numba``.

Importing this module (every kernel module does, before any kernel runs) also sets
``OMP_WAIT_POLICY=PASSIVE`` unless the environment sets a wait policy already
(:data:`OPENMP_WAIT`): numba's OpenMP threading layer reads it when it starts its threads,
at the first parallel call. By default libgomp's idle threads spin for a while after every
parallel call, and the refinement makes thousands of short ones (a replay of each window,
a residual, a Jacobian): on the 2-core machine the spinning thread took 0.5 of the 1.9 CPU
seconds of a Monte Carlo refit, and a busy core's time from the other processes. Passive
threads sleep at once and wake for the next call.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

import numba
from numba.core import config
from numba.core.caching import CacheImpl, _CacheLocator

__all__ = ["kernel_jit", "kernels_cached", "source_stamp", "CACHE_ENABLED", "quiet_openmp_threads"]

#: caching on disk is on unless ``AUVTUI_JIT_CACHE=0``
CACHE_ENABLED = os.environ.get("AUVTUI_JIT_CACHE", "1") != "0"

#: the environment variables that say how idle OpenMP threads wait (GNU and LLVM/Intel):
#: when none is set, OMP_WAIT_POLICY=PASSIVE (module docstring)
OPENMP_WAIT = ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT", "KMP_BLOCKTIME")


def quiet_openmp_threads(environ: Any = os.environ) -> bool:
    """Set ``OMP_WAIT_POLICY=PASSIVE`` in ``environ`` unless it says how OpenMP threads
    wait already; True when it was set. Effective for the OpenMP runtime loaded after it
    (numba loads its threading layer at the first parallel call; a spawned worker process
    inherits the environment)."""
    if any(name in environ for name in OPENMP_WAIT):
        return False
    environ["OMP_WAIT_POLICY"] = "PASSIVE"
    return True


quiet_openmp_threads()

# kernel file (absolute) -> the source files its stamp covers (itself first)
_SOURCES: dict[str, tuple[str, ...]] = {}


def sources_of(kernel_file: str) -> tuple[str, ...]:
    """The source files whose contents key the cache of ``kernel_file``'s kernels: the
    file itself, then the modules its kernels inline (empty before it registered)."""
    return _SOURCES.get(os.path.abspath(kernel_file), ())


def _file_of(dep: ModuleType | str | os.PathLike[str]) -> str:
    if isinstance(dep, ModuleType):
        name = getattr(dep, "__file__", None)
        if name is None:
            raise ValueError(f"module {dep.__name__} has no source file")
        return os.path.abspath(name)
    return os.path.abspath(os.fspath(dep))


def source_stamp(files: tuple[str, ...]) -> str:
    """SHA-256 over the contents of ``files`` (in order): the cache key of a kernel."""
    digest = hashlib.sha256()
    for name in files:
        digest.update(name.encode("utf-8", "surrogateescape"))
        digest.update(b"\0")
        digest.update(Path(name).read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def _writable(path: str) -> bool:
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _cache_folder(py_file: str) -> str:
    """Where the kernels of ``py_file`` are cached: ``NUMBA_CACHE_DIR``, else the
    package's ``__pycache__`` when writable, else ``~/.cache/auvtui/numba``."""
    subpath = _CacheLocator.get_suitable_cache_subpath(py_file)
    cache_dir = getattr(config, "CACHE_DIR", "")
    if cache_dir:
        return os.path.join(cache_dir, subpath)
    in_tree = os.path.join(os.path.dirname(py_file), "__pycache__")
    if _writable(in_tree):
        return in_tree
    return os.path.join(os.path.expanduser("~"), ".cache", "auvtui", "numba", subpath)


def kernels_cached(kernel_file: str | os.PathLike[str]) -> bool:
    """Whether the disk cache holds kernels of the registered ``kernel_file`` compiled
    from its current sources (an index whose stamp matches). False with caching off or
    on a fresh install: the first call of its kernels then compiles (seconds)."""
    own = _file_of(kernel_file)
    sources = _SOURCES.get(own)
    if not CACHE_ENABLED or sources is None:
        return False
    stamp = source_stamp(sources)
    stem = os.path.splitext(os.path.basename(own))[0]
    for index in Path(_cache_folder(own)).glob(f"{stem}.*.nbi"):
        try:
            with open(index, "rb") as f:
                pickle.load(f)  # numba's version
                found = pickle.loads(f.read())[0]
        except Exception:  # noqa: BLE001 - an unreadable index is no cache
            continue
        if found == stamp:
            return True
    return False


class SourceKeyedLocator(_CacheLocator):
    """numba cache locator of the kernels of a registered module: the source stamp
    is the hash of the kernel file and of the modules it inlines."""

    def __init__(self, py_func: Callable[..., Any], py_file: str, sources: tuple[str, ...]) -> None:
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._sources = sources
        self._cache_path = _cache_folder(py_file)

    def get_cache_path(self) -> str:
        return self._cache_path

    def get_source_stamp(self) -> str:
        return source_stamp(self._sources)

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func: Callable[..., Any], py_file: str) -> SourceKeyedLocator | None:
        sources = _SOURCES.get(os.path.abspath(py_file))
        if sources is None:
            return None  # not a registered kernel module: numba's own locators
        self = cls(py_func, py_file, sources)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


if SourceKeyedLocator not in CacheImpl._locator_classes:
    CacheImpl._locator_classes.insert(0, SourceKeyedLocator)  # type: ignore[arg-type]


def kernel_jit(
    kernel_file: str | os.PathLike[str], *inlined: ModuleType | str | os.PathLike[str]
) -> Callable[..., Any]:
    """A ``numba.njit`` for the kernels of ``kernel_file`` whose disk cache follows
    that file and the ``inlined`` modules (or files). Use as ``@njit`` or
    ``@njit(parallel=True, ...)``; ``cache`` is set here."""
    own = _file_of(kernel_file)
    _SOURCES[own] = (own,) + tuple(_file_of(d) for d in inlined)
    for dep in inlined:  # the physics they inline, registered with numba before any compile
        register = getattr(dep, "register_jitables", None)
        if callable(register):
            register()

    def njit(fn: Callable[..., Any] | None = None, **options: Any) -> Any:
        options.setdefault("cache", CACHE_ENABLED)
        if fn is None:
            return numba.njit(**options)
        return numba.njit(**options)(fn)

    return njit
