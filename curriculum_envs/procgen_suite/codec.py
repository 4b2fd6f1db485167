"""Procgen state codec: decode ``get_state`` bytes into typed structures, encode them back.

* :class:`ProcgenState` — one decoded state: :class:`Header`, :class:`BaseGame`, the entity list,
  the :class:`Grid` and the per-game tail (one dataclass per game, :data:`TAIL_TYPES`).
* :class:`Entity`, :class:`Grid`, :class:`RandGen` — the building blocks.
* :func:`decode` / :func:`encode` — bytes ⇄ :class:`ProcgenState`; ``encode(decode(b)) == b``
  for every state the ``procgen-mirror`` 0.10.7 wheel writes (serialize version 0).
* :func:`validate` — rejects, with :class:`ProcgenStateError` naming the field, every state that
  would make Procgen abort the process in ``set_state`` or in the steps after it.
* :func:`checked_state_bytes` — validate then encode: the only door to ``set_state``.

The layout (little-endian; int, float and bool are 4 bytes; a string or vector is an int length
then its items; a RandGen is ``is_seeded`` plus the text form of a ``std::mt19937``; a state ends
with the int 0xCAFECAFE) was read in Procgen's ``serialize`` methods and is pinned to the wheel's
version by the round-trip self-test (``tests/test_procgen_codec.py``).

Procgen's ``deserialize`` calls ``fassert``, which exits the whole Python process on a malformed
state. :func:`validate` checks, in Python and before any byte reaches Procgen: the game name and
version, option values, both random generators, every length, the grid shape, the required
entities of each game (PLAYER everywhere, BOSS and SHIELDS in BossFight, GOAL in Jumper), entity
image types and themes against each game's asset table, finite entity coordinates, the background
index, wall themes, Heist's key themes, StarPilot's spawner order and Chaser's cell indices.

Example:
    >>> from procgen import ProcgenGym3Env
    >>> env = ProcgenGym3Env(num=1, env_name="maze", distribution_mode="easy", rand_seed=0)
    >>> raw = env.get_state()[0]
    >>> state = decode(raw)
    >>> state.header.game_name, type(state.tail).__name__, state.tail.world_dim
    ('maze', 'MazeTail', 15)
    >>> encode(state) == raw
    True
    >>> state.entities = [e for e in state.entities if e.type != 0]  # drop the player
    >>> validate(state)
    Traceback (most recent call last):
    ...
    curriculum_envs.procgen_suite.codec.ProcgenStateError: maze state: entities: no PLAYER entity (type 0); Procgen aborts the process without one
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from curriculum_envs.errors import InvalidTaskError

__all__ = [
    "ProcgenStateError",
    "ProcgenState",
    "Header",
    "BaseGame",
    "Entity",
    "Grid",
    "RandGen",
    "TAIL_TYPES",
    "GAMES",
    "decode",
    "encode",
    "validate",
    "checked_state_bytes",
    "peek_game_name",
    "header_offsets",
    "END_OF_BUFFER",
    "SERIALIZE_VERSION",
    "PLAYER",
    "SPACE",
    "WALL_OBJ",
]

SERIALIZE_VERSION = 0
END_OF_BUFFER = 0xCAFECAFE
PLAYER = 0
SPACE = 100
WALL_OBJ = 51
INVALID_OBJ = -1
USE_ASSET_THRESHOLD = 100
MAX_IMAGE_THEMES = 10
NUM_ACTIONS = 15

GAMES: tuple[str, ...] = (
    "bigfish", "bossfight", "caveflyer", "chaser", "climber", "coinrun", "dodgeball", "fruitbot",
    "heist", "jumper", "leaper", "maze", "miner", "ninja", "plunder", "starpilot",
)  # fmt: skip
"""The 16 Procgen games, in Procgen's own order."""


class ProcgenStateError(InvalidTaskError):
    """A Procgen state is malformed or would make Procgen abort; the message names the field."""


# --------------------------------------------------------------------------- building blocks
@dataclass(slots=True)
class RandGen:
    """Procgen's ``RandGen``: ``is_seeded`` plus the text form of its ``std::mt19937``."""

    is_seeded: int
    state: str


