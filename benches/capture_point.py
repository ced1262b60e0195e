"""Vectorised capture point over 10⁶ states: harpy_rs against the numpy closed form (issue 3).

    python benches/capture_point.py [--n 1000000] [--rounds 15] [--number 5]

Every case runs the two implementations in alternating rounds (the machine drifts, so only
figures taken in the same run are compared) and reports the median and the best round, in ms
per call over n states, with the effective memory traffic of the numpy expression's inputs and
output. harpy_rs validates every element (NaN/inf, g' > 0, z0 > 0) inside its single pass; the
plain numpy expressions validate nothing, so a "numpy + checks" row adds the checks a caller
would need to get the same guarantees.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

import numpy as np

import harpy_rs as hr


def timed(fn, number: int) -> float:
    t0 = time.perf_counter()
    for _ in range(number):
        fn()
    return (time.perf_counter() - t0) / number


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000, help="states per call")
    ap.add_argument("--rounds", type=int, default=15, help="alternating rounds per case")
    ap.add_argument("--number", type=int, default=5, help="calls per round")
    args = ap.parse_args(argv)

    n = args.n
    rng = np.random.default_rng(0)
    x = rng.normal(0.0, 0.1, n)
    xd = rng.normal(0.0, 0.5, n)
    z0 = 0.5
    mass = hr.Params.default().total_mass
    g_eff = hr.effective_gravity(0.3 * mass * 9.81, mass)  # 0.3 of the weight, vertical
    theta = np.deg2rad(-20.0)
    g_tilt = hr.effective_gravity(0.3 * mass * 9.81, mass, theta)
    a_tilt = hr.thrust_acceleration(0.3 * mass * 9.81, mass, theta)
    # Per-state thrust: a different g' and a_t for every state.
    frac = rng.uniform(0.0, 0.6, n)
    th = rng.uniform(-0.3, 0.3, n)
    g_arr = hr.effective_gravity(frac * mass * 9.81, mass, th)
    a_arr = hr.thrust_acceleration(frac * mass * 9.81, mass, th)

    def checked(*arrays, positive=()):
        ok = all(np.isfinite(a).all() for a in arrays) and all((p > 0).all() for p in positive)
        if not ok:
            raise ValueError("bad input")

    cases = [
        (
            "capture_point, vertical thrust (scalar z0, g')",
            lambda: hr.capture_point(x, xd, z0, g_eff),
            lambda: x + xd * np.sqrt(z0 / g_eff),
            lambda: (checked(x, xd), x + xd * np.sqrt(z0 / g_eff)),
            3,
        ),
        (
            "capture_point, tilted thrust (scalar z0, g', a_t)",
            lambda: hr.capture_point(x, xd, z0, g_tilt, a_tilt),
            lambda: x + a_tilt * z0 / g_tilt + xd * np.sqrt(z0 / g_tilt),
            lambda: (checked(x, xd), x + a_tilt * z0 / g_tilt + xd * np.sqrt(z0 / g_tilt)),
            3,
        ),
        (
            "capture_point, per-state g' and a_t arrays",
            lambda: hr.capture_point(x, xd, z0, g_arr, a_arr),
            lambda: x + a_arr * z0 / g_arr + xd * np.sqrt(z0 / g_arr),
            lambda: (checked(x, xd, a_arr, g_arr, positive=(g_arr,)), x + a_arr * z0 / g_arr + xd * np.sqrt(z0 / g_arr)),
            5,
        ),
        (
            "orbital_energy, vertical thrust (scalar z0, g')",
            lambda: hr.orbital_energy(x, xd, z0, g_eff),
            lambda: 0.5 * xd * xd - 0.5 * (g_eff / z0) * x * x,
            lambda: (checked(x, xd), 0.5 * xd * xd - 0.5 * (g_eff / z0) * x * x),
            3,
        ),
    ]

    # Same numbers (the closed forms agree to rounding; bit for bit for vertical thrust).
    assert np.array_equal(cases[0][1](), cases[0][2]())
    for _, ours, ref, _, _ in cases[1:]:
        np.testing.assert_allclose(ours(), ref(), rtol=1e-12, atol=1e-15)

    print(f"harpy_rs {hr.__version__}, numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print(f"n = {n:,} float64 states; {args.rounds} alternating rounds × {args.number} calls; ms per call (median, best)\n")
    print("| case | harpy_rs | numpy | numpy + checks | numpy / harpy_rs (median) |")
    print("|---|---|---|---|---|")
    for name, ours, ref, ref_checked, arrays in cases:
        for f in (ours, ref, ref_checked):  # warm-up
            f()
        t_ours, t_ref, t_chk = [], [], []
        for _ in range(args.rounds):
            t_ours.append(timed(ours, args.number))
            t_ref.append(timed(ref, args.number))
            t_chk.append(timed(ref_checked, args.number))

        def fmt(t):
            return f"{statistics.median(t) * 1e3:.2f} ({min(t) * 1e3:.2f})"

        ratio = statistics.median(t_ref) / statistics.median(t_ours)
        print(f"| {name} | {fmt(t_ours)} | {fmt(t_ref)} | {fmt(t_chk)} | {ratio:.2f}× |")
    gb = 3 * 8 * n / 1e9
    print(f"\n(two input arrays and one output move {gb * 1e3:.0f} MB per call for the scalar-parameter cases)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
