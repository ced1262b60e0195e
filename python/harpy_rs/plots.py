"""Figures of the seed paper, drawn headless (matplotlib's Agg canvas, no display needed).

Every function returns the :class:`matplotlib.figure.Figure` and, given ``path``, writes it
atomically (a temporary file in the same directory, then renamed); the format follows the file
suffix, PNG by default.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import _core

__all__ = ["capture_point_vs_g"]


def _new_figure(figsize: tuple[float, float]):
    # A bare Figure on an Agg canvas: works without a display and leaves pyplot's global
    # backend alone.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: str | os.PathLike[str] | None, dpi: float) -> None:
    if path is None:
        return
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower() or "png"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format=fmt, dpi=dpi)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def capture_point_vs_g(
    path: str | os.PathLike[str] | None = None,
    *,
    thrust_fractions: Sequence[float] = (0.0, 0.3, 0.6),
    z0: float = 0.5,
    g: float = 9.81,
    tilt_fraction: float = 0.3,
    tilt_deg: Sequence[float] = (0.0, -10.0, -20.0, -30.0),
    speed: float = 0.5,
    x_max: float = 0.3,
    xdot_max: float = 1.2,
    step_time: float | None = 0.35,
    max_step: float | None = 0.3,
    n_regions: int = 3,
    dpi: float = 150,
):
    """The seed's Fig. cp, "capture point obtained for various g' = g − u_tc/m", extended.

    Top row, one panel per thrust level in ``thrust_fractions`` (vertical thrust |u| as a
    fraction of the weight, so g' = g (1 − fraction)): the phase portrait (x, ẋ) of the planar
    pendulum at height ``z0`` (m) — orbital-energy levels E (thin contours), the stable
    (ẋ = −ω'x, solid) and unstable (ẋ = +ω'x, dashed) eigen-directions, and, when ``step_time``
    (s) and ``max_step`` (m) are given, the 1…``n_regions``-step capture regions shaded.

    Bottom row: (left) the capture point x + ẋ/ω' against CoM velocity for every thrust level —
    larger with more thrust; (middle) at |u| = ``tilt_fraction`` of the weight, the capture
    point for thrust tilted by ``tilt_deg`` (degrees from the vertical, negative = backwards,
    against a forward motion): the backward component moves the equilibrium x* ahead of the
    foot and shortens the step; (right) against the thrust fraction, the divergence time
    constant 1/ω' (more time to step) and the step needed at ``speed`` (m/s) with vertical and
    with the most-tilted thrust.

    Thrust fractions must leave g' > 0 (else NotCapturableError). Returns the Figure; writes it
    to ``path`` (PNG unless the suffix says otherwise) when given.
    """
    fractions = [float(f) for f in thrust_fractions]
    tilts = [float(t) for t in tilt_deg]
    if not fractions:
        raise _core.InvalidInputError("thrust_fractions: expected at least one thrust level, got none")
    if not tilts:
        raise _core.InvalidInputError("tilt_deg: expected at least one tilt angle, got none")
    if not (isinstance(n_regions, int) and n_regions >= 1):
        raise _core.InvalidInputError(f"n_regions: expected an integer >= 1, got {n_regions!r}")
    for name, v in (("x_max", x_max), ("xdot_max", xdot_max), ("speed", speed)):
        if not (np.isfinite(v) and v > 0):
            raise _core.InvalidInputError(f"{name}: expected a finite number > 0, got {v!r}")

    # Thrust per unit mass: |u|/m = fraction·g, so no mass is needed.
    def g_eff(frac, theta=0.0):
        return _core.effective_gravity(frac * g, 1.0, theta, g)

    def a_t(frac, theta=0.0):
        return _core.thrust_acceleration(frac * g, 1.0, theta)

    import matplotlib as mpl

    ncol = max(len(fractions), 3)
    fig = _new_figure((4.0 * ncol, 7.6))
    grid = fig.add_gridspec(2, ncol)
    cmap = mpl.colormaps["viridis"]
    colours = [cmap(0.85 * i / max(len(fractions) - 1, 1)) for i in range(len(fractions))]

    xs = np.linspace(-x_max, x_max, 241)
    vs = np.linspace(-xdot_max, xdot_max, 241)
    for i, (frac, col) in enumerate(zip(fractions, colours)):
        ax = fig.add_subplot(grid[0, i])
        ge = g_eff(frac)
        w = _core.natural_frequency(z0, ge)
        energy = _core.orbital_energy(xs[None, :], vs[:, None], z0, ge)
        emax = float(np.abs(energy).max())
        levels = [lv for lv in np.linspace(-emax, emax, 13) if abs(lv) > 1e-12 * emax]
        ax.contour(xs, vs, energy, levels=levels, colors="0.6", linewidths=0.6)
        if step_time is not None and max_step is not None:
            region = _core.capture_region(n_regions, z0, ge, step_time, max_step)
            for n in range(n_regions, 0, -1):
                lo, hi = region.xdot_bounds(xs, n)
                ax.fill_between(xs, lo, hi, color=col, alpha=0.12 + 0.1 * (n_regions - n), lw=0, label=f"{n}-step capturable" if n in (1, n_regions) else None)
        ax.plot(xs, -w * xs, color="C0", lw=1.6, label="stable: ẋ = −ω′x")
        ax.plot(xs, w * xs, color="C3", lw=1.6, ls="--", label="unstable: ẋ = +ω′x")
        ax.set_xlim(-x_max, x_max)
        ax.set_ylim(-xdot_max, xdot_max)
        ax.axhline(0, color="k", lw=0.4)
        ax.axvline(0, color="k", lw=0.4)
        ax.set_title(f"|u| = {frac:g} mg:  g′ = {ge:.2f} m/s²,  ω′ = {w:.2f} 1/s", fontsize=9)
        ax.set_xlabel("CoM offset from the foot x (m)")
        if i == 0:
            ax.set_ylabel("CoM velocity ẋ (m/s)")
            ax.legend(loc="upper left", fontsize=7)

    v_pos = np.linspace(0.0, xdot_max, 121)
    ax = fig.add_subplot(grid[1, 0])
    for frac, col in zip(fractions, colours):
        ge = g_eff(frac)
        ax.plot(v_pos, _core.capture_point(0.0, v_pos, z0, ge), color=col, lw=1.8, label=f"|u| = {frac:g} mg (g′ = {ge:.2f})")
    ax.set_xlabel("CoM velocity ẋ (m/s), CoM above the foot")
    ax.set_ylabel("capture point x + ẋ/ω′ (m)")
    ax.set_title("vertical thrust: slower divergence, longer step", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(grid[1, 1])
    tilt_cols = mpl.colormaps["plasma"](np.linspace(0.0, 0.8, len(tilts)))
    ax.plot(v_pos, _core.capture_point(0.0, v_pos, z0, g), color="k", ls=":", lw=1.2, label="no thrust")
    for th, col in zip(tilts, tilt_cols):
        rad = np.deg2rad(th)
        ge, at = g_eff(tilt_fraction, rad), a_t(tilt_fraction, rad)
        xstar = -at * z0 / ge + 0.0  # + 0.0: no "-0.0 cm" in the legend
        ax.plot(v_pos, _core.capture_point(0.0, v_pos, z0, ge, at), color=col, lw=1.8, label=f"θ_T = {th:g}°  (x* = {xstar * 100:.1f} cm)")
    ax.axhline(0, color="k", lw=0.4)
    ax.set_xlabel("CoM velocity ẋ (m/s), CoM above the foot")
    ax.set_ylabel("capture point x − x* + ẋ/ω′ (m)")
    ax.set_title(f"|u| = {tilt_fraction:g} mg tilted: a backward component shortens the step", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)

    ax = fig.add_subplot(grid[1, 2])
    top = 0.8  # g' > 0 for every tilt: g' = g (1 − f cos θ_T) >= 0.2 g
    fr = np.linspace(0.0, top, 91)
    ge_v = g_eff(fr)
    ax.plot(fr, _core.time_constant(z0, ge_v), color="C0", lw=1.8, label="1/ω′ (s), vertical thrust")
    ax.set_xlabel("thrust |u| / (m g)")
    ax.set_ylabel("divergence time constant 1/ω′ (s)", color="C0")
    ax.tick_params(axis="y", colors="C0")
    ax2 = ax.twinx()
    ax2.plot(fr, _core.capture_point(0.0, speed, z0, ge_v), color="C3", lw=1.8, label=f"step at ẋ = {speed:g} m/s, vertical")
    steep = min(tilts)
    rad = np.deg2rad(steep)
    ax2.plot(fr, _core.capture_point(0.0, speed, z0, g_eff(fr, rad), a_t(fr, rad)), color="C3", ls="--", lw=1.8, label=f"step at ẋ = {speed:g} m/s, θ_T = {steep:g}°")
    ax2.set_ylabel("capture point (m)", color="C3")
    ax2.tick_params(axis="y", colors="C3")
    lines = ax.get_lines() + ax2.get_lines()
    ax.legend(lines, [ln.get_label() for ln in lines], fontsize=7, loc="upper left")
    ax.set_title("which effort thrust reduces", fontsize=9)
    ax.grid(alpha=0.3)
    for j in range(3, ncol):
        fig.add_subplot(grid[1, j]).set_visible(False)

    fig.suptitle(f"Capture point for various g′ = g − |u_tc| cos θ_T / m  (z0 = {z0:g} m)", fontsize=11)
    _save(fig, path, dpi)
    return fig
