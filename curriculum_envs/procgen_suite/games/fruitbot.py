"""FruitBot: θ = (walls, gap, bad items[, locks]), Tables 7 (easy) and 8 (hard); R_S = 8.

Axes: walls ∈ [1, 5] easy / [1, 10] hard; gap θ_2 ∈ [0, 60] / [0, 70], the walls' minimal gap
being (80 − θ_2) % of the width; bad items θ_3 ∈ [0, 10]; hard only: locks θ_4 ∈ [0, 5], the
probability that a wall has a locked door being 2.5 · θ_4 %.

Vanilla FruitBot (10×60 easy, 20×60 hard) stacks 5 / 10 walls: the free height (60 − 4·n − 4)
is partitioned at random between them (4 rows at least each), a wall's gap is
``pct = min_pct + 0.2·U`` of the width (min_pct = 20 % easy, 10 % hard; a door wall adds 10 %
and rounds to whole doors), placed at a uniform offset, and a wall taller than 5 rows gets a
locked door with probability 12.5 % in hard mode (never in easy). Then a row of presents on
top, 10 + U{0..9} fruit and 10 + U{0..9} bad items placed uniformly without overlaps.

Realization (strategy (c) for the walls, (b) for the items), from the vanilla level of the
same seed:

* walls, gap, locks: where (θ_1, θ_2, θ_4) are vanilla's (5, 60) easy / (10, 70, 5) hard, the
  vanilla walls are kept (a wall piece thinner than 0.002 is widened to 0.002, since the state
  validator rejects radii below 0.001: from the uniform offset, about 0.3 % of easy and 0.6 % of
  hard vanilla levels have one);
  otherwise they are rebuilt with vanilla's rules and the requested
  number of walls, min_pct = (80 − θ_2) / 100 and door probability 2.5·θ_4 %, from generators
  seeded by the level seed (each wall's gap uses one fixed uniform, so on one seed and wall
  count the gaps shrink monotonically with θ_2). Exact in distribution, except that a gap is
  capped at 98 % of the width (only reachable for θ_2 < 2, where vanilla's formula would
  leave no wall at all), a door wall's gap at 98 % as well, and each wall piece is at least
  0.002 wide (the state validator rejects radii below 0.001).
* bad items (choice where the paper is ambiguous): the paper's range [0, 10] lies below
  vanilla's 10..19 bad items, so θ_3 is read as the *minimum* number of bad items with
  vanilla's spread on top: a level has θ_3 + k bad items where k ∈ {0..9} is vanilla's own draw
  for that seed (θ_3 = 10 is vanilla). The first θ_3 + k of the vanilla bad items are kept.
* every item (fruit and kept bad items, in vanilla's order) is re-placed with vanilla's rule
  (uniform position, redrawn while it overlaps anything placed before, at most 100 tries) when
  the walls were rebuilt, so nothing sits inside a new wall; items keep their kind and look.

Reading θ back: θ_1 = number of wall rows (exact). θ_2, θ_4 parameterize distributions and
θ_3 hides vanilla's draw k, so they come from the level's θ record (:mod:`._common`), returned
only if the content is consistent (every door-less wall's gap in [min_pct, min_pct + 20 %],
θ_3 ≤ bad items ≤ θ_3 + 9, no door if θ_4 = 0), NaN otherwise.
Rewards: +1 per fruit, −4 per bad item, +10 for reaching the presents. FruitBot-T (App. E.2,
with the health system) is :mod:`.fruitbot_terminal`.
"""

from __future__ import annotations

import math

import numpy as np

from curriculum_envs.procgen_suite.codec import Entity, ProcgenState
from curriculum_envs.procgen_suite.games._common import int_space, record_task, recorded_task
from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = [
    "FRUITBOT",
    "FRUITBOT_TASK_SPACES",
    "measure_fruitbot",
    "intervene_fruitbot",
    "BARRIER",
    "BAD_OBJ",
    "GOOD_OBJ",
]

BARRIER, BAD_OBJ, GOOD_OBJ, LOCKED_DOOR, LOCK, PRESENT = 1, 4, 7, 10, 11, 12
_MIN_SEP, _BUF_H, _WALL_RY, _LOCK_RX, _LOCK_RY, _DOOR_AR = 4, 4, 0.3, 0.25, 0.45, 3.25
_VANILLA = {"easy": (5, 60, 10), "hard": (10, 70, 10, 5)}
_MAX_PCT = 0.98
_MIN_PIECE = 0.002
_ITEM_R = 0.5


