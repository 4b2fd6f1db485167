"""CoinRun: θ = (difficulty ∈ [1, 3], sections ∈ [1, 5]) (easy and hard), Table 6; R_S = 8.

Vanilla CoinRun draws a difficulty ``dif`` ∈ {1, 2, 3} and ``dif + U{0..dif−1}`` sections, so
only 6 of the 15 cells of Θ occur (1·1; 2·2-3; 3·3-5). Each section is a block of ground of
random width and height change (both ranges grow with dif), either with a pit (lava, saws or
walking enemies, by one level-wide danger type; sometimes a step inside) or with a saw
(probability 2·dif/10), a walking enemy (dif/10, hard mode only) and crate piles on top;
enemy barriers bound the sections and the coin sits after the last one.

Realization (strategy (c) for every cell, so all 15 cells are treated alike): the course of the
vanilla level of the same seed is wiped and rebuilt with vanilla's section rules for the
requested difficulty and number of sections, from a generator seeded by the level seed; the
agent, its theme, the ground theme, the background and the physics stay vanilla. Since
vanilla's sections depend on dif but not on the drawn count (and 5 sections of the widest kind
end at x ≤ 50, before vanilla's "no room" check at x + 15 ≥ 64 could ever cut a course short),
a rebuilt level is distributed as a vanilla level conditioned on (dif, sections) on the 6
vanilla cells, and as the paper's generator with those two values set on the other 9. Not
byte-identical to vanilla anywhere (the course comes from our stream, not Procgen's).

Reading θ back: neither value is stored by Procgen and the content does not reveal them
exactly (sections can share a height, pits split one), so both come from the level's θ record
(:mod:`._common`), returned only if the course is consistent with them: the coin sits
between sections·(3 + ⌊dif/3⌋) and sections·(2·dif + 2 + ⌊dif/3⌋) columns after the start, and
a walking enemy outside a pit only appears in hard mode (NaN otherwise). Reward: 10 for the coin.
"""

from __future__ import annotations

import numpy as np

from curriculum_envs.procgen_suite.codec import SPACE, Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = ["COINRUN", "COINRUN_TASK_SPACES", "measure_coinrun", "intervene_coinrun", "build_course"]

GOAL, SAW, ENEMY, ENEMY1, WALL_MID, WALL_TOP, LAVA_MID, LAVA_TOP, ENEMY_BARRIER, CRATE = (
    1,
    2,
    5,
    6,
    15,
    16,
    17,
    18,
    19,
    20,
)
_START_X, _ENEMY_THEMES, _CRATE_THEMES = 5, 9, 4
_BOUNDS = [(1, 3), (1, 5)]
_AXES = [
    ("difficulty", 1, 3, "level difficulty (section size, pits, saws, enemies)"),
    ("sections", 1, 5, "number of sections"),
]
COINRUN_TASK_SPACES = {mode: int_space("CoinRun", mode, _AXES) for mode in ("easy", "hard")}
"""Θ of CoinRun per mode (Table 6, the same in both); θ_t = (3, 5)."""


def _entity(x: float, y: float, vx: float, kind: int, image: int, theme: int, *, smart: int = 0, z: int = 0) -> Entity:
    # Procgen's Entity(x, y, vx, vy, r=.5, type) constructor defaults, as in vanilla CoinRun states.
    return Entity(
        x, y, vx, 0.0, 0.5, 0.5, kind, image, theme, z, 0, 0, 0.0, 0.0, 0.0, 0, -1, -1, 0, -1, 0,
        1.0, smart, 0, 1, 1.0, 1.0, -100.0, 1.0, 1.0, 0.0,
    )  # fmt: skip


class _Course:
    """The grid and entities of one course being built (coinrun.cpp's helpers, on numpy)."""

    def __init__(self, width: int, height: int) -> None:
        self.grid = np.full((height, width), SPACE, dtype=np.int32)  # [y, x]
        self.grid[0, :] = WALL_TOP
        self.grid[:, 0] = WALL_MID
        self.grid[:, width - 1] = WALL_MID
        self.grid[height - 1, :] = WALL_MID
        self.entities: list[Entity] = []

    def block(self, x: int, y: int, dx: int, dy: int, fill: int, top: int) -> None:
        if dx <= 0 or dy <= 0:
            return
        self.grid[y : y + dy - 1, x : x + dx] = fill
        self.grid[y + dy - 1, x : x + dx] = top


