"""Which build of the extension runs (python/harpy_rs/_cpu.py, build.rs): on x86-64 Linux the
package holds a baseline build and an x86-64-v3 one; a CPU with AVX2/FMA/BMI2 loads the second,
any other the first, and both compute the same bits."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys

import pytest

import harpy_rs as hr
from harpy_rs import _cpu

V3_CPU = (
    "processor : 0\nflags : fpu sse2 pni ssse3 sse4_1 sse4_2 popcnt cx16 lahf_lm"
    " avx avx2 bmi1 bmi2 f16c fma abm movbe xsave\n"
)
OLD_CPU = "processor : 0\nflags : fpu sse2 pni ssse3 sse4_1 sse4_2 popcnt cx16 lahf_lm xsave\n"


def test_flags_are_read_from_cpuinfo():
    assert _cpu.missing_x86_64_v3_flags(V3_CPU) == []
    assert _cpu.missing_x86_64_v3_flags(OLD_CPU) == ["avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe"]
    assert _cpu.missing_x86_64_v3_flags("no flags line\n") is None


def test_the_build_running_is_the_one_chosen():
    # We are running, so this CPU has the build's instructions. Where the x86-64-v3 build is
    # installed and runs here, it is the one loaded, unless the baseline is asked for.
    running = hr._core.BUILD_TARGET
    assert running in ("x86-64-v3", "x86-64", platform.machine())
    if _cpu.v3_unavailable() is None:
        wanted = "x86-64" if os.environ.get(_cpu.CPU_ENV) == "x86-64" else "x86-64-v3"
        assert running == wanted
        assert hr._core.__file__.endswith("_core_x86_64_v3.abi3.so" if wanted == "x86-64-v3" else "_core.abi3.so")
    if running == "x86-64-v3":
        assert _cpu.missing_x86_64_v3_flags() == []


@pytest.mark.parametrize("value", ["avx2", "native", "X86-64", " x86-64"])
def test_an_unknown_choice_is_an_import_error_naming_the_variable(monkeypatch, value):
    monkeypatch.setenv(_cpu.CPU_ENV, value)
    with pytest.raises(ImportError, match=rf"HARPY_RS_CPU={value!r}: expected 'x86-64'"):
        _cpu.load_core()


def test_insisting_on_v3_where_it_cannot_run_says_why(monkeypatch):
    monkeypatch.delitem(sys.modules, "harpy_rs._core")  # as before the first import (restored after)
    monkeypatch.setenv(_cpu.CPU_ENV, "x86-64-v3")
    monkeypatch.setattr(_cpu, "missing_x86_64_v3_flags", lambda: ["avx2", "fma"])
    monkeypatch.setattr(_cpu, "V3_BUILD", _cpu.V3_BUILD.with_name("__init__.py"))  # a file that exists
    if sys.platform == "linux" and platform.machine() == "x86_64":
        with pytest.raises(ImportError, match="cannot run: this CPU lacks avx2, fma"):
            _cpu.load_core()
    else:
        with pytest.raises(ImportError, match="x86-64 Linux only"):
            _cpu.load_core()


def test_reloading_the_package_keeps_the_loaded_build():
    import importlib

    before = hr._core
    importlib.reload(hr)
    assert hr._core is before and sys.modules["harpy_rs._core"] is before
    assert hr.HarpyModel(hr.Params.default()).accelerations(hr.standing_state()).shape == (12,)


def test_a_cpu_without_v3_keeps_the_baseline(monkeypatch):
    monkeypatch.delitem(sys.modules, "harpy_rs._core")  # as before the first import (restored after)
    monkeypatch.delenv(_cpu.CPU_ENV, raising=False)
    monkeypatch.setattr(_cpu, "missing_x86_64_v3_flags", lambda: ["avx2"])
    _cpu.load_core()  # no error, and nothing registered: the normal import finds the baseline
    assert "harpy_rs._core" not in sys.modules


# Forward dynamics on random states, 2 s of each integrator, a pushed 6 s walk: their bits.
_DIGEST = """
import hashlib, json, numpy as np, harpy_rs as hr
rng = np.random.default_rng(5)
p = hr.Params.default(); m = hr.HarpyModel(p)
xs = np.tile(hr.standing_state(p), (200, 1))
xs[:, 12:] += rng.normal(0.0, 0.5, (200, 18)); xs[:, 9:12] += rng.normal(0.0, 0.2, (200, 3))
parts = [m.accelerations(xs, rng.normal(0.0, 2.0, (200, 6)), rng.normal(0.0, 3.0, (200, 6)))]
for method in ("rk4", "semi_implicit", "verlet"):
    x0 = hr.standing_state(p); x0[11] += 1.0 if method == "rk4" else 0.0  # rk4 in flight (no stiff contact)
    sim = hr.Simulator(p, x0, dt=1e-4 if method == "rk4" else 1e-3, method=method)
    parts.append(sim.step(np.full(6, 0.2), np.tile([0.0, 0.0, 5.0], 2), n=200 if method == "rk4" else 2000))
r = hr.simulate_walk(duration=6.0, pushes=[hr.Push((8.0, 3.0, 0.0), t0=3.0, duration=0.1)])
parts += [r.x, r.u_joint, r.u_thrust, r.u_ground]
h = hashlib.sha256(b"".join(np.ascontiguousarray(a, dtype=np.float64).tobytes() for a in parts))
print(json.dumps({"build": hr._core.BUILD_TARGET, "status": r.status, "digest": h.hexdigest()}))
"""


def _digest(cpu: str) -> dict[str, str]:
    env = {**os.environ, _cpu.CPU_ENV: cpu}
    out = subprocess.run([sys.executable, "-c", _DIGEST], env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_both_builds_compute_the_same_bits():
    why_not = _cpu.v3_unavailable()
    if why_not is not None:
        pytest.skip(f"no x86-64-v3 build to compare: {why_not}")
    base, v3 = _digest("x86-64"), _digest("x86-64-v3")
    assert (base["build"], v3["build"]) == ("x86-64", "x86-64-v3")
    assert base["status"] == v3["status"] == "ok"
    assert v3["digest"] == base["digest"]
