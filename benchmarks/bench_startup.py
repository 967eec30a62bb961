"""First-run cost of ``auvtui --batch`` on the default session: cold and warm start;
and the TUI's first paint.

Cold: a fresh, empty numba cache (``NUMBA_CACHE_DIR`` pointing at a new folder), so every
kernel the run needs is compiled. Warm: the same command again on that cache. Each run is
a child process timed from start to exit (Python start-up and imports included); the
script prints every repeat and the medians, and the import time alone for comparison.

First paint (``--tui``): ``auvtui`` is started in a pseudo-terminal of 80x24 and timed from
the start of the process to the first complete frame on the terminal (the bytes of the
header, the tab labels and the footer's last row written); with an empty cache the
header then says "preparing the simulator (first run only)" until the simulator is
compiled, and the time until that state clears is printed too. The app is then ended.

    python benchmarks/bench_startup.py [--repeats 3] [--session NAME] [--tui | --tui-only]
"""

from __future__ import annotations

import argparse
import fcntl
import os
import pty
import re
import resource
import select
import signal
import statistics
import struct
import subprocess
import sys
import tempfile
import termios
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


PREPARING = b"preparing the simulator (first run only)"


def first_paint(cmd: list[str], env: dict[str, str], timeout: float = 60.0) -> tuple[float, float | None]:
    """(seconds to the first complete frame, seconds until the preparing state was
    cleared or None when it was never shown) of ``cmd`` in an 80x24 pseudo-terminal."""
    started = time.perf_counter()
    pid, fd = pty.fork()
    if pid == 0:  # the child: the app on the terminal
        os.execvpe(cmd[0], cmd, env)
    fcntl.ioctl(fd, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    out = b""
    painted = cleared = None
    preparing_at = -1
    try:
        while time.perf_counter() - started < timeout:
            ready, _, _ = select.select([fd], [], [], 0.05)
            if ready:
                try:
                    chunk = os.read(fd, 1 << 16)
                except OSError:
                    break
                out += chunk
            now = time.perf_counter() - started
            if painted is None and b"Parameters" in out and b"auvtui" in out and b"\x1b[24;" in out:
                painted = now
            if preparing_at < 0 and PREPARING in out:
                preparing_at = len(out)
            if painted is not None and preparing_at < 0 and now - painted > 3.0:
                break  # warm: the state never showed
            if preparing_at >= 0 and cleared is None:
                # the header row redrawn with the session name instead of the state
                tail = out[preparing_at:]
                header_rows = re.findall(rb"\x1b\[1;1H(.{0,800}?)\r\n", tail, re.S)
                if any(PREPARING not in row and b"auvtui -" in row for row in header_rows):
                    cleared = now
                    break
    finally:
        os.kill(pid, signal.SIGTERM)
        os.waitpid(pid, 0)
        os.close(fd)
    if painted is None:
        raise SystemExit(f"no first frame within {timeout:.0f} s: {out[-300:]!r}")
    return painted, cleared


def tui_figures(repeats: int, base: dict[str, str], session: str | None) -> None:
    tui = [sys.executable, "-m", "auvtui"] + ([session] if session else [])
    env = {**base, "TERM": "xterm-256color", "COLUMNS": "80", "LINES": "24"}
    warm, cold, ready = [], [], []
    for k in range(repeats):
        with tempfile.TemporaryDirectory(prefix="auvtui-numba-") as cache:
            fresh = {**env, "NUMBA_CACHE_DIR": cache}
            paint, done = first_paint(tui, fresh)
            cold.append(paint)
            ready.append(done if done is not None else float("nan"))
            warm.append(first_paint(tui, fresh)[0])
        print(
            f"tui repeat {k + 1}: first paint {cold[-1]:.2f} s on an empty cache (preparing state "
            f"cleared at {ready[-1]:.1f} s), {warm[-1]:.2f} s on the warm cache",
            flush=True,
        )
    print(
        f"tui median over {repeats}: first paint {statistics.median(warm):.2f} s warm, "
        f"{statistics.median(cold):.2f} s on an empty cache (target <= 1 s); the preparing state "
        f"shown until {statistics.median(ready):.1f} s; load average {os.getloadavg()[0]:.1f}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--session", default=None, help="session (default: the embedded default)")
    parser.add_argument("--tui", action="store_true", help="also the TUI's first paint")
    parser.add_argument("--tui-only", action="store_true", help="only the TUI's first paint")
    args = parser.parse_args()
    batch = [sys.executable, "-m", "auvtui", "--batch", "--quiet"] + ([args.session] if args.session else [])
    base = {k: v for k, v in os.environ.items() if k not in ("AUVTUI_JIT_CACHE", "NUMBA_CACHE_DIR")}
    if args.tui or args.tui_only:
        tui_figures(args.repeats, base, args.session)
        if args.tui_only:
            return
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
