"""Limit-cycle certificate (issue: analysis at scale, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

import harpy_rs as hr
from harpy_rs import analysis


@pytest.fixture(scope="module")
def default_cycle() -> analysis.LimitCycle:
    return analysis.limit_cycle()


def test_default_gait_is_a_stable_limit_cycle(default_cycle: analysis.LimitCycle) -> None:
    lc = default_cycle
    assert lc.residual < 1e-9, lc.residuals
    assert lc.stable and lc.spectral_radius < 1.0
    assert len(lc.names) == lc.fixed_point.shape[0] == lc.jacobian.shape[0] == 28
    # Two directions (the sticking stance foot's tangential velocity) are slaved by friction.
    assert lc.rank == 26
    assert np.sum(np.abs(lc.multipliers) < 1e-6) >= 2
    # The stride time is a whole number of controller ticks: the loop is sampled.
    assert lc.period == pytest.approx(round(lc.period / 1e-3) * 1e-3, abs=1e-12)


def test_multipliers_do_not_depend_on_the_difference_step(default_cycle: analysis.LimitCycle) -> None:
    big = np.abs(default_cycle.multipliers) > 1e-3
    assert np.allclose(np.abs(default_cycle.multipliers[big]), np.abs(default_cycle.multipliers_check[big]), rtol=1e-3)
    other = analysis.limit_cycle(eps=1e-5)
    assert other.spectral_radius == pytest.approx(default_cycle.spectral_radius, rel=1e-3)


def test_forward_convergence_rate_is_the_spectral_radius(default_cycle: analysis.LimitCycle) -> None:
    # Away from the start, a stable map contracts stride changes by ρ per stride on average.
    t, d = default_cycle.stride_changes()
    tail = d[10:]
    rate = (tail[-1] / tail[0]) ** (1.0 / (len(tail) - 1))
    assert rate == pytest.approx(default_cycle.spectral_radius, rel=0.15)


def test_fixed_point_matches_the_walk(default_cycle: analysis.LimitCycle) -> None:
    # The section point's robot part is the reduced state the walk records at left touchdown.
    walk = hr.simulate_walk(duration=30.0)
    names = default_cycle.names
    z_walk = walk.poincare_state[-1]
    for i, name in enumerate(hr.walk.REDUCED_STATE_NAMES[1:]):
        assert names[i] == name
        assert z_walk[1 + i] == pytest.approx(default_cycle.fixed_point[i], abs=1e-6)


def test_under_stepping_destabilises_the_gait() -> None:
    # Placing the foot short of the capture point: the orbit persists but turns unstable,
    # found by continuation (a forward simulation cannot settle on it).
    gains = [0.96, 0.92, 0.88, 0.86, 0.84, 0.82, 0.81, 0.80, 0.79]
    lc = analysis.limit_cycle(continuation=[hr.ControllerConfig(placement_gain=g) for g in gains])
    radii = [b["spectral_radius"] for b in lc.branch]
    assert radii[0] < 1.0 and not lc.stable and lc.spectral_radius > 1.0
    assert all(b < a + 0.05 for a, b in zip(radii[1:], radii[:-1]))  # grows as the gain drops
    assert lc.residual < 1e-5
    # And indeed the robot does not keep walking at that gain.
    assert hr.simulate_walk(duration=15.0, config=hr.ControllerConfig(placement_gain=0.79)).status != "ok"


def test_floquet_figure_is_written(tmp_path, default_cycle: analysis.LimitCycle) -> None:
    from harpy_rs import plots

    path = tmp_path / "floquet.png"
    plots.floquet_figure(default_cycle, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
