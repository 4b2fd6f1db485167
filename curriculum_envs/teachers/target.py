"""Target only (NC, "no curriculum"): every episode plays the target task θ_t.

The paper's lower bound: what an agent learns from the hard task alone.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Teacher, register_teacher

__all__ = ["TargetOnly"]


@register_teacher(aliases=("nc", "no_curriculum", "target_only"))
class TargetOnly(Teacher):
    """Always θ_t."""

    name = "target"

    def __init__(self, space: TaskSpace, *, seed: int | None = None) -> None:
        super().__init__(space, seed=seed)

    def sample(self) -> np.ndarray:
        return self.space.target_task.copy()
