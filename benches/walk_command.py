"""Wall time of the main job, `harpy-rs walk` (20 s walk, results, 9 figures and the MP4), as a
user runs it: a fresh interpreter per run, timed from outside.

    python benches/walk_command.py                          # this install only
    python benches/walk_command.py --against /venv/bin/python  # interleaved with another install
    python benches/walk_command.py --against ... --write-docs  # and rewrite its docs section

With ``--against`` the two installs run in interleaved rounds (A B A B ...: a slow minute of a
shared machine slows both), and the outputs are compared: the same figure files at the same
pixel size and dpi, and an animation of the same frame size, fps, duration and frame count.
Reported: the median and every round, the CPU time of each run (its children included) and
the CPU time the rest of the machine used meanwhile (from /proc/stat).
"""

from __future__ import annotations

import argparse
import datetime
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import DOCS, cpu_model, write_section

BEGIN = "<!-- BEGIN benches/walk_command.py -->"
END = "<!-- END benches/walk_command.py -->"


def _machine_cpu_seconds() -> float:
    """CPU seconds all processes of the machine have used (user + nice + system)."""
    fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    return (int(fields[0]) + int(fields[1]) + int(fields[2])) / os.sysconf("SC_CLK_TCK")


def _run(python: str, out: Path) -> dict[str, float]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    machine = _machine_cpu_seconds()
    t0 = time.perf_counter()
    subprocess.run(
        [python, "-m", "harpy_rs.cli", "walk", "--no-progress", "--out", str(out)],
        check=True,
        stdout=subprocess.DEVNULL,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu, "others": max(0.0, _machine_cpu_seconds() - machine - cpu)}


def _outputs(out: Path) -> dict[str, Any]:
    """What must not change: each figure's pixel size and dpi, the animation's frames."""
    from PIL import Image

    shown: dict[str, Any] = {}
    for p in sorted((out / "figures").iterdir()):
        if p.suffix == ".png":
            with Image.open(p) as im:
                dpi = im.info.get("dpi")
                shown[p.name] = (im.size, tuple(round(float(d)) for d in dpi) if dpi else None)
        elif p.suffix == ".mp4":
            import imageio_ffmpeg

            frames = imageio_ffmpeg.read_frames(str(p))
            meta = next(frames)
            shown[p.name] = (tuple(meta["size"]), meta["fps"], meta["duration"], sum(1 for _ in frames))
    return shown


def _version(python: str) -> str:
    # the version only: where an install lives is this machine's business, not the report's
    code = "import harpy_rs; print(harpy_rs.__version__)"
    return subprocess.run([python, "-c", code], check=True, capture_output=True, text=True).stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", help="a Python interpreter with another harpy-rs installed (the 'before')")
    ap.add_argument("--label", default="this", help="what to call this install in the report")
    ap.add_argument("--against-label", default="against", help="what to call the other one")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--write-docs", action="store_true")
    args = ap.parse_args()
    subjects = {"this": sys.executable} | ({"against": args.against} if args.against else {})
    runs: dict[str, list[dict[str, float]]] = {k: [] for k in subjects}
    outputs: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k, python in subjects.items():  # a warm-up each: caches, page cache, fonts
            _run(python, Path(tmp) / f"warm_{k}")
        for r in range(args.rounds):
            for k, python in subjects.items():
                out = Path(tmp) / f"{k}_{r}"
                runs[k].append(_run(python, out))
                outputs[k] = _outputs(out)
                print(f"round {r + 1}: {k:7s} {runs[k][-1]['wall']:.2f} s", flush=True)
    same = len({repr(v) for v in outputs.values()}) == 1
    labels = {"this": args.label, "against": args.against_label}
    med = {k: statistics.median(x["wall"] for x in v) for k, v in runs.items()}
    lines = [
        f"`python benches/walk_command.py{' --against OTHER/bin/python' if args.against else ''}`, "
        f"{datetime.date.today()}: {cpu_model()}, {os.cpu_count()} logical CPUs. "
        "`harpy-rs walk --no-progress` (20 s walk, walk.npz, summary.json, 9 PNG figures, the MP4) "
        "in a fresh interpreter per run, interleaved rounds after one warm-up each.",
        "",
        "| install | median wall (s) | rounds (s) | CPU per run, median (s) | others' CPU per run, median (s) |",
        "|---|---|---|---|---|",
    ]
    for k, python in subjects.items():
        v = runs[k]
        rounds = ", ".join(f"{x['wall']:.2f}" for x in v)
        lines.append(
            f"| {labels[k]} ({_version(python)}) | {med[k]:.2f} | {rounds} | "
            f"{statistics.median(x['cpu'] for x in v):.2f} | {statistics.median(x['others'] for x in v):.2f} |"
        )
    if args.against:
        lines += [
            "",
            f"Speed-up of the median: **{med['against'] / med['this']:.2f}×**. Outputs "
            + (
                "the same: every figure at the same pixel size and dpi, the MP4 of the same frame size, fps, "
                "duration and frame count."
                if same
                else f"DIFFER: {outputs}"
            ),
        ]
    text = "\n".join(lines)
    print(text)
    if args.write_docs:
        write_section(DOCS, BEGIN, END, "### `harpy-rs walk`, end to end\n\n" + text)


if __name__ == "__main__":
    main()
