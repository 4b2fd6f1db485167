"""Teachers: curriculum algorithms behind one interface (:class:`Teacher`).

Importing this package registers every built-in teacher with :func:`make_teacher`:
``curate``, ``incremental`` (``ic``), ``domain_randomization`` (``dr``), ``target`` (``nc``),
``robust_plr`` (``plr``, ``plr_perp``), ``accel`` and ``alp_gmm`` (``alpgmm``).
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
from curriculum_envs.teachers.plr import RobustPLR
from curriculum_envs.teachers.accel import ACCEL
from curriculum_envs.teachers.alp_gmm import ALPGMM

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
    "RobustPLR",
    "ACCEL",
    "ALPGMM",
]
