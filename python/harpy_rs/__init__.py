"""harpy-rs: the Harpy biped — full dynamics (Rust core), the thrust-aware capture point, and
capture-point walking with virtual buoyancy.

Quick start::

    import harpy_rs as hr
    m = hr.HarpyModel(hr.Params.default())
    x = hr.standing_state()
    a = m.accelerations(x)          # (12,)
"""

from __future__ import annotations

from . import _core, state
from ._core import (
    HarpyError,
    HarpyModel,
    InvalidInputError,
    InvalidParameterError,
    NotCapturableError,
    NumericalError,
    Params,
    Push,
    SimulationError,
    Simulator,
    Terrain,
    Trajectory,
    standing_state,
)

from .walk import ControllerConfig, WalkResult, simulate_batch, simulate_walk
# The function `sweep` shadows its submodule's name: reach the rest with `from harpy_rs.sweep import ...`.
from .sweep import SweepChangedError, SweepResult, read_sweep, sweep

__version__: str = _core.__version__

__all__ = [
    "HarpyError",
    "HarpyModel",
    "InvalidInputError",
    "InvalidParameterError",
    "NotCapturableError",
    "NumericalError",
    "Params",
    "Push",
    "SimulationError",
    "Simulator",
    "Terrain",
    "Trajectory",
    "standing_state",
    "ControllerConfig",
    "WalkResult",
    "simulate_walk",
    "simulate_batch",
    "sweep",
    "read_sweep",
    "SweepResult",
    "SweepChangedError",
    "state",
    "__version__",
]
