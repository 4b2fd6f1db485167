"""The teacher interface every curriculum algorithm implements, and the name → class registry.

* :class:`Episode` — what a teacher learns from: the task played, its return, its length.
* :class:`Teacher` — sample tasks, observe finished episodes, optional evaluator hook,
  JSON-safe ``state_dict``, ``describe()`` for logs.
* :func:`register_teacher`, :func:`make_teacher`, :func:`teacher_names` — the registry.

Data flows one hop each way: env → wrapper (records the episode) → ``teacher.observe``;
``teacher.sample`` → wrapper → env reset options. Nothing else talks to a teacher.
"""

from __future__ import annotations

import json
import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from curriculum_envs.errors import CheckpointError, UnknownNameError
from curriculum_envs.spaces import TaskSpace

__all__ = [
    "Episode",
    "Evaluator",
    "Teacher",
    "register_teacher",
    "make_teacher",
    "teacher_names",
    "rng_state",
    "restore_rng",
]

Evaluator = Callable[[np.ndarray], np.ndarray]
"""Runs the current policy on tasks of shape (n, dim) and returns their n returns."""


@dataclass(frozen=True)
class Episode:
    """One finished training episode, as the wrapper reports it to the teacher.

    ``level_seed`` pins the level that was played (replay-based teachers use it);
    ``episode_id`` numbers episodes within one wrapper, so a learner's late score
    (:meth:`Teacher.observe_score`) can be matched to its episode.
    """

    task: np.ndarray
    episode_return: float
    length: int
    level_seed: int | None = None
    episode_id: int | None = None


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The JSON-safe state of a numpy Generator (PCG64's state is plain ints)."""
    return json.loads(json.dumps(rng.bit_generator.state))


def restore_rng(state: Mapping[str, Any]) -> np.random.Generator:
    try:
        bit_generator = getattr(np.random, state["bit_generator"])()
        bit_generator.state = dict(state)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise CheckpointError(f"corrupt random-generator state {state!r}: {exc}") from None
    return np.random.Generator(bit_generator)


class Teacher(ABC):
    """A curriculum: chooses the task θ of every training episode and learns from their returns.

    Subclasses implement :meth:`sample` and :meth:`observe`, and extend :meth:`state_dict` /
    :meth:`load_state_dict` with their own (JSON-safe) state.

    Args:
        space: the task space Θ.
        seed: seeds the teacher's own random generator (task sequences are reproducible).
    """

    name: ClassVar[str] = "teacher"

    replay_updates_only: ClassVar[bool] = False
    """Whether learners should make gradient updates only on episodes flagged ``info["replay"]``
    (PLR⊥'s robustness: Robust PLR and ACCEL set it). Learners read it; teachers never enforce it."""

    def __init__(self, space: TaskSpace, *, seed: int | None = None) -> None:
        if not isinstance(space, TaskSpace):
            raise TypeError(f"a teacher needs a TaskSpace, got {type(space).__name__}")
        self.space = space
        self.rng = np.random.default_rng(seed)
        self.evaluator: Evaluator | None = None
        self.episodes_observed = 0
        self.frames_observed = 0

    # ------------------------------------------------------------- interface
    @abstractmethod
    def sample(self) -> np.ndarray:
        """The next training task: a valid point of the space, shape (dim,)."""

    def sample_level(self) -> tuple[np.ndarray, int | None]:
        """The next task and, for teachers that replay levels, the level seed to play it on.

        ``None`` lets the wrapper draw a fresh level seed. Replay-based teachers override this.
        """
        return self.sample(), None

    def is_replay_level(self, level_seed: int | None) -> bool:
        """True when the level just handed out by :meth:`sample_level` is a replay.

        Replay-based teachers (Robust PLR) say so, and the wrappers put it in ``info["replay"]``
        so learners can skip gradient updates on replayed levels.
        """
        return False

    def observe_score(self, episode: Episode, score: float) -> None:
        """The optional feedback channel: a learner's score for an episode already observed.

        Learners that compute per-episode scores from their value estimates (e.g. PLR's positive
        value loss) report them through ``env.report_scores(episode_ids, scores)``, which calls
        this with the finished :class:`Episode`. Teachers that do not use scores ignore it.
        """

    def abandon(self, task: np.ndarray, level_seed: int | None = None) -> None:
        """A task handed out by :meth:`sample` will never be observed (its episode was cut short
        by a reset). Teachers waiting for that return (CURATE's evaluation samples) re-offer it.

        ``level_seed`` is the level the episode played, when the wrapper knows it: level-based
        teachers (Robust PLR) use it to forget exactly that handout, not another running level
        of the same θ."""

    def reseed(self, seed: int | None) -> None:
        """Re-seed the teacher's generator (``env.reset(seed=...)`` seeds the whole curriculum)."""
        self.rng = np.random.default_rng(seed)

    def sample_batch(self, n: int) -> np.ndarray:
        """``n`` tasks in a row, shape (n, dim)."""
        return np.stack([self.sample() for _ in range(n)]) if n else np.zeros((0, self.space.dim))

    def observe(self, episode: Episode) -> None:
        """Learn from one finished training episode. Subclasses call ``super().observe``."""
        self.episodes_observed += 1
        self.frames_observed += int(episode.length)

    def set_evaluator(self, evaluator: Evaluator | None) -> None:
        """Install the learner's evaluation hook (Algorithm 2's EVALUATEAGENT), or remove it."""
        if evaluator is not None and not callable(evaluator):
            raise TypeError(f"evaluator must be callable(tasks) -> returns, got {evaluator!r}")
        self.evaluator = evaluator

    def evaluate(self, tasks: np.ndarray) -> np.ndarray:
        """Call the evaluator and check what it returns."""
        if self.evaluator is None:
            raise RuntimeError(f"{self.name}: no evaluator installed")
        tasks = np.asarray(tasks, dtype=np.float64)
        returns = np.asarray(self.evaluator(tasks), dtype=np.float64).reshape(-1)
        if returns.shape[0] != tasks.shape[0]:
            raise ValueError(f"evaluator returned {returns.shape[0]} returns for {tasks.shape[0]} tasks")
        if not np.isfinite(returns).all():
            raise ValueError(f"evaluator returned non-finite returns: {returns!r}")
        return returns

    @property
    def train_threshold(self) -> float:
        """R_S for training tasks (the space's training threshold, else its solved threshold)."""
        threshold = self.space.effective_train_threshold
        if threshold is None:
            raise ValueError(
                f"{self.name} needs a solved threshold R_S: declare solved_threshold on the task space "
                "or pass solved_threshold= to the teacher"
            )
        return threshold

    def describe(self) -> dict[str, Any]:
        """A flat summary for logs: scalars and short lists only."""
        return {"teacher": self.name, "episodes": self.episodes_observed, "frames": self.frames_observed}

    # ------------------------------------------------------------ checkpoint
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly where this teacher is; JSON-serializable."""
        return {
            "teacher": self.name,
            "space": self.space.to_dict(),
            "rng": rng_state(self.rng),
            "episodes_observed": self.episodes_observed,
            "frames_observed": self.frames_observed,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        if not isinstance(state, Mapping):
            raise CheckpointError(f"{self.name}: teacher state must be a mapping, got {type(state).__name__}")
        if state.get("teacher") != self.name:
            raise CheckpointError(f"state is for teacher {state.get('teacher')!r}, not {self.name!r}")
        if state.get("space") != self.space.to_dict():
            raise CheckpointError(f"{self.name}: state was saved for a different task space")
        try:
            self.rng = restore_rng(state["rng"])
            self.episodes_observed = int(state["episodes_observed"])
            self.frames_observed = int(state["frames_observed"])
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{self.name}: corrupt teacher state ({exc!r})") from None


_REGISTRY: dict[str, type[Teacher]] = {}
_ALIASES: dict[str, str] = {}


def register_teacher(cls: type[Teacher] | None = None, *, aliases: tuple[str, ...] = ()):
    """Class decorator: make a teacher constructible by its ``name`` (and aliases)."""

    def decorate(teacher_cls: type[Teacher]) -> type[Teacher]:
        _REGISTRY[teacher_cls.name] = teacher_cls
        for alias in aliases:
            _ALIASES[alias] = teacher_cls.name
        return teacher_cls

    return decorate if cls is None else decorate(cls)


def teacher_names() -> list[str]:
    """Known teacher names and aliases."""
    return sorted({*_REGISTRY, *_ALIASES})


def make_teacher(name: str | Teacher, space: TaskSpace, **kwargs: Any) -> Teacher:
    """Build a teacher by name for ``space``; a Teacher instance is returned as it is.

    Keyword defaults declared by the space (``space.teacher_defaults[name]``) apply first and
    ``kwargs`` override them.
    """
    if isinstance(name, Teacher):
        if kwargs:
            raise TypeError(f"teacher_kwargs {sorted(kwargs)} given with a ready teacher instance")
        return name
    if not isinstance(name, str):
        raise TypeError(f"teacher must be a name or a Teacher instance, got {name!r}")
    key = name.strip().lower().replace("-", "_")
    key = _ALIASES.get(key, key)
    if key not in _REGISTRY:
        raise UnknownNameError(f"unknown teacher {name!r}; known teachers: {', '.join(teacher_names())}")
    cls = _REGISTRY[key]
    options = {**space.teacher_defaults.get(cls.name, {}), **kwargs}
    _check_settings(cls, options)
    return cls(space, **options)


def _check_settings(cls: type[Teacher], options: Mapping[str, Any]) -> None:
    """Name a misspelt teacher setting and list the right ones, before the constructor's bare
    TypeError (which gymnasium.make re-raises inside a long message) can."""
    parameters = inspect.signature(cls.__init__).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return  # the teacher takes any keyword: it checks them itself
    known = sorted(
        p.name for p in parameters
        if p.name not in ("self", "space") and p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    )
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise TypeError(
            f"teacher {cls.name!r} has no setting(s) {', '.join(map(repr, unknown))}; its settings are: {', '.join(known)}"
        )
