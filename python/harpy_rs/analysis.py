"""Analyses of the walk: the limit-cycle certificate (Poincaré return map, its fixed point and
Floquet multipliers) and the push-recovery study with thrust.

The return map is taken at the left foot's touchdown, located between integrator steps; the
section's coordinates, the perturbation chart and the finite differences are documented in
``rust/src/poincare.rs`` and ``docs/analysis.md``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .walk import ControllerConfig, _config_dict

__all__ = ["LimitCycle", "limit_cycle"]


@dataclass
class LimitCycle:
    """The walk's limit cycle on the Poincaré section at left touchdown.

    fixed_point (28,): section coordinates (``names``); multipliers (28,) complex: eigenvalues
    of the return map's Jacobian ``jacobian`` (28, 28) at the fixed point; ``residuals``: Newton's
    |P(z) − z|∞ per iteration; ``rank``: dimension the perturbations reach (two directions —
    the sticking stance foot's tangential velocity — are slaved by friction within one step and
    carry multiplier 0); ``multipliers_check``: the same with a 4× larger difference step (their
    agreement is the step-size check); ``history_t``/``history_z``: the section crossings while
    settling (the stride-to-stride convergence); ``period``: stride time, s.
    """

    names: list[str]
    fixed_point: NDArray[np.float64]
    multipliers: NDArray[np.complex128]
    multipliers_check: NDArray[np.complex128]
    jacobian: NDArray[np.float64]
    residuals: list[float]
    rank: int
    tick_crossings: int
    period: float
    eps: float
    history_t: NDArray[np.float64]
    history_z: NDArray[np.float64]
    config: dict[str, float]
    params: dict[str, Any]
    branch: list[dict[str, Any]] = field(default_factory=list)

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers).max())

    @property
    def stable(self) -> bool:
        """All multipliers strictly inside the unit circle."""
        return self.spectral_radius < 1.0

    @property
    def residual(self) -> float:
        return float(self.residuals[-1])

    def stride_changes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(times, max-norm change of the section point) while settling."""
        if len(self.history_t) < 2:
            return np.zeros(0), np.zeros(0)
        return self.history_t[1:], np.abs(np.diff(self.history_z, axis=0)).max(axis=1)

    def __repr__(self) -> str:
        return f"LimitCycle(stable={self.stable}, spectral_radius={self.spectral_radius:.4f}, residual={self.residual:.1e}, period={self.period:.4f} s)"


def _as_cfg(c: ControllerConfig | Mapping[str, Any] | None) -> dict[str, float]:
    return _config_dict(c)


def limit_cycle(
    params: _core.Params | None = None,
    config: ControllerConfig | Mapping[str, Any] | None = None,
    *,
    speed: float | None = None,
    thrust_fraction: float | None = None,
    settle_strides: int = 30,
    eps: float = 1e-6,
    newton_steps: int = 6,
    tol: float = 1e-10,
    continuation: Sequence[ControllerConfig | Mapping[str, Any]] = (),
    x0: ArrayLike | None = None,
    dt: float = 1e-3,
    method: str = "semi_implicit",
) -> LimitCycle:
    """Certifies the walk's limit cycle: fixed point of the return map and Floquet multipliers.

    The walk (default scenario, or `config` with `speed`/`thrust_fraction` overrides) runs
    `settle_strides` strides from the drop; from a snapshot taken just before the next left
    touchdown, Newton's method finds the fixed point and central differences with step `eps`
    (SI units of the section coordinates) the Jacobian. ``eps = 1e-6`` sits between the
    truncation error (∝ eps², from the map's curvature) and the noise of a map whose steps are
    solved to round-off (∝ 1e-16/eps); ``multipliers_check`` repeats the differences at 4·eps.

    `continuation`: configs to follow in order from the settled one, Newton started at each from
    the previous fixed point — the way to reach an orbit that is unstable (which a forward
    simulation cannot settle on). The result is at the last config; ``branch`` lists every step.
    """
    p = params if params is not None else _core.Params.default()
    cfg = _config_dict(config, speed=speed, thrust_fraction=thrust_fraction)
    if x0 is None:
        x0 = _core.standing_state(p, clearance=0.02)
    steps = [_as_cfg(c) for c in continuation]
    raws = _core.limit_cycle_raw(p, x0, cfg, float(dt), method, int(settle_strides), float(eps), int(newton_steps), float(tol), steps)
    branch = []
    for raw, c in zip(raws, steps or [cfg]):
        mult = raw["multipliers_re"] + 1j * raw["multipliers_im"]
        branch.append({"config": c, "spectral_radius": float(np.abs(mult).max()), "residual": float(raw["residuals"][-1])})
    raw = raws[-1]
    order = np.argsort(-np.abs(raw["multipliers_re"] + 1j * raw["multipliers_im"]))
    mult = (raw["multipliers_re"] + 1j * raw["multipliers_im"])[order]
    check = raw["check_re"] + 1j * raw["check_im"]
    check = check[np.argsort(-np.abs(check))]
    first = raws[0]
    return LimitCycle(
        names=list(raw["names"]), fixed_point=raw["fixed_point"], multipliers=mult, multipliers_check=check,
        jacobian=raw["jacobian"], residuals=list(raw["residuals"]), rank=int(raw["rank"]), tick_crossings=int(raw["tick_crossings"]),
        period=int(raw["period_ticks"]) * float((steps[-1] if steps else cfg)["control_dt"]), eps=float(eps),
        history_t=first["history_t"], history_z=first["history_z"], config=steps[-1] if steps else cfg, params=p.to_dict(), branch=branch,
    )
