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
