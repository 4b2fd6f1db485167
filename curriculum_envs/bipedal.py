"""BipedalWalker with ACCEL's 8-D terrain task space (paper Sec. 5.3, App. K).

* :data:`BIPEDAL_TASK_SPACE` — the eight difficulty-ordered terrain axes, R_S = 230 (ACCEL's
  "solved" return) and CURATE defaults for this domain.
* :class:`TerrainConfig` — θ read as terrain parameters (low/high pairs sorted, kinds enabled).
* :class:`TerrainSegment` — one generated piece of terrain, as recorded in ``env.terrain_log``.
* :class:`ParametricBipedalWalker` — gymnasium's ``BipedalWalker`` whose terrain generator is
  replaced by one driven by θ, chosen at reset through ``options={"task": θ, "level_seed": s}``.
* :func:`mutate`, :data:`EASY_REGION`, :func:`sample_easy` — ACCEL's level editor for this
  domain and its "easy" starting region, as pure functions of (θ, generator).
* :data:`ZERO_SHOT_SUITE`, :func:`evaluate_zero_shot` — the seven test envs of the paper's
  Fig. 6 and the mean return on each plus their composite.
* :func:`make_zero_shot_env` — the entry point of the zero-shot ids (registered as data in
  :mod:`curriculum_envs.env_ids`); :func:`register_bipedal_envs` returns this domain's ids.

θ_e (all lows) is flat grass with no obstacle; θ_t (all highs) is ``BipedalWalkerMax``. The
terrain each axis drives, the obstacle rules and the choices beyond the paper (time limit,
CURATE defaults, optional Box2D) are written out in ``docs/bipedal-terrain.md``.

Example:
    >>> env = ParametricBipedalWalker()
    >>> theta = {**BIPEDAL_TASK_SPACE.as_mapping(BIPEDAL_TASK_SPACE.easiest), "stump_height_high": 2.0}
    >>> obs, info = env.reset(options={"task": theta, "level_seed": 3})
    >>> obs.shape, info["level_seed"], env.terrain_config.enabled_obstacles
    ((24,), 3, ('stump',))
    >>> all(0.0 <= seg.height <= 2.0 for seg in env.terrain_log if seg.kind == "stump")
    True
    >>> _, _, _, _, info = env.step(env.action_space.sample())
    >>> info["finished"]
    False
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import DependencyNotInstalled
from gymnasium.utils import EzPickle

from curriculum_envs.actions import check_action
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND, TASK_KEY, ParametricEnv
from curriculum_envs.spaces import Axis, TaskLike, TaskSpace

try:
    from gymnasium.envs.box2d import bipedal_walker as _walker

    _WalkerBase: type = _walker.BipedalWalker
    _BOX2D_ERROR: Exception | None = None
except (ImportError, DependencyNotInstalled) as _exc:  # gymnasium[box2d] is an optional extra
    _walker = None
    _BOX2D_ERROR = _exc

    class _WalkerBase(gym.Env):  # type: ignore[no-redef]
        """Stands in for gymnasium's BipedalWalker when Box2D is missing: refuses construction."""

        metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            raise DependencyNotInstalled(
                f"ParametricBipedalWalker needs Box2D ({_BOX2D_ERROR}); "
                'install it with `pip install "curriculum-envs[box2d]"`'
            )


__all__ = [
    "BIPEDAL_TASK_SPACE",
    "BIPEDAL_SOLVED_RETURN",
    "MAX_EPISODE_STEPS",
    "TerrainConfig",
    "TerrainSegment",
    "ParametricBipedalWalker",
    "EASY_REGION",
    "MUTATION_STEPS",
    "sample_easy",
    "mutate",
    "ZeroShotEnv",
    "ZERO_SHOT_SUITE",
    "evaluate_zero_shot",
    "make_zero_shot_env",
    "register_bipedal_envs",
    "STUMP_WIDTH",
    "STUMP_FLOAT",
    "STAIR_WIDTH",
    "PIT_DEPTH",
    "MIN_PIT_HIGH",
    "MIN_STUMP_HIGH",
    "MIN_STAIR_HIGH",
    "MIN_BOX_HEIGHT",
]

BIPEDAL_SOLVED_RETURN = 230.0
"""R_S: ACCEL's "solved" return on BipedalWalker."""

MAX_EPISODE_STEPS = 2000
"""Episode horizon of every id registered here (gymnasium's hardcore horizon)."""

