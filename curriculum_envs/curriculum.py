"""Curriculum wrappers: a teacher embedded in the env, invisible to the agent code.

* :class:`CurriculumEnv` — a single ParametricEnv whose every episode plays the teacher's task.
* :class:`CurriculumVectorEnv` — a Gymnasium ``VectorEnv`` over N parametric sub-envs (sync or
  async), one teacher in the main process choosing every sub-env's tasks.

Both report ``info["task"]`` (the task the returned observation belongs to) and, on the step an
episode ends, ``info["episode_task"]`` / ``info["episode_return"]`` (the finished episode's task
and return, the pair the teacher learned from), ``info["episode_length"]`` (its steps) and
``info["episode_replay"]`` (whether it replayed
a stored level; in ``SAME_STEP`` mode ``info["replay"]`` already belongs to the next episode). A
finished episode's return is always attributed to the task it was played on, in every autoreset
mode.

How tasks reach sub-envs (no extra round trip on ordinary steps): each sub-env is wrapped in a
:class:`TaskSlot`. An explicit reset carries every sub-env's task in the reset options (each slot
picks its own row); an autoreset consumes the slot's *pending* task, which the main process writes
right after the episode ends (``NEXT_STEP``: the reset happens at the next step, so the teacher's
choice already knows the return that just came in; ``SAME_STEP``: the reset happens inside the
step that ended the episode, so each slot holds its next task one episode ahead).

Determinism: ``reset(seed=s)`` seeds the teacher's generator and the generator of level seeds, so
the same seeds give the same task sequence and the same levels, in sync and async mode alike
(episodes cut short are handed back newest first, so a teacher that offers them again offers them
in their first order). A teacher keeps what it has learned across ``reset(seed=s)``: only one that
has learned nothing yet replays a fresh teacher's tasks exactly.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv

from curriculum_envs.parametric import LEVEL_SEED_KEY, TASK_KEY, task_space_of
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers import Episode, Teacher, make_teacher

__all__ = ["CurriculumEnv", "CurriculumVectorEnv", "TaskSlot", "LEVEL_SEED_BOUND"]

LEVEL_SEED_BOUND = 2**31 - 1
"""Level seeds are drawn in [0, LEVEL_SEED_BOUND) so every backend (Procgen included) accepts them."""

_BATCH_KEY = "curriculum_batch"
_PENDING_ATTR = "curriculum_pending"

Assignment = tuple[list[float], int | None]
"""(task as a list, level seed) — what travels to a sub-env; plain types so it pickles cheaply."""


def _resolve_teacher(
    teacher: str | Teacher, space: TaskSpace, teacher_kwargs: Mapping[str, Any] | None, seed: int | None
) -> Teacher:
    if teacher_kwargs is not None and not isinstance(teacher_kwargs, Mapping):
        raise TypeError(f"teacher_kwargs must be a mapping of the teacher's settings, got {teacher_kwargs!r}")
    kwargs = dict(teacher_kwargs or {})
    if isinstance(teacher, str) and seed is not None:
        kwargs.setdefault("seed", seed)
    return make_teacher(teacher, space, **kwargs)


class _Attribution:
    """Per-slot bookkeeping of the running episodes: task, level seed, return, length.

    Pure bookkeeping (no env, no teacher), shared by the single and the vector wrapper.
    """

    RECENT_LIMIT = 65536
    """Finished episodes kept for late learner scores (``report_scores``)."""

    def __init__(self, num_envs: int, dim: int) -> None:
        self.task = np.zeros((num_envs, dim), dtype=np.float64)
        self.level_seed = np.full(num_envs, -1, dtype=np.int64)
        self.episode_return = np.zeros(num_envs, dtype=np.float64)
        self.length = np.zeros(num_envs, dtype=np.int64)
        self.episode_id = np.full(num_envs, -1, dtype=np.int64)
        self.replay = np.zeros(num_envs, dtype=bool)
        self.next_id = 0
        self.recent: OrderedDict[int, Episode] = OrderedDict()

    def start(self, index: int, task: np.ndarray, level_seed: int | None, replay: bool = False) -> None:
        self.task[index] = task
        self.level_seed[index] = -1 if level_seed is None else level_seed
        self.episode_return[index] = 0.0
        self.length[index] = 0
        self.episode_id[index] = self.next_id
        self.replay[index] = replay
        self.next_id += 1

    def seed_of(self, index: int) -> int | None:
        """The level seed slot ``index`` is playing (None when it plays an unpinned level)."""
        seed = int(self.level_seed[index])
        return None if seed < 0 else seed

    def finish(self, index: int) -> Episode:
        seed = int(self.level_seed[index])
        episode = Episode(
            task=self.task[index].copy(),
            episode_return=float(self.episode_return[index]),
            length=int(self.length[index]),
            level_seed=None if seed < 0 else seed,
            episode_id=int(self.episode_id[index]),
        )
        self.recent[episode.episode_id] = episode
        if len(self.recent) > self.RECENT_LIMIT:
            self.recent.popitem(last=False)
        return episode

    def restart_numbering(self) -> None:
        """A seeded reset restarts the episode numbering (same seed → same infos)."""
        self.next_id = 0
        self.recent.clear()

    def report_scores(self, teacher: Teacher, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """Forward learner scores of finished episodes to the teacher; returns how many matched."""
        ids, values = np.asarray(episode_ids).reshape(-1).tolist(), np.asarray(scores).reshape(-1).tolist()
        if len(ids) != len(values):
            raise ValueError(
                f"report_scores got {len(ids)} episode ids and {len(values)} scores; expected one score per episode id"
            )
        checked = []
        for episode_id, score in zip(ids, values):  # all checked before any reaches the teacher
            if isinstance(score, bool) or not isinstance(score, (int, float)) or not math.isfinite(score):
                raise ValueError(f"score of episode {episode_id} must be a finite number, got {score!r}; no score was applied")
            whole = isinstance(episode_id, int) and not isinstance(episode_id, bool)
            if not (whole or isinstance(episode_id, float) and episode_id.is_integer()):
                raise ValueError(f"episode ids are integers (info['finished_episode_id']), got {episode_id!r}; no score was applied")
            checked.append((int(episode_id), float(score)))
        matched = 0
        for episode_id, score in checked:
            episode = self.recent.pop(episode_id, None)
            if episode is not None:
                teacher.observe_score(episode, score)
                matched += 1
        return matched


class TaskSlot(gym.Wrapper):
    """Sub-env side of :class:`CurriculumVectorEnv`: knows its index and its pending task.

    At reset it plays, in order of precedence: its row of ``options["curriculum_batch"]`` (an
    explicit reset from the main process), else its pending task (an autoreset), else whatever
    ``options`` say (plain ParametricEnv behaviour).
    """

    def __init__(self, env: gym.Env, index: int) -> None:
        super().__init__(env)
        self.index = index
        self.curriculum_pending: Assignment | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        batch = options.pop(_BATCH_KEY, None)
        assignment = batch[self.index] if batch is not None else self.curriculum_pending
        if batch is None:
            self.curriculum_pending = None
        if assignment is not None:
            task, level_seed = assignment
            options[TASK_KEY] = task
            options[LEVEL_SEED_KEY] = level_seed
        return self.env.reset(seed=seed, options=options or None)


def _slot_factory(env_fn: Callable[[], gym.Env], index: int) -> Callable[[], TaskSlot]:
    def make() -> TaskSlot:
        return TaskSlot(env_fn(), index)

    return make


class CurriculumVectorEnv(VectorEnv):
    """N parametric sub-envs whose tasks one teacher chooses; a plain ``VectorEnv`` to the agent.

    Args:
        env_fns: constructors of the sub-envs; each must build a ParametricEnv (an env whose
            ``metadata["task_space"]`` is a TaskSpace and whose reset honours ``options["task"]``).
        teacher: a teacher name (see :func:`~curriculum_envs.teachers.make_teacher`) or instance.
        teacher_kwargs: keyword arguments for a teacher built by name.
        asynchronous: run sub-envs in worker processes (gymnasium's AsyncVectorEnv).
        autoreset_mode: any gymnasium ``AutoresetMode``; with ``DISABLED``, finished sub-envs are
            reset with ``reset(options={"reset_mask": mask})`` and receive new tasks then.
        seed: seeds the teacher (when built by name) and the level seeds, as ``reset(seed=)`` does.
        pin_levels: draw a level seed for every episode, so each (task, level) can be replayed.
        vector_kwargs: passed to SyncVectorEnv / AsyncVectorEnv (e.g. ``context``, ``shared_memory``).

    Example:
        >>> import gymnasium as gym, curriculum_envs
        >>> envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=4, teacher="dr")
        >>> obs, info = envs.reset(seed=0)
        >>> info["task"].shape
        (4, 1)
        >>> envs.close()
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        teacher: str | Teacher = "curate",
        *,
        teacher_kwargs: Mapping[str, Any] | None = None,
        asynchronous: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        seed: int | None = None,
        pin_levels: bool = True,
        vector_kwargs: Mapping[str, Any] | None = None,
    ) -> None:
        if not env_fns:
            raise ValueError("CurriculumVectorEnv needs at least one sub-env constructor")
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        slot_fns = [_slot_factory(fn, i) for i, fn in enumerate(env_fns)]
        vector_cls = AsyncVectorEnv if asynchronous else SyncVectorEnv
        self.env: SyncVectorEnv | AsyncVectorEnv = vector_cls(
            slot_fns, autoreset_mode=self.autoreset_mode, **dict(vector_kwargs or {})
        )
        self.asynchronous = asynchronous
        self.num_envs = self.env.num_envs
        self.single_observation_space = self.env.single_observation_space
        self.single_action_space = self.env.single_action_space
        self.observation_space = self.env.observation_space
        self.action_space = self.env.action_space
        self.render_mode = self.env.render_mode
        space = self.env.metadata.get("task_space")
        if not isinstance(space, TaskSpace):
            raise TypeError(
                "CurriculumVectorEnv sub-envs must be ParametricEnvs declaring metadata['task_space'], "
                f"got metadata keys {sorted(self.env.metadata)}"
            )
        self.task_space = space
        self.metadata = {**self.env.metadata, "autoreset_mode": self.autoreset_mode, "task_space": space}
        self.teacher = _resolve_teacher(teacher, space, teacher_kwargs, seed)
        self.pin_levels = pin_levels
        self._level_rng = np.random.default_rng(seed)
        self._episodes = _Attribution(self.num_envs, space.dim)
        self._pending: list[Assignment | None] = [None] * self.num_envs  # mirror of each TaskSlot
        self._autoreset = np.zeros(self.num_envs, dtype=bool)  # NEXT_STEP: reset happens next step
        self._needs_reset = np.ones(self.num_envs, dtype=bool)  # DISABLED: waiting for reset_mask
        self._replays: dict[int, bool] = {}  # replay flags of drawn levels not yet started
        # when each slot's running and pending tasks were drawn (a counter): a reset hands them
        # back newest first, so a teacher that re-offers returned tasks (CURATE's round) offers
        # them again in the order it first handed them out
        self._draws = 0
        self._drawn_current = np.zeros(self.num_envs, dtype=np.int64)
        self._drawn_pending = np.zeros(self.num_envs, dtype=np.int64)
        self.episodes_finished = 0

    # ------------------------------------------------------------ teacher side
    def _draw(self, index: int, *, pending: bool = False) -> Assignment:
        """The teacher's next task for sub-env ``index`` plus the level it is played on:
        its next episode's (``pending``) or the one starting now."""
        (self._drawn_pending if pending else self._drawn_current)[index] = self._draws
        self._draws += 1
        task, level_seed = self.teacher.sample_level()
        task = self.task_space.validate(task)
        if self.teacher.is_replay_level(level_seed):
            self._replays[index] = True
        if level_seed is None and self.pin_levels:
            level_seed = int(self._level_rng.integers(LEVEL_SEED_BOUND))
        return task.tolist(), level_seed

    def _send_pending(self, indices: Sequence[int]) -> None:
        """Write the pending task of the given slots, touching only those sub-envs."""
        for i in indices:
            self._pending[i] = self._draw(i, pending=True)
        if isinstance(self.env, SyncVectorEnv):
            for i in indices:
                self.env.envs[i].curriculum_pending = self._pending[i]
            return
        # AsyncVectorEnv: gymnasium's worker protocol, addressed to the needed workers only
        # (set_attr would wait on all N workers for every finished episode).
        self.env._assert_is_running()
        for i in indices:
            self.env.parent_pipes[i].send(("_setattr", (_PENDING_ATTR, self._pending[i])))
        successes = [self.env.parent_pipes[i].recv()[1] for i in indices]
        self.env._raise_if_errors(successes)

    def _observe_finished(self, index: int) -> None:
        self.teacher.observe(self._episodes.finish(index))
        self.episodes_finished += 1

    def _start_from_info(self, infos: Mapping[str, Any], index: int, fallback: Assignment | None) -> None:
        """Record the new episode of slot ``index``, trusting what the sub-env echoed."""
        mask = infos.get(f"_{TASK_KEY}")
        if TASK_KEY in infos and (mask is None or mask[index]):
            task = np.asarray(infos[TASK_KEY][index], dtype=np.float64)
            seed = infos.get(LEVEL_SEED_KEY)
            level_seed = None if seed is None or int(seed[index]) < 0 else int(seed[index])
        elif fallback is not None:
            task, level_seed = np.asarray(fallback[0]), fallback[1]
        else:
            raise RuntimeError(f"sub-env {index} reset without reporting info['task']: is it a ParametricEnv?")
        self._episodes.start(index, task, level_seed, self._replays.pop(index, False))

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Reset sub-envs with fresh teacher tasks.

        ``reset(seed=s)`` seeds the teacher and the level seeds (then sub-env i gets seed s + i).
        ``options["reset_mask"]`` (``DISABLED`` mode) resets only the masked sub-envs; episodes
        cut short by a reset are not reported to the teacher (their tasks are handed back).
        """
        options = dict(options or {})
        if TASK_KEY in options or _BATCH_KEY in options:
            raise ValueError(
                "CurriculumVectorEnv chooses tasks itself; to play given tasks use the Parametric* env"
            )
        mask = options.get("reset_mask")
        indices = range(self.num_envs) if mask is None else np.flatnonzero(np.asarray(mask, dtype=bool))
        if seed is not None:
            base = seed if isinstance(seed, int) else seed[0]
            self._seed_curriculum(base)
        handed_back = []  # unfinished episodes (and unplayed pending tasks) go back to the teacher
        for i in indices:
            if not self._needs_reset[i] and not self._autoreset[i]:
                handed_back.append((self._drawn_current[i], self._episodes.task[i].copy(), self._episodes.seed_of(i)))
            if self._pending[i] is not None:
                pending_task, pending_seed = self._pending[i]
                handed_back.append((self._drawn_pending[i], np.asarray(pending_task), pending_seed))
                self._pending[i] = None
        for _, task, level_seed in sorted(handed_back, key=lambda item: item[0], reverse=True):  # newest first
            self.teacher.abandon(task, level_seed)
        batch: list[Assignment | None] = [None] * self.num_envs
        for i in indices:
            batch[i] = self._draw(i)
        options[_BATCH_KEY] = batch
        obs, infos = self.env.reset(seed=seed, options=options)
        for i in indices:
            self._start_from_info(infos, i, batch[i])
            self._autoreset[i] = False
            self._needs_reset[i] = False
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            self._send_pending(list(indices))
        return obs, self._with_tasks(infos)

    def _seed_curriculum(self, seed: int) -> None:
        self.teacher.reseed(seed)
        self._level_rng = np.random.default_rng(seed)
        self._episodes.restart_numbering()

    # ------------------------------------------------------------------- step
    def step(self, actions: Any):
        if self.autoreset_mode == AutoresetMode.DISABLED and self._needs_reset.any():
            waiting = np.flatnonzero(self._needs_reset).tolist()
            raise RuntimeError(
                f"sub-envs {waiting} finished their episodes: with autoreset DISABLED call "
                "reset(options={'reset_mask': mask}) before stepping them again"
            )
        if isinstance(actions, (np.ndarray, list)) and len(actions) != self.num_envs:
            raise ValueError(f"step got {len(actions)} actions for {self.num_envs} sub-envs; expected one per sub-env")
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        # NEXT_STEP: sub-envs that finished last step are reset inside this step (reward 0).
        restarting = np.flatnonzero(self._autoreset) if next_step else ()
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        infos = dict(infos)  # the one copy of the step: every entry below is added to it in place
        done = np.logical_or(terminations, truncations)
        episodes = self._episodes
        episodes.episode_return += rewards
        episodes.length += 1
        for i in restarting:  # start() zeroes the return and length just added for these slots
            self._start_from_info(infos, i, self._pending[i])
            self._drawn_current[i] = self._drawn_pending[i]
            self._pending[i] = None
        finished = np.flatnonzero(done)
        if finished.size:
            infos["episode_task"] = episodes.task.copy()
            infos["_episode_task"] = done
            infos["episode_return"] = np.where(done, episodes.episode_return, 0.0)
            infos["_episode_return"] = done.copy()
            infos["episode_length"] = np.where(done, episodes.length, 0)
            infos["_episode_length"] = done.copy()
            # the finished episode's own replay flag: in SAME_STEP, info["replay"] is the next one's
            infos["episode_replay"] = done & episodes.replay
            infos["_episode_replay"] = done.copy()
            infos["finished_episode_id"] = np.where(done, episodes.episode_id, -1)
            infos["_finished_episode_id"] = done.copy()
            for i in finished:
                self._observe_finished(i)
            if self.autoreset_mode == AutoresetMode.SAME_STEP:
                final = infos  # the reset info of the new episode is merged at the top level
                for i in finished:
                    self._start_from_info(final, i, self._pending[i])
                    self._drawn_current[i] = self._drawn_pending[i]
                self._send_pending(finished.tolist())
            elif next_step:
                self._send_pending(finished.tolist())
            else:
                self._needs_reset[finished] = True
        if next_step:
            self._autoreset = done.copy()  # exactly the slots that finished now reset next step
        self._add_tasks(infos)
        return obs, rewards, terminations, truncations, infos

    def _with_tasks(self, infos: Mapping[str, Any]) -> dict[str, Any]:
        infos = dict(infos)
        self._add_tasks(infos)
        return infos

    def _add_tasks(self, infos: dict[str, Any]) -> None:
        """Add the running episodes' task, level seed, id and replay flag to ``infos`` in place."""
        episodes, n = self._episodes, self.num_envs
        infos[TASK_KEY] = episodes.task.copy()
        infos[f"_{TASK_KEY}"] = np.ones(n, dtype=bool)
        infos[LEVEL_SEED_KEY] = episodes.level_seed.copy()
        infos[f"_{LEVEL_SEED_KEY}"] = np.ones(n, dtype=bool)
        infos["episode_id"] = episodes.episode_id.copy()
        infos["_episode_id"] = np.ones(n, dtype=bool)
        infos["replay"] = episodes.replay.copy()
        infos["_replay"] = np.ones(n, dtype=bool)

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """The learner feedback channel: per-episode scores (e.g. PLR's positive value loss).

        ``episode_ids`` are the ``info["finished_episode_id"]`` (or ``info["episode_id"]``) of
        finished episodes. Returns how many were matched to a recently finished episode; scores
        for unknown ids (too old, or not finished) are ignored.
        """
        return self._episodes.report_scores(self.teacher, episode_ids, scores)

    # ----------------------------------------------------------- pass-through
    def render(self):
        return self.env.render()

    def close_extras(self, **kwargs: Any) -> None:
        self.env.close(**kwargs)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call method ``name`` on every sub-env (gymnasium's ``VectorEnv.call``)."""
        return self.env.call(name, *args, **kwargs)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of every sub-env."""
        return self.env.get_attr(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Set attribute ``name`` on the sub-envs (one value, or one per sub-env)."""
        self.env.set_attr(name, values)

    def __repr__(self) -> str:
        return (
            f"CurriculumVectorEnv({self.task_space.name or 'task space'}, num_envs={self.num_envs}, "
            f"teacher={self.teacher.name}, {'async' if self.asynchronous else 'sync'}, "
            f"autoreset={self.autoreset_mode.value})"
        )


class CurriculumEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """A single ParametricEnv whose episodes play the teacher's tasks.

    ``reset()`` asks the teacher for a task (and draws a level seed); ``step`` accumulates the
    return and, when the episode ends, reports it to the teacher. A reset with an explicit
    ``options["task"]`` plays that task and keeps the episode away from the teacher (use it for
    evaluation). ``reset(seed=s)`` seeds the teacher and the level seeds.

    Example:
        >>> import gymnasium as gym, curriculum_envs
        >>> env = gym.make("CurriculumMultiRoom-v0", teacher="incremental")
        >>> obs, info = env.reset(seed=0)
        >>> info["task"].tolist()
        [1.0]
    """

    def __init__(
        self,
        env: gym.Env,
        teacher: str | Teacher = "curate",
        *,
        teacher_kwargs: Mapping[str, Any] | None = None,
        seed: int | None = None,
        pin_levels: bool = True,
    ) -> None:
        gym.utils.RecordConstructorArgs.__init__(
            self, teacher=teacher, teacher_kwargs=teacher_kwargs, seed=seed, pin_levels=pin_levels
        )
        gym.Wrapper.__init__(self, env)
        self.task_space = task_space_of(env)
        self.teacher = _resolve_teacher(teacher, self.task_space, teacher_kwargs, seed)
        self.pin_levels = pin_levels
        self._level_rng = np.random.default_rng(seed)
        self._episode = _Attribution(1, self.task_space.dim)
        self._reporting = False  # True while the running episode belongs to the teacher

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is not None:
            self.teacher.reseed(seed)
            self._level_rng = np.random.default_rng(seed)
            self._episode.restart_numbering()
        if self._reporting:  # the running episode is cut short: hand its task back
            self.teacher.abandon(self._episode.task[0].copy(), self._episode.seed_of(0))
        options = dict(options or {})
        self._reporting = TASK_KEY not in options
        replay = False
        if self._reporting:
            task, level_seed = self.teacher.sample_level()
            replay = self.teacher.is_replay_level(level_seed)
            if level_seed is None and self.pin_levels:
                level_seed = int(self._level_rng.integers(LEVEL_SEED_BOUND))
            options[TASK_KEY] = self.task_space.validate(task)
            options[LEVEL_SEED_KEY] = level_seed
        obs, info = self.env.reset(seed=seed, options=options)
        echoed = info.get(LEVEL_SEED_KEY, options.get(LEVEL_SEED_KEY))
        task = np.asarray(info.get(TASK_KEY, options.get(TASK_KEY)), dtype=np.float64)
        self._episode.start(0, task, None if echoed in (None, -1) else int(echoed), bool(replay))
        return obs, {**info, "episode_id": int(self._episode.episode_id[0]), "replay": bool(replay)}

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """Learner feedback channel (see :meth:`CurriculumVectorEnv.report_scores`)."""
        return self._episode.report_scores(self.teacher, episode_ids, scores)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._episode.episode_return[0] += float(reward)
        self._episode.length[0] += 1
        info = {**info, TASK_KEY: self._episode.task[0].copy(), "episode_id": int(self._episode.episode_id[0])}
        if terminated or truncated:
            info["episode_task"] = self._episode.task[0].copy()
            info["episode_return"] = float(self._episode.episode_return[0])
            info["episode_length"] = int(self._episode.length[0])
            info["episode_replay"] = bool(self._episode.replay[0])
            if self._reporting:
                self.teacher.observe(self._episode.finish(0))
                self._reporting = False
        return obs, reward, terminated, truncated, info