@dataclass(slots=True)
class Grid:
    """The tile grid: ``data[x + y * w]`` holds the object id of cell (x, y); y grows upwards."""

    w: int
    h: int
    data: np.ndarray  # int32, shape (w * h,)

    def get(self, x: int, y: int) -> int:
        """The tile id at (x, y)."""
        return int(self.data[x + y * self.w])

    def set(self, x: int, y: int, value: int) -> None:
        """Set the tile id at (x, y)."""
        self.data[x + y * self.w] = value

    def as_array(self) -> np.ndarray:
        """A (h, w) view, row 0 at the bottom of the level."""
        return self.data.reshape(self.h, self.w)


_ENTITY_FIELDS: tuple[tuple[str, str], ...] = (
    ("x", "f"), ("y", "f"), ("vx", "f"), ("vy", "f"), ("rx", "f"), ("ry", "f"),
    ("type", "i"), ("image_type", "i"), ("image_theme", "i"), ("render_z", "i"),
    ("will_erase", "i"), ("collides_with_entities", "i"),
    ("collision_margin", "f"), ("rotation", "f"), ("vrot", "f"),
    ("is_reflected", "i"), ("fire_time", "i"), ("spawn_time", "i"), ("life_time", "i"),
    ("expire_time", "i"), ("use_abs_coords", "i"),
    ("friction", "f"), ("smart_step", "i"), ("avoids_collisions", "i"), ("auto_erase", "i"),
    ("alpha", "f"), ("health", "f"), ("theta", "f"), ("grow_rate", "f"), ("alpha_decay", "f"),
    ("climber_spawn_x", "f"),
)  # fmt: skip
_ENTITY_STRUCT = struct.Struct("<" + "".join(kind for _, kind in _ENTITY_FIELDS))
_ENTITY_FLOATS = tuple(name for name, kind in _ENTITY_FIELDS if kind == "f")


@dataclass(slots=True)
class Entity:
    """One Procgen entity (31 fields, 124 bytes), in serialization order."""

    x: float
    y: float
    vx: float
    vy: float
    rx: float
    ry: float
    type: int
    image_type: int
    image_theme: int
    render_z: int
    will_erase: int
    collides_with_entities: int
    collision_margin: float
    rotation: float
    vrot: float
    is_reflected: int
    fire_time: int
    spawn_time: int
    life_time: int
    expire_time: int
    use_abs_coords: int
    friction: float
    smart_step: int
    avoids_collisions: int
    auto_erase: int
    alpha: float
    health: float
    theta: float
    grow_rate: float
    alpha_decay: float
    climber_spawn_x: float

    def astuple(self) -> tuple:
        """Every field, in the order of the serialized state."""
        return _ENTITY_GETTER(self)

    def copy(self) -> Entity:
        """An independent copy of this entity."""
        return Entity(*self.astuple())


_ENTITY_GETTER = operator.attrgetter(*(name for name, _ in _ENTITY_FIELDS))
assert len(_ENTITY_FIELDS) == 31 and _ENTITY_STRUCT.size == 124


# ------------------------------------------------------------------------------ layouts
# Field kinds: i int32, f float32, b bool (int 0/1), s string, rng RandGen, vi/vf/vb vectors,
# ents a vector of entities, grid the Grid. Names and order follow Procgen's serialize methods.
_HEADER_LAYOUT: tuple[tuple[str, str], ...] = (
    ("version", "i"), ("game_name", "s"),
    ("paint_vel_info", "i"), ("use_generated_assets", "i"), ("use_monochrome_assets", "i"),
    ("restrict_themes", "i"), ("use_backgrounds", "i"), ("center_agent", "i"), ("debug_mode", "i"),
    ("distribution_mode", "i"), ("use_sequential_levels", "i"), ("use_easy_jump", "i"),
    ("plain_assets", "i"), ("physics_mode", "i"),
    ("grid_step", "i"), ("level_seed_low", "i"), ("level_seed_high", "i"), ("game_type", "i"),
    ("game_n", "i"), ("level_seed_rand_gen", "rng"), ("rand_gen", "rng"),
    ("reward", "f"), ("done", "i"), ("level_complete", "i"), ("action", "i"), ("timeout", "i"),
    ("current_level_seed", "i"), ("prev_level_seed", "i"), ("episodes_remaining", "i"),
    ("episode_done", "i"), ("last_reward_timer", "i"), ("last_reward", "f"),
    ("default_action", "i"), ("fixed_asset_seed", "i"), ("cur_time", "i"),
    ("is_waiting_for_step", "i"),
)  # fmt: skip

