"""curriculum-envs: Gymnasium environments for automatic curriculum learning, built around CURATE.

Importing the package registers its env ids with Gymnasium (``ParametricMultiRoom-v0``,
``CurriculumMultiRoom-v0``, ...). The main parts:

* :class:`TaskSpace`, :class:`Axis` — declarative, difficulty-ordered task spaces Θ.
* :class:`ParametricEnv`, :class:`ParametricWrapper` — envs whose task θ is chosen at reset.
* :class:`CurriculumEnv`, :class:`CurriculumVectorEnv` — a teacher embedded in the env.
* :func:`make_teacher` — ``curate``, ``incremental``, ``domain_randomization``, ``target``,
  ``robust_plr``, ``accel``, ``alp_gmm`` (:func:`teacher_names` lists them with aliases).
"""

from __future__ import annotations

from curriculum_envs.curriculum import CurriculumEnv, CurriculumVectorEnv
from curriculum_envs.errors import (
    CheckpointError,
    InvalidActionError,
    InvalidTaskError,
    TaskSpaceError,
    UnknownNameError,
    UnknownSettingError,
)
from curriculum_envs.parametric import ParametricEnv, ParametricWrapper, task_space_of
from curriculum_envs.env_ids import register_envs
from curriculum_envs.registry import curriculum_ids, register_domain
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import Episode, Teacher, make_teacher, teacher_names

__all__ = [
    "Axis",
    "TaskSpace",
    "ParametricEnv",
    "ParametricWrapper",
    "task_space_of",
    "CurriculumEnv",
    "CurriculumVectorEnv",
    "Teacher",
    "Episode",
    "make_teacher",
    "teacher_names",
    "register_domain",
    "curriculum_ids",
    "TaskSpaceError",
    "InvalidTaskError",
    "InvalidActionError",
    "UnknownNameError",
    "UnknownSettingError",
    "CheckpointError",
]

__version__ = "0.1.0"

register_envs()
