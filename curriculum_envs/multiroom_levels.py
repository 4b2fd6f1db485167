"""MultiRoom levels as arrays: MiniGrid's own generator, its grid read into one code per cell.

* :class:`MultiRoomLevel` — one generated level: a 13×13 grid of cell codes, the agent's start
  and the goal.
* :class:`MultiRoomLevels` — makes the level of (rooms, level seed) exactly as
  :class:`~curriculum_envs.multiroom.ParametricMultiRoom` does, and keeps the most recent ones
  in a bounded LRU cache.
* :data:`CELL_ENCODING` and the other cell tables — what a code is in MiniGrid's
  ``(object, colour, state)`` encoding, and whether it can be seen through, walked on or toggled.

A level is MiniGrid's: a :class:`ParametricMultiRoom` runs its own ``_gen_grid`` with the room
count θ on a generator seeded as ``reset(options={"task": θ, "level_seed": s})`` seeds it
(gymnasium's ``PCG64(SeedSequence(s))``), and the resulting ``Grid`` is read cell by cell, so the
layouts are identical by construction. The only part served differently is
``np_random.integers``, which the generator calls about 600 times for a level of four rooms
(half of its time): :class:`ExactIntegers` computes the same numbers as numpy's ``Generator``
from the same PCG64 stream, without numpy's per-call overhead. It is checked against numpy when
first used; if numpy ever changed how it bounds integers, numpy's own generator is used instead.

Cell codes: one ``uint8`` per cell. Doors come in six colours, open (even code) or closed (odd
code), so a toggle is ``code ^ 1``. MultiRoom has no locked doors, keys or other objects; a
grid holding one is refused with an error naming it.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from minigrid.core.constants import COLOR_TO_IDX, OBJECT_TO_IDX

from curriculum_envs.multiroom import GRID_SIZE, ParametricMultiRoom

__all__ = [
    "MultiRoomLevel",
    "MultiRoomLevels",
    "ExactIntegers",
    "UNSEEN",
    "EMPTY",
    "WALL",
    "GOAL",
    "CELL_ENCODING",
    "CELL_TRANSPARENT",
    "CELL_PASSABLE",
    "CELL_DOOR",
    "door_code",
    "decode_cells",
]

UNSEEN, EMPTY, WALL, GOAL = 0, 1, 2, 3
"""Codes of a cell the agent cannot see, an empty cell, a wall and the goal."""

_FIRST_DOOR = 4
_COLOURS = sorted(COLOR_TO_IDX, key=COLOR_TO_IDX.get)  # red, green, blue, purple, yellow, grey


def door_code(colour: str, is_open: bool) -> int:
    """The code of a door of ``colour`` (a MiniGrid colour name), open or closed."""
    return _FIRST_DOOR + 2 * COLOR_TO_IDX[colour] + (0 if is_open else 1)


def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    count = _FIRST_DOOR + 2 * len(_COLOURS)
    encoding = np.zeros((count, 3), dtype=np.uint8)
    encoding[UNSEEN] = (OBJECT_TO_IDX["unseen"], 0, 0)
    encoding[EMPTY] = (OBJECT_TO_IDX["empty"], 0, 0)
    encoding[WALL] = (OBJECT_TO_IDX["wall"], COLOR_TO_IDX["grey"], 0)
    encoding[GOAL] = (OBJECT_TO_IDX["goal"], COLOR_TO_IDX["green"], 0)
    transparent = np.zeros(count, dtype=bool)
    passable = np.zeros(count, dtype=bool)
    door = np.zeros(count, dtype=bool)
    transparent[[EMPTY, GOAL]] = passable[[EMPTY, GOAL]] = True
    for colour in _COLOURS:
        for is_open in (True, False):
            code = door_code(colour, is_open)
            encoding[code] = (OBJECT_TO_IDX["door"], COLOR_TO_IDX[colour], 0 if is_open else 1)
            transparent[code] = passable[code] = is_open  # MiniGrid: see_behind = can_overlap = is_open
            door[code] = True
    for table in (encoding, transparent, passable, door):
        table.flags.writeable = False
    return encoding, transparent, passable, door


CELL_ENCODING, CELL_TRANSPARENT, CELL_PASSABLE, CELL_DOOR = _tables()
"""Per code: MiniGrid's ``(object, colour, state)``; whether the view passes it (MiniGrid's
``see_behind``); whether the agent may step on it (``can_overlap``, or an empty cell); whether
``toggle`` opens or closes it (every door here: none is locked)."""

_CODE_OF_ENCODING = {tuple(int(v) for v in CELL_ENCODING[code]): code for code in range(EMPTY, len(CELL_ENCODING))}


def _code_of(obj: Any) -> int:
    if obj is None:
        return EMPTY
    code = _CODE_OF_ENCODING.get(obj.encode())
    if code is None:
        raise ValueError(
            f"MultiRoom level holds a {obj.type} ({obj.color}, encoded {obj.encode()}) that the batched "
            "MultiRoom does not model: only empty cells, grey walls, the green goal and unlocked doors"
        )
    return code


def decode_cells(cells: np.ndarray) -> np.ndarray:
    """A grid of codes ``[y, x]`` as MiniGrid's ``Grid.encode()`` array ``[x, y, 3]``."""
    return CELL_ENCODING[cells].transpose(1, 0, 2)


