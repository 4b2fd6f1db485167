"""Procgen state codec: decode ``get_state`` bytes into typed structures, encode them back.

* :class:`ProcgenState` — one decoded state: :class:`Header`, :class:`BaseGame`, the entity list,
  the :class:`Grid` and the per-game tail (one dataclass per game, :data:`TAIL_TYPES`).
* :class:`Entity`, :class:`Grid`, :class:`RandGen` — the building blocks.
* :func:`decode` / :func:`encode` — bytes ⇄ :class:`ProcgenState`; ``encode(decode(b)) == b``
  for every state the ``procgen-mirror`` 0.10.7 wheel writes (serialize version 0).
* :data:`HEADER_LAYOUT`, :data:`BASE_LAYOUT`, :data:`TAIL_LAYOUTS`, :data:`ENTITY_FIELDS` — the
  field names and kinds in serialization order (what :mod:`~curriculum_envs.procgen_suite.validation`
  checks field by field).

Whether Procgen can load a state is :mod:`curriculum_envs.procgen_suite.validation`'s question:
the codec only reads and writes the layout.

The layout (little-endian; int, float and bool are 4 bytes; a string or vector is an int length
then its items; a RandGen is ``is_seeded`` plus the text form of a ``std::mt19937``; a state ends
with the int 0xCAFECAFE) was read in Procgen's ``serialize`` methods and is pinned to the wheel's
version by the round-trip self-test (``tests/curriculum_envs/procgen_suite/test_procgen_codec.py``).

Example:
    >>> from procgen import ProcgenGym3Env
    >>> env = ProcgenGym3Env(num=1, env_name="maze", distribution_mode="easy", rand_seed=0)
    >>> raw = env.get_state()[0]
    >>> state = decode(raw)
    >>> state.header.game_name, type(state.tail).__name__, state.tail.world_dim
    ('maze', 'MazeTail', 15)
    >>> encode(state) == raw
    True
"""

from __future__ import annotations

import dataclasses
import operator
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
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
    "HEADER_LAYOUT",
    "BASE_LAYOUT",
    "TAIL_LAYOUTS",
    "ENTITY_FIELDS",
    "ENTITY_STRUCT",
    "decode",
    "encode",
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


ENTITY_FIELDS: tuple[tuple[str, str], ...] = (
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
ENTITY_STRUCT = struct.Struct("<" + "".join(kind for _, kind in ENTITY_FIELDS))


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


_ENTITY_GETTER = operator.attrgetter(*(name for name, _ in ENTITY_FIELDS))
assert len(ENTITY_FIELDS) == 31 and ENTITY_STRUCT.size == 124


# ------------------------------------------------------------------------------ layouts
# Field kinds: i int32, f float32, b bool (int 0/1), s string, rng RandGen, vi/vf/vb vectors,
# ents a vector of entities, grid the Grid. Names and order follow Procgen's serialize methods.
HEADER_LAYOUT: tuple[tuple[str, str], ...] = (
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
BASE_LAYOUT: tuple[tuple[str, str], ...] = (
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

TAIL_LAYOUTS: dict[str, tuple[tuple[str, str], ...]] = {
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
    "Header", HEADER_LAYOUT, "Game::serialize: version, game name, options, seeds, generators, step data."
)
BaseGame = _make_dataclass(
    "BaseGame", BASE_LAYOUT, "BasicAbstractGame::serialize fields (entities and grid held by ProcgenState)."
)
TAIL_TYPES: dict[str, type] = {
    game: _make_dataclass(f"{game.capitalize()}Tail", layout, f"The fields {game}.cpp serializes after the base.")
    for game, layout in TAIL_LAYOUTS.items()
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


_HEADER_OPS = _compile(HEADER_LAYOUT)
_BASE_OPS = _compile(BASE_LAYOUT)
_TAIL_OPS = {game: _compile(layout) for game, layout in TAIL_LAYOUTS.items()}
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
        n = self.count(ENTITY_STRUCT.size)
        end = self.pos + n * ENTITY_STRUCT.size
        ents = [Entity(*fields) for fields in ENTITY_STRUCT.iter_unpack(self.buf[self.pos : end])]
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
    ops: list[tuple],
    obj: Any,
    extra: Mapping[str, Any],
    parts: list[bytes],
    strict: bool = False,
    packed: dict | None = None,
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
                parts.append(
                    st.pack(*(int(getattr(obj, n)) if k != "f" else getattr(obj, n) for n, k in zip(names, kinds)))
                )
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
            pack = ENTITY_STRUCT.pack
            blob = b"".join([pack(*e.astuple()) for e in value])
            parts.append(blob)
            if packed is not None:
                packed[name] = blob
        elif kind == "grid":
            data = np.ascontiguousarray(value.data, dtype="<i4")
            parts.append(struct.pack("<iii", int(value.w), int(value.h), data.shape[0]))
            parts.append(data.tobytes())


def encode(state: ProcgenState, *, strict: bool = False, entity_blobs: dict[str, bytes] | None = None) -> bytes:
    """Encode a state to the bytes Procgen's ``set_state`` reads (no validation: see
    :func:`~curriculum_envs.procgen_suite.validation.checked_state_bytes`).

    ``strict``: int fields must already be 32-bit ints (no truncation by ``int()``), so a
    successful strict encode proves every int field representable. ``entity_blobs``: receives
    each entity vector's packed items by field name (``"@entities"``, StarPilot's
    ``"spawners"``), so a validator can range-check the very bytes Procgen will read.
    """
    packed = entity_blobs
    parts: list[bytes] = []
    try:
        _write(_HEADER_OPS, state.header, {}, parts, strict, packed)
        _write(_BASE_OPS, state.base, {"@entities": state.entities, "@grid": state.grid}, parts, strict, packed)
        _write(_TAIL_OPS[state.header.game_name], state.tail, {}, parts, strict, packed)
    except (struct.error, TypeError, ValueError, OverflowError, AttributeError, KeyError) as exc:
        raise ProcgenStateError(f"{getattr(state.header, 'game_name', '?')} state: cannot encode: {exc}") from None
    parts.append(_UINT.pack(END_OF_BUFFER))
    return b"".join(parts)
