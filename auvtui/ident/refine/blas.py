"""OpenBLAS on one thread while the refinement runs (numba kernels take both cores)."""

from __future__ import annotations

import contextlib
import ctypes
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

_BLAS_LOCK = threading.Lock()


_BLAS_DEPTH = 0


_BLAS_SAVED: list[tuple[Callable[[int], Any], int]] = []


def openblas_handles() -> list[tuple[Callable[[int], Any], Callable[[], int]]]:
    """(set, get) thread-count functions of every OpenBLAS loaded in this process (numpy
    and scipy each bring their own), found in /proc/self/maps; [] elsewhere."""
    if not sys.platform.startswith("linux"):
        return []
    paths: list[str] = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as f:
            for line in f:
                name = line.rstrip("\n").split(maxsplit=5)[-1]
                if "openblas" in name.rsplit("/", 1)[-1].lower() and name not in paths:
                    paths.append(name)
    except OSError:
        return []
    out: list[tuple[Callable[[int], Any], Callable[[], int]]] = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix, suffix in (("scipy_", "64_"), ("scipy_", ""), ("", "64_"), ("", "")):
            setter = getattr(lib, f"{prefix}openblas_set_num_threads{suffix}", None)
            getter = getattr(lib, f"{prefix}openblas_get_num_threads{suffix}", None)
            if setter is not None and getter is not None:
                getter.restype = ctypes.c_int
                setter.argtypes = [ctypes.c_int]
                out.append((setter, getter))
                break
    return out


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread. The refinement alternates parallel
    numba kernels (both cores) with BLAS calls on tall matrices (61,000 x 31 at 50 Hz);
    multi-threaded BLAS on the shared 2-core machine then waits for a busy core at every
    call: measured 26 s wall with the default threads against 10 s with one."""
    global _BLAS_DEPTH
    with _BLAS_LOCK:
        if _BLAS_DEPTH == 0:
            _BLAS_SAVED.clear()
            for setter, getter in openblas_handles():
                _BLAS_SAVED.append((setter, int(getter())))
                setter(1)
        _BLAS_DEPTH += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS_DEPTH -= 1
            if _BLAS_DEPTH == 0:
                for setter, n in _BLAS_SAVED:
                    setter(n)
                _BLAS_SAVED.clear()
