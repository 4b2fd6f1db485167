"""MultiRoom for many slots at once: every slot's state in numpy arrays, all slots stepped together.

* :class:`BatchedMultiRoom` — a Gymnasium ``VectorEnv`` of N MultiRoom slots and a
  :class:`~curriculum_envs.slots.SlotVectorEnv` (``start_slots`` / ``step_slots``).
* :func:`visibility_table` — MiniGrid's occlusion (``Grid.process_vis``) for one row of the view,
  as a lookup table.

It plays exactly :class:`~curriculum_envs.multiroom.ParametricMultiRoom`: the same task and level
seed give the same level (MiniGrid's own generator, :mod:`~curriculum_envs.multiroom_levels`), and
the same actions then give the same observations, rewards, terminations and truncations (a
lockstep test drives both). What runs once per step for all slots, with array operations:

* **the actions** — ``left`` / ``right`` turn, ``forward`` moves onto an empty cell, an open door
  or the goal, ``toggle`` opens or closes the door in front; ``pickup``, ``drop`` and ``done`` do
  nothing (MultiRoom has nothing to carry). Every action counts as a step.
* **reward and ends** — reaching the goal terminates with ``1 − 0.9·steps/max_steps``; the episode
  is truncated once ``steps ≥ max_steps`` (80), on the same step if both happen, as MiniGrid does.
* **the view** — MiniGrid's 7×7×3 egocentric encoding with ``see_through_walls=False``: the cells
  ahead of the agent in its frame (cells off the grid are walls), made visible by
  ``process_vis``'s two sweeps per row (:func:`visibility_table`), unseen cells ``(0, 0, 0)``,
  and the agent's own cell shown as what it carries, which is always nothing: ``(1, 0, 0)``.

The grids live in one array of cell codes per slot, padded by 6 walls on every side, so a view is
a single gather at fixed offsets from the agent's cell.

Two faces:

* **slot protocol** (what the curriculum layer uses): ``start_slots(slots, tasks, level_seeds)``
  starts episodes on given (θ, level seed); ``step_slots(actions, active)`` steps only the active
  slots and never resets. Evaluating a policy on many target episodes is one
  ``start_slots(np.arange(n), [[4]] * n, seeds)`` then ``step_slots`` until all have ended.
* **Gymnasium vector env** — ``reset(seed=, options={"task": θ or [θ_i], "level_seed": s or
  [s_i], "reset_mask": mask})``, ``step`` with the ``NEXT_STEP``, ``SAME_STEP`` (with
  ``final_obs`` / ``final_info``) and ``DISABLED`` autoreset modes, ``render``, ``get_attr`` /
  ``call`` / ``set_attr``. A reset with no task plays θ_t = 4 rooms (as ParametricMultiRoom
  does), so an autoreset does too. Every reset reports ``task``, ``level_seed`` and ``rooms`` in
  ``info``; a level seed is drawn (from the generator ``reset(seed=)`` seeds) when none is
  given, so every episode can be replayed in ``ParametricMultiRoom``.

Example:
    >>> envs = BatchedMultiRoom(num_envs=4, seed=0)
    >>> obs, info = envs.reset(seed=0, options={"task": [[1], [2], [3], [4]]})
    >>> obs["image"].shape, info["rooms"].tolist(), bool((info["level_seed"] >= 0).all())
    ((4, 7, 7, 3), [1, 2, 3, 4], True)
    >>> obs, reward, terminated, truncated, info = envs.step(np.array([2, 2, 0, 5]))
    >>> reward.dtype, terminated.shape
    (dtype('float64'), (4,))
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.wrappers import TimeLimit
from gymnasium.vector.utils import batch_space
from minigrid.core.constants import DIR_TO_VEC
from minigrid.core.grid import Grid

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.errors import InvalidTaskError, UnknownSettingError
from curriculum_envs.multiroom import DEFAULT_MAX_STEPS, GRID_SIZE, MULTIROOM_TASK_SPACE, ParametricMultiRoom
from curriculum_envs.multiroom_levels import (
    CELL_DOOR,
    CELL_ENCODING,
    CELL_PASSABLE,
    CELL_TRANSPARENT,
    EMPTY,
    GOAL,
    WALL,
    MultiRoomLevel,
    MultiRoomLevels,
    decode_cells,
)
from curriculum_envs.parametric import LEVEL_SEED_KEY, TASK_KEY, parse_reset_options

__all__ = ["BatchedMultiRoom", "make_multiroom_vector_env", "BACKENDS", "visibility_table", "VIEW_SIZE", "NUM_ACTIONS"]

VIEW_SIZE = 7
"""MiniGrid's default ``agent_view_size``: the agent sees a 7×7 square, itself at its bottom middle."""

NUM_ACTIONS = 7
"""MiniGrid's actions: left, right, forward, pickup, drop, toggle, done."""

