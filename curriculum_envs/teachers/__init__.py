"""Teachers: curriculum algorithms behind one interface (:class:`Teacher`).

Importing this package registers every built-in teacher with :func:`make_teacher`:
``curate``, ``incremental`` (``ic``), ``domain_randomization`` (``dr``), ``target`` (``nc``).
"""

from __future__ import annotations

from curriculum_envs.teachers.base import (
    Episode,
    Evaluator,
    Teacher,
    make_teacher,
    register_teacher,
    teacher_names,
)
from curriculum_envs.teachers.curate import Curate
from curriculum_envs.teachers.domain_randomization import DomainRandomization
from curriculum_envs.teachers.incremental import IncrementalCurriculum
from curriculum_envs.teachers.target import TargetOnly

__all__ = [
    "Episode",
    "Evaluator",
    "Teacher",
    "make_teacher",
    "register_teacher",
    "teacher_names",
    "Curate",
    "IncrementalCurriculum",
    "DomainRandomization",
    "TargetOnly",
]

