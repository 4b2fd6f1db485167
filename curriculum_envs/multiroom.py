"""MiniGrid MultiRoom as a parametric domain: θ_1 ∈ [1, 4] rooms (paper App. D.1).

* :data:`MULTIROOM_TASK_SPACE` — the one-axis task space Θ (``rooms``), R_S = 0.7 and Table 2's
  CURATE defaults.
* :class:`ParametricMultiRoom` — minigrid 3's ``MultiRoomEnv`` whose room count is chosen at
  reset through ``options={"task": θ, "level_seed": s}``.

The setting is MultiRoom-N4-Random of the PLR paper (Jiang et al., 2021b): a 13×13 grid of up to
four rooms chained by doors, each room 4 to 7 cells a side (walls included); the agent starts in
the first room and the green goal lies in the last. Reward is minigrid's
``1 − 0.9·steps/max_steps`` on reaching the goal and 0 otherwise.

What differs from minigrid's own ``MultiRoomEnv``:

* **exact room count** — minigrid draws a room count between ``minNumRooms`` and ``maxNumRooms``;
  here both are set to θ before every generation, so an episode of task θ has exactly θ rooms (a
  curriculum over θ means nothing otherwise). minigrid's generator retries placement with the
  env's own ``np_random`` until that many rooms fit, so the layout stays a pure function of the
  seed; the count is checked after generation all the same.
* **fixed horizon** — ``max_steps`` is 80 for every θ. minigrid's default, ``20 × maxNumRooms``,
  would give easy tasks shorter episodes and change the reward scale along the curriculum.
* **observation** — a ``Dict`` with only ``image`` (7×7×3 uint8, minigrid's encoding of the
  field of view) and ``direction`` (``Discrete(4)``). minigrid's ``mission`` text is dropped: it
  is constant here and TorchRL cannot convert text spaces.

Example:
    >>> env = ParametricMultiRoom()
    >>> obs, info = env.reset(seed=0, options={"task": {"rooms": 2}, "level_seed": 7})
    >>> sorted(obs), obs["image"].shape, info["rooms"], info["task"].tolist(), info["level_seed"]
    (['direction', 'image'], (7, 7, 3), 2, [2.0], 7)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from minigrid.core.actions import Actions
from minigrid.envs.multiroom import MultiRoomEnv

from curriculum_envs.actions import check_action
from curriculum_envs.parametric import ParametricEnv
from curriculum_envs.spaces import Axis, TaskSpace

__all__ = [
    "MULTIROOM_TASK_SPACE",
    "ParametricMultiRoom",
    "GRID_SIZE",
    "MIN_ROOM_SIZE",
    "MAX_ROOM_SIZE",
    "DEFAULT_MAX_STEPS",
    "ACTION_NAMES",
]

GRID_SIZE = 13
"""Width and height of the grid, outer walls included (MultiRoom-N4-Random)."""

MIN_ROOM_SIZE = 4
"""Smallest room side, walls included: minigrid's generator hard-codes it."""

MAX_ROOM_SIZE = 7
"""Largest room side, walls included. minigrid draws sides in ``[4, maxRoomSize]`` inclusive."""

DEFAULT_MAX_STEPS = 80
"""Episode horizon, the same for every θ."""

ACTION_NAMES = tuple(action.name for action in Actions)
"""minigrid's seven actions, by number: left, right, forward, pickup, drop, toggle, done."""

MULTIROOM_TASK_SPACE = TaskSpace(
    [Axis("rooms", 1, 4, kind="int", step=1, description="number of rooms")],
    solved_threshold=0.7,
    name="MultiRoom",
    teacher_defaults={
        # Table 2: N_s = 8, Δf_sync = 1.049M frames, window = 32 envs × 256 steps.
        "curate": {
            "samples_per_round": 8,
            "sync_frames": 1048576,
            "window_frames": 8192,
            "initial_rounds": 4,
            "rounds": 2,
            "epsilon": 0.75,
            "eta_min": 0.05,
        },
        # Table 2 (Jiang et al. 2021b's MultiRoom settings): positive value loss, β 0.3, ρ 0.3.
        "robust_plr": {
            "score_function": "positive_value_loss",
            "temperature": 0.3,
            "staleness_coef": 0.3,
            "replay_prob": 0.5,
            "buffer_size": 4000,
        },
        # ACCEL: PLR⊥'s settings, replay rate 0.8, edit rate 1.0, 3 edits of ± one room, from
        # easy levels (θ_e = 1 room).
        "accel": {
            "score_function": "positive_value_loss",
            "temperature": 0.3,
            "staleness_coef": 0.3,
            "replay_prob": 0.8,
            "buffer_size": 4000,
            "edit_prob": 1.0,
            "num_edits": 3,
            "mutation": "step",
            "new_levels": "easiest",
        },
    },
)
"""Θ of MultiRoom: θ_1 ∈ {1, 2, 3, 4} rooms, target θ_t = 4, solved at return R_S = 0.7."""