def build_course(
    rng: np.random.Generator,
    dif: int,
    sections: int,
    *,
    width: int,
    height: int,
    hard: bool,
    max_jump: float,
    gravity: float,
    maxspeed: float,
) -> _Course:
    """Vanilla's ``generate_coin_to_the_right`` for a given difficulty and section count."""
    course = _Course(width, height)
    randn = lambda n: int(rng.integers(n))  # noqa: E731 - Procgen's randn(n)
    max_dy = int(max_jump * max_jump / (2 * gravity) - 0.5)
    max_dx = int(maxspeed * 2 * max_jump / gravity - 0.5)
    curr_x, curr_y = _START_X, 1
    danger = randn(3)
    ground = lambda x, y, dx, dy: course.block(x, y, dx, dy, WALL_MID, WALL_TOP)  # noqa: E731
    for _ in range(sections):
        dy = min(randn(4) + 1 + dif // 3, max_dy)
        if curr_y >= 20 or (curr_y >= 5 and randn(2) == 1):
            dy = -dy
        dx = randn(2 * dif) + 3 + dif // 3
        curr_y = max(curr_y + dy, 1)
        if dx > 7 and curr_y > 3 and randn(20) >= dif:  # a pit
            x1, x2 = randn(3) + 1, randn(3) + 1
            pit = dx - x1 - x2
            if pit > max_dx:
                pit, x2 = max_dx, dx - x1 - max_dx
            ground(curr_x, 0, x1, curr_y)
            ground(curr_x + dx - x2, 0, x2, curr_y)
            lava = randn(curr_y - 3) + 1
            if danger == 0:
                course.block(curr_x + x1, 1, pit, lava, LAVA_MID, LAVA_TOP)
            for i in range(pit if danger else 0):
                x = curr_x + x1 + i
                if danger == 1:
                    course.entities.append(_entity(x + 0.5, 1.5, 0.0, SAW, SAW, 0))
                else:
                    vx = 0.15 * (randn(2) * 2 - 1)
                    course.entities.append(_entity(x + 0.5, 1.5, vx, ENEMY, ENEMY1, randn(_ENEMY_THEMES), smart=1, z=1))
            if pit > 4:
                if pit == 5:
                    x3, w1 = 1 + randn(2), 1 + randn(2)
                elif pit == 6:
                    x3, w1 = 2 + randn(2), 1 + randn(2)
                else:
                    x3 = 2 + randn(2)
                    w1 = pit - x3 - (2 + randn(2))
                ground(curr_x + x1 + x3, curr_y - 1, w1, 1)
        else:
            ground(curr_x, 0, dx, curr_y)
            ob1 = ob2 = -1
            if randn(10) < 2 * dif and dx > 3:
                ob1 = curr_x + randn(dx - 2) + 1
                course.entities.append(_entity(ob1 + 0.5, curr_y + 0.5, 0.0, SAW, SAW, 0))
            if randn(10) < dif and dx > 3 and max_dx >= 4 and hard:
                ob2 = curr_x + randn(dx - 2) + 1
                vx = 0.15 * (randn(2) * 2 - 1)
                course.entities.append(
                    _entity(ob2 + 0.5, curr_y + 0.5, vx, ENEMY, ENEMY1, randn(_ENEMY_THEMES), smart=1, z=1)
                )
            for _ in range(2):
                crate_x = curr_x + randn(dx - 2) + 1
                if randn(2) == 1 and crate_x not in (ob1, ob2):
                    for j in range(randn(3) + 1):
                        course.entities.append(
                            _entity(crate_x + 0.5, curr_y + j + 0.5, 0.0, CRATE, CRATE, randn(_CRATE_THEMES))
                        )
        if course.grid[curr_y, curr_x - 1] not in (WALL_MID, WALL_TOP):
            course.grid[curr_y, curr_x - 1] = ENEMY_BARRIER
        curr_x += dx
        course.grid[curr_y, curr_x] = ENEMY_BARRIER
    course.grid[curr_y, curr_x] = GOAL
    ground(curr_x, 0, 1, curr_y)
    course.grid[:, curr_x + 1 : width] = WALL_MID
    return course


def intervene_coinrun(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(difficulty = θ_1, sections = θ_2): rebuild the course of a vanilla CoinRun level."""
    dif, sections = int(theta[0]), int(theta[1])
    base = state.base
    rng = np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x434F494E, dif, sections])
    course = build_course(
        rng, dif, sections, width=base.main_width, height=base.main_height, hard=mode == "hard",
        max_jump=base.max_jump, gravity=state.tail.gravity, maxspeed=base.maxspeed,
    )  # fmt: skip
    state.grid.as_array()[:] = course.grid
    state.entities = [state.agent(), *course.entities]
    record_task(state, (dif, sections), _BOUNDS)


def measure_coinrun(state: ProcgenState) -> np.ndarray:
    """(difficulty, sections) from the θ record, checked against the course (NaN if inconsistent)."""
    recorded = recorded_task(state, _BOUNDS)
    if recorded is None:
        return np.array([np.nan, np.nan])
    dif, sections = recorded
    goals = np.argwhere(state.grid.as_array() == GOAL)
    ok = len(goals) == 1
    if ok:
        length = int(goals[0][1]) - _START_X
        ok = sections * (3 + dif // 3) <= length <= sections * (2 * dif + 2 + dif // 3)
    if state.header.distribution_mode == 0:  # easy: walking enemies only inside pits (at y = 1.5)
        ok &= all(e.y == 1.5 for e in state.entities if e.type == ENEMY)
    return np.array([dif, sections] if ok else [np.nan, np.nan], dtype=np.float64)


COINRUN = GameSpec(
    name="CoinRun",
    game="coinrun",
    task_spaces=COINRUN_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_coinrun,
    intervene=intervene_coinrun,
    description="run right over pits, saws and enemies to the coin; θ = (difficulty, sections)",
)
