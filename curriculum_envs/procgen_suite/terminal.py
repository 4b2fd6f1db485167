"""Terminal-reward mode (paper App. E.2): only the completion bonus, paid on the done step.

* :func:`terminal_rewards` — the pure rule: bonus where an episode ended with its level
  complete (Procgen's ``prev_level_complete``), 0 everywhere else.
* :class:`TerminalReward` — the rule as a wrapper of a single Procgen env (the ``-T`` games).
* :class:`TerminalRewardVector` — the same for a vector env that reports
  ``info["prev_level_complete"]`` (:class:`~curriculum_envs.procgen_suite.vector.ProcgenCurriculumVectorEnv`
  applies the rule itself with ``terminal_reward=True``, so its teacher sees terminal returns).

All 16 Procgen games set ``level_complete`` on success, and every game's completion pays 10, so
the bonus defaults to 10. Every other game mechanic is unchanged. FruitBot-T's health system
(App. E.2) is a game-specific extension on top: the step hook of
:data:`~curriculum_envs.procgen_suite.games.fruitbot_terminal.FRUITBOT_TERMINAL`, which the
"-T" ids pair with this rule.

Example:
    >>> import numpy as np
    >>> terminal_rewards(np.array([True, True, False]), np.array([True, False, True]), 10.0).tolist()
    [10.0, 0.0, 0.0]
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

__all__ = ["terminal_rewards", "TerminalReward", "TerminalRewardVector", "COMPLETION_BONUS"]

COMPLETION_BONUS = 10.0
"""What every Procgen game pays for completing its level."""


def terminal_rewards(done: np.ndarray, level_complete: np.ndarray, bonus: float = COMPLETION_BONUS) -> np.ndarray:
    """``bonus`` where ``done & level_complete``, else 0 (float64 array)."""
    return np.where(np.logical_and(done, level_complete), float(bonus), 0.0)


def _embedded_teacher(env: Any) -> Any:
    """The teacher of a curriculum env anywhere in a wrapper chain (None when there is none)."""
    while env is not None:
        teacher = vars(env).get("teacher") if hasattr(env, "__dict__") else None
        if teacher is not None:
            return teacher
        env = getattr(env, "env", None)
    return None


def _refuse_curriculum(env: Any, wrapper: str) -> None:
    """A teacher under this wrapper would learn from the dense returns the agent never sees."""
    teacher = _embedded_teacher(env)
    if teacher is None:
        return
    name = getattr(getattr(env, "spec", None), "id", None) or type(getattr(env, "unwrapped", env)).__name__
    raise ValueError(
        f"{wrapper} would hide the dense reward from the agent only: the teacher inside {name} "
        f"({getattr(teacher, 'name', teacher)}) would still learn from dense returns. Use the "
        "'...Terminal-v0' curriculum ids (gymnasium.make('CurriculumBigFishTerminal-v0', ...)), "
        "ProcgenCurriculumVectorEnv(..., terminal_reward=True), or wrap the Parametric env "
        "(TerminalReward(gymnasium.make('ParametricBigFish-v0')))"
    )


class TerminalReward(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Replace a single Procgen env's reward by the completion bonus on the done step.

    The env must report ``info["prev_level_complete"]`` on every step
    (:class:`~curriculum_envs.procgen_suite.single.ParametricProcgenEnv` does). A curriculum env
    is refused: its teacher would go on learning from the dense returns (the ``-T`` curriculum
    ids put this wrapper under the teacher instead).

    Example:
        >>> import gymnasium as gym, curriculum_envs.procgen_suite as suite
        >>> ids = suite.register_procgen_envs()  # importing curriculum_envs already did it
        >>> env = TerminalReward(gym.make("ParametricMaze-v0"))
        >>> _ = env.reset(options={"task": [0], "level_seed": 1})
        >>> _, reward, *_ = env.step(4)
        >>> float(reward)
        0.0
    """

    def __init__(self, env: gym.Env, completion_bonus: float = COMPLETION_BONUS) -> None:
        _refuse_curriculum(env, "TerminalReward")
        gym.utils.RecordConstructorArgs.__init__(self, completion_bonus=completion_bonus)
        gym.Wrapper.__init__(self, env)
        self.completion_bonus = float(completion_bonus)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if "prev_level_complete" not in info:
            raise KeyError("TerminalReward needs info['prev_level_complete'] from the wrapped Procgen env")
        done = bool(terminated or truncated)
        info = {**info, "dense_reward": float(reward)}
        return (
            obs,
            float(terminal_rewards(done, bool(info["prev_level_complete"]), self.completion_bonus)),
            terminated,
            truncated,
            info,
        )


class TerminalRewardVector(gym.vector.VectorWrapper):
    """Terminal-reward mode for a vector env reporting ``info["prev_level_complete"]``.

    A curriculum vector env is refused (its teacher would still see dense returns): use
    ``ProcgenCurriculumVectorEnv(..., terminal_reward=True)`` or a ``-T`` id, which apply the
    rule before the teacher sees the returns.
    """

    def __init__(self, env: gym.vector.VectorEnv, completion_bonus: float = COMPLETION_BONUS) -> None:
        _refuse_curriculum(env, "TerminalRewardVector")
        super().__init__(env)
        self.completion_bonus = float(completion_bonus)

    def step(self, actions: Any):
        obs, rewards, terminated, truncated, infos = self.env.step(actions)
        if "prev_level_complete" not in infos:
            raise KeyError("TerminalRewardVector needs infos['prev_level_complete'] from the wrapped Procgen env")
        done = np.logical_or(terminated, truncated)
        rewards = terminal_rewards(done, np.asarray(infos["prev_level_complete"], dtype=bool), self.completion_bonus)
        return obs, rewards, terminated, truncated, infos
