"""BigFish: θ_1 = fish to eat to complete the level ∈ [1, 30] (easy and hard), Table 5; R_S = 8.

Realization (strategy (b), exact): vanilla BigFish completes the level when ``fish_eaten``
reaches the constant quota 30, and nothing else reads ``fish_eaten``. do(θ) starts the counter
at ``fish_eaten = 30 − θ`` on the vanilla level of the same seed, so the level completes after
exactly θ fish. θ is read back as ``30 − fish_eaten`` from the level's first state.

Choice where the paper is ambiguous (growth per fish): the agent keeps vanilla's growth
``r_inc = (2 − start_r) / 30`` per fish eaten (start_r = 1 easy, 0.5 hard), i.e. the first θ
fish of every level play exactly as the first θ fish of vanilla, and θ = 30 is the vanilla
level byte for byte. The alternative (growing to full size after θ fish, r_inc ·= 30/θ) would
make small-θ levels easier in a second way; we keep one causal change per axis.
Everything else (fish spawns, sizes, speeds) is vanilla: dynamics are exact, draw for draw.
Rewards: +1 per fish, +10 on completion, so a level of θ pays at most θ + 10.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["BIGFISH", "BIGFISH_TASK_SPACES", "measure_bigfish", "intervene_bigfish", "FISH_QUOTA"]

FISH_QUOTA = 30
"""Vanilla's constant quota (bigfish.cpp ``FISH_QUOTA``)."""

_AXES = [("fish_to_eat", 1, FISH_QUOTA, "number of fish to eat to complete the level")]
BIGFISH_TASK_SPACES = {mode: int_space("BigFish", mode, _AXES, max_episode_steps=6000) for mode in ("easy", "hard")}
"""Θ of BigFish per mode (Table 5): [1, 30] in both; θ_t = 30 (vanilla)."""


def measure_bigfish(state: ProcgenState) -> np.ndarray:
    """θ read back from a level's first state: the fish still needed, 30 − fish_eaten."""
    return np.array([FISH_QUOTA - state.tail.fish_eaten], dtype=np.float64)


def intervene_bigfish(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(fish to eat = θ_1): start the fish counter at 30 − θ_1."""
    state.tail.fish_eaten = FISH_QUOTA - int(theta[0])


BIGFISH = GameSpec(
    name="BigFish",
    game="bigfish",
    task_spaces=BIGFISH_TASK_SPACES,
    max_episode_steps=6000,
    measure=measure_bigfish,
    intervene=intervene_bigfish,
    description="eat smaller fish, avoid bigger ones; θ = fish needed to complete the level",
)
