"""Issue 17: hostile input, huge requests and faults — never a wrong answer, never a dead
interpreter, never a lost file.

One section per class of the issue (docs/reliability.md states the promises):
1. silently wrong results: every memory layout gives the C-ordered copy's answer; non-rotations,
   extreme states and blown-up walks are errors or failed statuses, never numbers;
2. a dead interpreter: requests that cannot fit are refused (in a child with an address-space
   limit, which must survive);
3. calls that cannot be stopped: Ctrl-C answered in a child; validation linear, by counts;
4. one bad run spoils many: a bad run is that run's status, a bad sweep refused up front;
5. errors a user cannot act on: every message names the argument;
6. files: special files refused, symlinks written through, parents made, no temporaries left;
7. threads: a Simulator in use by another thread says so.
"""

from __future__ import annotations

import gc
import importlib.util
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import interrupt_child
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import harpy_rs as hr
from harpy_rs import _core, export

P = hr.Params.default()
MODEL = hr.HarpyModel(P)
X_STAND = hr.standing_state(P)
X_CONTACT = hr.standing_state(P, clearance=-0.003)  # feet in the ground: the contact model runs


def raises(exc: type[BaseException], call: Callable[[], Any], *names: str) -> str:
    """Asserts `call` raises exactly `exc` (not a subclass's sibling) and that its message names
    every one of `names`; returns the message."""
    with pytest.raises(exc) as info:
        call()
    message = str(info.value)
    assert type(info.value) is exc, (type(info.value), message)
    for name in names:
        assert name in message, (name, message)
    return message


# =============================================================================================
# 1. Silently wrong results
# =============================================================================================


def layouts(a: np.ndarray) -> dict[str, np.ndarray]:
    """The values of the float64 C array `a` in other memory layouts, dtypes and containers."""
    wide = np.zeros(a.shape[:-1] + (2 * a.shape[-1],)) if a.ndim else None
    out: dict[str, Any] = {
        "fortran": np.asfortranarray(a),
        "negative strides": np.flip(np.ascontiguousarray(np.flip(a))),
        "big-endian": a.astype(">f8"),
        "read-only": np.array(a),
        "list": a.tolist(),
    }
    out["read-only"].flags.writeable = False
    if wide is not None:
        wide[..., ::2] = a
        out["every other element"] = wide[..., ::2]
    return out


# The capture-point functions with a valid value per argument: x-like (any sign), heights and
# gravities (positive), thrust accelerations and angles (any sign, small).
POSITIVE = {"z0", "g_eff", "mass", "max_excursion", "g"}
CP_FUNCTIONS: dict[str, tuple[Callable[..., Any], tuple[str, ...]]] = {
    "capture_point": (hr.capture_point, ("x", "xdot", "z0", "g_eff", "a_t")),
    "orbital_energy": (hr.orbital_energy, ("x", "xdot", "z0", "g_eff", "a_t")),
    "lip_state": (hr.lip_state, ("x", "xdot", "t", "z0", "g_eff", "a_t")),
    "time_to_fall": (hr.time_to_fall, ("x", "xdot", "z0", "g_eff", "max_excursion", "a_t")),
    "natural_frequency": (hr.natural_frequency, ("z0", "g_eff")),
    "time_constant": (hr.time_constant, ("z0", "g_eff")),
    "effective_gravity": (hr.effective_gravity, ("thrust", "mass", "theta_t")),
    "thrust_acceleration": (hr.thrust_acceleration, ("thrust", "mass", "theta_t")),
    "eigen_directions": (hr.eigen_directions, ("z0", "g_eff", "a_t")),
}
SCALARS = {"x": 0.02, "xdot": 0.1, "t": 0.3, "z0": 0.5, "g_eff": 6.9, "a_t": 0.3, "max_excursion": 0.2}
SCALARS |= {"thrust": 10.0, "mass": 4.9, "theta_t": 0.1}


