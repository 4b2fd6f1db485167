"""Dodgeball: θ_1 = number of enemies ∈ [3, 6] (easy and hard), Table 5; R_S = 8.

Realization (strategy (a), seed conditioning, exact and full coverage): vanilla draws
``num_enemies = 3 + U{0..3}`` in both modes and spawns that many ENEMY entities, so every θ
occurs. The level seed s names a deterministic stream of Procgen seeds (independent of θ); the
level of (θ, s) is the first of them with θ enemies, an untouched vanilla level (≈ 4 jumps per
level). θ is read back as the number of ENEMY entities of the first state (equal to the stored
``num_enemies``). Rewards: +2 per enemy hit, +10 for leaving through the door once every enemy
is gone, so a level of θ pays at most 2θ + 10.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import condition_candidates, int_space
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["DODGEBALL", "DODGEBALL_TASK_SPACES", "measure_dodgeball", "ENEMY"]

ENEMY = 4
_AXES = [("enemies", 3, 6, "number of enemies")]
DODGEBALL_TASK_SPACES = {mode: int_space("Dodgeball", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of Dodgeball per mode (Table 5): [3, 6] in both; θ_t = 6."""


def measure_dodgeball(state: ProcgenState) -> np.ndarray:
    """θ read back from a level's first state: its ENEMY entities."""
    return np.array([sum(1 for e in state.entities if e.type == ENEMY)], dtype=np.float64)


def _candidates(theta: np.ndarray, level_seed: int, mode: str) -> Iterator[int]:
    return condition_candidates(level_seed, "dodgeball")


DODGEBALL = GameSpec(
    name="Dodgeball",
    game="dodgeball",
    task_spaces=DODGEBALL_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_dodgeball,
    seed_candidates=_candidates,
    description="hit every enemy with balls, then leave by the door; θ = enemies",
)
