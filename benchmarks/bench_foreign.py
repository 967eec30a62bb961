"""Foreign vehicles: what the decisions by prediction reach on logs auvtui's model did not make.

Run: python benchmarks/bench_foreign.py [--root /work/foreign] [--seeds 3] [--case NAME ...]
     [--channels psi,r] [--all-logs]

Cases (each a session of /work/foreign, the bundled prior and the fin sign given in it):

* ``pvs-clean``: Fossen's PythonVehicleSimulator remus100, noise-free (``pvs-remus100/clean``);
* ``pvs-noisy``: the same logs with white sensor noise drawn here (gyro 0.1 deg/s, attitude
  0.25 deg, heading 0.5 deg, DVL 0.01 m/s, depth 0.01 m, x/y 0.1 m, fins 0.1 deg: the table of
  tools/make_foreign_logs.py), seed k = child k of ``numpy.random.SeedSequence(2027)``, one
  grandchild per log, so the seeds are independent; the figures are medians over the seeds;
* ``npsauv-clean`` / ``npsauv-noisy``: the NPS AUV II of Healey and Lienard (a near-matched
  vehicle, the npsauv2 prior), likewise;
* ``pvs-reversed``: pvs-clean without its ``scale: {dr: -1}`` (the rudder in PVS's sign): the
  fin sign check must say so before the fit.

``--structure torpedo`` adds to every session's ``identification:`` block the structure a user of a
torpedo AUV would name (:data:`STRUCTURES`): the cross-flow moments M_ww, N_vv and the added mass
freed in the output-error fit (the prior's mass properties are only roughly those of the vehicle).

Printed per case: the exit code ``--batch`` would give and the outcome (per seed), the chosen
candidate, then per validation log and channel the fit % of the prior, the equation-error
estimate, the output-error fit and the chosen model (medians over seeds for the noisy cases),
and the targets of the foreign-vehicle issue with their status.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import make_foreign_logs as mfl  # the tool's noise table and CSV writer

NOISE_SEED = 2027
CASES = {
    "pvs-clean": ("pvs-remus100/clean", False),
    "pvs-noisy": ("pvs-remus100/clean", True),
    "npsauv-clean": ("npsauv/clean", False),
    "npsauv-noisy": ("npsauv/clean", True),
    "pvs-reversed": ("pvs-remus100/clean", False),
}
MODELS = ("prior", "equation error", "output error", "chosen")
#: lines ``--structure NAME`` appends to the sessions' identification block
STRUCTURES = {
    "none": [],
    "torpedo": ["  extra_terms: [cross_flow]", "  free: [added_mass]"],
}


def with_structure(text: str, folder: Path, lines: list[str]) -> str:
    """A session's text reading its logs from ``folder``, ``lines`` added at its end (the
    identification block is the last one of the sessions in /work/foreign)."""
    text = text.replace("file: ", f"file: {folder}/") if "file: /" not in text else text
    return text.rstrip("\n") + "\n" + "".join(line + "\n" for line in lines)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A canonical CSV log (comment lines first) as channel -> array."""
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    names = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


def noisy_copy(folder: Path, out: Path, seed: int) -> Path:
    """``folder``'s logs with fresh white sensor noise (seed ``seed``) and its session.yaml, in
    ``out``; returns the session file."""
    files = sorted(folder.glob("*.csv"))
    children = np.random.SeedSequence(NOISE_SEED).spawn(seed + 1)[seed].spawn(len(files))
    for path, child in zip(files, children):
        ch = read_csv(path)
        log = mfl.add_noise(mfl.Log(path.stem, path.stem, "", ch), child)
        mfl.write_csv(out / path.name, log, f"{path.stem} with noise seed {seed} (bench_foreign.py)")
    text = (folder / "session.yaml").read_text().replace("name: ", f"name: noisy-{seed}-", 1)
    (out / "session.yaml").write_text(text)
    return out / "session.yaml"


def reversed_copy(folder: Path, out: Path) -> Path:
    """``folder``'s session without ``scale: {dr: -1}``, reading the logs where they are."""
    text = (folder / "session.yaml").read_text().replace(", scale: {dr: -1}", "")
    text = text.replace("file: ", f"file: {folder}/")
    (out / "session.yaml").write_text(text)
    return out / "session.yaml"


def run_one(session_file: Path) -> dict:
    s = load_session(session_file)
    t0 = time.perf_counter()
    res = run_session(s)
    seconds = time.perf_counter() - t0
    table = res.candidates
    fits: dict[str, dict[str, dict[str, float]]] = {}
    if table is not None:
        for model in MODELS:
            name = table.chosen if model == "chosen" else model
            sc = table.score_of(name)
            if sc is not None:
                fits[model] = sc.fits
    # the chosen model's fit as validation reports it (the same replay)
    fits["chosen"] = {v.maneuver: dict(v.fit_pct) for v in res.validation if v.measured}
    fits.setdefault("prior", {v.maneuver: dict(v.fit_prior_pct) for v in res.validation if v.measured})
    return {
        "exit": res.outcome.exit_code if res.outcome else (0 if res.identification.usable else 1),
        "outcome": res.outcome.line() if res.outcome else "",
        "chosen": table.chosen if table else "-",
        # the one-standard-error rule kept a simpler candidate than the best score
        "rule": table.reason.split(";")[0] if table and table.reason.startswith("fewest") else "",
        "fits": fits,
        "seconds": seconds,
        "warnings": list(res.identification.warnings),
        "adequacy": res.adequacy.summary() if res.adequacy else "",
        "logs": [v.maneuver for v in res.validation if v.measured],
    }


