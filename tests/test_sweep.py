"""Sweeps (issue 5, item 4): the same file from the local batch, a process pool and a 2-worker
Dask cluster; resuming after Ctrl-C or a killed process without redoing or losing runs; a changed
grid refused or restarted; rows sorted by run id; the file complete or absent."""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import harpy_rs as hr

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

sweep_mod = sys.modules["harpy_rs.sweep"]  # `hr.sweep` is the function

DURATION = 2.0
CHUNK = 4


def make_grid() -> dict[str, Any]:
    # 24 runs of 2 s; without thrust the push topples Harpy, so statuses are mixed.
    return {
        "thrust_fraction": [0.0, 0.3],
        "mu_s": [0.75, 0.9],
        "pushes": {"none": [], "fwd30": [hr.Push([30.0, 0.0, 0.0], t0=1.0, duration=0.1)]},
        "seed": range(3),
    }


N_RUNS = 24


def run_sweep(path: Path, executor: cf.Executor | None = None, **kw: Any) -> hr.SweepResult:
    kw.setdefault("chunk_size", CHUNK)
    return hr.sweep(make_grid(), executor, path=path, duration=DURATION, seed=7, progress=False, **kw)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The sweep on the local batch in one uninterrupted call (default chunk size)."""
    path = tmp_path_factory.mktemp("ref") / "ref.parquet"
    res = hr.sweep(make_grid(), path=path, duration=DURATION, seed=7, progress=False)
    assert res.executed == N_RUNS and res.reused == 0
    return path


class CountingBatch:
    """Stands in for simulate_batch in the sweep module: counts the runs really simulated, and
    can interrupt (KeyboardInterrupt, as Ctrl-C) at the start of its `fail_on`-th call."""

    def __init__(self, fail_on: int | None = None) -> None:
        self.calls = 0
        self.runs = 0
        self.fail_on = fail_on
        self.real = hr.simulate_batch

    def __call__(self, runs: list[dict[str, Any]], **kw: Any) -> list[hr.WalkResult]:
        self.calls += 1
        if self.calls == self.fail_on:
            raise KeyboardInterrupt
        self.runs += len(runs)
        return self.real(runs, **kw)


def table(path: Path) -> Any:
    return pq.read_table(path)


def meta(path: Path) -> dict[str, Any]:
    return json.loads(pq.read_schema(path).metadata[b"harpy_rs.sweep"])


def parts_dir(path: Path) -> Path:
    return path.with_name(path.name + ".parts")


def assert_same_file(a: Path, b: Path) -> None:
    ta, tb = table(a), table(b)
    assert ta.schema.equals(tb.schema, check_metadata=True)
    assert ta.equals(tb, check_metadata=True)
    assert meta(a) == meta(b)
    assert a.read_bytes() == b.read_bytes()  # no wall-clock field anywhere


# ---- the file ----------------------------------------------------------------------------------


def test_file_has_one_sorted_row_a_run_with_parameters_seed_metrics_and_metadata(reference: Path) -> None:
    t = table(reference)
    assert t.num_rows == N_RUNS
    assert t.column("run_id").to_pylist() == list(range(N_RUNS))
    expanded = sweep_mod.expand_grid(make_grid())
    assert len(expanded) == N_RUNS
    rows = t.to_pylist()
    for row, desc in zip(rows, expanded):  # the run's values, itertools.product order
        assert row["thrust_fraction"] == desc["thrust_fraction"] and row["mu_s"] == desc["mu_s"]
        assert row["seed"] == desc["seed"] and row["pushes_label"] == desc["pushes_label"]
        assert row["pushes"] == desc["pushes"]
    assert [r["seed"] for r in rows[:6]] == [0, 1, 2, 0, 1, 2]  # last axis fastest
    assert rows[3]["pushes"] == [{"force": [30.0, 0.0, 0.0], "point": [0.0, 0.0, 0.0], "t0": 1.0, "duration": 0.1}]
    statuses = set(t.column("status").to_pylist())
    assert "ok" in statuses and statuses & {"fallen", "diverged"}, statuses  # the push topples it without thrust
    for name in (
        "mean_speed",
        "step_time_mean",
        "step_length_mean",
        "cost_of_transport",
        "converged_at",
        "foot_slip_max",
        "peak_hip_torque",
        "peak_thrust",
        "message",
        "t_end",
        "steps",
    ):
        assert name in t.column_names
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["t_end"] == DURATION for r in ok) and all(r["t_end"] < DURATION for r in rows if r["status"] != "ok")
    m = meta(reference)
    assert m["version"] == hr.__version__ and m["n_runs"] == N_RUNS and m["seed"] == 7
    assert m["resolved_base"]["params"] == hr.Params.default().to_dict()
    assert m["resolved_base"]["config"] == hr.ControllerConfig().to_dict()
    assert m["resolved_base"]["settings"]["duration"] == DURATION
    assert set(m["units"]) == set(t.column_names)
    assert m["units"]["mu_s"] == "1" and m["units"]["mean_speed"] == "m/s" and m["units"]["peak_hip_torque"] == "N*m"
    assert [a["key"] for a in m["grid"]["axes"]] == ["thrust_fraction", "mu_s", "pushes", "seed"]


def test_every_column_has_the_unit_its_table_declares(reference: Path) -> None:
    # Units come from the core's tables (parameters, controller, run settings, summary); a
    # column without one makes writing the file fail, so a new field cannot go without.
    res = hr.read_sweep(reference)
    units = res.units
    assert set(res.table.column_names) <= set(units)
    for f in hr._schema.SUMMARY_FIELDS:
        if f.name != "settle":
            assert units[f.name] == f.unit, f.name
    for f in hr._schema.PARAM_FIELDS:
        if f.name in units:
            assert units[f.name] == f.unit, f.name
    assert [sweep_mod._unit(k) for k in ("converged_strides", "method", "dt")] == ["count", "name", "s"]
    with pytest.raises(KeyError, match="no_such_column"):
        sweep_mod._unit("no_such_column")


def test_a_row_is_the_run_done_alone(reference: Path) -> None:
    res = hr.read_sweep(reference)
    rows = res.table.to_pylist()
    for k in (0, 10):  # a plain walk, and one whose push (no thrust) topples it
        kw = res.walk_kwargs(k)
        w = hr.simulate_walk(**kw)
        s = w.summary()
        assert w.status == rows[k]["status"]
        for name in ("mean_speed", "cost_of_transport", "peak_hip_torque", "t_end"):
            got = s["duration"] if name == "t_end" else s[name]
            assert got == rows[k][name], name  # bit for bit


def test_seed_k_is_child_k_of_the_root_seedsequence_and_shared_across_parameters(reference: Path) -> None:
    res = hr.read_sweep(reference)
    sd = sweep_mod.DEFAULT_PERTURBATION
    standing = hr.standing_state(hr.Params.default().replace(mu_s=0.75), clearance=0.02)
    for k in range(3):
        x0 = res.walk_kwargs(k)["x0"]  # thrust 0, mu_s 0.75, no push, seed k
        z = np.random.default_rng(np.random.SeedSequence(7).spawn(3)[k]).standard_normal(21)
        np.testing.assert_allclose(x0[12:18] - standing[12:18], sd["joint_angle"] * z[3:9], rtol=0, atol=1e-15)
        np.testing.assert_allclose(x0[21:24] - standing[21:24], sd["velocity"] * z[9:12], rtol=0, atol=1e-15)
        np.testing.assert_allclose(x0[18:21], sd["angular_velocity"] * z[12:15], rtol=0, atol=1e-15)
        r = x0[:9].reshape(3, 3)
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-14)
        delta = sd["body_angle"] * z[0:3]  # R = exp([δ]x): vee((R - Rᵀ)/2) = sin|δ|/|δ| δ
        th = np.linalg.norm(delta)
        skew = (r - r.T) / 2
        np.testing.assert_allclose([skew[2, 1], skew[0, 2], skew[1, 0]], np.sin(th) / th * delta, rtol=1e-12)
        # Common random numbers: the same perturbation for every value of the other axes.
        np.testing.assert_array_equal(x0, res.walk_kwargs(k + 9)["x0"])  # mu_s 0.9, with the push
    assert not np.array_equal(res.walk_kwargs(0)["x0"], res.walk_kwargs(1)["x0"])


def test_unseeded_runs_are_not_perturbed(tmp_path: Path) -> None:
    res = hr.sweep({"speed": [0.2, 0.3]}, path=tmp_path / "s.parquet", duration=1.0, progress=False)
    assert res.column("seed") == [None, None]
    np.testing.assert_array_equal(res.walk_kwargs(1)["x0"], hr.standing_state(hr.Params.default(), clearance=0.02))
    assert res.column("status") == ["ok", "ok"]
    assert hr.simulate_walk(duration=1.0, speed=0.3).summary()["mean_speed"] == res.column("mean_speed")[1]


# ---- same file whatever runs it ------------------------------------------------------------------


def test_process_pool_writes_the_same_file(reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    counter = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", counter)  # only this (the driver) process
    with cf.ProcessPoolExecutor(2) as ex:
        res = run_sweep(tmp_path / "pool.parquet", ex, chunk_size=3)  # another chunking, too
    assert counter.runs == 0  # every run went to the pool
    assert res.executed == N_RUNS
    assert_same_file(reference, tmp_path / "pool.parquet")


def test_dask_localcluster_writes_the_same_file(
    reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    distributed = pytest.importorskip("distributed")
    counter = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", counter)
    with (
        distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        res = run_sweep(tmp_path / "dask.parquet", client.get_executor())
        workers = {w["id"] for w in client.scheduler_info()["workers"].values()}
        chunks = client.run(lambda dask_worker: sum("_run_chunk" in str(e[0]) for e in dask_worker.state.log))
    assert counter.runs == 0 and res.executed == N_RUNS  # no run in this process
    assert len(workers) == 2 and len(chunks) == 2 and all(c > 0 for c in chunks.values()), (
        chunks
    )  # both workers ran chunks
    assert_same_file(reference, tmp_path / "dask.parquet")


def test_threads_and_chunk_size_do_not_change_the_file(reference: Path, tmp_path: Path) -> None:
    run_sweep(tmp_path / "t1.parquet", threads=1, chunk_size=5)
    assert_same_file(reference, tmp_path / "t1.parquet")


# ---- interruption and resuming -------------------------------------------------------------------


def test_ctrl_c_then_rerun_redoes_no_finished_chunk_and_loses_no_run(
    reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "s.parquet"
    first = CountingBatch(fail_on=3)
    monkeypatch.setattr(sweep_mod, "simulate_batch", first)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path)
    assert first.runs == 2 * CHUNK
    assert not path.exists()  # no half file
    parts = sorted(p.name for p in parts_dir(path).glob("part-*.parquet"))
    assert parts == ["part-00000000-00000003.parquet", "part-00000004-00000007.parquet"]
    second = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", second)
    res = run_sweep(path)
    assert second.runs == N_RUNS - 2 * CHUNK  # nothing finished was redone
    assert res.executed == N_RUNS - 2 * CHUNK and res.reused == 2 * CHUNK
    assert not parts_dir(path).exists()
    assert_same_file(reference, path)  # and nothing was lost
    third = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", third)
    again = run_sweep(path)  # a finished sweep is not run again
    assert third.calls == 0 and again.executed == 0 and again.table.equals(res.table)


def test_killed_process_then_rerun_with_another_chunk_size_and_executor(
    reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "s.parquet"
    # The child kills itself (SIGKILL: no cleanup at all) in the middle of its third chunk.
    script = textwrap.dedent(f"""
        import os, signal, sys
        import harpy_rs as hr
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_sweep import run_sweep
        mod = sys.modules["harpy_rs.sweep"]
        real, calls = mod.simulate_batch, [0]
        def batch(runs, **kw):
            calls[0] += 1
            if calls[0] == 3:
                os.kill(os.getpid(), signal.SIGKILL)
            return real(runs, **kw)
        mod.simulate_batch = batch
        run_sweep({str(path)!r})
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not path.exists()
    done = [i for f in parts_dir(path).glob("part-*.parquet") for i in pq.read_table(f).column("run_id").to_pylist()]
    assert sorted(done) == list(range(2 * CHUNK))
    counter = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", counter)
    with cf.ProcessPoolExecutor(2) as ex:  # resume elsewhere, chunked differently: same runs
        res = run_sweep(path, ex, chunk_size=5)
    assert res.executed == N_RUNS - 2 * CHUNK and res.reused == 2 * CHUNK
    assert counter.runs == 0
    assert_same_file(reference, path)