STUMP_WIDTH = 1
"""Stump width in terrain steps: the only whole number in ACCEL's range [1, 2)."""

STUMP_FLOAT = 0.0
"""Height of a stump's underside above the ground, in terrain steps (ACCEL fixes it at 0)."""

STAIR_WIDTH = 4
"""Width of a stair step, in terrain steps."""

PIT_DEPTH = 4
"""Depth of a pit and of its wall boxes, in terrain steps."""

MIN_PIT_HIGH = 0.8
"""Pits are enabled only when the sorted pit-gap high bound reaches this many steps."""

MIN_STUMP_HIGH = 0.2
"""Stumps are enabled only when the sorted stump-height high bound reaches this many steps."""

MIN_STAIR_HIGH = 0.2
"""Stairs are enabled only when the sorted stair-height high bound reaches this many steps."""

MIN_BOX_HEIGHT = 0.01
"""Stumps and stair steps lower than this (in steps) create no Box2D box."""

_GRASS_RUN = (5, 10)  # integers(5, 10): gymnasium's TERRAIN_GRASS // 2 .. TERRAIN_GRASS - 1

BIPEDAL_TASK_SPACE = TaskSpace(
    [
        Axis("ground_roughness", 0, 10, step=0.6, description="grass roughness multiplier"),
        Axis("pit_gap_low", 0, 10, step=0.4, description="pit opening, low bound (steps)"),
        Axis("pit_gap_high", 0, 10, step=0.4, description="pit opening, high bound (steps)"),
        Axis("stump_height_low", 0, 5, step=0.2, description="stump height, low bound (steps)"),
        Axis("stump_height_high", 0, 5, step=0.2, description="stump height, high bound (steps)"),
        Axis("stair_height_low", 0, 5, step=0.2, description="stair rise, low bound (steps)"),
        Axis("stair_height_high", 0, 5, step=0.2, description="stair rise, high bound (steps)"),
        Axis("stair_steps", 1, 9, kind="int", step=1, description="stair count drawn in [0, n)"),
    ],
    solved_threshold=BIPEDAL_SOLVED_RETURN,
    name="BipedalWalker",
    teacher_defaults={
        # Not in Table 2 (no BipedalWalker column): N_s as on Leaper, a window of one ACCEL PPO
        # rollout (16 envs × 2048 steps), Δf_sync = 2^22 frames as on Leaper. Sec. 5.3: "CURATE
        # uses 25% off-curriculum sampling of previously solved tasks".
        "curate": {
            "off_curriculum": 0.25,
            "samples_per_round": 16,
            "sync_frames": 4194304,
            "window_frames": 32768,
            "initial_rounds": 4,
            "rounds": 2,
            "epsilon": 0.75,
            "eta_min": 0.05,
        },
        # IC judges a stage by the same R_D window as CURATE (one rollout), not IC's MultiRoom default.
        "incremental": {"window_frames": 32768},
        # Robust PLR on BipedalWalker (ACCEL paper's settings): positive value loss, β 0.1, ρ 0.5.
        "robust_plr": {
            "score_function": "positive_value_loss",
            "temperature": 0.1,
            "staleness_coef": 0.5,
            "replay_prob": 0.5,
            "buffer_size": 1000,
        },
        # ACCEL on BipedalWalker: replay rate 0.9, edit rate 1.0, 3 edits with ACCEL's own
        # per-parameter sizes (mutate below), new levels from the easy region (sample_easy).
        "accel": {
            "score_function": "positive_value_loss",
            "temperature": 0.1,
            "staleness_coef": 0.5,
            "replay_prob": 0.9,
            "buffer_size": 1000,
            "edit_prob": 1.0,
            "num_edits": 3,
            "mutation": "bipedal",
            "new_levels": "bipedal",
        },
        # ALP-GMM normalizes returns to [0, 1]: a fall costs −100, a fast finish scores about 300.
        "alp_gmm": {"reward_range": [-100.0, 300.0]},
    },
)
"""Θ of BipedalWalker: ACCEL's eight terrain axes, θ_e = lows (flat), θ_t = highs, R_S = 230."""


