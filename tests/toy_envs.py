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
