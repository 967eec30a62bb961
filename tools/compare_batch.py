"""Batch outputs of two checkouts, file by file: the same bytes apart from what differs
between any two runs.

    python tools/compare_batch.py --base /work/wt/base [--head .] [--examples a b] [--keep DIR]

Runs ``CHECKOUT/.venv/bin/auvtui --batch EXAMPLE --out DIR --quiet`` for every bundled
example (``--list-examples`` of the head) in both checkouts, then compares the file lists
and every file's text with the run-dependent parts masked: the version string, wall times
(``seconds:``, ``timings_s``, the report's ``fit s`` column and refinement seconds), the peak memory and
the checkout's own path (a log entry's absolute file). ``manifest.json`` is checked in each
folder against the files it lists (size and SHA-256), then compared by its file names.

Prints one line per example and each difference; exits 1 when any output differs.
The base checkout needs its own venv (``python3 -m venv .venv && .venv/bin/pip install -e .``).
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: (pattern, replacement) applied to every text file before comparing
MASKS: tuple[tuple[str, str], ...] = (
    (r"auvtui \d+\.\d+\.\d+\S*", "auvtui <version>"),
    (r"(?m)^(\s*(?:tool|version|auvtui_version): ).*$", r"\1<version>"),
    (r"(?m)^(\s*seconds: ).*$", r"\1<seconds>"),
    (r"(?m)^(\s*peak_memory_mb: ).*$", r"\1<memory>"),
    (r"(?m)^(\s*estimated_memory_mb: ).*$", r"\1<memory>"),
    (r"peak \d+ MB", "peak <memory> MB"),
    (r"Jacobians, [0-9.]+ s", "Jacobians, <seconds> s"),
    # the report's per-equation table: the last column before the note is the fit's seconds
    (r"(?m)^([YZKMN] \([a-z]+\) .*?  +)(\d+\.\d{3})(  |$)", r"\1<s>\3"),
)


#: results.yaml's block of stage wall times
TIMINGS = re.compile(r"(?m)^timings_s:\n(?:  [a-z_]+: [^\n]*\n)+")


def masked(text: str, root: Path) -> str:
    text = text.replace(str(root.resolve()), "<checkout>")
    for pattern, repl in MASKS:
        text = re.sub(pattern, repl, text)
    return TIMINGS.sub(lambda m: re.sub(r"(?m)^(  [a-z_]+: ).*$", r"\1<seconds>", m.group(0)), text)


def run(checkout: Path, example: str, out: Path) -> tuple[int, float]:
    started = time.perf_counter()
    proc = subprocess.run(
        [str(checkout / ".venv" / "bin" / "auvtui"), "--batch", example, "--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        cwd=checkout,
        check=False,
    )
    (out.parent / f"{out.name}.stdout").write_text(proc.stdout)
    (out.parent / f"{out.name}.stderr").write_text(proc.stderr)
    return proc.returncode, time.perf_counter() - started


def manifest_problems(folder: Path) -> list[str]:
    """Every file the manifest lists has its size and hash; nothing else is in the folder."""
    data = json.loads((folder / "manifest.json").read_text())
    out = []
    listed = set()
    for entry in data["files"]:
        path = folder / entry["path"]
        listed.add(entry["path"])
        blob = path.read_bytes()
        if len(blob) != entry["size"] or hashlib.sha256(blob).hexdigest() != entry["sha256"]:
            out.append(f"{path}: size or SHA-256 differ from manifest.json")
    present = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
    for extra in sorted(present - listed - {"manifest.json"}):
        out.append(f"{folder / extra}: not in manifest.json")
    return out


def compare(base: Path, head: Path, base_root: Path, head_root: Path) -> list[str]:
    names_a = {p.relative_to(base).as_posix() for p in base.rglob("*") if p.is_file()}
    names_b = {p.relative_to(head).as_posix() for p in head.rglob("*") if p.is_file()}
    out = [f"only in base: {n}" for n in sorted(names_a - names_b)]
    out += [f"only in head: {n}" for n in sorted(names_b - names_a)]
    out += manifest_problems(base) + manifest_problems(head)
    for name in sorted(names_a & names_b):
        if name == "manifest.json":
            a = [e["path"] for e in json.loads((base / name).read_text())["files"]]
            b = [e["path"] for e in json.loads((head / name).read_text())["files"]]
            if a != b:
                out.append(f"{name}: lists {a} against {b}")
            continue
        ta = masked((base / name).read_text(), base_root)
        tb = masked((head / name).read_text(), head_root)
        if ta != tb:
            diff = difflib.unified_diff(ta.splitlines(), tb.splitlines(), "base/" + name, "head/" + name, n=0)
            out.append("\n".join(list(diff)[:40]))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, required=True, help="the other checkout (with its .venv)")
    ap.add_argument("--head", type=Path, default=Path(__file__).resolve().parents[1])
    ap.add_argument("--examples", nargs="*", help="default: every bundled example of the head")
    ap.add_argument("--keep", type=Path, help="write the outputs here (default: a temporary folder)")
    args = ap.parse_args(argv)
    examples = args.examples or [
        line.split()[0]
        for line in subprocess.run(
            [str(args.head / ".venv" / "bin" / "auvtui"), "--list-examples"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.splitlines()
    ]
    work = args.keep or Path(tempfile.mkdtemp(prefix="compare-batch-"))
    work.mkdir(parents=True, exist_ok=True)
    failed = False
    for example in examples:
        results = {}
        for side, root in (("base", args.base), ("head", args.head)):
            results[side] = run(root, example, work / f"{side}-{example}")
        (code_a, s_a), (code_b, s_b) = results["base"], results["head"]
        problems = [] if code_a == code_b else [f"exit codes differ: {code_a} against {code_b}"]
        problems += compare(work / f"base-{example}", work / f"head-{example}", args.base, args.head)
        stdout_a = masked((work / f"base-{example}.stdout").read_text(), args.base)
        stdout_b = masked((work / f"head-{example}.stdout").read_text(), args.head)
        if stdout_a != stdout_b:
            problems.append("stdout (the report) differs")
        files = sum(1 for p in (work / f"head-{example}").rglob("*") if p.is_file())
        verdict = "identical" if not problems else f"{len(problems)} differences"
        print(f"{example:18s} exit {code_b}, {files} files: {verdict} (base {s_a:.1f} s, head {s_b:.1f} s)")
        for line in problems:
            print("  " + line.replace("\n", "\n  "))
        failed |= bool(problems)
    print(f"outputs in {work}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
