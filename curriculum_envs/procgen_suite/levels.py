"""Starting any (θ, level seed) of a Procgen game on demand: seed jump, stale-field fixes, do(θ).

* :class:`GameSpec` — one game's declaration: task space per distribution mode, horizon, and how
  do(θ) is realized (an ``intervene`` edit of the decoded state, and/or ``seed_candidates`` for
  seed conditioning), plus ``measure`` which reads θ back from a state.
* :class:`Level` — a started level: the state bytes for ``set_state`` and the measured θ.
* :class:`LevelGenerator` — owns a ``num=1`` Procgen env and turns (θ, level seed) into a
  :class:`Level`; the same (θ, seed) always gives identical bytes.

The seed jump (``../shared/notes/procgen-suite.md`` §2): ``Game::reset`` reuses
``current_level_seed`` while ``episodes_remaining > 0`` and action −1 forces a reset. So the
generator patches those two fields of a template state, calls ``set_state`` and steps once with
action −1; the state it then reads is the first state of level S, exactly as an env built with
``start_level=S, num_levels=1`` would show it, up to two stale fields fixed here (Dodgeball's
``last_move_action`` → 7, Miner's ``diamonds_remaining`` → 0).

How θ acts on the level depends on the game (:mod:`curriculum_envs.procgen_suite.games`):

* **seed conditioning** (``seed_candidates``): the level seed s names a deterministic stream of
  Procgen seeds; the level is the first of them whose measured θ equals the request (Maze).
* **state editing** (``intervene``): the vanilla level of Procgen seed s, edited in place, or of
  the seed's base (``base_seed``: Leaper builds on a lane-free vanilla level, cheaper to reset).

Every state is validated (:func:`~curriculum_envs.procgen_suite.validation.validate`) before it is
returned, so nothing built here can make Procgen abort in ``set_state``.

Example:
    >>> from curriculum_envs.procgen_suite.games import MAZE
    >>> gen = LevelGenerator(MAZE, "easy")
    >>> level = gen.make([2], level_seed=7)
    >>> level.measured_task.tolist(), level.task.tolist()
    ([2.0], [2.0])
    >>> gen.make([2], level_seed=7).state == level.state
    True
"""

from __future__ import annotations

import dataclasses
import struct
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from curriculum_envs.procgen_suite import codec, validation
from curriculum_envs.procgen_suite.codec import ProcgenState, ProcgenStateError
from curriculum_envs.parametric import LEVEL_SEED_LIMIT
from curriculum_envs.spaces import TaskSpace

__all__ = [
    "GameSpec",
    "Level",
    "LevelGenerator",
    "SeedJumper",
    "load_state",
    "STALE_FIELDS",
    "STEP_FIELDS",
    "DISTRIBUTION_MODES",
    "make_procgen_env",
    "splitmix_seeds",
    "MAX_STATE_SIZE",
]

DISTRIBUTION_MODES: dict[str, int] = {"easy": 0, "hard": 1}
"""The distribution modes the suite defines task spaces for (Tables 5-8), with Procgen's ids."""

MAX_STATE_SIZE = 2**20
"""Procgen's own bound on a state's size (``procgen.env.MAX_STATE_SIZE``)."""

_INT = struct.Struct("<i")
_BASE_SEED_MEMO = 4096  # base seeds remembered per generator (a few ints each)

Intervene = Callable[[ProcgenState, np.ndarray, int, str], None]
Measure = Callable[[ProcgenState], np.ndarray]
SeedCandidates = Callable[[np.ndarray, int, str], Iterator[int]]
Predict = Callable[[int, np.ndarray, str], bool]


