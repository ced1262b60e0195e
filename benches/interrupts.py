"""How fast Ctrl-C stops each kind of long call (the target: within 0.1 s).

    python benches/interrupts.py                 # print the table
    python benches/interrupts.py --write-docs    # and rewrite its section of docs/benchmarks.md

Each call runs in a fresh interpreter; SIGINT is sent at several moments inside the call, and
the time from the signal to the KeyboardInterrupt reaching Python is taken inside the child
(the handler's clock against the time the parent wrote into a pipe just before signalling), so
that the interpreter's start and exit are not counted. tests/test_hostile.py checks that every
one of these calls answers (within a generous 2 s); this script measures how fast.
"""

from __future__ import annotations

import argparse
import datetime
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import DOCS, cpu_model, write_section

BEGIN = "<!-- BEGIN benches/interrupts.py -->"
END = "<!-- END benches/interrupts.py -->"

CHILD = """
import sys, time
import numpy as np
import harpy_rs as hr
p = hr.Params.default(); m = hr.HarpyModel(p); x = hr.standing_state(p, clearance=-0.003)
calls = {
    "simulate_walk, dt = 1e-9 (1e6 steps per tick)": lambda: hr.simulate_walk(duration=10.0, dt=1e-9),
    "simulate_walk, 1e4 s": lambda: hr.simulate_walk(duration=1e4, record_every=1000),
    "simulate_batch, 1 thread": lambda: hr.simulate_batch([{"duration": 2000.0}] * 8, threads=1),
    "simulate_batch, 64 threads asked": lambda: hr.simulate_batch([{"duration": 2000.0}] * 4, threads=64),
    "HarpyModel.simulate, 1e5 s": lambda: m.simulate(
        hr.standing_state(p, clearance=2.0), 1e5, 1e-4, record_every=10**6),
    "Simulator.step, n = 1e9": lambda: hr.Simulator(p, hr.standing_state(p, clearance=2.0), 1e-4).step(n=10**9),
    "accelerations, 2e6 broadcast states": lambda: m.accelerations(np.broadcast_to(x, (2_000_000, 30))),
    "time_to_fall, 3.6e7 broadcast": lambda: hr.time_to_fall(
        np.zeros((1, 6000)), np.full((6000, 1), 0.1), 0.5, 9.81, 0.3),
    "lip_state, 6e7 contiguous": lambda: hr.lip_state(np.zeros(60_000_000), 0.1, 0.5, 0.5, 9.81),
}
call = calls[sys.argv[1]]
print("ready", flush=True)
try:
    call()
    print("finished", flush=True)
except KeyboardInterrupt:
    caught = time.perf_counter()
    sent = float(sys.stdin.readline())
    print(f"interrupted {caught - sent:.6f}", flush=True)
"""

ENTRIES = [
    "simulate_walk, dt = 1e-9 (1e6 steps per tick)",
    "simulate_walk, 1e4 s",
    "simulate_batch, 1 thread",
    "simulate_batch, 64 threads asked",
    "HarpyModel.simulate, 1e5 s",
    "Simulator.step, n = 1e9",
    "accelerations, 2e6 broadcast states",
    "time_to_fall, 3.6e7 broadcast",
    "lip_state, 6e7 contiguous",
]


def latency(entry: str, after: float) -> float | None:
    """Seconds from SIGINT to the KeyboardInterrupt in the child; None if the call ended first."""
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, entry],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None and proc.stdin is not None
    try:
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(after)
        sent = time.perf_counter()  # perf_counter is CLOCK_MONOTONIC, shared by the processes
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(f"{sent!r}\n", timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    words = out.split()
    return float(words[1]) if words[:1] == ["interrupted"] else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--moments", type=float, nargs="+", default=[0.05, 0.13, 0.21, 0.29, 0.37, 0.45])
    ap.add_argument("--write-docs", action="store_true")
    args = ap.parse_args()
    rows = []
    for entry in ENTRIES:
        got = [latency(entry, after) for after in args.moments]
        answered = [g for g in got if g is not None]
        rows.append((entry, answered, len(got) - len(answered)))
        worst = f"{max(answered) * 1e3:.1f}" if answered else "-"
        print(f"{entry}: {worst} ms worst of {len(answered)}", flush=True)
    lines = [
        f"`python benches/interrupts.py`, {datetime.date.today()}: {cpu_model()}, {os.cpu_count()} logical CPUs. "
        f"SIGINT sent {', '.join(f'{a:g}' for a in args.moments)} s into each call (a fresh interpreter each); "
        "the time to the KeyboardInterrupt, taken inside the child.",
        "",
        "| call | median (ms) | worst (ms) | signals answered |",
        "|---|---|---|---|",
    ]
    for entry, answered, missed in rows:
        med = f"{statistics.median(answered) * 1e3:.1f}" if answered else "-"
        worst = f"{max(answered) * 1e3:.1f}" if answered else "-"
        note = f" ({missed} after the call had ended)" if missed else ""
        lines.append(f"| {entry} | {med} | {worst} | {len(answered)}{note} |")
    text = "\n".join(lines)
    print(text)
    if args.write_docs:
        write_section(DOCS, BEGIN, END, "### Ctrl-C: how fast long calls stop\n\n" + text)


if __name__ == "__main__":
    main()
