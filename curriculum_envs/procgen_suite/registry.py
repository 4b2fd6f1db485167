"""Gymnasium ids of the Procgen Curriculum Suite: ``Parametric<Game>-v0`` and ``Curriculum<Game>-v0``.

* :func:`register_procgen_envs` — register both ids of every game in
  :data:`~curriculum_envs.procgen_suite.games.GAME_SPECS`, and the terminal-reward ids
  ``Parametric<Game>Terminal-v0`` / ``Curriculum<Game>Terminal-v0`` of the games with
  intermediate rewards (idempotent); returns the ids.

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

import gymnasium as gym

from curriculum_envs.procgen_suite.games import GAME_SPECS

__all__ = ["register_procgen_envs", "procgen_ids"]


def register_procgen_envs() -> list[str]:
    """Register ``Parametric<Game>-v0`` and ``Curriculum<Game>-v0`` for every suite game.

    Calling it again is harmless. Returns every id of the suite.
    """
    ids: list[str] = []
    for name in GAME_SPECS:
        parametric_id, curriculum_id = f"Parametric{name}-v0", f"Curriculum{name}-v0"
        if parametric_id not in gym.registry:
            gym.register(
                parametric_id,
                entry_point="curriculum_envs.procgen_suite.single:ParametricProcgenEnv",
                kwargs={"game": name},
                # Procgen ends episodes at the game's own timeout (Table 4): no TimeLimit needed.
            )
        if curriculum_id not in gym.registry:
            gym.register(
                curriculum_id,
                entry_point="curriculum_envs.registry:make_curriculum_env",
                vector_entry_point="curriculum_envs.procgen_suite.vector:make_procgen_curriculum_vector_env",
                kwargs={"base_id": parametric_id},
                disable_env_checker=True,
            )
        ids += [parametric_id, curriculum_id]
    # The "-T" ids (App. E.2) of the games with intermediate rewards.
    from curriculum_envs.procgen_suite.games.terminal_ids import register_terminal_envs

    ids += register_terminal_envs()
    from curriculum_envs import registry as _package_registry  # curriculum_ids() lists them too

    _package_registry._REGISTERED.extend(i for i in ids if i not in _package_registry._REGISTERED)
    return ids


def procgen_ids() -> list[str]:
    """The ids :func:`register_procgen_envs` registers (whether or not it ran)."""
    from curriculum_envs.procgen_suite.games.terminal_ids import terminal_ids

    return [f"{kind}{name}-v0" for name in GAME_SPECS for kind in ("Parametric", "Curriculum")] + terminal_ids()
