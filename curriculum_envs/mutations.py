"""Level editing in θ-space for ACCEL, and how a domain declares its own editor.

* :func:`step_mutation` — the generic operator: ± one ``axis.step`` on randomly chosen axes,
  clipped to the bounds (integer axes stay whole).
* :func:`load_callable` — ``"package.module:name"`` → the object, so operators stay
  JSON-configurable.
* :func:`resolve_mutation` — an ACCEL ``mutation=`` setting → a callable returning
  (θ', level seed or None), plus the name recorded in checkpoints.
* :func:`resolve_level_generator` — an ACCEL ``new_levels=`` setting → a callable rng → θ.

A domain whose levels need another editor declares it beside its task space, as data: the
space's ``teacher_defaults["accel"]["mutation"]`` names an importable operator
``mutate(theta, rng, n_edits) -> θ' | (θ', level_seed)`` (BipedalWalker:
``"curriculum_envs.bipedal:mutate"``, ACCEL's own per-parameter edit sizes), and
``teacher_defaults["accel"]["new_levels"]`` its easy-level generator ``sample_easy(rng) -> θ``.
Domains that declare nothing get :func:`step_mutation` and the easiest task θ_e.

Example:
    >>> from curriculum_envs.spaces import Axis, TaskSpace
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int"), Axis("speed", 0.0, 1.0, step=0.25)])
    >>> child = step_mutation(space, [1, 0.5], np.random.default_rng(0), n_edits=1)
    >>> space.contains(child), int(np.count_nonzero(child != [1, 0.5])) <= 1
    (True, True)
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np

from curriculum_envs.errors import InvalidTaskError, UnknownNameError
from curriculum_envs.spaces import TaskLike, TaskSpace

__all__ = [
    "step_mutation",
    "load_callable",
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


def load_callable(path: str) -> Callable[..., Any]:
    """Import ``"package.module:attribute"`` (``attribute`` may be dotted) and return it."""
    if not isinstance(path, str) or path.count(":") != 1:
        raise ValueError(f"expected an import path 'package.module:function', got {path!r}")
    module_name, attribute = path.split(":")
    if not module_name or not attribute:
        raise ValueError(f"expected an import path 'package.module:function', got {path!r}")
    try:
        target: Any = importlib.import_module(module_name)
    except ImportError as exc:
        raise UnknownNameError(f"cannot import {module_name!r} for {path!r}: {exc}") from None
    for part in attribute.split("."):
        if not hasattr(target, part):
            raise UnknownNameError(f"{path!r}: {module_name!r} has no attribute {attribute!r}")
        target = getattr(target, part)
    if not callable(target):
        raise TypeError(f"{path!r} is not callable: {target!r}")
    return target


def _check_choice(setting: str, spec: Any, names: str) -> None:
    """A text that is no import path is a misspelt built-in name: say which names there are."""
    if isinstance(spec, str) and ":" not in spec:
        raise ValueError(f"{setting} must be {names}, an import path 'package.module:function' or a callable, got {spec!r}")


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

    ``spec`` is ``None`` or ``"step"`` (:func:`step_mutation` on ``space``), an import path
    ``"package.module:function"``, or a callable; a domain operator is called as
    ``fn(theta, rng, n_edits)`` and may return θ' or (θ', level seed). The resolved operator
    checks that θ' is a task of ``space`` (integer axes are rounded, as everywhere).
    """
    if spec is None or spec == "step":
        return (lambda theta, rng, n_edits: (step_mutation(space, theta, rng, n_edits), None)), "step"
    _check_choice("mutation", spec, "'step'")
    fn = load_callable(spec) if isinstance(spec, str) else spec
    if not callable(fn):
        raise TypeError(f"mutation must be 'step', an import path or a callable, got {spec!r}")
    name = spec if isinstance(spec, str) else _callable_name(fn)

    def mutate(theta: np.ndarray, rng: np.random.Generator, n_edits: int) -> tuple[np.ndarray, int | None]:
        result = fn(np.asarray(theta, dtype=np.float64).copy(), rng, int(n_edits))
        seed = None
        if isinstance(result, tuple):
            if len(result) != 2:
                raise ValueError(f"mutation {name} must return θ' or (θ', level_seed), got {result!r}")
            result, seed = result
            seed = None if seed is None else int(seed)
        child = np.asarray(result, dtype=np.float64).reshape(-1)
        try:
            return space.validate(space.discretize(child)), seed
        except InvalidTaskError as exc:
            raise InvalidTaskError(f"mutation {name} returned an invalid task: {exc}") from None

    return mutate, name


def resolve_level_generator(space: TaskSpace, spec: str | Callable[..., Any] | None) -> tuple[TaskSampler, str]:
    """An ACCEL ``new_levels=`` setting → (generator rng → θ, name for checkpoints).

    ``"easiest"`` (or None): θ_e, the analogue of ACCEL's empty rooms; ``"uniform"``: domain
    randomization over Θ; an import path or callable ``fn(rng) -> θ`` (BipedalWalker:
    ``"curriculum_envs.bipedal:sample_easy"``).
    """
    if spec is None or spec == "easiest":
        return (lambda rng: space.easiest.copy()), "easiest"
    if spec == "uniform":
        return (lambda rng: space.sample(rng)), "uniform"
    _check_choice("new_levels", spec, "'easiest', 'uniform'")
    fn = load_callable(spec) if isinstance(spec, str) else spec
    if not callable(fn):
        raise TypeError(f"new_levels must be 'easiest', 'uniform', an import path or a callable, got {spec!r}")
    name = spec if isinstance(spec, str) else _callable_name(fn)

    def generate(rng: np.random.Generator) -> np.ndarray:
        theta = np.asarray(fn(rng), dtype=np.float64).reshape(-1)
        try:
            return space.validate(space.discretize(theta))
        except InvalidTaskError as exc:
            raise InvalidTaskError(f"new-level generator {name} returned an invalid task: {exc}") from None

    return generate, name
