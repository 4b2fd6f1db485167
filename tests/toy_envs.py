"""Small real ParametricEnvs for wrapper tests: their returns reveal the task they were played on.

``TaskEchoEnv`` plays an episode whose length depends on the task and the level seed (so parallel
sub-envs finish out of step) and whose return is a known function of the task, so a test can check
that every finished episode was attributed to the task it really played.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from curriculum_envs import Axis, ParametricEnv, TaskSpace

ECHO_SPACE = TaskSpace(
    [Axis("difficulty", 0, 5, kind="int", description="episode return is 10·difficulty")],
    solved_threshold=40.0,
    name="TaskEcho",
)


def echo_return(task: np.ndarray) -> float:
    return 10.0 * float(task[0])


class TaskEchoEnv(ParametricEnv):
    """Reward 10·θ on the last step; length 2 + (θ + level noise) % 5 steps."""

    metadata = {"render_modes": [], "task_space": ECHO_SPACE}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(0.0, 5.0, shape=(1,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self._t = 0
        self._length = 1

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        theta, _ = self.begin_task(seed, options)
        self._t = 0
        self._length = 2 + int(theta[0] + self.np_random.integers(0, 5)) % 5
        return np.array([self._t], dtype=np.float32), self.task_info()

    def step(self, action: Any):
        self._t += 1
        done = self._t >= self._length
        reward = echo_return(self.current_task) if done else 0.0
        return np.array([min(self._t, 5)], dtype=np.float32), reward, done, False, {}


SUCCESS_SPACE = TaskSpace(
    [Axis("rooms", 1, 2, kind="int", description="a 1-room or 2-room task")],
    solved_threshold=0.5,
    name="SuccessLength",
)


class SuccessLengthEnv(ParametricEnv):
    """Episode length depends on success, as in MultiRoom: a solved level ends after 1 step with
    return 1, an unsolved one runs 12 steps and returns 0. Whether a level is solved depends on
    its level seed alone (a third of the levels)."""

    metadata = {"render_modes": [], "task_space": SUCCESS_SPACE}

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(0.0, 12.0, shape=(1,), dtype=np.float32)
        self.action_space = gym.spaces.Discrete(2)
        self._t = 0
        self.solved = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        _, level_seed = self.begin_task(seed, options)
        self._t = 0
        self.solved = level_seed is not None and level_seed % 3 == 0
        return np.array([0.0], dtype=np.float32), self.task_info()

    def step(self, action: Any):
        self._t += 1
        done = self.solved or self._t >= 12
        reward = 1.0 if self.solved else 0.0
        return np.array([self._t], dtype=np.float32), reward, done, False, {}


class NaNReturnEnv(TaskEchoEnv):
    """TaskEchoEnv whose episodes of task 5 return NaN (a broken reward computation)."""

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = super().step(action)
        if terminated and self.current_task[0] == 5:
            reward = float("nan")
        return obs, reward, terminated, truncated, info


def make_echo_slots(num_envs: int = 2, **kwargs: Any):
    """A slot vector env of TaskEchoEnvs (a stand-in for a domain's own batched env)."""
    from curriculum_envs.slots import VectorSlots

    return VectorSlots([TaskEchoEnv] * num_envs, **kwargs)