def _axes(mode: str) -> list[tuple[str, int, int, str]]:
    walls, gap = (5, 60) if mode == "easy" else (10, 70)
    axes = [
        ("walls", 1, walls, "number of walls"),
        ("gap", 0, gap, "80 − minimal wall gap in % of the width"),
        ("bad_items", 0, 10, "minimum number of bad items (vanilla's U{0..9} on top)"),
    ]
    if mode == "hard":
        axes.append(("locks", 0, 5, "probability of a locked door per wall, in steps of 2.5 %"))
    return axes


FRUITBOT_TASK_SPACES = {mode: int_space("FruitBot", mode, _axes(mode)) for mode in ("easy", "hard")}
"""Θ of FruitBot per mode (Tables 7-8); θ_t = (5, 60, 10) easy, (10, 70, 10, 5) hard (vanilla)."""


def _bounds(mode: str) -> list[tuple[int, int]]:
    return [(int(a.low), int(a.high)) for a in FRUITBOT_TASK_SPACES[mode].axes]


def _mode(state: ProcgenState) -> str:
    return "easy" if state.header.distribution_mode == 0 else "hard"


def _piece(template: Entity, x: float, y: float, rx: float, ry: float, kind: int) -> Entity:
    piece = template.copy()
    piece.x, piece.y, piece.rx, piece.ry, piece.type, piece.image_type = x, y, rx, ry, kind, kind
    return piece


def _build_walls(
    rng: np.random.Generator, template: Entity, width: int, height: int, walls: int, min_pct: float, door_prob: float
) -> list[Entity]:
    """Vanilla's wall stack (fruitbot.cpp game_reset / add_walls) with the given parameters."""
    units = height - _MIN_SEP * walls - _BUF_H
    parts = np.bincount(rng.integers(walls, size=units), minlength=walls)
    gap_u = rng.random(walls)
    pieces: list[Entity] = []
    curr_h = 0
    lock_pct_w = 2 * _LOCK_RX / width
    door_pct_w = (_WALL_RY * 2 * _DOOR_AR) / width
    for i, part in enumerate(parts.tolist()):
        dy = _MIN_SEP + part
        curr_h += dy
        use_door = dy > 5 and rng.random() < door_prob
        pct = min(min_pct + 0.2 * gap_u[i], _MAX_PCT)
        if use_door:
            most = math.floor((_MAX_PCT - 2 * lock_pct_w) / door_pct_w)
            doors = min(math.ceil((pct + 0.1 - 2 * lock_pct_w) / door_pct_w), most)
            pct = 2 * lock_pct_w + door_pct_w * doors
        gapw = pct * width
        # vanilla's uniform offset, kept 0.002 off the walls: the state validator rejects radii < 0.001
        w1 = min(max(rng.random() * (width - gapw), _MIN_PIECE), width - gapw - _MIN_PIECE)
        w2 = width - w1 - gapw
        pieces.append(_piece(template, w1 / 2, curr_h, w1 / 2, _WALL_RY, BARRIER))
        pieces.append(_piece(template, width - w2 / 2, curr_h, w2 / 2, _WALL_RY, BARRIER))
        if use_door:
            right = int(rng.integers(2))
            lock_x = w1 + _LOCK_RX + right * (gapw - 2 * _LOCK_RX)
            door_x = w1 + gapw / 2 - (right * 2 - 1) * _LOCK_RX
            pieces.append(_piece(template, door_x, curr_h, gapw / 2 - _LOCK_RX, _WALL_RY, LOCKED_DOOR))
            pieces.append(_piece(template, lock_x, curr_h - _LOCK_RY + _WALL_RY, _LOCK_RX, _LOCK_RY, LOCK))
    return pieces


def _collides(x: float, y: float, r: float, placed: list[tuple[float, float, float, float]]) -> bool:
    return any(abs(x - px) < r + prx and abs(y - py) < r + pry for px, py, prx, pry in placed)


