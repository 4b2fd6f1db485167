"""Leaper: θ = (road lanes, water lanes), each [0, 3] (easy) / [0, 5] (hard), Table 6; R_S = 8.

Vanilla Leaper draws one difficulty d and makes d road and d water lanes (easy; in hard one of
them gets an extra lane with probability 1/4 each), so most cells of Θ never occur. do(θ) is
realized by editing a vanilla level (strategies (b) + (c) of the notes):

1. the base: level seed s is built on the first Procgen seed of its own stream whose vanilla
   level has **no lanes** (:func:`base_seed_leaper`; ≈ 1 in 4 seeds in easy, 1 in 10 in hard,
   found without a jump by reading Procgen's ``std::mt19937`` draws, as Maze's size is). Most of
   a vanilla reset is the pre-warm of its lanes (360 rounds of spawning and moving cars and logs:
   ≈ 0.8 ms of Procgen's CPU with three lanes of each kind, ≈ 0.2 ms with none), and the edit
   redraws lanes anyway, so no level start pays for lanes it throws away. The base's layout is
   kept: start row, the extra spaces of hard mode (``bottom_road_y`` and the gap between road
   and water), the agent, the background;
2. road lanes: the first min(θ_1, vanilla) lanes keep their speed and cars; lanes above that
   are new, with a speed drawn as vanilla does (uniform magnitude in the mode's range, random
   sign) and cars placed by replaying vanilla's pre-warm (spawn with probability |v|/6 at the
   lane's edge unless it would overlap the last car, move every step) for that lane alone;
3. water lanes: the same with logs (probability |v|/2), shifted up with the new road count;
   new lanes continue vanilla's alternating directions;
4. the grid rows, ``bottom_water_y``, ``goal_y`` and the finish line follow the new counts.

New content comes from one counter-based stream per new lane, keyed by (s, kind, lane index), so (θ, s)
always gives the same level and the levels of one seed are nested across θ. The edit itself
works on any vanilla level (a base with lanes keeps its first min(θ, vanilla) lanes): the base
rule only decides which vanilla level a level seed starts from. As the paper says
(App. D.2), the intervention also changes the placement of cars and logs on new lanes: the
realization is right in distribution, not draw for draw. After the edit Procgen keeps drawing
from its own stream, which now serves the new lane counts.
"""

from __future__ import annotations

import math

import numpy as np

from curriculum_envs.procgen_suite.codec import SPACE, Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import condition_candidates, teacher_defaults
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.procgen_suite.levels import GameSpec
from curriculum_envs.spaces import Axis, TaskSpace

__all__ = [
    "LEAPER", "LEAPER_TASK_SPACES", "measure_leaper", "intervene_leaper", "base_seed_leaper", "vanilla_lane_counts",
    "LOG", "ROAD", "WATER", "CAR", "FINISH_LINE",
]  # fmt: skip

LOG, ROAD, WATER, CAR, FINISH_LINE = 1, 2, 3, 4, 5
_CAR_RX, _CAR_RY, _CAR_SPAWN_R = 0.5, 0.25, 0.25  # Entity(x, y, v, 0, 2·MONSTER_RADIUS, MONSTER_RADIUS)
_LOG_R = 0.45
_CAR_THEMES = 5
_PI = float(np.float32(math.pi))
# (min car, max car, min log, max log) speeds per mode, as vanilla draws them.
_MAX_EPISODE_STEPS = 500  # Procgen's Leaper timeout (Table 4)
_SPEEDS = {"easy": (0.03, 0.12, 0.025, 0.075), "hard": (0.05, 0.2, 0.05, 0.1)}


def _space(mode: str, high: int) -> TaskSpace:
    return TaskSpace(
        [
            Axis("road_lanes", 0, high, kind="int", description="number of road lanes"),
            Axis("water_lanes", 0, high, kind="int", description="number of water lanes"),
        ],
        solved_threshold=8.0,
        name=f"Leaper-{mode}",
        teacher_defaults=teacher_defaults(_MAX_EPISODE_STEPS),  # Table 2's Leaper column
    )


LEAPER_TASK_SPACES = {"easy": _space("easy", 3), "hard": _space("hard", 5)}
"""Θ of Leaper per mode (Table 6): target θ_t = max(Θ) = (3, 3) in easy, (5, 5) in hard."""


def measure_leaper(state: ProcgenState) -> np.ndarray:
    """θ read back from the grid: rows that are all road, rows that are all water."""
    rows = state.grid.as_array()
    road = int(np.all(rows == ROAD, axis=1).sum())
    water = int(np.all(rows == WATER, axis=1).sum())
    return np.array([road, water], dtype=np.float64)


_MT = np.random.MT19937(0)  # re-seeded per call: numpy's legacy seeding is std::mt19937(seed)


