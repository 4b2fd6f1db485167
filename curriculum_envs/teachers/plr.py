"""Robust Prioritized Level Replay (PLR⊥, Jiang et al. 2021a/b) on any task space.

* :class:`Level` — one buffer entry: a task θ, its level seed, return statistics, scores.
* :class:`Handout` — a level handed out by :meth:`RobustPLR.sample_level` whose episode is running.
* :class:`RobustPLRConfig` — the settings (plain JSON values, saved in checkpoints).
* :class:`PLRState` — the whole mutable state, a dataclass that serializes as it is.
* :class:`RobustPLR` — the teacher (registered as ``"robust_plr"``, aliases ``"plr"``, ``"plr_perp"``).

The maths (rank and staleness weights, the replacement rule, the return-based score) are pure
functions in :mod:`curriculum_envs.teachers.plr_weights`.

**Levels.** A level is a task θ plus a level seed; the domain's reset contract makes the pair
reproducible (same θ and seed → the same initial state, see :mod:`curriculum_envs.parametric`).
The teacher draws the level seed of every new level itself, so ``sample_level`` always returns a
seed and a replay is exact whether or not the wrapper pins levels. Works on integer, continuous
and mixed spaces alike: new levels are uniform tasks (``space.sample``), replays return a stored
task unchanged.

**Algorithm** (each step in the order of :meth:`RobustPLR.sample_level` / :meth:`RobustPLR.observe`):

1. Replay decision: once the buffer holds at least ``min_fill`` × ``buffer_size`` levels, replay
   with probability ``replay_prob``; otherwise draw a new level by domain randomization. The
   decision is taken once per learner rollout (:meth:`RobustPLR.begin_rollout`) when the learner
   announces its rollouts, as the reference code does, else per level.
2. Replay: sample level i from P_replay = (1 − ρ)·P_S + ρ·P_C, P_S the rank weights
   h_i = (1/rank_i)^(1/β) of the scores S_i, P_C the staleness c_i normalized; c_i is the number of
   levels handed out since level i was last handed out.
3. Score: a finished episode updates its level's return statistics. S_i is the learner's score
   for that level if one was reported (the latest), else the return-based score below.
4. Buffer: a level not in the buffer enters while it has room; once full it replaces the slot of
   least replay support only if its score is at least that slot's score. Once a learner reports
   scores, a new level is offered when its learner score arrives, so it is compared on the
   buffer's scale (a return-based score is on another one).
5. Gradient masking: the wrapper reports ``info["replay"]`` (from :meth:`RobustPLR.is_replay_level`); a
   PLR⊥ learner makes gradient updates only on episodes flagged as replays ("gradient updates
   only occur on replayed levels"): no parameter changes because of another episode's steps,
   and a rollout without replays makes no update.

**The learner feedback channel** (optional). PLR's scores need the learner's value estimates:
positive value loss (MultiRoom, BipedalWalker) or L1 value loss (Procgen). A learner that has them
reports one score per finished episode with ``env.report_scores(episode_ids, scores)``, where
``episode_ids`` are ``info["finished_episode_id"]`` of the step the episode ended; the wrapper
calls :meth:`RobustPLR.observe_score` and the score overrides the return-based one for that
episode's level. ``teacher.score_function`` names the score the domain's settings ask for:

* ``"positive_value_loss"`` — mean over the episode's steps of max(Â_t, 0), Â_t the GAE;
* ``"l1_value_loss"`` — mean over its steps of |Â_t|.

Scores may arrive late (after ``observe``, e.g. after the PPO update) or never. **A learner that
reports nothing gets a return-based score**, a value-free MaxMC (``score_function="maxmc"`` says
so explicitly)::

    S_i = max return ever seen on level i − V̂(θ_i)

MaxMC is (max return on the level − V(s)); without the learner's critic, V̂(θ) is a baseline the
teacher keeps itself: the mean return of the ``baseline_neighbours`` episodes nearest to θ (on
normalized axes) among the last ``baseline_window`` episodes it observed, taken *before* the
episode being scored joins them (:func:`~curriculum_envs.teachers.plr_weights.neighbour_baseline`).
S_i is recomputed whenever an episode of level i finishes. It is high on levels where the agent
has done better than it usually does on such tasks (the frontier, where returns vary), ≈ 0 on tasks
always solved or always failed, and negative on levels where it only did worse. Learners should
report scores for every episode or for none: levels without a learner score keep their
return-based score, on another scale.

Deviations from the reference implementation (dcd), none of which changes the algorithm:

* tied scores share their average rank (the reference breaks ties by an unstable argsort);
* staleness counts every level handed out, new or replayed (the reference counts replays and
  the new-level timestamp differently); the normalized P_C is the same in expectation;
* a level's score is the latest learner score (the reference's EWA with its default α = 1);
* an episode whose score arrives late gets a second chance to enter the buffer with that score.

Example:
    >>> from curriculum_envs.spaces import Axis, TaskSpace
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7)
    >>> teacher = RobustPLR(space, seed=0, buffer_size=4, min_fill=0.5)
    >>> for _ in range(2):
    ...     task, level_seed = teacher.sample_level()
    ...     teacher.observe(Episode(task, 0.5, 10, level_seed=level_seed))
    >>> len(teacher.levels), teacher.describe()["warm"]
    (2, True)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any, ClassVar

import numpy as np

from curriculum_envs.errors import CheckpointError
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import RETURN_LIMIT, Episode, Teacher, register_teacher
from curriculum_envs.teachers.plr_weights import (
    maxmc_score,
    neighbour_baseline,
    rank_weights,
    replacement_slot,
    staleness_weights,
)
from curriculum_envs.teachers.readers import MAGNITUDE_LIMIT, SettingReader, StateReader

__all__ = [
    "REPLAY_DECISIONS",
    "SCORE_FUNCTIONS",
    "PROCGEN_PLR_DEFAULTS",
    "Level",
    "Handout",
    "RobustPLRConfig",
    "PLRState",
    "RobustPLR",
]

REPLAY_DECISIONS = ("rollout", "episode")
"""When Robust PLR decides between replay and a new level: once per learner rollout, or per episode."""

SCORE_FUNCTIONS = ("positive_value_loss", "l1_value_loss", "maxmc")
"""Scores a domain may ask its learner for; ``"maxmc"`` means "no learner score, returns only"."""

PROCGEN_PLR_DEFAULTS: dict[str, Any] = {"score_function": "l1_value_loss", "temperature": 0.1, "staleness_coef": 0.1}
"""Robust PLR's Procgen settings (Jiang et al. 2021b): L1 value loss, β = 0.1, ρ = 0.1.

