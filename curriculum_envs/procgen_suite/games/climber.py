"""Climber: θ = (platforms ∈ [1, 10], enemy probability in % ∈ [0, 20] easy / [0, 50] hard),
Table 6; R_S = 8.

Vanilla Climber draws a difficulty d ∈ {0, 1, 2} and U{d² + 1 .. (d + 1)² + 1} platforms, then
builds them bottom-up as a Markov chain: from the current x (on the platform below; the floor
at first) it may put an enemy there (with probability 20 % easy / 50 % hard, if x is 3 cells
off the walls), climbs U{3..5} rows, lays a platform of U{2..11} cells in a random direction
(towards the middle near a wall), puts a coin on one of its cells with probability 1/2 (always
on the last platform), and moves to a random cell of it. Realization (strategies (b) + (c)),
editing the vanilla level of the same seed:

* θ_1 platforms (exact; exact in distribution): with at least θ_1 vanilla platforms, the first
  θ_1 are kept (higher rows, their coins and enemies removed) and the new top platform gets its
  forced coin if it had none (on a uniform cell of it). With fewer, the chain is continued with
  vanilla's own rules from a uniform cell of the last platform, and the old top platform's
  forced coin is kept with probability 1/2, as for any platform below the top. Since the chain
  does not depend on the drawn count, the result is distributed as a vanilla level with θ_1
  platforms.
* θ_2 enemy probability (exact thinning): each vanilla enemy is kept iff its fixed uniform
  v < θ_2 / (100 · p_vanilla); on continued platforms an enemy spot gets an enemy iff u < θ_2/100.
  θ_2 = 20 (easy) / 50 (hard) keeps every vanilla enemy, θ_2 = 0 has none.

Fixed uniforms come from (Procgen seed, platform index, purpose), so the levels of one seed are
nested along both axes. ``coin_quota`` is set to the coins left; (10, vanilla %) on a seed with
10 vanilla platforms is the vanilla level.

Reading θ back: θ_1 = number of rows above the floor holding platform tops (exact; equals
vanilla's drawn count on all vanilla levels checked). θ_2 is a probability, so it is kept in the
level's θ record (:mod:`._common`) and returned only if every enemy left passes its uniform's
test for θ_2 (NaN otherwise). Rewards: +1 per coin, +10 when every coin is collected.
"""

from __future__ import annotations

import math

import numpy as np

from curriculum_envs.procgen_suite.codec import SPACE, Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = [
    "CLIMBER",
    "CLIMBER_TASK_SPACES",
    "measure_climber",
    "intervene_climber",
    "platform_rows",
    "COIN",
    "ENEMY",
    "WALL_TOP",
]

COIN, ENEMY, ENEMY1, WALL_TOP = 1, 5, 6, 16
_MAX_PLATFORMS = 10
_MARGIN_X = 3
_VANILLA_PERCENT = {"easy": 20, "hard": 50}
_ENEMY_RY = 0.3636363744735718  # match_aspect_ratio of the ENEMY1 asset with rx = 0.5
_PURPOSE = {
    "enemy": 1, "coin_keep": 2, "coin_cell": 3, "next_x": 4, "dy": 5, "enemy_dy": 6, "enemy_dir": 7,
    "length": 8, "dir": 9, "coin": 10,
}  # fmt: skip


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    return [
        ("platforms", 1, _MAX_PLATFORMS, "number of platforms to climb"),
        ("enemy_percent", 0, _VANILLA_PERCENT[mode], "probability (%) of an enemy at each platform start"),
    ]


CLIMBER_TASK_SPACES = {mode: int_space("Climber", mode, _axes(mode)) for mode in ("easy", "hard")}
"""Θ of Climber per mode (Table 6); θ_t = (10, 20) easy, (10, 50) hard."""


class _Draws:
    """Fixed uniforms of one level: u(purpose, platform index) from the Procgen seed alone."""

    def __init__(self, procgen_seed: int) -> None:
        self.seed = int(procgen_seed)

    def __call__(self, purpose: str, index: int) -> float:
        return float(np.random.default_rng([self.seed, 0x434C4D42, _PURPOSE[purpose], index]).random())

    def choice(self, purpose: str, index: int, items: list[int]) -> int:
        return items[min(int(self(purpose, index) * len(items)), len(items) - 1)]


def platform_rows(state: ProcgenState) -> list[tuple[int, list[int]]]:
    """The platforms bottom-up: (row, x cells) of each row above the floor with platform tops."""
    rows = state.grid.as_array()
    return [
        (y, np.flatnonzero(rows[y] == WALL_TOP).tolist())
        for y in range(1, rows.shape[0])
        if (rows[y] == WALL_TOP).any()
    ]


def _enemy_platform(entity: Entity, rows: list[int]) -> int:
    """Index of the platform an enemy belongs to: it stands 2-3 rows above the one below it."""
    return sum(1 for y in rows if y <= math.floor(entity.y) - 2)