_LEFT, _RIGHT, _FORWARD, _TOGGLE, _DONE = 0, 1, 2, 5, 6
_ROWS = VIEW_SIZE + 1  # rows of a view by distance ahead, plus one that is never shown (rows go in pairs)
_PAD = _ROWS - 1  # walls around the grid: the farthest cell gathered is 7 cells away
_SIDE = GRID_SIZE + 2 * _PAD
_CELLS = _SIDE * _SIDE
_AGENT_I = VIEW_SIZE // 2  # the agent's column in its own view (it stands in the nearest row)
_ROW_BITS = (1 << VIEW_SIZE) - 1


def visibility_table(width: int = VIEW_SIZE) -> np.ndarray:
    """MiniGrid's ``process_vis`` for one row of the view, as a table.

    ``process_vis`` walks the view's rows from the agent's (nearest) row outward. In a row, a
    visible cell that can be seen through makes its neighbour visible, sweeping left to right (over
    i < width − 1) and then right to left (over i > 0), and makes the two cells beyond it (i and the
    neighbour) visible in the next row. A row's outcome depends only on which of its cells are
    visible when it is reached (7 bits) and which can be seen through (7 bits), so the table is
    indexed by ``visible | clear << width`` and holds ``row_visible | next_row_visible << width``.
    """
    index = np.arange(1 << (2 * width), dtype=np.int64)
    visible = index & ((1 << width) - 1)
    clear = index >> width
    beyond = np.zeros_like(index)
    for i in range(width - 1):  # left to right: cell i opens cell i + 1
        spreads = (visible >> i) & (clear >> i) & 1
        visible |= spreads << (i + 1)
        beyond |= (spreads << i) | (spreads << (i + 1))
    for i in range(width - 1, 0, -1):  # right to left: cell i opens cell i − 1
        spreads = (visible >> i) & (clear >> i) & 1
        visible |= spreads << (i - 1)
        beyond |= (spreads << (i - 1)) | (spreads << i)
    table = (visible | (beyond << width)).astype(np.uint16)
    table.flags.writeable = False
    return table


@functools.cache
def _pair_tables() -> tuple[np.ndarray, np.ndarray]:
    """:func:`visibility_table` two rows at a time (half the sequential steps of a view).

    ``pairs[c]`` for a pair of rows' clear bits ``c = clear_a | clear_b << 8`` (the two bytes of
    the packed view) is ``clear_a << 7 | clear_b << 14``; ``table[visible | pairs[c]]`` holds
    row a's visible bits in its first byte, row b's in its second and the next row's in its
    third (8 MiB, built once).
    """
    single = visibility_table().astype(np.uint32)
    index = np.arange(1 << (3 * VIEW_SIZE), dtype=np.uint32)
    first = single[index & ((1 << (2 * VIEW_SIZE)) - 1)]
    second = single[(first >> VIEW_SIZE) | ((index >> (2 * VIEW_SIZE)) << VIEW_SIZE)]
    table = (first & _ROW_BITS) | ((second & _ROW_BITS) << 8) | ((second >> VIEW_SIZE) << 16)
    packed = np.arange(1 << 16, dtype=np.uint32)
    pairs = ((packed & _ROW_BITS) << VIEW_SIZE) | (((packed >> 8) & _ROW_BITS) << (2 * VIEW_SIZE))
    table.flags.writeable = pairs.flags.writeable = False
    return table, pairs


def _offsets() -> tuple[np.ndarray, np.ndarray]:
    """Per direction: the flat offset of the cell ahead, and of each gathered view cell ``[a, i]``.

    Row a of the gathered view lies a cells ahead of the agent and column i is ``i − 3`` cells to
    its right: MiniGrid's view cell ``(i, 6 − a)``, the layout ``gen_obs_grid`` reaches by slicing
    the grid and rotating it ``dir + 1`` times.
    """
    forward = np.zeros(4, dtype=np.int64)
    view = np.zeros((4, _ROWS * VIEW_SIZE), dtype=np.int64)
    ahead, i = np.meshgrid(np.arange(_ROWS), np.arange(VIEW_SIZE), indexing="ij")
    right = i - _AGENT_I
    for direction, (dx, dy) in enumerate(DIR_TO_VEC):
        rx, ry = -dy, dx  # MiniGrid's right_vec
        forward[direction] = dy * _SIDE + dx
        view[direction] = ((dy * ahead + ry * right) * _SIDE + (dx * ahead + rx * right)).reshape(-1)
    return forward, view


_FORWARD_OFFSET, _VIEW_OFFSETS = _offsets()
_SEEN_BYTES = np.array([0, 1, 4, 5, 8, 9, 12])  # the visible-row bytes of the four pair outcomes

_MOVES, _TOGGLES, _REACHES = 1, 2, 4


