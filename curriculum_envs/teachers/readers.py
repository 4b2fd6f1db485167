"""Typed reads of teacher settings and saved states, each error naming the owner, the entry and the value.

Settings (``teacher_kwargs``, task-space ``teacher_defaults``, config files) and checkpoints are
data a person may edit: a plain ``int(value)`` or ``np.asarray(value)`` fails with Python's words
(``'int' object is not iterable``, ``OverflowError``) that name neither the file nor the entry,
and accepts values no run could have written (a NaN clip range, a mean of 1e30).

* :class:`SettingReader` — settings: a :class:`ValueError` ``"curate: rounds must be …, got …"``.
* :class:`StateReader` — saved states: a :class:`~curriculum_envs.errors.CheckpointError`
  ``"curate: state entry 'mean' …"``, raised before anything is changed.

Numbers read from a state are finite and at most :data:`MAGNITUDE_LIMIT` in size: a larger one
comes from no run (returns, frames and θ are far smaller) and would overflow the maths it feeds.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from curriculum_envs.errors import CheckpointError
from curriculum_envs.parametric import LEVEL_SEED_LIMIT
from curriculum_envs.spaces import TaskSpace

__all__ = ["MAGNITUDE_LIMIT", "COUNT_LIMIT", "SettingReader", "StateReader"]

MAGNITUDE_LIMIT = 1e110
"""The largest absolute value a saved number may have: above what returns (at most
:data:`~curriculum_envs.teachers.base.RETURN_LIMIT` each) and their sums over any run reach."""

COUNT_LIMIT = 2**63
"""Saved counters (updates, frames, episodes) are below this (numpy's int64)."""

_REAL = (int, float, np.integer, np.floating)


def _is_real(value: Any) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, _REAL)


def _as_float(value: Any) -> float:
    """``value`` as a float, NaN when it is no real number or too large for one (``10**400``
    would raise a bare OverflowError that names neither the entry nor the file)."""
    if not _is_real(value):
        return math.nan
    try:
        return float(value)
    except OverflowError:
        return math.nan


def _short(value: Any, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class SettingReader:
    """Checks of one teacher's settings; every error is a ``ValueError`` naming ``owner``."""

    def __init__(self, owner: str) -> None:
        self.owner = owner

    def bad(self, what: str, expected: str, value: Any) -> ValueError:
        """The error for setting ``what``: ``"<owner>: <what> must be <expected>, got <value>"``, for the
        checks a teacher writes itself to word like these."""
        return ValueError(f"{self.owner}: {what} must be {expected}, got {value!r}")

    def integer(self, value: Any, what: str, minimum: int = 0, maximum: int | None = None) -> int:
        """A whole number ≥ ``minimum`` (≤ ``maximum``); whole floats (``4.194304e6`` in a YAML
        file) count, text (``'1'``) does not."""
        whole = isinstance(value, (int, np.integer)) or (
            isinstance(value, (float, np.floating)) and math.isfinite(value) and float(value).is_integer()
        )
        if (
            isinstance(value, (bool, np.bool_))
            or not whole
            or int(value) < minimum
            or (maximum is not None and int(value) > maximum)
        ):
            bound = f"≥ {minimum}" if maximum is None else f"in [{minimum}, {maximum}]"
            raise self.bad(what, f"an integer {bound}", value)
        return int(value)

    def number(
        self, value: Any, what: str, *, minimum: float = -math.inf, maximum: float = math.inf, strict: bool = False
    ) -> float:
        """A finite number ≥ ``minimum`` (> with ``strict``) and ≤ ``maximum``."""
        number = _as_float(value)
        low_ok = number > minimum if strict else number >= minimum
        if not (math.isfinite(number) and low_ok and number <= maximum):
            parts = []
            if minimum > -math.inf:
                parts.append(f"> {minimum:g}" if strict else f"≥ {minimum:g}")
            if maximum < math.inf:
                parts.append(f"≤ {maximum:g}")
            raise self.bad(what, "a finite number" + (f" {' and '.join(parts)}" if parts else ""), value)
        return number

    def fraction(self, value: Any, what: str) -> float:
        """A number in [0, 1]."""
        if not 0.0 <= _as_float(value) <= 1.0:
            raise self.bad(what, "a number in [0, 1]", value)
        return float(value)

    def integers(self, value: Any, what: str, minimum: int = 0) -> list[int]:
        """A non-empty list of integers ≥ ``minimum`` (a single integer is no list)."""
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
            raise self.bad(what, f"a non-empty list of integers ≥ {minimum}", value)
        items = list(value)
        if not items:
            raise self.bad(what, f"a non-empty list of integers ≥ {minimum}", value)
        return [self.integer(item, f"every entry of {what}", minimum) for item in items]

    def interval(self, value: Any, what: str) -> tuple[float, float]:
        """``(low, high)`` with finite low < high."""
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Iterable):
            raise self.bad(what, "(low, high) with low < high", value)
        items = list(value)
        if len(items) != 2 or not all(math.isfinite(_as_float(v)) for v in items):
            raise self.bad(what, "(low, high) with low < high", value)
        low, high = float(items[0]), float(items[1])
        if not low < high:
            raise self.bad(what, "(low, high) with low < high", value)
        return low, high


