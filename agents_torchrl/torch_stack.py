"""Importing this module checks that the torchrl extra is installed (torch, tensordict, torchrl).

The modules of the learner that need the stack import it first, so a user without the extra
reads what to install instead of a bare ``ModuleNotFoundError: No module named 'tensordict'``.
``find_spec`` only looks the packages up; it imports none of them.
"""

from __future__ import annotations

import importlib.util
import sys

__all__ = ["REQUIRED", "missing_packages", "require_torch_stack"]

REQUIRED = ("torch", "tensordict", "torchrl")
"""The packages of the torchrl extra the learner imports."""


def missing_packages() -> list[str]:
    """The packages of :data:`REQUIRED` that are not installed."""
    return [name for name in REQUIRED if not _installed(name)]


def _installed(name: str) -> bool:
    if name in sys.modules:  # imported already (None: an import of it was blocked)
        return sys.modules[name] is not None
    return importlib.util.find_spec(name) is not None


def require_torch_stack() -> None:
    """Raise an ImportError naming the missing packages and the extra that brings them."""
    missing = missing_packages()
    if missing:
        raise ImportError(
            f"the TorchRL reference learner (agents_torchrl) needs {', '.join(missing)}: install the "
            "torchrl extra, pip install 'curriculum-envs[torchrl]' (in a checkout: pip install -e "
            "'.[torchrl]'; install torch first from the index of your platform to pick CPU or CUDA)"
        )


require_torch_stack()