def median_fits(runs: list[dict]) -> dict[str, dict[str, dict[str, float]]]:
    out: dict[str, dict[str, dict[str, float]]] = {}
    for model in MODELS:
        for log in runs[0]["logs"]:
            for ch in runs[0]["fits"].get(model, {}).get(log, {}):
                vals = [r["fits"].get(model, {}).get(log, {}).get(ch) for r in runs]
                vals = [v for v in vals if v is not None and np.isfinite(v)]
                if vals:
                    out.setdefault(model, {}).setdefault(log, {})[ch] = statistics.median(vals)
    return out


def fmt(x) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:7.1f}"


def print_table(fits, logs, channels) -> None:
    head = f"{'log':44s} {'ch':5s} " + " ".join(f"{m[:14]:>14s}" for m in MODELS)
    print(head)
    print("-" * len(head))
    for log in logs:
        for ch in channels:
            vals = [fits.get(m, {}).get(log, {}).get(ch) for m in MODELS]
            if all(v is None for v in vals):
                continue
            print(f"{log[:44]:44s} {ch:5s} " + " ".join(f"{fmt(v):>14s}" for v in vals))


def targets(case: str, fits, runs) -> list[tuple[str, bool]]:
    """The issue's done-when figures that apply to ``case`` and whether they hold."""
    chosen, prior = fits.get("chosen", {}), fits.get("prior", {})
    logs = runs[0]["logs"]
    out = []

    def get(log, ch):
        return chosen.get(log, {}).get(ch, float("nan"))

    worst_vs_prior = min(
        (get(log, ch) - prior.get(log, {}).get(ch, float("nan")) for log in logs for ch in ("psi", "r")),
        default=float("nan"),
    )
    out.append(
        (
            f"never more than 1 point below the prior (psi, r): worst {worst_vs_prior:+.1f}",
            worst_vs_prior >= -1.0,
        )
    )
    if case.startswith("pvs") and case != "pvs-reversed":
        out.append((f"exit 0 in every run: {[r['exit'] for r in runs]}", all(r["exit"] == 0 for r in runs)))
        lo_psi, lo_r = (95.0, 93.0) if case == "pvs-clean" else (90.0, 80.0)
        for pick in ("zigzag 10/10", "turn 10 deg"):
            for log in [x for x in logs if x.startswith(pick) and "m/s" not in x]:
                p, r = get(log, "psi"), get(log, "r")
                out.append(
                    (f"{log}: psi {p:.1f} >= {lo_psi:g}, r {r:.1f} >= {lo_r:g}", p >= lo_psi and r >= lo_r)
                )
        if case == "pvs-clean":
            for log in [x for x in logs if "1.16 m/s" in x or "2.53 m/s" in x]:
                p, r = get(log, "psi"), get(log, "r")
                out.append((f"{log}: psi {p:.1f} >= 88, r {r:.1f} >= 85", p >= 88.0 and r >= 85.0))
    if case == "pvs-reversed":
        said = any("dr looks reversed" in w and "scale: {dr: -1}" in w for r in runs for w in r["warnings"])
        out.append(("the fin sign check says 'scale: {dr: -1}'", said))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path("/work/foreign"))
    ap.add_argument("--seeds", type=int, default=3, help="noise seeds of the noisy cases")
    ap.add_argument("--case", nargs="*", default=["pvs-clean", "pvs-noisy", "npsauv-clean", "npsauv-noisy"])
    ap.add_argument("--channels", default="psi,r", help="channels printed (psi,r,v,p,theta,w)")
    ap.add_argument("--all-logs", action="store_true", help="print every validation log (default: all)")
    ap.add_argument("--structure", choices=sorted(STRUCTURES), default="none", help="see STRUCTURES")
    args = ap.parse_args(argv)
    channels = args.channels.split(",")
    failed = 0
    for case in args.case:
        folder_name, noisy = CASES[case]
        folder = args.root / folder_name
        runs = []
        with tempfile.TemporaryDirectory() as tmp:
            for seed in range(args.seeds if noisy else 1):
                out = Path(tmp) / f"s{seed}"
                out.mkdir()
                if noisy:
                    session_file = noisy_copy(folder, out, seed)
                elif case == "pvs-reversed":
                    session_file = reversed_copy(folder, out)
                else:
                    session_file = folder / "session.yaml"
                if STRUCTURES[args.structure]:
                    text = with_structure(
                        session_file.read_text(), session_file.parent, STRUCTURES[args.structure]
                    )
                    session_file = out / "session-structure.yaml"
                    session_file.write_text(text)
                runs.append(run_one(session_file))
        fits = median_fits(runs) if len(runs) > 1 else runs[0]["fits"]
        print(f"\n== {case}: {folder}" + (f", median over {len(runs)} noise seeds" if noisy else ""))
        if STRUCTURES[args.structure]:
            print("  identification +", "; ".join(x.strip() for x in STRUCTURES[args.structure]))
        for k, r in enumerate(runs):
            print(f"  run {k}: exit {r['exit']}, {r['outcome']}; chosen: {r['chosen']}; {r['seconds']:.0f} s")
            if r["rule"]:
                print(f"    ({r['rule']})")
        print(f"  {runs[0]['adequacy']}")
        for w in runs[0]["warnings"]:
            if w.startswith("fin sign") or w.startswith("physics"):
                print(f"  warning: {w}")
        print_table(fits, runs[0]["logs"], channels)
        print("  targets:")
        for text, ok in targets(case, fits, runs):
            print(f"    [{'ok' if ok else 'MISS'}] {text}")
            failed += not ok
    print(f"\n{failed} target(s) missed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
