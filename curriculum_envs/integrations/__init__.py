"""Integrations with other RL libraries; each module needs its own optional dependency.

* :mod:`curriculum_envs.integrations.sb3` — :class:`~curriculum_envs.integrations.sb3.CurriculumSB3VecEnv`,
  a Stable-Baselines3 ``VecEnv`` over a curriculum vector env (extra ``sb3``).
* :mod:`curriculum_envs.integrations.ray_teacher` — :class:`~curriculum_envs.integrations.ray_teacher.RayTeacher`,
  a teacher hosted in a Ray actor, and :class:`~curriculum_envs.integrations.ray_teacher.RemoteTeacher`,
  the ``Teacher`` that env workers in other processes or machines plug in (extra ``ray``).

Nothing here is imported by ``import curriculum_envs``: import the module you need, e.g.
``from curriculum_envs.integrations.sb3 import CurriculumSB3VecEnv``. The context-in-observation
wrappers need no extra and live in :mod:`curriculum_envs.context`.
"""

from __future__ import annotations

__all__: list[str] = []