For a Procgen task space's ``teacher_defaults["robust_plr"]`` (and ``["accel"]``); replay
probability and buffer size keep the defaults (0.5, 4000).
"""


MAX_OUTSTANDING = 65536
"""Handed-out levels remembered while their episodes run (the oldest are forgotten beyond this)."""

HANDOUT_KINDS = ("new", "replay", "child")


# ----------------------------------------------------------------------------- state types
@dataclass
class Level:
    """One level in the buffer.

    Attributes:
        task: θ, as a list of floats.
        level_seed: the seed that pins the level's layout.
        episodes: finished episodes played on it (that this teacher observed).
        mean_return, max_return: over those episodes.
        return_score: the return-based score max return − V̂(θ) at its latest episode.
        learner_score: the latest score the learner reported for it, or None.
        last_sampled: the teacher's sample count when it was last handed out (staleness origin).
    """

    task: list[float]
    level_seed: int
    episodes: int
    mean_return: float
    max_return: float
    return_score: float
    learner_score: float | None
    last_sampled: int

    @property
    def key(self) -> tuple[tuple[float, ...], int]:
        """(task, level seed): what identifies the level in the buffer."""
        return tuple(self.task), self.level_seed

    @property
    def score(self) -> float:
        """S_i: the learner's score if any, else the return-based score."""
        return self.return_score if self.learner_score is None else self.learner_score

    def add_return(self, episode_return: float) -> None:
        """Count one more episode on this level and update its mean and max return."""
        self.episodes += 1
        self.mean_return += (episode_return - self.mean_return) / self.episodes
        self.max_return = max(self.max_return, episode_return)


@dataclass
class Handout:
    """A level handed out by ``sample_level`` whose episode has not been observed yet.

    ``kind`` is ``"new"`` (domain randomization or ACCEL's easy levels), ``"replay"`` (from the
    buffer) or ``"child"`` (an ACCEL edit being evaluated); ``sampled_at`` is the sample count then.
    """

    ticket: int
    task: list[float]
    level_seed: int
    kind: str
    sampled_at: int


