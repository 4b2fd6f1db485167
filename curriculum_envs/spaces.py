"""Declarative task spaces Θ: named, difficulty-ordered axes and the tasks θ that live in them.

* :class:`Axis` — one disentangled factor of variation (integer or continuous, larger = harder).
* :class:`TaskSpace` — the product of axes, with the easiest task θ_e, the target θ_t, the solved
  threshold R_S and per-teacher defaults declared beside it.

A task space is data, not code: it round-trips through :meth:`TaskSpace.to_dict` /
:meth:`TaskSpace.from_dict` and can be read from a TOML, YAML or JSON file with
:meth:`TaskSpace.from_file`.

Example:
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int", description="number of rooms")],
    ...                   solved_threshold=0.7)
    >>> space.easiest, space.target_task
    (array([1.]), array([4.]))
    >>> space.validate({"rooms": 3})
    array([3.])
    >>> space.contains([5])
    False
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from curriculum_envs.errors import InvalidTaskError, TaskSpaceError

__all__ = ["Axis", "TaskSpace", "TaskLike", "AXIS_KINDS"]

TaskLike = Sequence[float] | np.ndarray | Mapping[str, float]
"""What users may pass as a task: an array, a list, or an ``{axis_name: value}`` mapping."""

AxisKind = Literal["int", "float"]
AXIS_KINDS: dict[str, AxisKind] = {
    "int": "int",
    "integer": "int",
    "discrete": "int",
    "float": "float",
    "continuous": "float",
    "real": "float",
}
"""Accepted spellings of an axis type, mapped to the two kinds that exist."""


def _finite_number(value: Any, what: str) -> float:
    """Return ``value`` as a float, or raise a TaskSpaceError naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TaskSpaceError(f"{what} must be a number, got {value!r} ({type(value).__name__})")
    try:
        number = float(value)
    except OverflowError:  # an integer of hundreds of digits
        raise TaskSpaceError(
            f"{what} must be a number of magnitude ≤ {BOUND_LIMIT:g}, got an integer of "
            f"{len(str(abs(int(value))))} digits"
        ) from None
    if not math.isfinite(number):
        raise TaskSpaceError(f"{what} must be finite, got {value!r}")
    if abs(number) > BOUND_LIMIT:
        raise TaskSpaceError(
            f"{what} must have a magnitude ≤ {BOUND_LIMIT:g} (so that high − low stays finite), got {value!r}"
        )
    return number


BOUND_LIMIT = 1e300
"""The largest magnitude of an axis bound or step: beyond it ``high − low`` (and so ``sample``)
overflows to inf."""

INT_BOUND_LIMIT = 2**53
"""The largest magnitude of an integer axis's bounds: every whole number up to it is exact in
float64 (tasks are float64 arrays), and ``high + 1`` fits numpy's int64 draws."""


