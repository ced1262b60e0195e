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
    "state",
    "__version__",
]
