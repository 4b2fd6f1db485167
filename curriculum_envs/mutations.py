"""Level editing in θ-space for ACCEL, and how a domain declares its own editor.

* :func:`step_mutation` — the generic operator: ± one ``axis.step`` on randomly chosen axes,
  clipped to the bounds (integer axes stay whole).
* :func:`register_mutation`, :func:`register_level_generator` — give a Python operator a name
  that task spaces and configs may use.
* :func:`resolve_mutation` — an ACCEL ``mutation=`` setting → a callable returning
  (θ', level seed or None), plus the name recorded in checkpoints.
* :func:`resolve_level_generator` — an ACCEL ``new_levels=`` setting → a callable rng → θ.

Data never runs code: a task space's ``teacher_defaults`` or a config file names operators
only by the names registered here — ``mutation``: ``"step"`` and ``"bipedal"``
(:func:`curriculum_envs.bipedal.mutate`, ACCEL's own per-parameter edit sizes); ``new_levels``:
``"easiest"``, ``"uniform"`` and ``"bipedal"`` (:func:`curriculum_envs.bipedal.sample_easy`).
An import path such as ``"package.module:function"`` is refused, not imported. A user's own
operator is a Python callable: passed in code (``ACCEL(space, mutation=my_mutate)``), or
registered in code (``register_mutation("mine", my_mutate)``) so that data may name it.
Domains that declare nothing get :func:`step_mutation` and the easiest task θ_e. Resolved
operators are picklable when the callables behind them are (an ACCEL teacher can be pickled).

Example:
    >>> from curriculum_envs.spaces import Axis, TaskSpace
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int"), Axis("speed", 0.0, 1.0, step=0.25)])
    >>> child = step_mutation(space, [1, 0.5], np.random.default_rng(0), n_edits=1)
    >>> space.contains(child), int(np.count_nonzero(child != [1, 0.5])) <= 1
    (True, True)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from curriculum_envs.errors import InvalidTaskError
from curriculum_envs.spaces import TaskLike, TaskSpace

__all__ = [
    "step_mutation",
    "register_mutation",
    "register_level_generator",
    "mutation_names",
    "level_generator_names",
    "resolve_mutation",
    "resolve_level_generator",
    "probe",
    "MutationFn",
    "TaskSampler",
]

MutationFn = Callable[[np.ndarray, np.random.Generator, int], tuple[np.ndarray, int | None]]
"""A resolved operator: (θ, rng, n_edits) → (θ' in the space, level seed or None for a fresh one)."""

TaskSampler = Callable[[np.random.Generator], np.ndarray]
"""A resolved new-level source: rng → θ in the space."""


def _check_edits(n_edits: Any) -> int:
    if isinstance(n_edits, bool) or not isinstance(n_edits, (int, np.integer)) or n_edits < 0:
        raise ValueError(f"n_edits must be a non-negative integer, got {n_edits!r}")
    return int(n_edits)


def step_mutation(space: TaskSpace, theta: TaskLike, rng: np.random.Generator, n_edits: int = 3) -> np.ndarray:
    """``n_edits`` random edits of θ: each moves one axis by ± its ``step``, then clips.

    Each edit picks an axis uniformly among the axes of non-zero extent (a fixed axis cannot
    change) and a direction uniformly in {−1, +1}; the same axis may be picked twice, so at most
    ``n_edits`` axes change. The result is clipped into the bounds; integer axes have whole steps
    and bounds, so they stay whole (the final ``space.discretize`` is a safety net).

    Returns θ' as a float64 array, a valid task of ``space``.
    """
    edits = _check_edits(n_edits)
    child = space.validate(theta).copy()
    free = np.flatnonzero(space.high > space.low)
    if free.size == 0:
        return child
    steps, low, high = space.steps, space.low, space.high
    for _ in range(edits):
        axis = int(free[rng.integers(free.size)])
        direction = 1.0 if rng.random() < 0.5 else -1.0
        child[axis] = min(max(child[axis] + direction * steps[axis], low[axis]), high[axis])
    return space.discretize(child)


def _bipedal_mutate() -> Callable[..., Any]:
    from curriculum_envs.bipedal import mutate

    return mutate


def _bipedal_sample_easy() -> Callable[..., Any]:
    from curriculum_envs.bipedal import sample_easy

    return sample_easy


class _Given:
    """A registered callable, looked up like the built-in domain operators."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.fn = fn

    def __call__(self) -> Callable[..., Any]:
        return self.fn


# name → a function returning the operator (domain modules are imported only when named)
_MUTATIONS: dict[str, Callable[[], Callable[..., Any]]] = {"bipedal": _bipedal_mutate}
_LEVEL_GENERATORS: dict[str, Callable[[], Callable[..., Any]]] = {"bipedal": _bipedal_sample_easy}
_BUILT_IN_MUTATIONS = ("step",)
_BUILT_IN_GENERATORS = ("easiest", "uniform")


def _register(
    table: dict[str, Callable[[], Callable[..., Any]]], reserved: tuple[str, ...], kind: str, name: Any, fn: Any
) -> None:
    if not isinstance(name, str) or not name or ":" in name:
        raise ValueError(f"{kind} name must be a non-empty string without ':', got {name!r}")
    if not callable(fn):
        raise TypeError(f"{kind} {name!r} must be callable, got {fn!r}")
    if name in reserved or name in ("bipedal",):
        raise ValueError(f"{kind} name {name!r} is built in; choose another name")
    table[name] = _Given(fn)


def register_mutation(name: str, fn: Callable[..., Any]) -> None:
    """Let task spaces and configs name ``fn(theta, rng, n_edits) -> θ' | (θ', level_seed)``
    as ACCEL's ``mutation``. Registering is code: it is how a user opts in to running it."""
    _register(_MUTATIONS, _BUILT_IN_MUTATIONS, "mutation", name, fn)


