"""Which build of the extension this process loads.

A wheel (or `pip install .`) for x86-64 Linux holds two builds of the extension: the baseline
x86-64 one, `_core.abi3.so`, that runs on any x86-64 CPU, and `_core_x86_64_v3.abi3.so`, the
same source compiled for x86-64-v3 (AVX2, FMA, BMI2: Intel since Haswell 2013, AMD since
Excavator 2015; build.rs makes it). On a CPU with those instructions the second one is loaded
as `harpy_rs._core`: it is faster, and computes the same bits (no FMA contraction, the same
libm). `HARPY_RS_CPU=x86-64` in the environment keeps the baseline build; `HARPY_RS_CPU=x86-64-v3`
insists on the other one (an ImportError says why when it cannot be loaded).
`harpy_rs._core.BUILD_TARGET` says which one runs.
"""

from __future__ import annotations

import importlib.util
import os
import platform
import sys
from pathlib import Path

#: x86-64-v3's instructions by the names /proc/cpuinfo uses: v2's ("pni" is SSE3, "cx16"
#: CMPXCHG16B, "lahf_lm" LAHF/SAHF), then what v3 adds ("abm" is LZCNT).
X86_64_V3_FLAGS = (
    *("pni", "ssse3", "sse4_1", "sse4_2", "popcnt", "cx16", "lahf_lm"),
    *("avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"),
)

#: The environment variable that chooses the build ("x86-64" or "x86-64-v3"; unset: the best).
CPU_ENV = "HARPY_RS_CPU"
#: The x86-64-v3 build's file, beside the package's own `_core`.
V3_BUILD = Path(__file__).with_name("_core_x86_64_v3.abi3.so")


def missing_x86_64_v3_flags(cpuinfo: str | None = None) -> list[str] | None:
    """The x86-64-v3 flags this CPU lacks (from /proc/cpuinfo, or the text given); None when
    they cannot be read."""
    if cpuinfo is None:
        try:
            # The first core's "flags" line is enough (on a large machine the file is long).
            with open("/proc/cpuinfo", encoding="utf-8") as f:
                line = next((ln for ln in f if ln.startswith("flags")), "")
        except OSError:
            return None
    else:
        line = next((ln for ln in cpuinfo.splitlines() if ln.startswith("flags")), "")
    if not line:
        return None
    flags = set(line.partition(":")[2].split())
    return [f for f in X86_64_V3_FLAGS if f not in flags]


def v3_unavailable() -> str | None:
    """Why the x86-64-v3 build cannot run here, or None when it can."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        return f"it exists for x86-64 Linux only (this is {sys.platform} on {platform.machine()})"
    if not V3_BUILD.is_file():
        return f"this installation has no {V3_BUILD.name} (built without the cpu-dispatch feature)"
    missing = missing_x86_64_v3_flags()
    if missing is None:
        return "/proc/cpuinfo does not list this CPU's flags"
    if missing:
        return "this CPU lacks " + ", ".join(missing)
    return None


def load_core() -> None:
    """Registers the x86-64-v3 build as `harpy_rs._core` when it is chosen (before anything
    imports `_core`); otherwise the normal import finds the baseline build."""
    wanted = os.environ.get(CPU_ENV, "")
    if wanted not in ("", "x86-64", "x86-64-v3"):
        raise ImportError(f"{CPU_ENV}={wanted!r}: expected 'x86-64' (the baseline build), 'x86-64-v3' or unset")
    if "harpy_rs._core" in sys.modules:
        return  # loaded already (importlib.reload of the package): an extension loads once
    if wanted == "x86-64":
        return
    why_not = v3_unavailable()
    if why_not is not None:
        if wanted == "x86-64-v3":
            raise ImportError(f"{CPU_ENV}=x86-64-v3, but the x86-64-v3 build cannot run: {why_not}")
        return
    spec = importlib.util.spec_from_file_location("harpy_rs._core", V3_BUILD)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["harpy_rs._core"] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules["harpy_rs._core"]
        raise
