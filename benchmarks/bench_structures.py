"""Model structures on a foreign vehicle: validation fits with and without the structure options.

Run: python benchmarks/bench_structures.py [SESSION.yaml] [--refine none,auto] [--variant NAME ...]

SESSION is a log session of a vehicle that is not auvtui's model (default: the noise-free
PythonVehicleSimulator remus100 logs of ``tools/make_foreign_logs.py``,
``/work/foreign/pvs-remus100/clean/session.yaml``). Each variant changes the session's
identification block (and for some moves logs from validation to training); every variant is
run with each ``--refine`` setting. Printed per variant: psi / r fit % (and u in 6-DOF) on the
validation logs the issue names (zigzag 10/10, turn 10, the zigzags at the other speeds, the
rpm step, the autopilot run; starboard runs: the port ones mirror them), the refinement's cost
from its start, and the run time.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session

DEFAULT = "/work/foreign/pvs-remus100/clean/session.yaml"
#: name -> (identification changes, labels of validation logs moved to training)
VARIANTS: dict[str, tuple[dict[str, Any], tuple[str, ...]]] = {
    "seed model": ({}, ()),
    "propeller_torque": ({"extra_terms": ("propeller_torque",)}, ()),
    "propeller_torque+biases": ({"extra_terms": ("propeller_torque", "biases")}, ()),
    "free h": ({"free": ("h",)}, ()),
    "select": ({"terms": "select"}, ()),
    "6dof": ({"model": "6dof"}, ()),
    "6dof, rpm step trained": ({"model": "6dof"}, ("rpm step",)),
    "seed, 3 speeds trained": ({}, ("10/10 stbd 1.16", "10/10 stbd 2.53")),
    "speed_damping, 3 speeds trained": (
        {"extra_terms": ("speed_damping",)},
        ("10/10 stbd 1.16", "10/10 stbd 2.53"),
    ),
}
#: the validation logs shown (substrings of their labels)
SHOWN = (
    "zigzag 10/10 stbd",
    "turn 10 deg stbd",
    "zigzag 10/10 stbd 1.16",
    "zigzag 20/20 stbd 1.16",
    "zigzag 10/10 stbd 2.53",
    "zigzag 20/20 stbd 2.53",
    "rpm step",
    "autopilot",
)


def _label_of(label: str) -> str | None:
    # the longest shown label contained in the log's label (so "zigzag 10/10 stbd" does not
    # also stand for its 1.16 m/s namesake)
    hits = [s for s in SHOWN if s in label]
    return max(hits, key=len) if hits else None


def run_variant(path: str, changes: dict[str, Any], moved: tuple[str, ...], refine: str) -> dict[str, Any]:
    s = load_session(path)
    if moved:
        tr, va = list(s.training), list(s.validation)
        for lab in moved:
            entry = next(v for v in va if lab in v.label())
            va.remove(entry)
            tr.append(entry)
        s = s.replace(training=tuple(tr), validation=tuple(va))
    s = s.replace(identification=s.identification.replace(refine=refine, **changes))
    t = time.perf_counter()
    res = run_session(s)
    out: dict[str, Any] = {"seconds": time.perf_counter() - t, "fits": {}}
    ref = res.identification.refinement
    out["cost"] = f"{ref.cost_start:.3g} -> {ref.cost:.3g}" if ref is not None else "-"
    for v in res.validation:
        key = _label_of(v.maneuver)
        if key is None or key in out["fits"]:
            continue
        f = v.fit_pct
        cell = "diverged" if v.error else f"{f.get('psi', math.nan):.1f} / {f.get('r', math.nan):.1f}"
        if "u" in f:
            cell += f" (u {f['u']:.0f})"
        out["fits"][key] = cell
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("session", nargs="?", default=DEFAULT)
    ap.add_argument("--refine", default="none,auto", help="identification.refine settings, comma separated")
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS))
    args = ap.parse_args(argv)
    names = args.variant or list(VARIANTS)
    print(f"{args.session}: psi / r fit % per validation log (u fit % in 6-DOF)")
    for refine in args.refine.split(","):
        print(f"\n### refine: {refine}\n")
        print("| variant | " + " | ".join(SHOWN) + " | cost | s |")
        print("| --- | " + " | ".join("---" for _ in SHOWN) + " | --- | --- |")
        for name in names:
            changes, moved = VARIANTS[name]
            r = run_variant(args.session, changes, moved, refine)
            cells = [r["fits"].get(k, "(trained)" if any(m in k for m in moved) else "-") for k in SHOWN]
            print(f"| {name} | " + " | ".join(cells) + f" | {r['cost']} | {r['seconds']:.0f} |", flush=True)


if __name__ == "__main__":
    main()