def _effects() -> np.ndarray:
    """What an action does given the code of the cell in front, indexed ``action << 4 | code``."""
    codes = len(CELL_ENCODING)
    assert codes <= 16
    effect = np.zeros((NUM_ACTIONS, 16), dtype=np.uint8)
    effect[_FORWARD, :codes] = np.where(CELL_PASSABLE, _MOVES, 0)
    effect[_FORWARD, GOAL] |= _REACHES
    effect[_TOGGLE, :codes] = np.where(CELL_DOOR, _TOGGLES, 0)
    return effect.reshape(-1)


_EFFECT = _effects()
_TURN = np.tile(np.arange(4), (NUM_ACTIONS, 1))  # indexed action << 2 | direction
_TURN[_LEFT] = (np.arange(4) + 3) % 4
_TURN[_RIGHT] = (np.arange(4) + 1) % 4
_TURN = _TURN.reshape(-1)


def _views(flat: np.ndarray, at: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """MiniGrid's ``gen_obs()["image"]`` of agents at flat cells ``at`` facing ``direction``."""
    k = len(at)
    table, pairs = _pair_tables()
    cells = flat.take(at[:, None] + _VIEW_OFFSETS.take(direction, axis=0)).reshape(k, _ROWS, VIEW_SIZE)
    clear = np.packbits(CELL_TRANSPARENT.take(cells), axis=-1, bitorder="little").reshape(k, _ROWS)
    clear = pairs.take(clear.view("<u2"))  # [slot, pair of rows]
    outcomes = np.empty((k, _ROWS // 2), dtype="<u4")
    visible = np.full(k, 1 << _AGENT_I, dtype=np.uint32)  # process_vis starts from the agent's cell
    for pair in range(_ROWS // 2):
        outcome = table.take(clear[:, pair] | visible)
        outcomes[:, pair] = outcome
        visible = outcome >> 16
    seen = outcomes.view(np.uint8).take(_SEEN_BYTES, axis=1)  # [slot, a]
    cells = cells[:, :VIEW_SIZE] * np.unpackbits(seen[:, :, None], axis=-1, count=VIEW_SIZE, bitorder="little")
    cells[:, 0, _AGENT_I] = EMPTY  # the agent's cell shows what it carries: nothing
    return CELL_ENCODING.take(cells[:, ::-1].transpose(0, 2, 1), axis=0)  # MiniGrid's [i, j], j = 6 − a


def _advance(
    flat: np.ndarray,
    at: np.ndarray,
    direction: np.ndarray,
    steps: np.ndarray,
    horizon: np.ndarray,
    actions: np.ndarray,
    active: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One MiniGrid step of agents at flat cells ``at``: toggles doors in ``flat`` in place and
    returns ``(at, direction, reward, terminated, truncated)``; ``steps`` is incremented in place.
    Where ``active`` is False the action must be the no-op ``done`` and nothing changes."""
    step = _FORWARD_OFFSET.take(direction)
    ahead = at + step
    effect = _EFFECT.take((actions << 4) | flat.take(ahead))
    at = at + step * (effect & _MOVES)
    direction = _TURN.take((actions << 2) | direction)
    toggles = effect & _TOGGLES
    if toggles.any():
        flat[ahead[toggles != 0]] ^= 1  # open ↔ closed
    if active is None:
        steps += 1
        truncated = steps >= horizon
    else:  # the idle slots were given the no-op "done": only their step count must not move
        steps += active
        truncated = (steps >= horizon) & active
    terminated = effect >= _REACHES
    if terminated.any():
        reward = np.where(terminated, 1 - 0.9 * (steps / horizon), 0.0)  # MiniGrid's _reward
    else:
        reward = np.zeros(len(at))
    return at, direction, reward, terminated, truncated


_MINIGRID_STATE = frozenset({"grid", "agent_pos", "agent_dir", "step_count", "carrying", "rooms", "goal_pos"})
"""Slot attributes held in the arrays: ``set_attr`` refuses them (a copy would be set and lost)."""


def _check_count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class BatchedMultiRoom(VectorEnv):
    """N MultiRoom slots stepped together, exactly as N :class:`ParametricMultiRoom` envs.

    Args:
        num_envs: the number of slots N.
        max_steps: the episode horizon (truncation), 80 as in ParametricMultiRoom.
        autoreset_mode: ``NEXT_STEP`` (default, as gymnasium's vector envs), ``SAME_STEP`` or
            ``DISABLED``; only :meth:`step` autoresets, never :meth:`step_slots`.
        seed: seeds the generator of the level seeds drawn when a reset pins none.
        level_cache_size: how many generated levels to keep (LRU), for replays and fixed sets.
        render_mode: ``None`` or ``"rgb_array"`` (MiniGrid's frames of a slot).
        **render_kwargs: MiniGrid's ``tile_size``, ``highlight``, ``agent_pov`` and ``screen_size``.
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": ParametricMultiRoom.metadata.get("render_fps", 10),
        "task_space": MULTIROOM_TASK_SPACE,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    can_idle_slots = True
    """A slot left out of ``step_slots``' ``active`` keeps its state (slot protocol)."""

    def __init__(
        self,
        num_envs: int = 32,
        *,
        max_steps: int = DEFAULT_MAX_STEPS,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        seed: int | None = None,
        level_cache_size: int = 4096,
        render_mode: str | None = None,
        **render_kwargs: Any,
    ) -> None:
        self.num_envs = _check_count("num_envs", num_envs)
        self.max_steps = _check_count("max_steps", max_steps)
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        unknown = sorted(set(render_kwargs) - {"tile_size", "highlight", "agent_pov", "screen_size"})
        if unknown:
            raise UnknownSettingError(
                f"BatchedMultiRoom got unknown arguments {unknown}; it takes MiniGrid's rendering options "
                "tile_size, highlight, agent_pov and screen_size (the view is MiniGrid's default 7×7 with "
                "occlusion; for other MiniGrid settings use ParametricMultiRoom)"
            )
        self.render_mode = render_mode
        self._render_kwargs = render_kwargs
        self.metadata = {**self.metadata, "autoreset_mode": self.autoreset_mode}
        self.task_space = MULTIROOM_TASK_SPACE
        self.levels = MultiRoomLevels(level_cache_size)

        self.single_observation_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, (VIEW_SIZE, VIEW_SIZE, 3), dtype=np.uint8),
                "direction": spaces.Discrete(4),
            }
        )
        self.single_action_space = spaces.Discrete(NUM_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        n = self.num_envs
        self._cells = np.full((n, _CELLS), WALL, dtype=np.uint8)  # padded grids, flat [y * side + x]
        self._flat = self._cells.reshape(-1)
        self._base = np.arange(n, dtype=np.int64) * _CELLS
        self._at = self._base + (_PAD + 1) * _SIDE + _PAD + 1  # the agent's cell, flat over all grids
        self._dir = np.zeros(n, dtype=np.int64)
        self._steps = np.zeros(n, dtype=np.int64)
        self._horizon = np.full(n, self.max_steps, dtype=np.int64)
        self._running = np.zeros(n, dtype=bool)  # an episode is in progress
        self._autoreset = np.zeros(n, dtype=bool)  # NEXT_STEP: restarts at the next step
        self._task = np.tile(MULTIROOM_TASK_SPACE.target_task, (n, 1))
        self._level_seed = np.full(n, -1, dtype=np.int64)
        self._rooms = np.zeros(n, dtype=np.int64)
        self._levels: list[MultiRoomLevel | None] = [None] * n  # what each slot is playing
        self._image = np.zeros((n, VIEW_SIZE, VIEW_SIZE, 3), dtype=np.uint8)  # replaced, never written in place
        self._slot_attrs: list[dict[str, Any]] = [{} for _ in range(n)]
        self._level_rng = np.random.default_rng(seed)
        self._mirror_env: ParametricMultiRoom | None = None
        self._all = np.arange(n, dtype=np.int64)
        self.episodes_started = 0
        _pair_tables()  # built once per process (8 MiB), before the first step is timed

    # ------------------------------------------------------------- observation
    def _observation(self) -> dict[str, np.ndarray]:
        return {"image": self._image, "direction": self._dir.copy()}

    def _set_images(self, slots: np.ndarray | None, images: np.ndarray) -> None:
        """Replace the current images (of ``slots``, all when None) without touching arrays
        already handed out."""
        if slots is None:
            self._image = images
        else:
            self._image = self._image.copy()
            self._image[slots] = images

    # ------------------------------------------------------------- slot protocol
    def start_slots(self, slots: Any, tasks: Any, level_seeds: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Begin episodes in ``slots`` on ``tasks`` (``[k, 1]``, rooms) and ``level_seeds`` (``[k]``;
        −1 draws one). Returns their first observations, batched over the ``k`` slots in the order
        given, and their reset infos (``task``, ``level_seed``, ``rooms``) over all N slots, masked."""
        slots, tasks, seeds = self._check_starts(slots, tasks, level_seeds)
        self._start(slots, tasks, seeds)
        return {"image": self._image[slots], "direction": self._dir[slots]}, self._reset_infos(slots)

    def seed_slots(self, seed: int | None) -> None:
        """Seed the generator of the level seeds drawn for slots started with level seed −1."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        self._level_rng = np.random.default_rng(seed)

    def step_slots(
        self, actions: Any, active: np.ndarray | None = None
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step the ``active`` slots (all when None) by their entry of ``actions`` (``[N]``).

        Inactive slots keep their state and report their current observation, reward 0 and
        ``terminated = truncated = False``. A slot whose episode ended must be started again
        (:meth:`start_slots`) before it is stepped.
        """
        self._check_open()
        mask = None if active is None else self._check_active(active)
        actions = self._check_actions(actions, mask)
        if not (self._running.all() or (mask is not None and self._running[mask].all())):
            stopped = np.flatnonzero(~self._running if mask is None else ~self._running & mask)
            raise RuntimeError(
                f"slots {stopped.tolist()} have no episode running (never started, or ended): "
                "start them with start_slots(...) before stepping them"
            )
        reward, terminated, truncated = self._step(mask, actions)
        return self._observation(), reward, terminated, truncated, {}

    def _step(self, active: np.ndarray | None, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One MiniGrid step of the ``active`` slots (all when None; all running), computed for
        every slot with the idle ones given a no-op; rewards and ends over all N slots."""
        if active is not None:
            actions = np.where(active, actions, _DONE)
        self._at, self._dir, reward, terminated, truncated = _advance(
            self._flat, self._at, self._dir, self._steps, self._horizon, actions, active
        )
        ended = terminated | truncated
        if ended.any():
            self._running[ended] = False
        self._set_images(None, _views(self._flat, self._at, self._dir))
        return reward, terminated, truncated

    def _start(self, slots: np.ndarray, tasks: np.ndarray, seeds: np.ndarray) -> None:
        """Load each slot's level (drawing a level seed where ``seeds`` is −1) and its first view."""
        drawn = seeds < 0
        if drawn.any():
            seeds = seeds.copy()
            seeds[drawn] = self._level_rng.integers(LEVEL_SEED_DRAW_BOUND, size=int(drawn.sum()))
        for slot, task, seed in zip(slots.tolist(), tasks, seeds.tolist()):
            self._load(slot, self.levels.make(int(task[0]), seed), task, seed)
        self._running[slots] = True
        self._autoreset[slots] = False
        self._set_images(slots, _views(self._flat, self._at[slots], self._dir[slots]))
        self.episodes_started += len(slots)

    def _load(self, slot: int, level: MultiRoomLevel, task: np.ndarray, seed: int) -> None:
        grid = self._cells[slot].reshape(_SIDE, _SIDE)
        grid[_PAD : _PAD + GRID_SIZE, _PAD : _PAD + GRID_SIZE] = level.cells
        x, y = level.agent_pos
        self._at[slot] = self._base[slot] + (y + _PAD) * _SIDE + x + _PAD
        self._dir[slot] = level.agent_dir
        self._steps[slot] = 0
        self._task[slot] = task
        self._level_seed[slot] = seed
        self._rooms[slot] = level.rooms
        self._levels[slot] = level

    # ------------------------------------------------------------------ checks
    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError(f"{self!r} is closed; make a new env")

    def _check_actions(self, actions: Any, active: np.ndarray | None) -> np.ndarray:
        """The actions as int64 ``[N]``, or a clear error naming the bad one (only the ``active``
        slots' entries are read, all when None; the others may hold anything)."""
        array = np.asarray(actions)
        if array.shape != (self.num_envs,):
            raise ValueError(
                f"actions must have shape ({self.num_envs},), one MiniGrid action (0 to {NUM_ACTIONS - 1}) per slot, "
                f"got shape {array.shape}"
            )
        slots = None if active is None else np.flatnonzero(active)
        picked = array if slots is None else array[slots]
        if picked.dtype != np.int64:
            if picked.dtype.kind == "f" and np.isfinite(picked).all() and (picked == np.round(picked)).all():
                picked = picked.astype(np.int64)
            elif picked.dtype.kind in "iu":
                picked = picked.astype(np.int64)
            else:
                raise ValueError(
                    f"actions are whole numbers 0 to {NUM_ACTIONS - 1} (left, right, forward, pickup, drop, toggle, done), "
                    f"got {array.dtype} values {picked[:4].tolist()}"
                )
        if (picked.view(np.uint64) >= NUM_ACTIONS).any():  # a negative action is a huge unsigned one
            bad = np.flatnonzero((picked < 0) | (picked >= NUM_ACTIONS))[0]
            where = int(bad if slots is None else slots[bad])
            raise ValueError(
                f"action {array[where]!r} of slot {where} is not a MiniGrid action; expected 0 to {NUM_ACTIONS - 1} "
                "(left, right, forward, pickup, drop, toggle, done)"
            )
        if slots is None:
            return picked
        full = np.full(self.num_envs, _DONE, dtype=np.int64)
        full[slots] = picked
        return full

    def _check_active(self, active: Any) -> np.ndarray | None:
        """The ``active`` mask, or None when every slot is active."""
        mask = np.asarray(active)
        if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
            raise ValueError(
                f"active must be a boolean array of shape ({self.num_envs},), got {mask.dtype} of shape {mask.shape}"
            )
        return None if mask.all() else mask

    def _check_slots(self, slots: Any) -> np.ndarray:
        array = np.asarray(slots)
        if array.ndim != 1 or not (np.issubdtype(array.dtype, np.integer) or array.size == 0):
            raise ValueError(f"slots must be a 1-D array of slot indices, got {array!r}")
        array = array.astype(np.int64)
        if array.size and (array.min() < 0 or array.max() >= self.num_envs):
            raise ValueError(f"slot indices must be in 0..{self.num_envs - 1}, got {array.tolist()}")
        if len(np.unique(array)) != len(array):
            raise ValueError(f"slots must not repeat, got {array.tolist()}")
        return array

    def _check_tasks(self, tasks: Any, count: int) -> np.ndarray:
        """``count`` tasks checked by the task space: one per slot (``[count, 1]`` or a list of
        ``{"rooms": n}``), one for all (``[n]`` or ``{"rooms": n}``), or None (θ_t for all)."""
        space = self.task_space
        if tasks is None:
            return np.tile(space.target_task, (count, 1))
        if isinstance(tasks, Mapping):
            return np.tile(space.validate(tasks), (count, 1))
        if isinstance(tasks, (list, tuple)) and tasks and isinstance(tasks[0], Mapping):
            rows = [space.validate(task) for task in tasks]
        else:
            array = np.asarray(tasks)
            if array.ndim <= 1:
                return np.tile(space.validate(array.reshape(-1)), (count, 1))
            if array.ndim != 2:
                raise InvalidTaskError(
                    f"tasks must have shape ({count}, {space.dim}) or ({space.dim},), got {array.shape}"
                )
            if array.shape == (count, space.dim) and array.dtype.kind in "iuf" and self._valid_tasks(array):
                return array.astype(np.float64)
            rows = [space.validate(row) for row in array]
        if len(rows) != count:
            raise InvalidTaskError(
                f"got {len(rows)} tasks for {count} slots; expected one task per slot, or one for all"
            )
        return np.stack(rows)

    def _valid_tasks(self, tasks: np.ndarray) -> bool:
        """Whether every row of a numeric ``[k, d]`` array is a task of the space (the vectorized
        check of the slot protocol's hot path; a row that fails is then named by ``validate``)."""
        space = self.task_space
        whole = tasks[:, space.integer_mask]
        return bool(
            np.isfinite(tasks).all()
            and (tasks >= space.low).all()
            and (tasks <= space.high).all()
            and (whole == np.round(whole)).all()
        )

    def _check_level_seeds(self, level_seeds: Any, count: int) -> np.ndarray:
        """``count`` level seeds (−1 = draw one) from one seed, ``[count]`` or None."""
        if level_seeds is None:
            return np.full(count, -1, dtype=np.int64)
        if isinstance(level_seeds, (list, tuple)):
            level_seeds = [-1 if seed is None else seed for seed in level_seeds]
        array = np.asarray(level_seeds)
        if array.ndim == 0:
            array = np.full(count, array.item(), dtype=array.dtype)
        if array.shape != (count,):
            raise InvalidTaskError(
                f"got {array.size} level seeds for {count} slots; expected one per slot, or one for all"
            )
        if array.dtype.kind == "i" and ((array >= 0) | (array == -1)).all():
            return array.astype(np.int64, copy=False)
        for seed in array.tolist():
            if seed == -1:
                continue
            parse_reset_options(self.task_space, {LEVEL_SEED_KEY: seed})  # the same check as ParametricMultiRoom
        return array.astype(np.int64)

    def _check_starts(self, slots: Any, tasks: Any, level_seeds: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self._check_open()
        slots = self._check_slots(slots)
        return slots, self._check_tasks(tasks, len(slots)), self._check_level_seeds(level_seeds, len(slots))

    # ------------------------------------------------------- gymnasium vector env
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode in every slot (or the ``options["reset_mask"]`` ones).

        ``options["task"]``: one θ for all slots (``[n_rooms]`` or ``{"rooms": n}``) or one per slot
        (``[N, 1]``); none plays θ_t. ``options["level_seed"]``: one for all, or ``[N]`` (None or −1
        entries are drawn); none draws one per slot. ``seed`` reseeds the draws of level seeds.
        """
        self._check_open()
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(
                f"reset seed must be a non-negative integer or None, got {seed!r}; to give each slot its "
                "level, pass options={'level_seed': [s_0, ..., s_N-1]}"
            )
        options = dict(options or {})
        unknown = sorted(set(options) - {TASK_KEY, LEVEL_SEED_KEY, "reset_mask"})
        if unknown:
            raise InvalidTaskError(
                f"unknown reset options {unknown}; BatchedMultiRoom accepts 'task', 'level_seed' and 'reset_mask'"
            )
        slots = self._all
        mask = options.get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,) or not mask.any():
                raise ValueError(
                    f"options['reset_mask'] must be a boolean array of shape ({self.num_envs},) with a True entry, got {mask!r}"
                )
            slots = np.flatnonzero(mask)
        tasks = self._check_tasks(options.get(TASK_KEY), self.num_envs)[slots]
        seeds = self._check_level_seeds(options.get(LEVEL_SEED_KEY), self.num_envs)[slots]
        if seed is not None:
            self.seed_slots(int(seed))
        self._start(slots, tasks, seeds)
        return self._observation(), self._reset_infos(slots)

    def _reset_infos(self, slots: np.ndarray) -> dict[str, Any]:
        """What ParametricMultiRoom's reset reports (task, level seed, rooms), for ``slots`` only;
        the level seed is the one played, drawn or not."""
        started = np.zeros(self.num_envs, dtype=bool)
        started[slots] = True
        infos: dict[str, Any] = {}
        for key, values in ((TASK_KEY, self._task), (LEVEL_SEED_KEY, self._level_seed), ("rooms", self._rooms)):
            infos[key] = np.where(started.reshape(-1, *(1,) * (values.ndim - 1)), values, 0)
            infos[f"_{key}"] = started.copy()
        return infos

    def step(self, actions: Any) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every slot, autoresetting ended episodes as ``autoreset_mode`` says (with θ_t)."""
        self._check_open()
        mode = self.autoreset_mode
        checked = self._check_actions(actions, None)
        restarting = self._autoreset.any() if mode == AutoresetMode.NEXT_STEP else False
        if not self._running.all():
            stopped = (
                np.flatnonzero(~self._running & ~self._autoreset) if restarting else np.flatnonzero(~self._running)
            )
            if stopped.size:
                hint = (
                    "with autoreset DISABLED call reset(options={'reset_mask': mask}) for ended slots"
                    if mode == AutoresetMode.DISABLED and self.episodes_started
                    else "call reset() first"
                )
                raise RuntimeError(f"slots {stopped.tolist()} have no episode running: {hint}")
        if restarting:  # NEXT_STEP: slots that ended last step start over instead of stepping
            restarted = np.flatnonzero(self._autoreset)
            reward, terminated, truncated = self._step(~self._autoreset, checked)
            self._start(restarted, self._target_tasks(len(restarted)), np.full(len(restarted), -1))
            infos = self._reset_infos(restarted)
        else:
            reward, terminated, truncated = self._step(None, checked)
            infos = {}
        ended = terminated | truncated
        if mode == AutoresetMode.NEXT_STEP:
            self._autoreset = ended
        elif mode == AutoresetMode.SAME_STEP and ended.any():
            finished = np.flatnonzero(ended)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in finished.tolist():
                final_obs[i] = {"image": self._image[i], "direction": self._dir[i].copy()}
            self._start(finished, self._target_tasks(len(finished)), np.full(len(finished), -1))
            infos = {"final_obs": final_obs, "_final_obs": ended, "final_info": {}, "_final_info": ended.copy()}
            infos.update(self._reset_infos(finished))
        return self._observation(), reward, terminated, truncated, infos

    def _target_tasks(self, count: int) -> np.ndarray:
        return np.tile(self.task_space.target_task, (count, 1))

    # ----------------------------------------------------------- minigrid's face
    def _mirror(self, slot: int) -> ParametricMultiRoom:
        """A ParametricMultiRoom holding a copy of slot ``slot``'s state (for render, get_attr, call)."""
        if self._mirror_env is None:
            self._mirror_env = ParametricMultiRoom(
                render_mode=self.render_mode, max_steps=self.max_steps, **self._render_kwargs
            )
        env = self._mirror_env
        grid = self._cells[slot].reshape(_SIDE, _SIDE)[_PAD : _PAD + GRID_SIZE, _PAD : _PAD + GRID_SIZE]
        env.grid, _ = Grid.decode(decode_cells(grid))
        cell = int(self._at[slot] - self._base[slot])
        env.agent_pos = (cell % _SIDE - _PAD, cell // _SIDE - _PAD)
        env.agent_dir = int(self._dir[slot])
        env.step_count = int(self._steps[slot])
        env.max_steps = int(self._horizon[slot])
        env.carrying = None
        level = self._levels[slot]
        if level is not None:
            env.goal_pos, env.rooms = level.goal_pos, list(level.room_layout)
        env.rooms_target = int(self._rooms[slot])
        env.current_task = self._task[slot].copy()
        env.current_level_seed = int(self._level_seed[slot])
        env.mission = ParametricMultiRoom._gen_mission()
        return env

    def render(self, slot: int | None = None) -> tuple[np.ndarray, ...] | np.ndarray | None:
        """MiniGrid's ``rgb_array`` frame of ``slot``, or of every slot (a tuple) when None."""
        if self.render_mode is None:
            return None
        if slot is None:
            return tuple(self._mirror(i).render() for i in range(self.num_envs))
        return self._mirror(self._check_slots([slot])[0]).render()

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each slot's ``name``: one set by :meth:`set_attr`, or the attribute of a
        ParametricMultiRoom in that slot's state (``grid``, ``agent_pos``, ``step_count``, ...)."""
        return tuple(
            self._slot_attrs[i][name] if name in self._slot_attrs[i] else getattr(self._mirror(i), name)
            for i in range(self.num_envs)
        )

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Each slot's ``name(*args, **kwargs)`` (or its value, when not callable), as
        :meth:`get_attr` finds it; e.g. ``call("gen_obs")`` is MiniGrid's observation of each slot."""
        results = []
        for i in range(self.num_envs):
            value = self._slot_attrs[i][name] if name in self._slot_attrs[i] else getattr(self._mirror(i), name)
            results.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(results)

    def set_attr(self, name: str, values: Any) -> None:
        """Set ``name`` in every slot (one value, or a list / tuple of N). ``max_steps`` changes the
        slots' horizon; the MiniGrid state (grid, agent, step count) is set by starting episodes."""
        if name in _MINIGRID_STATE:
            raise AttributeError(
                f"{name!r} is held in BatchedMultiRoom's arrays and cannot be set; start episodes with "
                "reset(options=...) or start_slots(...)"
            )
        if isinstance(values, (list, tuple)):
            if len(values) != self.num_envs:
                raise ValueError(f"set_attr got {len(values)} values for {self.num_envs} slots")
        else:
            values = [values] * self.num_envs
        if name == "max_steps":
            self._horizon[:] = [_check_count("max_steps", value) for value in values]
            return
        for attrs, value in zip(self._slot_attrs, values):
            attrs[name] = value

    def close_extras(self, **kwargs: Any) -> None:
        if self._mirror_env is not None:
            self._mirror_env.close()

    def __repr__(self) -> str:
        return f"BatchedMultiRoom(num_envs={self.num_envs}, max_steps={self.max_steps}, autoreset={self.autoreset_mode.value})"


BACKENDS = ("batched", "minigrid")
"""What ``gymnasium.make_vec("ParametricMultiRoom-v0", backend=...)`` builds: the batched env
(default), or gymnasium's Sync/Async vector env of MiniGrid ``ParametricMultiRoom`` envs."""


def make_multiroom_vector_env(
    num_envs: int = 1,
    *,
    backend: str = "batched",
    asynchronous: bool = False,
    autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    max_episode_steps: int | None = None,
    **kwargs: Any,
) -> VectorEnv:
    """Vector entry point of ``ParametricMultiRoom-v0``.

    ``backend="batched"`` (default): one :class:`BatchedMultiRoom` stepping all slots in numpy;
    ``backend="minigrid"``: gymnasium's ``SyncVectorEnv`` (``AsyncVectorEnv`` with
    ``asynchronous=True``) of ``num_envs`` MiniGrid ``ParametricMultiRoom`` envs, each wrapped in
    a ``TimeLimit`` when ``max_episode_steps`` is given. Other keyword arguments go to the env
    (``max_steps``, ``render_mode``, MiniGrid's rendering options, ...). Both play the same
    episodes for the same tasks, level seeds and actions.

    Example:
        >>> import gymnasium as gym, curriculum_envs
        >>> gym.make_vec("ParametricMultiRoom-v0", num_envs=8)
        BatchedMultiRoom(num_envs=8, max_steps=80, autoreset=NextStep)
        >>> type(gym.make_vec("ParametricMultiRoom-v0", num_envs=2, backend="minigrid")).__name__
        'SyncVectorEnv'
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "minigrid":

        def make_one() -> gym.Env:
            env = ParametricMultiRoom(**kwargs)
            return TimeLimit(env, max_episode_steps) if max_episode_steps is not None else env

        vector_cls = AsyncVectorEnv if asynchronous else SyncVectorEnv
        return vector_cls([make_one] * _check_count("num_envs", num_envs), autoreset_mode=AutoresetMode(autoreset_mode))
    if asynchronous:
        raise ValueError(
            "backend='batched' steps every slot in this process with numpy (no worker processes); "
            "drop asynchronous=True, or use backend='minigrid' for MiniGrid envs in worker processes"
        )
    if max_episode_steps is not None:
        raise ValueError(
            f"backend='batched' takes the horizon as max_steps (MiniGrid's truncation, which also scales the reward), "
            f"not max_episode_steps={max_episode_steps!r}; use backend='minigrid' for a TimeLimit wrapper"
        )
    return BatchedMultiRoom(num_envs, autoreset_mode=autoreset_mode, **kwargs)
