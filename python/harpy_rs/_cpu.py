"""Import-time check that this CPU can run the extension as compiled.

On x86-64 Linux the extension is compiled for x86-64-v3 (AVX2, FMA, BMI2; `.cargo/config.toml`),
which a few CPUs lack (pre-2013 Intel, some Celeron/Pentium Silver/Atom parts). On such a CPU an
illegal instruction would kill the interpreter with no message, so the check below turns it
into an ImportError that says how to rebuild.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys

#: What x86-64-v3 adds to the baseline, by the names /proc/cpuinfo uses ("abm" is LZCNT).
X86_64_V3_FLAGS = ("avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave")

_PROBE_ENV = "_HARPY_RS_CPU_PROBE"


def missing_x86_64_v3_flags(cpuinfo: str | None = None) -> list[str]:
    """The x86-64-v3 flags this CPU lacks ([] off x86-64 Linux or when unknown)."""
    if cpuinfo is None:
        if sys.platform != "linux" or platform.machine() != "x86_64":
            return []
        try:
            # The first core's "flags" line is enough (on a large machine the file is long).
            with open("/proc/cpuinfo", encoding="utf-8") as f:
                line = next((ln for ln in f if ln.startswith("flags")), "")
        except OSError:
            return []
    else:
        line = next((ln for ln in cpuinfo.splitlines() if ln.startswith("flags")), "")
    if not line:
        return []
    flags = set(line.partition(":")[2].split())
    return [f for f in X86_64_V3_FLAGS if f not in flags]


def check() -> None:
    """Raises ImportError when this CPU lacks x86-64-v3 and the extension needs it."""
    if os.environ.get(_PROBE_ENV):
        return
    missing = missing_x86_64_v3_flags()
    if not missing:
        return
    # The extension may have been rebuilt for the baseline: try it where a crash costs nothing.
    probe = "import harpy_rs as hr; hr.HarpyModel(hr.Params.default()).accelerations(hr.standing_state())"
    run = subprocess.run([sys.executable, "-c", probe], env={**os.environ, _PROBE_ENV: "1"}, capture_output=True)
    if run.returncode != 0:
        raise ImportError(
            "harpy_rs was compiled for x86-64-v3, and this CPU lacks "
            + ", ".join(missing)
            + '. Rebuild it for the baseline: RUSTFLAGS="-C target-cpu=x86-64" pip install --force-reinstall .'
        )
