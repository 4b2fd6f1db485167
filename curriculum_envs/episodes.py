"""The curriculum core: which task and level every episode plays, and whose return is whose.

Every curriculum env (single, vector, Procgen's native one, the batched MultiRoom) is a
transport around one :class:`Curriculum`: it asks :meth:`Curriculum.draw` for the next
(task, level seed), starts an episode on it, adds rewards to :attr:`Curriculum.ledger` and
calls :meth:`Curriculum.finish` when the episode ends. The core owns:

* teacher resolution (:func:`resolve_teacher`: a name, a Teacher class or an instance);
* level-seed draws (seeded, below :data:`~curriculum_envs.parametric.LEVEL_SEED_DRAW_BOUND`);
* attribution: each episode's id, task, level seed, return and length (:class:`EpisodeLedger`);
* reseeding, and the hand-back of cut-short episodes newest first (:meth:`Curriculum.hand_back`),
  so a teacher that offers returned tasks again offers them in their first order;
* refusing a bad episode (a NaN return) alone: it never reaches the teacher, the rest go on;
* learner scores (:meth:`Curriculum.report_scores`);
* the info keys (:meth:`EpisodeLedger.running_infos`, :meth:`EpisodeLedger.finished_infos`).

The info-key contract, on every reset and step (``(N, ...)`` arrays with ``_key`` masks in
vector envs): ``task`` and ``level_seed`` (−1: none pinned) of the episode the returned
observation belongs to, its ``episode_id`` and ``replay`` flag; on a step that ends episodes
also ``episode_task``, ``episode_return``, ``episode_length``, ``episode_level_seed``,
``episode_replay`` (the finished episode's own flag) and ``finished_episode_id``.
"""

from __future__ import annotations

import math
import warnings
from collections import OrderedDict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND, LEVEL_SEED_KEY, TASK_KEY
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers import Episode, Teacher, make_teacher
from curriculum_envs.teachers.base import RETURN_LIMIT, canonical_teacher_name, declared_teacher_defaults

__all__ = ["resolve_teacher", "Draw", "EpisodeLedger", "Curriculum", "RefusedEpisodeWarning"]


class RefusedEpisodeWarning(UserWarning):
    """A finished episode the teacher refused (e.g. a NaN return): it is dropped, the rest go on."""


def resolve_teacher(
    teacher: str | type[Teacher] | Teacher,
    space: TaskSpace,
    teacher_kwargs: Mapping[str, Any] | None = None,
    seed: int | None = None,
) -> Teacher:
    """The teacher a curriculum env embeds: built from a name or class, or an instance as given.

    A name (or alias) and a class both get the space's ``teacher_defaults`` first, then
    ``teacher_kwargs``; ``seed`` seeds a teacher built here unless ``teacher_kwargs`` has one.
    An instance is checked against ``space`` and must come without ``teacher_kwargs``.
    """
    if teacher_kwargs is not None and not isinstance(teacher_kwargs, Mapping):
        raise TypeError(f"teacher_kwargs must be a mapping of the teacher's settings, got {teacher_kwargs!r}")
    kwargs = dict(teacher_kwargs or {})
    built_here = isinstance(teacher, str) or isinstance(teacher, type) and issubclass(teacher, Teacher)
    if built_here and seed is not None:
        kwargs.setdefault("seed", seed)
    if isinstance(teacher, type) and issubclass(teacher, Teacher):
        if not isinstance(space, TaskSpace):
            return make_teacher(teacher, space)  # the same clear error as for a name
        return teacher(space, **{**declared_teacher_defaults(space, teacher.name), **kwargs})
    return make_teacher(teacher, space, **kwargs)


def teacher_name(teacher: str | type[Teacher] | Teacher) -> str:
    """The registered name a teacher argument builds (``"dr"`` → ``"domain_randomization"``)."""
    if isinstance(teacher, str):
        return canonical_teacher_name(teacher)
    return str(teacher.name)


