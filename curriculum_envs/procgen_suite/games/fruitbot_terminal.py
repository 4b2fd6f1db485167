"""FruitBot-T (paper App. E.2): terminal reward plus the health system that keeps the incentive
to eat fruit and avoid bad food.

* :func:`split_fruitbot_reward` — one step's reward into (fruit, bad items): FruitBot pays +1 per
  fruit, −4 per bad item and +10 per present touched (1 or 2 at the finish), so with at most 3
  fruit in one step the split is unique (``fruit = r mod 4``); at the finish the split with the
  fewest items is taken (it does not matter: the episode ends there).
* :func:`next_health` — health after a step: +1 per fruit up to 3, −1 per bad item.
* :func:`paint_health` — the health pips drawn into the top-right corner of a frame (64×64
  observation or 512×512 render): 3 squares, red while alive, dark grey when lost.
* :class:`FruitBotHealth` — the rule as the game's per-step hook
  (:class:`~curriculum_envs.procgen_suite.hooks.StepHook`), so the single env and the native
  vector env apply it alike: every episode starts with 3 health points; the episode ends
  (``terminated``, ``info["health_depleted"]``) when health reaches 0, which the vector env
  handles like any other end (the slot gets the teacher's next level); ``info["health"]`` is the
  current health of each slot's episode; the pips are painted into every observation and
  render.
* :data:`FRUITBOT_TERMINAL` — FruitBot's GameSpec with that hook; the "-T" ids build their envs
  on it with terminal-reward mode (only the completion bonus 10 is paid, on a completed level).

The ids ``ParametricFruitBotTerminal-v0`` / ``CurriculumFruitBotTerminal-v0`` (single env and
``make_vec``) are registered by
:func:`~curriculum_envs.procgen_suite.games.terminal_ids.register_terminal_envs`.

Order within a step where the paper is silent: fruit is added (capped at 3) before bad items
are subtracted, so a step eating one of each at full health ends at 2.

Example:
    >>> split_fruitbot_reward(-3.0, False), split_fruitbot_reward(2.0, False)
    ((1, 1), (2, 0))
    >>> next_health(3, fruit=1, bad=1), next_health(1, fruit=0, bad=1)
    (2, 0)
"""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np

from curriculum_envs.procgen_suite.games.fruitbot import FRUITBOT
from curriculum_envs.procgen_suite.hooks import StepHook, StepOutcome
from curriculum_envs.procgen_suite.terminal import COMPLETION_BONUS, TerminalReward

__all__ = [
    "MAX_HEALTH",
    "split_fruitbot_reward",
    "next_health",
    "paint_health",
    "FruitBotHealth",
    "FRUITBOT_TERMINAL",
    "make_fruitbot_terminal",
]

MAX_HEALTH = 3
_FRUIT, _BAD, _PRESENT = 1, -4, 10
_ALIVE, _LOST = np.array([230, 40, 40], dtype=np.uint8), np.array([60, 60, 60], dtype=np.uint8)


def split_fruitbot_reward(reward: float, complete: bool) -> tuple[int, int]:
    """(fruit, bad items) eaten in a step that paid ``reward`` (``complete``: the level ended won)."""
    r = int(round(float(reward)))
    if abs(float(reward) - r) > 1e-4:
        raise ValueError(f"FruitBot pays whole numbers, got {reward}")
    best = None
    for presents in (1, 2) if complete else (0,):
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
    return _paint_into(np.array(frame, copy=True), health)


def _paint_into(frame: np.ndarray, health: int) -> np.ndarray:
    scale = max(frame.shape[0] // 64, 1)
    size, gap = 4 * scale, scale
    for k in range(MAX_HEALTH):  # pip 0 is the rightmost
        x1 = frame.shape[1] - gap - k * (size + gap)
        frame[gap : gap + size, x1 - size : x1] = _ALIVE if k < health else _LOST
    return frame


class FruitBotHealth(StepHook):
    """FruitBot-T's health system for ``num_slots`` slots (one env's hook, see the module doc)."""

    def __init__(self, num_slots: int, distribution_mode: str, **procgen_options: Any) -> None:
        super().__init__(num_slots, distribution_mode, **procgen_options)
        self.health = np.full(self.num_slots, MAX_HEALTH, dtype=np.int64)
        self.depleted = np.zeros(self.num_slots, dtype=bool)

    def start(self, slot: int, measured_task: np.ndarray, state: bytes) -> None:
        """A new episode in ``slot``: full health."""
        self.health[slot] = MAX_HEALTH
        self.depleted[slot] = False

    def after_step(self, env: Any, outcome: StepOutcome) -> None:
        """Update health from what each slot ate this step and end the episodes whose health ran out."""
        self.depleted[:] = False
        for i in np.flatnonzero(outcome.reward):  # only steps that ate something change health
            fruit, bad = split_fruitbot_reward(outcome.reward[i], bool(outcome.complete[i]))
            self.health[i] = next_health(int(self.health[i]), fruit=fruit, bad=bad)
            if self.health[i] == 0 and not outcome.done[i]:
                outcome.end(int(i))  # Procgen's level keeps running: the env starts the next one
                self.depleted[i] = True

    def info(self) -> dict[str, np.ndarray]:
        """``health`` and ``health_depleted`` per slot, for the step's info."""
        return {"health": self.health.copy(), "health_depleted": self.depleted.copy()}

    def paint(self, frames: np.ndarray, slots: np.ndarray) -> None:
        """Draw the health pips into the top-right corner of each frame."""
        alive_of = self.health[slots]
        scale = max(frames.shape[1] // 64, 1)
        size, gap = 4 * scale, scale
        for k in range(MAX_HEALTH):  # pip 0 is the rightmost; as paint_health, for all slots at once
            x1 = frames.shape[2] - gap - k * (size + gap)
            frames[:, gap : gap + size, x1 - size : x1] = np.where((k < alive_of)[:, None, None, None], _ALIVE, _LOST)


FRUITBOT_TERMINAL = dataclasses.replace(
    FRUITBOT,
    name="FruitBotTerminal",
    step_hook=FruitBotHealth,
    description="FruitBot-T (App. E.2): FruitBot with 3 health points (fruit +1 up to 3, bad food −1, the episode ends at 0)",
)
"""FruitBot's GameSpec with the health hook; the "-T" ids pair it with terminal-reward mode."""


def make_fruitbot_terminal(completion_bonus: float = COMPLETION_BONUS, **kwargs: Any) -> gym.Env:
    """Entry point of ``ParametricFruitBotTerminal-v0``: the health game paying only the bonus."""
    from curriculum_envs.procgen_suite.single import ParametricProcgenEnv

    return TerminalReward(ParametricProcgenEnv(FRUITBOT_TERMINAL, **kwargs), completion_bonus)