# The entity vector sits between grid_size and use_procgen_background; the grid ends the base.
_BASE_LAYOUT: tuple[tuple[str, str], ...] = (
    ("grid_size", "i"), ("@entities", "ents"),
    ("use_procgen_background", "i"), ("background_index", "i"), ("bg_tile_ratio", "f"),
    ("bg_pct_x", "f"), ("char_dim", "f"), ("last_move_action", "i"), ("move_action", "i"),
    ("special_action", "i"), ("mixrate", "f"), ("maxspeed", "f"), ("max_jump", "f"),
    ("action_vx", "f"), ("action_vy", "f"), ("action_vrot", "f"), ("center_x", "f"),
    ("center_y", "f"), ("random_agent_start", "i"), ("has_useful_vel_info", "i"),
    ("step_rand_int", "i"), ("asset_rand_gen", "rng"), ("main_width", "i"), ("main_height", "i"),
    ("out_of_bounds_object", "i"), ("unit", "f"), ("view_dim", "f"), ("x_off", "f"),
    ("y_off", "f"), ("visibility", "f"), ("min_visibility", "f"), ("@grid", "grid"),
)  # fmt: skip

_TAIL_LAYOUTS: dict[str, tuple[tuple[str, str], ...]] = {
    "bigfish": (("fish_eaten", "i"), ("r_inc", "f")),
    "bossfight": (
        ("attack_modes", "vi"), ("last_fire_time", "i"), ("time_to_swap", "i"),
        ("invulnerable_duration", "i"), ("vulnerable_duration", "i"), ("num_rounds", "i"),
        ("round_num", "i"), ("round_health", "i"), ("boss_vel_timeout", "i"),
        ("curr_vel_timeout", "i"), ("attack_mode", "i"), ("player_laser_theme", "i"),
        ("boss_laser_theme", "i"), ("damaged_until_time", "i"), ("shields_are_up", "b"),
        ("barriers_moves_right", "b"), ("base_fire_prob", "f"), ("boss_bullet_vel", "f"),
        ("barrier_vel", "f"), ("barrier_spawn_prob", "f"), ("rand_pct", "f"),
        ("rand_fire_pct", "f"), ("rand_pct_x", "f"), ("rand_pct_y", "f"),
    ),
    "caveflyer": (),
    "chaser": (
        ("free_cells", "vi"), ("is_space_vec", "vb"), ("eat_timeout", "i"), ("egg_timeout", "i"),
        ("eat_time", "i"), ("total_enemies", "i"), ("total_orbs", "i"), ("orbs_collected", "i"),
        ("maze_dim", "i"),
    ),
    "climber": (
        ("has_support", "b"), ("facing_right", "b"), ("coin_quota", "i"), ("coins_collected", "i"),
        ("wall_theme", "i"), ("gravity", "f"), ("air_control", "f"),
    ),
    "coinrun": (
        ("last_agent_y", "f"), ("wall_theme", "i"), ("has_support", "b"), ("facing_right", "b"),
        ("is_on_crate", "b"), ("gravity", "f"), ("air_control", "f"),
    ),
    "dodgeball": (
        ("min_dim", "f"), ("hard_min_dim", "f"), ("ball_vscale", "f"), ("ball_r", "f"),
        ("last_fire_time", "i"), ("num_enemies", "i"), ("enemy_fire_delay", "i"),
    ),
    "fruitbot": (("min_dim", "f"), ("bullet_vscale", "f"), ("last_fire_time", "i")),
    "heist": (("num_keys", "i"), ("world_dim", "i"), ("has_keys", "vb")),
    "jumper": (
        ("jump_count", "i"), ("jump_delta", "i"), ("jump_time", "i"), ("has_support", "b"),
        ("facing_right", "b"), ("wall_theme", "i"), ("compass_dim", "f"),
    ),
    "leaper": (
        ("bottom_road_y", "i"), ("road_lane_speeds", "vf"), ("bottom_water_y", "i"),
        ("water_lane_speeds", "vf"), ("goal_y", "i"),
    ),
    "maze": (("maze_dim", "i"), ("world_dim", "i")),
    "miner": (("diamonds_remaining", "i"),),
    "ninja": (
        ("has_support", "b"), ("facing_right", "b"), ("last_fire_time", "i"), ("wall_theme", "i"),
        ("gravity", "f"), ("air_control", "f"), ("jump_charge", "f"), ("jump_charge_inc", "f"),
    ),
    "plunder": (
        ("last_fire_time", "i"), ("lane_directions", "vb"), ("target_bools", "vb"),
        ("image_permutation", "vi"), ("lane_vels", "vf"), ("num_lanes", "i"),
        ("num_current_ship_types", "i"), ("targets_hit", "i"), ("target_quota", "i"),
        ("juice_left", "f"), ("r_scale", "f"), ("spawn_prob", "f"), ("legend_r", "f"),
        ("min_agent_x", "f"),
    ),
    "starpilot": (("spawners", "ents"),),
}  # fmt: skip

