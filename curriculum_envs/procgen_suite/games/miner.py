"""Miner: θ = (diamonds ∈ [0, 3] easy / [0, 12] hard, boulders ∈ [0, 20] / [0, 80]), Table 6; R_S = 8.

Vanilla Miner (10×10 easy, 20×20 hard) places exactly 3 / 12 diamonds and 20 / 80 boulders on
random dirt cells, then turns the boulders of the agent's 3×3 neighbourhood back into dirt, so
a vanilla level has all its diamonds and 20 − k (80 − k) boulders, k ≤ 8. Realization
(strategy (b), state editing of the vanilla level of the same seed):

* diamonds (exact): keep θ_1 of the vanilla diamonds, turn the others into dirt;
* boulders (exact count): keep θ_2 of the vanilla boulders (the others become dirt) or, where
  vanilla has fewer than θ_2, add boulders on dirt cells outside the agent's 3×3 neighbourhood
  and off the exit cell and the cell above it (vanilla never starts a boulder there either).

Which ones: every cell has one fixed uniform drawn from (level seed, cell), and the kept /
added items are those with the smallest draws, so levels of one seed are nested across θ (the
boulders of θ_2 = 5 are among those of θ_2 = 6). θ is read back by counting DIAMOND and BOULDER
cells of the first state's grid. Approximate only in one place: at θ_t the few boulders vanilla
removes near the agent are put back elsewhere, so θ_t has exactly 20 / 80 boulders where vanilla
has 20 − k: the target is at most 8 boulders (of 80) harder than vanilla, as the task space asks.
``diamonds_remaining`` keeps vanilla's 0 before the first step (Procgen recounts it every step).
Rewards: +1 per diamond, +10 for reaching the exit once no diamond is left.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["MINER", "MINER_TASK_SPACES", "measure_miner", "intervene_miner", "BOULDER", "DIAMOND", "DIRT", "EXIT"]

BOULDER, DIAMOND, EXIT, DIRT = 1, 2, 6, 9
_MAX = {"easy": (3, 20), "hard": (12, 80)}


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    diamonds, boulders = _MAX[mode]
    return [("diamonds", 0, diamonds, "number of diamonds to collect"), ("boulders", 0, boulders, "number of boulders")]


MINER_TASK_SPACES = {mode: int_space("Miner", mode, _axes(mode)) for mode in ("easy", "hard")}
"""Θ of Miner per mode (Table 6); θ_t = (3, 20) easy, (12, 80) hard."""


def measure_miner(state: ProcgenState) -> np.ndarray:
    """θ read back from the grid of a level's first state: DIAMOND and BOULDER cells."""
    data = state.grid.data
    return np.array([np.count_nonzero(data == DIAMOND), np.count_nonzero(data == BOULDER)], dtype=np.float64)


def _cell_draws(level_seed: int, size: int) -> np.ndarray:
    """One fixed uniform per grid cell, from the level seed alone (nested choices across θ)."""
    return np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x4D494E52]).random(size)


def intervene_miner(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(diamonds = θ_1, boulders = θ_2) on a vanilla Miner level, in place."""
    diamonds, boulders = int(theta[0]), int(theta[1])
    grid, width = state.grid, state.grid.w
    data = grid.data
    u = _cell_draws(level_seed, data.size)

    def keep_smallest(cells: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        order = cells[np.argsort(u[cells], kind="stable")]
        return order[:k], order[k:]

    _, dropped = keep_smallest(np.flatnonzero(data == DIAMOND), diamonds)
    data[dropped] = DIRT
    boulder_cells = np.flatnonzero(data == BOULDER)
    if boulder_cells.size >= boulders:
        _, dropped = keep_smallest(boulder_cells, boulders)
        data[dropped] = DIRT
    else:
        agent = state.agent()
        ax, ay = int(agent.x), int(agent.y)
        banned = np.zeros(data.size, dtype=bool)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                x, y = ax + dx, ay + dy
                if 0 <= x < width and 0 <= y < grid.h:
                    banned[x + y * width] = True
        for exit_ in state.entities_of_type(EXIT):
            cell = int(exit_.x) + int(exit_.y) * width
            banned[cell] = True
            if cell + width < data.size:
                banned[cell + width] = True
        candidates = np.flatnonzero((data == DIRT) & ~banned)
        added, _ = keep_smallest(candidates, boulders - boulder_cells.size)
        if added.size < boulders - boulder_cells.size:  # pragma: no cover - a level has ≥ 60 dirt cells
            raise ValueError(f"Miner: no room for {boulders} boulders on level seed {level_seed}")
        data[added] = BOULDER


MINER = GameSpec(
    name="Miner",
    game="miner",
    task_spaces=MINER_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_miner,
    intervene=intervene_miner,
    description="dig for the diamonds, dodge the falling boulders, reach the exit; θ = (diamonds, boulders)",
)