def vanilla_lane_counts(procgen_seed: int, mode: str) -> tuple[int, int]:
    """(road, water) lanes of vanilla level ``procgen_seed``, from Procgen's ``std::mt19937``
    seeded with it, without a jump.

    ``BasicAbstractGame::game_reset`` draws ``bg_pct_x``, ``background_index`` and the agent's x
    and y (outputs 0-3); Leaper's reset then draws, in hard mode only, the start row's extra
    space (4), then the difficulty ``randn(max_diff + 1)`` (easy: output 4, max_diff 3; hard:
    output 5, max_diff 4) and, in hard mode, the extra-lane option ``randn(4)`` (output 6: 2 adds
    a road lane, 3 a water lane). A test checks this against jumped states.
    """
    _MT._legacy_seeding(int(procgen_seed))
    draws = _MT.random_raw(7)
    if mode == "easy":
        difficulty = int(draws[4] % 4)
        return difficulty, difficulty
    difficulty, option = int(draws[5] % 5), int(draws[6] % 4)
    return difficulty + (option == 2), difficulty + (option == 3)


def base_seed_leaper(level_seed: int, mode: str) -> int:
    """The Procgen seed level seed ``level_seed`` is built on: the first seed of its stream
    whose vanilla level has no lanes (the module docstring says why)."""
    for candidate in condition_candidates(level_seed, "leaper"):
        if candidate < LEVEL_SEED_DRAW_BOUND and vanilla_lane_counts(candidate, mode) == (0, 0):
            return candidate
    raise AssertionError("unreachable: the stream is endless")  # pragma: no cover


def _new_entity(x: float, y: float, vx: float, rx: float, ry: float, kind: int, theme: int, life: int) -> Entity:
    # Field defaults of Procgen's Entity(x, y, vx, vy, rx, ry, type) constructor.
    return Entity(
        x, y, vx, 0.0, rx, ry, kind, kind, theme, 0, 0, 0, 0.0, _PI if (kind == CAR and vx < 0) else 0.0,
        0.0, 0, -1, -1, life, -1, 0, 1.0, 0, 0, 1, 1.0, 1.0, -100.0, 1.0, 1.0, 0.0,
    )  # fmt: skip


def _prewarm_lanes(
    draws: np.ndarray, lanes: list[tuple[int, float, float]], *, width: int, iterations: int
) -> list[Entity]:
    """Vanilla's pre-warm for new lanes ``(kind, y, speed)``: each of ``iterations`` rounds
    spawns at the lane's edge with prob. |v|/6 (cars) or |v|/2 (logs) unless the newcomer
    overlaps the previous one, then moves every entity by v. Row i of ``draws`` holds lane i's
    2·iterations uniforms (spawn decisions, then car themes); the spawn rounds of all lanes are
    found in one numpy pass. Returns the entities inside the world at the end, lane by lane,
    oldest first."""
    probs = np.array([abs(speed) / (6.0 if kind == CAR else 2.0) for kind, _, speed in lanes])
    lane_of, rounds = np.nonzero(draws[:, :iterations] < probs[:, None])  # row-major: lane, then round
    theme_draws = draws[lane_of, iterations + rounds]
    entities: list[Entity] = []
    last_lane, last = -1, 0
    for lane, k, u in zip(lane_of.tolist(), rounds.tolist(), theme_draws.tolist()):
        kind, y, speed = lanes[lane]
        rx, ry, spawn_r = (_CAR_RX, _CAR_RY, _CAR_SPAWN_R) if kind == CAR else (_LOG_R, _LOG_R, _LOG_R)
        if lane == last_lane and abs(speed) * (k - last) < 2 * rx:  # has_collision with the previous one
            continue
        last_lane, last = lane, k
        x = (-spawn_r if speed > 0 else width + spawn_r) + speed * (iterations - k)
        if x + rx < 0 or x - rx > width:
            continue  # out of bounds: Procgen erases it on the first step anyway
        theme = int(u * _CAR_THEMES) if kind == CAR else 0
        entities.append(_new_entity(x, y, speed, rx, ry, kind, theme, iterations - k))
    return entities


_MASK64 = (1 << 64) - 1
_GOLDEN = 0x9E3779B97F4A7C15


_COUNTERS: dict[int, np.ndarray] = {}  # n -> the stream offsets 1·G … n·G (mod 2**64)