_PY_TYPES = {"i": int, "f": float, "b": bool, "s": str, "rng": RandGen, "vi": list[int],
             "vf": list[float], "vb": list[bool], "ents": list[Entity]}  # fmt: skip


def _make_dataclass(name: str, layout: Sequence[tuple[str, str]], doc: str) -> type:
    fields = [(n, _PY_TYPES[k]) for n, k in layout if not n.startswith("@")]
    cls = dataclasses.make_dataclass(name, fields, slots=True)
    cls.__module__ = __name__
    cls.__qualname__ = name
    cls.__doc__ = doc
    return cls


Header = _make_dataclass(
    "Header", _HEADER_LAYOUT, "Game::serialize: version, game name, options, seeds, generators, step data."
)
BaseGame = _make_dataclass(
    "BaseGame", _BASE_LAYOUT, "BasicAbstractGame::serialize fields (entities and grid held by ProcgenState)."
)
TAIL_TYPES: dict[str, type] = {
    game: _make_dataclass(f"{game.capitalize()}Tail", layout, f"The fields {game}.cpp serializes after the base.")
    for game, layout in _TAIL_LAYOUTS.items()
}
"""Per-game tail dataclass, e.g. ``TAIL_TYPES["leaper"]`` has ``road_lane_speeds`` and ``goal_y``."""


@dataclass(slots=True)
class ProcgenState:
    """A decoded Procgen state. Edit it in place, then :func:`checked_state_bytes` it."""

    header: Any  # Header
    base: Any  # BaseGame
    entities: list[Entity]
    grid: Grid
    tail: Any  # TAIL_TYPES[game]

    @property
    def game(self) -> str:
        """Procgen's name of the game this state belongs to."""
        return self.header.game_name

    def entities_of_type(self, *types: int) -> list[Entity]:
        """The entities whose type is one of ``types``."""
        return [e for e in self.entities if e.type in types]

    def agent(self) -> Entity:
        """The first PLAYER entity (the one Procgen binds as the agent)."""
        for entity in self.entities:
            if entity.type == PLAYER:
                return entity
        raise ProcgenStateError(f"{self.game} state: entities: no PLAYER entity")


# -------------------------------------------------------------------------------- decoding
_INT = struct.Struct("<i")
_UINT = struct.Struct("<I")
_SCALAR_KINDS = {"i": "i", "f": "f", "b": "i"}


def _compile(layout: Sequence[tuple[str, str]]) -> list[tuple]:
    """Group runs of scalar fields into one Struct each: [("run", Struct, names, kinds) | (kind, name)]."""
    ops: list[tuple] = []
    run: list[tuple[str, str]] = []

    def flush() -> None:
        if run:
            fmt = "<" + "".join(_SCALAR_KINDS[k] for _, k in run)
            ops.append(("run", struct.Struct(fmt), tuple(n for n, _ in run), tuple(k for _, k in run)))
            run.clear()

    for name, kind in layout:
        if kind in _SCALAR_KINDS:
            run.append((name, kind))
        else:
            flush()
            ops.append((kind, name))
    flush()
    return ops


_HEADER_OPS = _compile(_HEADER_LAYOUT)
_BASE_OPS = _compile(_BASE_LAYOUT)
_TAIL_OPS = {game: _compile(layout) for game, layout in _TAIL_LAYOUTS.items()}
_MAX_COUNT = 1 << 22  # no vector in a real state comes near this: a guard against garbage lengths


