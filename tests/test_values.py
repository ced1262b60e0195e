"""The value types cross process boundaries: every one pickles and compares equal after a round
trip (arrays bit for bit, NaN equal to NaN), so that a process pool or a Dask cluster can map
`simulate_walk` over terrains, pushes and configurations and hand the results back."""

from __future__ import annotations

import concurrent.futures as cf
import copy
import pickle
from typing import Any

import numpy as np
import pytest

import harpy_rs as hr

P = hr.Params.default()


def values() -> dict[str, Any]:
    return {
        "Params": P.replace(m_b=3.1),
        "ControllerConfig": hr.ControllerConfig(speed=0.25, first_swing=1),
        "Terrain.flat": hr.Terrain.flat(0.05),
        "Terrain.slope": hr.Terrain.slope(0.1, -0.05, 0.02),
        "Push at the body": hr.Push([10.0, 0.0, 0.0], t0=1.0, duration=0.1),
        "Push at a point": hr.Push([0.0, -5.0, 1.0], [0.0, 0.1, 0.05], t0=0.5, duration=0.2),
        "VLIP": hr.VLIP(4.9, 9.0),
        "CaptureRegion": hr.capture_region(2, 0.5, 6.9, 0.35, 0.3),
        "WalkResult": hr.simulate_walk(duration=1.0, pushes=[hr.Push([5.0, 0, 0], t0=0.5, duration=0.1)]),
    }


@pytest.mark.parametrize("name", sorted(values()))
@pytest.mark.parametrize("protocol", [0, pickle.HIGHEST_PROTOCOL])
def test_every_value_type_pickles_and_is_equal_after_the_round_trip(name: str, protocol: int) -> None:
    value = values()[name]
    back = pickle.loads(pickle.dumps(value, protocol=protocol))
    assert type(back) is type(value)
    assert back == value
    assert copy.deepcopy(value) == value
    assert repr(back) == repr(value)


def test_equality_tells_values_apart() -> None:
    assert hr.Terrain.slope(0.1, 0.0) != hr.Terrain.slope(0.1, 1e-12)
    assert hr.Terrain.flat(0.05) != hr.Terrain.flat(0.0)
    assert hr.Push([1.0, 0, 0], t0=0, duration=1) != hr.Push([1.0, 0, 0], [0, 0, 0.1], t0=0, duration=1)
    assert hr.Push([1.0, 0, 0], t0=0, duration=1) != hr.Push([1.0, 0, 0], t0=0, duration=1.5)
    a = hr.simulate_walk(duration=0.5)
    assert a == hr.simulate_walk(duration=0.5)  # deterministic: the same record
    assert a != hr.simulate_walk(duration=0.5, speed=0.25)
    assert a != hr.simulate_walk(duration=0.5, record_every=2)
    assert (a == "a walk") is False


def test_a_result_with_nan_is_equal_to_its_copy() -> None:
    r = hr.simulate_walk(duration=0.5)  # too short to converge: NaN in its summary
    assert np.isnan(r.summary_data["stride_change_last"])
    assert pickle.loads(pickle.dumps(r)) == r


def _walk_on(terrain: hr.Terrain, push: hr.Push) -> hr.WalkResult:
    return hr.simulate_walk(duration=2.0, terrain=terrain, pushes=[push])


def test_a_process_pool_maps_walks_over_terrains_and_pushes_bit_for_bit() -> None:
    terrains = [hr.Terrain.flat(0.0), hr.Terrain.slope(0.02, 0.0)]
    pushes = [hr.Push([8.0, 0.0, 0.0], t0=1.0, duration=0.1), hr.Push([0.0, 6.0, 0.0], t0=1.2, duration=0.1)]
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        remote = list(pool.map(_walk_on, terrains, pushes))
    local = [_walk_on(t, p) for t, p in zip(terrains, pushes)]
    assert remote == local
    assert all(r.status == "ok" for r in local)


