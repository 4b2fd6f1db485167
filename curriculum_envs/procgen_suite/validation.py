"""Procgen state validation: refuse, in Python, every state that would make Procgen abort.

Procgen's ``deserialize`` calls ``fassert``, which exits the whole Python process on a malformed
state, and some well-formed states abort it in the steps after ``set_state``. So every state
this package hands to Procgen passes through here first:

* :func:`validate` — raises :class:`~curriculum_envs.procgen_suite.codec.ProcgenStateError`,
  naming the field, for a state Procgen cannot load or keep stepping; returns it unchanged.
* :func:`checked_state_bytes` — validate then encode: the only door to ``set_state``.

It checks the game name and version, option values, both random generators, every length, the
grid shape, the required entities of each game (PLAYER everywhere, BOSS and SHIELDS in
BossFight, GOAL in Jumper), entity image types and themes against each game's asset table,
finite entity coordinates and radii, the tile count of the entities a game draws tiled (a
sliver across the tiling stalls drawing), the background index and tiling, wall themes, Heist's
key themes, StarPilot's spawner order and Chaser's cell indices. Every state vanilla Procgen
writes passes (``benchmarks/procgen_vanilla_validity.py`` sweeps thousands of seeds). The byte
layout is :mod:`~curriculum_envs.procgen_suite.codec`'s.

Example:
    >>> from procgen import ProcgenGym3Env
    >>> from curriculum_envs.procgen_suite.codec import decode
    >>> env = ProcgenGym3Env(num=1, env_name="maze", distribution_mode="easy", rand_seed=0)
    >>> state = decode(env.get_state()[0])
    >>> state.entities = [e for e in state.entities if e.type != 0]  # drop the player
    >>> validate(state)
    Traceback (most recent call last):
    ...
    curriculum_envs.procgen_suite.codec.ProcgenStateError: maze state: entities: no PLAYER entity (type 0); Procgen aborts the process without one
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from curriculum_envs.procgen_suite import codec
from curriculum_envs.procgen_suite.codec import (
    GAMES,
    PLAYER,
    SERIALIZE_VERSION,
    SPACE,
    TAIL_TYPES,
    Entity,
    Grid,
    ProcgenState,
    ProcgenStateError,
    RandGen,
)

__all__ = ["validate", "checked_state_bytes"]

INVALID_OBJ = -1
USE_ASSET_THRESHOLD = 100
MAX_IMAGE_THEMES = 10
NUM_ACTIONS = 15

# Number of image themes per entity image type, per game (the length of the game's asset list
# for that type, read in each game's asset_for_type). Types absent here use a generated asset
# (any theme below MAX_IMAGE_THEMES) or one of the reserved single-image types.
_THEMES: dict[str, dict[int, int]] = {
    "bigfish": {0: 1, 2: 3},
    "bossfight": {0: 4, 1: 3, 2: 4, 3: 1, 4: 3, 7: 8},
    "caveflyer": {0: 1, 1: 1, 2: 1, 3: 1, 4: 1, 5: 1, 8: 1, 9: 1},
    "chaser": {0: 1, 2: 1, 3: 1, 4: 1, 5: 1, 6: 1, 7: 1, 8: 1},
    "climber": {0: 4, 1: 1, 6: 1, 7: 1, 9: 4, 12: 4, 13: 4, 15: 4, 16: 4},
    "coinrun": {0: 5, 1: 1, 2: 1, 3: 1, 6: 9, 7: 9, 9: 5, 12: 5, 13: 5, 15: 6, 16: 6, 17: 1, 18: 1, 20: 4},
    "dodgeball": {0: 1, 1: 1, 3: 1, 4: 11, 5: 1, 6: 1, 7: 1, 8: 9, 10: 1},
    "fruitbot": {0: 1, 1: 1, 2: 1, 3: 1, 4: 6, 7: 6, 10: 1, 11: 1, 12: 3},
    "heist": {0: 1, 1: 3, 2: 3, 9: 1, 51: 1},
    "jumper": {0: 1, 1: 1, 2: 1, 6: 4, 7: 4, 9: 1, 10: 1, 11: 1, 12: 1, 13: 1},
    "leaper": {0: 5, 1: 1, 2: 1, 3: 1, 4: 5, 5: 1},
    "maze": {0: 1, 2: 1, 51: 1},
    "miner": {0: 1, 1: 1, 2: 1, 3: 1, 4: 1, 6: 1, 9: 1, 10: 1},  # 3, 4 are drawn as 1, 2
    "ninja": {0: 1, 1: 6, 6: 1, 7: 1, 9: 1, 12: 1, 13: 1, 14: 1, 20: 3},
    "plunder": {1: 1, 3: 1, 6: 1, 7: 6},
    "starpilot": {0: 1, 1: 1, 2: 1, 3: 1, 4: 7, 5: 8, 6: 9, 7: 2, 8: 7, 9: 4},
}
_RESERVED_SINGLE_IMAGE = range(54, 60)  # explosions and the trail
_WALL_THEMES = {"climber": 4, "coinrun": 6, "jumper": 4, "ninja": 3}
_BACKGROUNDS = {
    "bigfish": 7, "bossfight": 13, "caveflyer": 13, "chaser": 1, "climber": 70, "coinrun": 70,
    "dodgeball": 9, "fruitbot": 9, "heist": 9, "jumper": 70, "leaper": 9, "maze": 9, "miner": 70,
    "ninja": 70, "plunder": 4, "starpilot": 13,
}  # fmt: skip
_EXTRA_GRID_IDS = {"chaser": (1002,)}  # Chaser draws its small orbs (id 1002) itself
_REQUIRED_TYPES: dict[str, tuple[tuple[int, str], ...]] = {
    "bossfight": ((2, "BOSS"), (3, "SHIELDS")),
    "jumper": ((1, "GOAL"),),
}
_DISTRIBUTION_MODES = {0: "easy", 1: "hard", 2: "extreme", 10: "memory"}
_EXTREME_GAMES = {"chaser", "dodgeball", "leaper", "starpilot"}
_MEMORY_GAMES = {"caveflyer", "dodgeball", "heist", "jumper", "maze", "miner"}
_BOOL_OPTIONS = (
    "paint_vel_info", "use_generated_assets", "use_monochrome_assets", "restrict_themes",
    "use_backgrounds", "center_agent", "use_sequential_levels", "use_easy_jump",
)  # fmt: skip
_MAX_DIM = 1024


_DIGITS = b"0123456789"
_MT_SPACES = b" " * 624
_VALID_MT_TEXTS: set[str] = set()
"""Texts that passed :func:`_check_randgen`'s text test. Most states a process validates share
their ``level_seed_rand_gen`` and ``asset_rand_gen`` with many others (every level of one
generator does), so each distinct text is checked once; a pure memo, cleared when it grows.
Each level's own ``rand_gen`` text is new, so the memo stays small: after a clear the shared
texts are back after one check each, and it never holds more than ≈ 0.5 MB of unique ones."""
_VALID_MT_TEXTS_LIMIT = 64


def _check_randgen(game: str, name: str, gen: Any, *, must_be_seeded: bool) -> None:
    if not isinstance(gen, RandGen):
        raise ProcgenStateError(f"{game} state: {name}: expected a RandGen, got {type(gen).__name__}")
    if gen.is_seeded not in (0, 1) or (must_be_seeded and gen.is_seeded != 1):
        raise ProcgenStateError(
            f"{game} state: {name}.is_seeded is {gen.is_seeded!r}; Procgen asserts a seeded generator"
        )
    text = gen.state
    if type(text) is str and text in _VALID_MT_TEXTS:
        return
    # 624 state words and the position index, separated by single spaces: deleting the ASCII
    # digits must leave exactly 624 spaces (one C-level pass instead of several str scans)
    raw = text.encode("ascii", "replace") if isinstance(text, str) else b""
    if (
        not raw
        or len(raw) > 625 * 11
        or raw.translate(None, _DIGITS) != _MT_SPACES
        or b"  " in raw
        or raw[0] == 32
        or raw[-1] == 32
    ):
        raise ProcgenStateError(f"{game} state: {name}.state is not the text of a std::mt19937 (625 numbers)")
    if int(raw[raw.rfind(b" ") + 1 :]) > 624:
        raise ProcgenStateError(f"{game} state: {name}.state: the std::mt19937 position index must be at most 624")
    if type(text) is str:
        if len(_VALID_MT_TEXTS) >= _VALID_MT_TEXTS_LIMIT:
            _VALID_MT_TEXTS.clear()
        _VALID_MT_TEXTS.add(text)


def _int32(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and -(2**31) <= value < 2**31


def _check_ints(game: str, where: str, obj: Any, layout: Sequence[tuple[str, str]]) -> None:
    for name, kind in layout:
        if name.startswith("@"):
            continue
        value = getattr(obj, name)
        if kind == "i" and not _int32(value):
            raise ProcgenStateError(f"{game} state: {where}.{name} = {value!r} is not a 32-bit int")
        if kind == "f" and not isinstance(value, (float, int, np.floating)):
            raise ProcgenStateError(f"{game} state: {where}.{name} = {value!r} is not a float")
        if kind == "b" and not isinstance(value, (bool, np.bool_, int)):
            raise ProcgenStateError(f"{game} state: {where}.{name} = {value!r} is not a bool")
        if kind in ("vi", "vb") and not all(_int32(int(v)) for v in value):
            raise ProcgenStateError(f"{game} state: {where}.{name} holds a value that is not a 32-bit int")


def _check_entity(game: str, where: str, entity: Entity, size: int | None = None) -> None:
    for name, kind in codec.ENTITY_FIELDS:
        value = getattr(entity, name)
        if kind == "i" and not _int32(value):
            raise ProcgenStateError(f"{game} state: {where}.{name} = {value!r} is not a 32-bit int")
    for name in _ENTITY_FLOATS:
        value = getattr(entity, name)
        if not isinstance(value, (float, int, np.floating)) or not math.isfinite(value) or abs(value) > 1e9:
            raise ProcgenStateError(f"{game} state: {where}.{name} = {value!r}; expected a finite float")
    image_type = entity.image_type
    if not 0 <= image_type < USE_ASSET_THRESHOLD:
        raise ProcgenStateError(
            f"{game} state: {where}.image_type = {image_type}; expected 0 <= image_type < {USE_ASSET_THRESHOLD} "
            "(Procgen indexes its asset tables with it; larger ids are drawn as colours, which it asserts against)"
        )
    if size is not None:
        for name in ("rx", "ry"):
            if not 0 <= getattr(entity, name) <= _RADIUS_FACTOR * size:
                raise ProcgenStateError(
                    f"{game} state: {where}.{name} = {getattr(entity, name)!r}; expected 0 to "
                    f"{_RADIUS_FACTOR}× the world size {size} (huge radii stall collisions)"
                )
        tiles = _tile_count(game, entity.type, entity.rx, entity.ry)
        if not tiles <= _MAX_TILES:  # NaN (a tiled entity of size 0 × 0) fails too
            raise ProcgenStateError(
                f"{game} state: {where}: rx = {entity.rx!r}, ry = {entity.ry!r}; {game} draws type {entity.type} as a row of "
                f"tiles, here {tiles:.3g} of them; expected at most {_MAX_TILES} (a sliver across the tiling stalls drawing)"
            )
        for name in ("vx", "vy"):
            if abs(getattr(entity, name)) > _MAX_SPEED:
                raise ProcgenStateError(
                    f"{game} state: {where}.{name} = {getattr(entity, name)!r}; expected |{name}| <= {_MAX_SPEED} "
                    "(Procgen sub-steps movement 4·|v| times)"
                )
        for name in ("x", "y"):
            if abs(getattr(entity, name)) > _POSITION_FACTOR * size + _POSITION_MARGIN:
                raise ProcgenStateError(
                    f"{game} state: {where}.{name} = {getattr(entity, name)!r} is far outside the world"
                )
    limit = _THEMES[game].get(image_type)
    if limit is None:
        limit = 1 if abs(image_type) in _RESERVED_SINGLE_IMAGE else MAX_IMAGE_THEMES
    if not 0 <= entity.image_theme < limit:
        raise ProcgenStateError(
            f"{game} state: {where}.image_theme = {entity.image_theme} out of range for image type "
            f"{image_type}: {game} has {limit} theme(s) for it"
        )


def _tile_count(game: str, entity_type: int, rx: float, ry: float) -> float:
    """How many tiles Procgen draws for an entity of this type and size (1 if it is not tiled)."""
    tiled = _TILED_TYPES.get(game)
    if tiled is None or entity_type not in tiled:
        return 1.0
    ratio = tiled[entity_type]
    with np.errstate(divide="ignore", invalid="ignore"):
        if ratio is None:
            return float(np.float64(max(rx, ry)) / np.float64(min(rx, ry)))
        return float(np.float64(rx) / (np.float64(ry) * ratio))


def _tile_counts(game: str, types: np.ndarray, rx: np.ndarray, ry: np.ndarray) -> np.ndarray | None:
    """:func:`_tile_count` of many entities at once (float arrays); None if none is tiled."""
    tiled = _TILED_TYPES.get(game)
    if tiled is None:
        return None
    counts = np.ones(len(types))
    with np.errstate(divide="ignore", invalid="ignore"):
        for entity_type, ratio in tiled.items():
            rows = types == entity_type
            if rows.any():
                x, y = rx[rows].astype(np.float64), ry[rows].astype(np.float64)
                counts[rows] = np.maximum(x, y) / np.minimum(x, y) if ratio is None else x / (y * ratio)
    return counts


def _theme_limits(game: str) -> np.ndarray:
    limits = np.full(USE_ASSET_THRESHOLD, MAX_IMAGE_THEMES, dtype=np.int64)
    limits[list(_RESERVED_SINGLE_IMAGE)] = 1
    for image_type, count in _THEMES[game].items():
        limits[image_type] = count
    return limits


_THEME_LIMITS = {game: _theme_limits(game) for game in _THEMES}
_ENTITY_INT_COLUMNS = np.array([kind == "i" for _, kind in codec.ENTITY_FIELDS])
_ENTITY_NAMES = [name for name, _ in codec.ENTITY_FIELDS]
_IMAGE_TYPE_COLUMN = _ENTITY_NAMES.index("image_type")
_IMAGE_THEME_COLUMN = _IMAGE_TYPE_COLUMN + 1
_TYPE_COLUMN = _ENTITY_NAMES.index("type")
_RX_COLUMN, _RY_COLUMN = _ENTITY_NAMES.index("rx"), _ENTITY_NAMES.index("ry")
_RADIUS_COLUMNS = [_RX_COLUMN, _RY_COLUMN]
_SPEED_COLUMNS = [_ENTITY_NAMES.index("vx"), _ENTITY_NAMES.index("vy")]
_POSITION_COLUMNS = [_ENTITY_NAMES.index("x"), _ENTITY_NAMES.index("y")]
# Geometry bounds, generous around what vanilla play shows (radii 0-8.9, |v| <= 1.7,
# positions within a few world sizes) and tight enough that no loop in Procgen runs away.
# Procgen divides by no radius except where it tiles an image over an entity, so radii may be
# as small as vanilla makes them (FruitBot's wall segments go down to 0); the tile count is
# what must stay bounded.
_RADIUS_FACTOR = 4
_TILED_TYPES: dict[str, dict[int, float | None]] = {
    "fruitbot": {1: 1.0, 10: 3.25},  # BARRIER, LOCKED_DOOR (DOOR_ASPECT_RATIO): tiled along x
    "leaper": {5: 1.0},  # FINISH_LINE: tiled along x
    "dodgeball": {1: None},  # LAVA_WALL: tiled along its longer side
}
"""Entity types each game draws as a row of tiles (its ``get_tile_aspect_ratio``), with the
tile aspect ratio; ``tile_image`` draws width / (height · ratio) tiles of them, so a sliver across
the tiling direction means millions of ``drawImage`` calls per frame (FruitBot walls 0.001 high:
8 ms a step; 0.00001: 0.6 s)."""
_MAX_TILES = 256
_MAX_SPEED = 64.0
_POSITION_FACTOR = 4
_POSITION_MARGIN = 64


_ENTITY_FLOAT_INDEX = np.flatnonzero(~_ENTITY_INT_COLUMNS)
_ENTITY_FLOATS = tuple(name for name, kind in codec.ENTITY_FIELDS if kind == "f")


@functools.lru_cache(maxsize=64)
def _float_bounds(size: int) -> tuple[np.ndarray, np.ndarray]:
    """[low, high] of each float field of an entity in a world of ``size`` cells (the ranges
    :func:`_check_entity` checks field by field), in the order of ``_ENTITY_FLOAT_INDEX``."""
    low, high = np.full(len(codec.ENTITY_FIELDS), -1e9), np.full(len(codec.ENTITY_FIELDS), 1e9)
    low[_RADIUS_COLUMNS], high[_RADIUS_COLUMNS] = 0.0, _RADIUS_FACTOR * size
    low[_SPEED_COLUMNS], high[_SPEED_COLUMNS] = -_MAX_SPEED, _MAX_SPEED
    reach = _POSITION_FACTOR * size + _POSITION_MARGIN
    low[_POSITION_COLUMNS], high[_POSITION_COLUMNS] = -reach, reach
    low, high = low[_ENTITY_FLOAT_INDEX], high[_ENTITY_FLOAT_INDEX]
    low.flags.writeable = high.flags.writeable = False
    return low, high


def _check_entities(game: str, where: str, entities: Sequence[Entity], size: int, blob: bytes | None = None) -> None:
    """All entities at once: pack them as Procgen will read them (the struct rejects non-int or
    out-of-range int fields and floats beyond float32), then range-check the packed values with
    numpy; on a failure, the per-entity check names the field. ``blob``: the entities as a
    strict encode has just packed them (:func:`checked_state_bytes`), not packed again."""
    if not entities:
        return
    ok = True
    if blob is None:
        pack = codec.ENTITY_STRUCT.pack
        try:
            blob = b"".join([pack(*e.astuple()) for e in entities])
        except (struct.error, TypeError, ValueError, OverflowError, AttributeError):
            ok = False
    if ok:
        n = len(entities)
        ints = np.frombuffer(blob, dtype="<i4").reshape(n, len(codec.ENTITY_FIELDS))
        all_floats = np.frombuffer(blob, dtype="<f4").reshape(n, len(codec.ENTITY_FIELDS))
        floats = all_floats[:, _ENTITY_FLOAT_INDEX]
        low, high = _float_bounds(size)
        image_type, theme = ints[:, _IMAGE_TYPE_COLUMN], ints[:, _IMAGE_THEME_COLUMN]
        ok = bool(((floats >= low) & (floats <= high)).all()) and bool(
            ((image_type >= 0) & (image_type < USE_ASSET_THRESHOLD)).all()
        )  # NaN fails both comparisons
        if ok:
            limit = _THEME_LIMITS[game][image_type]
            ok = bool(((theme >= 0) & (theme < limit)).all())
        if ok:
            tiles = _tile_counts(game, ints[:, _TYPE_COLUMN], all_floats[:, _RX_COLUMN], all_floats[:, _RY_COLUMN])
            ok = tiles is None or bool((tiles <= _MAX_TILES).all())  # NaN fails
    if not ok:
        for i, entity in enumerate(entities):
            if not isinstance(entity, Entity):
                raise ProcgenStateError(f"{game} state: {where}[{i}] is a {type(entity).__name__}, not an Entity")
            _check_entity(game, f"{where}[{i}]", entity, size)
        raise ProcgenStateError(f"{game} state: {where}: an entity field is not representable")  # pragma: no cover


def validate(state: ProcgenState, *, game: str | None = None, distribution_mode: int | None = None) -> ProcgenState:
    """Check that Procgen can load ``state`` and keep stepping it; return it unchanged.

    ``game`` / ``distribution_mode`` additionally require the state to be of that game / mode
    (``set_state`` into an env of another game aborts the process). Raises
    :class:`ProcgenStateError` naming the first bad field.
    """
    return _validate(state, game, distribution_mode, check_ints=True)


def _validate(
    state: ProcgenState,
    game: str | None,
    distribution_mode: int | None,
    *,
    check_ints: bool,
    packed: Mapping[str, bytes] | None = None,
) -> ProcgenState:
    """:func:`validate`; ``check_ints=False`` when a strict encode has just proven every int
    field a 32-bit int (:func:`checked_state_bytes`), the one check that encode repeats, and
    ``packed`` the entity vectors that encode packed (checked as they will be read)."""
    packed = packed or {}
    if not isinstance(state, ProcgenState):
        raise ProcgenStateError(f"expected a ProcgenState, got {type(state).__name__}")
    header, base, tail = state.header, state.base, state.tail
    name = header.game_name
    if name not in codec.TAIL_LAYOUTS:
        raise ProcgenStateError(f"state: game_name {name!r} is not a Procgen game; expected one of {', '.join(GAMES)}")
    if game is not None and name != game:
        raise ProcgenStateError(
            f"{name} state: game_name is {name!r} but the env runs {game!r}; Procgen aborts on a mismatch"
        )
    if not isinstance(tail, TAIL_TYPES[name]):
        raise ProcgenStateError(f"{name} state: tail is a {type(tail).__name__}, expected {TAIL_TYPES[name].__name__}")
    g = name
    if check_ints:
        _check_ints(g, "header", header, codec.HEADER_LAYOUT)
        _check_ints(g, "base", base, codec.BASE_LAYOUT)
        _check_ints(g, "tail", tail, codec.TAIL_LAYOUTS[g])
    # --- header
    if header.version != SERIALIZE_VERSION:
        raise ProcgenStateError(f"{g} state: version = {header.version}; this wheel reads version {SERIALIZE_VERSION}")
    for option in _BOOL_OPTIONS:
        if getattr(header, option) not in (0, 1):
            raise ProcgenStateError(f"{g} state: {option} = {getattr(header, option)!r}; expected 0 or 1")
    if header.use_generated_assets:
        raise ProcgenStateError(f"{g} state: use_generated_assets = 1; Procgen cannot restore generated assets")
    mode = header.distribution_mode
    if mode not in _DISTRIBUTION_MODES:
        raise ProcgenStateError(f"{g} state: distribution_mode = {mode}; expected one of {sorted(_DISTRIBUTION_MODES)}")
    if (mode == 2 and g not in _EXTREME_GAMES) or (mode == 10 and g not in _MEMORY_GAMES):
        raise ProcgenStateError(f"{g} state: distribution_mode {_DISTRIBUTION_MODES[mode]!r} is not supported by {g}")
    if distribution_mode is not None and mode != distribution_mode:
        raise ProcgenStateError(
            f"{g} state: distribution_mode = {mode} ({_DISTRIBUTION_MODES[mode]}) but the env runs mode {distribution_mode}"
        )
    if header.level_seed_high <= header.level_seed_low:
        raise ProcgenStateError(
            f"{g} state: level_seed_high ({header.level_seed_high}) must exceed level_seed_low "
            f"({header.level_seed_low}); Procgen divides by their difference"
        )
    _check_randgen(g, "level_seed_rand_gen", header.level_seed_rand_gen, must_be_seeded=True)
    _check_randgen(g, "rand_gen", header.rand_gen, must_be_seeded=True)
    _check_randgen(g, "asset_rand_gen", base.asset_rand_gen, must_be_seeded=False)
    if not -1 <= header.action < NUM_ACTIONS:
        raise ProcgenStateError(f"{g} state: action = {header.action}; expected -1 (force reset) to {NUM_ACTIONS - 1}")
    if not 0 <= header.default_action < NUM_ACTIONS:
        raise ProcgenStateError(f"{g} state: default_action = {header.default_action}; expected 0 to {NUM_ACTIONS - 1}")
    if header.timeout <= 0 or header.cur_time < 0:
        raise ProcgenStateError(
            f"{g} state: timeout = {header.timeout}, cur_time = {header.cur_time}; expected timeout > 0, cur_time >= 0"
        )
    if header.episodes_remaining < 0:
        raise ProcgenStateError(f"{g} state: episodes_remaining = {header.episodes_remaining}; expected >= 0")
    if header.is_waiting_for_step != 0:
        raise ProcgenStateError(
            f"{g} state: is_waiting_for_step = {header.is_waiting_for_step}; Procgen asserts it is 0"
        )
    if header.done not in (0, 1) or header.level_complete not in (0, 1):
        raise ProcgenStateError(f"{g} state: done/level_complete must be 0 or 1")
    if not math.isfinite(header.reward) or not math.isfinite(header.last_reward):
        raise ProcgenStateError(f"{g} state: reward = {header.reward!r}; expected a finite float")
    # --- grid
    w, h = base.main_width, base.main_height
    if not (0 < w <= _MAX_DIM and 0 < h <= _MAX_DIM):
        raise ProcgenStateError(f"{g} state: main_width × main_height = {w} × {h}; expected 1 to {_MAX_DIM} each")
    grid = state.grid
    if not isinstance(grid, Grid) or grid.w != w or grid.h != h:
        raise ProcgenStateError(
            f"{g} state: grid is {getattr(grid, 'w', '?')} × {getattr(grid, 'h', '?')} but the world is {w} × {h}"
        )
    data = np.asarray(grid.data)
    if data.ndim != 1 or data.shape[0] != w * h or base.grid_size != w * h:
        raise ProcgenStateError(
            f"{g} state: grid holds {data.size} cells and grid_size = {base.grid_size}; the {w} × {h} world needs {w * h}"
        )
    if data.size and (data.min() < -(2**31) or data.max() >= 2**31):
        raise ProcgenStateError(f"{g} state: grid holds a value that is not a 32-bit int")
    drawable = (data == INVALID_OBJ) | (data == SPACE) | ((data >= 0) & (data < USE_ASSET_THRESHOLD))
    for extra in _EXTRA_GRID_IDS.get(g, ()):
        drawable |= data == extra
    if not drawable.all():
        bad = int(data[np.flatnonzero(~drawable)[0]])
        raise ProcgenStateError(
            f"{g} state: grid holds object id {bad}; ids >= {USE_ASSET_THRESHOLD} other than SPACE abort drawing"
        )
    # --- background
    n_bg = 1 if base.use_procgen_background else _BACKGROUNDS[g]
    if base.use_procgen_background not in (0, 1) or not 0 <= base.background_index < n_bg:
        raise ProcgenStateError(f"{g} state: background_index = {base.background_index}; {g} has {n_bg} background(s)")
    for label in ("unit", "view_dim", "x_off", "y_off", "visibility", "center_x", "center_y", "bg_pct_x",
                  "char_dim", "mixrate", "maxspeed", "max_jump", "action_vx", "action_vy", "action_vrot", "bg_tile_ratio"):  # fmt: skip
        if not math.isfinite(getattr(base, label)) or abs(getattr(base, label)) > 1e6:
            raise ProcgenStateError(f"{g} state: {label} = {getattr(base, label)!r}; expected a finite float")
    if base.bg_tile_ratio < 0 and not h / (w * -base.bg_tile_ratio) <= _MAX_TILES:
        raise ProcgenStateError(
            f"{g} state: bg_tile_ratio = {base.bg_tile_ratio!r}; a negative ratio tiles the {w} × {h} background "
            f"into height / (width · |ratio|) tiles, here more than {_MAX_TILES} (it stalls drawing)"
        )
    if not (1.0 <= base.visibility <= _MAX_DIM and 0.0 <= base.min_visibility <= _MAX_DIM):
        raise ProcgenStateError(
            f"{g} state: visibility = {base.visibility!r}, min_visibility = {base.min_visibility!r}; "
            f"expected visibility in [1, {_MAX_DIM}] (Procgen divides by it) and min_visibility in [0, {_MAX_DIM}]"
        )
    if abs(base.maxspeed) > _MAX_SPEED or abs(base.action_vx) > 1 or abs(base.action_vy) > 1:
        raise ProcgenStateError(
            f"{g} state: maxspeed / action_vx / action_vy out of range (|maxspeed| <= {_MAX_SPEED}, |action_v| <= 1)"
        )
    # --- entities
    if not isinstance(state.entities, list) or not all(isinstance(e, Entity) for e in state.entities):
        raise ProcgenStateError(f"{g} state: entities must be a list of Entity")
    _check_entities(g, "entities", state.entities, max(w, h), packed.get("@entities"))
    types = {e.type for e in state.entities}
    if PLAYER not in types:
        raise ProcgenStateError(
            f"{g} state: entities: no PLAYER entity (type 0); Procgen aborts the process without one"
        )
    for type_id, label in _REQUIRED_TYPES.get(g, ()):
        if type_id not in types:
            raise ProcgenStateError(
                f"{g} state: entities: no {label} entity (type {type_id}); Procgen aborts the process without one"
            )
    _check_tail(state, g, packed)
    return state


def _check_tail(state: ProcgenState, g: str, packed: Mapping[str, bytes]) -> None:
    tail, base = state.tail, state.base
    if g in _WALL_THEMES and not 0 <= tail.wall_theme < _WALL_THEMES[g]:
        raise ProcgenStateError(f"{g} state: wall_theme = {tail.wall_theme}; {g} has {_WALL_THEMES[g]} wall themes")
    if g == "heist":
        keyed = [e.image_theme for e in state.entities if e.type in (1, 2, 11)]
        if keyed and max(keyed) >= len(tail.has_keys):
            raise ProcgenStateError(
                f"{g} state: has_keys has {len(tail.has_keys)} entries but a key or door has theme {max(keyed)}; "
                "Procgen indexes has_keys by it unchecked"
            )
    elif g == "starpilot":
        times = [s.spawn_time for s in tail.spawners]
        if any(a < b for a, b in zip(times, times[1:])):
            raise ProcgenStateError(
                f"{g} state: spawners must be sorted by spawn_time, descending (Procgen pops from the back)"
            )
        if times and times[-1] < state.header.cur_time:
            raise ProcgenStateError(
                f"{g} state: spawners: spawn_time {times[-1]} is before cur_time {state.header.cur_time}; it would stall every later spawner"
            )
        _check_entities(g, "spawners", tail.spawners, max(base.main_width, base.main_height), packed.get("spawners"))
    elif g == "chaser":
        if tail.free_cells and not (0 <= min(tail.free_cells) and max(tail.free_cells) < base.grid_size):
            raise ProcgenStateError(f"{g} state: free_cells holds a cell index outside the {base.grid_size}-cell grid")
    elif g == "bossfight":
        if not tail.attack_modes or not all(0 <= m < 4 for m in tail.attack_modes):
            raise ProcgenStateError(f"{g} state: attack_modes must be a non-empty list of modes 0-3")
        for label in ("player_laser_theme", "boss_laser_theme"):
            if not 0 <= getattr(tail, label) < 3:
                raise ProcgenStateError(f"{g} state: {label} = {getattr(tail, label)}; there are 3 laser themes")
    elif g == "plunder":
        n = len(tail.lane_directions)
        if len(tail.lane_vels) != n or tail.num_lanes != n:
            raise ProcgenStateError(f"{g} state: num_lanes, lane_directions and lane_vels must agree")
        if not all(0 <= v < len(tail.target_bools) for v in tail.image_permutation):
            raise ProcgenStateError(f"{g} state: image_permutation indexes outside target_bools")
        if not 0 < tail.num_current_ship_types <= len(tail.image_permutation):
            raise ProcgenStateError(f"{g} state: num_current_ship_types = {tail.num_current_ship_types} out of range")
    elif g == "leaper":
        h = base.main_height
        road, water = len(tail.road_lane_speeds), len(tail.water_lane_speeds)
        if not (0 <= tail.bottom_road_y and tail.bottom_road_y + road <= tail.bottom_water_y
                and tail.bottom_water_y + water < tail.goal_y <= h):  # fmt: skip
            raise ProcgenStateError(
                f"{g} state: lanes do not fit: bottom_road_y {tail.bottom_road_y} + {road} road, "
                f"bottom_water_y {tail.bottom_water_y} + {water} water, goal_y {tail.goal_y}, height {h}"
            )
        if not all(math.isfinite(v) and v != 0 for v in (*tail.road_lane_speeds, *tail.water_lane_speeds)):
            raise ProcgenStateError(f"{g} state: lane speeds must be finite and non-zero")
    elif g == "maze":
        if tail.world_dim != base.main_width or not (3 <= tail.maze_dim <= tail.world_dim and tail.maze_dim % 2 == 1):
            raise ProcgenStateError(
                f"{g} state: maze_dim = {tail.maze_dim}, world_dim = {tail.world_dim}; expected an odd maze inside the world"
            )


def checked_state_bytes(state: ProcgenState, *, game: str | None = None, distribution_mode: int | None = None) -> bytes:
    """:func:`validate` then :func:`encode`: the bytes are safe to hand to ``set_state``.

    The encode runs first and strictly (struct rejects every int field that is not a 32-bit
    int), so the validator skips its own int checks; on an encode failure the full validator
    runs to name the bad field.
    """
    if not isinstance(state, ProcgenState):
        raise ProcgenStateError(f"expected a ProcgenState, got {type(state).__name__}")
    packed: dict[str, bytes] = {}
    try:
        data = codec.encode(state, strict=True, entity_blobs=packed)
    except ProcgenStateError:
        validate(state, game=game, distribution_mode=distribution_mode)  # names the field
        raise
    _validate(state, game, distribution_mode, check_ints=False, packed=packed)
    return data
