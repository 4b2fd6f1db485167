"""Curriculum envs: a teacher embedded in the env, invisible to the agent code.

* :class:`CurriculumEnv` — a single ParametricEnv whose every episode plays the teacher's task.
* :class:`CurriculumVectorEnv` — a Gymnasium ``VectorEnv`` over N slots (gymnasium's sync or
  async vector env of parametric sub-envs, or any :class:`~curriculum_envs.slots.SlotVectorEnv`),
  one teacher in the main process choosing every slot's tasks.

Both are transports around one :class:`~curriculum_envs.episodes.Curriculum`, which draws the
tasks and level seeds, attributes every return to the episode that earned it, hands cut-short
episodes back newest first and writes the info keys (listed in :mod:`curriculum_envs.episodes`).

Determinism: ``reset(seed=s)`` seeds the teacher and the level seeds, so the same seeds give the
same tasks and levels, in sync and async mode alike. A teacher keeps what it has learned across
``reset(seed=s)``: only one that has learned nothing yet replays a fresh teacher's tasks exactly.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from curriculum_envs.actions import check_batch_size
from curriculum_envs.episodes import Curriculum, Draw
from curriculum_envs.parametric import (
    LEVEL_SEED_KEY,
    TASK_KEY,
    check_level_seed,
    task_space_of,
)
from curriculum_envs.slots import SlotVectorEnv, VectorSlots, merge_infos, read_row, select_rows, write_rows
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers import Teacher

__all__ = ["CurriculumEnv", "CurriculumVectorEnv"]


def _handed_out(obs: Any) -> Any:
    """The observations for the caller: a dict of its own (clients such as TorchRL's GymWrapper
    replace its entries in place), over the same arrays."""
    return dict(obs) if isinstance(obs, dict) else obs


class CurriculumVectorEnv(VectorEnv):
    """N slots whose tasks one teacher chooses; a plain ``VectorEnv`` to the agent.

    Args:
        envs: constructors of the sub-envs, each building a ParametricEnv (an env whose
            ``metadata["task_space"]`` is a TaskSpace and whose reset honours ``options["task"]``
            and ``options["level_seed"]``); or a ready :class:`~curriculum_envs.slots.SlotVectorEnv`.
        teacher: a teacher name (see :func:`~curriculum_envs.teachers.make_teacher`), class or instance.
        teacher_kwargs: keyword arguments for a teacher built by name or class.
        asynchronous: run sub-envs in worker processes (gymnasium's AsyncVectorEnv).
        autoreset_mode: any gymnasium ``AutoresetMode``; with ``DISABLED``, finished slots are
            restarted with ``reset(options={"reset_mask": mask})`` and receive new tasks then.
        seed: seeds the teacher (when built here) and the level seeds, as ``reset(seed=)`` does.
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
        envs: Sequence[Callable[[], gym.Env]] | SlotVectorEnv,
        teacher: str | type[Teacher] | Teacher = "curate",
        *,
        teacher_kwargs: Mapping[str, Any] | None = None,
        asynchronous: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        seed: int | None = None,
        pin_levels: bool = True,
        vector_kwargs: Mapping[str, Any] | None = None,
    ) -> None:
        self.autoreset_mode = AutoresetMode(autoreset_mode)
        if hasattr(envs, "start_slots") and hasattr(envs, "step_slots"):
            self.env = envs
        else:
            if not envs:
                raise ValueError("CurriculumVectorEnv needs at least one sub-env constructor")
            self.env = VectorSlots(list(envs), asynchronous=asynchronous, **dict(vector_kwargs or {}))
        slots = self.env
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and not getattr(slots, "can_idle_slots", True):
            slots.close()
            raise ValueError(
                f"{type(slots).__name__} steps every slot at once, so NEXT_STEP autoreset is not available: "
                "use autoreset_mode=SAME_STEP or DISABLED"
            )
        self.asynchronous = bool(getattr(slots, "asynchronous", asynchronous))
        self.num_envs = slots.num_envs
        self.single_observation_space = slots.single_observation_space
        self.single_action_space = slots.single_action_space
        self.observation_space = getattr(slots, "observation_space", None) or gym.vector.utils.batch_space(
            slots.single_observation_space, self.num_envs
        )
        self.action_space = getattr(slots, "action_space", None) or gym.vector.utils.batch_space(
            slots.single_action_space, self.num_envs
        )
        self.render_mode = getattr(slots, "render_mode", None)
        metadata = dict(getattr(slots, "metadata", {}) or {})
        space = metadata.get("task_space")
        if not isinstance(space, TaskSpace):
            slots.close()
            raise TypeError(
                "CurriculumVectorEnv sub-envs must be ParametricEnvs declaring metadata['task_space'], "
                f"got metadata keys {sorted(metadata)}"
            )
        self.task_space = space
        self.metadata = {**metadata, "autoreset_mode": self.autoreset_mode, "task_space": space}
        self.curriculum = Curriculum(
            space, teacher, num_slots=self.num_envs, teacher_kwargs=teacher_kwargs, seed=seed, pin_levels=pin_levels
        )
        self.teacher = self.curriculum.teacher
        self.pin_levels = pin_levels
        self._autoreset = np.zeros(self.num_envs, dtype=bool)  # NEXT_STEP: restarts at the next step
        self._needs_reset = np.ones(self.num_envs, dtype=bool)  # DISABLED: waiting for reset_mask
        self._obs: Any = None  # the observations last returned

    @property
    def episodes_finished(self) -> int:
        """Episodes the teacher has learnt from so far (refused and cut-short ones not counted): a progress count for logs."""
        return self.curriculum.episodes_finished

    # ------------------------------------------------------------------ slots
    def _start(self, slots: Sequence[int]) -> tuple[Any, dict[str, Any]]:
        """Start the teacher's next episodes in ``slots``: (their first observations, reset infos)."""
        curriculum = self.curriculum
        draws = [curriculum.draw() for _ in slots]
        tasks = np.stack([d.task for d in draws])
        seeds = np.array([-1 if d.level_seed is None else d.level_seed for d in draws], dtype=np.int64)
        started = self.env.start_slots(np.asarray(slots, dtype=np.int64), tasks, seeds)
        if isinstance(started, tuple) and len(started) == 2 and isinstance(started[1], dict):
            obs, infos = started
        else:  # an env that returns the observations alone
            obs, infos = started, {}
        for k, (slot, draw) in enumerate(zip(slots, draws)):
            curriculum.start(slot, draw, level_seed=self._echoed_seed(infos, slot, draw))
        return obs, dict(infos)

    @staticmethod
    def _echoed_seed(infos: Mapping[str, Any], slot: int, draw: Draw) -> int | None:
        """The level seed a sub-env says it played, where the curriculum pinned none."""
        if draw.level_seed is not None or LEVEL_SEED_KEY not in infos:
            return None
        mask = infos.get(f"_{LEVEL_SEED_KEY}")
        if mask is not None and not mask[slot]:
            return None
        seed = int(infos[LEVEL_SEED_KEY][slot])
        return seed if seed >= 0 else None

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        """Start every slot (or the ``options["reset_mask"]`` slots) on the teacher's next tasks.

        ``reset(seed=s)`` seeds the teacher and the level seeds (sub-env i gets seed s + i).
        Episodes cut short by a reset are not reported to the teacher: their tasks are handed back.
        """
        options = dict(options or {})
        unknown = sorted(set(options) - {"reset_mask"})
        if unknown:
            raise ValueError(
                f"unknown reset options {unknown}: CurriculumVectorEnv chooses tasks itself (to play given "
                "tasks use the Parametric* env); only 'reset_mask' is accepted"
            )
        mask = options.get("reset_mask")
        if mask is None:
            indices = list(range(self.num_envs))
        else:
            mask = np.asarray(mask, dtype=bool).reshape(-1)
            if mask.shape[0] != self.num_envs:
                raise ValueError(f"reset_mask has {mask.shape[0]} entries for {self.num_envs} slots")
            indices = np.flatnonzero(mask).tolist()
        curriculum = self.curriculum
        if seed is not None:
            base = seed if isinstance(seed, (int, np.integer)) else seed[0]
            curriculum.reseed(int(base))
            seed_slots = getattr(self.env, "seed_slots", None)
            if seed_slots is not None:
                seed_slots(seed)
        curriculum.hand_back(curriculum.cut_short(indices))
        started_obs, infos = self._start(indices)
        if mask is None:
            obs = started_obs
        else:
            obs = copy.deepcopy(self._obs)
            write_rows(self.single_observation_space, obs, indices, started_obs)
        self._autoreset[indices] = False
        self._needs_reset[indices] = False
        self._obs = obs
        return _handed_out(obs), curriculum.ledger.running_infos(infos)

    # ------------------------------------------------------------------- step
    def step(self, actions: Any):
        if self._needs_reset.any():
            waiting = np.flatnonzero(self._needs_reset).tolist()
            raise RuntimeError(
                f"sub-envs {waiting} have no running episode: call reset() first"
                + (
                    "; with autoreset DISABLED call reset(options={'reset_mask': mask}) for finished sub-envs"
                    if self.autoreset_mode == AutoresetMode.DISABLED
                    else ""
                )
            )
        check_batch_size(self.single_action_space, actions, self.num_envs)
        mode = self.autoreset_mode
        restarting: list[int] = []
        active = None
        if mode == AutoresetMode.NEXT_STEP and self._autoreset.any():
            restarting = np.flatnonzero(self._autoreset).tolist()
            active = ~self._autoreset
        # The slot env checks the actions before it moves anything, so a refused step changes no
        # state; only then do the slots that finished last step start their next episode (reward 0).
        obs, rewards, terminations, truncations, infos = self.env.step_slots(actions, active)
        infos = dict(infos)  # the one copy of the step: every entry below is added to it in place
        if restarting:
            started_obs, restart_infos = self._start(restarting)
            write_rows(self.single_observation_space, obs, restarting, started_obs)
            merge_infos(infos, restart_infos)
        ledger = self.curriculum.ledger
        ledger.episode_return += rewards
        ledger.length += 1 if active is None else active
        done = np.logical_or(terminations, truncations)
        if done.any():
            finished = np.flatnonzero(done).tolist()
            ledger.finished_infos(infos, done)
            for i in finished:
                self.curriculum.finish(i)
            if mode == AutoresetMode.SAME_STEP:
                final_info = ledger.running_infos(select_rows(infos, done))
                final_info = select_rows(final_info, done)
                final_obs = np.full(self.num_envs, None, dtype=object)
                for i in finished:
                    final_obs[i] = read_row(self.single_observation_space, obs, i)
                started_obs, reset_infos = self._start(finished)
                write_rows(self.single_observation_space, obs, finished, started_obs)
                merge_infos(infos, reset_infos)
                infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
                infos["final_info"], infos["_final_info"] = final_info, done.copy()
            elif mode == AutoresetMode.NEXT_STEP:
                self._autoreset = done.copy()
            else:
                self._needs_reset[done] = True
        elif mode == AutoresetMode.NEXT_STEP:
            self._autoreset[:] = False
        ledger.running_infos(infos)
        self._obs = obs
        return _handed_out(obs), rewards, terminations, truncations, infos

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """The learner feedback channel: per-episode scores (e.g. PLR's positive value loss).

        ``episode_ids`` are the ``info["finished_episode_id"]`` (or ``info["episode_id"]``) of
        finished episodes. Returns how many were matched to a recently finished episode; scores
        for unknown ids (too old, or not finished) are ignored.
        """
        return self.curriculum.report_scores(episode_ids, scores)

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
    return and, when the episode ends, reports it to the teacher. ``reset(options={"level_seed":
    s})`` plays the teacher's task on level ``s``. A reset with an explicit ``options["task"]``
    plays that task and keeps the episode away from the teacher (use it for evaluation).
    ``reset(seed=s)`` seeds the teacher and the level seeds.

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
        teacher: str | type[Teacher] | Teacher = "curate",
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
        self.curriculum = Curriculum(
            self.task_space, teacher, teacher_kwargs=teacher_kwargs, seed=seed, pin_levels=pin_levels
        )
        self.teacher = self.curriculum.teacher
        self.pin_levels = pin_levels
        self._reporting = False  # True while the running episode belongs to the teacher

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        curriculum = self.curriculum
        options = dict(options or {})
        pinned = check_level_seed(options.get(LEVEL_SEED_KEY))  # checked before anything changes
        if seed is not None:
            curriculum.reseed(seed)
        if self._reporting:  # the running episode is cut short: hand its task back
            curriculum.hand_back(curriculum.cut_short([0]))
        self._reporting = TASK_KEY not in options
        if self._reporting:
            draw = curriculum.draw()
            if pinned is not None:
                draw = Draw(draw.task, pinned, False, draw.episode_id)
            options[TASK_KEY] = draw.task
            options[LEVEL_SEED_KEY] = draw.level_seed
        else:
            draw = Draw(self.task_space.validate(options[TASK_KEY]), pinned, False, curriculum.next_id)
            curriculum.next_id += 1
        obs, info = self.env.reset(seed=seed, options=options)
        echoed = info.get(LEVEL_SEED_KEY, draw.level_seed)
        task = np.asarray(info.get(TASK_KEY, draw.task), dtype=np.float64)
        curriculum.start(0, draw, task=task, level_seed=None if echoed in (None, -1) else int(echoed))
        curriculum.ledger.running[0] = self._reporting
        return obs, {**info, **curriculum.ledger.slot_infos(0)}

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """Learner feedback channel (see :meth:`CurriculumVectorEnv.report_scores`)."""
        return self.curriculum.report_scores(episode_ids, scores)

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        ledger = self.curriculum.ledger
        ledger.episode_return[0] += float(reward)
        ledger.length[0] += 1
        info = {**info, **ledger.slot_infos(0)}
        if terminated or truncated:
            info.update(ledger.finished_slot_infos(0))
            if self._reporting:
                self.curriculum.finish(0)
                self._reporting = False
        return obs, reward, terminated, truncated, info