@dataclass(frozen=True)
class Draw:
    """One teacher choice, ready to start: the task, its level seed (None: any level), whether it
    replays a stored level, and the id of the episode that will play it."""

    task: np.ndarray
    level_seed: int | None
    replay: bool
    episode_id: int


class EpisodeLedger:
    """Per-slot record of the running episodes: id, task, level seed, replay flag, return, length.

    Pure bookkeeping (no env, no teacher). Transports add rewards to :attr:`episode_return` and
    one to :attr:`length` per step, in place, for all slots at once.
    """

    RECENT_LIMIT = 65536
    """Finished episodes kept for late learner scores (``report_scores``)."""

    def __init__(self, num_slots: int, dim: int) -> None:
        self.num_slots = num_slots
        self.task = np.zeros((num_slots, dim), dtype=np.float64)
        self.level_seed = np.full(num_slots, -1, dtype=np.int64)
        self.episode_return = np.zeros(
            num_slots, dtype=np.float64
        )  #: each slot's return so far, float64 ``[num_slots]``
        self.length = np.zeros(num_slots, dtype=np.int64)  #: each slot's steps so far, int64 ``[num_slots]``
        self.episode_id = np.full(num_slots, -1, dtype=np.int64)
        self.replay = np.zeros(num_slots, dtype=bool)
        self.running = np.zeros(num_slots, dtype=bool)  # an episode the teacher waits for
        self.recent: OrderedDict[int, Episode] = OrderedDict()
        self._every = np.ones(num_slots, dtype=bool)

    def start(self, slot: int, draw: Draw, task: np.ndarray | None = None, level_seed: int | None = None) -> None:
        """Slot ``slot`` now plays ``draw`` (``task`` / ``level_seed``: what the env really built,
        when it reports it)."""
        self.task[slot] = draw.task if task is None else task
        seed = draw.level_seed if level_seed is None else level_seed
        self.level_seed[slot] = -1 if seed is None else seed
        self.episode_return[slot] = 0.0
        self.length[slot] = 0
        self.episode_id[slot] = draw.episode_id
        self.replay[slot] = draw.replay
        self.running[slot] = True

    def seed_of(self, slot: int) -> int | None:
        """The level seed slot ``slot`` plays (None when it plays an unpinned level)."""
        seed = int(self.level_seed[slot])
        return None if seed < 0 else seed

    def episode(self, slot: int) -> Episode:
        """The episode of ``slot`` as it stands (finished or not)."""
        return Episode(
            task=self.task[slot].copy(),
            episode_return=float(self.episode_return[slot]),
            length=int(self.length[slot]),
            level_seed=self.seed_of(slot),
            episode_id=int(self.episode_id[slot]),
        )

    def remember(self, episode: Episode) -> None:
        """Keep a finished episode for late learner scores."""
        self.recent[episode.episode_id] = episode
        if len(self.recent) > self.RECENT_LIMIT:
            self.recent.popitem(last=False)

    # ---------------------------------------------------------------- infos
    def running_infos(self, infos: dict[str, Any]) -> dict[str, Any]:
        """Add the running episodes' ``task``, ``level_seed``, ``episode_id`` and ``replay`` (with
        masks) to a vector env's ``infos`` in place; returns it."""
        every = self._every.copy()  # one mask array shared by the keys
        infos[TASK_KEY] = self.task.copy()
        infos[f"_{TASK_KEY}"] = every
        infos[LEVEL_SEED_KEY] = self.level_seed.copy()
        infos[f"_{LEVEL_SEED_KEY}"] = every
        infos["episode_id"] = self.episode_id.copy()
        infos["_episode_id"] = every
        infos["replay"] = self.replay.copy()
        infos["_replay"] = every
        return infos

    def finished_infos(self, infos: dict[str, Any], done: np.ndarray) -> dict[str, Any]:
        """Add the finished episodes' ``episode_*`` keys and ``finished_episode_id`` (masked by
        ``done``) to ``infos`` in place, before any finished slot is restarted; returns it."""
        mask = done.copy()
        infos["episode_task"] = self.task.copy()
        infos["_episode_task"] = mask
        infos["episode_return"] = np.where(done, self.episode_return, 0.0)
        infos["_episode_return"] = mask
        infos["episode_length"] = np.where(done, self.length, 0)
        infos["_episode_length"] = mask
        infos["episode_level_seed"] = np.where(done, self.level_seed, -1)
        infos["_episode_level_seed"] = mask
        infos["episode_replay"] = done & self.replay  # in SAME_STEP, info["replay"] is the next one's
        infos["_episode_replay"] = mask
        infos["finished_episode_id"] = np.where(done, self.episode_id, -1)
        infos["_finished_episode_id"] = mask
        return infos

    def slot_infos(self, slot: int) -> dict[str, Any]:
        """The running keys of one slot, for a single env's ``info``."""
        return {
            TASK_KEY: self.task[slot].copy(),
            LEVEL_SEED_KEY: int(self.level_seed[slot]),
            "episode_id": int(self.episode_id[slot]),
            "replay": bool(self.replay[slot]),
        }

    def finished_slot_infos(self, slot: int) -> dict[str, Any]:
        """The finished-episode keys of one slot, for a single env's ``info``."""
        return {
            "episode_task": self.task[slot].copy(),
            "episode_return": float(self.episode_return[slot]),
            "episode_length": int(self.length[slot]),
            "episode_level_seed": int(self.level_seed[slot]),
            "episode_replay": bool(self.replay[slot]),
            "finished_episode_id": int(self.episode_id[slot]),
        }


