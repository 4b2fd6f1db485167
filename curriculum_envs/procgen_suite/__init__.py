"""The Procgen Curriculum Suite (paper App. D.2, E): Procgen games with difficulty-ordered Θ.

Built on the unmodified ``procgen-mirror`` 0.10.7 wheel through its ``get_state`` /
``set_state``: the 16 games of Tables 5-8, and the "-T" (terminal-reward) ids of the ten games
with intermediate rewards.

* :mod:`~curriculum_envs.procgen_suite.codec` — decode / encode Procgen states.
* :mod:`~curriculum_envs.procgen_suite.validation` — refuse the states that would make Procgen abort.
* :mod:`~curriculum_envs.procgen_suite.levels` — :class:`GameSpec`, :class:`LevelGenerator`:
  any (θ, level seed) on demand.
* :mod:`~curriculum_envs.procgen_suite.games` — the per-game declarations.
* :mod:`~curriculum_envs.procgen_suite.hooks` — per-step game rules (``GameSpec.step_hook``):
  Plunder's juice penalty, FruitBot-T's health; applied by the single and the vector env alike.
* :class:`ParametricProcgenEnv` — one game as a ParametricEnv (``gymnasium.make``).
* :class:`ProcgenCurriculumVectorEnv` — the native vector env with an embedded teacher.
* :class:`TerminalReward`, :func:`terminal_rewards` — the "-T" mode of App. E.2.
* :func:`procgen_ids` — ``Parametric<Game>-v0`` / ``Curriculum<Game>-v0`` for every game in
  ``GAME_SPECS``, plus the ``<Game>Terminal`` ids (registered by ``import curriculum_envs``).

Importing this package needs ``procgen`` only when an env is built.
"""

from __future__ import annotations

from curriculum_envs.procgen_suite.codec import ProcgenState, ProcgenStateError, decode, encode
from curriculum_envs.procgen_suite.games import GAME_SPECS, LEAPER, MAZE
from curriculum_envs.procgen_suite.levels import GameSpec, Level, LevelGenerator
from curriculum_envs.procgen_suite.registry import procgen_ids, register_procgen_envs
from curriculum_envs.procgen_suite.single import ParametricProcgenEnv
from curriculum_envs.procgen_suite.terminal import TerminalReward, TerminalRewardVector, terminal_rewards
from curriculum_envs.procgen_suite.validation import validate
from curriculum_envs.procgen_suite.vector import ProcgenCurriculumVectorEnv, make_procgen_curriculum_vector_env

__all__ = [
    "ProcgenState",
    "ProcgenStateError",
    "decode",
    "encode",
    "validate",
    "GameSpec",
    "Level",
    "LevelGenerator",
    "GAME_SPECS",
    "LEAPER",
    "MAZE",
    "ParametricProcgenEnv",
    "ProcgenCurriculumVectorEnv",
    "make_procgen_curriculum_vector_env",
    "TerminalReward",
    "TerminalRewardVector",
    "terminal_rewards",
    "register_procgen_envs",
    "procgen_ids",
]
