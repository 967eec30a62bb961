"""Reintroduce known physics errors in a copy of the package and check the tests catch each.

Each mutation is applied to a temporary copy of ``auvtui/`` (the working tree is never
touched); the physics tests then run against the copy in a child process and must fail.
The unmutated copy runs first and must pass, so a failure means the mutation was seen.

    python tools/mutation_check.py            # exit 0: every mutation made a test fail

The mutations are the three errors that once passed every non-TUI test (issue 12):
the sign of (Iy - Ix) p q in Eq. (6), the sign of m w p in Eq. (2), and K_vdot placed at
(Y, p_dot) instead of (K, v_dot) in Eq. (1).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# (name, file in auvtui/, text to find (exactly once), replacement)
MUTATIONS = [
    (
        "sign of (Iy - Ix) p q in Eq. (6)",
        "model/dynamics.py",
        "fN = -(Iy - Ix) * p * q",
        "fN = (Iy - Ix) * p * q",
    ),
    (
        "sign of m w p in Eq. (2)",
        "model/dynamics.py",
        "fY = -m * u * r + m * w * p",
        "fY = -m * u * r - m * w * p",
    ),
    (
        "K_vdot at (Y, p_dot) instead of (K, v_dot)",
        "model/dynamics.py",
        'AddedMass("K_vdot", 2, 0, 4)',
        'AddedMass("K_vdot", 0, 2, 4)',
    ),
]
# the fast tests that guard the physics (no numba compile, a few seconds)
TESTS = ["tests/model/test_physics.py"]


def run_tests(copy: Path, tests: list[str]) -> tuple[int, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(copy)
    env["AUVTUI_JIT_CACHE"] = "0"
    cmd = [
        sys.executable,
        "-m",
        "pytest",
        "-q",
        "-x",
        "-p",
        "no:cacheprovider",
        "--no-header",
        *[str(copy / t) for t in tests],
    ]
    out = subprocess.run(cmd, cwd=copy, env=env, capture_output=True, text=True, timeout=600)
    return out.returncode, out.stdout + out.stderr


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tests", nargs="*", default=TESTS, help="test files to run per mutation")
    args = parser.parse_args(argv)
    failures = 0
    with tempfile.TemporaryDirectory(prefix="auvtui-mutation-") as tmp:
        base = Path(tmp) / "base"
        ignore = shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc", "__snapshots__")
        shutil.copytree(ROOT / "auvtui", base / "auvtui", ignore=ignore)
        shutil.copytree(ROOT / "tests", base / "tests", ignore=ignore)
        shutil.copytree(ROOT / "models", base / "models", ignore=ignore)
        shutil.copy(ROOT / "pyproject.toml", base / "pyproject.toml")
        check = subprocess.run(
            [sys.executable, "-c", "import auvtui; print(auvtui.__file__)"],
            cwd=base,
            env={**os.environ, "PYTHONPATH": str(base)},
            capture_output=True,
            text=True,
        )
        if not check.stdout.strip().startswith(str(base)):
            print(f"the copy is not the package imported: {check.stdout.strip()}", file=sys.stderr)
            return 2
        code, text = run_tests(base, args.tests)
        if code != 0:
            print("the unmutated copy fails the tests; nothing can be concluded:\n" + text)
            return 2
        print(f"unmutated: {', '.join(args.tests)} pass")
        for name, filename, old, new in MUTATIONS:
            copy = Path(tmp) / "mutant"
            if copy.exists():
                shutil.rmtree(copy)
            shutil.copytree(base, copy)
            target = copy / "auvtui" / filename
            source = target.read_text()
            if source.count(old) != 1:
                print(
                    f"FAIL  {name}: {old!r} occurs {source.count(old)} times in {filename} "
                    "(update the mutation to the current source)"
                )
                failures += 1
                continue
            target.write_text(source.replace(old, new))
            started = time.perf_counter()
            code, text = run_tests(copy, args.tests)
            seconds = time.perf_counter() - started
            failed = [
                line.split(" ", 1)[1].split(" - ")[0]
                for line in text.splitlines()
                if line.startswith("FAILED ")
            ]
            if code == 0:
                print(f"FAIL  {name}: no test failed ({seconds:.1f} s)")
                failures += 1
            else:
                shown = ", ".join(Path(f).name for f in failed) or f"pytest exit {code}"
                print(f"ok    {name}: caught by {shown} ({seconds:.1f} s)")
    print(f"{len(MUTATIONS) - failures}/{len(MUTATIONS)} mutations caught")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