class Curriculum:
    """One teacher choosing the episodes of ``num_slots`` slots, and the record of those episodes.

    Args:
        space: the task space Θ.
        teacher: a teacher name, class or instance (:func:`resolve_teacher`).
        num_slots: how many episodes run at once (1 for a single env).
        teacher_kwargs: settings of a teacher built by name or class.
        seed: seeds a teacher built here and the level seeds (as :meth:`reseed` does).
        pin_levels: draw a level seed for every episode whose teacher gives none, so that every
            (task, level) can be replayed.
    """

    def __init__(
        self,
        space: TaskSpace,
        teacher: str | type[Teacher] | Teacher = "curate",
        *,
        num_slots: int = 1,
        teacher_kwargs: Mapping[str, Any] | None = None,
        seed: int | None = None,
        pin_levels: bool = True,
    ) -> None:
        self.space = space
        self.teacher = resolve_teacher(teacher, space, teacher_kwargs, seed)
        self.pin_levels = bool(pin_levels)
        self.ledger = EpisodeLedger(num_slots, space.dim)  #: the running episodes of every slot
        self.level_rng = np.random.default_rng(seed)
        self.next_id = 0
        self.episodes_finished = 0
        self.episodes_refused = 0

    # ---------------------------------------------------------------- draws
    def draw(self, *, offered_seed: int | None = None) -> Draw:
        """The teacher's next (task, level seed), numbered with the id of the episode to play it.

        ``offered_seed``: a level seed the env can start cheaply, offered to the teacher first
        (:meth:`Teacher.offer_fresh_seed`). A level seed is drawn when the teacher gives none and
        levels are pinned.
        """
        teacher = self.teacher
        if offered_seed is not None:
            teacher.offer_fresh_seed(offered_seed)
        task, level_seed = teacher.sample_level()
        replay = bool(teacher.is_replay_level(level_seed))  # asked right after sample_level
        task = self.space.validate(task)
        if level_seed is None and self.pin_levels:
            level_seed = self.draw_level_seed()
        episode_id = self.next_id
        self.next_id += 1
        teacher.assign_episode(episode_id)
        return Draw(task, level_seed, replay, episode_id)

    def draw_level_seed(self) -> int:
        """A fresh level seed from the curriculum's seeded generator."""
        return int(self.level_rng.integers(LEVEL_SEED_DRAW_BOUND))

    def reseed(self, seed: int) -> None:
        """Seed the teacher and the level seeds and restart the episode numbering, so the same
        seed gives the same tasks, levels and infos."""
        self.teacher.reseed(seed)
        self.level_rng = np.random.default_rng(seed)
        self.next_id = 0
        self.ledger.recent.clear()

    # ------------------------------------------------------------- episodes
    def start(self, slot: int, draw: Draw, task: np.ndarray | None = None, level_seed: int | None = None) -> None:
        """Slot ``slot`` starts the episode of ``draw``."""
        self.ledger.start(slot, draw, task, level_seed)

    def finish(self, slot: int) -> Episode | None:
        """The episode of ``slot`` ended: the teacher learns from it. A bad episode (a NaN
        return, a task outside Θ) is refused alone with a :class:`RefusedEpisodeWarning` and
        returns None; the slot and every other episode go on."""
        ledger = self.ledger
        ledger.running[slot] = False
        episode = ledger.episode(slot)
        try:
            self.teacher.check_episode(episode)
        except ValueError as exc:  # InvalidTaskError is one too
            self.episodes_refused += 1
            warnings.warn(
                f"episode {episode.episode_id} (task {episode.task.tolist()}, return {episode.episode_return!r}) "
                f"was refused by the {self.teacher.name} teacher and dropped: {exc}",
                RefusedEpisodeWarning,
                stacklevel=3,
            )
            return None
        self.teacher.observe(episode)
        ledger.remember(episode)
        self.episodes_finished += 1
        return episode

    def hand_back(self, draws: Iterable[tuple[int, np.ndarray, int | None]]) -> None:
        """Tasks that will never be observed (episodes cut short, draws never started), given as
        (episode id, task, level seed): handed back to the teacher newest first."""
        for _, task, level_seed in sorted(draws, key=lambda item: item[0], reverse=True):
            self.teacher.abandon(np.asarray(task, dtype=np.float64).copy(), level_seed)

    def cut_short(self, slots: Iterable[int]) -> list[tuple[int, np.ndarray, int | None]]:
        """Stop the running episodes of ``slots`` without reporting them; returns them as
        :meth:`hand_back` takes them."""
        ledger, items = self.ledger, []
        for slot in slots:
            if ledger.running[slot]:
                items.append((int(ledger.episode_id[slot]), ledger.task[slot].copy(), ledger.seed_of(slot)))
                ledger.running[slot] = False
        return items

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """Forward learner scores of finished episodes to the teacher; returns how many matched.

        Every pair is checked before any reaches the teacher; ids too old or never finished are
        ignored.
        """
        ids, values = np.asarray(episode_ids).reshape(-1).tolist(), np.asarray(scores).reshape(-1).tolist()
        if len(ids) != len(values):
            raise ValueError(
                f"report_scores got {len(ids)} episode ids and {len(values)} scores; expected one score per episode id"
            )
        checked = []
        for episode_id, score in zip(ids, values):
            if isinstance(score, bool) or not isinstance(score, (int, float)) or not math.isfinite(score):
                raise ValueError(
                    f"score of episode {episode_id} must be a finite number, got {score!r}; no score was applied"
                )
            if abs(score) > RETURN_LIMIT:  # a teacher's saved state could not be read back
                raise ValueError(
                    f"score of episode {episode_id} must have a magnitude of at most {RETURN_LIMIT:g}, got {score!r}; "
                    "no score was applied"
                )
            whole = isinstance(episode_id, int) and not isinstance(episode_id, bool)
            if not (whole or isinstance(episode_id, float) and episode_id.is_integer()):
                raise ValueError(
                    f"episode ids are integers (info['finished_episode_id']), got {episode_id!r}; no score was applied"
                )
            checked.append((int(episode_id), float(score)))
        matched = 0
        for episode_id, score in checked:
            episode = self.ledger.recent.pop(episode_id, None)
            if episode is not None:
                self.teacher.observe_score(episode, score)
                matched += 1
        return matched