# ----------------------------------------------------------------------------- terrain parameters
@dataclass(frozen=True)
class TerrainConfig:
    """θ read as terrain parameters: each low/high pair sorted, sizes in terrain steps.

    Example:
        >>> config = TerrainConfig.from_task([1.0, 3.0, 0.5, 0, 0.1, 0, 0.3, 4])
        >>> config.pit_gap, config.enabled_obstacles
        ((0.5, 3.0), ('pit', 'stairs'))
    """

    ground_roughness: float
    pit_gap: tuple[float, float]
    stump_height: tuple[float, float]
    stair_height: tuple[float, float]
    stair_steps: int

    @classmethod
    def from_task(cls, task: TaskLike) -> TerrainConfig:
        """Validate ``task`` against :data:`BIPEDAL_TASK_SPACE` and sort its low/high pairs."""
        theta = BIPEDAL_TASK_SPACE.validate(task)

        def pair(low: float, high: float) -> tuple[float, float]:
            return (float(min(low, high)), float(max(low, high)))

        return cls(
            ground_roughness=float(theta[0]),
            pit_gap=pair(theta[1], theta[2]),
            stump_height=pair(theta[3], theta[4]),
            stair_height=pair(theta[5], theta[6]),
            stair_steps=int(theta[7]),
        )

    @property
    def enabled_obstacles(self) -> tuple[str, ...]:
        """The obstacle kinds this θ generates, in the fixed order pit, stump, stairs."""
        kinds = []
        if self.pit_gap[1] >= MIN_PIT_HIGH:
            kinds.append("pit")
        if self.stump_height[1] >= MIN_STUMP_HIGH:
            kinds.append("stump")
        if self.stair_height[1] >= MIN_STAIR_HIGH:
            kinds.append("stairs")
        return tuple(kinds)


@dataclass(frozen=True)
class TerrainSegment:
    """One generated piece of terrain, as recorded in ``ParametricBipedalWalker.terrain_log``.

    ``start`` and ``length`` count terrain points (the point ``i`` lies at ``x = i·TERRAIN_STEP``);
    sizes are in terrain steps. ``gap`` is a pit's opening (the U(low, high) draw), ``height`` a
    stump's height or a stair's rise, ``width`` a stump's or stair step's width, ``steps`` the
    number of stair steps and ``slope`` +1 (up) or −1 (down).
    """

    kind: str
    start: int
    length: int
    gap: float = 0.0
    height: float = 0.0
    width: int = 0
    steps: int = 0
    slope: int = 0


# ------------------------------------------------------------------------ ACCEL mutation operator
EASY_REGION: dict[str, tuple[float, float]] = {
    "ground_roughness": (0.0, 0.6),
    "pit_gap_low": (0.0, 0.8),
    "pit_gap_high": (0.0, 0.8),
    "stump_height_low": (0.0, 0.4),
    "stump_height_high": (0.0, 0.4),
    "stair_height_low": (0.0, 0.4),
    "stair_height_high": (0.0, 0.4),
    "stair_steps": (1, 1),
}
"""ACCEL's "easy" starting levels: each axis uniform in ``[low, high)`` (stair_steps = 1).

Pit gaps stay below 0.8, so no easy level has a pit; stumps and stairs below 0.4 steps may be
enabled, and a staircase of ``stair_steps = 1`` has no steps.
"""

MUTATION_STEPS: dict[str, float] = {
    "ground_roughness": 0.6,
    "pit_gap_low": 0.4,
    "pit_gap_high": 0.4,
    "stump_height_low": 0.2,
    "stump_height_high": 0.2,
    "stair_height_low": 0.2,
    "stair_height_high": 0.2,
    "stair_steps": 1,
}
"""ACCEL's edit size per axis; roughness moves by U(0, 0.6), every other axis by exactly this."""


