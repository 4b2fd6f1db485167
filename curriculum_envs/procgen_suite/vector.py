"""The native vectorized Procgen curriculum env: one ``ProcgenGym3Env`` with N slots, one teacher.

* :class:`ProcgenCurriculumVectorEnv` — a gymnasium ``VectorEnv`` over one Procgen vector env;
  a fresh θ-level is swapped into a slot whenever its episode ends.
* :func:`make_procgen_curriculum_vector_env` — the vector entry point of ``Curriculum<Game>-v0``
  (``gymnasium.make_vec("CurriculumLeaper-v0", num_envs=64, teacher="curate")``).

The teacher is embedded through the curriculum core (:class:`~curriculum_envs.episodes.Curriculum`),
as in every curriculum env; the info keys are those of :mod:`curriculum_envs.episodes` plus
``measured_task`` (θ read back from the level's state), ``episode_measured_task`` and
``prev_level_complete`` (Procgen's success flag). A level reaches a slot as state bytes through
Procgen's single-index ``set_state``, built ahead while Procgen's threads step, or edited from the
vanilla level Procgen itself reset a finished slot to (no seed jump). Autoreset is ``SAME_STEP``
(Procgen's own) or ``DISABLED``. The level routes, the prefetch, the step hooks and the
terminated/truncated rule are written out in ``docs/procgen/vector-env.md``.

Example:
    >>> envs = ProcgenCurriculumVectorEnv("Leaper", num_envs=4, teacher="dr", seed=0)
    >>> obs, info = envs.reset(seed=0)
    >>> obs.shape, obs.dtype, info["task"].shape
    ((4, 64, 64, 3), dtype('uint8'), (4, 2))
    >>> bool((info["measured_task"] == info["task"]).all())
    True
    >>> obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    >>> envs.close()
"""

from __future__ import annotations

import dataclasses
import os
import struct
from collections import deque
from dataclasses import dataclass
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from curriculum_envs.episodes import Curriculum, Draw
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.procgen_suite.codec import header_offsets
from curriculum_envs.procgen_suite.hooks import StepOutcome
from curriculum_envs.procgen_suite.interface import (
    ACTION_SPACE,
    OBSERVATION_SPACE,
    RENDER_FPS,
    check_actions,
    check_procgen_options,
    resolve_spec,
)
from curriculum_envs.procgen_suite.levels import MAX_STATE_SIZE, GameSpec, Level, LevelGenerator, make_procgen_env
from curriculum_envs.procgen_suite.terminal import terminal_rewards
from curriculum_envs.teachers import Teacher

_INT = struct.Struct("<i")


@dataclass(frozen=True)
class _Draw:
    """One teacher choice (:class:`~curriculum_envs.episodes.Draw`) and its level, once built."""

    draw: Draw
    level: Level | None

    @property
    def task(self) -> np.ndarray:
        return self.draw.task

    @property
    def level_seed(self) -> int | None:
        return self.draw.level_seed


__all__ = [
    "ProcgenCurriculumVectorEnv",
    "make_procgen_curriculum_vector_env",
    "resolve_spec",
    "OBSERVATION_SPACE",
    "ACTION_SPACE",
]

_SLOT_MEMORY = 2**20
"""What one Procgen slot may take, an upper bound (measured: 0.17 MB for Leaper, 0.75 MB for Maze)."""


def _check_memory_for(num_envs: int) -> None:
    """Refuse a slot count whose Procgen env cannot fit in this machine's memory: Procgen would
    allocate until the kernel kills the process, with no Python error at all."""
    try:
        physical = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # not a POSIX system: nothing to compare with
        return
    if num_envs * _SLOT_MEMORY > physical:
        raise ValueError(
            f"num_envs={num_envs} would need about {num_envs * _SLOT_MEMORY / 2**30:.0f} GiB for Procgen's slots "
            f"(up to 1 MiB each); this machine has {physical / 2**30:.0f} GiB"
        )