def _lane_draws(level_seed: int, lanes: list[tuple[int, int]], n: int) -> np.ndarray:
    """``n`` uniforms in [0, 1) for each new lane ``(kind, lane index)``, one row each: a lane's
    content depends on the level seed and the lane alone (levels of one seed are nested across θ).

    A counter-based SplitMix64 stream keyed by (level seed, kind, lane): element i of a row
    depends on its key and i alone. All rows come from one numpy pass (seeding a numpy Generator
    per lane cost more than the rest of the edit).
    """
    keys = []
    for kind, lane in lanes:
        key = 0
        for word in (level_seed & _MASK64, level_seed >> 64, kind, lane):
            key = ((key ^ word) * 0xBF58476D1CE4E5B9 + _GOLDEN) & _MASK64
            key ^= key >> 31
        keys.append(key)
    counters = _COUNTERS.get(n)
    if counters is None:
        counters = _COUNTERS[n] = np.arange(1, n + 1, dtype=np.uint64) * np.uint64(_GOLDEN)
    z = np.array(keys, dtype=np.uint64)[:, None] + counters
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z ^= z >> np.uint64(31)
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))


def intervene_leaper(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(road lanes = θ_1, water lanes = θ_2) on a vanilla Leaper level, in place.

    New lane k of each kind is drawn from its own stream (level seed, kind, k), so levels of
    one seed are nested: (2, w) and (3, w) share their first two road lanes, car for car, and
    the road of (r, 1) and (r, 3) is the same.
    """
    road, water = int(theta[0]), int(theta[1])
    tail, base = state.tail, state.base
    width, height = base.main_width, base.main_height
    min_car, max_car, min_log, max_log = _SPEEDS[mode]
    iterations = math.ceil(width / min(np.float32(min_car), np.float32(min_log)))
    old_road, old_water = list(tail.road_lane_speeds), list(tail.water_lane_speeds)
    road_y = tail.bottom_road_y
    gap = tail.bottom_water_y - road_y - len(old_road) - 1
    water_y = road_y + road + gap + 1
    shift = water_y - tail.bottom_water_y
    goal_y = water_y + water + 1

    # lane speeds: keep vanilla's lanes, draw the new ones as vanilla does
    draws = 2 + 2 * iterations  # sign, speed, then the pre-warm's spawn decisions and themes
    road_speeds, water_speeds = old_road[:road], old_water[:water]
    new_roads = [(CAR, lane) for lane in range(len(road_speeds), road)]
    new_waters = [(LOG, lane) for lane in range(len(water_speeds), water)]
    # vanilla alternates water directions upwards from a random first one (stream (WATER, 99))
    sign_stream = [(WATER, 99)] if new_waters and not old_water else []
    rows = _lane_draws(level_seed, new_roads + new_waters + sign_stream, draws) if new_roads or new_waters else None
    for row in range(len(new_roads)):
        u = rows[row]
        sign = 1.0 if u[0] < 0.5 else -1.0
        road_speeds.append(float(np.float32(sign * (min_car + (max_car - min_car) * u[1]))))
    if new_waters:
        first_sign = math.copysign(1.0, old_water[0]) if old_water else (1.0 if rows[-1][0] < 0.5 else -1.0)
    for row, (_, lane) in enumerate(new_waters, start=len(new_roads)):
        u = rows[row]
        sign = first_sign if lane % 2 == 0 else -first_sign
        water_speeds.append(float(np.float32(sign * (min_log + (max_log - min_log) * u[1]))))

    # entities: agent and kept lanes' cars / logs, then the new lanes, the finish line last
    kept, finish = [], []
    for entity in state.entities:
        if entity.type == CAR:
            if int(math.floor(entity.y)) - road_y >= road:
                continue
        elif entity.type == LOG:
            if int(math.floor(entity.y)) - tail.bottom_water_y >= water:
                continue
            entity.y += shift
        elif entity.type == FINISH_LINE:
            entity.y = goal_y - 0.5
            finish.append(entity)
            continue
        kept.append(entity)
    new_lanes = [(CAR, road_y + lane + 0.5, road_speeds[lane]) for _, lane in new_roads]
    new_lanes += [(LOG, water_y + lane + 0.5, water_speeds[lane]) for _, lane in new_waters]
    if new_lanes:
        kept += _prewarm_lanes(rows[: len(new_lanes), 2:], new_lanes, width=width, iterations=iterations)
    state.entities = kept + finish

    # grid rows and the layout fields
    rows = state.grid.as_array()
    rows[:] = SPACE
    rows[road_y : road_y + road] = ROAD
    rows[water_y : water_y + water] = WATER
    if goal_y > height:  # pragma: no cover - the task spaces keep every layout inside the world
        raise ValueError(f"Leaper: θ = {theta.tolist()} does not fit a world of height {height}")
    tail.road_lane_speeds = road_speeds
    tail.water_lane_speeds = water_speeds
    tail.bottom_water_y = water_y
    tail.goal_y = goal_y


LEAPER = GameSpec(
    name="Leaper",
    game="leaper",
    task_spaces=LEAPER_TASK_SPACES,
    max_episode_steps=_MAX_EPISODE_STEPS,
    measure=measure_leaper,
    intervene=intervene_leaper,
    base_seed=base_seed_leaper,
    description="cross the road and the river; θ = (road lanes, water lanes)",
)