# Constructor arguments of MultiRoomEnv / MiniGridEnv that would silently change the setting.
_FIXED_ARGUMENTS = frozenset(
    {"minNumRooms", "maxNumRooms", "maxRoomSize", "width", "height", "grid_size", "mission_space"}
)


class ParametricMultiRoom(MultiRoomEnv, ParametricEnv):
    """MultiRoom with exactly θ rooms per episode, θ chosen at reset.

    Args:
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``, passed to minigrid.
        max_steps: the episode horizon (truncation), 80 in the paper for every θ.
        **kwargs: further MiniGridEnv options (``screen_size``, ``tile_size``, ``highlight``,
            ``agent_pov``, ``see_through_walls``, ...). The grid size and room bounds are part of
            the setting and cannot be overridden.

    ``reset(seed=..., options={"task": θ, "level_seed": s})`` follows the contract of
    :mod:`curriculum_envs.parametric`: θ is an array, list or ``{"rooms": n}`` dict (no task means
    θ_t = 4 rooms); a level seed pins the layout. ``info`` holds ``task`` (float64 array),
    ``level_seed`` (-1 when none) and ``rooms`` (the number of rooms placed, always θ).

    Example:
        >>> env = ParametricMultiRoom(render_mode="rgb_array")
        >>> _, info = env.reset(options={"task": [1], "level_seed": 3})
        >>> info["rooms"], env.max_steps, env.unwrapped.grid.width
        (1, 80, 13)
        >>> env.render().ndim
        3
    """

    metadata: dict[str, Any] = {**MultiRoomEnv.metadata, "task_space": MULTIROOM_TASK_SPACE}
    fixed_settings = _FIXED_ARGUMENTS
    """minigrid's arguments this env refuses: they are part of the setting."""

    def __init__(self, render_mode: str | None = None, max_steps: int = DEFAULT_MAX_STEPS, **kwargs: Any) -> None:
        fixed = sorted(_FIXED_ARGUMENTS & set(kwargs))
        if fixed:
            raise TypeError(
                f"ParametricMultiRoom fixes {fixed} (13×13 grid, rooms of side 4-7, room count from the task); "
                "choose the room count per episode with reset(options={'task': {'rooms': n}})"
            )
        if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps <= 0:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        high = int(MULTIROOM_TASK_SPACE.axis("rooms").high)
        super().__init__(
            minNumRooms=high,
            maxNumRooms=high,
            maxRoomSize=MAX_ROOM_SIZE,
            width=GRID_SIZE,
            height=GRID_SIZE,
            # Passed explicitly: minigrid's default scales the horizon with the room count.
            max_steps=int(max_steps),
            render_mode=render_mode,
            **kwargs,
        )
        # Drop minigrid's text `mission` entry: constant here, and not convertible by TorchRL.
        self.observation_space = spaces.Dict(
            {"image": self.observation_space["image"], "direction": self.observation_space["direction"]}
        )
        self.rooms_target = high

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Start an episode of task θ = ``options["task"]`` (θ_t when absent) with exactly θ rooms."""
        theta, _ = self.begin_task(seed, options)
        rooms = int(theta[0])
        self.rooms_target = rooms
        self.minNumRooms = self.maxNumRooms = rooms
        # np_random is already seeded by begin_task (from the level seed when pinned); seed=None
        # here keeps minigrid from reseeding it.
        obs, info = super().reset(seed=None)
        return obs, {**info, **self.task_info(), "rooms": len(self.rooms)}

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """minigrid's step, after a check of the action: one integer in 0..6 (left, right,
        forward, pickup, drop, toggle, done), else an
        :class:`~curriculum_envs.errors.InvalidActionError` naming it. minigrid counts the step
        before it reads the action, so an unknown one would still use up a step of the episode."""
        return super().step(check_action(self.action_space, action, labels=ACTION_NAMES))

    def _gen_grid(self, width: int, height: int) -> None:
        """minigrid's generator with min = max = θ, and a check that θ rooms were placed.

        minigrid re-draws whole layouts from ``np_random`` until one holds the requested count,
        so the result is deterministic given the seed.
        """
        super()._gen_grid(width, height)
        if len(self.rooms) != self.rooms_target:
            raise RuntimeError(
                f"MultiRoom generation placed {len(self.rooms)} rooms instead of {self.rooms_target}; "
                "minigrid's generator no longer retries until the requested count fits"
            )

    def gen_obs(self) -> dict[str, Any]:
        """minigrid's observation without ``mission``: ``image`` and ``direction`` only."""
        obs = super().gen_obs()
        return {"image": obs["image"], "direction": obs["direction"]}