class _Reader:
    __slots__ = ("buf", "pos", "game", "path")

    def __init__(self, buf: bytes) -> None:
        self.buf = buf
        self.pos = 0
        self.game = "?"
        self.path = ""

    def fail(self, what: str) -> ProcgenStateError:
        return ProcgenStateError(f"{self.game} state: {self.path}: {what} (at byte {self.pos} of {len(self.buf)})")

    def need(self, n: int) -> None:
        if self.pos + n > len(self.buf):
            raise self.fail(f"truncated: needs {n} more bytes")

    def count(self, item_size: int) -> int:
        self.need(4)
        (n,) = _INT.unpack_from(self.buf, self.pos)
        if n < 0 or n > _MAX_COUNT:
            raise self.fail(f"bad length {n}")
        self.pos += 4
        self.need(n * item_size)
        return n

    def string(self) -> str:
        n = self.count(1)
        text = self.buf[self.pos : self.pos + n].decode("latin-1")
        self.pos += n
        return text

    def array(self, fmt: str) -> list:
        n = self.count(4)
        values = list(struct.unpack_from(f"<{n}{fmt}", self.buf, self.pos))
        self.pos += 4 * n
        return values

    def entities(self) -> list[Entity]:
        n = self.count(_ENTITY_STRUCT.size)
        end = self.pos + n * _ENTITY_STRUCT.size
        ents = [Entity(*fields) for fields in _ENTITY_STRUCT.iter_unpack(self.buf[self.pos : end])]
        self.pos = end
        return ents

    def grid(self) -> Grid:
        self.need(8)
        w, h = struct.unpack_from("<ii", self.buf, self.pos)
        self.pos += 8
        n = self.count(4)
        data = np.frombuffer(self.buf, dtype="<i4", count=n, offset=self.pos).copy()
        self.pos += 4 * n
        return Grid(w, h, data)

    def read(self, ops: list[tuple], out: dict[str, Any]) -> None:
        for op in ops:
            if op[0] == "run":
                _, st, names, kinds = op
                self.path = names[0]
                self.need(st.size)
                values = st.unpack_from(self.buf, self.pos)
                self.pos += st.size
                for name, kind, value in zip(names, kinds, values):
                    out[name] = (value != 0) if kind == "b" else value
                continue
            kind, name = op
            self.path = name.lstrip("@")
            if kind == "s":
                out[name] = self.string()
            elif kind == "rng":
                self.need(4)
                (seeded,) = _INT.unpack_from(self.buf, self.pos)
                self.pos += 4
                out[name] = RandGen(seeded, self.string())
            elif kind == "vi":
                out[name] = self.array("i")
            elif kind == "vf":
                out[name] = self.array("f")
            elif kind == "vb":
                out[name] = [v != 0 for v in self.array("i")]
            elif kind == "ents":
                out[name] = self.entities()
            elif kind == "grid":
                out[name] = self.grid()
            else:  # pragma: no cover - layouts are static
                raise AssertionError(kind)


def header_offsets(raw: bytes) -> dict[str, int]:
    """Byte offset of every scalar header field of ``raw`` (they move with the RandGen texts).

    Used to patch one field of a known-good state in place (the seed jump) without a full
    decode / encode.
    """
    reader = _Reader(bytes(raw))
    offsets: dict[str, int] = {}
    for op in _HEADER_OPS:
        if op[0] == "run":
            for i, name in enumerate(op[2]):
                offsets[name] = reader.pos + 4 * i
        reader.read([op], {})
    return offsets


def peek_game_name(raw: bytes) -> str:
    """The game name written in a state's header (raises ProcgenStateError on garbage)."""
    reader = _Reader(bytes(raw))
    reader.path = "version"
    reader.need(4)
    reader.pos = 4
    reader.path = "game_name"
    return reader.string()


def decode(raw: bytes | bytearray | memoryview) -> ProcgenState:
    """Decode Procgen state bytes; raises :class:`ProcgenStateError` on a structural problem.

    Structural problems are truncation, bad lengths, an unknown game, a missing end marker or
    trailing bytes. Semantic checks (what would make Procgen abort) are :func:`validate`'s.
    """
    reader = _Reader(bytes(raw))
    values: dict[str, Any] = {}
    reader.read(_HEADER_OPS, values)
    game = values["game_name"]
    if game not in _TAIL_OPS:
        reader.path = "game_name"
        raise reader.fail(f"unknown game {game!r}; expected one of {', '.join(GAMES)}")
    reader.game = game
    header = Header(**values)
    values = {}
    reader.read(_BASE_OPS, values)
    entities = values.pop("@entities")
    grid = values.pop("@grid")
    base = BaseGame(**values)
    values = {}
    reader.read(_TAIL_OPS[game], values)
    tail = TAIL_TYPES[game](**values)
    reader.path = "end marker"
    reader.need(4)
    (marker,) = _UINT.unpack_from(reader.buf, reader.pos)
    if marker != END_OF_BUFFER:
        raise reader.fail(f"expected end marker 0x{END_OF_BUFFER:X}, got 0x{marker:X}")
    reader.pos += 4
    if reader.pos != len(reader.buf):
        raise reader.fail(f"{len(reader.buf) - reader.pos} trailing bytes after the end marker")
    return ProcgenState(header, base, entities, grid, tail)


