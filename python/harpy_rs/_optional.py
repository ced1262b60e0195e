"""Optional dependencies: imported when a feature needs them, and when one is missing an
ImportError that names the feature and the extra that installs it."""

from __future__ import annotations

import importlib
from typing import Any


def require(module: str, what: str, extra: str) -> Any:
    """`module` imported, or an ImportError: `what` needs it, `pip install "harpy-rs[extra]"`."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f'{what} needs {module}, an optional dependency: pip install "harpy-rs[{extra}]"') from None
