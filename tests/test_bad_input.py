"""Bad input (issue 2 item 8, the users.md table): every rule gives a HarpyError (a ValueError)
whose message names the field, the expected and the received value; no Rust panic kills the
interpreter; long calls release the GIL and stop on Ctrl-C."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from conftest import interrupt_child, rotation

import harpy_rs as hr

S = hr.state.slice_of


def raises_naming(call: Callable[[], Any], *parts: str, cls: type[hr.HarpyError] = hr.InvalidInputError) -> str:
    """Asserts `call` raises `cls` (a HarpyError and ValueError) whose message contains every
    part (case-insensitive); returns the message."""
    with pytest.raises(cls) as e:
        call()
    assert isinstance(e.value, hr.HarpyError) and isinstance(e.value, ValueError)
    msg = str(e.value)
    for part in parts:
        assert part.lower() in msg.lower(), f"{part!r} not in {msg!r}"
    return msg


@pytest.fixture(scope="module")
def x_ok() -> np.ndarray:
    return hr.standing_state(clearance=-0.003)


# Every entry point that takes a state: name -> call(model, x).
STATE_TAKERS: dict[str, Callable[[hr.HarpyModel, Any], Any]] = {
    "mass_matrix": lambda m, x: m.mass_matrix(x),
    "bias": lambda m, x: m.bias(x),
    "input_matrices": lambda m, x: m.input_matrices(x),
    "accelerations": lambda m, x: m.accelerations(x),
    "state_derivative": lambda m, x: m.state_derivative(x),
    "ground_forces": lambda m, x: m.ground_forces(x),
    "points": lambda m, x: m.points(x),
    "jacobians": lambda m, x: m.jacobians(x),
    "energy": lambda m, x: m.energy(x),
    "com": lambda m, x: m.com(x),
    "momentum": lambda m, x: m.momentum(x),
    "knee_torques": lambda m, x: m.knee_torques(x),
    "cop": lambda m, x: m.cop(x),
    "simulate": lambda m, x: m.simulate(x, 0.01, 1e-3, method="semi_implicit"),
    "Simulator": lambda m, x: hr.Simulator(m.params, x, 1e-3),
    "Simulator.reset": lambda m, x: hr.Simulator(m.params, hr.standing_state(), 1e-3).reset(x),
}
FIELD = {"simulate": "x0", "Simulator": "x0", "Simulator.reset": "x0"}
SINGLE_ONLY = {"simulate", "Simulator", "Simulator.reset"}


def field(name: str) -> str:
    return FIELD.get(name, "x")


@pytest.mark.parametrize("name", list(STATE_TAKERS))
@pytest.mark.parametrize("shape", [(29,), (31,), (30, 1), (2, 3, 30), (), (0,)])
def test_wrong_shape(model: hr.HarpyModel, name: str, shape: tuple[int, ...]) -> None:
    x = np.ones(shape)
    got = "(" + ", ".join(map(str, shape)) + (",)" if len(shape) == 1 else ")")
    raises_naming(lambda: STATE_TAKERS[name](model, x), field(name), "expected", "30", got)


@pytest.mark.parametrize("name", sorted(SINGLE_ONLY))
def test_a_stack_is_refused_where_one_state_is_expected(model: hr.HarpyModel, name: str, x_ok: np.ndarray) -> None:
    raises_naming(lambda: STATE_TAKERS[name](model, np.stack([x_ok, x_ok])), "x0", "(30,)", "(2, 30)")


@pytest.mark.parametrize("name", list(STATE_TAKERS))
@pytest.mark.parametrize(
    ("convert", "dtype_name"),
    [
        (lambda x: x.astype(complex), "complex"),
        (lambda x: x.astype(object), "object"),
        (lambda x: x.astype(str), "<U"),
        (lambda x: x.astype(bool), "bool"),
        (lambda x: ["1.0"] * 30, "<U"),
        (lambda x: [None] * 30, "object"),
    ],
    ids=["complex", "object", "str", "bool", "list-of-str", "list-of-None"],
)
def test_wrong_dtype(
    model: hr.HarpyModel, name: str, x_ok: np.ndarray, convert: Callable[[np.ndarray], Any], dtype_name: str
) -> None:
    raises_naming(lambda: STATE_TAKERS[name](model, convert(x_ok)), field(name), "real", dtype_name)


@pytest.mark.parametrize("name", list(STATE_TAKERS))
def test_not_an_array_at_all(model: hr.HarpyModel, name: str) -> None:
    ragged = [[1.0, 2.0], [3.0]]
    raises_naming(lambda: STATE_TAKERS[name](model, ragged), field(name), "expected", "list")
    raises_naming(lambda: STATE_TAKERS[name](model, "x"), field(name), "expected")


@pytest.mark.parametrize("name", list(STATE_TAKERS))
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("index", [0, 11, 17, 29])
def test_non_finite_values_name_the_index(
    model: hr.HarpyModel, name: str, x_ok: np.ndarray, bad: float, index: int
) -> None:
    x = x_ok.copy()
    x[index] = bad
    raises_naming(lambda: STATE_TAKERS[name](model, x), f"{field(name)}[{index}]", "finite", str(bad))
    if name not in SINGLE_ONLY:
        stack = np.stack([x_ok, x_ok, x])
        raises_naming(lambda: STATE_TAKERS[name](model, stack), f"x[2, {index}]", "finite", str(bad))


def _reported_error(msg: str) -> float:
    m = re.search(r"got \|R\^T R - I\| = ([0-9.eE+-]+)", msg)
    assert m, msg
    return float(m.group(1))


@pytest.mark.parametrize("name", list(STATE_TAKERS))
def test_non_orthonormal_rotation(model: hr.HarpyModel, name: str, x_ok: np.ndarray) -> None:
    for eps in (1e-8, 1e-4, 0.3):
        r = rotation(np.array([0.3, -0.2, 0.5]))
        r[1, 2] += eps
        x = x_ok.copy()
        x[S("R_B")] = r.reshape(9)
        msg = raises_naming(lambda x=x: STATE_TAKERS[name](model, x), field(name), "R_B", "orthonormal", "1e-9")
        want = np.linalg.norm(r.T @ r - np.eye(3))
        assert want > 1e-9
        assert _reported_error(msg) == pytest.approx(want, rel=1e-6)
    # Within the stated tolerance a rotation is accepted as given.
    r = rotation(np.array([0.3, -0.2, 0.5]))
    r[1, 2] += 1e-11
    x = x_ok.copy()
    x[S("R_B")] = r.reshape(9)
    STATE_TAKERS[name](model, x)


@pytest.mark.parametrize("name", list(STATE_TAKERS))
def test_reflection_is_refused(model: hr.HarpyModel, name: str, x_ok: np.ndarray) -> None:
    x = x_ok.copy()
    x[S("R_B")] = np.diag([1.0, -1.0, 1.0]).reshape(9)  # orthonormal, det -1
    raises_naming(lambda: STATE_TAKERS[name](model, x), field(name), "R_B", "det", "-1")


def test_the_bad_state_of_a_stack_is_named(model: hr.HarpyModel, x_ok: np.ndarray) -> None:
    x = x_ok.copy()
    x[S("R_B")] = (2 * np.eye(3)).reshape(9)
    raises_naming(lambda: model.accelerations(np.stack([x_ok, x_ok, x_ok, x])), "x[3]", "R_B")


# ---- inputs ---------------------------------------------------------------------------------

INPUT_TAKERS: dict[str, Callable[[hr.HarpyModel, Any, Any], Any]] = {
    "accelerations/u_joint": lambda m, x, u: m.accelerations(x, u_joint=u),
    "accelerations/u_thrust": lambda m, x, u: m.accelerations(x, u_thrust=u),
    "accelerations/u_ground": lambda m, x, u: m.accelerations(x, u_ground=u),
    "state_derivative/u_joint": lambda m, x, u: m.state_derivative(x, u_joint=u),
    "state_derivative/u_thrust": lambda m, x, u: m.state_derivative(x, u_thrust=u),
    "knee_torques/u_ground": lambda m, x, u: m.knee_torques(x, u_ground=u),
    "simulate/u_joint": lambda m, x, u: m.simulate(x, 0.01, 1e-3, u_joint=u, method="semi_implicit"),
    "simulate/u_thrust": lambda m, x, u: m.simulate(x, 0.01, 1e-3, u_thrust=u, method="semi_implicit"),
    "step/u_joint": lambda m, x, u: hr.Simulator(m.params, x, 1e-3).step(u_joint=u),
    "step/u_thrust": lambda m, x, u: hr.Simulator(m.params, x, 1e-3).step(u_thrust=u),
}


@pytest.mark.parametrize("name", list(INPUT_TAKERS))
def test_bad_inputs_name_the_input(model: hr.HarpyModel, x_ok: np.ndarray, name: str) -> None:
    call = INPUT_TAKERS[name]
    fld = name.split("/")[1]
    raises_naming(lambda: call(model, x_ok, np.zeros(5)), fld, "6", "(5,)")
    raises_naming(lambda: call(model, x_ok, np.zeros((6, 1))), fld, "(6, 1)")
    raises_naming(lambda: call(model, x_ok, np.zeros(6, dtype=complex)), fld, "complex")
    raises_naming(lambda: call(model, x_ok, np.zeros(6, dtype=bool)), fld, "bool")
    u = np.zeros(6)
    u[4] = np.nan
    raises_naming(lambda: call(model, x_ok, u), f"{fld}[4]", "finite", "nan")
    u[4] = -np.inf
    raises_naming(lambda: call(model, x_ok, u), f"{fld}[4]", "finite", "inf")


@pytest.mark.parametrize(
    "name",
    [
        "accelerations/u_joint",
        "accelerations/u_thrust",
        "accelerations/u_ground",
        "state_derivative/u_joint",
        "state_derivative/u_thrust",
        "knee_torques/u_ground",
    ],
)
def test_stacks_of_mismatched_length(model: hr.HarpyModel, x_ok: np.ndarray, name: str) -> None:
    call = INPUT_TAKERS[name]
    fld = name.split("/")[1]
    xs = np.stack([x_ok] * 3)
    raises_naming(lambda: call(model, xs, np.zeros((4, 6))), fld, "stack of 3", "stack of 4")
    raises_naming(lambda: call(model, xs, np.zeros((2, 6))), fld, "stack of 3", "stack of 2")
    # Stacked inputs with a single state: never broadcast the state silently.
    raises_naming(lambda: call(model, x_ok, np.zeros((3, 6))), "x", "stack", "single state")


def test_accelerations_inputs_mismatched_among_themselves(model: hr.HarpyModel, x_ok: np.ndarray) -> None:
    xs = np.stack([x_ok] * 3)
    raises_naming(
        lambda: model.accelerations(xs, np.zeros((3, 6)), np.zeros((3, 6)), np.zeros((5, 6))), "u_ground", "3", "5"
    )


def test_simulate_schedule_needs_one_row_per_step(model: hr.HarpyModel, x_ok: np.ndarray) -> None:
    raises_naming(
        lambda: model.simulate(x_ok, 0.01, 1e-3, u_joint=np.zeros((7, 6)), method="semi_implicit"),
        "u_joint",
        "(10, 6)",
        "(7, 6)",
    )
    raises_naming(
        lambda: model.simulate(x_ok, 0.01, 1e-3, u_thrust=np.zeros((11, 6)), method="semi_implicit"),
        "u_thrust",
        "(10, 6)",
        "(11, 6)",
    )


def test_step_takes_one_input_vector(params: hr.Params, x_ok: np.ndarray) -> None:
    sim = hr.Simulator(params, x_ok, 1e-3)
    raises_naming(lambda: sim.step(np.zeros((2, 6))), "u_joint", "(6,)", "(2, 6)")
    assert sim.t == 0.0 and sim.status == "ok"  # a refused call does not advance


# ---- time steps, durations, methods, counts -----------------------------------------------

DTS = [(0.0, "0"), (-1e-3, "-0.001"), (np.nan, "nan"), (np.inf, "inf"), (-np.inf, "-inf")]


@pytest.mark.parametrize(("dt", "shown"), DTS)
def test_bad_dt(model: hr.HarpyModel, x_ok: np.ndarray, dt: float, shown: str) -> None:
    raises_naming(lambda: model.simulate(x_ok, 0.01, dt), "dt", "expected", shown)
    raises_naming(lambda: model.simulate(x_ok, 0.01, dt, method="semi_implicit"), "dt", "expected", shown)
    raises_naming(lambda: hr.Simulator(model.params, x_ok, dt), "dt", "expected", shown)
    raises_naming(lambda: hr.Simulator(model.params, x_ok, dt, method="rk4"), "dt", "expected", shown)


def test_dt_of_the_wrong_type(model: hr.HarpyModel, x_ok: np.ndarray) -> None:
    raises_naming(lambda: model.simulate(x_ok, 0.01, "1ms"), "dt", "real number", "str")
    raises_naming(lambda: hr.Simulator(model.params, x_ok, None), "dt", "real number", "NoneType")  # type: ignore[arg-type]


@pytest.mark.parametrize(("duration", "shown"), [(-1.0, "-1"), (np.nan, "nan"), (np.inf, "inf")])
def test_bad_duration(model: hr.HarpyModel, x_ok: np.ndarray, duration: float, shown: str) -> None:
    raises_naming(lambda: model.simulate(x_ok, duration, 1e-3), "duration", "expected", shown)


@pytest.mark.parametrize("method", ["euler", "RK4", "", "semi-implicit"])
def test_unknown_method(model: hr.HarpyModel, x_ok: np.ndarray, method: str) -> None:
    raises_naming(
        lambda: model.simulate(x_ok, 0.01, 1e-3, method=method),
        "method",
        "rk4",
        "semi_implicit",
        repr(method).replace("'", '"'),
    )  # type: ignore[arg-type]
    raises_naming(lambda: hr.Simulator(model.params, x_ok, 1e-3, method=method), "method", "rk4", "semi_implicit")  # type: ignore[arg-type]


@pytest.mark.parametrize("every", [0, -1, -(2**40)])
def test_bad_record_every(model: hr.HarpyModel, x_ok: np.ndarray, every: int) -> None:
    raises_naming(lambda: model.simulate(x_ok, 0.01, 1e-3, record_every=every), "record_every", ">= 1", str(every))


@pytest.mark.parametrize("n", [-1, -1000])
def test_negative_step_count(params: hr.Params, x_ok: np.ndarray, n: int) -> None:
    sim = hr.Simulator(params, x_ok, 1e-3)
    raises_naming(lambda: sim.step(n=n), "n", ">= 0", str(n))
    assert sim.t == 0.0


def test_a_run_too_long_to_record_is_refused_not_fatal() -> None:
    # Preallocating 1e15 samples used to abort the interpreter (allocation failure); run it in a
    # child so that a regression fails this test instead of killing the session.
    code = textwrap.dedent(
        """
        import harpy_rs as hr
        m = hr.HarpyModel(); x = hr.standing_state()
        for duration, dt in [(1e6, 1e-9), (1e300, 1e-300)]:
            try:
                m.simulate(x, duration, dt)
            except hr.HarpyError as e:  # too large to record (a MemoryError too), or too many steps
                assert str(e).startswith("duration"), e
                print("refused")
        print(len(m.simulate(x, 1e3, 1e-3, method="semi_implicit", record_every=10**9)))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["refused", "refused", "2"]