@dataclass(frozen=True)
class GameSpec:
    """How one Procgen game becomes a parametric domain.

    The rules the machinery relies on (determinism, validation, entities, step hooks) are in
    ``docs/procgen/game-modules.md``.

    Args:
        name: the domain name used in env ids (``"Leaper"`` → ``ParametricLeaper-v0``).
        game: Procgen's env name (``"leaper"``).
        task_spaces: the task space Θ of each distribution mode (``"easy"``, ``"hard"``).
        max_episode_steps: the game's own timeout (Table 4); Procgen ends episodes there.
        measure: reads θ back from a decoded level state (float64 array of the space's dim).
        intervene: ``intervene(state, θ, level_seed, mode)`` edits a decoded vanilla level in
            place to realize do(θ); new content must be drawn from generators seeded by the level
            seed (and the content's identity), so (θ, level seed) fixes the level.
        seed_candidates: for seed conditioning: the Procgen seeds to try, in order, for
            (θ, level seed, mode); the first whose measured θ equals the request is the level.
        predict: optional cheap filter for ``seed_candidates`` (True = worth jumping to).
        step_hook: optional, for games whose θ (or "-T" variant) changes the game's *dynamics*:
            a factory ``step_hook(num_slots, distribution_mode, **procgen_options)`` returning a
            :class:`~curriculum_envs.procgen_suite.hooks.StepHook`. The single env and the
            native vector env build one per env and, after every Procgen step, let it correct
            the step's reward / done / frame, end an episode Procgen keeps running, or replace
            a slot's step by a replay from a corrected state (Plunder's juice penalty,
            FruitBot-T's health). Default None: the envs' plain path, nothing per step.
        base_seed: optional, for games realized by state editing: ``base_seed(level_seed, mode)``
            is the Procgen seed whose vanilla level do(θ) edits into level seed ``level_seed``
            (default: the level seed itself). A game whose edit redraws the content Procgen spends
            most of its reset building points every level seed at a vanilla level without that
            content, so no level start pays Procgen for work the edit throws away (Leaper: a
            level without lanes, ≈ 0.2 ms to reset instead of up to 0.8 ms). It must depend on
            the level seed and the mode alone; the envs send their slots' natural resets to it.
    """

    name: str
    game: str
    task_spaces: Mapping[str, TaskSpace]
    max_episode_steps: int
    measure: Measure
    intervene: Intervene | None = None
    seed_candidates: SeedCandidates | None = None
    predict: Predict | None = None
    description: str = ""
    step_hook: Callable[..., Any] | None = None
    base_seed: Callable[[int, str], int] | None = None

    def __post_init__(self) -> None:
        if self.game not in codec.GAMES:
            raise ValueError(f"unknown Procgen game {self.game!r}; expected one of {', '.join(codec.GAMES)}")
        if (self.intervene is None) == (self.seed_candidates is None):
            raise ValueError(f"{self.name}: declare exactly one of intervene= or seed_candidates=")
        if self.base_seed is not None and self.intervene is None:
            raise ValueError(f"{self.name}: base_seed= is for games realized by state editing (intervene=)")
        unknown = sorted(set(self.task_spaces) - set(DISTRIBUTION_MODES))
        if unknown or not self.task_spaces:
            raise ValueError(
                f"{self.name}: task spaces must be declared for modes among {sorted(DISTRIBUTION_MODES)}, got {unknown}"
            )

    def task_space(self, distribution_mode: str) -> TaskSpace:
        """The task space of ``distribution_mode``; an unknown mode raises ValueError listing the declared ones."""
        if distribution_mode not in self.task_spaces:
            raise ValueError(
                f"{self.name} has no task space for distribution_mode={distribution_mode!r}; "
                f"choose one of {sorted(self.task_spaces)}"
            )
        return self.task_spaces[distribution_mode]


@dataclass(frozen=True)
class Level:
    """A started θ-level: ``state`` is ready for ``set_state``.

    The bytes are validated and carry ``done = 1``, so the slot they are loaded into reports
    ``first = True`` (a new episode) and its next step plays the level from its first frame.
    ``measured_task`` is θ read back from the state; ``procgen_seed`` the vanilla seed it
    started from.
    """

    state: bytes
    task: np.ndarray
    measured_task: np.ndarray
    level_seed: int
    procgen_seed: int


