"""The teacher interface every curriculum algorithm implements, and the name → class registry.

* :class:`Episode` — what a teacher learns from: the task played, its return, its length.
* :class:`Teacher` — sample tasks, observe finished episodes, optional evaluator hook,
  JSON-safe ``state_dict``, ``describe()`` for logs. Two checks are the base class's, so every
  teacher applies them alike: :meth:`Teacher.check_episode` runs before any ``observe`` (a task
  outside Θ, a NaN return or a negative length is refused, not learnt from), and
  :meth:`Teacher.check_state_origin` before any ``load_state_dict`` reads its entries (another
  teacher's or another space's state says so).
* :func:`register_teacher`, :func:`make_teacher`, :func:`teacher_names` — the registry.

Data flows one hop each way: env → wrapper (records the episode) → ``teacher.observe``;
``teacher.sample`` → wrapper → env reset options. Nothing else talks to a teacher.
"""

from __future__ import annotations

import functools
import json
import inspect
import math
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import numpy as np

from curriculum_envs.errors import CheckpointError, InvalidTaskError, UnknownNameError, UnknownSettingError
from curriculum_envs.parametric import LEVEL_SEED_LIMIT
from curriculum_envs.spaces import TaskSpace

__all__ = [
    "Episode",
    "Evaluator",
    "Teacher",
    "register_teacher",
    "make_teacher",
    "teacher_names",
    "canonical_teacher_name",
    "declared_teacher_defaults",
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

    Every teacher checks an episode before it learns from it (:meth:`Teacher.check_episode`):
    its task must be a task of the teacher's space, its return finite, its length a whole
    number ≥ 0.
    """

    task: np.ndarray
    episode_return: float
    length: int
    level_seed: int | None = None
    episode_id: int | None = None


RETURN_LIMIT = 1e100
"""The largest episode return (in magnitude) a teacher learns from: beyond it, squares and sums
of returns overflow (1e155 squared is inf), so a state would hold inf that no loader accepts."""

TASK_TOLERANCE = 1e-6
"""Relative slack :meth:`Teacher.check_episode` allows past a bound or an integer: float32
rounding of a valid task (0.3 stored as float32 is 0.30000001) is snapped back, a real
out-of-bounds value is refused."""


def _checks_episode(observe: Callable[[Teacher, Episode], None]) -> Callable[[Teacher, Episode], None]:
    """Wrap a teacher's ``observe`` so that :meth:`Teacher.check_episode` runs once, first.

    The check runs on the outermost call only: a subclass's ``super().observe(episode)`` gets
    the episode already checked and passes it on untouched (one check per episode, even for
    ACCEL → Robust PLR → Teacher).
    """

    @functools.wraps(observe)
    def checked_observe(self: Teacher, episode: Episode) -> None:
        if episode is self._observing:  # a subclass's super().observe: checked already
            observe(self, episode)
            return
        episode = self.check_episode(episode)
        outer, self._observing = self._observing, episode
        try:
            observe(self, episode)
        finally:
            self._observing = outer

    checked_observe.checks_episode = True  # type: ignore[attr-defined]
    return checked_observe


def rng_state(rng: np.random.Generator) -> dict[str, Any]:
    """The JSON-safe state of a numpy Generator (PCG64's state is plain ints)."""
    return json.loads(json.dumps(rng.bit_generator.state))


_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")
"""numpy's bit generators a saved state may name: a name from data is looked up here, never as
any attribute of ``numpy.random`` (``"seed"`` would be called)."""


def restore_rng(state: Mapping[str, Any]) -> np.random.Generator:
    """The Generator of a :func:`rng_state`, or a CheckpointError naming what is wrong with it."""
    try:
        name = state["bit_generator"]
        if name not in _BIT_GENERATORS:
            raise ValueError(f"unknown bit generator {name!r}, expected one of {list(_BIT_GENERATORS)}")
        bit_generator = getattr(np.random, name)()
        bit_generator.state = dict(state)
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
        raise CheckpointError(f"corrupt random-generator state {_short(state)}: {exc}") from None
    return np.random.Generator(bit_generator)


def _short(value: Any, limit: int = 200) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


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

    _observing: Episode | None = None
    """The episode an ``observe`` call is learning from (set by the episode check's wrapper)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """Every ``observe`` a subclass defines checks its episode first (:meth:`check_episode`),
        so no teacher can learn silently from a task outside its space or a NaN return."""
        super().__init_subclass__(**kwargs)
        observe = cls.__dict__.get("observe")
        if observe is not None and not getattr(observe, "checks_episode", False):
            cls.observe = _checks_episode(observe)  # type: ignore[method-assign]

    def __init__(self, space: TaskSpace, *, seed: int | None = None) -> None:
        if not isinstance(space, TaskSpace):
            raise TypeError(f"a teacher needs a TaskSpace, got {type(space).__name__}")
        self.space = space
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ValueError(f"{self.name}: seed must be a non-negative integer or None, got {seed!r}")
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

    def offer_fresh_seed(self, level_seed: int) -> None:
        """The env's suggestion for the seed of the *next* level, in case it is a new one.

        Called right before :meth:`sample_level` by envs that have a level seed ready to start
        cheaply (the Procgen vector env: a slot's natural reset already went to that seed's base
        level). A teacher that pins a fresh seed on every new level (Robust PLR, ACCEL) may take
        it instead of drawing one, and the env then builds the level from that reset, no seed
        jump. The offer holds for the next :meth:`sample_level` call only. Default: ignored
        (teachers that give ``None`` already leave the seed to the env).
        """

    def assign_episode(self, episode_id: int) -> None:
        """The id of the episode that will play the task :meth:`sample_level` just handed out.

        The curriculum envs call it right after every draw; the finished episode comes back to
        :meth:`observe` with this ``episode_id``. A teacher waiting for the return of one
        particular draw (CURATE's samples θ_j) ties that draw to its episode, so another episode
        of an equal task cannot answer for it. Default: ignored.
        """

    def is_replay_level(self, level_seed: int | None) -> bool:
        """True when the level just handed out by :meth:`sample_level` is a replay.

        Replay-based teachers (Robust PLR) say so, and the wrappers put it in ``info["replay"]``
        so learners can skip gradient updates on replayed levels.
        """
        return False

    def begin_rollout(self) -> None:
        """A learner is about to collect one rollout (the batch of one gradient update).

        Called by learners that collect in rollouts, before each one. Robust PLR and ACCEL take
        their replay decision here, once per rollout, as the reference code does; other teachers
        ignore it."""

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
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"{self.name}.sample_batch: n must be a non-negative integer, got {n!r}")
        return np.stack([self.sample() for _ in range(n)]) if n else np.zeros((0, self.space.dim))

    @_checks_episode
    def observe(self, episode: Episode) -> None:
        """Learn from one finished training episode. Subclasses call ``super().observe``.

        The episode is checked first (:meth:`check_episode`, for every subclass too): a task
        outside the space raises :class:`InvalidTaskError`, a non-finite return or a negative
        length ``ValueError``, and the teacher is left as it was.
        """
        self.episodes_observed += 1
        self.frames_observed += episode.length

    def check_episode(self, episode: Episode) -> Episode:
        """``episode`` as teachers learn from it, or a clear error naming the bad field.

        Returns ``episode`` itself when it is already clean (a float64 task of the space, a float
        return, an int length: what the wrappers report), else a copy with the task as a float64
        array of shape (dim,), the return a float and the length an int. Integer tasks given as
        floats pass; values within :data:`TASK_TOLERANCE` of a bound or of a whole number on an
        integer axis (float32 rounding) are snapped onto it.

        Raises:
            InvalidTaskError: the task has the wrong length, is NaN/inf, lies outside the bounds
                or is fractional on an integer axis.
            ValueError: the return is not a finite number, the length not a whole number ≥ 0, or
                the level seed neither None nor an integer in [0, 2**63).
            TypeError: ``episode`` is not an :class:`Episode`.
        """
        if not isinstance(episode, Episode):
            raise TypeError(f"{self.name}.observe takes an Episode, got {type(episode).__name__}")
        task, episode_return, length = episode.task, episode.episode_return, episode.length
        clean = True
        if type(episode_return) is not float:
            episode_return, clean = _finite_return(self.name, episode_return), False
        elif episode_return - episode_return != 0.0 or abs(episode_return) > RETURN_LIMIT:  # NaN, ±inf, huge
            _finite_return(self.name, episode_return)
        if type(length) is not int or length < 0:
            length, clean = _episode_length(self.name, length), False
        if not self.space.holds(task):
            task, clean = self._episode_task(task), False
        level_seed = episode.level_seed
        if (
            level_seed is not None
            and type(level_seed) is not int
            or (type(level_seed) is int and not 0 <= level_seed < LEVEL_SEED_LIMIT)
        ):
            level_seed, clean = _level_seed(self.name, level_seed), False
        if clean:
            return episode
        return replace(episode, task=task, episode_return=episode_return, length=length, level_seed=level_seed)

    def _episode_task(self, task: Any) -> np.ndarray:
        """The slow path: a task of the space as float64 (dim,), snapped within tolerance, or an
        InvalidTaskError that names the value and what the space expects."""
        try:
            return self.space.validate(task)
        except InvalidTaskError as exc:
            problem = exc
        try:
            array = np.asarray(task)
            # numbers only: numpy reads the text '3' as 3.0, but validate refused it as text
            array = array.astype(np.float64).reshape(-1) if array.dtype.kind in "iuf" else None
        except (TypeError, ValueError):
            array = None
        if array is not None and array.shape == (self.space.dim,) and np.isfinite(array).all():
            space = self.space
            slack = TASK_TOLERANCE * np.maximum(np.abs(space.low), np.abs(space.high))
            snapped = np.clip(np.where(space.integer_mask, np.round(array), array), space.low, space.high)
            if (np.abs(snapped - array) <= slack).all():
                return snapped
        raise InvalidTaskError(f"{self.name}.observe: bad episode task ({problem})") from None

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

    def check_state_origin(self, state: Any) -> None:
        """The first check of every ``load_state_dict``: ``state`` is a mapping saved by a teacher
        of this name for this task space. Subclasses call it before reading their own entries,
        so loading another teacher's (or another space's) state says so, not which entry broke.

        Raises:
            CheckpointError: ``state is for teacher 'X', not 'Y'``, or ``saved for a different
                task space`` (naming what differs).
        """
        if not isinstance(state, Mapping):
            raise CheckpointError(f"{self.name}: teacher state must be a mapping, got {type(state).__name__}")
        if "teacher" not in state:
            raise CheckpointError(
                f"{self.name}: teacher state has no 'teacher' entry; expected a state_dict() of {self.name!r}"
            )
        if state["teacher"] != self.name:
            raise CheckpointError(f"state is for teacher {state['teacher']!r}, not {self.name!r}")
        saved, mine = state.get("space"), self.space.to_dict()
        if saved != mine:
            raise CheckpointError(
                f"{self.name}: state was saved for a different task space ({_space_difference(saved, mine)})"
            )

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict`; a malformed or mismatched one raises
        :class:`CheckpointError` and changes nothing."""
        self.check_state_origin(state)
        try:
            rng = restore_rng(state["rng"])
            episodes, frames = state["episodes_observed"], state["frames_observed"]
        except (KeyError, TypeError, ValueError) as exc:
            raise CheckpointError(f"{self.name}: corrupt teacher state ({exc!r})") from None
        for key, value in (("episodes_observed", episodes), ("frames_observed", frames)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
                raise CheckpointError(
                    f"{self.name}: corrupt teacher state: {key} must be a whole number ≥ 0, got {value!r}"
                )
        self.rng, self.episodes_observed, self.frames_observed = rng, int(episodes), int(frames)


def _finite_return(teacher: str, value: Any) -> float:
    """An episode return as a float, or a ValueError naming it."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if isinstance(value, bool) or not math.isfinite(number):
        raise ValueError(f"{teacher}.observe: episode return must be a finite number, got {value!r}")
    if abs(number) > RETURN_LIMIT:
        raise ValueError(
            f"{teacher}.observe: episode return {value!r} has a magnitude above {RETURN_LIMIT:g}: the teachers' "
            "statistics over it (squares, sums) would overflow to inf; scale the rewards"
        )
    return number


def _level_seed(teacher: str, value: Any) -> int | None:
    """An episode's level seed: None, or an integer in [0, 2**63) (what every env accepts; a
    buffered seed outside it would crash the reset that replays it)."""
    if value is None:
        return None
    if (
        isinstance(value, (bool, np.bool_))
        or not isinstance(value, (int, np.integer))
        or not (0 <= int(value) < LEVEL_SEED_LIMIT)
    ):
        raise ValueError(f"{teacher}: an episode's level_seed must be None or an integer in [0, 2**63), got {value!r}")
    return int(value)


def _episode_length(teacher: str, value: Any) -> int:
    """An episode length as an int, or a ValueError naming it."""
    if not isinstance(value, bool) and isinstance(value, (int, np.integer, float, np.floating)):
        if math.isfinite(value) and value >= 0 and value == int(value):
            return int(value)
    raise ValueError(f"{teacher}.observe: episode length must be a whole number of steps ≥ 0, got {value!r}")


def _space_difference(saved: Any, mine: Mapping[str, Any], first: str = "saved", second: str = "this teacher's") -> str:
    """What differs between two space declarations (a saved one and this teacher's), in a few words."""
    if not isinstance(saved, Mapping):
        return f"the state has no space declaration, got {saved!r}"
    keys = sorted((key for key in {*saved, *mine} if saved.get(key) != mine.get(key)), key=lambda k: (k != "name", k))
    parts = []
    for key in keys:
        if key == "axes" and _axes_summary(saved) != _axes_summary(mine):
            parts.append(f"{first} axes {_axes_summary(saved)}, {second} {_axes_summary(mine)}")
        elif key == "axes":  # the same bounds and kinds: what differs is said in the descriptions
            parts.append(
                f"{first} axis descriptions {_axes_field(saved, 'description')}, {second} {_axes_field(mine, 'description')}"
            )
        else:
            parts.append(f"{first} {key} {saved.get(key)!r}, {second} {mine.get(key)!r}")
    return "; ".join(parts)


def _axes_field(declaration: Mapping[str, Any], field: str) -> Any:
    axes = declaration.get("axes")
    return [a.get(field) if isinstance(a, Mapping) else a for a in axes] if isinstance(axes, list) else axes


def _axes_summary(declaration: Mapping[str, Any]) -> Any:
    """``['rooms int [1, 4] step 1', ...]`` from a space declaration's axes (as they are, if
    malformed): kind and step too, so axes that differ only there do not read alike."""
    axes = declaration.get("axes")
    if not isinstance(axes, list):
        return axes
    return [
        f"{a.get('name')} {a.get('kind')} [{a.get('low')}, {a.get('high')}] step {a.get('step')}"
        if isinstance(a, Mapping)
        else a
        for a in axes
    ]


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
    if not isinstance(space, TaskSpace):
        raise TypeError(
            f"make_teacher needs the TaskSpace the teacher chooses tasks in (env.task_space, or "
            f"curriculum_envs.task_space_of(env)), got {type(space).__name__} {space!r}"
        )
    if isinstance(name, Teacher):
        if kwargs:
            raise TypeError(f"teacher_kwargs {sorted(kwargs)} given with a ready teacher instance")
        _check_same_tasks(name, space)
        return name
    if not isinstance(name, str):
        raise TypeError(f"teacher must be a name or a Teacher instance, got {name!r}")
    key = canonical_teacher_name(name)
    if key not in _REGISTRY:
        raise UnknownNameError(f"unknown teacher {name!r}; known teachers: {', '.join(teacher_names())}")
    cls = _REGISTRY[key]
    options = {**declared_teacher_defaults(space, cls.name), **kwargs}
    _check_settings(cls, options)
    return cls(space, **options)


def canonical_teacher_name(name: str) -> str:
    """A teacher name or alias, any case, ``-`` or ``_``, as the name it registered under."""
    key = name.strip().lower().replace("-", "_")
    return _ALIASES.get(key, key)


def declared_teacher_defaults(space: TaskSpace, teacher: str) -> dict[str, Any]:
    """The space's ``teacher_defaults`` for ``teacher``, whether declared under its name or an
    alias (``ic``, ``plr``): a file that says ``[teacher_defaults.ic]`` means the incremental
    curriculum. A key that names no known teacher is never used, which the user hears about."""
    declared = space.teacher_defaults
    unknown = sorted(key for key in declared if canonical_teacher_name(key) not in _REGISTRY)
    if unknown:
        warnings.warn(
            f"task space {space.name!r} declares teacher_defaults for {unknown}, which name no known teacher "
            f"(known: {', '.join(teacher_names())}); those settings are never used",
            stacklevel=3,
        )
    keys = [key for key in declared if canonical_teacher_name(key) == teacher]
    if len(keys) > 1:
        raise ValueError(f"task space {space.name!r} declares teacher_defaults for {teacher!r} twice, under {keys}")
    return dict(declared[keys[0]]) if keys else {}


def _check_same_tasks(teacher: Teacher, space: TaskSpace) -> None:
    """A ready teacher must hand out tasks of this space: the same axes (names, kinds, bounds,
    steps) and target. Otherwise it fails only when it first reaches a task outside the env's
    bounds, which for a curriculum that starts easy can be hours into a run."""
    own = getattr(teacher, "space", None)
    if not isinstance(own, TaskSpace):
        return
    theirs, mine = own.to_dict(), space.to_dict()
    if _axes_summary(theirs) == _axes_summary(mine) and theirs.get("target") == mine.get("target"):
        return
    keep = ("name", "axes", "target")
    difference = _space_difference(
        {k: theirs[k] for k in keep if k in theirs},
        {k: mine[k] for k in keep if k in mine},
        "the teacher's",
        "the env's",
    )
    raise ValueError(
        f"teacher {teacher.name!r} was built for another task space than this env's ({difference}); "
        f"build it with the env's space, make_teacher({teacher.name!r}, env.task_space), or pass teacher={teacher.name!r} by name"
    )


def _check_settings(cls: type[Teacher], options: Mapping[str, Any]) -> None:
    """Name a misspelt teacher setting and list the right ones, before the constructor's bare
    TypeError (which gymnasium.make re-raises inside a long message) can."""
    parameters = inspect.signature(cls.__init__).parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters):
        return  # the teacher takes any keyword: it checks them itself
    known = sorted(
        p.name
        for p in parameters
        if p.name not in ("self", "space")
        and p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    )
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise UnknownSettingError(
            f"teacher {cls.name!r} has no setting(s) {', '.join(map(repr, unknown))}; its settings are: {', '.join(known)}"
        )