# -------------------------------------------------------------------------------- encoding
def _write(
    ops: list[tuple], obj: Any, extra: Mapping[str, Any], parts: list[bytes], strict: bool = False, packed: dict | None = None
) -> None:
    # strict: int fields go to struct as they are, so a float or an out-of-range value raises
    # instead of being truncated by int(); packed: receives each entity vector's packed items
    # by field name (the validator range-checks those very bytes)
    for op in ops:
        if op[0] == "run":
            _, st, names, kinds = op
            if strict:
                parts.append(st.pack(*[getattr(obj, n) for n in names]))
            else:
                parts.append(st.pack(*(int(getattr(obj, n)) if k != "f" else getattr(obj, n) for n, k in zip(names, kinds))))
            continue
        kind, name = op
        value = extra[name] if name.startswith("@") else getattr(obj, name)
        if kind == "s":
            data = value.encode("latin-1")
            parts.append(_INT.pack(len(data)))
            parts.append(data)
        elif kind == "rng":
            data = value.state.encode("latin-1")
            parts.append(struct.pack("<ii", int(value.is_seeded), len(data)))
            parts.append(data)
        elif kind in ("vi", "vb"):
            parts.append(struct.pack(f"<i{len(value)}i", len(value), *(value if strict else (int(v) for v in value))))
        elif kind == "vf":
            parts.append(struct.pack(f"<i{len(value)}f", len(value), *value))
        elif kind == "ents":
            parts.append(_INT.pack(len(value)))
            pack = _ENTITY_STRUCT.pack
            blob = b"".join([pack(*e.astuple()) for e in value])
            parts.append(blob)
            if packed is not None:
                packed[name] = blob
        elif kind == "grid":
            data = np.ascontiguousarray(value.data, dtype="<i4")
            parts.append(struct.pack("<iii", int(value.w), int(value.h), data.shape[0]))
            parts.append(data.tobytes())


def encode(state: ProcgenState, *, strict: bool = False) -> bytes:
    """Encode a state to the bytes Procgen's ``set_state`` reads (no validation: see
    :func:`checked_state_bytes`). ``strict``: int fields must already be 32-bit ints (no
    truncation by ``int()``), which :func:`checked_state_bytes` relies on."""
    return _encode(state, strict, None)


def _encode(state: ProcgenState, strict: bool, packed: dict | None) -> bytes:
    parts: list[bytes] = []
    try:
        _write(_HEADER_OPS, state.header, {}, parts, strict, packed)
        _write(_BASE_OPS, state.base, {"@entities": state.entities, "@grid": state.grid}, parts, strict, packed)
        _write(_TAIL_OPS[state.header.game_name], state.tail, {}, parts, strict, packed)
    except (struct.error, TypeError, ValueError, OverflowError, AttributeError, KeyError) as exc:
        raise ProcgenStateError(f"{getattr(state.header, 'game_name', '?')} state: cannot encode: {exc}") from None
    parts.append(_UINT.pack(END_OF_BUFFER))
    return b"".join(parts)


# ------------------------------------------------------------------------------ validation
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
_REQUIRED_TYPES: dict[str, tuple[tuple[int, str], ...]] = {"bossfight": ((2, "BOSS"), (3, "SHIELDS")), "jumper": ((1, "GOAL"),)}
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
        raise ProcgenStateError(f"{game} state: {name}.is_seeded is {gen.is_seeded!r}; Procgen asserts a seeded generator")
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
    for name, kind in _ENTITY_FIELDS:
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
            if not _MIN_RADIUS <= getattr(entity, name) <= _RADIUS_FACTOR * size:
                raise ProcgenStateError(
                    f"{game} state: {where}.{name} = {getattr(entity, name)!r}; expected {_MIN_RADIUS} to "
                    f"{_RADIUS_FACTOR}× the world size {size} (tiny or huge radii stall drawing and collisions)"
                )
        for name in ("vx", "vy"):
            if abs(getattr(entity, name)) > _MAX_SPEED:
                raise ProcgenStateError(
                    f"{game} state: {where}.{name} = {getattr(entity, name)!r}; expected |{name}| <= {_MAX_SPEED} "
                    "(Procgen sub-steps movement 4·|v| times)"
                )
        for name in ("x", "y"):
            if abs(getattr(entity, name)) > _POSITION_FACTOR * size + _POSITION_MARGIN:
                raise ProcgenStateError(f"{game} state: {where}.{name} = {getattr(entity, name)!r} is far outside the world")
    limit = _THEMES[game].get(image_type)
    if limit is None:
        limit = 1 if abs(image_type) in _RESERVED_SINGLE_IMAGE else MAX_IMAGE_THEMES
    if not 0 <= entity.image_theme < limit:
        raise ProcgenStateError(
            f"{game} state: {where}.image_theme = {entity.image_theme} out of range for image type "
            f"{image_type}: {game} has {limit} theme(s) for it"
        )


