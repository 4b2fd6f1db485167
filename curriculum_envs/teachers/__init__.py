"""Teachers: curriculum algorithms behind one interface (:class:`Teacher`).

Importing this package registers every built-in teacher with :func:`make_teacher`:
``curate``, ``incremental`` (``ic``), ``domain_randomization`` (``dr``), ``target`` (``nc``).
"""

from __future__ import annotations

import importlib

from curriculum_envs.teachers.base import (
    Episode,
    Evaluator,
    Teacher,
    make_teacher,
    register_teacher,
    teacher_names,
)
from curriculum_envs.teachers.domain_randomization import DomainRandomization
from curriculum_envs.teachers.target import TargetOnly

__all__ = [
    "Episode",
    "Evaluator",
    "Teacher",
    "make_teacher",
    "register_teacher",
    "teacher_names",
    "DomainRandomization",
    "TargetOnly",
]

# Teachers that live in their own modules register themselves on import.
for _module in ("curate", "incremental"):
    try:
        importlib.import_module(f"curriculum_envs.teachers.{_module}")
    except ModuleNotFoundError as _exc:  # module not written yet in a partial checkout
        if _exc.name != f"curriculum_envs.teachers.{_module}":
            raise