@dataclass
class PLRState:
    """Everything Robust PLR knows, as plain values (``asdict`` is the checkpoint).

    Attributes:
        levels: the buffer, at most ``buffer_size`` levels.
        samples: N, levels handed out so far.
        next_ticket: the ticket of the next handout.
        outstanding: handouts whose episodes are running, oldest first.
        last_replay_seed: the seed of the last handout if it was a replay, else None.
        replays, new_levels: handouts of each kind (ACCEL's children count as new levels).
        insertions, rejections: levels that entered / were refused by the buffer.
        learner_scores: scores received through :meth:`RobustPLR.observe_score`.
        rollout_replay: the current rollout's replay decision (:meth:`RobustPLR.begin_rollout`);
            None until a learner starts one, and then levels are decided one by one.
    """

    levels: list[Level] = field(default_factory=list)
    samples: int = 0
    next_ticket: int = 0
    outstanding: list[Handout] = field(default_factory=list)
    last_replay_seed: int | None = None
    replays: int = 0
    new_levels: int = 0
    insertions: int = 0
    rejections: int = 0
    learner_scores: int = 0
    rollout_replay: bool | None = None


# ---------------------------------------------------------------------------- settings
def _fraction(value: Any, what: str, owner: str) -> float:
    return SettingReader(owner).fraction(value, what)


def _positive_int(value: Any, what: str, owner: str, minimum: int = 1) -> int:
    return SettingReader(owner).integer(value, what, minimum)


@dataclass(frozen=True)
class RobustPLRConfig:
    """The settings of a :class:`RobustPLR` teacher (see its arguments)."""

    replay_prob: float
    buffer_size: int
    temperature: float
    staleness_coef: float
    min_fill: float
    score_function: str
    baseline_window: int
    baseline_neighbours: int
    replay_decision: str = "rollout"

    def __post_init__(self) -> None:
        owner = "robust_plr"
        if self.replay_decision not in REPLAY_DECISIONS:
            raise ValueError(
                f"{owner}: replay_decision must be one of {REPLAY_DECISIONS} (replay decided once per learner "
                f"rollout, or per episode), got {self.replay_decision!r}"
            )
        beta = self.temperature
        if (
            isinstance(beta, bool)
            or not isinstance(beta, (int, float, np.integer, np.floating))
            or not (math.isfinite(beta) and beta > 0)
        ):
            raise ValueError(f"{owner}: temperature β must be a positive number, got {beta!r}")
        if self.score_function not in SCORE_FUNCTIONS:
            raise ValueError(f"{owner}: score_function must be one of {SCORE_FUNCTIONS}, got {self.score_function!r}")
        checked = {
            "replay_prob": _fraction(self.replay_prob, "replay_prob", owner),
            "buffer_size": _positive_int(self.buffer_size, "buffer_size", owner),
            "temperature": float(beta),
            "staleness_coef": _fraction(self.staleness_coef, "staleness_coef ρ", owner),
            "min_fill": _fraction(self.min_fill, "min_fill", owner),
            "baseline_window": _positive_int(self.baseline_window, "baseline_window", owner),
            "baseline_neighbours": _positive_int(self.baseline_neighbours, "baseline_neighbours", owner),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)


# ------------------------------------------------------------------------- checkpoints
# ``load_state_dict`` prefixes the teacher's name (Robust PLR's or ACCEL's, which shares these parsers).
_STATE = StateReader()
_bad = _STATE.bad
_int = _STATE.integer
_level_seed = _STATE.level_seed
_float = _STATE.number


def _task(space: TaskSpace, value: Any, what: str) -> list[float]:
    return _STATE.task(space, value, what)


def _optional_flag(value: Any, what: str) -> bool | None:
    if value is not None and not isinstance(value, bool):
        raise _bad(what, f"must be true, false or null, got {value!r}")
    return value


def _record(value: Any, cls: type, what: str) -> dict[str, Any]:
    return _STATE.record(value, (f.name for f in fields(cls)), what)


def parse_level(space: TaskSpace, value: Any, what: str, samples: int) -> Level:
    data = _record(value, Level, what)
    level = Level(
        task=_task(space, data["task"], f"{what}.task"),
        level_seed=_level_seed(data["level_seed"], f"{what}.level_seed"),
        episodes=_int(data["episodes"], f"{what}.episodes", 1),
        mean_return=_float(data["mean_return"], f"{what}.mean_return"),
        max_return=_float(data["max_return"], f"{what}.max_return"),
        return_score=_float(data["return_score"], f"{what}.return_score"),
        learner_score=_float(data["learner_score"], f"{what}.learner_score", optional=True),
        last_sampled=_int(data["last_sampled"], f"{what}.last_sampled"),
    )
    if level.last_sampled > samples:
        raise _bad(f"{what}.last_sampled", f"({level.last_sampled}) exceeds the sample count {samples}")
    if level.max_return < level.mean_return - 1e-9 * max(1.0, abs(level.mean_return)):
        raise _bad(what, "has a max return below its mean return")
    return level


