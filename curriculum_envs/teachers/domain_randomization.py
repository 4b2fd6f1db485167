"""Domain randomization (DR): every episode's task is drawn uniformly from Θ.

The paper's "random curriculum" baseline; also the source of new levels for Robust PLR.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Teacher, register_teacher

__all__ = ["DomainRandomization"]


@register_teacher(aliases=("dr", "random", "uniform"))
class DomainRandomization(Teacher):
    """Uniform tasks over Θ (discrete-uniform on integer axes); learns nothing."""

    name = "domain_randomization"

    def __init__(self, space: TaskSpace, *, seed: int | None = None) -> None:
        super().__init__(space, seed=seed)

    def sample(self) -> np.ndarray:
        return self.space.sample(self.rng)