class StateReader:
    """Checks of one saved state; every error is a :class:`CheckpointError` naming the entry.

    ``prefix`` starts each message: ``"curate: "`` gives ``"curate: state entry 'mean' …"``.
    """

    def __init__(self, prefix: str = "") -> None:
        self.prefix = prefix

    def bad(self, what: str, problem: str) -> CheckpointError:
        """The error for state entry ``what``: ``"<prefix>state entry '<what>' <problem>"``, for the
        checks a teacher writes itself to word like these."""
        return CheckpointError(f"{self.prefix}state entry {what!r} {problem}")

    def integer(self, value: Any, what: str, minimum: int = 0) -> int:
        """An integer ≥ ``minimum`` and below 2**63 (:data:`COUNT_LIMIT`)."""
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.bad(what, f"must be an integer ≥ {minimum}, got {value!r}")
        if value >= COUNT_LIMIT:
            raise self.bad(what, f"must be below 2**63, got {value!r}")
        return value

    def level_seed(self, value: Any, what: str) -> int:
        """A level seed in [0, 2**63), the range every env accepts (a larger one would name the
        level of a smaller one, so a buffer could hold one level twice)."""
        seed = self.integer(value, what) if not (isinstance(value, int) and value >= COUNT_LIMIT) else value
        if seed >= LEVEL_SEED_LIMIT:
            raise self.bad(what, f"must be a level seed below 2**63, got {value!r}")
        return seed

    def number(self, value: Any, what: str, *, optional: bool = False, limit: float = MAGNITUDE_LIMIT) -> float | None:
        """A finite number of magnitude ≤ ``limit`` (None passes with ``optional``); a bool or text is refused."""
        if value is None and optional:
            return None
        number = _as_float(value)
        if not math.isfinite(number) or abs(number) > limit:
            raise self.bad(what, f"must be a finite number of magnitude ≤ {limit:g}, got {_short(value)}")
        return float(value)

    def array(self, value: Any, shape: tuple[int, ...], what: str, *, limit: float = MAGNITUDE_LIMIT) -> np.ndarray:
        """A float64 array of exactly ``shape``, every entry finite and of magnitude ≤ ``limit``."""
        try:
            array = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise self.bad(what, f"is not numeric: {value!r}") from None
        if array.shape != shape:
            raise self.bad(what, f"has shape {array.shape}, expected {shape}")
        if not np.isfinite(array).all():
            raise self.bad(what, "contains non-finite values")
        if array.size and float(np.abs(array).max()) > limit:
            raise self.bad(what, f"holds a value of magnitude above {limit:g}")
        return array

    def covariance(self, value: Any, dim: int, what: str) -> np.ndarray:
        """A ``dim`` × ``dim`` covariance: an :meth:`array` that is symmetric and positive semi-definite
        (up to rounding), so sampling from it cannot fail later."""
        cov = self.array(value, (dim, dim), what)
        scale = max(1.0, float(np.abs(cov).max()))
        if not np.allclose(cov, cov.T, rtol=0.0, atol=1e-9 * scale):
            raise self.bad(what, "is not symmetric")
        if float(np.linalg.eigvalsh(cov).min()) < -1e-9 * scale:
            raise self.bad(what, "is not positive semi-definite")
        return cov

    def task(self, space: TaskSpace, value: Any, what: str) -> list[float]:
        """A task of ``space`` (one :meth:`TaskSpace.validate` accepts), as a list of floats."""
        try:
            array = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError, OverflowError):
            raise self.bad(what, f"is not a task: {value!r}") from None
        if array.shape != (space.dim,) or not space.contains(array):
            raise self.bad(what, f"= {value!r} is not a task of the space")
        return [float(v) for v in array]

    def within(self, array: np.ndarray, space: TaskSpace, what: str, *, margin: float = 0.0) -> np.ndarray:
        """``array`` (a point of θ-space, e.g. a mean) inside the space's bounds, widened on each
        side by ``margin`` × the axis's extent."""
        extent = space.high - space.low
        if np.any(array < space.low - margin * extent) or np.any(array > space.high + margin * extent):
            raise self.bad(what, f"= {array.tolist()} lies outside the task space")
        return array

    def record(self, value: Any, names: Iterable[str], what: str) -> dict[str, Any]:
        """A mapping with exactly the keys ``names``."""
        names = set(names)
        if not isinstance(value, Mapping) or set(value) != names:
            raise self.bad(what, f"must be a mapping with the keys {sorted(names)}, got {value!r}")
        return dict(value)