def _coin_platform(entity: Entity, rows: list[int]) -> int:
    return rows.index(math.floor(entity.y) - 1)


def _enemy(x: float, y: float, vx: float) -> Entity:
    # Field values of a vanilla climber enemy (add_entity + match_aspect_ratio + smart_step).
    return Entity(
        x, y, vx, 0.0, 0.5, _ENEMY_RY, ENEMY, ENEMY1, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0, -1, -1, 0, -1, 0,
        1.0, 1, 0, 1, 1.0, 1.0, -100.0, 1.0, 1.0, x,
    )  # fmt: skip


def intervene_climber(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(platforms = θ_1, enemy probability = θ_2 %) on a vanilla Climber level, in place."""
    target, percent = int(theta[0]), int(theta[1])
    width = state.grid.w
    grid = state.grid.as_array()
    u = _Draws(state.header.current_level_seed)
    platforms = platform_rows(state)
    rows = [y for y, _ in platforms]
    vanilla = len(platforms)
    ratio = percent / _VANILLA_PERCENT[mode]
    coin_template = next(e for e in state.entities if e.type == COIN).copy()

    kept: list[Entity] = []
    coins_on: set[int] = set()
    for entity in state.entities:
        if entity.type == ENEMY:
            index = _enemy_platform(entity, rows)
            if index >= target or not u("enemy", index) < ratio:
                continue
        elif entity.type == COIN:
            index = _coin_platform(entity, rows)
            if index >= target:
                continue
            if index == vanilla - 1 and target > vanilla and not u("coin_keep", index) < 0.5:
                continue  # the old top's forced coin becomes an ordinary 1/2 coin
            coins_on.add(index)
        kept.append(entity)

    def coin_at(x: int, y: int) -> Entity:
        coin = coin_template.copy()
        coin.x, coin.y = x + 0.5, y + 1.5
        return coin

    if target <= vanilla:
        for y, cells in platforms[target:]:
            grid[y, cells] = SPACE
        top_y, top_cells = platforms[target - 1]
        if target - 1 not in coins_on:
            kept.append(coin_at(u.choice("coin_cell", target - 1, top_cells), top_y))
    else:  # continue vanilla's chain from a uniform cell of the top platform
        curr_y, cells = platforms[-1]
        curr_x = u.choice("next_x", vanilla - 1, cells)
        for i in range(vanilla, target):
            if _MARGIN_X <= curr_x <= width - _MARGIN_X and u("enemy", i) < percent / 100:
                dy = 2 + int(u("enemy_dy", i) < 0.5)
                kept.append(_enemy(curr_x + 0.5, curr_y + dy + 0.5, 0.15 if u("enemy_dir", i) < 0.5 else -0.15))
            curr_y += 3 + min(int(u("dy", i) * 3), 2)
            length = 2 + min(int(u("length", i) * 10), 9)
            vx = 1 if u("dir", i) < 0.5 else -1
            if curr_x < _MARGIN_X:
                vx = 1
            if curr_x > width - _MARGIN_X:
                vx = -1
            cells = []
            for j in range(length):
                nx = curr_x + (j + 1) * vx
                if nx <= 0 or nx >= width - 1:
                    break
                cells.append(nx)
            grid[curr_y, cells] = WALL_TOP
            if u("coin", i) < 0.5 or i == target - 1:
                kept.append(coin_at(u.choice("coin_cell", i, cells), curr_y))
            curr_x = u.choice("next_x", i, cells)
    state.entities = kept
    state.tail.coin_quota = sum(1 for e in kept if e.type == COIN)
    state.tail.coins_collected = 0
    record_task(state, (percent,), [(0, _VANILLA_PERCENT[mode])])


def measure_climber(state: ProcgenState) -> np.ndarray:
    """θ_1 from the platform rows; θ_2 from the level's record, checked against its enemies."""
    platforms = platform_rows(state)
    mode = "easy" if state.header.distribution_mode == 0 else "hard"
    bound = [(0, _VANILLA_PERCENT[mode])]
    recorded = recorded_task(state, bound)
    if recorded is None:
        return np.array([len(platforms), _VANILLA_PERCENT[mode]], dtype=np.float64)
    percent = recorded[0]
    rows = [y for y, _ in platforms]
    u = _Draws(state.header.current_level_seed)
    ok = True
    for entity in state.entities:
        if entity.type == ENEMY:
            index = _enemy_platform(entity, rows)
            ok &= u("enemy", index) * _VANILLA_PERCENT[mode] < percent or u("enemy", index) * 100 < percent
    return np.array([len(platforms), percent if ok else np.nan], dtype=np.float64)


CLIMBER = GameSpec(
    name="Climber",
    game="climber",
    task_spaces=CLIMBER_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_climber,
    intervene=intervene_climber,
    description="climb the platforms collecting every coin, avoiding enemies; θ = (platforms, enemy probability %)",
)