def register_level_generator(name: str, fn: Callable[..., Any]) -> None:
    """Let task spaces and configs name ``fn(rng) -> θ`` as ACCEL's ``new_levels``."""
    _register(_LEVEL_GENERATORS, _BUILT_IN_GENERATORS, "new_levels", name, fn)


def mutation_names() -> list[str]:
    """The names a ``mutation`` setting may take."""
    return [*_BUILT_IN_MUTATIONS, *sorted(_MUTATIONS)]


def level_generator_names() -> list[str]:
    """The names a ``new_levels`` setting may take."""
    return [*_BUILT_IN_GENERATORS, *sorted(_LEVEL_GENERATORS)]


def _named(
    setting: str, spec: Any, table: dict[str, Callable[[], Callable[..., Any]]], names: list[str], register: str
) -> Callable[..., Any]:
    """The operator a setting names, or the callable given; anything else is an error naming the choices."""
    if callable(spec):
        return spec
    choices = ", ".join(repr(n) for n in names)
    if isinstance(spec, str) and spec in table:
        return table[spec]()
    if isinstance(spec, str) and ":" in spec:
        raise ValueError(
            f"{setting} {spec!r} looks like an import path: task spaces and config files never import code. "
            f"Use one of {choices}, pass your operator as a Python callable ({setting}=my_function), or register "
            f"it in code with curriculum_envs.mutations.{register}(name, my_function) and use that name"
        )
    raise ValueError(f"{setting} must be one of {choices} or a Python callable, got {spec!r}")


def probe(fn: Callable[..., Any], what: str, theta: np.ndarray | None = None) -> None:
    """Call a resolved operator once, on θ_e and a private generator, so that one written for
    another space fails when the teacher is made, not hours into a run at its first edit."""
    rng = np.random.default_rng(0)  # private: the teacher's own stream is not touched
    try:
        fn(theta, rng, 1) if theta is not None else fn(rng)
    except Exception as exc:  # noqa: BLE001 (any failure of user code is reported the same way)
        raise ValueError(f"{what} does not work on this task space: {type(exc).__name__}: {exc}") from None


def _callable_name(fn: Callable[..., Any]) -> str:
    module = getattr(fn, "__module__", None)
    qualname = getattr(fn, "__qualname__", None)
    return f"{module}:{qualname}" if module and qualname else repr(fn)