@dataclass(frozen=True)
class MultiRoomLevel:
    """One MultiRoom level: ``cells`` (GRID_SIZE × GRID_SIZE codes, indexed ``[y, x]``, read-only),
    the agent's start ``agent_pos`` (x, y) and ``agent_dir`` (0 = east, clockwise), the goal's
    ``goal_pos`` (x, y), the number of ``rooms`` and MiniGrid's room records (``MultiRoom``
    objects: top, size, doors) as ``room_layout``."""

    cells: np.ndarray
    agent_pos: tuple[int, int]
    agent_dir: int
    goal_pos: tuple[int, int]
    rooms: int
    room_layout: tuple[Any, ...] = ()


class ExactIntegers:
    """``Generator.integers(low, high)`` of ``np.random.default_rng``-style PCG64, bit for bit.

    Seeded like gymnasium's ``seeding.np_random(seed)`` (``PCG64(SeedSequence(seed))``). numpy
    draws a bounded integer of range below 2**32 with Lemire's method on 32-bit words, the low
    half of each 64-bit PCG64 output first; this class reads those words from a block of raw
    outputs. Only what MiniGrid's generators call is provided: scalar ``integers(low, high)``.
    """

    __slots__ = ("_bits", "_words", "_next")

    _FIRST_BLOCK = 32  # 64-bit outputs drawn first; each refill draws twice as many as the last
    # (a one-room level takes about 20 words, a four-room one about 600)

    def __init__(self, seed: int) -> None:
        self._bits = np.random.PCG64(np.random.SeedSequence(seed))
        self._words: list[int] = []
        self._next = 0

    def _refill(self) -> None:
        block = max(self._FIRST_BLOCK, len(self._words))
        raw = self._bits.random_raw(block)
        words = np.empty(2 * block, dtype=np.uint64)
        words[0::2] = raw & 0xFFFFFFFF
        words[1::2] = raw >> 32
        self._words, self._next = words.tolist(), 0

    def integers(self, low: int, high: int) -> int:
        """A whole number in ``[low, high)``, the one numpy's ``Generator.integers`` would give."""
        low = int(low)
        span = int(high) - low  # numpy's rng + 1
        if span <= 0:
            raise ValueError(f"low >= high: integers({low}, {high})")
        if span == 1:
            return low  # numpy draws nothing for a single value
        if span > 0xFFFFFFFF:
            raise ValueError(f"ExactIntegers covers ranges below 2**32, got integers({low}, {high})")
        words, index = self._words, self._next
        if index >= len(words):
            self._refill()
            words, index = self._words, 0
        product = words[index] * span
        self._next = index + 1
        leftover = product & 0xFFFFFFFF
        if leftover < span:
            threshold = (0x100000000 - span) % span
            while leftover < threshold:
                if self._next >= len(self._words):
                    self._refill()
                product = self._words[self._next] * span
                self._next += 1
                leftover = product & 0xFFFFFFFF
        return low + (product >> 32)


