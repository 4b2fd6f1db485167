"""Chaser: θ_1 = number of enemies ∈ [0, 3] (easy and hard), Table 5; R_S = 8.

Realization (strategy (b), exact): vanilla Chaser always has ``total_enemies = 3``: it spawns 3
enemy eggs on random free cells at reset and, every step, lays a new egg whenever fewer than
``total_enemies`` eggs and enemies are alive (so eaten enemies come back). do(θ) keeps the first
θ eggs of the vanilla level of the same seed (in spawn order, so levels are nested across θ) and
sets ``total_enemies = θ``; the respawn rule then keeps θ enemies for the whole episode.
Vanilla already puts an orb under every egg (the orb grid is filled after the eggs' cells are
chosen, and ``total_orbs`` counts them), so the maze, the orbs, ``total_orbs`` and the agent are
unchanged: θ = 3 is the vanilla level byte for byte. θ is read back as the number of ENEMY_EGG
entities of the first state, which must equal ``total_enemies`` (NaN otherwise).
Rewards: +0.04 per orb (small or large), +10 when the last small orb is eaten (``ORB_REWARD`` in chaser.cpp).
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["CHASER", "CHASER_TASK_SPACES", "measure_chaser", "intervene_chaser", "ENEMY_EGG", "ENEMY"]

ENEMY_EGG = 4
ENEMY = 6
_AXES = [("enemies", 0, 3, "number of enemies (kept alive by respawning eggs)")]
CHASER_TASK_SPACES = {mode: int_space("Chaser", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of Chaser per mode (Table 5): [0, 3] in both; θ_t = 3 (vanilla)."""


def measure_chaser(state: ProcgenState) -> np.ndarray:
    """θ read back from a level's first state: its eggs (NaN if they disagree with total_enemies)."""
    eggs = sum(1 for e in state.entities if e.type in (ENEMY_EGG, ENEMY))  # a first state holds eggs only
    return np.array([eggs if eggs == state.tail.total_enemies else np.nan], dtype=np.float64)


def intervene_chaser(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(enemies = θ_1): keep the first θ_1 eggs, total_enemies = θ_1."""
    keep = int(theta[0])
    if keep > state.tail.total_enemies:  # pragma: no cover - vanilla always has 3
        raise ValueError(f"Chaser: θ = {keep} enemies but the vanilla level has {state.tail.total_enemies}")
    kept, eggs = [], 0
    for entity in state.entities:
        if entity.type == ENEMY_EGG:
            eggs += 1
            if eggs > keep:
                continue
        kept.append(entity)
    state.entities = kept
    state.tail.total_enemies = keep


CHASER = GameSpec(
    name="Chaser",
    game="chaser",
    task_spaces=CHASER_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_chaser,
    intervene=intervene_chaser,
    description="eat every orb of the maze while avoiding the enemies; θ = enemies",
)
