"""Simulation speed: one run, many runs at once, and the whole --batch pipeline.

Run: python benchmarks/bench_simulation.py [--quick]

Prints, measured side by side in this run:
  * steps/s of one compiled run (5-DOF + actuators, RK4 with event location) and of a
    naive per-step numpy RK4 of the same right-hand side (the baseline), and their ratio;
  * run-steps/s of 64 runs at once (simulate_many) and the largest difference between
    each batched run and its single-run result;
  * wall time of `auvtui --batch` on the embedded default session (Python start-up
    included), median of several runs with the compiled code cached.
Targets: >= 40,000 steps/s single, >= 500,000 run-steps/s for 64 runs, batch <= 3 s.

With ``--against CHECKOUT`` (another checkout with its own ``.venv``, e.g. a worktree of an
earlier commit) it prints instead the single-run and 64-run rates of both code bases side
by side: rounds alternate between the two (a fresh interpreter each, compiled code cached),
the figures are medians over the rounds of the rates per CPU second of the process, so
neither the other processes of a shared machine nor a change of load favour one side.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from auvtui.model.dynamics import N_STATES, state_rates
from auvtui.model.maneuvers import Zigzag
from auvtui.model.vehicle import kernel_params
from auvtui.sessions.files import load_vehicle
from auvtui.sim.simulate import simulate, simulate_many, speed_m_s


def naive_numpy_rk4(vehicle, speed, dt, nsteps, rudder):
    """Baseline: plain per-step RK4 in Python with numpy arrays (constant command)."""
    p = kernel_params(vehicle, speed)
    cmd = np.array([rudder, 0.0, 0.0])
    x = np.zeros(N_STATES)

    def f(s):
        return np.array(state_rates(s, cmd, p.C, p.minv, p.phys, p.servo))

    for _ in range(nsteps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


#: one round of the kernel rates, run by either code base (the imports of a checkout from
#: before the layer folders too); prints {"single": steps/s, "many": run-steps/s} per CPU
#: second of the process (all its threads): on a shared machine a wall clock measures the
#: other processes as much as this one
RATES = """
import json, time
try:
    from auvtui.model.maneuvers import Zigzag
    from auvtui.sessions.files import load_vehicle
    from auvtui.sim.simulate import simulate, simulate_many, speed_m_s
except ImportError:
    from auvtui.maneuvers import Zigzag
    from auvtui.files import load_vehicle
    from auvtui.simulate import simulate, simulate_many, speed_m_s
def best(fn, repeat):
    out = []
    for _ in range(repeat):
        t = time.process_time(); fn(); out.append(time.process_time() - t)
    return min(out)
v, U, dt, rep = load_vehicle("npsauv2"), speed_m_s(6.0), 0.02, REPEAT
zz = Zigzag(amplitude_deg=20, duration_s=200)
simulate(v, zz, U, dt)
single = round(200 / dt) / best(lambda: simulate(v, zz, U, dt), rep)
runs = [(v.with_coefficients({"N_r": v.coefficients["N_r"] * (1 + 0.003 * i)}),
         Zigzag(amplitude_deg=20, duration_s=100), U) for i in range(64)]
simulate_many(runs, dt=dt)
many = 64 * round(100 / dt) / best(lambda: simulate_many(runs, dt=dt), rep)
print(json.dumps({"single": single, "many": many}))
"""


def rates(checkout: Path, repeat: int) -> dict[str, float]:
    python = checkout / ".venv" / "bin" / "python"
    code = RATES.replace("REPEAT", str(repeat))
    out = subprocess.run([str(python), "-c", code], capture_output=True, text=True, check=True, cwd=checkout)
    return json.loads(out.stdout.splitlines()[-1])


def against(other: Path, rounds: int, repeat: int) -> None:
    here = Path(__file__).resolve().parents[1]
    found: dict[str, list[dict[str, float]]] = {"this": [], "other": []}
    for k in range(rounds):
        order = (("this", here), ("other", other)) if k % 2 == 0 else (("other", other), ("this", here))
        for side, root in order:
            found[side].append(rates(root, repeat))
    print(f"median of {rounds} alternating rounds (best of {repeat} each), per CPU second")
    print(f"figure                          this checkout   {str(other)[:14]:>14}    ratio")
    for key, label in (("single", "single run, steps/s"), ("many", "64 runs at once, run-steps/s")):
        a = statistics.median(r[key] for r in found["this"])
        b = statistics.median(r[key] for r in found["other"])
        print(f"{label:30s} {a:14,.0f} {b:14,.0f} {a / b:8.3f}x")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--against", type=Path, metavar="CHECKOUT", help="compare the kernel rates with it")
    ap.add_argument("--rounds", type=int, default=5, help="with --against: alternating rounds")
    args = ap.parse_args()
    if args.against is not None:
        against(args.against, args.rounds, 3 if args.quick else 5)
        return
    rep = 3 if args.quick else 7
    v = load_vehicle("npsauv2")
    U = speed_m_s(6.0)
    dt = 0.02
    zz = Zigzag(amplitude_deg=20, duration_s=200)
    simulate(v, zz, U, dt)  # compile / load the cache
    n_single = int(round(200 / dt))
    t_single = best_of(lambda: simulate(v, zz, U, dt), rep)
    n_naive = 2000
    naive_numpy_rk4(v, U, dt, 50, 0.1)
    t_naive = best_of(lambda: naive_numpy_rk4(v, U, dt, n_naive, 0.1), max(1, rep // 3))
    single_rate = n_single / t_single
    naive_rate = n_naive / t_naive
    print("figure                                   value        baseline     ratio")
    print(
        f"single run, steps/s                      {single_rate:12,.0f} {naive_rate:12,.0f} {single_rate / naive_rate:8.1f}x"
        "   (baseline: naive per-step numpy RK4)"
    )

    rng = np.random.default_rng(0)
    variants = [
        v.with_coefficients(
            {
                "N_r": v.coefficients["N_r"] * (1 + 0.2 * rng.uniform(-1, 1)),
                "Y_v": v.coefficients["Y_v"] * (1 + 0.2 * rng.uniform(-1, 1)),
            }
        )
        for _ in range(64)
    ]
    runs = [(var, Zigzag(amplitude_deg=20, duration_s=100), U) for var in variants]
    simulate_many(runs[:2], dt=dt)
    n_steps = int(round(100 / dt))
    t_many = best_of(lambda: simulate_many(runs, dt=dt), rep)
    many = simulate_many(runs, dt=dt)
    worst = max(
        np.abs(m.states - simulate(var, Zigzag(amplitude_deg=20, duration_s=100), U, dt).states).max()
        for m, (var, _, _) in zip(many, runs)
    )
    many_rate = 64 * n_steps / t_many
    print(
        f"64 runs at once, run-steps/s             {many_rate:12,.0f} {single_rate:12,.0f} {many_rate / single_rate:8.1f}x"
        "   (baseline: one run at a time)"
    )
    print(f"64 runs: max |batched - single run|      {worst:12.3g}")

    cmd = [sys.executable, "-m", "auvtui", "--batch", "--quiet", "--no-plots"]
    subprocess.run(cmd, capture_output=True, check=True)  # warm the cache
    walls = []
    for _ in range(3 if args.quick else 5):
        t = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True)
        walls.append(time.perf_counter() - t)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import numpy, scipy, yaml, numba"], check=True)
    floor = time.perf_counter() - t
    print(
        f"auvtui --batch default session, wall s   {statistics.median(walls):12.2f} {floor:12.2f}"
        f"          (baseline: python importing numpy, scipy, yaml, numba)"
    )


if __name__ == "__main__":
    main()