# ---- parameters -----------------------------------------------------------------------------


def test_parameter_values_of_the_wrong_kind(params: hr.Params) -> None:
    raises_naming(lambda: params.replace(m_b="heavy"), "m_b", "real number", "str")
    raises_naming(lambda: params.replace(l1=[1.0, 2.0]), "l1", "3", "2")
    raises_naming(lambda: params.replace(i_b=np.eye(2)), "i_b", "3, 3", "2, 2")
    raises_naming(lambda: params.replace(i_b=np.eye(3, dtype=complex)), "i_b", "complex")
    raises_naming(lambda: params.replace(l2=[True, False, True]), "l2", "bool")
    raises_naming(lambda: params.replace(mass=3.0), "parameter name", "m_b", "mass")
    raises_naming(lambda: hr.Params.preset("hapry"), "preset", "harpy", "hapry")  # type: ignore[arg-type]
    raises_naming(lambda: hr.Params.from_dict({}, base="nope"), "preset", "lab", "nope")  # type: ignore[arg-type]


def test_invalid_parameters_name_field_rule_and_value(params: hr.Params) -> None:
    raises_naming(lambda: params.replace(m_h=-0.27), "m_h", "> 0", "-0.27", cls=hr.InvalidParameterError)
    msg = raises_naming(
        lambda: params.replace(i_h=np.diag([1e-4, 2e-4, -3e-4])),
        "i_h",
        "positive definite",
        cls=hr.InvalidParameterError,
    )
    assert "-3e-4" in msg  # the eigenvalues are reported
    raises_naming(lambda: params.replace(mu_s=0.5), "mu_s", "mu_c", "0.5", cls=hr.InvalidParameterError)
    raises_naming(lambda: params.replace(l3=[0.0, np.nan, 0.0]), "l3[1]", "finite", "nan", cls=hr.InvalidParameterError)


