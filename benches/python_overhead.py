"""Per-call cost of the Python API over the Rust core (issue 2, "Speed").

Measures, as medians over several rounds:

* ``Simulator.step(u_joint, u_thrust)`` with n = 1, called from a Python loop (the cost a
  Python controller pays per step), against ``step(n=N)`` / N (the core's own step cost in the
  same process), for the default verlet method in flight and standing on both feet;
* ``HarpyModel.accelerations`` for one state per call and per state of an (N, 30) stack;
* the MuJoCo/Pinocchio state converters of ``harpy_rs.export``, one state per call.

Run:  python benches/python_overhead.py [--rounds 7]
Prints a markdown table for docs/benchmarks.md. Nothing here is a test: numbers drift with the
machine's load, compare only figures from the same run.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
from _report import cpu_model

import harpy_rs as hr


def per_call(f: Callable[[], object], calls: int, rounds: int) -> float:
    """Median over rounds of the mean time per call, seconds."""
    f()  # warm up
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(calls):
            f()
        times.append((time.perf_counter() - t0) / calls)
    return statistics.median(times)


def per_item(f: Callable[[], object], items: int, rounds: int) -> float:
    """Median over rounds of one call's time divided by the items it handles, seconds."""
    f()
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        f()
        times.append((time.perf_counter() - t0) / items)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args()
    r = args.rounds

    p = hr.Params.default()
    m = hr.HarpyModel(p)
    w = p.total_mass * p.g / 2
    hover_thrust = np.array([0.0, 0.0, w, 0.0, 0.0, w])
    flight = hr.standing_state(p, clearance=2.0)
    standing = hr.standing_state(p, clearance=-p.total_mass * p.g / (2 * p.k_gp))
    u_joint = np.zeros(6)
    rows: list[tuple[str, float]] = []

    # Simulator.step from Python, n = 1, against the core's step cost (n = N in one call).
    for label, x0, thrust in [
        ("flight (hovering)", flight, hover_thrust),
        ("standing, both feet", standing, np.zeros(6)),
    ]:
        sim = hr.Simulator(p, x0, 1e-3)  # default method: verlet

        def loop_step() -> None:
            sim.step(u_joint, thrust)

        def reset() -> None:
            sim.reset(x0)

        # Short runs from the same start, so the state (and the contact) stays the same.
        one = []
        core = []
        for _ in range(r):
            reset()
            t0 = time.perf_counter()
            for _ in range(200):
                loop_step()
            one.append((time.perf_counter() - t0) / 200)
            reset()
            t0 = time.perf_counter()
            sim.step(u_joint, thrust, n=200)
            core.append((time.perf_counter() - t0) / 200)
        rows.append((f"Simulator.step(n=1) from Python, {label}", statistics.median(one)))
        rows.append((f"Simulator.step(n=200) / 200 (core step), {label}", statistics.median(core)))
        rows.append((f"Python overhead per step, {label}", statistics.median(one) - statistics.median(core)))

    # accelerations: one state per call, and per state of a stack.
    rows.append(
        ("HarpyModel.accelerations(x), one state per call", per_call(lambda: m.accelerations(standing), 20_000, r))
    )
    rows.append(
        (
            "HarpyModel.accelerations(x, u_joint, u_thrust), one state per call",
            per_call(lambda: m.accelerations(standing, u_joint, hover_thrust), 20_000, r),
        )
    )
    # Stacks of 10^3 and 10^5 in alternating rounds (a slow minute slows both): the per-state
    # cost must not grow with the stack (issue 12: within 15 %).
    stacks = {n: np.tile(standing, (n, 1)) for n in (100, 1_000, 10_000, 100_000)}
    per_state: dict[int, list[float]] = {n: [] for n in stacks}
    for xs in stacks.values():  # warm up
        m.accelerations(xs)
    for _ in range(r):
        for n, xs in stacks.items():
            repeat = max(1, 100_000 // n)
            t0 = time.perf_counter()
            for _ in range(repeat):
                m.accelerations(xs)
            per_state[n].append((time.perf_counter() - t0) / (repeat * n))
    for n in stacks:
        rows.append((f"HarpyModel.accelerations(xs), per state of a ({n}, 30) stack", statistics.median(per_state[n])))
    growth = statistics.median(per_state[100_000]) / statistics.median(per_state[1_000])
    # The same stack on a zero slope (the same ground, the other terrain variant): a flat ground
    # much slower than this means its evaluation computes the slope's arithmetic on garbage
    # again (terrain.rs, `slope_plane`).
    m_slope = hr.HarpyModel(p, terrain=hr.Terrain.slope(0.0, 0.0))
    xs = np.tile(standing, (10_000, 1))
    rows.append(
        (
            "HarpyModel.accelerations(xs), per state of a (10000, 30) stack, on Terrain.slope(0, 0)",
            per_item(lambda: m_slope.accelerations(xs), 10_000, r),
        )
    )

    # The converters a Python loop driving MuJoCo or Pinocchio calls every step.
    from harpy_rs import export as ex

    qpos, qvel = ex.to_mujoco(standing)
    rows.append(("export.to_mujoco(x), one state per call", per_call(lambda: ex.to_mujoco(standing), 20_000, r)))
    rows.append(
        ("export.from_mujoco(qpos, qvel), one state per call", per_call(lambda: ex.from_mujoco(qpos, qvel), 20_000, r))
    )
    q, v = ex.to_pinocchio(standing)
    rows.append(
        ("export.from_pinocchio(q, v), one state per call", per_call(lambda: ex.from_pinocchio(q, v), 20_000, r))
    )

    print(
        f"CPU: {cpu_model()}; Python {platform.python_version()}; numpy {np.__version__}; harpy-rs {hr.__version__}; median of {r} rounds"
    )
    print()
    print("| call | µs |")
    print("|---|---|")
    for name, t in rows:
        print(f"| {name} | {t * 1e6:.2f} |")
    print()
    print(f"Per-state cost of accelerations at 10^5 states per call / at 10^3: {growth:.3f}")


if __name__ == "__main__":
    main()
