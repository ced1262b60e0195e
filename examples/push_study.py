"""The push-recovery study of docs/analysis.md: thrust fractions 0 … 0.5 and tilted thrust,
pushes of 0.5 … 6 N·s in four directions at three phases of a stance (≈ 1,000 walks on all
cores, a minute or two). Writes push_study.png and prints the table.

    python examples/push_study.py
"""

import time

from harpy_rs import analysis

t0 = time.perf_counter()
study = analysis.push_recovery_study()
print(f"{len(study.runs)} walks in {time.perf_counter() - t0:.1f} s\n")
print(study.table())
study.figure("push_study.png")
print("\nwrote push_study.png")