def splitmix_seeds(*words: int) -> Iterator[int]:
    """An endless deterministic stream of Procgen seeds in [0, 2**31) from the given words.

    SplitMix64 over a key mixed from ``words``: seeds look independent of each other and of the
    key, so nearby level seeds do not share candidate streams.
    """
    mask = (1 << 64) - 1
    state = 0x9E3779B97F4A7C15
    for word in words:
        state = ((state ^ (int(word) & mask)) * 0xBF58476D1CE4E5B9) & mask
        state ^= state >> 31
    while True:
        state = (state + 0x9E3779B97F4A7C15) & mask
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & mask
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & mask
        z ^= z >> 31
        yield int(z & 0x7FFFFFFF)


def make_procgen_env(game: str, num: int, distribution_mode: str, *, rand_seed: int = 0, **options: Any):
    """A ``procgen.ProcgenGym3Env`` with the options the suite uses (mode checked)."""
    from curriculum_envs.quiet_imports import silence_gym_notice

    silence_gym_notice()  # procgen imports the old gym, which prints a notice meant for gym users
    try:
        from procgen import ProcgenGym3Env
    except ImportError as exc:
        raise ImportError(
            f"the Procgen Curriculum Suite needs Procgen ({exc}); install the procgen extra: "
            "pip install 'curriculum-envs[procgen]' (in a checkout: pip install -e '.[procgen]')"
        ) from None

    if distribution_mode not in DISTRIBUTION_MODES:
        raise ValueError(f"distribution_mode must be one of {sorted(DISTRIBUTION_MODES)}, got {distribution_mode!r}")
    return ProcgenGym3Env(num=num, env_name=game, distribution_mode=distribution_mode, rand_seed=rand_seed, **options)


STEP_FIELDS = (
    "last_move_action",
    "move_action",
    "special_action",
    "action_vx",
    "action_vy",
    "action_vrot",
    "step_rand_int",
)
"""Base fields the last step before a reset writes (``BasicAbstractGame::game_step``) and the
reset leaves: after a seed jump they hold what the template's forced-reset step wrote, after a
natural episode end what the episode's last step wrote. They are re-drawn by every step before
use, but :meth:`LevelGenerator.make_from_reset` sets them to the jump's values so both routes give
identical bytes."""

STALE_FIELDS: dict[str, dict[str, int]] = {
    "dodgeball": {"base.last_move_action": 7},
    "miner": {"tail.diamonds_remaining": 0},
}
"""Fields a reset does not renew, set to what a fresh env shows (notes §2)."""


