"""Gymnasium ids of the Procgen Curriculum Suite: ``Parametric<Game>-v0`` and ``Curriculum<Game>-v0``.

The ids are data in :mod:`curriculum_envs.env_ids`, registered by ``import curriculum_envs``:

* :func:`procgen_ids` — both ids of every game, and the terminal-reward ids
  ``Parametric<Game>Terminal-v0`` / ``Curriculum<Game>Terminal-v0`` of the games with
  intermediate rewards;
* :func:`register_procgen_envs` — registers them (idempotent) and returns them.

``gymnasium.make("ParametricLeaper-v0", distribution_mode="hard")`` builds a
:class:`~curriculum_envs.procgen_suite.single.ParametricProcgenEnv`;
``gymnasium.make("CurriculumLeaper-v0", teacher="curate")`` wraps it in a single
:class:`~curriculum_envs.curriculum.CurriculumEnv`; and
``gymnasium.make_vec("CurriculumLeaper-v0", num_envs=64, teacher="curate")`` builds the native
:class:`~curriculum_envs.procgen_suite.vector.ProcgenCurriculumVectorEnv` (one Procgen vector
env, one teacher).

Example:
    >>> import gymnasium as gym
    >>> ids = register_procgen_envs()
    >>> {"ParametricLeaper-v0", "CurriculumLeaper-v0", "ParametricMaze-v0", "CurriculumMaze-v0"} <= set(ids)
    True
    >>> envs = gym.make_vec("CurriculumMaze-v0", num_envs=2, teacher="dr", seed=0)
    >>> type(envs).__name__
    'ProcgenCurriculumVectorEnv'
    >>> envs.close()
"""

from __future__ import annotations

from curriculum_envs.env_ids import register_envs

__all__ = ["register_procgen_envs", "procgen_ids"]


def register_procgen_envs() -> list[str]:
    """Register the suite's ids (``import curriculum_envs`` already did it); returns them."""
    register_envs()
    return procgen_ids()


def procgen_ids() -> list[str]:
    """Every id of the suite: ``Parametric<Game>-v0``, ``Curriculum<Game>-v0`` and the
    ``<Game>Terminal`` ids."""
    from curriculum_envs.env_ids import PROCGEN

    return [registration.id for registration in PROCGEN]
