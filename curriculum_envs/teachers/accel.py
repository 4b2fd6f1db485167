"""ACCEL (Parker-Holder et al. 2022): Robust PLR plus random edits of easy replayed levels.

* :class:`ReplayRecord` — one replayed episode of the open replay batch.
* :class:`AccelConfig` — ACCEL's own settings (plain JSON values).
* :class:`AccelState` — its mutable state beside Robust PLR's (:class:`~.plr.PLRState`).
* :class:`ACCEL` — the teacher (registered as ``"accel"``).

The algorithm, in the order of :meth:`ACCEL.sample_level` / :meth:`ACCEL.observe`:

1. New levels start easy: ``new_levels`` generates them (default θ_e, the easiest task, with a
   fresh level seed each time: the analogue of ACCEL's empty rooms; BipedalWalker declares its
   ``sample_easy``). Replays follow Robust PLR (rank + staleness, ``replay_prob`` 0.8).
2. Replayed episodes fill a replay batch of ``replay_batch`` episodes (the parallel envs of one
   PPO rollout). When it is complete, with probability ``edit_prob`` (1.0) the batch is edited:
3. Bases: every distinct level of the batch gets the value
   mean return − clamp(mean |GAE|, −1, 1) over its episodes in the batch, and the ``num_bases``
   levels of LOWEST value across the whole batch are edited (``bases="lowest"``). That is what
   the code the paper ran does (DCD's ``adversarial_runner``: ``np.argsort(mean_return −
   batched_value_loss)[:4]``, under a comment that says "take top 4"); the paper points to that
   code for ACCEL's settings and states no rule of its own, so its behaviour is the default.
   ``bases="highest"`` takes the top four, as the comment and the name "easy" read.
4. Edits: ``replay_batch`` children, the bases taken in turn, each made by the domain's
   mutation operator with ``num_edits`` (3) random edits and a fresh level seed; the generic
   operator moves ± one ``axis.step`` on randomly chosen axes, clipped
   (:func:`curriculum_envs.mutations.step_mutation`).
5. Children are handed out before anything else; they are not replays (``info["replay"]`` is
   False, so a PLR⊥ learner does not train on them) and enter the buffer by Robust PLR's rule
   once their episodes are scored.

Mean |GAE| comes from the learner's score channel (``env.report_scores``): the positive value
loss is a mean GAE magnitude. When the learner reports no score for an episode of the batch, the
level's return-based score (max return − V̂(θ), Robust PLR's critic-free MaxMC) stands in for it.
Once any learner score has arrived, a complete batch waits up to ``replay_batch`` further
episodes for its late scores.

Example:
    >>> from curriculum_envs.spaces import Axis, TaskSpace
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7)
    >>> teacher = ACCEL(space, seed=0, buffer_size=4, replay_batch=2, num_bases=1)
    >>> teacher.sample_level()[0].tolist()          # new levels start at θ_e
    [1.0]
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from curriculum_envs.errors import CheckpointError
from curriculum_envs.mutations import probe, resolve_level_generator, resolve_mutation
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Episode, register_teacher
from curriculum_envs.teachers.plr import (
    Handout,
    RobustPLR,
    _bad,
    _float,
    _fraction,
    _int,
    _level_seed,
    _positive_int,
    _record,
    _task,
)
from curriculum_envs.teachers.plr_weights import BASE_ORDERS, choose_easy_bases, easiness

__all__ = ["ReplayRecord", "AccelConfig", "AccelState", "ACCEL"]


@dataclass
class ReplayRecord:
    """One replayed episode of the open batch: its level, return and learner score (if any)."""

    task: list[float]
    level_seed: int
    episode_id: int | None
    episode_return: float
    score: float | None = None


@dataclass(frozen=True)
class AccelConfig:
    """ACCEL's settings beside Robust PLR's (see :class:`ACCEL`)."""

    edit_prob: float
    num_edits: int
    num_bases: int
    replay_batch: int
    mutation: str
    new_levels: str
    bases: str = "lowest"

    def __post_init__(self) -> None:
        owner = "accel"
        object.__setattr__(self, "edit_prob", _fraction(self.edit_prob, "edit_prob", owner))
        object.__setattr__(self, "num_edits", _positive_int(self.num_edits, "num_edits", owner, minimum=0))
        object.__setattr__(self, "num_bases", _positive_int(self.num_bases, "num_bases", owner))
        object.__setattr__(self, "replay_batch", _positive_int(self.replay_batch, "replay_batch", owner))
        if self.bases not in BASE_ORDERS:
            raise ValueError(
                f"accel: bases must be one of {BASE_ORDERS} (which end of the easiness ranking is edited), "
                f"got {self.bases!r}"
            )


@dataclass
class AccelState:
    """ACCEL's own state: the open replay batch and the children waiting to be played.

    Attributes:
        batch: replayed episodes since the last batch closed.
        batch_wait: episodes observed since the batch became complete (waiting for late scores).
        children: edited levels not handed out yet, as [task, level seed], in order.
        edits: batches edited so far.
        children_made: children created so far.
    """

    batch: list[ReplayRecord] = field(default_factory=list)
    batch_wait: int = 0
    children: list[list[Any]] = field(default_factory=list)
    edits: int = 0
    children_made: int = 0


@register_teacher(aliases=())
class ACCEL(RobustPLR):
    """ACCEL: Robust PLR whose replayed easy levels are randomly edited into new ones.

    See the module docstring for the steps. Robust PLR's arguments keep their meaning; the
    defaults are Table 2's MultiRoom values with ACCEL's replay rate.

    Args:
        space: the task space Θ (integer, continuous or mixed axes).
        seed: seeds the teacher's generator (decisions, levels, edits, level seeds).
        replay_prob: probability of a replay once the buffer is warm (Table 2: 0.8; Bipedal 0.9).
        buffer_size, temperature, staleness_coef, min_fill, score_function: as :class:`RobustPLR`.
        edit_prob: probability that a complete replay batch is edited (edit rate, 1.0).
        num_edits: random edits per child (3).
        num_bases: how many levels of a batch are edited (4, as the reference with ≥ 4 envs).
        bases: ``"lowest"`` (the reference code's choice) or ``"highest"`` easiness values; step 3.
        replay_batch: replayed episodes per batch, and children per edit (N_v, 32 on MultiRoom).
        mutation: ``"step"`` (:func:`~curriculum_envs.mutations.step_mutation`), another
            registered name (``"bipedal"``), or a callable ``(θ, rng, n_edits) -> θ' | (θ', seed)``;
            never an import path (:mod:`curriculum_envs.mutations`: data does not run code).
        new_levels: ``"easiest"`` (θ_e), ``"uniform"``, another registered name, or a callable rng → θ.

    Example:
        >>> from curriculum_envs.spaces import Axis, TaskSpace
        >>> space = TaskSpace([Axis("size", 0.0, 1.0, step=0.1), Axis("rooms", 1, 3, kind="int")])
        >>> teacher = ACCEL(space, seed=0, buffer_size=2, min_fill=1.0, replay_batch=1, num_bases=1)
        >>> for _ in range(2):
        ...     task, level_seed = teacher.sample_level()
        ...     teacher.observe(Episode(task, 1.0, 10, level_seed=level_seed))
        >>> while not teacher.is_replay_level(teacher.sample_level()[1]):
        ...     pass
        >>> teacher.observe(Episode(space.easiest, 1.0, 10, level_seed=teacher.state.last_replay_seed))
        >>> child, _ = teacher.sample_level()       # an edit of θ_e, in bounds
        >>> space.contains(child), teacher.accel.edits
        (True, 1)
    """

    name = "accel"

    def __init__(
        self,
        space: TaskSpace,
        *,
        seed: int | None = None,
        replay_prob: float = 0.8,
        buffer_size: int = 4000,
        temperature: float = 0.3,
        staleness_coef: float = 0.3,
        min_fill: float = 0.5,
        score_function: str = "positive_value_loss",
        edit_prob: float = 1.0,
        num_edits: int = 3,
        num_bases: int = 4,
        replay_batch: int = 32,
        mutation: str | Callable[..., Any] | None = "step",
        new_levels: str | Callable[..., Any] | None = "easiest",
        bases: str = "lowest",
    ) -> None:
        super().__init__(
            space,
            seed=seed,
            replay_prob=replay_prob,
            buffer_size=buffer_size,
            temperature=temperature,
            staleness_coef=staleness_coef,
            min_fill=min_fill,
            score_function=score_function,
        )
        self._mutate, mutation_name = resolve_mutation(space, mutation)
        self._generate, generator_name = resolve_level_generator(space, new_levels)
        probe(self._mutate, f"accel: mutation {mutation_name}", space.easiest)
        probe(self._generate, f"accel: new_levels {generator_name}")
        self.accel_config = AccelConfig(
            edit_prob=edit_prob,
            num_edits=num_edits,
            num_bases=num_bases,
            replay_batch=replay_batch,
            mutation=mutation_name,
            new_levels=generator_name,
            bases=bases,
        )
        self.accel = AccelState()

    # ------------------------------------------------------------- steps 1, 5
    def _next_level(self) -> tuple[str, list[float], int]:
        if self.accel.children:  # step 5: children first
            task, level_seed = self.accel.children.pop(0)
            return "child", list(task), int(level_seed)
        return super()._next_level()

    def _new_task(self) -> np.ndarray:
        """Step 1: new levels are easy (``new_levels``)."""
        return self._generate(self.rng)

    def _abandoned(self, handout: Handout) -> None:
        if handout.kind == "child":  # its evaluation was cut short: offer it again first
            self.accel.children.insert(0, [list(handout.task), handout.level_seed])

    # ---------------------------------------------------------------- step 2
    def _observed_level(self, episode: Episode, handout: Handout | None, key: tuple, episode_return: float) -> None:
        accel = self.accel
        if len(accel.batch) >= self.accel_config.replay_batch:
            accel.batch_wait += 1
        if handout is not None and handout.kind == "replay":
            accel.batch.append(ReplayRecord(list(key[0]), key[1], episode.episode_id, episode_return))
        self._maybe_edit()

    def _scored_level(self, episode: Episode, key: tuple, score: float) -> None:
        for record in self.accel.batch:
            same = (
                record.episode_id == episode.episode_id
                if episode.episode_id is not None
                else (tuple(record.task), record.level_seed) == key
            )
            if same and record.score is None:
                record.score = score
                break
        self._maybe_edit()

    def _maybe_edit(self) -> None:
        accel, config = self.accel, self.accel_config
        if len(accel.batch) < config.replay_batch:
            return
        waiting = self.state.learner_scores > 0 and any(record.score is None for record in accel.batch)
        if waiting and accel.batch_wait < config.replay_batch:
            return  # late learner scores may still come
        batch, accel.batch, accel.batch_wait = accel.batch, [], 0
        if self.rng.random() < config.edit_prob:
            self._edit(batch)

    # ------------------------------------------------------------- steps 3-4
    def base_values(self, batch: list[ReplayRecord]) -> tuple[list[tuple[tuple[float, ...], int]], np.ndarray]:
        """Step 3's inputs: the batch's distinct levels (first-seen order) and their easiness."""
        groups: dict[tuple[tuple[float, ...], int], list[ReplayRecord]] = {}
        for record in batch:
            groups.setdefault((tuple(record.task), record.level_seed), []).append(record)
        keys = list(groups)
        mean_returns, mean_gae = [], []
        for key in keys:
            records = groups[key]
            returns = [r.episode_return for r in records]
            scores = [r.score for r in records if r.score is not None]
            mean_returns.append(float(np.mean(returns)))
            if scores:
                mean_gae.append(float(np.mean(scores)))
            else:  # no learner score: the level's return-based score stands in for mean |GAE|
                slot = self._index.get(key)
                if slot is not None:
                    fallback = self.state.levels[slot].return_score
                else:
                    fallback = self._return_score(list(key[0]), max(returns), float(np.mean(returns)))
                mean_gae.append(float(fallback))
        return keys, easiness(mean_returns, mean_gae)

    def _edit(self, batch: list[ReplayRecord]) -> None:
        """Steps 3-4: the ``num_bases`` levels of the whole batch chosen by ``bases``, edited into
        ``replay_batch`` children."""
        config = self.accel_config
        keys, values = self.base_values(batch)
        chosen = choose_easy_bases(values, min(config.num_bases, len(keys)), order=config.bases)
        bases = [keys[i] for i in chosen]
        for j in range(config.replay_batch):
            theta = np.array(bases[j % len(bases)][0], dtype=np.float64)
            child, level_seed = self._mutate(theta, self.rng, config.num_edits)
            if level_seed is None:
                level_seed = self._fresh_seed()
            self.accel.children.append([[float(v) for v in child], int(level_seed)])
        self.accel.edits += 1
        self.accel.children_made += config.replay_batch

    # ------------------------------------------------------------- logs, state
    def describe(self) -> dict[str, Any]:
        info = super().describe()
        info.update(
            edits=self.accel.edits,
            children_made=self.accel.children_made,
            children_waiting=len(self.accel.children),
            batch=len(self.accel.batch),
        )
        return info

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["accel"] = {"config": asdict(self.accel_config), "state": asdict(self.accel)}
        return state

    def _parse_state(self, state: Mapping[str, Any]) -> dict[str, Any]:
        parsed = super()._parse_state(state)
        data = state.get("accel")
        if not isinstance(data, Mapping) or set(data) != {"config", "state"}:
            raise _bad("accel", "must be a mapping with the keys ['config', 'state']")
        mine = asdict(self.accel_config)
        if data["config"] != mine:
            raise CheckpointError(f"state was saved with settings {data['config']}, this teacher has {mine}")
        raw = _record(data["state"], AccelState, "accel.state")
        if not isinstance(raw["batch"], list) or not isinstance(raw["children"], list):
            raise _bad("accel.state", "must hold the lists 'batch' and 'children'")
        batch = []
        for i, value in enumerate(raw["batch"]):
            record = _record(value, ReplayRecord, f"accel.batch[{i}]")
            episode_id = record["episode_id"]
            batch.append(
                ReplayRecord(
                    task=_task(self.space, record["task"], f"accel.batch[{i}].task"),
                    level_seed=_level_seed(record["level_seed"], f"accel.batch[{i}].level_seed"),
                    episode_id=None if episode_id is None else _int(episode_id, f"accel.batch[{i}].episode_id"),
                    episode_return=_float(record["episode_return"], f"accel.batch[{i}].episode_return"),
                    score=_float(record["score"], f"accel.batch[{i}].score", optional=True),
                )
            )
        children = []
        for i, value in enumerate(raw["children"]):
            if not isinstance(value, list) or len(value) != 2:
                raise _bad(f"accel.children[{i}]", f"must be [task, level_seed], got {value!r}")
            children.append(
                [
                    _task(self.space, value[0], f"accel.children[{i}].task"),
                    _level_seed(value[1], f"accel.children[{i}].seed"),
                ]
            )
        parsed["accel"] = AccelState(
            batch=batch,
            batch_wait=_int(raw["batch_wait"], "accel.batch_wait"),
            children=children,
            edits=_int(raw["edits"], "accel.edits"),
            children_made=_int(raw["children_made"], "accel.children_made"),
        )
        return parsed

    def _apply_state(self, parsed: Mapping[str, Any]) -> None:
        super()._apply_state(parsed)
        self.accel = parsed["accel"]