def _theme_limits(game: str) -> np.ndarray:
    limits = np.full(USE_ASSET_THRESHOLD, MAX_IMAGE_THEMES, dtype=np.int64)
    limits[list(_RESERVED_SINGLE_IMAGE)] = 1
    for image_type, count in _THEMES[game].items():
        limits[image_type] = count
    return limits


_THEME_LIMITS = {game: _theme_limits(game) for game in _THEMES}
_ENTITY_INT_COLUMNS = np.array([kind == "i" for _, kind in _ENTITY_FIELDS])
_ENTITY_NAMES = [name for name, _ in _ENTITY_FIELDS]
_IMAGE_TYPE_COLUMN = _ENTITY_NAMES.index("image_type")
_IMAGE_THEME_COLUMN = _IMAGE_TYPE_COLUMN + 1
_RADIUS_COLUMNS = [_ENTITY_NAMES.index("rx"), _ENTITY_NAMES.index("ry")]
_SPEED_COLUMNS = [_ENTITY_NAMES.index("vx"), _ENTITY_NAMES.index("vy")]
_POSITION_COLUMNS = [_ENTITY_NAMES.index("x"), _ENTITY_NAMES.index("y")]
# Geometry bounds, generous around what vanilla play shows (radii 0.003-8.9, |v| <= 1.7,
# positions within a few world sizes) and tight enough that no loop in Procgen runs away.
_MIN_RADIUS = 1e-3
_RADIUS_FACTOR = 4
_MAX_SPEED = 64.0
_POSITION_FACTOR = 4
_POSITION_MARGIN = 64


_ENTITY_FLOAT_INDEX = np.flatnonzero(~_ENTITY_INT_COLUMNS)


