"""Terminal-reward ("-T", App. E.2) env ids of the suite games with intermediate rewards.

* :data:`TERMINAL_GAMES` — the ten games the paper gives a terminal mode (BigFish, BossFight,
  CaveFlyer, Chaser, Climber, Dodgeball, FruitBot, Miner, Plunder, StarPilot).
* :func:`terminal_ids` — ``Parametric<Game>Terminal-v0`` and ``Curriculum<Game>Terminal-v0`` for
  each of them (registered as data in :mod:`curriculum_envs.env_ids`).
* :func:`make_parametric_terminal` / :func:`make_terminal_curriculum_vector_env` — their entry
  points: the plain env wrapped in :class:`~curriculum_envs.procgen_suite.terminal.TerminalReward`,
  and the native vector env built with ``terminal_reward=True`` (its teacher then learns from
  terminal returns too).

FruitBot-T is more than the completion-bonus rule (a health
system, App. E.2): its ids are built on
:data:`~curriculum_envs.procgen_suite.games.fruitbot_terminal.FRUITBOT_TERMINAL`, FruitBot's
GameSpec with the health step hook (:func:`terminal_spec` picks it), in the single env and the
native vector env alike. Plunder-T keeps Plunder's own hook (the juice penalty θ_2).

Example:
    >>> import gymnasium as gym
    >>> ids = register_terminal_envs()
    >>> "ParametricBigFishTerminal-v0" in ids and "CurriculumBigFishTerminal-v0" in ids
    True
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym

from curriculum_envs.procgen_suite.terminal import COMPLETION_BONUS, TerminalReward

__all__ = [
    "TERMINAL_GAMES", "NEEDS_MORE_THAN_THE_BONUS", "TERMINAL_SUFFIX", "register_terminal_envs", "terminal_ids", "terminal_spec",
    "make_parametric_terminal", "make_terminal_curriculum_vector_env",
]  # fmt: skip

TERMINAL_GAMES: tuple[str, ...] = (
    "BigFish", "BossFight", "CaveFlyer", "Chaser", "Climber", "Dodgeball", "FruitBot", "Miner", "Plunder", "StarPilot",
)  # fmt: skip
"""The games with intermediate rewards, which the paper sparsifies (App. E.2)."""

NEEDS_MORE_THAN_THE_BONUS = frozenset({"FruitBot"})
"""Terminal games whose "-T" variant is more than the completion-bonus rule: FruitBot-T keeps
the fruit / bad-food incentive with a health system (App. E.2,
:mod:`~curriculum_envs.procgen_suite.games.fruitbot_terminal`)."""


def terminal_spec(game: str):
    """The GameSpec a "-T" id of ``game`` plays: the game's own, or its variant
    (FruitBot → :data:`~curriculum_envs.procgen_suite.games.fruitbot_terminal.FRUITBOT_TERMINAL`)."""
    from curriculum_envs.procgen_suite.games import GAME_SPECS

    if game in NEEDS_MORE_THAN_THE_BONUS:
        from curriculum_envs.procgen_suite.games.fruitbot_terminal import FRUITBOT_TERMINAL

        return {"FruitBot": FRUITBOT_TERMINAL}[game]
    return GAME_SPECS[game]


TERMINAL_SUFFIX = "Terminal"


def _names() -> list[str]:
    from curriculum_envs.procgen_suite.games import GAME_SPECS

    return [name for name in TERMINAL_GAMES if name in GAME_SPECS]


def make_parametric_terminal(game: str, completion_bonus: float = COMPLETION_BONUS, **kwargs: Any) -> gym.Env:
    """Entry point of ``Parametric<Game>Terminal-v0``: the plain env paying only the bonus."""
    from curriculum_envs.procgen_suite.single import ParametricProcgenEnv

    return TerminalReward(ParametricProcgenEnv(terminal_spec(game), **kwargs), completion_bonus)


def make_terminal_curriculum_vector_env(
    base_id: str,
    num_envs: int = 64,
    teacher: Any = "curate",
    teacher_kwargs: Mapping[str, Any] | None = None,
    **kwargs: Any,
):
    """Vector entry point of ``Curriculum<Game>Terminal-v0``: the native vector env of the game's
    "-T" spec (:func:`terminal_spec`) with ``terminal_reward=True``."""
    from curriculum_envs.procgen_suite.vector import ProcgenCurriculumVectorEnv

    plain = (
        base_id.removesuffix("-v0").removesuffix(TERMINAL_SUFFIX).removeprefix("Parametric").removeprefix("Curriculum")
    )
    kwargs.setdefault("terminal_reward", True)
    return ProcgenCurriculumVectorEnv(terminal_spec(plain), num_envs, teacher, teacher_kwargs=teacher_kwargs, **kwargs)


def register_terminal_envs() -> list[str]:
    """The terminal ids, registered (``import curriculum_envs`` already did it)."""
    from curriculum_envs.env_ids import register_envs

    register_envs()
    return terminal_ids()


def terminal_ids() -> list[str]:
    """The ids :func:`register_terminal_envs` registers (whether or not it ran)."""
    return [f"{kind}{name}{TERMINAL_SUFFIX}-v0" for name in _names() for kind in ("Parametric", "Curriculum")]
