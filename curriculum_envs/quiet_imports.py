"""Import the old ``gym`` without its "unmaintained" notice.

Why this exists: the ``procgen-mirror`` wheel imports the old ``gym`` 0.26 (for its gym
registration), and ``gym`` prints a multi-line notice to stderr on import asking users to move
to Gymnasium. This package never uses ``gym`` — every env here is a Gymnasium env — and TorchRL
imports ``procgen`` eagerly whenever it is installed, so without this every ``curate-train``
run and every Procgen env would start with a warning the user can do nothing about.

:func:`silence_gym_notice` imports ``gym`` once (if it is installed and not imported yet) with
stderr captured, drops exactly that notice (the text ``gym_notices`` holds for the installed
version) and passes anything else it printed through. Call it before importing ``procgen`` or
``torchrl``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import sys

__all__ = ["silence_gym_notice", "gym_notice"]


def gym_notice() -> str | None:
    """The text ``gym`` prints on import for the installed version (None: it prints nothing)."""
    try:
        from importlib.metadata import PackageNotFoundError, version

        from gym_notices.notices import notices  # what gym's __init__ looks its notice up in
    except ImportError:
        return None
    try:
        return notices.get(version("gym"))
    except PackageNotFoundError:
        return None


def silence_gym_notice() -> None:
    """Import ``gym`` now with its import-time notice removed; a no-op when it is absent or loaded.

    Only that exact notice is dropped: anything else the import writes to stderr is passed on.
    """
    if "gym" in sys.modules or importlib.util.find_spec("gym") is None:
        return
    notice = gym_notice()
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            import gym  # noqa: F401  (the import is the point)
    except Exception:  # a gym that fails to import is not ours to report: procgen / TorchRL will
        pass
    finally:
        rest = captured.getvalue()
        if notice:
            rest = rest.replace(notice + "\n", "", 1)
        if rest:
            sys.stderr.write(rest)