def parse_handout(space: TaskSpace, value: Any, what: str, samples: int, next_ticket: int) -> Handout:
    data = _record(value, Handout, what)
    handout = Handout(
        ticket=_int(data["ticket"], f"{what}.ticket"),
        task=_task(space, data["task"], f"{what}.task"),
        level_seed=_level_seed(data["level_seed"], f"{what}.level_seed"),
        kind=data["kind"],
        sampled_at=_int(data["sampled_at"], f"{what}.sampled_at"),
    )
    if handout.kind not in HANDOUT_KINDS:
        raise _bad(f"{what}.kind", f"is {handout.kind!r}; expected one of {HANDOUT_KINDS}")
    if handout.ticket >= next_ticket or handout.sampled_at > samples:
        raise _bad(what, "is newer than the teacher's counters")
    return handout


# ------------------------------------------------------------------------------ teacher
@register_teacher(aliases=("plr", "plr_perp", "robust_plr_perp"))
class RobustPLR(Teacher):
    """Robust PLR (PLR⊥): replay the levels of highest learning potential, learn only on replays.

    See the module docstring for the algorithm, the score channel and the deviations.

    Args:
        space: the task space Θ (integer, continuous or mixed axes).
        seed: seeds the teacher's generator (replay decisions, levels, level seeds).
        replay_prob: the probability of replaying a buffer level once the buffer is warm
            (Table 2: 0.5).
        buffer_size: the level buffer's capacity (Table 2: 4000; BipedalWalker 1000).
        temperature: β of the rank prioritization (MultiRoom 0.3, Procgen 0.1).
        staleness_coef: ρ, the staleness mixing weight (MultiRoom 0.3, Procgen 0.1, Bipedal 0.5).
        min_fill: replays start once the buffer holds this fraction of ``buffer_size`` levels
            (the reference's ``level_replay_rho``, 0.5 in its configurations).
        score_function: the learner score the domain asks for (``"positive_value_loss"``,
            ``"l1_value_loss"``), or ``"maxmc"`` for returns only. The teacher does not compute it:
            learners read it here and report it through ``env.report_scores``.
        baseline_window, baseline_neighbours: the return baseline V̂(θ) of the return-based
            score (used when no learner score arrives): the mean return of the
            ``baseline_neighbours`` (16) nearest of the last ``baseline_window`` (1000) episodes.
        replay_decision: ``"rollout"`` (default): a learner that calls :meth:`begin_rollout`
            before each rollout gets one decision per rollout, as the reference code (DCD's
            ``AdversarialRunner.run``: ``level_replay = sample_replay_decision()`` once per
            cycle): every level of a replay rollout is replayed, every level of an exploration
            rollout is new, and the learner makes no gradient update on an exploration rollout,
            so its "PPO updates" are the replay rollouts. Without such a learner (a plain
            ``gym.make`` user) levels are still decided one by one. ``"episode"``: always one
            decision per level handed out; updates then mix replayed and new episodes.

    Example:
        >>> from curriculum_envs.spaces import Axis, TaskSpace
        >>> space = TaskSpace([Axis("size", 0.0, 1.0), Axis("rooms", 1, 3, kind="int")])
        >>> teacher = RobustPLR(space, seed=1, buffer_size=8)
        >>> task, level_seed = teacher.sample_level()
        >>> space.contains(task), teacher.is_replay_level(level_seed)
        (True, False)
    """

    name = "robust_plr"

    replay_updates_only: ClassVar[bool] = True
    """PLR⊥: learners make gradient updates only on episodes flagged ``info["replay"]``."""

    def __init__(
        self,
        space: TaskSpace,
        *,
        seed: int | None = None,
        replay_prob: float = 0.5,
        buffer_size: int = 4000,
        temperature: float = 0.3,
        staleness_coef: float = 0.3,
        min_fill: float = 0.5,
        score_function: str = "positive_value_loss",
        baseline_window: int = 1000,
        baseline_neighbours: int = 16,
        replay_decision: str = "rollout",
    ) -> None:
        super().__init__(space, seed=seed)
        self.config = RobustPLRConfig(
            replay_prob=replay_prob,
            buffer_size=buffer_size,
            temperature=temperature,
            staleness_coef=staleness_coef,
            min_fill=min_fill,
            score_function=score_function,
            baseline_window=baseline_window,
            baseline_neighbours=baseline_neighbours,
            replay_decision=replay_decision,
        )
        self.state = PLRState()
        self._index: dict[tuple[tuple[float, ...], int], int] = {}
        self._rebuild_arrays()
        self._baseline_tasks = np.zeros((self.config.baseline_window, space.dim))  # normalized, a ring
        self._baseline_returns = np.zeros(self.config.baseline_window)
        self._baseline_count = 0  # episodes ever added; the ring holds the last baseline_window
        self._offered_seed: int | None = None  # the env's seed for the next new level (offer_fresh_seed)

    # ------------------------------------------------------- return baseline
    def return_baseline(self, task: np.ndarray) -> float | None:
        """V̂(θ) of the return-based score: the mean return of the nearest recent episodes (or None)."""
        filled = min(self._baseline_count, self.config.baseline_window)
        return neighbour_baseline(
            self._baseline_tasks[:filled],
            self._baseline_returns[:filled],
            self.space.normalize(np.asarray(task, dtype=np.float64)),
            self.config.baseline_neighbours,
        )

    def _return_score(self, task: list[float], max_return: float, mean_return: float) -> float:
        """MaxMC without a critic: max return − V̂(θ); the level's own mean before any baseline exists."""
        value = self.return_baseline(np.array(task))
        return maxmc_score(max_return, mean_return if value is None else value)

    def _add_to_baseline(self, task: list[float], episode_return: float) -> None:
        slot = self._baseline_count % self.config.baseline_window
        self._baseline_tasks[slot] = self.space.normalize(np.array(task))
        self._baseline_returns[slot] = episode_return
        self._baseline_count += 1

    def _rebuild_arrays(self) -> None:
        """Array mirrors of the buffer's S_i and last-sampled counts, so that a replay costs one
        vectorized P_replay instead of a Python pass over up to ``buffer_size`` levels. The
        levels (``self.state``) stay the source of truth: every write to a level's score or
        last-sampled count goes through :meth:`_sync`."""
        capacity = self.config.buffer_size
        self._score_array = np.zeros(capacity, dtype=np.float64)
        self._last_array = np.zeros(capacity, dtype=np.float64)
        self._rank_cache: np.ndarray | None = None  # P_S, valid until a score changes
        for slot in range(len(self.state.levels)):
            self._sync(slot)

    def _sync(self, slot: int) -> None:
        level = self.state.levels[slot]
        if self._score_array[slot] != level.score:
            self._rank_cache = None
        self._score_array[slot] = level.score
        self._last_array[slot] = level.last_sampled

    # ------------------------------------------------------------------ views
    @property
    def score_function(self) -> str:
        """The per-episode score learners should report (see the module docstring)."""
        return self.config.score_function

    @property
    def levels(self) -> list[Level]:
        """The buffer's levels (copies)."""
        return [Level(**asdict(level)) for level in self.state.levels]

    @property
    def is_warm(self) -> bool:
        """True once the buffer is full enough to replay from."""
        filled = len(self.state.levels)
        return filled > 0 and filled >= self.config.min_fill * self.config.buffer_size

    @property
    def rollout_replay(self) -> bool | None:
        """The current rollout's replay decision (:meth:`begin_rollout`); None while levels are
        decided one by one."""
        return self.state.rollout_replay

    def scores(self) -> np.ndarray:
        """S_i of the buffer's levels, shape (n,)."""
        return self._score_array[: len(self.state.levels)].copy()

    def staleness(self) -> np.ndarray:
        """c_i: levels handed out since each buffer level was last handed out, shape (n,)."""
        return self.state.samples - self._last_array[: len(self.state.levels)]

    def replay_weights(self) -> np.ndarray:
        """P_replay over the buffer's levels (empty when the buffer is)."""
        config = self.config
        if self._rank_cache is None or self._rank_cache.size != len(self.state.levels):
            self._rank_cache = rank_weights(self.scores(), config.temperature)
        rho = config.staleness_coef
        return (1.0 - rho) * self._rank_cache + rho * staleness_weights(self.staleness())

    # ---------------------------------------------------------------- teacher
    def sample(self) -> np.ndarray:
        return self.sample_level()[0]

    def offer_fresh_seed(self, level_seed: int) -> None:
        """A new level handed out by the next :meth:`sample_level` gets this seed instead of one
        drawn here (any unseen seed serves PLR; the env can start this one without a seed jump)."""
        self._offered_seed = int(level_seed)

    def sample_level(self) -> tuple[np.ndarray, int | None]:
        """Step 1-2: replay a buffer level or draw a new one; always returns a level seed."""
        try:
            kind, task, level_seed = self._next_level()
        finally:
            self._offered_seed = None  # an offer holds for one call
        state = self.state
        state.samples += 1
        if kind == "replay":
            state.replays += 1
            slot = self._index[(tuple(task), level_seed)]
            state.levels[slot].last_sampled = state.samples
            self._sync(slot)
        else:
            state.new_levels += 1
        state.outstanding.append(Handout(state.next_ticket, list(task), level_seed, kind, state.samples))
        state.next_ticket += 1
        if len(state.outstanding) > MAX_OUTSTANDING:
            state.outstanding.pop(0)
        state.last_replay_seed = level_seed if kind == "replay" else None
        return np.array(task, dtype=np.float64), level_seed

    def begin_rollout(self) -> None:
        """A learner starts collecting one rollout: with ``replay_decision="rollout"``, draw its
        replay decision now (replay with probability ``replay_prob`` once the buffer is warm)."""
        if self.config.replay_decision == "rollout":
            self.state.rollout_replay = bool(self.is_warm and self.rng.random() < self.config.replay_prob)

    def is_replay_level(self, level_seed: int | None) -> bool:
        return level_seed is not None and self.state.last_replay_seed == level_seed

    def observe(self, episode: Episode) -> None:
        """Step 3-4: update the played level's returns, and offer a level not yet buffered."""
        super().observe(episode)  # checked first (Teacher.check_episode): a task of the space, a finite return
        episode_return = episode.episode_return
        task = episode.task.tolist()
        handout = self._claim(task, episode.level_seed)
        level_seed = episode.level_seed
        if level_seed is None and handout is not None:
            level_seed = handout.level_seed  # the simulated student reports tasks only
        if level_seed is None:
            return  # no level seed and no matching handout: the level cannot be replayed
        key = (tuple(task), int(level_seed))
        slot = self._index.get(key)
        if slot is not None:
            level = self.state.levels[slot]
            level.add_return(episode_return)
            level.return_score = self._return_score(task, level.max_return, level.mean_return)
            self._sync(slot)
        elif self.state.learner_scores == 0:  # no learner reports scores: the return-based one decides
            since = handout.sampled_at if handout is not None else self.state.samples
            score = self._return_score(task, episode_return, episode_return)
            self._offer(self._new_level(task, int(level_seed), episode_return, score, None, since))
        # else: the level is offered when its learner score arrives (observe_score), on the scale
        # of the buffer's learner-scored levels
        self._add_to_baseline(task, episode_return)  # after scoring: V̂ is the estimate before this episode
        self._observed_level(episode, handout, key, episode_return)

    def observe_score(self, episode: Episode, score: float) -> None:
        """The learner's score for a finished episode: it becomes its level's S_i (step 3)."""
        try:  # a number of any kind (a 0-d array or tensor too), not text or a bool
            value = math.nan if isinstance(score, (bool, str, bytes)) else float(score)
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            raise ValueError(f"{self.name}: a learner score must be a finite number, got {score!r}")
        if abs(value) > RETURN_LIMIT:  # the saved state's reader would refuse it, and the checkpoint with it
            raise ValueError(
                f"{self.name}: a learner score must have a magnitude of at most {RETURN_LIMIT:g}, got {score!r}"
            )
        score = value
        episode = self.check_episode(episode)  # the same task key observe() used
        self.state.learner_scores += 1
        if episode.level_seed is None:
            return
        task = episode.task.tolist()
        key = (tuple(task), int(episode.level_seed))
        slot = self._index.get(key)
        if slot is not None:
            self.state.levels[slot].learner_score = score
            self._sync(slot)
        else:  # a late score: the level may enter the buffer with it
            episode_return = episode.episode_return
            fallback = self._return_score(task, episode_return, episode_return)
            self._offer(self._new_level(task, key[1], episode_return, fallback, score, self.state.samples))
        self._scored_level(episode, key, score)

    def abandon(self, task: np.ndarray, level_seed: int | None = None) -> None:
        """Forget the oldest running handout of this level (its episode was cut short).

        With no ``level_seed`` the oldest running handout of this task is forgotten.
        """
        target = [float(v) for v in np.asarray(task, dtype=np.float64).reshape(-1)]
        for i, handout in enumerate(self.state.outstanding):
            if handout.task == target and (level_seed is None or handout.level_seed == level_seed):
                del self.state.outstanding[i]
                self._abandoned(handout)
                return

    # ---------------------------------------------------------------- steps
    def _next_level(self) -> tuple[str, list[float], int]:
        """(kind, task, level seed) of the next handout; subclasses change where new ones come from."""
        if self._replay_decision():
            return self._replay()
        task = [float(v) for v in self._new_task()]
        return "new", task, self._fresh_seed() if self._offered_seed is None else self._offered_seed

    def _replay_decision(self) -> bool:
        """Step 1: the rollout's decision (:meth:`begin_rollout`), else replay with probability
        ``replay_prob`` once the buffer is warm."""
        if self.state.rollout_replay is not None:
            return self.state.rollout_replay and self.is_warm
        return self.is_warm and self.rng.random() < self.config.replay_prob

    def _replay(self) -> tuple[str, list[float], int]:
        """Step 2: level i ~ P_replay = (1 − ρ)·P_S + ρ·P_C."""
        weights = self.replay_weights()
        slot = int(self.rng.choice(weights.size, p=weights))
        level = self.state.levels[slot]
        return "replay", list(level.task), level.level_seed

    def _new_task(self) -> np.ndarray:
        """New levels by domain randomization (uniform over Θ, discrete-uniform on integer axes)."""
        return self.space.sample(self.rng)

    @staticmethod
    def _new_level(
        task: list[float],
        level_seed: int,
        episode_return: float,
        return_score: float,
        learner_score: float | None,
        since: int,
    ) -> Level:
        return Level(
            task=task,
            level_seed=level_seed,
            episodes=1,
            mean_return=episode_return,
            max_return=episode_return,
            return_score=return_score,
            learner_score=learner_score,
            last_sampled=since,
        )

    def _fresh_seed(self) -> int:
        return int(self.rng.integers(LEVEL_SEED_DRAW_BOUND))

    def _offer(self, level: Level) -> bool:
        """Step 4: enter while there is room, else replace the least-supported slot if S ≥ its S."""
        state = self.state
        if len(state.levels) < self.config.buffer_size:
            self._index[level.key] = len(state.levels)
            state.levels.append(level)
            self._sync(len(state.levels) - 1)
            state.insertions += 1
            return True
        slot = replacement_slot(self.replay_weights(), self.scores(), level.score)
        if slot is None:
            state.rejections += 1
            return False
        del self._index[state.levels[slot].key]
        state.levels[slot] = level
        self._index[level.key] = slot
        self._sync(slot)
        state.insertions += 1
        return True

    def _claim(self, task: list[float], level_seed: int | None) -> Handout | None:
        """Remove and return the oldest running handout of this level (by task alone without a seed)."""
        for i, handout in enumerate(self.state.outstanding):
            if handout.task == task and (level_seed is None or handout.level_seed == level_seed):
                return self.state.outstanding.pop(i)
        return None

    # Hooks for ACCEL.
    def _observed_level(self, episode: Episode, handout: Handout | None, key: tuple, episode_return: float) -> None:
        pass

    def _scored_level(self, episode: Episode, key: tuple, score: float) -> None:
        pass

    def _abandoned(self, handout: Handout) -> None:
        pass

    # ------------------------------------------------------------- logs, state
    def describe(self) -> dict[str, Any]:
        info = super().describe()
        scores = self.scores()
        state = self.state
        info.update(
            buffer=len(state.levels),
            buffer_size=self.config.buffer_size,
            warm=self.is_warm,
            replays=state.replays,
            new_levels=state.new_levels,
            replay_fraction=state.replays / state.samples if state.samples else 0.0,
            learner_scores=state.learner_scores,
            mean_score=float(scores.mean()) if scores.size else None,
            max_score=float(scores.max()) if scores.size else None,
        )
        return info

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        filled = min(self._baseline_count, self.config.baseline_window)
        state["plr"] = {
            "config": asdict(self.config),
            "state": asdict(self.state),
            "baseline": {
                "tasks": self._baseline_tasks[:filled].tolist(),
                "returns": self._baseline_returns[:filled].tolist(),
                "count": self._baseline_count,
            },
        }
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict`; a malformed or mismatched one raises
        :class:`CheckpointError` and changes nothing."""
        self.check_state_origin(state)  # another teacher's or another space's state says so first
        try:
            parsed = self._parse_state(state)
        except CheckpointError as exc:
            raise CheckpointError(f"{self.name}: {exc}") from None
        previous = Teacher.state_dict(self)
        try:
            Teacher.load_state_dict(self, state)
        except CheckpointError:
            Teacher.load_state_dict(self, previous)
            raise
        self._apply_state(parsed)

    def _parse_state(self, state: Mapping[str, Any]) -> dict[str, Any]:
        data = state.get("plr")
        if not isinstance(data, Mapping) or set(data) != {"config", "state", "baseline"}:
            raise _bad("plr", "must be a mapping with the keys ['baseline', 'config', 'state']")
        mine = asdict(self.config)
        if data["config"] != mine:
            raise CheckpointError(f"state was saved with settings {data['config']}, this teacher has {mine}")
        raw = _record(data["state"], PLRState, "plr.state")
        samples = _int(raw["samples"], "samples")
        next_ticket = _int(raw["next_ticket"], "next_ticket")
        if not isinstance(raw["levels"], list) or len(raw["levels"]) > self.config.buffer_size:
            raise _bad("levels", f"must be a list of at most {self.config.buffer_size} levels")
        levels = [parse_level(self.space, v, f"levels[{i}]", samples) for i, v in enumerate(raw["levels"])]
        index = {level.key: i for i, level in enumerate(levels)}
        if len(index) != len(levels):
            raise _bad("levels", "holds the same level twice")
        if not isinstance(raw["outstanding"], list) or len(raw["outstanding"]) > MAX_OUTSTANDING:
            raise _bad("outstanding", f"must be a list of at most {MAX_OUTSTANDING} handouts")
        outstanding = [
            parse_handout(self.space, v, f"outstanding[{i}]", samples, next_ticket)
            for i, v in enumerate(raw["outstanding"])
        ]
        parsed = PLRState(
            levels=levels,
            samples=samples,
            next_ticket=next_ticket,
            outstanding=outstanding,
            last_replay_seed=(
                None if raw["last_replay_seed"] is None else _int(raw["last_replay_seed"], "last_replay_seed")
            ),
            replays=_int(raw["replays"], "replays"),
            new_levels=_int(raw["new_levels"], "new_levels"),
            insertions=_int(raw["insertions"], "insertions"),
            rejections=_int(raw["rejections"], "rejections"),
            learner_scores=_int(raw["learner_scores"], "learner_scores"),
            rollout_replay=_optional_flag(raw["rollout_replay"], "rollout_replay"),
        )
        if parsed.replays + parsed.new_levels != samples:
            raise _bad(
                "replays", f"+ new_levels ({parsed.replays} + {parsed.new_levels}) differ from samples {samples}"
            )
        return {"state": parsed, "index": index, "baseline": self._parse_baseline(data["baseline"])}

    def _parse_baseline(self, value: Any) -> tuple[np.ndarray, np.ndarray, int]:
        if not isinstance(value, Mapping) or set(value) != {"tasks", "returns", "count"}:
            raise _bad("baseline", "must be a mapping with the keys ['count', 'returns', 'tasks']")
        count = _int(value["count"], "baseline.count")
        filled = min(count, self.config.baseline_window)
        try:
            tasks = np.asarray(value["tasks"], dtype=np.float64).reshape(-1, self.space.dim)
            returns = np.asarray(value["returns"], dtype=np.float64).reshape(-1)
        except (TypeError, ValueError, OverflowError):  # 10**400 overflows a float
            raise _bad("baseline", "holds non-numeric tasks or returns") from None
        if returns.size and float(np.abs(returns).max()) > MAGNITUDE_LIMIT:
            raise _bad("baseline", f"holds a return of magnitude above {MAGNITUDE_LIMIT:g}")
        if tasks.shape[0] != filled or returns.shape[0] != filled:
            raise _bad("baseline", f"must hold {filled} tasks and returns for count {count}")
        if not (np.isfinite(tasks).all() and np.isfinite(returns).all()) or ((tasks < 0) | (tasks > 1)).any():
            raise _bad("baseline", "holds non-finite values or normalized tasks outside [0, 1]")
        return tasks, returns, count

    def _apply_state(self, parsed: Mapping[str, Any]) -> None:
        self.state = parsed["state"]
        self._index = parsed["index"]
        self._rebuild_arrays()
        tasks, returns, count = parsed["baseline"]
        self._baseline_tasks[:] = 0.0
        self._baseline_returns[:] = 0.0
        self._baseline_tasks[: tasks.shape[0]] = tasks
        self._baseline_returns[: returns.shape[0]] = returns
        self._baseline_count = count
