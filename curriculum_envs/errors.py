"""Exceptions raised by curriculum-envs: one family, so callers can catch them together.

All of them subclass :class:`ValueError` (bad input), :class:`LookupError` (unknown name) or
:class:`TypeError` (an unknown keyword setting), so code written against the standard library's
exceptions keeps working.
"""

from __future__ import annotations

__all__ = [
    "CurriculumEnvsError",
    "TaskSpaceError",
    "InvalidTaskError",
    "InvalidActionError",
    "UnknownNameError",
    "UnknownSettingError",
    "CheckpointError",
]


class CurriculumEnvsError(Exception):
    """Base class of every error raised on purpose by this package."""


class TaskSpaceError(CurriculumEnvsError, ValueError):
    """A task-space declaration is malformed (unknown axis type, low > high, NaN bound, ...)."""


class InvalidTaskError(CurriculumEnvsError, ValueError):
    """A task θ does not belong to its task space (wrong length, out of bounds, NaN, ...)."""


class InvalidActionError(CurriculumEnvsError, ValueError):
    """An action does not belong to the env's action space (wrong shape, NaN, not an action number);
    raised before the env is stepped, so the env stays usable."""


class UnknownNameError(CurriculumEnvsError, LookupError):
    """A name (teacher, axis, preset) is not known; the message lists the known ones."""

    def __str__(self) -> str:  # LookupError would otherwise quote the message
        return str(self.args[0]) if self.args else ""


class CheckpointError(CurriculumEnvsError, ValueError):
    """A saved state is corrupt or does not match the object it is loaded into."""


class UnknownSettingError(CurriculumEnvsError, TypeError):
    """Keyword settings a constructor does not take (e.g. ``teacher_kwargs``); the message lists
    the known ones. A TypeError, as Python raises for an unexpected keyword argument."""
