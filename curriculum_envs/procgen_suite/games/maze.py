"""Maze: θ_1 = maze size ∈ [0, 6] (easy) / [0, 11] (hard), Table 5, realized by seed conditioning.

Vanilla Maze draws ``maze_dim = 2·U{0 … (world_dim − 1)/2 − 1} + 3`` (world 15 in easy, 25 in
hard) and stores it in the state, so θ = (maze_dim − 3)/2 is read straight back and every θ
occurs: the level seed s names a deterministic stream of Procgen seeds, and the level of (θ, s)
is the first of them whose maze has size θ. The level is then an untouched vanilla level.

A cheap predictor skips most candidates without a jump: ``maze_dim`` is the third draw of
Procgen's ``std::mt19937`` seeded with the level seed (after the background's ``bg_pct_x`` and
``background_index``), and numpy's legacy ``RandomState(seed)`` seeds the same generator the same
way. The prediction is only a filter: the size is always measured from the jumped state.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from curriculum_envs.procgen_suite.codec import ProcgenState
from curriculum_envs.procgen_suite.games._common import teacher_defaults
from curriculum_envs.procgen_suite.levels import GameSpec, splitmix_seeds
from curriculum_envs.spaces import Axis, TaskSpace

__all__ = ["MAZE", "MAZE_TASK_SPACES", "measure_maze"]

_WORLD_DIM = {"easy": 15, "hard": 25}
_MAZE_SIZE_DRAW = 2  # index of the mt19937 output that picks the maze size
_MAX_EPISODE_STEPS = 500  # Procgen's Maze timeout (Table 4)


def _space(mode: str, high: int) -> TaskSpace:
    return TaskSpace(
        [Axis("maze_size", 0, high, kind="int", description="size of the maze: maze_dim = 2·θ + 3 cells")],
        solved_threshold=8.0,
        name=f"Maze-{mode}",
        teacher_defaults=teacher_defaults(_MAX_EPISODE_STEPS),
    )


MAZE_TASK_SPACES = {"easy": _space("easy", 6), "hard": _space("hard", 11)}
"""Θ of Maze per distribution mode (Table 5); reward 10 on reaching the cheese."""


def measure_maze(state: ProcgenState) -> np.ndarray:
    """θ read back from a Maze state: (maze_dim − 3) / 2."""
    return np.array([(state.tail.maze_dim - 3) // 2], dtype=np.float64)


def _candidates(theta: np.ndarray, level_seed: int, mode: str) -> Iterator[int]:
    return splitmix_seeds(level_seed, 0x4D415A45)  # "MAZE": the stream does not depend on θ


_MT = np.random.MT19937(0)  # re-seeded per call: numpy's legacy seeding is std::mt19937(seed)


def _predict(procgen_seed: int, theta: np.ndarray, mode: str) -> bool:
    # One reused MT19937: building a RandomState per candidate costs ~40× more (it draws OS
    # entropy before the legacy seeding replaces it).
    _MT._legacy_seeding(int(procgen_seed))
    draw = int(_MT.random_raw(_MAZE_SIZE_DRAW + 1)[_MAZE_SIZE_DRAW])
    return draw % ((_WORLD_DIM[mode] - 1) // 2) == int(theta[0])


MAZE = GameSpec(
    name="Maze",
    game="maze",
    task_spaces=MAZE_TASK_SPACES,
    max_episode_steps=_MAX_EPISODE_STEPS,
    measure=measure_maze,
    seed_candidates=_candidates,
    predict=_predict,
    description="find the cheese; θ = maze size",
)
