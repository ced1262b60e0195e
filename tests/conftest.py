"""Shared fixtures and hypothesis strategies for the contract tests.

Hypothesis profiles: "dev" (40 examples, the default on a workstation), "ci" (200 examples,
derandomized so CI runs are reproducible: the default when the CI environment variable is set, as
.ci/run does). HYPOTHESIS_PROFILE picks one explicitly.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

import harpy_rs as hr

# MuJoCo picks its OpenGL backend when first imported: without a display, offscreen EGL (the MuJoCo
# replay's test renders; the crosscheck tests do not draw).
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("MUJOCO_GL", "egl")

settings.register_profile("dev", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile(
    "ci", max_examples=200, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))

S = hr.state.slice_of


def rotation(axis_angle: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: the rotation exp([θ]×), orthonormal to round-off."""
    th = np.asarray(axis_angle, dtype=float)
    a = float(np.linalg.norm(th))
    k = np.array([[0.0, -th[2], th[1]], [th[2], 0.0, -th[0]], [-th[1], th[0], 0.0]])
    if a < 1e-12:
        return np.eye(3) + k
    return np.eye(3) + np.sin(a) / a * k + (1.0 - np.cos(a)) / a**2 * (k @ k)


def static_sink(p: hr.Params) -> float:
    """Depth m g / (2 k_gp) at which each of two feet carries half the weight, m."""
    return p.total_mass * p.g / (2.0 * p.k_gp)


@pytest.fixture(scope="session")
def params() -> hr.Params:
    return hr.Params.default()


@pytest.fixture(scope="session")
def model(params: hr.Params) -> hr.HarpyModel:
    return hr.HarpyModel(params)


@pytest.fixture(scope="session")
def standing(params: hr.Params) -> np.ndarray:
    """Standing at rest, both feet sunk by the static sink (in contact)."""
    return hr.standing_state(params, clearance=-static_sink(params))


def _f(lo: float, hi: float) -> st.SearchStrategy[float]:
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def vec(n: int, lo: float, hi: float) -> st.SearchStrategy[np.ndarray]:
    return st.lists(_f(lo, hi), min_size=n, max_size=n).map(np.array)


_Uniform = Callable[[float, float, int], np.ndarray]


def _flight(u: _Uniform) -> np.ndarray:
    return hr.state.pack(
        R_B=rotation(u(-2.0, 2.0, 3)),
        p_B=u(-1.0, 1.0, 3) + np.array([0.0, 0.0, 3.0]),
        gamma_h=u(-1.0, 1.0, 2),
        phi_h=u(-1.0, 1.0, 2),
        phi_k=u(-1.0, 1.0, 2),
        omega_B=u(-3.0, 3.0, 3),
        v_B=u(-2.0, 2.0, 3),
        gamma_h_dot=u(-3.0, 3.0, 2),
        phi_h_dot=u(-3.0, 3.0, 2),
        phi_k_dot=u(-3.0, 3.0, 2),
    )


_STAND = hr.state.unpack(hr.standing_state(hr.Params.default()))


def _contact(u: _Uniform) -> np.ndarray:
    return hr.state.pack(
        R_B=rotation(u(-0.05, 0.05, 3)),
        p_B=_STAND["p_B"] + np.array([0.0, 0.0, u(-0.01, 0.004, 1)[0]]),
        gamma_h=u(-0.05, 0.05, 2),
        phi_h=_STAND["phi_h"] + u(-0.05, 0.05, 2),
        phi_k=_STAND["phi_k"] + u(-0.05, 0.05, 2),
        omega_B=u(-0.5, 0.5, 3),
        v_B=u(-0.3, 0.3, 3),
        gamma_h_dot=u(-0.5, 0.5, 2),
        phi_h_dot=u(-0.5, 0.5, 2),
        phi_k_dot=u(-0.5, 0.5, 2),
    )


def flight_state(rng: np.random.Generator) -> np.ndarray:
    """A random orientation and posture high above the ground (feet never touch for a
    second), random velocities."""
    return _flight(lambda lo, hi, n: rng.uniform(lo, hi, n))


def contact_state(rng: np.random.Generator) -> np.ndarray:
    """Near the standing pose with the feet around the ground (one, both or no foot in
    contact), sliding and compressing or rebounding."""
    return _contact(lambda lo, hi, n: rng.uniform(lo, hi, n))


@st.composite
def flight_states(draw: st.DrawFn) -> np.ndarray:
    return _flight(lambda lo, hi, n: draw(vec(n, lo, hi)))


@st.composite
def contact_states(draw: st.DrawFn) -> np.ndarray:
    return _contact(lambda lo, hi, n: draw(vec(n, lo, hi)))


def any_states() -> st.SearchStrategy[np.ndarray]:
    return st.one_of(flight_states(), contact_states())


def inputs() -> st.SearchStrategy[np.ndarray]:
    """Six inputs of moderate size (N·m, rad/s², N)."""
    return vec(6, -5.0, 5.0)


def interrupt_child(code: str, arg: str, after: float) -> tuple[str, str, float, int]:
    """Runs `code` (which prints "ready" before its long call) in a fresh interpreter with
    `arg`, sends SIGINT `after` s past "ready", and returns its stdout, stderr, the seconds it
    took to exit after the signal, and its return code."""
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen(
        [sys.executable, "-c", code, arg], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(after)
        sent = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
        waited = time.perf_counter() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return out, err, waited, proc.returncode
