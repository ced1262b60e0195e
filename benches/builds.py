"""The package's hot paths timed under several installed builds in one sitting (issue 16): for
instance the baseline and x86-64-v3 builds of an older version against this one, which loads its
own x86-64-v3 build on a CPU that has it. Each interpreter runs every case once per round, the
interpreters in turn; the best of the rounds is reported, with each build's digest of a
reference run (the same bits under every build).

    python benches/builds.py --python v3=/venv_a/bin/python base=/venv_b/bin/python this=python

Prints a Markdown table (docs/benchmarks.md, "Wheels"). Nothing here is a test.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

CASES = {
    "walk": "`simulate_walk`, 20 s, default (`verlet`): simulated s per wall s",
    "walk_semi_implicit": "`simulate_walk`, 20 s, `semi_implicit`: simulated s per wall s",
    "batch": "`simulate_batch`, 16 walks of 10 s on all cores: simulated s per wall s",
    "step_verlet": "`Simulator.step(n=2000)`, `verlet`, standing: µs per step",
    "step_semi_implicit": "`Simulator.step(n=2000)`, `semi_implicit`, standing: µs per step",
    "step_rk4": "`Simulator.step(n=2000)`, `rk4` at 0.1 ms, flight: µs per step",
    "accelerations": "`HarpyModel.accelerations`, (10000, 30) stack: µs per state",
    "capture_point": "`capture_point`, 1e6 states: ns per state",
}
#: Larger is better for these (rates); the others are times.
RATES = {"walk", "walk_semi_implicit", "batch"}


def _run_cases() -> dict[str, object]:
    """Every case once in this interpreter, and the digest of a reference run."""
    import hashlib

    import harpy_rs as hr

    p = hr.Params.default()
    out: dict[str, object] = {"build": hr._core.BUILD_TARGET}

    def timed(f) -> float:
        t0 = time.perf_counter()
        f()
        return time.perf_counter() - t0

    for method, key in (("verlet", "walk"), ("semi_implicit", "walk_semi_implicit")):
        out[key] = 20.0 / timed(lambda m=method: hr.simulate_walk(duration=20.0, method=m))
    runs = [{"thrust_fraction": float(f)} for f in np.linspace(0.1, 0.4, 16)]
    out["batch"] = 160.0 / timed(lambda: hr.simulate_batch(runs, duration=10.0))
    stand = hr.standing_state(p)
    flight = stand.copy()
    flight[11] += 1.0
    for method, x0, dt, key in (
        ("verlet", stand, 1e-3, "step_verlet"),
        ("semi_implicit", stand, 1e-3, "step_semi_implicit"),
        ("rk4", flight, 1e-4, "step_rk4"),
    ):
        sim = hr.Simulator(p, x0, dt=dt, method=method)
        out[key] = timed(lambda s=sim: s.step(np.zeros(6), np.zeros(6), n=2000)) / 2000 * 1e6
    rng = np.random.default_rng(1)
    xs = np.tile(stand, (10000, 1))
    xs[:, 12:] += rng.normal(0.0, 0.3, (10000, 18))
    m = hr.HarpyModel(p)
    out["accelerations"] = timed(lambda: m.accelerations(xs)) / 10000 * 1e6
    cx, cv = rng.normal(0.0, 0.1, 1_000_000), rng.normal(0.3, 0.1, 1_000_000)
    out["capture_point"] = timed(lambda: hr.capture_point(cx, cv, z0=0.5, g_eff=7.0)) / 1e6 * 1e9
    r = hr.simulate_walk(duration=10.0)
    parts = [r.x, r.u_joint, r.u_thrust, r.u_ground, m.accelerations(xs[:1000])]
    out["digest"] = hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes() for a in parts)).hexdigest()[:16]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--python", nargs="+", metavar="LABEL=INTERPRETER", default=[f"this={sys.executable}"])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # a child's single round
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(_run_cases()))
        return 0
    builds = dict(spec.split("=", 1) for spec in args.python)
    runs: dict[str, list[dict[str, object]]] = {label: [] for label in builds}
    for _ in range(args.rounds):
        for label, python in builds.items():
            # From /tmp-like neutral ground: a child must import its own install, not a source tree.
            done = subprocess.run([python, __file__, "--one"], capture_output=True, text=True, check=True, cwd="/")
            runs[label].append(json.loads(done.stdout))
    labels = list(builds)
    print("| case | " + " | ".join(f"{lb} ({runs[lb][0]['build']})" for lb in labels) + " |")
    print("|---|" + "---|" * len(labels))
    for key, what in CASES.items():
        pick = max if key in RATES else min
        best = [pick(float(r[key]) for r in runs[lb]) for lb in labels]
        digits = 0 if key in RATES else (1 if key == "capture_point" else 3)
        print(f"| {what} | " + " | ".join(f"{b:.{digits}f}" for b in best) + " |")
    print(
        "| digest of a 10 s walk and 1000 accelerations | "
        + " | ".join(str(runs[lb][0]["digest"]) for lb in labels)
        + " |"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