def test_model_and_simulator_refuse_foreign_objects(x_ok: np.ndarray) -> None:
    with pytest.raises(TypeError):
        hr.HarpyModel(params={"m_b": 3.0})  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        hr.Simulator("harpy", x_ok, 1e-3)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        hr.HarpyModel(terrain=0.0)  # type: ignore[arg-type]


def test_pushes_terrain_and_pose(model: hr.HarpyModel, x_ok: np.ndarray) -> None:
    raises_naming(lambda: hr.Push([0.0, np.nan, 0.0], t0=0.0, duration=0.1), "force[1]", "finite", "nan")
    raises_naming(lambda: hr.Push([0.0, 1.0, 0.0], t0=0.0, duration=0.0), "duration", "> 0", "0")
    raises_naming(lambda: hr.Push([0.0, 1.0, 0.0], t0=np.inf, duration=0.1), "t0", "finite", "inf")
    raises_naming(lambda: hr.Push([0.0, 1.0, 0.0], point="head", t0=0.0, duration=0.1), "point", "body", "head")
    raises_naming(lambda: hr.Push([0.0, 1.0], t0=0.0, duration=0.1), "force", "(3,)", "(2,)")
    raises_naming(lambda: model.simulate(x_ok, 0.01, 1e-3, pushes=[1.0]), "pushes[0]", "Push", "float")
    raises_naming(lambda: hr.Terrain.flat(np.nan), "terrain.height", "finite", "nan")
    raises_naming(lambda: hr.Terrain.slope(slope_x=np.inf), "terrain.slope_x", "finite", "inf")
    raises_naming(lambda: hr.standing_state(phi_k=np.nan), "phi_k", "finite", "nan")
    raises_naming(lambda: hr.standing_state(clearance=np.inf), "clearance", "finite", "inf")


