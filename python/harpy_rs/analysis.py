"""Analyses of the walk: the limit-cycle certificate (Poincaré return map, its fixed point and
Floquet multipliers) and the push-recovery study with thrust.

The return map is taken at the left foot's touchdown, located between integrator steps; the
section's coordinates, the perturbation chart and the finite differences are documented in
``rust/src/sim/poincare.rs`` and ``docs/analysis.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._schema import RUN_DEFAULTS
from .walk import ControllerConfig, _config_dict

__all__ = ["LimitCycle", "PushStudy", "limit_cycle", "push_recovery_study"]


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
    dt: float = RUN_DEFAULTS["dt"],
    method: str = RUN_DEFAULTS["method"],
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
        x0 = _core.standing_state(p, clearance=RUN_DEFAULTS["drop_height"])
    steps = [_as_cfg(c) for c in continuation]
    raws = _core.limit_cycle_raw(p, x0, cfg, float(dt), method, settle_strides, eps, newton_steps, tol, steps)
    branch = []
    for raw, c in zip(raws, steps or [cfg], strict=True):
        mult = raw["multipliers_re"] + 1j * raw["multipliers_im"]
        branch.append(
            {"config": c, "spectral_radius": float(np.abs(mult).max()), "residual": float(raw["residuals"][-1])}
        )
    raw = raws[-1]
    order = np.argsort(-np.abs(raw["multipliers_re"] + 1j * raw["multipliers_im"]))
    mult = (raw["multipliers_re"] + 1j * raw["multipliers_im"])[order]
    check = raw["check_re"] + 1j * raw["check_im"]
    check = check[np.argsort(-np.abs(check))]
    first = raws[0]
    return LimitCycle(
        names=list(raw["names"]),
        fixed_point=raw["fixed_point"],
        multipliers=mult,
        multipliers_check=check,
        jacobian=raw["jacobian"],
        residuals=list(raw["residuals"]),
        rank=int(raw["rank"]),
        tick_crossings=int(raw["tick_crossings"]),
        period=int(raw["period_ticks"]) * float((steps[-1] if steps else cfg)["control_dt"]),
        eps=float(eps),
        history_t=first["history_t"],
        history_z=first["history_z"],
        config=steps[-1] if steps else cfg,
        params=p.to_dict(),
        branch=branch,
    )


# ---- push recovery with thrust -------------------------------------------------------------

_DIRECTIONS = {0.0: "forward", 90.0: "left", 180.0: "backward", 270.0: "right"}


@dataclass
class PushStudy:
    """Results of `push_recovery_study`.

    ``pendulum``: one row per variant and impulse from the thrust-lightened LIP (the seed's
    model): ω', 1/ω', the step the capture point asks for at the fixed step time, and the time
    until the CoM is `excursion` from the foot without a step. ``runs``: one row per simulated
    push (variant, direction, phase, impulse) with status and the recovery's numbers.
    ``largest``: per variant, direction and phase, the largest impulse of the grid survived
    together with every smaller one.
    """

    pendulum: list[dict[str, Any]]
    runs: list[dict[str, Any]]
    largest: list[dict[str, Any]]
    step_time: float
    excursion: float
    push_duration: float

    def table(self) -> str:
        """A markdown table per variant: pendulum numbers for a 1 N·s push, and the largest push
        survived (worst case over directions and phases, and per direction)."""
        out = [
            "| variant | ω' (1/s) | 1/ω' (s) | LIP step for 1 N·s (m) | time to fall (s) | largest push survived, worst / forward / left / backward / right (N·s) | peak hip torque (N·m) | peak ground force (N) |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for v in dict.fromkeys(r["variant"] for r in self.pendulum):
            lip = min((r for r in self.pendulum if r["variant"] == v), key=lambda r: abs(r["impulse"] - 1.0))
            lg = [r for r in self.largest if r["variant"] == v]
            per_dir = [
                min((r["largest_impulse"] for r in lg if r["direction"] == d), default=float("nan"))
                for d in _DIRECTIONS.values()
            ]
            ok_runs = [r for r in self.runs if r["variant"] == v and r["status"] == "ok"]
            hip = max((r["peak_hip_torque"] for r in ok_runs), default=float("nan"))
            grf = max((r["peak_ground_force"] for r in ok_runs), default=float("nan"))
            worst = float(np.nanmin(per_dir)) if np.any(np.isfinite(per_dir)) else float("nan")
            out.append(
                f"| {v} | {lip['omega']:.3f} | {lip['time_constant']:.3f} | {lip['step_length']:.3f} | {lip['time_to_fall']:.3f} | "
                f"{worst:.2f} / " + " / ".join(f"{x:.2f}" for x in per_dir) + f" | {hip:.2f} | {grf:.1f} |"
            )
        return "\n".join(out)

    def figure(self, path: str | None = None) -> Any:
        """Step length asked for and time to fall against impulse per variant (LIP), and the
        largest push survived per direction (simulation)."""
        from . import plots

        fig, ax = plots.subplots(1, 3, figsize=(15, 4.5))
        variants = list(dict.fromkeys(r["variant"] for r in self.pendulum))
        for v in variants:
            rows = [r for r in self.pendulum if r["variant"] == v]
            j = [r["impulse"] for r in rows]
            ax[0].plot(j, [r["step_length"] for r in rows], "-o", ms=3, label=v)
            ax[1].plot(j, [r["time_to_fall"] for r in rows], "-o", ms=3, label=v)
        width = 0.8 / len(variants)
        for i, v in enumerate(variants):
            vals = [
                min(
                    (r["largest_impulse"] for r in self.largest if r["variant"] == v and r["direction"] == d),
                    default=np.nan,
                )
                for d in _DIRECTIONS.values()
            ]
            ax[2].bar(np.arange(4) + i * width, vals, width, label=v)
        ax[0].set_xlabel("push impulse (N·s)")
        ax[0].set_ylabel(f"step the capture point asks for at T = {self.step_time:g} s (m)")
        ax[1].set_xlabel("push impulse (N·s)")
        ax[1].set_ylabel(f"time until the CoM is {self.excursion:g} m from the foot (s)")
        ax[2].set_xticks(np.arange(4) + 0.4 - width / 2, list(_DIRECTIONS.values()))
        ax[2].set_ylabel("largest push survived, worst phase (N·s)")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
        fig.suptitle("Push recovery with thrust: the pendulum (left, middle) and the full robot (right)")
        if path is not None:
            plots.save_figure(fig, path)
        return fig


def _variants(
    thrust_fractions: Sequence[float], tilt: float, base: ControllerConfig
) -> list[tuple[str, ControllerConfig, float]]:
    out = [(f"vertical {f:g}", base.replace(thrust_fraction=f), 0.0) for f in thrust_fractions]
    if tilt > 0:
        out.append(
            (
                f"tilted 0.3 (≤{np.degrees(tilt):.0f}°)",
                base.replace(thrust_fraction=0.3, thrust_tilt_gain=2.0, thrust_tilt_max=tilt),
                tilt,
            )
        )
    return out


def push_recovery_study(
    thrust_fractions: Sequence[float] = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5),
    *,
    tilt: float = 0.35,
    impulses: Sequence[float] = tuple(np.round(np.arange(0.5, 6.01, 0.5), 3)),
    directions: Sequence[float] = (0.0, 90.0, 180.0, 270.0),
    phases: Sequence[float] = (0.25, 0.5, 0.75),
    step_time: float | None = None,
    excursion: float = 0.1,
    push_duration: float = 0.1,
    push_after: float = 6.0,
    recover: float = 6.0,
    params: _core.Params | None = None,
    config: ControllerConfig | None = None,
    threads: int | None = None,
) -> PushStudy:
    """The seed's claim, measured: how thrust changes the effort of not falling after a push.

    For each thrust fraction (vertical thrust, θ_T = 0) and a tilted-thrust variant (0.3 of the
    weight, the lift tilting up to `tilt` rad against the capture point's error), and pushes of
    the given `impulses` (N·s, a force on the body CoM over `push_duration`), `directions`
    (degrees from +x, counter-clockwise) and `phases` (fraction of a single support when the push
    is centred), this reports:

    (a) the step length the capture point asks for at the stated, fixed step time T (the default
        controller's 0.35 s): a push Δv = J/m over the foot gives (Δv/ω') e^{ω'T}, which depends
        on T — thrust lowers ω' and lengthens the divergence, so whether the step shrinks
        depends on ω'T (it does when ω'T > 1; tilted thrust shrinks it through x*);
    (b) the time until the CoM is `excursion` m from the foot without a step;
    (c) the largest push of the grid survived in the full simulation, per variant, direction and
        phase (survived with every smaller push too);
    (d) peak hip torque, knee torque and vertical ground force from the push on (the runs' late
        peaks).

    (a) and (b) come from the planar LIP of the capture-point module; (c) and (d) from
    `simulate_batch` walks (the default scenario, pushed after `push_after` s, judged
    `recover` s later).
    """
    for name, v in (
        ("excursion", excursion),
        ("push_duration", push_duration),
        ("push_after", push_after),
        ("recover", recover),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise _core.InvalidInputError(f"{name}: expected a finite number > 0 (s or m), got {v!r}")
    p = params if params is not None else _core.Params.default()
    base = config if config is not None else ControllerConfig()
    T = float(step_time) if step_time is not None else float(base.step_time)
    m = p.total_mass
    variants = _variants(thrust_fractions, tilt, base)
    from . import _core as core

    pendulum = []
    for name, cfg, th in variants:
        lift = cfg.thrust_fraction * m * p.g
        g_eff = core.effective_gravity(lift, m, th, p.g)
        a_t = core.thrust_acceleration(lift, m, th) if th > 0 else 0.0
        for j in impulses:
            dv = float(j) / m
            # The push over the foot: x = 0, ẋ = Δv; a tilted thrust opposes the motion.
            x_t, xd_t = core.lip_state(0.0, dv, T, cfg.z0, g_eff, -a_t)
            step = core.capture_point(x_t, xd_t, cfg.z0, g_eff, -a_t)
            pendulum.append(
                {
                    "variant": name,
                    "thrust_fraction": cfg.thrust_fraction,
                    "tilt": th,
                    "impulse": float(j),
                    "omega": float(core.natural_frequency(cfg.z0, g_eff)),
                    "time_constant": float(core.time_constant(cfg.z0, g_eff)),
                    "step_length": float(step),
                    "time_to_fall": float(core.time_to_fall(0.0, dv, cfg.z0, g_eff, excursion, -a_t)),
                }
            )

    # Push timing: a single support after `push_after` s of each variant's walk (deterministic).
    duration = push_after + 2.0
    probes = core_batch([{"config": cfg} for _, cfg, _ in variants], duration=duration, threads=threads)
    runs_in = []
    keys = []
    for (name, cfg, _), probe in zip(variants, probes, strict=True):
        td_t = probe.step_t
        after = td_t[td_t > push_after]
        if len(after) < 2:
            continue
        stance_start = float(after[0])
        for d in directions:
            ang = np.radians(d)
            for ph in phases:
                t0 = stance_start + ph * cfg.step_time - 0.5 * push_duration
                for j in impulses:
                    f = float(j) / push_duration
                    push = core.Push((f * np.cos(ang), f * np.sin(ang), 0.0), t0=t0, duration=push_duration)
                    # A whole number of controller periods (what the core runs).
                    ticks = round((t0 + push_duration + recover) / cfg.control_dt)
                    runs_in.append({"config": cfg, "pushes": [push], "duration": ticks * cfg.control_dt, "settle": t0})
                    keys.append((name, float(d), float(ph), float(j), t0))
    results = core_batch(runs_in, threads=threads)
    rows = []
    for (name, d, ph, j, t0), res in zip(keys, results, strict=True):
        s = res.summary()
        rows.append(
            {
                "variant": name,
                "direction": _DIRECTIONS.get(d, f"{d:g} deg"),
                "phase": ph,
                "impulse": j,
                "t0": t0,
                "status": res.status,
                "recovery_step": _recovery_step(res, t0 + push_duration, float(d)),
                "peak_hip_torque": s["late_peak_hip_torque"],
                "peak_knee_torque": s["late_peak_knee_torque"],
                "peak_ground_force": s["late_peak_ground_force"],
            }
        )
    largest = []
    for name, _, _ in variants:
        for d in directions:
            dn = _DIRECTIONS.get(float(d), f"{d:g} deg")
            for ph in phases:
                group = sorted(
                    (r for r in rows if r["variant"] == name and r["direction"] == dn and r["phase"] == ph),
                    key=lambda r: r["impulse"],
                )
                best = 0.0
                for r in group:
                    if r["status"] != "ok":
                        break
                    best = r["impulse"]
                largest.append({"variant": name, "direction": dn, "phase": ph, "largest_impulse": best})
    return PushStudy(
        pendulum=pendulum, runs=rows, largest=largest, step_time=T, excursion=excursion, push_duration=push_duration
    )


def _recovery_step(res: Any, t_end: float, direction: float) -> float:
    """The first step that lands after the push ends, from the foot the robot stood on during
    it, along the push's direction (m; nan if there is none)."""
    t, pos = res.step_t, res.step_position
    before = np.flatnonzero(t <= t_end)
    after = np.flatnonzero(t > t_end)
    if len(before) == 0 or len(after) == 0:
        return float("nan")
    d = pos[after[0], :2] - pos[before[-1], :2]
    ang = np.radians(direction)
    return float(d[0] * np.cos(ang) + d[1] * np.sin(ang))


def core_batch(runs: list[dict[str, Any]], **kw: Any) -> list[Any]:
    from .walk import simulate_batch

    return simulate_batch(runs, **kw)