@functools.lru_cache(maxsize=64)
def _float_bounds(size: int) -> tuple[np.ndarray, np.ndarray]:
    """[low, high] of each float field of an entity in a world of ``size`` cells (the ranges
    :func:`_check_entity` checks field by field), in the order of ``_ENTITY_FLOAT_INDEX``."""
    low, high = np.full(len(_ENTITY_FIELDS), -1e9), np.full(len(_ENTITY_FIELDS), 1e9)
    low[_RADIUS_COLUMNS], high[_RADIUS_COLUMNS] = _MIN_RADIUS, _RADIUS_FACTOR * size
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
        pack = _ENTITY_STRUCT.pack
        try:
            blob = b"".join([pack(*e.astuple()) for e in entities])
        except (struct.error, TypeError, ValueError, OverflowError, AttributeError):
            ok = False
    if ok:
        n = len(entities)
        ints = np.frombuffer(blob, dtype="<i4").reshape(n, len(_ENTITY_FIELDS))
        floats = np.frombuffer(blob, dtype="<f4").reshape(n, len(_ENTITY_FIELDS))[:, _ENTITY_FLOAT_INDEX]
        low, high = _float_bounds(size)
        image_type, theme = ints[:, _IMAGE_TYPE_COLUMN], ints[:, _IMAGE_THEME_COLUMN]
        ok = bool(((floats >= low) & (floats <= high)).all()) and bool(
            ((image_type >= 0) & (image_type < USE_ASSET_THRESHOLD)).all()
        )  # NaN fails both comparisons
        if ok:
            limit = _THEME_LIMITS[game][image_type]
            ok = bool(((theme >= 0) & (theme < limit)).all())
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
    state: ProcgenState, game: str | None, distribution_mode: int | None, *, check_ints: bool, packed: Mapping[str, bytes] | None = None
) -> ProcgenState:
    """:func:`validate`; ``check_ints=False`` when a strict encode has just proven every int
    field a 32-bit int (:func:`checked_state_bytes`), the one check that encode repeats, and
    ``packed`` the entity vectors that encode packed (checked as they will be read)."""
    packed = packed or {}
    if not isinstance(state, ProcgenState):
        raise ProcgenStateError(f"expected a ProcgenState, got {type(state).__name__}")
    header, base, tail = state.header, state.base, state.tail
    name = header.game_name
    if name not in _TAIL_LAYOUTS:
        raise ProcgenStateError(f"state: game_name {name!r} is not a Procgen game; expected one of {', '.join(GAMES)}")
    if game is not None and name != game:
        raise ProcgenStateError(f"{name} state: game_name is {name!r} but the env runs {game!r}; Procgen aborts on a mismatch")
    if not isinstance(tail, TAIL_TYPES[name]):
        raise ProcgenStateError(f"{name} state: tail is a {type(tail).__name__}, expected {TAIL_TYPES[name].__name__}")
    g = name
    if check_ints:
        _check_ints(g, "header", header, _HEADER_LAYOUT)
        _check_ints(g, "base", base, _BASE_LAYOUT)
        _check_ints(g, "tail", tail, _TAIL_LAYOUTS[g])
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
        raise ProcgenStateError(f"{g} state: timeout = {header.timeout}, cur_time = {header.cur_time}; expected timeout > 0, cur_time >= 0")
    if header.episodes_remaining < 0:
        raise ProcgenStateError(f"{g} state: episodes_remaining = {header.episodes_remaining}; expected >= 0")
    if header.is_waiting_for_step != 0:
        raise ProcgenStateError(f"{g} state: is_waiting_for_step = {header.is_waiting_for_step}; Procgen asserts it is 0")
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
        raise ProcgenStateError(f"{g} state: grid is {getattr(grid, 'w', '?')} × {getattr(grid, 'h', '?')} but the world is {w} × {h}")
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
        raise ProcgenStateError(f"{g} state: grid holds object id {bad}; ids >= {USE_ASSET_THRESHOLD} other than SPACE abort drawing")
    # --- background
    n_bg = 1 if base.use_procgen_background else _BACKGROUNDS[g]
    if base.use_procgen_background not in (0, 1) or not 0 <= base.background_index < n_bg:
        raise ProcgenStateError(f"{g} state: background_index = {base.background_index}; {g} has {n_bg} background(s)")
    for label in ("unit", "view_dim", "x_off", "y_off", "visibility", "center_x", "center_y", "bg_pct_x",
                  "char_dim", "mixrate", "maxspeed", "max_jump", "action_vx", "action_vy", "action_vrot", "bg_tile_ratio"):  # fmt: skip
        if not math.isfinite(getattr(base, label)) or abs(getattr(base, label)) > 1e6:
            raise ProcgenStateError(f"{g} state: {label} = {getattr(base, label)!r}; expected a finite float")
    if not (1.0 <= base.visibility <= _MAX_DIM and 0.0 <= base.min_visibility <= _MAX_DIM):
        raise ProcgenStateError(
            f"{g} state: visibility = {base.visibility!r}, min_visibility = {base.min_visibility!r}; "
            f"expected visibility in [1, {_MAX_DIM}] (Procgen divides by it) and min_visibility in [0, {_MAX_DIM}]"
        )
    if abs(base.maxspeed) > _MAX_SPEED or abs(base.action_vx) > 1 or abs(base.action_vy) > 1:
        raise ProcgenStateError(f"{g} state: maxspeed / action_vx / action_vy out of range (|maxspeed| <= {_MAX_SPEED}, |action_v| <= 1)")
    # --- entities
    if not isinstance(state.entities, list) or not all(isinstance(e, Entity) for e in state.entities):
        raise ProcgenStateError(f"{g} state: entities must be a list of Entity")
    _check_entities(g, "entities", state.entities, max(w, h), packed.get("@entities"))
    types = {e.type for e in state.entities}
    if PLAYER not in types:
        raise ProcgenStateError(f"{g} state: entities: no PLAYER entity (type 0); Procgen aborts the process without one")
    for type_id, label in _REQUIRED_TYPES.get(g, ()):
        if type_id not in types:
            raise ProcgenStateError(f"{g} state: entities: no {label} entity (type {type_id}); Procgen aborts the process without one")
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
            raise ProcgenStateError(f"{g} state: spawners must be sorted by spawn_time, descending (Procgen pops from the back)")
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
            raise ProcgenStateError(f"{g} state: maze_dim = {tail.maze_dim}, world_dim = {tail.world_dim}; expected an odd maze inside the world")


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
        data = _encode(state, True, packed)
    except ProcgenStateError:
        validate(state, game=game, distribution_mode=distribution_mode)  # names the field
        raise
    _validate(state, game, distribution_mode, check_ints=False, packed=packed)
    return data