# ---- a Rust panic does not kill the interpreter ---------------------------------------------


def test_panic_in_process_raises_and_the_interpreter_keeps_working(model: hr.HarpyModel, x_ok: np.ndarray) -> None:
    before = model.accelerations(x_ok)
    for _ in range(2):
        with pytest.raises(BaseException) as e:
            hr._core._panic_for_test(guarded=False)
        assert type(e.value).__name__ == "PanicException"
        assert type(e.value).__module__ == "pyo3_runtime"
        assert not isinstance(e.value, Exception)  # `except Exception` does not swallow it
        assert "deliberate panic" in str(e.value)
    after = model.accelerations(x_ok)
    assert after.tobytes() == before.tobytes()
    assert hr.Simulator(model.params, x_ok, 1e-3).step(n=3).shape == (30,)


def test_panic_in_a_subprocess_is_an_exception_not_an_abort() -> None:
    code = textwrap.dedent(
        """
        import harpy_rs as hr
        try:
            hr._core._panic_for_test(guarded=False)
        except BaseException as e:
            print("caught", type(e).__module__, type(e).__name__)
        m = hr.HarpyModel()
        print("alive", m.accelerations(hr.standing_state()).shape)
        hr._core._panic_for_test(guarded=False)  # uncaught: a traceback and exit status 1, not SIGABRT
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.splitlines() == ["caught pyo3_runtime PanicException", "alive (12,)"]
    assert out.returncode == 1, (out.returncode, out.stderr[-2000:])
    assert "PanicException" in out.stderr and "deliberate panic" in out.stderr


# ---- long calls release the GIL and stop on Ctrl-C ----------------------------------------


def _hover(params: hr.Params) -> tuple[np.ndarray, list[float]]:
    """At rest 2 m up with the thrusters carrying the weight: the CoM stays put, the body
    swings under the thrust; nothing diverges for minutes of simulated time."""
    x = hr.standing_state(params, clearance=2.0)
    w = params.total_mass * params.g / 2
    return x, [0.0, 0.0, w, 0.0, 0.0, w]


def _steps_for(seconds: float, model: hr.HarpyModel) -> float:
    """Simulated duration (a whole number of 1e-4 s steps, the default method) whose run takes
    about `seconds` here. Sizing the work only; nothing is asserted about speed."""
    x, u = _hover(model.params)
    t0 = time.perf_counter()
    model.simulate(x, 1.0, 1e-4, u_thrust=u, record_every=1000)
    per_sim_second = max(time.perf_counter() - t0, 1e-4)
    return round(seconds / per_sim_second / 1e-4) * 1e-4


def _ticks_during(call: Callable[[], Any]) -> tuple[int, Any]:
    """Runs `call` on this thread while a second Python thread counts; returns how many
    counts the second thread made strictly during the call."""
    ticks: list[float] = []
    started = threading.Event()
    stop = threading.Event()

    def count() -> None:
        started.set()
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.0005)

    th = threading.Thread(target=count)
    th.start()
    started.wait()
    time.sleep(0.01)
    t0 = time.perf_counter()
    result = call()
    t1 = time.perf_counter()
    stop.set()
    th.join()
    return sum(t0 < t < t1 for t in ticks), result


def test_simulate_releases_the_gil(model: hr.HarpyModel) -> None:
    x, u = _hover(model.params)
    duration = _steps_for(0.6, model)
    n, traj = _ticks_during(lambda: model.simulate(x, duration, 1e-4, u_thrust=u, record_every=10_000))
    assert traj.status == "ok"
    # Holding the GIL, the call would leave the counting thread no chance (≈ 0 counts).
    assert n >= 20, n


def test_simulator_step_releases_the_gil(model: hr.HarpyModel) -> None:
    x, u = _hover(model.params)
    steps = int(_steps_for(0.6, model) / 1e-4)
    sim = hr.Simulator(model.params, x, 1e-4, method="rk4")
    n, out = _ticks_during(lambda: sim.step(u_thrust=u, n=steps))
    assert np.isfinite(out).all() and sim.status == "ok"
    assert n >= 20, n


@pytest.mark.parametrize("name", sorted(set(STATE_TAKERS) - SINGLE_ONLY))
def test_long_stacks_release_the_gil(model: hr.HarpyModel, name: str) -> None:
    x = hr.standing_state(model.params, clearance=-0.003)  # feet in contact: the ground model runs
    call = STATE_TAKERS[name]
    probe = np.tile(x, (20_000, 1))
    t0 = time.perf_counter()
    call(model, probe)
    n_states = int(20_000 * 0.4 / max(time.perf_counter() - t0, 1e-4))  # about 0.4 s of work
    xs = np.tile(x, (max(n_states, 20_000), 1))
    n, _ = _ticks_during(lambda: call(model, xs))
    assert n >= 10, n


CTRL_C_CHILD = """
import sys, time
import harpy_rs as hr
p = hr.Params.default()
x = hr.standing_state(p, clearance=2.0)
w = p.total_mass * p.g / 2
u = [0.0, 0.0, w, 0.0, 0.0, w]
m = hr.HarpyModel(p)
sim = hr.Simulator(p, x, 1e-4, method="rk4")
print("ready", flush=True)
t0 = time.perf_counter()
try:
    if sys.argv[1] == "simulate":
        m.simulate(x, 1e5, 1e-4, u_thrust=u, record_every=10**6)  # hours of work
    else:
        sim.step(u_thrust=u, n=10**9)
except KeyboardInterrupt:
    print(f"interrupted {time.perf_counter() - t0:.3f}", flush=True)
    raise
print("finished", flush=True)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("entry", ["simulate", "step"])
def test_ctrl_c_stops_a_long_call(entry: str) -> None:
    out, err, _, returncode = interrupt_child(CTRL_C_CHILD, entry, after=0.5)  # well inside the long call
    lines = out.split()
    assert "finished" not in lines
    assert lines[0] == "interrupted", (out, err[-2000:])
    assert float(lines[1]) >= 0.3  # the signal arrived while the call was running
    assert "KeyboardInterrupt" in err
    assert returncode == -signal.SIGINT  # CPython re-raises SIGINT on an uncaught KeyboardInterrupt
