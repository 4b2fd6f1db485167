"""Ninja: θ = (difficulty ∈ [1, 3], sections ∈ [1, 5]) (easy and hard), Table 6; R_S = 8.

Vanilla Ninja draws a difficulty ``dif`` ∈ {1, 2, 3} and ``dif + U{0..dif−1}`` sections (so 6
of the 15 cells of Θ occur). Each section has one or two ledges of random height change and
width, gaps that widen with dif, a bomb with probability (dif − 1)/4 and a ceiling 11 rows above
its highest ledge; the mushroom sits after the last section, fire below everything.

Realization (strategy (c) for every cell, like CoinRun): the course of the vanilla level of
the same seed is wiped and rebuilt with vanilla's section rules for the requested (dif,
sections), from a generator seeded by the level seed; agent, wall theme, background and the
mode's physics (``max_jump``, ``jump_charge_inc``, visibility) stay vanilla. Sections do not
depend on the drawn count, and 5 sections of the widest kind end before vanilla's "no room"
check (x + 15 ≥ 64) could cut a course short, so a rebuilt level is distributed as vanilla
conditioned on (dif, sections) on the 6 vanilla cells, and as the paper's generator with both
values set on the other 9. Not byte-identical to vanilla (the course comes from our stream).

Reading θ back: neither value is stored and the content does not reveal them exactly, so both
come from the level's θ record (:mod:`._common`), returned only if the course is consistent:
the mushroom lies within the widest and narrowest course the section rules allow for
(dif, sections), and there is no bomb at dif = 1 (NaN otherwise). Reward: 10 for the mushroom.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import SPACE, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = [
    "NINJA",
    "NINJA_TASK_SPACES",
    "measure_ninja",
    "intervene_ninja",
    "build_ninja_course",
    "course_length_bounds",
]

GOAL, BOMB, FIRE, WALL_MID = 1, 6, 14, 20
_START_X, _GOAL_THEMES = 5, 6
_BOUNDS = [(1, 3), (1, 5)]
_AXES = [
    ("difficulty", 1, 3, "level difficulty (gaps, height changes, bombs)"),
    ("sections", 1, 5, "number of sections"),
]
NINJA_TASK_SPACES = {mode: int_space("Ninja", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of Ninja per mode (Table 6, the same in both); θ_t = (3, 5)."""


def _rules(dif: int, hard: bool) -> tuple[int, int, int, int]:
    """(min_gap, min ledge width, height step range, max extra gap) of vanilla for dif and mode."""
    min_gap, min_plat_w, inc_dy = dif - 1, 1, 4
    if not hard:
        min_gap, min_plat_w, inc_dy = max(min_gap - 1, 0), 3, 2
    return min_gap, min_plat_w, inc_dy, 1 if dif == 1 else 2


def course_length_bounds(dif: int, sections: int, hard: bool) -> tuple[int, int]:
    """Smallest and largest x advance of a course: per section (edges − 1) + ledge + gap."""
    min_gap, min_plat_w, _, max_gap_inc = _rules(dif, hard)
    return sections * (min_plat_w + min_gap), sections * (1 + min_plat_w + 2 + min_gap + max_gap_inc)