def resolve_mutation(space: TaskSpace, spec: str | Callable[..., Any] | None) -> tuple[MutationFn, str]:
    """An ACCEL ``mutation=`` setting → (operator, name for checkpoints).

    ``spec`` is ``None`` or ``"step"`` (:func:`step_mutation` on ``space``), another name of
    :func:`mutation_names`, or a callable; a domain operator is called as
    ``fn(theta, rng, n_edits)`` and may return θ' or (θ', level seed). The resolved operator
    checks that θ' is a task of ``space`` (integer axes are rounded, as everywhere).
    """
    if spec is None or spec == "step":
        return _StepMutation(space), "step"
    fn = _named("mutation", spec, _MUTATIONS, mutation_names(), "register_mutation")
    name = spec if isinstance(spec, str) else _callable_name(fn)
    return _CheckedMutation(space, fn, name), name


class _StepMutation:
    """:func:`step_mutation` on one space, as a picklable operator (a lambda is not)."""

    def __init__(self, space: TaskSpace) -> None:
        self.space = space

    def __call__(self, theta: np.ndarray, rng: np.random.Generator, n_edits: int) -> tuple[np.ndarray, None]:
        return step_mutation(self.space, theta, rng, n_edits), None


class _CheckedMutation:
    """A domain operator whose θ' is checked to be a task of the space."""

    def __init__(self, space: TaskSpace, fn: Callable[..., Any], name: str) -> None:
        self.space, self.fn, self.name = space, fn, name

    def __call__(self, theta: np.ndarray, rng: np.random.Generator, n_edits: int) -> tuple[np.ndarray, int | None]:
        result = self.fn(np.asarray(theta, dtype=np.float64).copy(), rng, int(n_edits))
        seed = None
        if isinstance(result, tuple):
            if len(result) != 2:
                raise ValueError(f"mutation {self.name} must return θ' or (θ', level_seed), got {result!r}")
            result, seed = result
            seed = None if seed is None else int(seed)
        child = np.asarray(result, dtype=np.float64).reshape(-1)
        try:
            return self.space.validate(self.space.discretize(child)), seed
        except InvalidTaskError as exc:
            raise InvalidTaskError(f"mutation {self.name} returned an invalid task: {exc}") from None


def resolve_level_generator(space: TaskSpace, spec: str | Callable[..., Any] | None) -> tuple[TaskSampler, str]:
    """An ACCEL ``new_levels=`` setting → (generator rng → θ, name for checkpoints).

    ``"easiest"`` (or None): θ_e, the analogue of ACCEL's empty rooms; ``"uniform"``: domain
    randomization over Θ; another name of :func:`level_generator_names` (``"bipedal"``:
    :func:`curriculum_envs.bipedal.sample_easy`) or a callable ``fn(rng) -> θ``.
    """
    if spec is None or spec == "easiest":
        return _Easiest(space), "easiest"
    if spec == "uniform":
        return _Uniform(space), "uniform"
    fn = _named("new_levels", spec, _LEVEL_GENERATORS, level_generator_names(), "register_level_generator")
    name = spec if isinstance(spec, str) else _callable_name(fn)
    return _CheckedGenerator(space, fn, name), name


class _Easiest:
    def __init__(self, space: TaskSpace) -> None:
        self.space = space

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        return self.space.easiest.copy()


class _Uniform:
    def __init__(self, space: TaskSpace) -> None:
        self.space = space

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        return self.space.sample(rng)


class _CheckedGenerator:
    """A domain generator whose θ is checked to be a task of the space."""

    def __init__(self, space: TaskSpace, fn: Callable[..., Any], name: str) -> None:
        self.space, self.fn, self.name = space, fn, name

    def __call__(self, rng: np.random.Generator) -> np.ndarray:
        theta = np.asarray(self.fn(rng), dtype=np.float64).reshape(-1)
        try:
            return self.space.validate(self.space.discretize(theta))
        except InvalidTaskError as exc:
            raise InvalidTaskError(f"new-level generator {self.name} returned an invalid task: {exc}") from None