def valid_values(name: str, shape: tuple[int, ...], seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    v = rng.uniform(-0.1, 0.1, shape)
    if name in POSITIVE:
        return SCALARS[name] + np.abs(v)
    if name == "t":
        return np.abs(v)
    if name == "thrust":
        return 20.0 * np.abs(v)
    return v


def same(a: Any, b: Any) -> bool:
    """Bit-identical results, element for element and in shape (tuples item by item)."""
    if isinstance(a, tuple):
        return isinstance(b, tuple) and len(a) == len(b) and all(same(p, q) for p, q in zip(a, b))
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def test_the_issue_example_a_transposed_array_gives_its_own_elements() -> None:
    a = np.arange(12.0).reshape(3, 4) / 10
    got = hr.capture_point(a.T, 0.0, 0.5, 9.81)
    assert np.array_equal(got, a.T)  # xdot = 0, a_t = 0: the capture point is x itself
    got = hr.capture_point(a.T, a.T, 0.5, 9.81)
    assert np.array_equal(got, a.T + a.T * np.sqrt(0.5 / 9.81))


@pytest.mark.parametrize("function", sorted(CP_FUNCTIONS))
def test_capture_point_functions_read_every_layout_as_its_c_copy(function: str) -> None:
    f, names = CP_FUNCTIONS[function]
    for k, name in enumerate(names):
        a = valid_values(name, (3, 5), seed=k)
        args = [SCALARS[n] for n in names]
        args[k] = a
        expected = f(*args)
        for layout, variant in layouts(a).items():
            args[k] = variant
            assert same(f(*args), expected), (function, name, layout)
    # Every argument an array at once, each in the transposed layout.
    arrays = [np.asfortranarray(valid_values(n, (4, 6), seed=9 + k)) for k, n in enumerate(names)]
    expected = f(*[np.ascontiguousarray(a) for a in arrays])
    assert same(f(*arrays), expected), function


@pytest.mark.parametrize("function", sorted(CP_FUNCTIONS))
def test_capture_point_functions_broadcast_as_numpy_does(function: str) -> None:
    f, names = CP_FUNCTIONS[function]
    shapes = [(4, 1), (1, 3), (3,), (), (4, 3), (1, 1)]
    args = [valid_values(n, shapes[k % len(shapes)], seed=k) for k, n in enumerate(names)]
    shape = np.broadcast_shapes(*[np.shape(a) for a in args])
    full = [np.ascontiguousarray(np.broadcast_to(a, shape)) for a in args]
    assert same(f(*args), f(*full)), function
    # Stride-0 views (np.broadcast_to) read as the arrays they stand for.
    views = [np.broadcast_to(a, shape) for a in args]
    assert same(f(*views), f(*full)), function


def test_narrow_and_integer_dtypes_are_read_as_their_float64_values() -> None:
    x32 = np.linspace(-0.1, 0.1, 7, dtype=np.float32)
    assert same(hr.capture_point(x32, 0.0, 0.5, 9.81), hr.capture_point(x32.astype(np.float64), 0.0, 0.5, 9.81))
    xi = np.arange(-3, 4, dtype=np.int16)
    assert same(hr.capture_point(xi, 1, 1, 4), hr.capture_point(xi.astype(np.float64), 1.0, 1.0, 4.0))
    # A 0-d array and a numpy scalar are scalars: a float back, not an array.
    assert isinstance(hr.capture_point(np.array(0.1), 0.0, 0.5, 9.81), float)
    assert isinstance(hr.capture_point(np.float32(0.1), 0.0, 0.5, 9.81), float)


def test_negative_zero_heights_are_refused_on_every_path() -> None:
    # −0.0 is not a positive height, whichever loop (contiguous or general) reads it.
    z = np.full(5, 0.5)
    z[3] = -0.0
    raises(hr.InvalidInputError, lambda: hr.capture_point(0.0, 0.0, z, 9.81), "z0[3]", "> 0")
    raises(hr.InvalidInputError, lambda: hr.capture_point(0.0, 0.0, z[::-1], 9.81), "z0[1]", "> 0")
    # A non-negative thrust admits −0.0 on every path (as u >= 0.0 does), with +0.0's answer.
    u = np.full(4, 3.0)
    u[1] = -0.0
    for view in (u, u[::-1]):
        assert same(hr.effective_gravity(view, 4.9, 0.1), hr.effective_gravity(np.abs(view), 4.9, 0.1))
    raises(hr.InvalidInputError, lambda: hr.effective_gravity(-u, 4.9), "thrust[0]", ">= 0")


@pytest.mark.parametrize("bad, shown", [(np.nan, "NaN"), (np.inf, "inf"), (-np.inf, "-inf")])
def test_a_non_finite_value_is_named_by_its_index_in_every_layout(bad: float, shown: str) -> None:
    a = np.zeros((3, 4))
    a[2, 1] = bad
    for layout, variant in layouts(a).items():
        if layout == "list":
            continue
        raises(hr.InvalidInputError, lambda v=variant: hr.capture_point(v, 0.0, 0.5, 9.81), "x[2, 1]", shown)


def test_extreme_but_finite_results_are_errors_not_inf() -> None:
    # g' tiny against z0: 1/ω' overflows float64; the element is named, no inf handed back.
    g = np.array([9.81, 1e-320])
    raises(hr.NumericalError, lambda: hr.capture_point(1.0, 1.0, 1.0, g), "[1]")
    # Extreme finite velocities overflow the dynamics: an error naming the state, not NaN.
    x = X_STAND.copy()
    x[hr.state.slice_of("omega_B")] = 1e200
    raises(hr.NumericalError, lambda: MODEL.accelerations(x), "x[0]")
    stack = np.stack([X_STAND, x, X_STAND])
    raises(hr.NumericalError, lambda: MODEL.accelerations(stack), "x[1]")


@pytest.mark.parametrize("layout", ["fortran", "negative strides", "every other element", "big-endian", "read-only"])
def test_model_stacks_and_converters_read_every_layout_as_their_c_copy(layout: str) -> None:
    rng = np.random.default_rng(3)
    xs = np.tile(X_CONTACT, (5, 1))
    xs[:, hr.state.slice_of("phi_k_dot")] += rng.normal(0, 0.3, (5, 2))
    xs[:, hr.state.slice_of("v_B")] += rng.normal(0, 0.1, (5, 3))
    variant = layouts(xs)[layout]
    for call in (
        MODEL.accelerations,
        MODEL.ground_forces,
        MODEL.com,
        lambda x: export.to_mujoco(x)[1],
        lambda x: export.to_pinocchio(x)[0],
    ):
        assert same(call(variant), call(xs)), (layout, call)
    rotations = np.stack([hr.state.unpack(x)["R_B"] for x in xs]) @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rotations *= np.sign(np.linalg.det(rotations))[:, None, None]
    assert same(export.rotation_to_quaternion(layouts(rotations)[layout]), export.rotation_to_quaternion(rotations))


@pytest.mark.parametrize(
    "matrix, shown",
    [
        (np.diag([1.0, 1.0, 2.0]), "R^T R - I"),  # scaled
        (np.array([[1.0, 0.1, 0], [0, 1, 0], [0, 0, 1]]), "R^T R - I"),  # sheared
        (np.diag([1.0, 1.0, -1.0]), "reflection"),  # orthonormal, det −1
        (np.full((3, 3), np.nan), "NaN"),
        (np.zeros((3, 3)), "R^T R - I"),
    ],
)
def test_rotation_to_quaternion_refuses_what_is_not_a_rotation(matrix: np.ndarray, shown: str) -> None:
    raises(hr.InvalidInputError, lambda: export.rotation_to_quaternion(matrix), "R", shown)
    stack = np.stack([np.eye(3), matrix, np.eye(3)])
    raises(hr.InvalidInputError, lambda: export.rotation_to_quaternion(stack), "R[1", shown)


@pytest.mark.parametrize(
    "kwargs, status",
    [
        ({"method": "rk4"}, "step_too_large"),  # rk4 at 1 ms is beyond the friction's stability bound
        ({"config": {"stance_kp": 1e9, "stance_kd": 1e7}}, "diverged"),
    ],
)
def test_a_walk_that_blows_up_is_never_ok_and_records_only_finite_values(kwargs: dict[str, Any], status: str) -> None:
    r = hr.simulate_walk(duration=2.0, **kwargs)
    assert r.status == status, (r.status, r.message)
    assert r.message
    assert r.t_end < 2.0
    for name in r.channel_names:
        values = np.asarray(getattr(r, name), dtype=float)
        assert np.isfinite(values).all(), name
    s = r.summary()
    assert s["status"] == status


# Finite, valid inputs that cast safely to float64, in any layout and broadcast shape, give
# numpy's answer (the closed forms of docs/capture_point.md written in numpy).
def _numpy_capture_point(x, xd, z0, g, a):  # type: ignore[no-untyped-def]
    return x + a * z0 / g + xd * np.sqrt(z0 / g)


def _numpy_orbital_energy(x, xd, z0, g, a):  # type: ignore[no-untyped-def]
    return 0.5 * xd * xd - 0.5 * (g / z0) * (x + a * z0 / g) ** 2


SMALL = st.floats(-10.0, 10.0, allow_nan=False, width=64)
POS = st.floats(0.05, 50.0, allow_nan=False, width=64)
SAFE_DTYPES = st.sampled_from([np.float64, np.float32, np.int32, np.int8, ">f8", "<f4"])


@st.composite
def array_in_any_layout(
    draw: st.DrawFn, shape: tuple[int, ...], elements: st.SearchStrategy[float], positive: bool
) -> Any:
    a = draw(hnp.arrays(np.float64, shape, elements=elements))
    dtype = np.dtype(draw(SAFE_DTYPES))
    if dtype.kind == "i":  # whole numbers, positive ones kept positive
        a = np.round(a)
        a = np.maximum(a, 1.0) if positive else a
    a = a.astype(dtype)
    how = draw(st.sampled_from(["c", "fortran", "reversed", "strided", "readonly", "scalar-like"]))
    if how == "fortran":
        a = np.asfortranarray(a)
    elif how == "reversed" and a.ndim:
        a = np.flip(np.ascontiguousarray(np.flip(a)))
    elif how == "strided" and a.ndim:
        wide = np.zeros(a.shape[:-1] + (2 * a.shape[-1],), dtype=a.dtype)
        wide[..., ::2] = a
        a = wide[..., ::2]
    elif how == "readonly":
        a = np.array(a)
        a.flags.writeable = False
    return a


@st.composite
def broadcast_args(draw: st.DrawFn) -> tuple[Any, ...]:
    shapes = draw(hnp.mutually_broadcastable_shapes(num_shapes=5, max_dims=3, max_side=5)).input_shapes
    kinds = [SMALL, SMALL, POS, POS, st.floats(-2.0, 2.0, allow_nan=False)]
    return tuple(draw(array_in_any_layout(s, k, k is POS)) for s, k in zip(shapes, kinds))


@given(broadcast_args())
def test_property_capture_point_and_orbital_energy_give_numpys_answer(args: tuple[Any, ...]) -> None:
    as_f64 = [np.asarray(a, dtype=np.float64) for a in args]
    for ours, theirs in [(hr.capture_point, _numpy_capture_point), (hr.orbital_energy, _numpy_orbital_energy)]:
        got = np.asarray(ours(*args))
        want = theirs(*as_f64)
        assert got.shape == np.shape(want)
        scale = 1.0 + np.abs(want)
        assert np.all(np.abs(got - want) <= 1e-12 * scale), ours.__name__


@given(broadcast_args())
def test_property_every_layout_gives_the_c_copys_bits(args: tuple[Any, ...]) -> None:
    c_copies = [np.array(a, dtype=np.float64, order="C") for a in args]  # ascontiguousarray makes 0-d 1-d
    for f in (hr.capture_point, hr.orbital_energy):
        assert same(np.asarray(f(*args)), np.asarray(f(*c_copies)))
    assert same(hr.natural_frequency(args[2], args[3]), hr.natural_frequency(c_copies[2], c_copies[3]))


@given(st.integers(1, 6), st.sampled_from(["c", "fortran", "reversed"]), st.integers(0, 2**31))
def test_property_quaternion_converters_round_trip_in_any_layout(n: int, how: str, seed: int) -> None:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, :1] + (q[:, :1] == 0))  # w >= 0: the converter's sign convention
    r = export.quaternion_to_rotation(q)
    if how == "fortran":
        r = np.asfortranarray(r)
    elif how == "reversed":
        r = np.flip(np.ascontiguousarray(np.flip(r)))
    back = export.rotation_to_quaternion(r)
    assert np.allclose(back, q, atol=1e-12)
    # numpy's answer for the rotation: R = I + 2w[v]x + 2[v]x^2
    w, v = q[:, 0], q[:, 1:]
    k = np.zeros((n, 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    k -= np.transpose(k, (0, 2, 1))
    assert np.allclose(r, np.eye(3) + 2 * w[:, None, None] * k + 2 * k @ k, atol=1e-12)


@st.composite
def states_in_any_layout(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A stack of valid states (a C copy), the same stack in a drawn layout, and the unit
    quaternions (w >= 0) of their rotations."""
    n = draw(st.integers(1, 5))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    w, v = q[:, 0], q[:, 1:]
    k = np.zeros((n, 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    k -= np.transpose(k, (0, 2, 1))
    r = np.eye(3) + 2 * w[:, None, None] * k + 2 * k @ k  # numpy's rotation of q
    xs = np.concatenate([r.reshape(n, 9), rng.uniform(-1, 1, (n, 21))], axis=1)
    how = draw(st.sampled_from(["c", "fortran", "reversed", "strided", "big-endian"]))
    names = {"strided": "every other element", "reversed": "negative strides"}
    variant = {"c": xs, **layouts(xs)}[names.get(how, how)]
    return xs, variant, q


@given(states_in_any_layout())
def test_property_state_converters_give_numpys_answer_in_any_layout(
    drawn: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> None:
    xs, variant, quat = drawn
    s = {name: xs[:, hr.state.slice_of(name)] for name in hr.state.LAYOUT}
    # the tools' joint order: per leg (left first) pelvis, hip, knee
    joints = np.stack([s[j][:, leg] for leg in (0, 1) for j in ("gamma_h", "phi_h", "phi_k")], axis=1)
    rates = [s["gamma_h_dot"], s["phi_h_dot"], s["phi_k_dot"]]
    joint_rates = np.stack(
        [rates[0][:, 0], rates[1][:, 0], rates[2][:, 0], rates[0][:, 1], rates[1][:, 1], rates[2][:, 1]], 1
    )
    qpos, qvel = export.to_mujoco(variant)
    assert same((qpos, qvel), export.to_mujoco(xs))
    assert np.allclose(qpos, np.concatenate([s["p_B"], quat, joints], 1), rtol=0, atol=1e-12)
    assert np.allclose(qvel, np.concatenate([s["v_B"], s["omega_B"], joint_rates], 1), rtol=0, atol=1e-12)
    q, v = export.to_pinocchio(variant)
    r = xs[:, :9].reshape(-1, 3, 3)
    body_velocity = np.einsum("nji,nj->ni", r, s["v_B"])  # R_B^T v_B
    assert np.allclose(q, np.concatenate([s["p_B"], quat[:, 1:], quat[:, :1], joints], 1), rtol=0, atol=1e-12)
    assert np.allclose(v, np.concatenate([body_velocity, s["omega_B"], joint_rates], 1), rtol=0, atol=1e-12)
    # and back, in the tool's arrays' own odd layouts
    assert np.allclose(export.from_mujoco(np.asfortranarray(qpos), qvel[::-1][::-1]), xs, rtol=0, atol=1e-12)
    assert np.allclose(export.from_pinocchio(q, np.asfortranarray(v)), xs, rtol=0, atol=1e-12)


# =============================================================================================
# 2. A dead interpreter: every request sized before it is made
# =============================================================================================

MEMORY_CHILD = textwrap.dedent(
    """
    import resource, sys
    limit = 3 << 30  # 3 GiB of address space: every request below needs far more
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    import numpy as np
    import harpy_rs as hr
    from harpy_rs import export
    p = hr.Params.default(); m = hr.HarpyModel(p); x = hr.standing_state(p)
    big = lambda k: np.broadcast_to(x, (k, 30))  # a few bytes standing for k states
    calls = {
        "walk": lambda: hr.simulate_walk(duration=1e6),
        "open loop": lambda: m.simulate(x, 1e5, 1e-4),
        "vlip": lambda: hr.VLIP.from_params(p).simulate([0, 0, 0.5], [0, 0, 0], 1e5, 1e-6, "hold_height"),
        "capture point": lambda: hr.capture_point(np.zeros((1, 100_000)), np.zeros((100_000, 1)), 0.5, 9.81),
        "accelerations": lambda: m.accelerations(big(10**9)),
        "mass matrix": lambda: m.mass_matrix(big(10**7)),
        "jacobians": lambda: m.jacobians(big(10**8)),
        "cop": lambda: m.cop(big(10**9)),
        "converter": lambda: export.to_mujoco(big(10**9)),
        "rotations": lambda: export.rotation_to_quaternion(np.broadcast_to(np.eye(3), (10**9, 3, 3))),
    }
    for name, call in calls.items():
        try:
            call()
            print(name, "|", "returned")
        except MemoryError as e:
            print(name, "|", type(e).__name__, "|", str(e).split(":")[0], flush=True)
    rs = hr.simulate_batch([{"duration": 1e6}, {"duration": 0.2}], records=True)
    print("batch", "|", rs[0].status, "|", rs[0].message.split(":")[1].strip(), "|", rs[1].status)
    print("alive", m.accelerations(x).shape, hr.simulate_walk(duration=0.1).status, flush=True)
    """
)


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_AS as Linux enforces it")
def test_requests_that_cannot_fit_are_refused_and_the_interpreter_survives() -> None:
    out = subprocess.run([sys.executable, "-c", MEMORY_CHILD], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    lines = {line.split(" | ")[0]: line.split(" | ")[1:] for line in out.stdout.splitlines() if " | " in line}
    expected_field = {
        "walk": "duration (the record of every record_every-th tick)",
        "open loop": "duration (with dt and record_every: the recording)",
        "vlip": "duration",
        "capture point": "the arguments' broadcast shape",
        "accelerations": "x",
        "mass matrix": "x (the stack's result)",
        "jacobians": "x",
        "cop": "x",
        "converter": "x",
        "rotations": "R",
    }
    for name, field in expected_field.items():
        assert lines[name][0] == "RequestTooLargeError", (name, lines[name])
        assert lines[name][1].startswith(field.split(" (")[0]), (name, lines[name])
    assert lines["batch"] == ["error", "duration (the record of every record_every-th tick)", "ok"]
    assert out.stdout.splitlines()[-1] == "alive (12,) ok"


def test_request_too_large_is_a_memory_error_and_a_harpy_error() -> None:
    assert issubclass(hr.RequestTooLargeError, MemoryError)
    assert issubclass(hr.RequestTooLargeError, hr.HarpyError)
    with pytest.raises(MemoryError) as info:
        hr.capture_point(np.zeros((1, 10**6)), np.zeros((10**6, 1)), 0.5, 9.81)  # 8 TB
    assert "bytes" in str(info.value) and "broadcast shape" in str(info.value)


# =============================================================================================
# 3. Calls that cannot be stopped
# =============================================================================================

INTERRUPT_CHILD = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    import harpy_rs as hr
    p = hr.Params.default(); m = hr.HarpyModel(p); x = hr.standing_state(p, clearance=-0.003)
    calls = {
        # 1e6 integrator steps per controller tick: the walk must poll inside the tick
        "walk with a tiny step": lambda: hr.simulate_walk(duration=10.0, dt=1e-9),
        "batch on one thread": lambda: hr.simulate_batch([{"duration": 2000.0}] * 8, threads=1),
        "batch with many threads": lambda: hr.simulate_batch([{"duration": 2000.0}] * 2, threads=64),
        "broadcast time_to_fall": lambda: hr.time_to_fall(
            np.zeros((1, 6000)), np.full((6000, 1), 0.1), 0.5, 9.81, 0.3),
        "contiguous lip_state": lambda: hr.lip_state(np.zeros(60_000_000), 0.1, 0.5, 0.5, 9.81),
        "stack of accelerations": lambda: m.accelerations(np.broadcast_to(x, (2_000_000, 30))),
        "simulator steps": lambda: hr.Simulator(p, hr.standing_state(p, clearance=2.0), 1e-4).step(n=10**9),
        "limit cycle": lambda: hr.analysis.limit_cycle(newton_steps=1000, tol=1e-300, settle_strides=10**6)
            if hasattr(hr, "analysis") else time.sleep(100),
    }
    call = calls[sys.argv[1]]
    print("ready", flush=True)
    t0 = time.perf_counter()
    try:
        call()
    except KeyboardInterrupt:
        print(f"interrupted {time.perf_counter() - t0:.3f}", flush=True)
        sys.exit(0)
    print("finished", flush=True)
    """
)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize(
    "entry",
    [
        "walk with a tiny step",
        "batch on one thread",
        "batch with many threads",
        "broadcast time_to_fall",
        "contiguous lip_state",
        "stack of accelerations",
        "simulator steps",
    ],
)
def test_ctrl_c_is_answered_within_two_seconds(entry: str) -> None:
    out, err, waited, returncode = interrupt_child(INTERRUPT_CHILD, entry, after=0.3)
    lines = out.split()
    assert lines[:1] == ["interrupted"], (out, err[-2000:])
    assert returncode == 0
    assert waited < 2.0, waited  # generous: the 0.1 s target is measured in benches/interrupts.py


@pytest.mark.parametrize("order", ["sorted", "reversed", "scrambled", "in bursts"])
def test_checking_pushes_is_not_super_linear(order: str) -> None:
    def pushes(n: int) -> list[hr.Push]:
        # in bursts: eight at a time start together (the most that may act at once)
        t0 = [0.01 * (i // 8) for i in range(n)] if order == "in bursts" else [0.01 * i for i in range(n)]
        if order == "reversed":
            t0 = t0[::-1]
        elif order == "scrambled":
            t0 = list(np.random.default_rng(n).permutation(t0))
        return [hr.Push([1.0, 0.0, 0.0], t0=t, duration=0.005) for t in t0]

    counts = [_core._push_check_comparisons(pushes(n), 1e-3) for n in (2_000, 4_000, 8_000)]
    # n log n doubles to 2.2x at these sizes; n^2 would give 4x.
    assert counts[1] / counts[0] < 2.5 and counts[2] / counts[1] < 2.5, counts


# =============================================================================================
# 4. One bad run spoils many
# =============================================================================================

BAD_RUNS: list[tuple[dict[str, Any], str, tuple[str, ...]]] = [
    ({"speed": float("nan")}, "InvalidParameterError", ("config.speed", "NaN")),
    ({"config": {"min_width": 0.5, "max_width": 0.1}}, "InvalidParameterError", ("min_width <= max_width",)),
    ({"config": {"step_time": "fast"}}, "InvalidInputError", ("config.step_time",)),
    ({"dt": 3e-4}, "InvalidInputError", ("dt",)),  # does not divide the controller period
    ({"duration": 0.0105}, "InvalidInputError", ("duration",)),  # not whole periods
    ({"x0": np.full(30, np.nan)}, "InvalidInputError", ("x0",)),
    ({"duration": 1e9, "record_every": 1}, "RequestTooLargeError", ("duration",)),
    ({"method": "euler"}, "InvalidParameterError", ("method",)),
]


def test_a_bad_run_in_a_batch_is_that_runs_status_and_the_others_are_untouched() -> None:
    good = {"duration": 0.5, "speed": 0.25}
    runs = [good] + [{"duration": 0.5, **bad} for bad, _, _ in BAD_RUNS] + [good]
    results = hr.simulate_batch(runs, records=True, threads=2)
    solo = hr.simulate_walk(duration=0.5, speed=0.25)
    for r in (results[0], results[-1]):
        assert r.status == "ok"
        assert r.x.tobytes() == solo.x.tobytes()
    for r, (_, kind, names) in zip(results[1:-1], BAD_RUNS):
        assert r.status == "error", r.message
        assert r.message.startswith(kind + ":"), r.message
        for name in names:
            assert name in r.message, (name, r.message)
        s = r.summary()
        # every metric NaN, never 0.0 (the commanded values and the time run, 0, are inputs)
        inputs = ("commanded_speed", "thrust_fraction", "duration")
        numbers = [v for k, v in s.items() if isinstance(v, float) and k not in inputs]
        assert numbers and all(math.isnan(v) for v in numbers), s


@pytest.mark.parametrize(
    "kwargs, names",
    [
        ({"min_width": 0.5, "max_width": 0.1}, ("config.min_width", "config.max_width")),
        ({"min_swing_fraction": 1.5, "max_swing_fraction": 1.0}, ("min_swing_fraction", "max_swing_fraction")),
        ({"first_swing": 2}, ("config.first_swing",)),
        ({"placement_freeze": 1.5}, ("config.placement_freeze",)),
        ({"control_dt": 0.0}, ("config.control_dt",)),
    ],
)
def test_every_configuration_is_checked_at_construction(kwargs: dict[str, Any], names: tuple[str, ...]) -> None:
    raises(hr.InvalidParameterError, lambda: hr.ControllerConfig(**kwargs), *names)


def test_a_bad_sweep_is_refused_before_its_checkpoint_exists(tmp_path: Path) -> None:
    path = tmp_path / "sweep.parquet"
    grid = {"speed": [0.2, 0.3], "min_width": [0.5], "max_width": [0.1]}
    raises(hr.InvalidInputError, lambda: hr.sweep(grid, path=path, duration=0.5), "run 0", "min_width <= max_width")
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []
    raises(hr.InvalidInputError, lambda: hr.sweep({"speed": [0.2]}, path=path, duration=0.0105), "duration")
    assert list(tmp_path.iterdir()) == []


# =============================================================================================
# 5. Errors a user can act on
# =============================================================================================


def test_panics_are_internal_errors_not_base_exceptions() -> None:
    with pytest.raises(Exception) as info:  # `except Exception` catches it
        _core._panic_for_test()
    assert type(info.value) is hr.InternalError
    assert isinstance(info.value, hr.HarpyError)
    assert "deliberate panic" in str(info.value) and "a bug of harpy-rs" in str(info.value)
    assert MODEL.accelerations(X_STAND).shape == (12,)


@pytest.mark.parametrize(
    "call, exc, names",
    [
        (lambda: hr.simulate_walk(duration=1.0, record_every=2**70), hr.InvalidParameterError, ("record_every",)),
        (lambda: hr.simulate_walk(duration=1.0, record_every=-1), hr.InvalidInputError, ("record_every", ">= 1")),
        (lambda: hr.Simulator(P, X_STAND, 1e-3).step(n=2**70), hr.InvalidInputError, ("n",)),
        (lambda: hr.Simulator(P, X_STAND, 1e-3).step(n=2.5), hr.InvalidInputError, ("n",)),
        (lambda: hr.simulate_batch([{}], threads=-1), hr.InvalidInputError, ("threads", "-1")),
        (lambda: hr.simulate_batch([{}], threads=2.5), hr.InvalidInputError, ("threads", "2.5")),
        (lambda: hr.simulate_batch([{}], threads="2"), hr.InvalidInputError, ("threads",)),
        (lambda: hr.simulate_walk(duration=1.0005), hr.InvalidInputError, ("duration", "control_dt")),
        (lambda: MODEL.simulate(X_STAND, 0.00105, 1e-4), hr.InvalidInputError, ("duration", "dt")),
        (lambda: hr.capture_region(10**9, 0.5, 9.81, 0.3, 0.3), hr.InvalidInputError, ("n_steps",)),
        (lambda: hr.ControllerConfig(step_time="a"), hr.InvalidInputError, ("config.step_time", "str")),
        (lambda: hr.ControllerConfig(step_time=True), hr.InvalidInputError, ("config.step_time", "bool")),
        (lambda: hr.ControllerConfig(first_swing=0.5), hr.InvalidInputError, ("config.first_swing", "integer")),
        (lambda: hr.ControllerConfig(no_such_field=1.0), TypeError, ("no_such_field",)),
        (
            lambda: hr.Terrain.slope(float("nan")) if hasattr(hr.Terrain, "slope") else hr.Terrain(float("nan")),
            hr.HarpyError,
            ("nan",),
        ),
    ],
)
def test_messages_name_the_argument(call: Callable[[], Any], exc: type[BaseException], names: tuple[str, ...]) -> None:
    with pytest.raises(exc) as info:
        call()
    message = str(info.value)
    for name in names:
        assert name.lower() in message.lower(), (name, message)


def test_a_python_scalar_is_called_a_number_not_an_array() -> None:
    message = raises(hr.InvalidInputError, lambda: MODEL.accelerations(5.0), "x")
    assert "(1,)" not in message and "a single number" in message
    message = raises(hr.InvalidInputError, lambda: hr.capture_point(float("nan"), 0.0, 0.5, 9.81), "x")
    assert "x[" not in message and "(1,)" not in message


def test_a_duration_of_zero_is_legal() -> None:
    # A walk records the ticks it runs (the state at each tick's start): none here.
    r = hr.simulate_walk(duration=0.0)
    assert r.status == "ok" and r.t_end == 0.0 and r.steps == 0 and r.x.shape == (0, 30)
    # The open loop returns the start.
    traj = MODEL.simulate(X_STAND, 0.0, 1e-3)
    assert traj.status == "ok" and len(traj.t) == 1 and traj.x[0].tobytes() == X_STAND.tobytes()


def _walk_file(tmp_path: Path) -> Path:
    path = tmp_path / "walk.npz"
    hr.simulate_walk(duration=0.2).save(path)
    return path


def test_corrupt_truncated_and_foreign_result_files_are_named(tmp_path: Path) -> None:
    good = _walk_file(tmp_path).read_bytes()
    cases = {
        "truncated.npz": good[: len(good) // 3],
        "empty.npz": b"",
        "text.npz": b"hello, not a result\n",
        "garbled.npz": good[:200] + bytes(len(good) - 200),
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
    np.savez(tmp_path / "foreign.npz", a=np.zeros(3))
    np.save(tmp_path / "array.npy", np.zeros(3))
    with zipfile.ZipFile(tmp_path / "badmeta.npz", "w") as z:
        z.writestr("meta.npy", b"\x93NUMPY garbage")
    np.savez(tmp_path / "newer.npz", meta=np.array(json.dumps({"format": "harpy-rs walk result 999"})))
    names = [*cases, "foreign.npz", "array.npy", "badmeta.npz", "newer.npz", "missing.npz"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        for name in names:
            message = raises(hr.InvalidInputError, lambda n=name: hr.WalkResult.load(tmp_path / n), name)
            assert "allow_pickle" not in message and "Traceback" not in message
        gc.collect()
    # No refused file is left open (numpy's np.load(path) leaks its file on a corrupt archive).
    assert [str(w.message) for w in caught if issubclass(w.category, ResourceWarning)] == []


def test_corrupt_and_foreign_sweep_files_are_named(tmp_path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = tmp_path / "sweep.parquet"
    hr.sweep({"speed": [0.2]}, path=path, duration=0.1)
    data = path.read_bytes()
    (tmp_path / "truncated.parquet").write_bytes(data[: len(data) // 2])
    (tmp_path / "text.parquet").write_text("speed,mean_speed\n0.2,0.1\n")
    pq.write_table(pa.table({"a": [1, 2]}), tmp_path / "foreign.parquet")
    for name in ["truncated.parquet", "text.parquet", "foreign.parquet", "missing.parquet"]:
        raises(hr.InvalidInputError, lambda n=name: hr.read_sweep(tmp_path / n), name)


def test_bad_parameter_files_are_named(tmp_path: Path) -> None:
    cases = {
        "syntax.toml": "[params\nm_b = 1\n",
        "unknown.toml": "no_such_field = 1.0\n",
        "type.toml": 'm_b = "heavy"\n',
        "range.toml": "m_b = -1.0\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(hr.HarpyError) as info:
            hr.Params.from_toml(tmp_path / name)
        assert name in str(info.value), str(info.value)
    (tmp_path / "binary.toml").write_bytes(b"\xff\xfe\x00")
    raises(hr.InvalidInputError, lambda: hr.Params.from_toml(tmp_path / "binary.toml"), "binary.toml")


# =============================================================================================
# 6. Files
# =============================================================================================

WRITERS: dict[str, Callable[[Path], Any]] = {
    "WalkResult.save": lambda p: hr.simulate_walk(duration=0.05).save(p),
    "WalkResult.to_parquet": lambda p: hr.simulate_walk(duration=0.05).to_parquet(p),
    "write_urdf": lambda p: export.write_urdf(P, p),
    "write_mjcf": lambda p: export.write_mjcf(P, p),
    "sweep": lambda p: hr.sweep({"speed": [0.2]}, path=p, duration=0.05, restart=True),
}
if importlib.util.find_spec("rerun") and importlib.util.find_spec("mujoco"):  # the [view] extra
    from harpy_rs import view as hr_view

    WRITERS["view.to_rerun"] = lambda p: hr_view.to_rerun(hr.simulate_walk(duration=0.05), p, every=25)
    WRITERS["view.mujoco_replay"] = lambda p: hr_view.mujoco_replay(
        hr.simulate_walk(duration=0.08), p, fps=25, size=(64, 48), viewer=False
    )


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_writers_make_missing_parents_and_leave_no_temporary(writer: str, tmp_path: Path) -> None:
    target = tmp_path / "a" / "b" / "out.file"
    WRITERS[writer](target)
    assert target.is_file() and target.stat().st_size > 0
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.file"]


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_writers_refuse_special_files(writer: str, tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    directory = tmp_path / "dir"
    directory.mkdir()
    for path, kind in [(fifo, "FIFO"), (directory, "directory"), (Path("/dev/null"), "character device")]:
        raises(hr.InvalidInputError, lambda p=path: WRITERS[writer](p), str(path), kind)
    assert fifo.exists() and not fifo.is_file() and directory.is_dir()
    assert Path("/dev/null").is_char_device()


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_writers_write_through_a_symlink_to_its_target(writer: str, tmp_path: Path) -> None:
    (tmp_path / "real").mkdir()
    target = tmp_path / "real" / "target"
    WRITERS[writer](target)  # a file of the writer's own kind (a sweep refuses to replace others)
    before = target.stat().st_ino
    link = tmp_path / "link"
    link.symlink_to(target)
    WRITERS[writer](link)
    assert link.is_symlink() and link.resolve() == target.resolve()
    assert target.is_file() and target.stat().st_ino != before  # replaced atomically, beside it
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["target"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "walk.npz"
    result = hr.simulate_walk(duration=0.05)
    result.save(path)
    before = path.read_bytes()

    def fail(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt  # as Ctrl-C in the middle of writing

    monkeypatch.setattr(np, "savez", fail)
    monkeypatch.setattr(np, "savez_compressed", fail)
    with pytest.raises(KeyboardInterrupt):
        result.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.npz"]


def test_a_stale_temporary_of_a_killed_writer_is_removed_by_the_next_write(tmp_path: Path) -> None:
    path = tmp_path / "walk.npz"
    code = textwrap.dedent(
        f"""
        import os, numpy as np, harpy_rs as hr
        np.savez = lambda *a, **k: os.kill(os.getpid(), 9)  # killed while the temporary is open
        hr.simulate_walk(duration=0.05).save({str(path)!r})
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == -signal.SIGKILL, out.stderr[-2000:]
    stale = [p.name for p in tmp_path.iterdir()]
    assert stale and "walk.npz" not in stale  # the killed writer left its temporary only
    hr.simulate_walk(duration=0.05).save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.npz"]
    assert hr.WalkResult.load(path).status == "ok"


# =============================================================================================
# 7. Threads
# =============================================================================================


def test_a_simulator_used_from_two_threads_says_it_is_in_use() -> None:
    x = hr.standing_state(P, clearance=2.0)
    sim = hr.Simulator(P, x, 1e-4)
    errors: list[BaseException] = []
    started = threading.Barrier(2)

    def work() -> None:
        started.wait()
        try:
            for _ in range(20):
                sim.step(n=20_000)
        except BaseException as e:  # recorded for the assertion
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors, "the two threads never met"
    for e in errors:
        assert type(e) is hr.InUseError, (type(e), e)
        assert isinstance(e, hr.HarpyError)
        assert "in use by another thread" in str(e) and "one thread at a time" in str(e)
    # The simulator is intact after the refusals: one thread at a time works.
    assert np.isfinite(sim.step(n=10)).all() and sim.status == "ok"


def test_paths_that_cannot_be_files_are_refused_naming_them(tmp_path: Path) -> None:
    from harpy_rs import cli

    result = hr.simulate_walk(duration=0.05)
    raises(hr.InvalidInputError, lambda: result.save(""), "path", "empty")
    (tmp_path / "afile").write_text("x")
    raises(hr.InvalidInputError, lambda: result.save(tmp_path / "afile" / "x.npz"), "afile", "under a file")
    raises(hr.InvalidInputError, lambda: hr.read_sweep(tmp_path), str(tmp_path), "directory")
    raises(hr.InvalidInputError, lambda: hr.WalkResult.load(tmp_path), str(tmp_path))
    raises(hr.InvalidInputError, lambda: hr.Params.from_toml(tmp_path), str(tmp_path))
    # The command line refuses an output "directory" that is a file before it walks.
    args = ["walk", "--duration", "0.1", "--no-figures", "--no-progress"]
    assert cli.main([*args, "--out", str(tmp_path / "afile")]) == 2
    assert cli.main([*args, "--out", str(tmp_path / "afile" / "sub")]) == 2
    assert (tmp_path / "afile").read_text() == "x"
