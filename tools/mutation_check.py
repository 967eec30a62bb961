"""Put known errors into a copy of the tree, one at a time, and check the fast tests catch each.

The errors are listed in ``tools/mutations.yaml`` (file, exact old text, new text, what it
breaks, the test files or test ids that guard it). Each is applied to a copy of the tree
(the working tree is never touched); its tests then run against the copy in a child process
with the fast subset's marker (``-m "not tui and not slow"``) and must fail. The unmutated
copy runs the same tests first and must pass, so a failure means the error was seen.

    python tools/mutation_check.py               # exit 0: every mutation made a fast test fail
    python tools/mutation_check.py --list        # the mutations and their tests
    python tools/mutation_check.py --only knot   # the mutations whose name contains "knot"
    python tools/mutation_check.py --jobs 1      # one copy at a time (default: 2)

Exit status 1 when a mutation survives, its old text is not found exactly once, or it
breaks the collection instead of a test; 2 when the unmutated copy fails. Compiled numba
kernels are cached per copy and restored after each mutation, so only a mutation of a
kernel's source compiles again.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
MUTATIONS = ROOT / "tools" / "mutations.yaml"
#: what the copy holds (the package, its tests and what the tests read)
COPIED = ("auvtui", "tests", "docs", "tools", "pyproject.toml")
MARKERS = "not tui and not slow"
IGNORED = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "*.pyc", ".hypothesis")


@dataclass(frozen=True)
class Mutation:
    name: str
    file: str
    old: str
    new: str
    breaks: str
    tests: tuple[str, ...]


def load(path: Path = MUTATIONS) -> list[Mutation]:
    """The mutations of the data file; a malformed entry is an error naming it."""
    data = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(data, list):
        raise SystemExit(f"{path}: expected a list of mutations")
    out = []
    keys = ("name", "file", "old", "new", "breaks", "tests")
    for k, item in enumerate(data):
        if not isinstance(item, dict) or set(item) != set(keys):
            raise SystemExit(f"{path}: entry {k}: expected exactly the keys {', '.join(keys)}")
        tests = item["tests"]
        if not isinstance(tests, list) or not tests:
            raise SystemExit(f"{path}: entry {k} ({item['name']}): tests must be a non-empty list")
        name, file, old, new, breaks = (str(item[key]) for key in keys[:5])
        out.append(Mutation(name, file, old, new, breaks, tuple(str(t) for t in tests)))
    names = [m.name for m in out]
    if len(set(names)) != len(names):
        raise SystemExit(f"{path}: two mutations share a name")
    return out


class Copy:
    """One copy of the tree at a fixed path, with its own numba cache."""

    def __init__(self, where: Path) -> None:
        self.root = where / "tree"
        self.cache = where / "numba"
        self.saved = where / "numba-saved"
        for name in COPIED:
            src = ROOT / name
            if src.is_dir():
                shutil.copytree(src, self.root / name, ignore=IGNORED)
            else:
                shutil.copy2(src, self.root / name)

    def env(self) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AUVTUI_JIT_CACHE")}
        env.update(PYTHONPATH=str(self.root), NUMBA_CACHE_DIR=str(self.cache), PYTHONDONTWRITEBYTECODE="1")
        return env

    def imports_itself(self) -> str | None:
        """None when ``import auvtui`` in the copy imports the copy, else what it imports."""
        out = subprocess.run(
            [sys.executable, "-c", "import auvtui; print(auvtui.__file__)"],
            cwd=self.root,
            env=self.env(),
            capture_output=True,
            text=True,
        )
        found = out.stdout.strip()
        return None if found.startswith(str(self.root)) else found or out.stderr.strip()

    def run(self, tests: tuple[str, ...]) -> tuple[int, str, float]:
        """(pytest's exit status, its output, seconds) for ``tests`` of the fast subset."""
        cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider"]
        cmd += ["--no-header", "-m", MARKERS, *tests]
        started = time.perf_counter()
        out = subprocess.run(cmd, cwd=self.root, env=self.env(), capture_output=True, text=True, timeout=900)
        return out.returncode, out.stdout + out.stderr, time.perf_counter() - started

    def save_cache(self) -> None:
        if self.cache.exists():
            shutil.copytree(self.cache, self.saved)

    def restore_cache(self) -> None:
        shutil.rmtree(self.cache, ignore_errors=True)
        if self.saved.exists():
            shutil.copytree(self.saved, self.cache)


def failed_tests(text: str) -> list[str]:
    return [
        line.split(" ", 1)[1].split(" - ")[0].split("::")[-1]
        for line in text.splitlines()
        if line.startswith("FAILED ")
    ]


def check(copy: Copy, m: Mutation) -> tuple[bool, str]:
    """(caught, the line to print) for one mutation, applied to ``copy`` and undone."""
    target = copy.root / m.file
    source = target.read_bytes()
    text = source.decode("utf-8")
    count = text.count(m.old)
    if count != 1:
        return False, f"FAIL  {m.name}: the old text occurs {count} times in {m.file} (update the entry)"
    stat = target.stat()
    try:
        target.write_text(text.replace(m.old, m.new), encoding="utf-8")
        code, out, seconds = copy.run(m.tests)
    finally:
        target.write_bytes(source)
        os.utime(target, ns=(stat.st_atime_ns, stat.st_mtime_ns))
        copy.restore_cache()
    if code == 1:
        shown = ", ".join(failed_tests(out)) or "a test"
        return True, f"ok    {m.name}: caught by {shown} ({seconds:.1f} s)"
    if code == 0:
        return False, f"FAIL  {m.name}: no test failed ({', '.join(m.tests)}; {seconds:.1f} s)"
    if code == 5:
        return False, f"FAIL  {m.name}: no fast test selected from {', '.join(m.tests)}"
    tail = "\n      ".join(out.strip().splitlines()[-5:])
    return False, f"FAIL  {m.name}: pytest exit {code}, not a failing test:\n      {tail}"


def worker(where: Path, mutations: list[Mutation], lock: threading.Lock) -> tuple[int, int, str | None]:
    """Copy the tree, run the unmutated tests, then each mutation. (caught, checked, error)."""
    copy = Copy(where)
    wrong = copy.imports_itself()
    if wrong is not None:
        return 0, 0, f"the copy is not the package imported: {wrong}"
    tests = tuple(dict.fromkeys(t for m in mutations for t in m.tests))
    code, out, seconds = copy.run(tests)
    if code != 0:
        return 0, 0, f"the unmutated copy fails its tests (exit {code}); nothing can be concluded:\n{out}"
    copy.save_cache()
    with lock:
        print(f"unmutated: {len(tests)} test files and tests pass ({seconds:.1f} s)", flush=True)
    caught = 0
    for m in mutations:
        ok, line = check(copy, m)
        caught += ok
        with lock:
            print(line, flush=True)
    return caught, len(mutations), None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--file", type=Path, default=MUTATIONS, help="the mutations (YAML)")
    parser.add_argument("--only", default="", help="only the mutations whose name contains this")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--jobs", type=int, default=2, help="copies checked side by side (default 2)")
    args = parser.parse_args(argv)
    mutations = [m for m in load(args.file) if args.only.lower() in m.name.lower()]
    if args.list:
        for m in mutations:
            print(f"{m.name}\n    {m.file}: {m.breaks}\n    tests: {', '.join(m.tests)}")
        print(f"{len(mutations)} mutations")
        return 0
    if not mutations:
        print(f"no mutation's name contains {args.only!r}")
        return 1
    jobs = max(1, min(args.jobs, len(mutations)))
    # heavier mutations (more test files) first, dealt round-robin over the copies
    order = sorted(mutations, key=lambda m: -len(m.tests))
    shares = [order[k::jobs] for k in range(jobs)]
    lock = threading.Lock()
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="auvtui-mutation-") as tmp, ThreadPoolExecutor(jobs) as pool:
        futures = [pool.submit(worker, Path(tmp) / f"copy{k}", share, lock) for k, share in enumerate(shares)]
        results = [f.result() for f in futures]
    errors = [e for _, _, e in results if e]
    for e in errors:
        print(e)
    caught = sum(c for c, _, _ in results)
    total = sum(n for _, n, _ in results)
    child = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(
        f"{caught}/{total} mutations caught ({time.perf_counter() - started:.0f} s, "
        f"{child.ru_utime + child.ru_stime:.0f} s of CPU in the test runs)"
    )
    if errors:
        return 2
    return 0 if caught == len(mutations) else 1


if __name__ == "__main__":
    sys.exit(main())