class ProcgenCurriculumVectorEnv(VectorEnv):
    """N Procgen slots in one native vector env, every episode a θ-level chosen by one teacher.

    Args:
        game: a :class:`GameSpec` or its name (``"Leaper"``, ``"maze"``, ``"CurriculumMaze-v0"``).
        num_envs: number of slots N.
        teacher: a teacher name (see :func:`~curriculum_envs.teachers.make_teacher`) or instance.
        teacher_kwargs: keyword arguments for a teacher built by name (over the task space's
            ``teacher_defaults``).
        distribution_mode: ``"easy"`` or ``"hard"``; picks the task space (Tables 5-8).
        autoreset_mode: ``SAME_STEP`` (default) or ``DISABLED``; see the module docstring.
        seed: seeds the teacher (when built by name), the level seeds and Procgen.
        pin_levels: accepted for parity with CurriculumVectorEnv; a Procgen level always has a
            seed, so one is drawn (and reported) for every episode the teacher does not pin.
        prefetch: how many levels to build ahead while Procgen steps (default ⌈N/16⌉).
        adopt_resets: for games realized by state editing, build a fresh level (one the
            teacher does not pin) from a vanilla level Procgen itself reset a finished slot to,
            instead of jumping the generator to a new seed: the reset was sent to the base of a
            level seed drawn in advance, and the bytes equal ``LevelGenerator.make(θ, that
            level seed)`` exactly (see
            :meth:`~curriculum_envs.procgen_suite.levels.LevelGenerator.make_from_reset`). It
            saves the jump, the dominant cost of a level start, and the edit runs while
            Procgen steps (the module docstring says how).
        terminal_reward: pay only the completion bonus on the done step (the "-T" mode of
            App. E.2); the teacher then learns from terminal returns too.
        completion_bonus: the bonus of terminal mode (10, as every Procgen game pays).
        num_threads: Procgen's stepping threads.
        render_mode: ``None`` or ``"rgb_array"`` (Procgen's 512×512 frames, slower).
        **procgen_options: ``center_agent``, ``use_backgrounds``, ``use_monochrome_assets``,
            ``restrict_themes``, ``paint_vel_info``.
    """

    def __init__(
        self,
        game: str | GameSpec,
        num_envs: int = 64,
        teacher: str | Teacher = "curate",
        *,
        teacher_kwargs: Mapping[str, Any] | None = None,
        distribution_mode: str = "easy",
        autoreset_mode: AutoresetMode | str = AutoresetMode.SAME_STEP,
        seed: int | None = None,
        pin_levels: bool = True,
        prefetch: int | None = None,
        adopt_resets: bool = True,
        terminal_reward: bool = False,
        completion_bonus: float = 10.0,
        num_threads: int = 4,
        render_mode: str | None = None,
        **procgen_options: Any,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        _check_memory_for(int(num_envs))
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            raise ValueError(
                "Procgen resets a slot inside the step that ends its episode: use "
                "autoreset_mode=SAME_STEP (native) or DISABLED (with reset(options={'reset_mask': mask}))"
            )
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.spec_game = resolve_spec(game)
        options = check_procgen_options(procgen_options)
        self.num_envs = int(num_envs)
        self.distribution_mode = distribution_mode
        self.task_space = self.spec_game.task_space(distribution_mode)
        self.generator = LevelGenerator(self.spec_game, distribution_mode, **options)
        self.env = make_procgen_env(
            self.spec_game.game,
            self.num_envs,
            distribution_mode,
            rand_seed=0 if seed is None else int(seed),
            num_threads=num_threads,
            render_mode=render_mode,
            **options,
        )
        self.render_mode = render_mode
        self.single_observation_space = OBSERVATION_SPACE
        self.single_action_space = ACTION_SPACE
        self.observation_space = batch_space(OBSERVATION_SPACE, self.num_envs)
        self.action_space = batch_space(ACTION_SPACE, self.num_envs)
        self.metadata = {
            "autoreset_mode": self.autoreset_mode,
            "task_space": self.task_space,
            "render_modes": ["rgb_array"],
            "render_fps": RENDER_FPS,
        }
        # a Procgen level always has a seed: this env draws one where the teacher gives none,
        # from the curriculum's generator, once it knows whether a slot's own reset will serve
        self.curriculum = Curriculum(
            self.task_space,
            teacher,
            num_slots=self.num_envs,
            teacher_kwargs=teacher_kwargs,
            seed=seed,
            pin_levels=False,
        )
        self.teacher = self.curriculum.teacher
        self.pin_levels = pin_levels
        self.prefetch = max(1, -(-self.num_envs // 16)) if prefetch is None else int(prefetch)
        self.terminal_reward = bool(terminal_reward)
        self.completion_bonus = float(completion_bonus)
        self.max_episode_steps = self.spec_game.max_episode_steps
        self._queue: deque[_Draw] = deque()  # the teacher's next levels, built ahead where useful
        self.adopt_resets = bool(adopt_resets) and self.spec_game.intervene is not None
        # vanilla levels Procgen reset finished slots to while those slots got a level built
        # earlier: each becomes a queued fresh level while Procgen steps (see _top_up)
        self._spare_resets: deque[tuple[bytes, int]] = deque()  # (state, its level seed)
        # where no reset is adopted, every natural reset is overwritten by set_state: point them
        # all at the easiest task's level, the cheapest for Procgen to build (see _with_next_seed)
        self._discarded_reset_seed = (
            None if self.adopt_resets else self.generator.make(self.task_space.low, 0).procgen_seed
        )
        if self._discarded_reset_seed is not None and self._discarded_reset_seed >= LEVEL_SEED_DRAW_BOUND:
            self._discarded_reset_seed = None  # the range [s, s + 1) must fit an int32
        self._buffer = self.env._ffi.new(f"char[{MAX_STATE_SIZE}]")
        self._seed_offsets: tuple[int, int, int] | None = None  # level_seed_low / _high in a state
        self._header_prefix = b""
        n = self.num_envs
        self._episodes = self.curriculum.ledger
        self._measured = np.zeros((n, self.task_space.dim))
        self._needs_reset = np.ones(n, dtype=bool)
        # the level seed each slot's next natural reset is built on (its Procgen seed is that
        # seed's base, fixed in advance by _with_next_seed)
        self._reset_level_seeds = np.full(n, -1, dtype=np.int64)
        # (level seed, its base seed) for the next natural resets, drawn while Procgen steps
        self._reset_seed_queue: deque[tuple[int, int]] = deque()
        self._actions = np.zeros(n, dtype=np.int32)
        self._info_buffers = getattr(self.env, "_info", None)
        self._every = np.ones(n, dtype=bool)
        # the game's per-step rule (GameSpec.step_hook), None for most games: the plain path
        self._hook = (
            None if self.spec_game.step_hook is None else self.spec_game.step_hook(n, distribution_mode, **options)
        )
        self._ended_by_hook = np.zeros(n, dtype=bool)  # DISABLED: a held slot Procgen did not reset
        self.levels_loaded = 0
        self.levels_built_ahead = 0  # loads whose level was ready before the slot's episode ended

    # ----------------------------------------------------------- teacher side
    def _draw_level(self, own_reset: int | None = None) -> _Draw:
        """The teacher's next (θ, level seed); built now unless a reset will serve it.

        Where a vanilla reset is ready to be edited (``own_reset``: the index of the slot about
        to load this draw, which Procgen has just reset; else the oldest spare reset), its level
        seed is offered to the teacher first (:meth:`Teacher.offer_fresh_seed`). A teacher that
        pins a fresh seed on every new level (Robust PLR, ACCEL) takes it, and that level is an
        edit of the reset too, with no seed jump; a teacher that gives no seed leaves it to the
        reset as before.
        """
        offered, spare = None, False
        if self.adopt_resets:
            if own_reset is not None:
                offered = int(self._reset_level_seeds[own_reset])
            elif self._spare_resets:
                offered, spare = self._spare_resets[0][1], True
        draw = self.curriculum.draw(offered_seed=offered)
        task, level_seed = draw.task, draw.level_seed
        if level_seed is None and self.adopt_resets:  # built from a reset: a spare (_top_up) or the slot's own
            return _Draw(draw, None)
        if offered is not None and level_seed == offered:  # the teacher took the reset's seed
            if not spare:
                return _Draw(draw, None)  # built from the slot's own reset in _load
            raw, _ = self._spare_resets.popleft()
            return _Draw(draw, self.generator.make_from_reset(raw, task, level_seed))
        return _Draw(draw, self._build(task, level_seed))

    def _build(self, task: np.ndarray, level_seed: int | None) -> Level:
        if level_seed is None:  # a Procgen level always has a seed: draw one (and report it)
            level_seed = self.curriculum.draw_level_seed()
        return self.generator.make(task, level_seed)

    def _load_next(self, index: int, *, just_reset: bool) -> None:
        """Load the teacher's next level into slot ``index``: the oldest queued draw (built while
        Procgen stepped), or one drawn now, which the slot's own fresh reset may serve."""
        if self._queue:
            self._load(index, self._queue.popleft(), just_reset=just_reset, queued=True)
        else:
            self._load(index, self._draw_level(index if just_reset else None), just_reset=just_reset, queued=False)

    def _top_up(self) -> None:
        """Called while Procgen's threads step the slots: draw the next levels and build them.

        A fresh level of a state-editing game is built from a spare reset (a vanilla level a
        finished slot was reset to while that slot got an already built level); with no spare
        left it waits and is built at load time from the slot's own reset. Either way its bytes
        are ``make(θ, seed of that reset)``: where the reset comes from only moves the work
        into the time Procgen's threads step, off the step's critical path.
        """
        while len(self._queue) < self.prefetch:
            self._queue.append(self._draw_level())
        if self._discarded_reset_seed is None:
            while len(self._reset_seed_queue) < self.prefetch:
                self._reset_seed_queue.append(self._draw_reset_seed())
        if not self._spare_resets:
            return
        for k, draw in enumerate(self._queue):
            if draw.level is None:
                raw, level_seed = self._spare_resets.popleft()
                level = self.generator.make_from_reset(raw, draw.task, level_seed)
                self._queue[k] = dataclasses.replace(draw, level=level)
                if not self._spare_resets:
                    return

    def _draw_reset_seed(self) -> tuple[int, int]:
        """A level seed for a slot's next natural reset, and the Procgen seed it goes to."""
        level_seed = self.curriculum.draw_level_seed()
        return level_seed, self.generator.base_seed(level_seed)  # < 2**31 - 1: base + 1 fits

    def _prime_queue(self) -> None:
        """Build the queued fresh levels now (seed jumps): the spare resets then keep them built."""
        self._top_up()
        for k, draw in enumerate(self._queue):
            if draw.level is None:
                self._queue[k] = dataclasses.replace(draw, level=self._build(draw.task, draw.level_seed))

    def _drop_queue(self) -> None:
        """Hand the queued draws back to the teacher, newest first (a teacher that re-offers
        returned tasks then offers them in the order it first handed them out)."""
        self._spare_resets.clear()
        queued = [(d.draw.episode_id, d.task, d.level_seed) for d in self._queue]
        self._queue.clear()
        self.curriculum.hand_back(queued)

    def _slot_state(self, index: int) -> bytes:
        n = self.env.call_c_func("get_state", int(index), self._buffer, MAX_STATE_SIZE)
        return bytes(self.env._ffi.buffer(self._buffer, n))

    def _load(self, index: int, drawn: _Draw, *, just_reset: bool = False, queued: bool = False) -> None:
        """Put a level into slot ``index`` (one single-index set_state) and start its record.

        ``just_reset``: the slot has just ended an episode, so Procgen already reset it to a fresh
        vanilla level; a draw without a level (or pinned to that reset's seed) is then built from
        that state (no seed jump), a draw with one leaves that state as a spare for the next
        queued level. ``queued``: the draw comes from the queue (counted as built ahead if it
        has its level).
        """
        level, own_reset_used = drawn.level, False
        if queued and level is not None:
            self.levels_built_ahead += 1
        if level is None:
            reset_seed = int(self._reset_level_seeds[index])
            own_reset_used = just_reset and drawn.level_seed in (None, reset_seed)
            if own_reset_used:  # the slot's own fresh reset serves
                level = self.generator.make_from_reset(self._slot_state(index), drawn.task, reset_seed)
            else:
                level = self._build(drawn.task, drawn.level_seed)
        if just_reset and not own_reset_used and self.adopt_resets and len(self._spare_resets) < self.prefetch:
            # edited into a queued level in _top_up
            self._spare_resets.append((self._slot_state(index), int(self._reset_level_seeds[index])))
        data = self._with_next_seed(level.state, index)
        self.env.call_c_func("set_state", int(index), data, len(data))
        if self._hook is not None:
            self._hook.start(index, level.measured_task, data)
            self._ended_by_hook[index] = False
        self.curriculum.start(index, drawn.draw, task=level.task, level_seed=level.level_seed)
        self._measured[index] = level.measured_task
        self._needs_reset[index] = False
        self.levels_loaded += 1

    def _with_next_seed(self, data: bytes, index: int) -> bytes:
        """The level's bytes for slot ``index`` with the seed of its next natural reset fixed in
        advance.

        Procgen's reset draws ``current_level_seed = level_seed_low + x % (level_seed_high −
        level_seed_low)``; the generator's states carry its ``num_levels=1`` range, so every slot
        would reset to one seed. Each loaded level gets the range [b, b + 1) instead, where b is
        the base (``LevelGenerator.base_seed``) of a level seed drawn from this env's seeded
        generator and kept as the slot's ``_reset_level_seeds`` entry: the vanilla levels Procgen
        resets the slots to are distinct, each is the base of the level seed it becomes, and the
        same ``reset(seed=)`` gives the same ones. Only Procgen's choice of the next level reads
        these two fields.

        Where resets are not adopted (seed-conditioned games such as Maze, or ``adopt_resets=
        False``) the level Procgen resets a slot to is never seen: the next ``set_state``
        overwrites all of it. Those resets all go to the Procgen seed of θ_e's level instead,
        the cheapest level to build (a Maze reset costs Procgen ≈ 0.02 ms of CPU at θ = 0 and
        ≈ 0.4 ms at θ = 6, measured), so a finished slot's thread is free sooner.
        """
        if self._seed_offsets is None or data[: self._seed_offsets[2]] != self._header_prefix:
            offsets = header_offsets(data)
            self._seed_offsets = (offsets["level_seed_low"], offsets["level_seed_high"], offsets["level_seed_low"])
            self._header_prefix = data[: offsets["level_seed_low"]]
        low_at, high_at, _ = self._seed_offsets
        next_seed = self._discarded_reset_seed
        if next_seed is None:
            level_seed, next_seed = (
                self._reset_seed_queue.popleft() if self._reset_seed_queue else self._draw_reset_seed()
            )
            self._reset_level_seeds[index] = level_seed
        patched = bytearray(data)
        _INT.pack_into(patched, low_at, next_seed)
        _INT.pack_into(patched, high_at, next_seed + 1)
        return bytes(patched)

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """The learner feedback channel, as :meth:`CurriculumVectorEnv.report_scores`.

        ``episode_ids`` are ``info["finished_episode_id"]`` (or ``info["episode_id"]``) entries of
        finished episodes; returns how many matched a recently finished episode.
        """
        return self.curriculum.report_scores(episode_ids, scores)

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Give every slot (or the ``options["reset_mask"]`` slots) a fresh teacher θ-level.

        ``reset(seed=s)`` reseeds the teacher and the level seeds and restarts the episode
        numbering (prefetched levels go back to the teacher), so the same seed gives the same
        tasks and levels. Episodes cut short are not reported; their tasks are abandoned.
        """
        self._check_open()
        options = dict(options or {})
        unknown = sorted(set(options) - {"reset_mask"})
        if unknown:
            raise ValueError(
                f"unknown reset options {unknown}: ProcgenCurriculumVectorEnv chooses tasks itself "
                "(to play given tasks use the Parametric* env); only 'reset_mask' is accepted"
            )
        mask = options.get("reset_mask")
        if mask is None:
            indices = np.arange(self.num_envs)
        else:
            mask = np.asarray(mask, dtype=bool).reshape(-1)
            if mask.shape[0] != self.num_envs:
                raise ValueError(f"reset_mask has {mask.shape[0]} entries for {self.num_envs} slots")
            indices = np.flatnonzero(mask)
        if seed is not None:  # the same order as CurriculumVectorEnv: reseed, then hand tasks back
            base = seed if isinstance(seed, (int, np.integer)) else seed[0]
            if isinstance(base, bool) or not isinstance(base, (int, np.integer)) or base < 0:
                raise ValueError(
                    f"reset seed must be a non-negative integer (or a list whose first entry is one), got {seed!r}"
                )
            base = int(base)
            self.curriculum.reseed(base)
            self._reset_seed_queue.clear()
            self._drop_queue()  # drawn after every running episode's level
        # running episodes newest first: their ids follow the order their levels were drawn
        self.curriculum.hand_back(self.curriculum.cut_short(indices))
        for i in indices:
            natural = bool(self._needs_reset[i] and self._episodes.episode_id[i] >= 0 and not self._ended_by_hook[i])
            self._load_next(int(i), just_reset=natural)
        if self.adopt_resets and mask is None:
            self._prime_queue()
        _, ob, _ = self.env.observe()
        infos = self._infos(np.zeros(self.num_envs, dtype=bool))
        if self._hook is None:
            return ob["rgb"], infos
        return self._paint(ob["rgb"]), self._hook_infos(infos)

    # ------------------------------------------------------------------- step
    def step(self, actions: Any):
        self._check_open()
        if self._needs_reset.any():
            waiting = np.flatnonzero(self._needs_reset).tolist()
            raise RuntimeError(
                f"slots {waiting} need a reset: call reset() first"
                + (
                    ""
                    if self.autoreset_mode != AutoresetMode.DISABLED
                    else "; with autoreset DISABLED call reset(options={'reset_mask': mask}) for finished slots"
                )
            )
        self._actions[:] = check_actions(actions, self.num_envs)
        self.env.act(self._actions)  # Procgen's threads step every slot ...
        self._top_up()  # ... while the next levels are built here
        rew, ob, first = self.env.observe()
        done = first.astype(bool)
        complete = self._level_complete()
        obs = ob["rgb"]
        ended_by_hook = None
        if self._hook is not None:  # the game's rule may change rewards, ends and frames
            outcome = StepOutcome.of(self._actions, rew, done, complete, obs)
            self._hook.after_step(self.env, outcome)
            if outcome.ended_by_hook.any():
                ended_by_hook = outcome.ended_by_hook
        rewards = terminal_rewards(done, complete, self.completion_bonus) if self.terminal_reward else rew
        episodes = self._episodes
        episodes.episode_return += rewards
        episodes.length += 1
        if not done.any():
            infos = self._infos(complete)
            if self._hook is not None:
                obs, infos = self._paint(obs), self._hook_infos(infos)
            return obs, rewards.astype(np.float32, copy=False), done, done.copy(), infos
        finished = np.flatnonzero(done)
        truncated = done & ~complete & (episodes.length >= self.max_episode_steps)
        terminated = done & ~truncated
        finished_info = episodes.finished_infos({"episode_measured_task": self._measured.copy()}, done)
        final_info = self._infos(complete)
        if self._hook is not None:
            final_info = self._hook_infos(final_info)
        final_info = {key: value for key, value in final_info.items() if not key.startswith("_")}
        finished_mask = done.copy()  # one mask array per info dict, shared by its keys
        final_info = {**final_info, **{f"_{key}": finished_mask for key in final_info}}
        for i in finished:
            self.curriculum.finish(int(i))
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            for i in finished:  # a slot the hook ended is still in its level: no reset to adopt
                natural = ended_by_hook is None or not ended_by_hook[i]
                self._load_next(int(i), just_reset=natural)
            obs[finished] = self.env._ob["rgb"][finished]  # the swapped-in first frames
        else:
            self._needs_reset[finished] = True
            if ended_by_hook is not None:
                self._ended_by_hook |= ended_by_hook
        infos = self._infos(complete)
        if self._hook is not None:
            obs, infos = self._paint(obs), self._hook_infos(infos)
        infos.update(finished_info)
        infos["_episode_measured_task"] = finished_mask
        infos["final_info"] = final_info  # the finished episodes' own infos (gymnasium's SAME_STEP key)
        infos["_final_info"] = finished_mask
        return obs, rewards.astype(np.float32, copy=False), terminated, truncated, infos

    def _paint(self, frames: np.ndarray) -> np.ndarray:
        self._hook.paint(frames, np.arange(frames.shape[0]))
        return frames

    def _hook_infos(self, infos: dict[str, Any]) -> dict[str, Any]:
        for key, value in self._hook.info().items():
            infos[key] = value
            infos[f"_{key}"] = infos["_task"]
        return infos

    def _level_complete(self) -> np.ndarray:
        if self._info_buffers is not None:
            return self._info_buffers["prev_level_complete"].astype(bool)
        return np.array([bool(i["prev_level_complete"]) for i in self.env.get_info()])

    def _infos(self, complete: np.ndarray) -> dict[str, Any]:
        """The keys of :class:`~curriculum_envs.curriculum.CurriculumVectorEnv` plus Procgen's."""
        infos = self._episodes.running_infos({})
        every = infos["_task"]
        infos["measured_task"], infos["_measured_task"] = self._measured.copy(), every
        infos["prev_level_complete"], infos["_prev_level_complete"] = complete, every
        return infos

    # ----------------------------------------------------------- pass-through
    def render(self):
        """Procgen's 512×512 frames of every slot (``render_mode="rgb_array"``)."""
        if self.render_mode != "rgb_array":
            return None
        frames = tuple(info["rgb"] for info in self.env.get_info())
        if self._hook is None:
            return frames
        stacked = np.stack(frames)
        self._hook.paint(stacked, np.arange(len(frames)))
        return tuple(stacked)

    @property
    def episodes_finished(self) -> int:
        """Episodes the teacher has learnt from so far (refused and cut-short ones not counted): a progress count for logs."""
        return self.curriculum.episodes_finished

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """``name`` of this env, once per slot (all slots live in one Procgen env)."""
        return (getattr(self, name),) * self.num_envs

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call this env's method ``name`` once and give its result for every slot (an attribute
        is returned as :meth:`get_attr` does)."""
        attr = getattr(self, name)
        value = attr(*args, **kwargs) if callable(attr) else attr
        return (value,) * self.num_envs

    def set_attr(self, name: str, values: Any) -> None:
        """Set ``name`` on this env: one value, or one per slot that must all be equal."""
        if isinstance(values, (list, tuple)):
            if len(values) != self.num_envs:
                raise ValueError(f"set_attr got {len(values)} values for {self.num_envs} slots; expected one per slot")
            if any(v is not values[0] and v != values[0] for v in values[1:]):
                raise ValueError(
                    f"set_attr({name!r}): all slots live in one Procgen env and share one value, got {values!r}"
                )
            values = values[0]
        setattr(self, name, values)

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError(f"{self!r} is closed; make a new env")

    def close_extras(self, **kwargs: Any) -> None:
        self._queue.clear()
        self._spare_resets.clear()
        if self._hook is not None:
            self._hook.close()
        self.generator.close()
        self.env.close()

    def __repr__(self) -> str:
        return (
            f"ProcgenCurriculumVectorEnv({self.spec_game.name}-{self.distribution_mode}, num_envs={self.num_envs}, "
            f"teacher={self.teacher.name}, autoreset={self.autoreset_mode.value})"
        )


def make_procgen_curriculum_vector_env(
    base_id: str,
    num_envs: int = 64,
    teacher: str | Teacher = "curate",
    teacher_kwargs: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> ProcgenCurriculumVectorEnv:
    """Vector entry point of ``Curriculum<Game>-v0``: one native env, one teacher for all slots.

    Accepts the same arguments as :class:`ProcgenCurriculumVectorEnv` (``distribution_mode``,
    ``autoreset_mode``, ``seed``, ``terminal_reward``, Procgen options, ...). ``asynchronous=True``
    (worker processes, for the other domains' ids) is refused: Procgen's own threads step the slots.
    """
    if kwargs.pop("asynchronous", False):
        raise ValueError(
            f"{base_id.replace('Parametric', 'Curriculum', 1)}: asynchronous=True does not apply to the Procgen curriculum envs: one native "
            f"Procgen env runs all {num_envs} slots in Procgen's own C++ threads (num_threads=, default 4) "
            "inside this process; drop asynchronous="
        )
    return ProcgenCurriculumVectorEnv(base_id, num_envs, teacher, teacher_kwargs=teacher_kwargs, **kwargs)