def intervene_fruitbot(state: ProcgenState, theta: np.ndarray, level_seed: int, mode: str) -> None:
    """do(walls, gap, bad items[, locks]) on a vanilla FruitBot level, in place."""
    values = [int(v) for v in theta]
    walls, gap, bad = values[:3]
    locks = values[3] if mode == "hard" else 0
    vanilla = _VANILLA[mode]
    base = state.base
    width, height = base.main_width, base.main_height
    agent = state.agent()
    by_type: dict[int, list[Entity]] = {}
    for entity in state.entities:
        by_type.setdefault(entity.type, []).append(entity)
    bads = by_type.get(BAD_OBJ, [])
    bads = bads[: max(len(bads) - (vanilla[2] - bad), 0)]
    goods = by_type.get(GOOD_OBJ, [])
    rebuild = (walls, gap) != vanilla[:2] or (mode == "hard" and locks != vanilla[3])
    if rebuild:
        rng = np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x46525442, walls, gap, locks])
        template = by_type[BARRIER][0]
        wall_pieces = _build_walls(
            np.random.default_rng([level_seed & 0xFFFFFFFF, level_seed >> 32, 0x46525457, walls, locks]),
            template, width, height, walls, (80 - gap) / 100, 0.025 * locks,
        )  # fmt: skip
        # gaps: same partition and offsets for every θ_2 of one (seed, walls, locks)
        placed = [(e.x, e.y, e.rx, e.ry) for e in [agent, *wall_pieces, *by_type.get(PRESENT, [])]]
        for item in goods + bads:  # vanilla's spawn_entities: r = .5 while placing
            for _ in range(101):
                x = (width - 2 * _ITEM_R) * rng.random() + _ITEM_R
                y = (height - 2 * _ITEM_R) * rng.random() + _ITEM_R
                if not _collides(x, y, _ITEM_R, placed):
                    break
            item.x, item.y = x, y
            placed.append((x, y, _ITEM_R, _ITEM_R))
        walls_list = wall_pieces
    else:
        walls_list = [e for e in state.entities if e.type in (BARRIER, LOCKED_DOOR, LOCK)]
        for piece in walls_list:  # vanilla's offset can leave a sliver the validator rejects
            if piece.type == BARRIER and piece.rx < _MIN_PIECE / 2:
                left = piece.x < width / 2
                piece.rx = _MIN_PIECE / 2
                piece.x = piece.rx if left else width - piece.rx
    others = [
        e
        for e in state.entities
        if e.type not in (BARRIER, LOCKED_DOOR, LOCK, BAD_OBJ, GOOD_OBJ, PRESENT) and e is not agent
    ]
    state.entities = [agent, *walls_list, *by_type.get(PRESENT, []), *goods, *bads, *others]
    record_task(state, values, _bounds(mode))


def _wall_rows(state: ProcgenState) -> list[float]:
    return sorted({e.y for e in state.entities if e.type == BARRIER})


def measure_fruitbot(state: ProcgenState) -> np.ndarray:
    """θ_1 from the wall rows; the other axes from the θ record, checked against the content."""
    mode = _mode(state)
    rows = _wall_rows(state)
    recorded = recorded_task(state, _bounds(mode))
    if recorded is None:
        return np.array([len(rows), *_VANILLA[mode][1:]], dtype=np.float64)
    gap, bad = recorded[1], recorded[2]
    locks = recorded[3] if mode == "hard" else 0
    width = state.base.main_width
    min_pct = min((80 - gap) / 100, _MAX_PCT)
    doors = {e.y for e in state.entities if e.type == LOCKED_DOOR}
    ok = len(rows) == recorded[0] and (locks > 0 or not doors)
    for y in rows:
        if y in doors:
            continue
        covered = sum(2 * e.rx for e in state.entities if e.type == BARRIER and e.y == y)
        pct = 1 - covered / width
        ok &= min_pct - 5e-4 <= pct <= min(min_pct + 0.2, _MAX_PCT) + 5e-4
    n_bad = sum(1 for e in state.entities if e.type == BAD_OBJ)
    ok &= bad <= n_bad <= bad + 9
    values = [len(rows), *recorded[1:]]
    return np.array([values[0]] + [v if ok else np.nan for v in values[1:]], dtype=np.float64)


FRUITBOT = GameSpec(
    name="FruitBot",
    game="fruitbot",
    task_spaces=FRUITBOT_TASK_SPACES,
    max_episode_steps=1000,
    measure=measure_fruitbot,
    intervene=intervene_fruitbot,
    description="drive up through the walls eating fruit, not bad food, to the presents; θ = (walls, gap, bad items[, locks])",
)