def _exact_integers_match_numpy() -> bool:
    """Whether :class:`ExactIntegers` gives numpy's numbers (checked once, on a few hundred draws)."""
    from gymnasium.utils import seeding

    probe = np.random.default_rng(12345)
    for seed in (0, 1, 2**40 + 7):
        reference, exact = seeding.np_random(seed)[0], ExactIntegers(seed)
        for _ in range(200):
            low = int(probe.integers(-20, 20))
            high = low + int(probe.choice([2, 3, 4, 5, 7, 11, 3 * 2**30]))
            if int(reference.integers(low, high)) != exact.integers(low, high):
                return False
    return True


class MultiRoomLevels:
    """The MultiRoom level of (rooms, level seed), made by MiniGrid's generator, cached (LRU).

    Args:
        cache_size: how many levels to keep (about 200 bytes each); 0 disables the cache.
            Fresh level seeds never hit it; replayed levels (Robust PLR, ACCEL) and fixed
            evaluation sets do.

    Example:
        >>> levels = MultiRoomLevels()
        >>> level = levels.make(rooms=3, level_seed=7)
        >>> level.rooms, level.cells.shape, level.agent_dir in range(4)
        (3, (13, 13), True)
        >>> env = ParametricMultiRoom()
        >>> _ = env.reset(options={"task": [3], "level_seed": 7})
        >>> bool((decode_cells(level.cells) == env.grid.encode()).all()), level.agent_pos == tuple(env.agent_pos)
        (True, True)
    """

    def __init__(self, cache_size: int = 4096) -> None:
        if isinstance(cache_size, bool) or not isinstance(cache_size, (int, np.integer)) or cache_size < 0:
            raise ValueError(f"cache_size must be a non-negative integer, got {cache_size!r}")
        self.cache_size = int(cache_size)
        self._cache: OrderedDict[tuple[int, int], MultiRoomLevel] = OrderedDict()
        self._env = ParametricMultiRoom()
        self._exact: bool | None = None
        self.generated = 0
        """Levels generated (cache misses)."""

    def _seed_generator(self, level_seed: int) -> None:
        if self._exact is None:
            self._exact = _exact_integers_match_numpy()
        env = self._env
        if self._exact:
            ints = ExactIntegers(level_seed)
            env._rand_int = ints.integers  # MiniGrid's draws all go through _rand_int
        else:
            from gymnasium.utils import seeding

            env.__dict__.pop("_rand_int", None)
            env._np_random, _ = seeding.np_random(level_seed)

    def make(self, rooms: int, level_seed: int) -> MultiRoomLevel:
        """The level ``ParametricMultiRoom`` plays for task θ = (rooms,) and ``level_seed``."""
        key = (int(rooms), int(level_seed))
        level = self._cache.get(key)
        if level is not None:
            self._cache.move_to_end(key)
            return level
        env = self._env
        self._seed_generator(key[1])
        env.minNumRooms = env.maxNumRooms = env.rooms_target = key[0]
        env.agent_pos, env.agent_dir = (-1, -1), -1  # as MiniGridEnv.reset leaves them before _gen_grid
        env._gen_grid(env.width, env.height)  # ParametricMultiRoom's: checks the room count too
        codes: dict[int, int] = {}  # per object: MultiRoom draws every wall with one Wall instance
        cells = np.array(
            [
                EMPTY if obj is None else codes.get(id(obj)) or codes.setdefault(id(obj), _code_of(obj))
                for obj in env.grid.grid
            ],
            dtype=np.uint8,
        ).reshape(GRID_SIZE, GRID_SIZE)
        cells.flags.writeable = False
        x, y = env.agent_pos
        gx, gy = env.goal_pos
        level = MultiRoomLevel(
            cells, (int(x), int(y)), int(env.agent_dir), (int(gx), int(gy)), len(env.rooms), tuple(env.rooms)
        )
        self.generated += 1
        if self.cache_size:
            self._cache[key] = level
            if len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return level

    def __len__(self) -> int:
        return len(self._cache)