def _check_generator(rng: Any, caller: str) -> None:
    """An int seed (the usual slip) would fail deep inside as ``'int' object has no attribute
    'integers'``; say what to pass instead, as :meth:`TaskSpace.sample` does."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"{caller}: rng must be a numpy Generator (numpy.random.default_rng(seed)), got {rng!r}")


def sample_easy(rng: np.random.Generator) -> np.ndarray:
    """A task from :data:`EASY_REGION`: each axis uniform in its range, each low/high pair sorted.

    Example:
        >>> theta = sample_easy(np.random.default_rng(0))
        >>> bool(theta[0] < 0.6 and theta[1] <= theta[2] < 0.8 and theta[7] == 1)
        True
    """
    _check_generator(rng, "sample_easy")
    low = np.array([EASY_REGION[name][0] for name in BIPEDAL_TASK_SPACE.names])
    high = np.array([EASY_REGION[name][1] for name in BIPEDAL_TASK_SPACE.names])
    theta = rng.uniform(low, high)
    theta[7] = EASY_REGION["stair_steps"][0]
    for first in (1, 3, 5):  # sorted pairs read as (low, high) in the task too
        theta[first : first + 2] = np.sort(theta[first : first + 2])
    return BIPEDAL_TASK_SPACE.validate(theta)


def mutate(theta: TaskLike, rng: np.random.Generator, n_edits: int = 3) -> tuple[np.ndarray, int]:
    """ACCEL's level edit: ``n_edits`` times move one random axis by its step in {−1, 0, +1}.

    Each edit picks an axis uniformly among the eight and a direction uniformly in {−1, 0, +1};
    roughness moves by ``direction·U(0, 0.6)``, pit bounds by 0.4, stump and stair heights by 0.2,
    stair_steps by 1; the result is clipped to the axis bounds. An edited level is a new level, so
    a fresh level seed is drawn from ``rng`` as well.

    Returns:
        (θ', level seed) — θ' a float64 array in :data:`BIPEDAL_TASK_SPACE`.

    Example:
        >>> child, seed = mutate(BIPEDAL_TASK_SPACE.easiest, np.random.default_rng(1), n_edits=1)
        >>> int(np.count_nonzero(child != BIPEDAL_TASK_SPACE.easiest)) <= 1, 0 <= seed < 2**31
        (True, True)
    """
    _check_generator(rng, "mutate")
    if isinstance(n_edits, bool) or not isinstance(n_edits, (int, np.integer)) or n_edits < 0:
        raise ValueError(f"n_edits must be a non-negative integer, got {n_edits!r}")
    space = BIPEDAL_TASK_SPACE
    child = space.validate(theta).copy()
    for _ in range(int(n_edits)):
        axis = int(rng.integers(space.dim))
        direction = int(rng.integers(-1, 2))
        name = space.names[axis]
        size = rng.uniform(0.0, MUTATION_STEPS[name]) if name == "ground_roughness" else MUTATION_STEPS[name]
        child[axis] = np.clip(child[axis] + direction * size, space.axes[axis].low, space.axes[axis].high)
    return space.validate(child), int(rng.integers(LEVEL_SEED_DRAW_BOUND))


# ------------------------------------------------------------------------------------ environment
class ParametricBipedalWalker(_WalkerBase, ParametricEnv):
    """gymnasium's BipedalWalker on terrain generated from θ, chosen at reset.

    Args:
        render_mode: ``None``, ``"rgb_array"`` or ``"human"``, passed to gymnasium.
        fixed_task: the task used when ``reset`` is given none (default θ_t); the zero-shot ids
            set it. A task in ``options`` still takes precedence.

    ``reset(seed=..., options={"task": θ, "level_seed": s})`` follows the contract of
    :mod:`curriculum_envs.parametric`; a level seed pins the terrain (and the walker's initial
    push). ``info`` holds ``task``, ``level_seed`` (-1 when none) and ``finished`` (False at
    reset; on each step, whether the walker passed the end of the terrain). After a reset,
    ``terrain_config`` is θ as terrain parameters and ``terrain_log`` the generated segments.
    The class adds no time limit: the registered ids wrap it in a 2000-step ``TimeLimit``.

    Example:
        >>> env = ParametricBipedalWalker(render_mode="rgb_array", fixed_task=[0, 5, 5, 0, 0, 0, 0, 1])
        >>> _, info = env.reset(seed=0)
        >>> info["task"].tolist()[:3], sorted({seg.kind for seg in env.terrain_log})
        ([0.0, 5.0, 5.0], ['grass', 'pit'])
        >>> env.render().shape
        (400, 600, 3)
    """

    metadata: dict[str, Any] = {**_WalkerBase.metadata, "task_space": BIPEDAL_TASK_SPACE}

    def __init__(self, render_mode: str | None = None, fixed_task: TaskLike | None = None) -> None:
        self.fixed_task = None if fixed_task is None else BIPEDAL_TASK_SPACE.validate(fixed_task)
        super().__init__(render_mode=render_mode, hardcore=False)
        EzPickle.__init__(
            self, render_mode=render_mode, fixed_task=None if fixed_task is None else self.fixed_task.tolist()
        )
        self.terrain_config = TerrainConfig.from_task(
            BIPEDAL_TASK_SPACE.target_task if self.fixed_task is None else self.fixed_task
        )
        self.terrain_log: list[TerrainSegment] = []
        self.finish_x = (_walker.TERRAIN_LENGTH - _walker.TERRAIN_GRASS) * _walker.TERRAIN_STEP

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode on terrain generated from θ = ``options["task"]`` (``fixed_task`` or θ_t)."""
        if self.fixed_task is not None and (options is None or options.get(TASK_KEY) is None):
            options = {**(options or {}), TASK_KEY: self.fixed_task}
        theta, _ = self.begin_task(seed, options)
        self.terrain_config = TerrainConfig.from_task(theta)
        self._new_world()
        # np_random is seeded by begin_task (from the level seed when pinned); seed=None keeps
        # gymnasium from reseeding it. gymnasium's reset calls _generate_terrain below.
        obs, info = super().reset(seed=None)
        return obs, {**info, **self.task_info(), "finished": False}

    def _new_world(self) -> None:
        """Replace gymnasium's Box2D world, which it keeps across resets, by a fresh one.

        Destroying the bodies does not return a world to its first state: its broad-phase tree
        and body lists keep the shape that earlier episodes gave them, the solver then meets the
        contacts in another order, and the same (θ, level seed) drifts apart within a few steps.
        Robust PLR and ACCEL replay levels, and gymnasium's ``check_env`` compares two seeded
        resets, so every episode starts in a world of its own.
        """
        self._destroy()
        self.world = _walker.Box2D.b2World()

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """gymnasium's step, plus ``info["finished"]``: the hull passed the end of the terrain.

        The action is checked first (:func:`~curriculum_envs.actions.check_action`): NaN, a shape
        other than (4,) or text is an :class:`~curriculum_envs.errors.InvalidActionError` and the
        world is not stepped. Values beyond [−1, 1] are clipped to it: gymnasium's walker reads
        only ``sign(a)`` and ``clip(|a|, 0, 1)`` (motor speed, torque and the torque cost), so a
        clipped action plays exactly as the unclipped one would.
        """
        action = check_action(self.action_space, action, clip=True)
        obs, reward, terminated, truncated, info = super().step(action)
        info["finished"] = bool(self.hull.position[0] > self.finish_x)
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ terrain generation
    def _generate_terrain(self, hardcore: bool) -> None:
        """Build the terrain of ``self.terrain_config`` (gymnasium's ``hardcore`` flag is ignored).

        Fills gymnasium's ``terrain`` (Box2D bodies), ``terrain_x``/``terrain_y`` (the ground
        line, one point per terrain step) and ``terrain_poly`` (for rendering), and records the
        segments in ``terrain_log``.
        """
        config, rng = self.terrain_config, self.np_random
        self.terrain, self.terrain_x, self.terrain_y = [], [], []
        self.terrain_log = []
        self._ground_y = _walker.TERRAIN_HEIGHT
        self._velocity = 0.0
        enabled = config.enabled_obstacles
        run = _walker.TERRAIN_STARTPAD
        while len(self.terrain_x) < _walker.TERRAIN_LENGTH:
            self._add_grass(run)
            if len(self.terrain_x) >= _walker.TERRAIN_LENGTH:
                break
            kind = enabled[int(rng.integers(len(enabled)))] if enabled else "grass"
            if kind == "pit":
                self._add_pit(*config.pit_gap)
            elif kind == "stump":
                self._add_stump(*config.stump_height)
            elif kind == "stairs":
                self._add_stairs(*config.stair_height, config.stair_steps)
            run = int(rng.integers(*_GRASS_RUN))
        self._add_ground_edges()

    def _add_point(self, y: float, x: float | None = None) -> None:
        """Append the next ground point (at ``i·TERRAIN_STEP`` unless ``x`` is given)."""
        if len(self.terrain_x) < _walker.TERRAIN_LENGTH:
            self.terrain_x.append(len(self.terrain_x) * _walker.TERRAIN_STEP if x is None else x)
            self.terrain_y.append(y)

    def _add_box(self, x0: float, x1: float, y0: float, y1: float, kind: str) -> None:
        """A static box [x0, x1] × [y0, y1] of gymnasium's obstacle fixture, tagged with its segment."""
        self.fd_polygon.shape.vertices = [(x0, y1), (x1, y1), (x1, y0), (x0, y0)]
        body = self.world.CreateStaticBody(fixtures=self.fd_polygon)
        body.color1, body.color2 = (255, 255, 255), (153, 153, 153)
        body.userData = (kind, len(self.terrain_log))
        self.terrain.append(body)

    def _add_grass(self, points: int) -> None:
        start = len(self.terrain_x)
        for k in range(points):
            i = len(self.terrain_x)
            if k > 0:  # the first point of a run keeps the height: obstacles meet flat ground
                self._velocity = 0.8 * self._velocity + 0.01 * np.sign(_walker.TERRAIN_HEIGHT - self._ground_y)
                if i > _walker.TERRAIN_STARTPAD:
                    self._velocity += self.np_random.uniform(-1, 1) / _walker.SCALE
                self._ground_y += self.terrain_config.ground_roughness * self._velocity
            self._add_point(self._ground_y)
        self.terrain_log.append(TerrainSegment("grass", start, len(self.terrain_x) - start))

    def _add_pit(self, low: float, high: float) -> None:
        step, start, y = _walker.TERRAIN_STEP, len(self.terrain_x), self._ground_y
        opening = float(self.np_random.uniform(low, high))
        gap = 1.0 + opening  # from the near wall's left edge to the far wall's, in steps
        floor_points = math.ceil(gap)
        x = start * step
        for left in (x, x + gap * step):
            self._add_box(left, left + step, y - PIT_DEPTH * step, y, "pit")
        self._add_point(y)
        for _ in range(floor_points):
            self._add_point(y - PIT_DEPTH * step)
        # The point climbing out (nominally at start + floor_points + 1) is pulled back by the
        # fractional part ceil(gap) - gap, so it meets the far wall's right edge.
        self._add_point(y, x=(start + 1 + gap) * step)
        self.terrain_log.append(TerrainSegment("pit", start, len(self.terrain_x) - start, gap=opening))

    def _add_stump(self, low: float, high: float) -> None:
        step, start, y = _walker.TERRAIN_STEP, len(self.terrain_x), self._ground_y
        height = float(self.np_random.uniform(low, high))
        if height > MIN_BOX_HEIGHT:
            x, bottom = start * step, y + STUMP_FLOAT * step
            self._add_box(x, x + STUMP_WIDTH * step, bottom, bottom + height * step, "stump")
        for _ in range(STUMP_WIDTH):
            self._add_point(y)
        self.terrain_log.append(
            TerrainSegment("stump", start, len(self.terrain_x) - start, height=height, width=STUMP_WIDTH)
        )

    def _add_stairs(self, low: float, high: float, max_steps: int) -> None:
        step, start, y = _walker.TERRAIN_STEP, len(self.terrain_x), self._ground_y
        rise = float(self.np_random.uniform(low, high))
        slope = 1 if self.np_random.random() < 0.5 else -1
        steps = int(self.np_random.integers(0, max_steps))
        if steps > 0:
            tops = [y + slope * (s + 1) * rise * step for s in range(steps)]
            before, after = [y, *tops[:-1]], [*tops[1:], tops[-1]]
            if rise > MIN_BOX_HEIGHT:
                x = start * step
                for s in range(steps):
                    left = x + s * STAIR_WIDTH * step
                    bottom = min(before[s], tops[s], after[s]) - step
                    self._add_box(left, left + STAIR_WIDTH * step, bottom, tops[s], "stairs")
                if slope < 0:  # landing: the first drop is a riser, not a ramp over the grass
                    self._add_box(x - step, x, tops[0] - step, y, "stairs")
            for s in range(steps):
                self._add_point(min(before[s], tops[s]))  # the riser point takes the lower level
                for _ in range(STAIR_WIDTH - 1):
                    self._add_point(tops[s])
            self._ground_y = tops[-1]
        self.terrain_log.append(
            TerrainSegment(
                "stairs", start, len(self.terrain_x) - start, height=rise, width=STAIR_WIDTH, steps=steps, slope=slope
            )
        )

    def _add_ground_edges(self) -> None:
        """gymnasium's ground: one edge body per pair of points, and the polygons it renders."""
        self.terrain_poly = []
        for i in range(len(self.terrain_x) - 1):
            edge = [(self.terrain_x[i], self.terrain_y[i]), (self.terrain_x[i + 1], self.terrain_y[i + 1])]
            self.fd_edge.shape.vertices = edge
            body = self.world.CreateStaticBody(fixtures=self.fd_edge)
            color = (76, 255 if i % 2 == 0 else 204, 76)
            body.color1 = body.color2 = color
            self.terrain.append(body)
            self.terrain_poly.append((edge + [(edge[1][0], 0), (edge[0][0], 0)], (102, 153, 76)))
        self.terrain.reverse()


# --------------------------------------------------------------------------------- zero-shot suite
@dataclass(frozen=True)
class ZeroShotEnv:
    """One env of the zero-shot test suite: a Gymnasium id and, for this package's ids, its fixed θ.

    Example:
        >>> ZERO_SHOT_SUITE["Stairs"].env_id, ZERO_SHOT_SUITE["Stairs"].task
        ('BipedalWalkerStairs-v0', (0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 2.0, 5.0))
    """

    env_id: str
    task: tuple[float, ...] | None = None
    description: str = ""

    def make(self, **kwargs: Any) -> gym.Env:
        """``gymnasium.make`` of this env (registering this module's ids first)."""
        register_bipedal_envs()
        return gym.make(self.env_id, **kwargs)


def _fixed(**values: float) -> tuple[float, ...]:
    task = dict(BIPEDAL_TASK_SPACE.as_mapping(BIPEDAL_TASK_SPACE.easiest), **values)
    return tuple(float(v) for v in BIPEDAL_TASK_SPACE.validate(task))


ZERO_SHOT_SUITE: dict[str, ZeroShotEnv] = {
    "BipedalWalker": ZeroShotEnv("BipedalWalker-v3", None, "gymnasium's normal terrain (1600 steps)"),
    "BipedalWalkerHardcore": ZeroShotEnv("BipedalWalkerHardcore-v3", None, "gymnasium's hardcore terrain"),
    "PitGap": ZeroShotEnv("BipedalWalkerPitGap-v0", _fixed(pit_gap_low=5, pit_gap_high=5), "pits 5 steps wide"),
    "Roughness": ZeroShotEnv("BipedalWalkerRoughness-v0", _fixed(ground_roughness=5), "roughness 5, no obstacle"),
    "Stairs": ZeroShotEnv(
        "BipedalWalkerStairs-v0",
        _fixed(stair_height_low=2, stair_height_high=2, stair_steps=5),
        "stairs of rise 2, up to 4 steps",
    ),
    "Stump": ZeroShotEnv(
        "BipedalWalkerStump-v0", _fixed(stump_height_low=2, stump_height_high=2), "stumps 2 steps high"
    ),
    "BipedalWalkerMax": ZeroShotEnv(
        "BipedalWalkerMax-v0", tuple(float(v) for v in BIPEDAL_TASK_SPACE.target_task), "θ_t, the target"
    ),
}
"""The seven test envs of the paper's Fig. 6, by name; each ``ZeroShotEnv.make()`` builds one."""


PolicyFn = Callable[[np.ndarray], Any]


def evaluate_zero_shot(
    policy_fn: PolicyFn,
    episodes: int = 10,
    seed: int = 0,
    *,
    batched: bool = True,
    names: str | Sequence[str] | None = None,
    max_episode_steps: int | None = None,
) -> dict[str, float]:
    """Mean return of ``policy_fn`` on each zero-shot env and their mean, ``"composite"`` (Fig. 6).

    Args:
        policy_fn: maps observations to actions. With ``batched`` it gets the (k, 24) float32
            observations of the k episodes still running on an env and returns (k, 4) actions;
            otherwise it gets one (24,) observation and returns one action.
        episodes: episodes per env; episode ``j`` is reset with seed ``seed + j`` (which pins the
            terrain of this package's envs too).
        seed: first episode seed.
        batched: see ``policy_fn``.
        names: a subset of :data:`ZERO_SHOT_SUITE` (default: all seven, in its order), or one
            name: a string is a single env name, not iterated into letters (as
            :func:`curriculum_envs.student.compare_teachers` takes a single teacher name).
        max_episode_steps: override every env's time limit (e.g. for quick checks); None keeps
            the registered limits (1600 for gymnasium's BipedalWalker-v3, 2000 elsewhere).

    Returns:
        ``{name: mean return}`` for each env, plus ``"composite"``, the mean over those envs.

    Example:
        >>> still = lambda obs: np.zeros((len(obs), 4))
        >>> result = evaluate_zero_shot(still, episodes=1, names=["Stump", "PitGap"], max_episode_steps=5)
        >>> sorted(result), result["composite"] == (result["Stump"] + result["PitGap"]) / 2
        (['PitGap', 'Stump', 'composite'], True)
    """
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    chosen = list(ZERO_SHOT_SUITE) if names is None else [names] if isinstance(names, str) else list(names)
    if not chosen:
        raise ValueError(f"names must name at least one zero-shot env, got none; choose among {list(ZERO_SHOT_SUITE)}")
    unknown = [name for name in chosen if name not in ZERO_SHOT_SUITE]
    if unknown:
        raise ValueError(f"unknown zero-shot envs {unknown}; choose among {list(ZERO_SHOT_SUITE)}")
    make_kwargs = {} if max_episode_steps is None else {"max_episode_steps": int(max_episode_steps)}
    results: dict[str, float] = {}
    for name in chosen:
        envs = [ZERO_SHOT_SUITE[name].make(**make_kwargs) for _ in range(int(episodes))]
        try:
            results[name] = float(np.mean(_run_episodes(envs, policy_fn, seed, batched)))
        finally:
            for env in envs:
                env.close()
    results["composite"] = float(np.mean([results[name] for name in chosen]))
    return results


def _run_episodes(envs: list[gym.Env], policy_fn: PolicyFn, seed: int, batched: bool) -> list[float]:
    """One episode on each env, in lockstep so a batched policy sees all running episodes at once."""
    obs = [env.reset(seed=int(seed) + j)[0] for j, env in enumerate(envs)]
    returns = [0.0] * len(envs)
    running = list(range(len(envs)))
    while running:
        if batched:
            actions = np.asarray(policy_fn(np.stack([obs[j] for j in running])), dtype=np.float32)
            if actions.shape != (len(running), 4):
                raise ValueError(f"a batched policy_fn must return shape ({len(running)}, 4), got {actions.shape}")
        else:
            actions = [np.asarray(policy_fn(obs[j]), dtype=np.float32) for j in running]
            # the same check as the batched path: a wrong shape must not reach the env's step,
            # where it fails as a bare IndexError (too short) or is silently cut (too long)
            wrong = next((a.shape for a in actions if a.shape != (4,)), None)
            if wrong is not None:
                raise ValueError(f"an unbatched policy_fn must return shape (4,), got {wrong}")
        still_running = []
        for j, action in zip(running, actions):
            obs[j], reward, terminated, truncated, _ = envs[j].step(action)
            returns[j] += float(reward)
            if not (terminated or truncated):
                still_running.append(j)
        running = still_running
    return returns


# ------------------------------------------------------------------------------------ registration
def make_zero_shot_env(name: str, **kwargs: Any) -> ParametricBipedalWalker:
    """Entry point of the zero-shot ids (``BipedalWalkerStairs-v0``, ...): the env of
    :data:`ZERO_SHOT_SUITE` ``[name]`` with its θ fixed."""
    entry = ZERO_SHOT_SUITE.get(name)
    if entry is None or entry.task is None:
        known = [key for key, value in ZERO_SHOT_SUITE.items() if value.task is not None]
        raise ValueError(f"unknown zero-shot BipedalWalker env {name!r}; known: {known}")
    return ParametricBipedalWalker(fixed_task=entry.task, **kwargs)


def register_bipedal_envs() -> list[str]:
    """This domain's Gymnasium ids, registered (``import curriculum_envs`` already did it).

    ``ParametricBipedalWalker-v0``, ``CurriculumBipedalWalker-v0`` and one ``BipedalWalker<Name>-v0``
    per zero-shot env with a fixed θ, all with a 2000-step time limit. Works without Box2D: the
    ids then fail at ``make`` with ``DependencyNotInstalled``.
    """
    from curriculum_envs.env_ids import BIPEDAL_ZERO_SHOT_IDS, register_envs

    register_envs()
    return ["ParametricBipedalWalker-v0", "CurriculumBipedalWalker-v0", *BIPEDAL_ZERO_SHOT_IDS.values()]


make_zero_shot_env.metadata = ParametricBipedalWalker.metadata  # what gymnasium.make reads for render modes