class SeedJumper:
    """Jumps a private ``num=1`` Procgen env of any of the 16 games to any level seed.

    ``jump(S)`` patches ``current_level_seed = S`` and ``episodes_remaining = 1`` into a
    template state, loads it and steps once with action −1 (a forced reset); ``vanilla(S)``
    decodes the result and fixes the stale fields (:data:`STALE_FIELDS`), giving the state an env
    built with ``start_level=S, num_levels=1`` starts in.

    Example:
        >>> jumper = SeedJumper("maze", "easy")
        >>> jumper.vanilla(12).header.current_level_seed
        12
        >>> jumper.close()
    """

    def __init__(self, game: str, distribution_mode: str = "easy", **env_options: Any) -> None:
        if game not in codec.GAMES:
            raise ValueError(f"unknown Procgen game {game!r}; expected one of {', '.join(codec.GAMES)}")
        self.game = game
        self.distribution_mode = distribution_mode
        self.mode_id = DISTRIBUTION_MODES.get(distribution_mode, -1)
        options = {"num_levels": 1, "start_level": 0, "num_threads": 0, **env_options}
        self.env = make_procgen_env(game, 1, distribution_mode, **options)
        self._ffi = self.env._ffi
        self._buffer = self._ffi.new(f"char[{MAX_STATE_SIZE}]")
        self._force_reset = np.array([-1], dtype=np.int32)
        template = self.read_state()
        validation.validate(codec.decode(template), game=game, distribution_mode=self.mode_id)
        offsets = codec.header_offsets(template)
        self._template = bytearray(template)
        self._seed_offset = offsets["current_level_seed"]
        _INT.pack_into(self._template, offsets["episodes_remaining"], 1)
        self._stale = [
            (path.split(".")[0], path.split(".")[1], value) for path, value in STALE_FIELDS.get(game, {}).items()
        ]
        self.jumps = 0

    def read_state(self) -> bytes:
        """The current state of the private env (reuses one 1 MiB buffer)."""
        n = self.env.call_c_func("get_state", 0, self._buffer, MAX_STATE_SIZE)
        return bytes(self._ffi.buffer(self._buffer, n))

    def jump(self, procgen_seed: int) -> bytes:
        """The first state of vanilla level ``procgen_seed``, before the stale-field fixes."""
        if not 0 <= int(procgen_seed) < 2**31:
            raise ProcgenStateError(f"Procgen seeds are in [0, 2**31), got {procgen_seed}")
        _INT.pack_into(self._template, self._seed_offset, int(procgen_seed))
        data = bytes(self._template)
        self.env.call_c_func("set_state", 0, data, len(data))
        self.env.act(self._force_reset)
        self.jumps += 1
        return self.read_state()

    def vanilla(self, procgen_seed: int) -> ProcgenState:
        """The decoded first state of vanilla level ``procgen_seed``, stale fields fixed."""
        return self.vanilla_with_bytes(procgen_seed)[1]

    def vanilla_with_bytes(self, procgen_seed: int) -> tuple[bytes, ProcgenState]:
        """:meth:`vanilla` and the bytes Procgen wrote for it (before the stale-field fixes)."""
        raw = self.jump(procgen_seed)
        state = codec.decode(raw)
        for part, name, value in self._stale:
            setattr(getattr(state, part), name, value)
        return raw, state

    def close(self) -> None:
        """Close the Procgen env behind it."""
        self.env.close()


def load_state(
    env: Any, index: int, data: bytes | ProcgenState, *, game: str, distribution_mode: int | None = None
) -> None:
    """``set_state`` of slot ``index``, only after the state passed :func:`~validation.validate`.

    ``data`` may be raw bytes (decoded and validated first) or a decoded state (validated, then
    encoded). Raises :class:`ProcgenStateError` instead of letting Procgen abort the process.
    """
    state = codec.decode(data) if isinstance(data, (bytes, bytearray, memoryview)) else data
    raw = validation.checked_state_bytes(state, game=game, distribution_mode=distribution_mode)
    env.call_c_func("set_state", int(index), raw, len(raw))


def _started(raw: bytes) -> bytes:
    """A just-reset state Procgen wrote, with ``done = 1`` (the slot that loads it reports a new
    episode): the bytes ``checked_state_bytes`` gives for the decoded state with ``done`` set
    (the codec round trip is byte-exact; a test pins the equality), without the decode /
    validate / encode. Nothing needs validating: every other byte is Procgen's own output for
    a level of the generator's game and mode (checked on the template), and ``done`` is a bool
    set to 1. A seed-conditioned level is this; one with stale fields to fix is not.
    """
    data = bytearray(raw)
    _INT.pack_into(data, codec.header_offsets(raw)["done"], 1)
    return bytes(data)