def build_ninja_course(
    rng: np.random.Generator,
    dif: int,
    sections: int,
    *,
    width: int,
    height: int,
    hard: bool,
    max_jump: float,
    gravity: float,
) -> tuple[np.ndarray, tuple[int, int]]:
    """Vanilla's ``generate_coin_to_the_right(difficulty)`` with a given section count.

    Returns (grid [y, x], (goal x, goal y))."""
    grid = np.full((height, width), SPACE, dtype=np.int32)
    grid[0, :] = WALL_MID
    grid[:, 0] = WALL_MID
    grid[:, width - 1] = WALL_MID
    grid[height - 1, :] = WALL_MID

    def ground(x: int, y: int, dx: int, dy: int) -> None:
        if dx > 0 and dy > 0:
            grid[y : y + dy, x : x + dx] = WALL_MID

    randn = lambda n: int(rng.integers(n))  # noqa: E731 - Procgen's randn(n)
    min_gap, min_plat_w, inc_dy, max_gap_inc = _rules(dif, hard)
    bomb_prob = 0.25 * (dif - 1)
    curr_x, curr_y = _START_X, height // 2
    min_y = curr_y
    max_dy = int(max_jump * max_jump / (2 * gravity) - 0.5)
    ground(0, 0, _START_X, curr_y)
    grid[curr_y + 8 : height, 0:_START_X] = WALL_MID
    for _ in range(sections):
        prev_x, prev_y = curr_x, curr_y
        max_y, last_edge_y = -1, -1
        for j in range(randn(2) + 1):
            curr_x, curr_y = prev_x + j, prev_y
            dy = min(randn(inc_dy) + 1 + dif // 3, max_dy)
            if curr_y >= height - 15 or (curr_y >= 5 and rng.random() < 0.4):
                dy = -dy
            curr_y = max(curr_y + dy, 3)
            if abs(curr_y - last_edge_y) <= 1:
                curr_y = last_edge_y + 2
            dx = min_plat_w + randn(3)
            ground(curr_x, curr_y - 1, dx, 1)
            curr_x += dx + min_gap + randn(max_gap_inc + 1)
            max_y, min_y, last_edge_y = max(max_y, curr_y), min(min_y, curr_y), curr_y
        if rng.random() < bomb_prob:
            grid[max_y + 2, randn(curr_x - prev_x + 1) + prev_x] = BOMB
        ceiling = max_y - 1 + 11
        ground(prev_x, ceiling, curr_x - prev_x, height - ceiling)
    goal = (curr_x, curr_y)
    ground(curr_x, curr_y - 1, 1, 1)
    grid[curr_y + 6 : height, curr_x] = WALL_MID
    fire_y = max(min_y - 2, 1)
    ground(_START_X, 0, width - _START_X, fire_y)
    grid[fire_y, _START_X:width] = FIRE
    grid[:, curr_x + 1 : width] = WALL_MID
    return grid, goal


def intervene_ninja(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(difficulty = θ_1, sections = θ_2): rebuild the course of a vanilla Ninja level."""
    dif, sections = int(theta[0]), int(theta[1])
    base = state.base
    rng = np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x4E494E4A, dif, sections])
    grid, (gx, gy) = build_ninja_course(
        rng, dif, sections, width=base.main_width, height=base.main_height, hard=mode == "hard",
        max_jump=base.max_jump, gravity=state.tail.gravity,
    )  # fmt: skip
    state.grid.as_array()[:] = grid
    goal = next(e for e in state.entities if e.type == GOAL).copy()
    goal.x, goal.y, goal.image_theme = gx + 0.5, gy + 0.5, int(rng.integers(_GOAL_THEMES))
    state.entities = [state.agent(), goal]
    record_task(state, (dif, sections), _BOUNDS)


def measure_ninja(state: ProcgenState) -> np.ndarray:
    """(difficulty, sections) from the θ record, checked against the course (NaN if inconsistent)."""
    recorded = recorded_task(state, _BOUNDS)
    if recorded is None:
        return np.array([np.nan, np.nan])
    dif, sections = recorded
    goals = [e for e in state.entities if e.type == GOAL]
    low, high = course_length_bounds(dif, sections, state.header.distribution_mode != 0)
    ok = len(goals) == 1 and low <= int(goals[0].x) - _START_X <= high
    if dif == 1:
        ok &= not bool((state.grid.data == BOMB).any())
    return np.array([dif, sections] if ok else [np.nan, np.nan], dtype=np.float64)


NINJA = GameSpec(
    name="Ninja",
    game="ninja",
    task_spaces=NINJA_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_ninja,
    intervene=intervene_ninja,
    description="jump across the ledges to the mushroom, avoiding bombs and fire; θ = (difficulty, sections)",
)
