"""The import-time CPU check (python/harpy_rs/_cpu.py): the extension is compiled for
x86-64-v3 on x86-64 Linux, and a CPU without those instructions must get an ImportError that
says how to rebuild, not an interpreter killed by an illegal instruction."""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest

import harpy_rs as hr
from harpy_rs import _cpu

V3_CPU = "processor : 0\nflags : fpu sse2 avx avx2 bmi1 bmi2 f16c fma abm movbe xsave\n"
OLD_CPU = "processor : 0\nflags : fpu sse2 sse4_2 popcnt xsave\n"


def test_flags_are_read_from_cpuinfo():
    assert _cpu.missing_x86_64_v3_flags(V3_CPU) == []
    assert _cpu.missing_x86_64_v3_flags(OLD_CPU) == ["avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe"]
    assert _cpu.missing_x86_64_v3_flags("no flags line\n") == []


def test_this_cpu_runs_this_build():
    # We are running, so the build's instruction set is one this CPU has.
    assert hr._core.BUILD_TARGET in ("x86-64-v3", "x86-64", platform.machine())
    if hr._core.BUILD_TARGET == "x86-64-v3":
        assert _cpu.missing_x86_64_v3_flags() == []


def test_a_cpu_without_v3_gets_an_import_error_naming_the_fix(monkeypatch):
    monkeypatch.delenv("_HARPY_RS_CPU_PROBE", raising=False)
    monkeypatch.setattr(_cpu, "missing_x86_64_v3_flags", lambda: ["avx2", "fma"])
    crashed = subprocess.CompletedProcess(args=[], returncode=-4)  # SIGILL in the probe
    monkeypatch.setattr(_cpu.subprocess, "run", lambda *a, **k: crashed)
    with pytest.raises(ImportError, match=r"lacks avx2, fma.*RUSTFLAGS=\"-C target-cpu=x86-64\""):
        _cpu.check()


def test_a_baseline_rebuild_passes_the_check(monkeypatch):
    monkeypatch.delenv("_HARPY_RS_CPU_PROBE", raising=False)
    monkeypatch.setattr(_cpu, "missing_x86_64_v3_flags", lambda: ["avx2"])
    calls = []

    def run(cmd, env, **kwargs):
        assert cmd[0] == sys.executable
        calls.append(env["_HARPY_RS_CPU_PROBE"])
        return subprocess.CompletedProcess(args=cmd, returncode=0)

    monkeypatch.setattr(_cpu.subprocess, "run", run)
    _cpu.check()  # the probe ran and succeeded: no error
    assert calls == ["1"]


def test_the_probe_itself_runs_on_a_cpu_that_can(monkeypatch):
    # The real child process: if its snippet broke, every older CPU would be refused.
    monkeypatch.delenv("_HARPY_RS_CPU_PROBE", raising=False)
    monkeypatch.setattr(_cpu, "missing_x86_64_v3_flags", lambda: ["avx2"])
    _cpu.check()
