"""FruitBot-T (paper App. E.2): terminal reward plus the health system that keeps the incentive
to eat fruit and avoid bad food.

* :func:`split_fruitbot_reward` — one step's reward into (fruit, bad items): FruitBot pays +1 per
  fruit, −4 per bad item and +10 per present touched (1 or 2 at the finish), so with at most 3
  fruit in one step the split is unique (``fruit = r mod 4``); at the finish the split with the
  fewest items is taken (it does not matter: the episode ends there).
* :func:`next_health` — health after a step: +1 per fruit up to 3, −1 per bad item.
* :func:`paint_health` — the health pips drawn into the top-right corner of a frame (64×64
  observation or 512×512 render): 3 squares, red while alive, dark grey when lost.
* :class:`FruitBotTerminal` — the rule as a wrapper of a single FruitBot env: start with 3
  health points, end the episode (``terminated``, ``info["health_depleted"]``) when health
  reaches 0, pay only the completion bonus (10) on a completed level, paint the pips into every
  observation and render.

The ids ``ParametricFruitBotTerminal-v0`` / ``CurriculumFruitBotTerminal-v0`` (single env) are
registered by :func:`~curriculum_envs.procgen_suite.games.terminal_ids.register_terminal_envs`;
the native vector env cannot end a slot's episode from outside yet, so ``make_vec`` of the
curriculum id raises (a part-1 change: end the slot and swap a new level in when health is 0).

Order within a step where the paper is silent: fruit is added (capped at 3) before bad items
are subtracted, so a step eating one of each at full health ends at 2.

Example:
    >>> split_fruitbot_reward(-3.0, False), split_fruitbot_reward(2.0, False)
    ((1, 1), (2, 0))
    >>> next_health(3, fruit=1, bad=1), next_health(1, fruit=0, bad=1)
    (2, 0)
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from curriculum_envs.procgen_suite.terminal import COMPLETION_BONUS

__all__ = ["MAX_HEALTH", "split_fruitbot_reward", "next_health", "paint_health", "FruitBotTerminal", "make_fruitbot_terminal"]

MAX_HEALTH = 3
_FRUIT, _BAD, _PRESENT = 1, -4, 10
_ALIVE, _LOST = np.array([230, 40, 40], dtype=np.uint8), np.array([60, 60, 60], dtype=np.uint8)


def split_fruitbot_reward(reward: float, complete: bool) -> tuple[int, int]:
    """(fruit, bad items) eaten in a step that paid ``reward`` (``complete``: the level ended won)."""
    r = int(round(float(reward)))
    if abs(float(reward) - r) > 1e-4:
        raise ValueError(f"FruitBot pays whole numbers, got {reward}")
    best = None
    for presents in ((1, 2) if complete else (0,)):
        rest = r - _PRESENT * presents
        fruit = rest % 4
        bad = (fruit - rest) // 4
        if bad >= 0 and (best is None or fruit + bad < sum(best)):
            best = (fruit, bad)
    if best is None:
        raise ValueError(f"FruitBot reward {reward} (complete={complete}) is not 1·fruit − 4·bad + 10·presents")
    return best


def next_health(health: int, *, fruit: int, bad: int) -> int:
    """Health after eating ``fruit`` fruit and ``bad`` bad items (fruit first, capped at 3)."""
    return max(min(MAX_HEALTH, health + fruit) - bad, 0)


def paint_health(frame: np.ndarray, health: int) -> np.ndarray:
    """A copy of ``frame`` (H×W×3 uint8) with the health pips in its top-right corner."""
    out = np.array(frame, copy=True)
    scale = max(out.shape[0] // 64, 1)
    size, gap = 4 * scale, scale
    for k in range(MAX_HEALTH):  # pip 0 is the rightmost
        x1 = out.shape[1] - gap - k * (size + gap)
        colour = _ALIVE if k < health else _LOST
        out[gap : gap + size, x1 - size : x1] = colour
    return out


class FruitBotTerminal(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """FruitBot-T over a single FruitBot env that reports ``info["prev_level_complete"]``."""

    def __init__(self, env: gym.Env, completion_bonus: float = COMPLETION_BONUS) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, completion_bonus=completion_bonus)
        gym.Wrapper.__init__(self, env)
        self.completion_bonus = float(completion_bonus)
        self.health = MAX_HEALTH
        self._ended = True

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self.health = MAX_HEALTH
        self._ended = False
        return paint_health(obs, self.health), {**info, "health": self.health}

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._ended:
            raise RuntimeError("call reset() before step(): the FruitBot-T episode has ended (or never started)")
        obs, reward, terminated, truncated, info = self.env.step(action)
        complete = bool(info["prev_level_complete"])
        fruit, bad = split_fruitbot_reward(reward, complete)
        self.health = next_health(self.health, fruit=fruit, bad=bad)
        done = terminated or truncated
        depleted = self.health == 0 and not done
        if depleted:
            terminated = True  # the level keeps running inside Procgen: reset() builds a new one
        self._ended = terminated or truncated
        paid = self.completion_bonus if done and complete else 0.0
        info = {**info, "dense_reward": float(reward), "health": self.health, "health_depleted": depleted}
        return paint_health(obs, self.health), paid, terminated, truncated, info

    def render(self):
        frame = self.env.render()
        return None if frame is None else paint_health(frame, self.health)


def make_fruitbot_terminal(completion_bonus: float = COMPLETION_BONUS, **kwargs: Any) -> gym.Env:
    """Entry point of ``ParametricFruitBotTerminal-v0``."""
    from curriculum_envs.procgen_suite.single import ParametricProcgenEnv

    return FruitBotTerminal(ParametricProcgenEnv("FruitBot", **kwargs), completion_bonus)