@dataclass(frozen=True)
class Axis:
    """One axis of a task space, ordered by difficulty: ``low`` is easiest, ``high`` hardest.

    Args:
        name: identifier used in dict tasks, logs and plots.
        low: easiest value (θ_e on this axis).
        high: hardest value (θ_t on this axis unless the space declares another target).
        kind: ``"int"`` (values are whole numbers) or ``"float"``; ``"integer"``/``"continuous"``
            are accepted spellings.
        step: the increment the incremental curriculum (Algorithm 3's Δ_θ) and ACCEL's edits use
            on this axis. Default: 1 on an integer axis; a tenth of the extent on a float axis
            (1 on a fixed one), so a short continuous axis gets a staircase of ten stages rather
            than one jump past its bound.
        description: one line for humans.
    """

    name: str
    low: float
    high: float
    kind: AxisKind = "float"
    step: float | None = None
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise TaskSpaceError(f"axis name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise TaskSpaceError(f"axis {self.name!r}: description must be text, got {self.description!r}")
        kind = AXIS_KINDS.get(str(self.kind).lower()) if isinstance(self.kind, str) else None
        if kind is None:
            raise TaskSpaceError(
                f"axis {self.name!r}: unknown axis type {self.kind!r}; expected one of {sorted(AXIS_KINDS)}"
            )
        object.__setattr__(self, "kind", kind)
        low = _finite_number(self.low, f"axis {self.name!r}: low")
        high = _finite_number(self.high, f"axis {self.name!r}: high")
        if self.step is None:
            step = 1.0 if kind == "int" or high == low else (high - low) / 10.0
        else:
            step = _finite_number(self.step, f"axis {self.name!r}: step")
        if low > high:
            raise TaskSpaceError(f"axis {self.name!r}: low ({low:g}) must not exceed high ({high:g})")
        if step <= 0:
            raise TaskSpaceError(f"axis {self.name!r}: step must be positive, got {step:g}")
        if kind == "int":
            for label, value in (("low", low), ("high", high), ("step", step)):
                if value != round(value):
                    raise TaskSpaceError(
                        f"axis {self.name!r}: an integer axis needs a whole-number {label}, got {value:g}"
                    )
                if abs(value) > INT_BOUND_LIMIT:
                    raise TaskSpaceError(
                        f"axis {self.name!r}: an integer axis's {label} must lie within ±2**53 (exact in float64), "
                        f"got {value:g}"
                    )
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        object.__setattr__(self, "step", step)

    @property
    def is_integer(self) -> bool:
        """Whether the axis takes whole numbers only."""
        return self.kind == "int"

    @property
    def extent(self) -> float:
        """high − low: zero for an axis that is fixed in this space."""
        return self.high - self.low

    def to_dict(self) -> dict[str, Any]:
        """The axis as plain values (the inverse of :meth:`from_dict`)."""
        return {
            "name": self.name,
            "low": int(self.low) if self.is_integer else self.low,
            "high": int(self.high) if self.is_integer else self.high,
            "kind": self.kind,
            "step": int(self.step) if self.is_integer else self.step,
            "description": self.description,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Axis:
        """An axis from its declaration (one entry of a task space's ``axes``); an unknown key, a
        missing name or bound, or a bad value is a :class:`TaskSpaceError` naming the axis."""
        if not isinstance(data, Mapping):
            raise TaskSpaceError(f"an axis declaration must be a mapping, got {data!r}")
        known = {"name", "low", "high", "kind", "type", "step", "description"}
        unknown = set(data) - known
        if unknown:
            raise TaskSpaceError(
                f"axis {data.get('name', '?')!r}: unknown keys {sorted(unknown)}; expected some of {sorted(known)}"
            )
        for key in ("name", "low", "high"):
            if key not in data:
                raise TaskSpaceError(f"axis declaration {dict(data)!r} is missing {key!r}")
        kind = data.get("kind", data.get("type", "float"))
        return cls(
            name=data["name"],
            low=data["low"],
            high=data["high"],
            kind=kind,
            step=data.get("step"),
            description=data.get("description", ""),
        )


def _holds_a_bool(values: Any) -> bool:
    """Whether a task's values are (or hold) booleans: numpy would read True as 1.0."""
    if isinstance(values, np.ndarray):
        return values.dtype == np.bool_
    if isinstance(values, (bool, np.bool_)):
        return True
    if isinstance(values, (list, tuple)):
        return any(isinstance(v, (bool, np.bool_)) for v in values)
    return False


def _holds_text(values: Any) -> bool:
    """Whether a task's values are (or hold) strings."""
    if isinstance(values, np.ndarray):
        return values.dtype.kind in "USO" and any(isinstance(v, (str, bytes)) for v in values.ravel())
    if isinstance(values, (list, tuple)):
        return any(isinstance(v, (str, bytes, np.str_)) for v in values)
    return isinstance(values, (str, bytes, np.str_))


def _unique_keys(pairs: list[tuple[Any, Any]]) -> dict[Any, Any]:
    """``json.loads``'s ``object_pairs_hook``: a key given twice is an error, not the last one kept."""
    counts = Counter(key for key, _ in pairs)
    repeated = sorted(str(k) for k, c in counts.items() if c > 1)
    if repeated:
        raise TaskSpaceError(f"keys given more than once: {repeated}")
    return dict(pairs)


def _yaml_load_unique(text: str) -> Any:
    """``yaml.safe_load`` that refuses a mapping key given twice (PyYAML keeps the last one)."""
    import yaml

    class UniqueKeyLoader(yaml.SafeLoader):
        pass

    def construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
        keys = [loader.construct_object(key, deep=deep) for key, _ in node.value]
        counts = Counter(k for k in keys if isinstance(k, (str, int, float, bool)) or k is None)
        repeated = sorted(str(k) for k, c in counts.items() if c > 1)
        if repeated:
            raise TaskSpaceError(f"keys given more than once: {repeated}")
        return loader.construct_mapping(node, deep=deep)

    UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, construct_mapping)
    return yaml.load(text, Loader=UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass


@dataclass(frozen=True)
class TaskSpace:
    """The task-parameter space Θ of a domain: disentangled axes, each ordered by difficulty.

    Args:
        axes: the axes, in the order tasks list their values.
        target: the target task θ_t; defaults to every axis's ``high``.
        solved_threshold: R_S, the return at which a task counts as solved (ends training when the
            target reaches it).
        train_solved_threshold: an optional separate R_S used by teachers on training tasks, as the
            paper's "CURATE R_S=0.3" on MultiRoom; defaults to ``solved_threshold``.
        name: a label for logs.
        teacher_defaults: per-teacher keyword defaults declared by the domain, e.g.
            ``{"curate": {"samples_per_round": 8}}`` (Table 2's per-domain values).
    """

    axes: tuple[Axis, ...]
    target: tuple[float, ...] | None = None
    solved_threshold: float | None = None
    train_solved_threshold: float | None = None
    name: str = ""
    teacher_defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if isinstance(self.axes, Axis):
            raise TaskSpaceError(f"axes must be a list of Axis, got one Axis: write TaskSpace([{self.axes!r}])")
        axes = tuple(self.axes) if isinstance(self.axes, Iterable) else None
        if not axes:
            raise TaskSpaceError(f"a task space needs at least one axis, got {self.axes!r}")
        if not isinstance(self.name, str):
            raise TaskSpaceError(f"a task space's name must be text, got {self.name!r}")
        for axis in axes:
            if not isinstance(axis, Axis):
                raise TaskSpaceError(f"axes must be Axis instances, got {axis!r}")
        counts = Counter(axis.name for axis in axes)  # one pass: 100k axes are checked at once
        duplicates = sorted(n for n, c in counts.items() if c > 1)
        if duplicates:
            raise TaskSpaceError(f"axis names must be unique; repeated: {duplicates}")
        object.__setattr__(self, "axes", axes)
        for label in ("solved_threshold", "train_solved_threshold"):
            value = getattr(self, label)
            if value is not None:
                object.__setattr__(self, label, _finite_number(value, label))
        if self.target is not None:
            target = self._validate_array(self._as_array(self.target, what="target"), what="target")
            object.__setattr__(self, "target", tuple(float(v) for v in target))
        if not isinstance(self.teacher_defaults, Mapping):
            raise TaskSpaceError(f"teacher_defaults must be a mapping, got {self.teacher_defaults!r}")
        for teacher, settings in self.teacher_defaults.items():
            if not isinstance(settings, Mapping):
                raise TaskSpaceError(
                    f"teacher_defaults[{teacher!r}] must be a mapping of that teacher's settings, got {settings!r}"
                )
        object.__setattr__(self, "teacher_defaults", {str(k): dict(v) for k, v in self.teacher_defaults.items()})
        # Read-only arrays of the bounds, built once: clip/discretize run on every task draw.
        for attribute, values, dtype in (
            ("_low", [axis.low for axis in axes], np.float64),
            ("_high", [axis.high for axis in axes], np.float64),
            ("_integer", [axis.is_integer for axis in axes], bool),
        ):
            array = np.array(values, dtype=dtype)
            array.flags.writeable = False
            object.__setattr__(self, attribute, array)
        # (low, high, integer) per axis as Python values, for holds(): teachers check every episode
        object.__setattr__(self, "_bounds", tuple((a.low, a.high, a.is_integer) for a in axes))

    # ------------------------------------------------------------------ views
    @property
    def dim(self) -> int:
        """Number of axes."""
        return len(self.axes)

    @property
    def names(self) -> tuple[str, ...]:
        """The axis names, in order."""
        return tuple(axis.name for axis in self.axes)

    @property
    def low(self) -> np.ndarray:
        """Lower bounds per axis (a copy): θ_e."""
        return self._low.copy()

    @property
    def high(self) -> np.ndarray:
        """Upper bounds per axis (a copy)."""
        return self._high.copy()

    @property
    def steps(self) -> np.ndarray:
        """Each axis's step Δθ."""
        return np.array([axis.step for axis in self.axes], dtype=np.float64)

    @property
    def integer_mask(self) -> np.ndarray:
        """True on integer axes (a copy)."""
        return self._integer.copy()

    @property
    def easiest(self) -> np.ndarray:
        """θ_e = min(Θ), the easiest task."""
        return self.low

    @property
    def hardest(self) -> np.ndarray:
        """Every axis at its high bound."""
        return self.high

    @property
    def target_task(self) -> np.ndarray:
        """θ_t, the target task (declared, or max(Θ))."""
        return self.high if self.target is None else np.array(self.target, dtype=np.float64)

    # ``target`` is the declaration (None: the hardest task); ``target_task`` is the task itself
    theta_e = easiest

    @property
    def effective_train_threshold(self) -> float | None:
        """The R_S teachers use on training tasks."""
        return self.solved_threshold if self.train_solved_threshold is None else self.train_solved_threshold

    def axis(self, name: str) -> Axis:
        """The axis called ``name``; an unknown name raises InvalidTaskError listing the axes."""
        for axis in self.axes:
            if axis.name == name:
                return axis
        raise InvalidTaskError(f"unknown axis {name!r}; this space has {list(self.names)}")

    # ------------------------------------------------------------ validation
    def _as_array(self, task: Any, *, what: str = "task") -> np.ndarray:
        if isinstance(task, Mapping):
            unknown = sorted(set(map(str, task)) - set(self.names))
            missing = [n for n in self.names if n not in task]
            if unknown or missing:
                problems = ([f"unknown axes {unknown}"] if unknown else []) + (
                    [f"missing axes {missing}"] if missing else []
                )
                raise InvalidTaskError(
                    f"{what} {dict(task)!r}: {', '.join(problems)}; expected exactly {list(self.names)}"
                )
            values = [task[n] for n in self.names]
        elif task is None or isinstance(task, (str, bytes)):
            raise InvalidTaskError(
                f"{what} must be an array, list or dict of numbers for axes {list(self.names)}, got {task!r}"
            )
        else:
            values = task
        if _holds_a_bool(values):  # True would silently become 1.0
            raise InvalidTaskError(f"{what} {task!r} holds a boolean; expected numbers for axes {list(self.names)}")
        if _holds_text(values):  # numpy reads "3" as 3.0
            raise InvalidTaskError(f"{what} {task!r} holds text; expected numbers for axes {list(self.names)}")
        try:
            array = np.asarray(values, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InvalidTaskError(f"{what} {task!r} is not numeric: {exc}") from None
        if array.ndim == 0:
            array = array.reshape(1)
        if array.ndim != 1 or array.shape[0] != self.dim:
            raise InvalidTaskError(
                f"{what} {task!r} has shape {array.shape}; expected {self.dim} values for axes {list(self.names)}"
            )
        return array

    def _validate_array(self, array: np.ndarray, *, what: str = "task") -> np.ndarray:
        for value, axis in zip(array, self.axes):
            if not math.isfinite(value):
                raise InvalidTaskError(f"{what}: axis {axis.name!r} got {float(value)}; expected a finite number")
            if value < axis.low or value > axis.high:
                raise InvalidTaskError(
                    f"{what}: axis {axis.name!r} got {value:g}, outside its bounds [{axis.low:g}, {axis.high:g}]"
                )
            if axis.is_integer and value != round(value):
                raise InvalidTaskError(
                    f"{what}: axis {axis.name!r} is an integer axis and got {value:g}; expected a whole number"
                )
        return array

    def validate(self, task: TaskLike) -> np.ndarray:
        """Return ``task`` as a float64 array of shape (dim,), or raise :class:`InvalidTaskError`.

        The error names the offending axis and value: wrong length, NaN, out of bounds, or a
        fractional value on an integer axis.
        """
        return self._validate_array(self._as_array(task))

    def holds(self, task: Any) -> bool:
        """Whether ``task`` already is what :meth:`validate` returns: a float64 array of shape
        (dim,), inside the bounds, whole on integer axes. No conversion and no error, about a
        microsecond: the check for values that are usually clean (teachers run it on every
        finished episode, then fall back to :meth:`validate` for the message)."""
        bounds = self._bounds
        if type(task) is not np.ndarray or task.dtype != np.float64 or task.shape != (len(bounds),):
            return False
        for value, (low, high, integer) in zip(task.tolist(), bounds):
            if not low <= value <= high or (integer and value != int(value)):  # NaN fails low <= value
                return False
        return True

    def contains(self, task: TaskLike) -> bool:
        """Whether ``task`` is a valid task of this space (:meth:`validate` would accept it)."""
        try:
            self.validate(task)
        except InvalidTaskError:
            return False
        return True

    __contains__ = contains

    # --------------------------------------------------------- manipulation
    def clip(self, task: TaskLike | np.ndarray) -> np.ndarray:
        """Clip a task (or a batch of shape (n, dim)) into the bounds; NaN is an error."""
        array = np.asarray(task if not isinstance(task, Mapping) else self._as_array(task), dtype=np.float64)
        if array.shape[-1:] != (self.dim,):
            raise InvalidTaskError(f"task of shape {array.shape} does not have {self.dim} values")
        if np.isnan(array).any():
            raise InvalidTaskError(f"cannot clip a task containing NaN: {array!r}")
        return np.minimum(np.maximum(array, self._low), self._high)

    def discretize(self, task: TaskLike | np.ndarray) -> np.ndarray:
        """Clip into the bounds and round integer axes: maps any real point to a playable task."""
        clipped = self.clip(task)
        return np.where(self._integer, np.round(clipped), clipped)

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Uniform tasks: continuous-uniform on float axes, discrete-uniform on integer axes.

        Returns shape (dim,) when ``n`` is None, else (n, dim).
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy Generator (numpy.random.default_rng(seed)), got {rng!r}")
        if n is not None and (isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0):
            raise ValueError(f"n must be None or a non-negative integer, got {n!r}")
        size = (1 if n is None else int(n), self.dim)
        uniform = rng.uniform(self.low, self.high, size=size)
        integers = rng.integers(self.low.astype(np.int64), self.high.astype(np.int64) + 1, size=size)
        samples = np.where(self.integer_mask, integers.astype(np.float64), uniform)
        return samples[0] if n is None else samples

    def normalize(self, task: TaskLike | np.ndarray) -> np.ndarray:
        """Map tasks to [0, 1] per axis (fixed axes map to 0)."""
        array = np.asarray(task if not isinstance(task, Mapping) else self._as_array(task), dtype=np.float64)
        extent = self.high - self.low
        safe = np.where(extent > 0, extent, 1.0)
        return np.where(extent > 0, (array - self.low) / safe, 0.0)

    def as_mapping(self, task: TaskLike) -> dict[str, float | int]:
        """``{axis_name: value}`` with ints on integer axes — the readable form for logs."""
        array = self.validate(task)
        return {axis.name: int(value) if axis.is_integer else float(value) for axis, value in zip(self.axes, array)}

    def uniform_gaussian(self, min_variance: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
        """The Gaussian N(μ, Σ) that best approximates the uniform distribution over Θ.

        "Best" is in the sense of KL(U‖N): for a Gaussian family the minimizer of KL(p‖N) matches
        p's first two moments, so the optimum is available in closed form and no numerical
        optimization is needed. μ is the centre (θ_e + θ_t)/2 of the box; Σ is diagonal because
        the axes of a uniform box are independent. A continuous axis of extent w has variance
        w²/12; an integer axis uniform over its n = w + 1 values has the discrete-uniform variance
        (n² − 1)/12. Fixed axes (w = 0) get ``min_variance`` so Σ stays positive definite.
        """
        extent = self.high - self.low
        variance = np.where(self.integer_mask, ((extent + 1.0) ** 2 - 1.0) / 12.0, extent**2 / 12.0)
        variance = np.maximum(variance, min_variance)
        return (self.low + self.high) / 2.0, np.diag(variance)

    def to_gymnasium_space(self):
        """A :class:`gymnasium.spaces.Box` over Θ (float32), to append a task to observations."""
        from gymnasium import spaces

        return spaces.Box(low=self.low.astype(np.float32), high=self.high.astype(np.float32), dtype=np.float32)

    # ------------------------------------------------------- serialization
    def to_dict(self) -> dict[str, Any]:
        """The declaration as plain values (the inverse of :meth:`from_dict`); round-trips exactly."""
        data: dict[str, Any] = {"name": self.name, "axes": [axis.to_dict() for axis in self.axes]}
        if self.target is not None:
            data["target"] = list(self.target)
        if self.solved_threshold is not None:
            data["solved_threshold"] = self.solved_threshold
        if self.train_solved_threshold is not None:
            data["train_solved_threshold"] = self.train_solved_threshold
        if self.teacher_defaults:
            data["teacher_defaults"] = {k: dict(v) for k, v in self.teacher_defaults.items()}
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TaskSpace:
        """Build a space from a plain mapping (as written by :meth:`to_dict` or read from a file).

        ``axes`` may be a list of axis mappings or a mapping ``{name: {low, high, ...}}``.
        """
        if not isinstance(data, Mapping):
            raise TaskSpaceError(f"a task-space declaration must be a mapping, got {type(data).__name__}")
        known = {"name", "axes", "target", "solved_threshold", "train_solved_threshold", "teacher_defaults"}
        unknown = set(data) - known
        if unknown:
            raise TaskSpaceError(f"unknown task-space keys {sorted(unknown)}; expected some of {sorted(known)}")
        raw_axes = data.get("axes")
        if isinstance(raw_axes, Mapping):
            for name, spec in raw_axes.items():
                if not isinstance(spec, Mapping):
                    raise TaskSpaceError(
                        f"axis {name!r}: expected a mapping of its low, high, kind, ..., got {spec!r} "
                        "('axes' is either a mapping {name: {low, high, ...}} or a list of axis mappings)"
                    )
                if "name" in spec and spec["name"] != name:
                    raise TaskSpaceError(f"axis {name!r} declares another name, {spec['name']!r}; give it once")
            raw_axes = [{"name": name, **dict(spec)} for name, spec in raw_axes.items()]
        if not isinstance(raw_axes, list) or not raw_axes:
            raise TaskSpaceError(f"'axes' must be a non-empty list or mapping of axes, got {raw_axes!r}")
        target = data.get("target")  # a list, a {name: value} mapping or a number: checked as a task
        return cls(
            axes=tuple(Axis.from_dict(a) for a in raw_axes),
            target=tuple(target) if isinstance(target, list) else target,
            solved_threshold=data.get("solved_threshold"),
            train_solved_threshold=data.get("train_solved_threshold"),
            name=data.get("name", ""),
            teacher_defaults=data.get("teacher_defaults", {}),
        )

    @classmethod
    def from_file(cls, path: str | Path) -> TaskSpace:
        """Read a declaration from ``.toml``, ``.yaml``/``.yml`` or ``.json``."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise TaskSpaceError(f"{path}: a task-space declaration must be UTF-8 text ({exc})") from None
        suffix = path.suffix.lower()
        try:
            if suffix == ".toml":
                import tomllib

                data = tomllib.loads(text)
            elif suffix in (".yaml", ".yml"):
                data = _yaml_load_unique(text)
            elif suffix == ".json":
                data = json.loads(text, object_pairs_hook=_unique_keys)
            else:
                raise TaskSpaceError(f"{path}: unknown declaration format {suffix!r}; use .toml, .yaml or .json")
        except TaskSpaceError as exc:  # a repeated key (the format's own errors name the file below)
            if "keys given more than once" in str(exc):
                raise TaskSpaceError(f"{path}: {exc}") from None
            raise
        except Exception as exc:  # parse errors of three libraries, reported uniformly
            raise TaskSpaceError(f"{path}: cannot parse task-space declaration: {exc}") from None
        try:
            return cls.from_dict(data)
        except (TaskSpaceError, InvalidTaskError) as exc:  # say which file the problem is in
            raise type(exc)(f"{path}: {exc}") from None

    def describe(self) -> str:
        """One line per axis, for logs and the README."""
        lines = [f"TaskSpace {self.name or '(unnamed)'}: {self.dim} axes, R_S={self.solved_threshold}"]
        for axis, target in zip(self.axes, self.target_task):
            lines.append(
                f"  {axis.name:<18} {axis.kind:<5} [{axis.low:g}, {axis.high:g}] step {axis.step:g}"
                f" target {target:g}  {axis.description}"
            )
        return "\n".join(lines)