class LevelGenerator:
    """Builds θ-levels of one game with a :class:`SeedJumper`.

    Args:
        spec: the game's :class:`GameSpec`.
        distribution_mode: ``"easy"`` or ``"hard"``.
        cache_size: how many recent levels to keep (replay-based teachers revisit levels; a
            level's bytes are ≈ 25 KB); 0 disables the cache.
        **env_options: Procgen options (``use_backgrounds``, ``restrict_themes``, ...); they must
            match the env the levels are loaded into, which the suite's envs guarantee.
    """

    def __init__(
        self, spec: GameSpec, distribution_mode: str = "easy", *, cache_size: int = 1024, **env_options: Any
    ) -> None:
        self.spec = spec
        self.distribution_mode = distribution_mode
        self.task_space = spec.task_space(distribution_mode)
        self.mode_id = DISTRIBUTION_MODES[distribution_mode]
        self.jumper = SeedJumper(spec.game, distribution_mode, **env_options)
        self.env = self.jumper.env
        reference = self.jumper.vanilla(0)  # what every jump shares: header and step fields
        self._reference_header = reference.header
        # the reference header's values in field order: a copy is one constructor call
        self._reference_header_values = tuple(
            getattr(reference.header, f.name) for f in dataclasses.fields(reference.header)
        )
        self._reference_step = {name: getattr(reference.base, name) for name in STEP_FIELDS}
        self._base_seeds: dict[int, int] = {}  # level seed -> base seed, for the rule's recent answers
        self._cache: OrderedDict[tuple, Level] = OrderedDict()
        self.cache_size = int(cache_size)

    @property
    def jumps(self) -> int:
        """Number of seed jumps made so far."""
        return self.jumper.jumps

    # ------------------------------------------------------------------ levels
    def make(self, task: Any, level_seed: int) -> Level:
        """Start task θ on level seed ``level_seed``: returns validated bytes and the measured θ."""
        theta = self.task_space.validate(task)
        level_seed = int(level_seed)
        if not 0 <= level_seed < LEVEL_SEED_LIMIT:  # beyond, a seed would alias a smaller one (64-bit streams)
            raise ProcgenStateError(f"level_seed must be in [0, 2**63), got {level_seed}")
        key = (tuple(theta.tolist()), level_seed)
        cached = self._cache.get(key)
        if cached is not None:
            self._cache.move_to_end(key)
            return cached
        spec = self.spec
        data = None
        if spec.seed_candidates is not None:
            raw, state, procgen_seed, measured = self._condition(theta, level_seed)
            if not self.jumper._stale:  # Procgen's own bytes: only `done` changes (see _started)
                data = _started(raw)
        else:
            procgen_seed = self.base_seed(level_seed)
            state = self.jumper.vanilla(procgen_seed)
            spec.intervene(state, theta, level_seed, self.distribution_mode)
            measured = spec.measure(state)
        if data is None:  # edited or stale-fixed: validate what goes to set_state
            state.header.done = 1  # the env that loads it reports first = True: a new episode
            data = validation.checked_state_bytes(state, game=spec.game, distribution_mode=self.mode_id)
        level = Level(data, theta, np.asarray(measured, dtype=np.float64), level_seed, procgen_seed)
        self._remember(key, level)
        return level

    def base_seed(self, level_seed: int) -> int:
        """The Procgen seed whose vanilla level do(θ) edits into level seed ``level_seed``
        (:attr:`GameSpec.base_seed`; the level seed itself for most games). Only for games
        realized by state editing."""
        level_seed = int(level_seed)
        if self.spec.base_seed is None:
            return level_seed % 2**31
        base = self._base_seeds.get(level_seed)
        if base is None:  # the vector env asks once when it sends a reset there, once when it adopts it
            if len(self._base_seeds) >= _BASE_SEED_MEMO:
                self._base_seeds.clear()
            base = self._base_seeds[level_seed] = int(self.spec.base_seed(level_seed, self.distribution_mode))
        return base

    def make_from_reset(self, raw: bytes, task: Any, level_seed: int | None = None) -> Level:
        """θ-level built from a state Procgen has just reset naturally (the end of an episode),
        without a seed jump.

        Only for games realized by state editing (``intervene``). ``raw`` is a slot's state right
        after its episode ended (Procgen resets inside that step) to the vanilla level of
        ``base_seed(level_seed)``, the seed the env fixed for that reset in advance; without a
        ``base_seed`` rule the level seed is the Procgen seed the reset drew and may be left out.
        Procgen's reset renews every level field except the stale ones a jump also fixes
        (:data:`STALE_FIELDS`) and the step fields (:data:`STEP_FIELDS`); those and the
        bookkeeping header fields are set to what the generator's jumps hold, so the bytes equal
        ``make(task, level_seed)`` exactly (a replay of the pair through the generator gives the
        same level).
        """
        spec = self.spec
        if spec.intervene is None:
            raise ProcgenStateError(
                f"{spec.name} is realized by seed conditioning: its levels need make(), not make_from_reset()"
            )
        theta = self.task_space.validate(task)
        state = codec.decode(raw)
        if state.game != spec.game or state.header.distribution_mode != self.mode_id:
            raise ProcgenStateError(
                f"make_from_reset: a {state.game} state in mode {state.header.distribution_mode}, "
                f"expected {spec.game} in mode {self.mode_id}"
            )
        if state.header.cur_time != 0:
            raise ProcgenStateError(
                f"make_from_reset: the state is {state.header.cur_time} steps into its episode, not just reset"
            )
        procgen_seed = int(state.header.current_level_seed)
        if level_seed is None:
            if spec.base_seed is not None:
                raise ProcgenStateError(
                    f"make_from_reset: {spec.name} edits the vanilla level of base_seed(level seed); "
                    "pass the level seed whose base the reset was sent to"
                )
            level_seed = procgen_seed
        level_seed = int(level_seed)
        if self.base_seed(level_seed) != procgen_seed:
            raise ProcgenStateError(
                f"make_from_reset: the reset is vanilla level {procgen_seed}, but level seed {level_seed} "
                f"is built on vanilla level {self.base_seed(level_seed)}"
            )
        header = type(self._reference_header)(*self._reference_header_values)
        header.rand_gen = state.header.rand_gen
        header.current_level_seed = header.prev_level_seed = procgen_seed
        state.header = header
        for name, value in self._reference_step.items():
            setattr(state.base, name, value)
        for part, name, value in self.jumper._stale:
            setattr(getattr(state, part), name, value)
        spec.intervene(state, theta, level_seed, self.distribution_mode)
        measured = spec.measure(state)
        state.header.done = 1
        data = validation.checked_state_bytes(state, game=spec.game, distribution_mode=self.mode_id)
        level = Level(data, theta, np.asarray(measured, dtype=np.float64), level_seed, procgen_seed)
        self._remember((tuple(theta.tolist()), level_seed), level)  # a replay of it needs no jump
        return level

    def _remember(self, key: tuple, level: Level) -> None:
        if self.cache_size > 0:
            self._cache[key] = level
            self._cache.move_to_end(key)
            if len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)

    def _condition(self, theta: np.ndarray, level_seed: int, max_tries: int = 10_000):
        spec = self.spec
        mode = self.distribution_mode
        for tries, candidate in enumerate(spec.seed_candidates(theta, level_seed, mode)):
            if tries >= max_tries:
                break
            if spec.predict is not None and not spec.predict(candidate, theta, mode):
                continue
            raw, state = self.jumper.vanilla_with_bytes(candidate)
            measured = spec.measure(state)
            if np.array_equal(measured, theta):
                return raw, state, candidate, measured
        raise ProcgenStateError(f"{spec.name}: no level with θ = {theta.tolist()} among {max_tries} candidate seeds")

    def close(self) -> None:
        """Close the seed jumper's Procgen env."""
        self.jumper.close()

    def __repr__(self) -> str:
        return f"LevelGenerator({self.spec.name}, {self.distribution_mode})"