def test_changed_grid_is_refused_and_restart_starts_over(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "s.parquet"
    monkeypatch.setattr(sweep_mod, "simulate_batch", CountingBatch(fail_on=2))
    with pytest.raises(KeyboardInterrupt):
        run_sweep(path)
    before = {p.name: p.read_bytes() for p in parts_dir(path).iterdir()}
    assert len(before) == 2  # the manifest and one part
    monkeypatch.setattr(sweep_mod, "simulate_batch", CountingBatch())
    changed = make_grid() | {"mu_s": [0.75, 1.0]}
    for call in (
        lambda: hr.sweep(changed, path=path, duration=DURATION, seed=7, chunk_size=CHUNK, progress=False),
        lambda: run_sweep(path, step_time=0.4),  # a changed default
        lambda: hr.sweep(make_grid(), path=path, duration=DURATION, seed=8, chunk_size=CHUNK, progress=False),
    ):
        with pytest.raises(hr.SweepChangedError, match="restart=True"):
            call()
        assert {p.name: p.read_bytes() for p in parts_dir(path).iterdir()} == before  # untouched
    counter = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", counter)
    res = hr.sweep(changed, path=path, duration=DURATION, seed=7, chunk_size=CHUNK, progress=False, restart=True)
    assert counter.runs == N_RUNS and res.executed == N_RUNS  # started over
    assert sorted(set(res.column("mu_s"))) == [0.75, 1.0]
    # A finished file of another sweep is refused too, and left as it was.
    data = path.read_bytes()
    with pytest.raises(hr.SweepChangedError):
        run_sweep(path)
    assert path.read_bytes() == data and not parts_dir(path).exists()


def test_file_is_complete_or_absent(reference: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "s.parquet"
    real_write = pq.write_table
    n_parts = -(-N_RUNS // CHUNK)
    calls = [0]

    def failing_write(table: Any, where: Any, **kw: Any) -> None:
        calls[0] += 1
        if calls[0] == n_parts + 1:  # the merged file: write part of it, then fail
            where.write(b"PAR1 half a file")
            raise OSError("disk full")
        real_write(table, where, **kw)

    monkeypatch.setattr(pq, "write_table", failing_write)
    with pytest.raises(OSError, match="disk full"):
        run_sweep(path)
    assert sorted(os.listdir(tmp_path)) == ["s.parquet.parts"]  # no file, no temporary left
    monkeypatch.setattr(pq, "write_table", real_write)
    counter = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", counter)
    res = run_sweep(path)  # every chunk was checkpointed: only the merge is redone
    assert counter.runs == 0 and res.executed == 0 and res.reused == N_RUNS
    assert_same_file(reference, path)
    assert sorted(os.listdir(tmp_path)) == ["s.parquet"]
    # Replacing an existing file: the old one stays whole until the new one is complete.
    old = path.read_bytes()
    calls[0] = 0
    monkeypatch.setattr(pq, "write_table", failing_write)
    with pytest.raises(OSError):
        hr.sweep(make_grid(), path=path, duration=DURATION, seed=8, chunk_size=CHUNK, progress=False, restart=True)
    assert path.read_bytes() == old


# ---- input -----------------------------------------------------------------------------------------


def test_bad_input_is_refused_before_anything_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    counter = CountingBatch()
    monkeypatch.setattr(sweep_mod, "simulate_batch", counter)
    path = tmp_path / "s.parquet"
    with pytest.raises(hr.InvalidInputError, match="m_bb"):
        hr.sweep({"m_bb": [1.0]}, path=path)
    with pytest.raises(hr.InvalidInputError, match="list of values"):
        hr.sweep({"m_b": 3.0}, path=path)
    with pytest.raises(hr.HarpyError, match=r"run 1 .*step_time"):
        hr.sweep({"step_time": [0.3, -0.1]}, path=path, progress=False)
    with pytest.raises(hr.InvalidParameterError, match=r"run 2 .*mu_s"):
        hr.sweep({"mu_s": [0.8, 0.9, 0.5]}, path=path, progress=False)
    with pytest.raises(hr.InvalidInputError, match=r"run 1 .*dt"):
        hr.sweep({"dt": [1e-3, 3e-4]}, path=path, progress=False)
    with pytest.raises(hr.InvalidInputError, match="seed"):
        hr.sweep({"seed": [-1]}, path=path, progress=False)
    with pytest.raises(TypeError, match="Executor"):
        hr.sweep({"speed": [0.3]}, object(), path=path)  # type: ignore[arg-type]
    assert counter.calls == 0 and os.listdir(tmp_path) == []


def test_explicit_runs_keyword_defaults_and_labels(tmp_path: Path) -> None:
    base = hr.Params.default().replace(m_b=3.1)
    runs = [
        {"speed": 0.2, "label": "slow"},
        {"speed": 0.35, "step_time": 0.3, "pushes": [{"force": [0, 20, 0], "t0": 0.6, "duration": 0.05}]},
    ]
    res = hr.sweep(runs, path=tmp_path / "s.parquet", duration=1.0, params=base, thrust_fraction=0.2, progress=False)
    rows = res.table.to_pylist()
    assert [r["speed"] for r in rows] == [0.2, 0.35]
    assert [r["step_time"] for r in rows] == [hr.ControllerConfig().step_time, 0.3]  # default filled in
    assert [r["label"] for r in rows] == ["slow", None] and rows[0]["pushes"] == []
    m = res.metadata
    assert m["resolved_base"]["params"]["m_b"] == 3.1 and m["resolved_base"]["config"]["thrust_fraction"] == 0.2
    kw = res.walk_kwargs(1)
    assert kw["params"] == base and kw["config"]["thrust_fraction"] == 0.2 and kw["config"]["step_time"] == 0.3
    assert hr.simulate_walk(**kw).summary()["cost_of_transport"] == rows[1]["cost_of_transport"]


def test_progress_bar_only_when_asked_or_on_a_terminal(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    hr.sweep(
        {"speed": [0.2, 0.3]}, path=tmp_path / "a.parquet", duration=0.5, chunk_size=1
    )  # progress=None, stderr not a TTY
    assert capfd.readouterr().err == ""
    hr.sweep({"speed": [0.2, 0.3]}, path=tmp_path / "b.parquet", duration=0.5, chunk_size=1, progress=True)
    err = capfd.readouterr().err
    assert "sweep" in err and "2/2" in err