def test_a_dask_cluster_maps_simulate_walk_over_terrain_and_push_arguments() -> None:
    distributed = pytest.importorskip("distributed")
    terrain = hr.Terrain.slope(0.02, 0.0)
    push = hr.Push([8.0, 0.0, 0.0], t0=1.0, duration=0.1)
    with (
        distributed.LocalCluster(
            n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        # the keyword arguments go to every call, pickled to the worker processes
        futures = client.map(hr.simulate_walk, [1.5, 2.0], terrain=terrain, pushes=[push], pure=False)
        remote = client.gather(futures)
    local = [hr.simulate_walk(d, terrain=terrain, pushes=[push]) for d in (1.5, 2.0)]
    assert remote == local
    assert [r.settings["pushes"] for r in remote] == [[push_dict(push)]] * 2


def push_dict(p: hr.Push) -> dict[str, Any]:
    return {"force": p.force.tolist(), "point": p.point.tolist(), "t0": p.t0, "duration": p.duration}


# ---- data out: Arrow, Parquet, pandas ----------------------------------------------------------


def _column_values(table: Any, name: str, shape: tuple[int, ...]) -> np.ndarray:
    column = table.column(name).combine_chunks()
    for _ in shape:
        column = column.flatten()
    return np.asarray(column.to_numpy(zero_copy_only=False)).reshape((table.num_rows, *shape))


def test_to_arrow_has_every_channel_bit_for_bit_with_its_unit_and_the_runs_metadata() -> None:
    import json

    r = hr.simulate_walk(duration=1.0, record_every=3)
    table = r.to_arrow()
    assert table.num_rows == len(r.t)
    assert table.column_names == list(r.channel_names)
    for f in hr._schema.CHANNEL_FIELDS:
        ours = np.asarray(getattr(r, f.name))
        theirs = _column_values(table, f.name, f.shape)
        assert theirs.dtype == ours.dtype and theirs.tobytes() == ours.tobytes(), f.name
        meta = table.schema.field(f.name).metadata
        assert meta[b"unit"].decode() == f.unit and meta[b"doc"].decode() == f.doc
    meta = json.loads(table.schema.metadata[b"harpy_rs"])
    assert meta["config"] == r.config and meta["status"] == "ok" and meta["version"] == hr.__version__
    empty = hr.simulate_walk(duration=0.0).to_arrow()
    assert empty.num_rows == 0 and empty.schema.equals(table.schema)  # the same columns and types


def test_to_parquet_reads_back_as_the_same_table(tmp_path: Any) -> None:
    import pyarrow.parquet as pq

    r = hr.simulate_walk(duration=0.5)
    r.to_parquet(tmp_path / "sub" / "walk.parquet")
    back = pq.read_table(tmp_path / "sub" / "walk.parquet")
    assert back.equals(r.to_arrow()) and back.schema.metadata == r.to_arrow().schema.metadata
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["walk.parquet"]


def test_to_pandas_gives_the_channels_and_the_metadata(tmp_path: Any) -> None:
    pd = pytest.importorskip("pandas")
    r = hr.simulate_walk(duration=0.5)
    frame = r.to_pandas()
    assert isinstance(frame, pd.DataFrame) and list(frame.columns) == list(r.channel_names)
    assert np.array_equal(frame["t"].to_numpy(), r.t)
    assert np.array_equal(np.stack(frame["x"].to_numpy()), r.x)
    assert frame.attrs["harpy_rs"]["params"] == r.params
    path = tmp_path / "s.parquet"
    res = hr.sweep({"speed": [0.2, 0.3]}, path=path, duration=0.2)
    sweep_frame = res.to_pandas()
    assert list(sweep_frame["speed"]) == [0.2, 0.3] and sweep_frame.attrs["harpy_rs"] == res.metadata


def test_without_pandas_the_conversions_name_the_extra(monkeypatch: pytest.MonkeyPatch, tmp_path: Any) -> None:
    import sys

    r = hr.simulate_walk(duration=0.1)
    res = hr.sweep({"speed": [0.2]}, path=tmp_path / "s.parquet", duration=0.1)
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` now raises ImportError
    for call, name in [(r.to_pandas, "WalkResult.to_pandas"), (res.to_pandas, "SweepResult.to_pandas")]:
        with pytest.raises(ImportError) as info:
            call()
        assert name in str(info.value) and 'pip install "harpy-rs[pandas]"' in str(info.value)


def test_one_version_everywhere() -> None:
    # Cargo.toml is the source; the package, the citation and the wheel's metadata read it.
    import importlib.metadata
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    cargo = re.search(r'^version = "([^"]+)"', (root / "Cargo.toml").read_text(), re.MULTILINE)
    citation = re.search(r"^version: (\S+)", (root / "CITATION.cff").read_text(), re.MULTILINE)
    assert cargo and citation
    assert hr.__version__ == cargo.group(1) == citation.group(1)
    assert importlib.metadata.version("harpy-rs") == hr.__version__
    assert 'version = "' not in (root / "pyproject.toml").read_text().split("[project]")[1].split("[")[0]


def test_extension_uses_the_stable_abi() -> None:
    # One wheel per platform for every CPython >= 3.10 (pyo3's abi3-py310, Cargo.toml): the
    # extension is tagged for the stable ABI, not for this interpreter's own.
    import sys

    import harpy_rs._core as core

    if sys.platform == "win32":
        assert core.__file__.endswith(".pyd")
    else:
        assert core.__file__.endswith(".abi3.so"), core.__file__
