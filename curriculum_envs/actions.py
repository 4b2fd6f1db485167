"""Action checks: an action outside its space is refused by name before any env is stepped.

* :func:`check_action` — one action against a ``Box`` or ``Discrete`` space: the action in the
  form the env steps with, or an :class:`~curriculum_envs.errors.InvalidActionError` naming the
  value and what the space takes.
* :func:`check_batch_size` — a batch of actions holds exactly one action per sub-env (for
  ``Tuple`` / ``Dict`` spaces too, whose batches are tuples / dicts of arrays).
* :func:`check_actions` — a batch split into one checked action per sub-env.

Raising in the env, or in the parent before a worker is sent anything, leaves the env usable: an
unchecked NaN reaches Box2D's ``r.LengthSquared() > 0.0f`` assertion and breaks the world until
the next reset, and an exception inside one of gymnasium's async workers ends that worker, so
every later call of the vector env fails.

Example:
    >>> from gymnasium import spaces
    >>> check_action(spaces.Discrete(7), np.int64(2))
    2
    >>> check_action(spaces.Discrete(3), 7)
    Traceback (most recent call last):
    ...
    curriculum_envs.errors.InvalidActionError: action 7 is not an action of Discrete(3): expected one integer in 0..2
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space, iterate

from curriculum_envs.errors import InvalidActionError

__all__ = ["check_action", "check_batch_size", "check_actions"]


def _show(value: Any, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_action(space: gym.Space, action: Any, *, labels: Sequence[str] | None = None, clip: bool = False) -> Any:
    """``action`` checked against ``space``.

    * ``Box``: a numeric array of the space's shape without NaN, returned in the space's dtype;
      with ``clip``, values beyond the bounds (infinities included) are clipped to them, for envs
      that read an out-of-range action as the bound (gymnasium's BipedalWalker does).
    * ``Discrete``: one whole number in ``start .. start + n − 1`` (a Python or numpy integer, a
      whole float, or an array holding one), returned as an ``int``; ``labels`` name the actions
      in the message.
    * other spaces: returned unchanged (the env checks them itself).
    """
    if isinstance(space, gym.spaces.Box):
        return _check_box(space, action, clip)
    if isinstance(space, gym.spaces.Discrete):
        return _check_discrete(space, action, labels)
    return action


def _check_box(space: gym.spaces.Box, action: Any, clip: bool) -> np.ndarray:
    expected = f"a float array of shape {space.shape}"
    try:
        array = np.asarray(action)
    except (TypeError, ValueError):  # ragged nested lists
        raise InvalidActionError(f"action {_show(action)} is not an array; expected {expected}") from None
    if array.dtype.kind not in "iuf":
        raise InvalidActionError(f"action {_show(action)} holds {array.dtype} values; expected {expected}")
    if array.shape != space.shape:
        raise InvalidActionError(f"action {_show(action)} has shape {array.shape}; expected {expected}")
    if np.isnan(array).any():
        raise InvalidActionError(f"action {_show(action)} holds NaN; expected {expected} of numbers, none NaN")
    array = array.astype(space.dtype, copy=True)
    return np.clip(array, space.low, space.high) if clip else array


def _check_discrete(space: gym.spaces.Discrete, action: Any, labels: Sequence[str] | None) -> int:
    start, n = int(space.start), int(space.n)
    expected = f"one integer in {start}..{start + n - 1}"
    if labels:
        expected += " (" + ", ".join(f"{start + i} {name}" for i, name in enumerate(labels)) + ")"
    try:
        array = np.asarray(action)
    except (TypeError, ValueError):
        array = np.asarray(None)
    value: int | None = None
    if array.size == 1 and array.ndim <= 1:
        item = array.reshape(())
        if array.dtype.kind in "iu":
            value = int(item)
        elif array.dtype.kind == "f" and np.isfinite(item) and float(item).is_integer():
            value = int(item)
    if value is None or not start <= value < start + n:
        raise InvalidActionError(f"action {_show(action)} is not an action of {space}: expected {expected}")
    return value


def _leaves(space: gym.Space, actions: Any) -> list[Any]:
    """The per-leaf batches of ``actions`` for a (nested) Tuple / Dict ``space``."""
    if isinstance(space, gym.spaces.Tuple):
        if not isinstance(actions, (tuple, list)) or len(actions) != len(space.spaces):
            raise InvalidActionError(
                f"actions for the Tuple space {space} must be a tuple of {len(space.spaces)} batches, got {_show(actions)}"
            )
        return [leaf for sub, part in zip(space.spaces, actions) for leaf in _leaves(sub, part)]
    if isinstance(space, gym.spaces.Dict):
        if not isinstance(actions, Mapping) or set(actions) != set(space.spaces):
            raise InvalidActionError(
                f"actions for the Dict space must be a dict with the keys {sorted(space.spaces)}, got {_show(actions)}"
            )
        return [leaf for key, sub in space.spaces.items() for leaf in _leaves(sub, actions[key])]
    return [actions]


def check_batch_size(single_space: gym.Space, actions: Any, num_envs: int) -> None:
    """Refuse a batch that does not hold exactly one action per sub-env, naming both counts."""
    for leaf in _leaves(single_space, actions):
        if isinstance(leaf, (list, tuple)):
            count = len(leaf)
        else:
            shape = np.shape(leaf)
            if not shape:
                raise InvalidActionError(
                    f"step got one action {_show(leaf)} for {num_envs} sub-envs; expected a batch of one per sub-env"
                )
            count = shape[0]
        if count != num_envs:
            raise InvalidActionError(
                f"step got {count} action{'s' if count != 1 else ''} for {num_envs} sub-envs; expected one per sub-env"
            )


def check_actions(single_space: gym.Space, actions: Any, num_envs: int, active: np.ndarray | None = None) -> list[Any]:
    """One action per sub-env, each checked by :func:`check_action` (only the ``active`` ones
    when a mask is given: the others are passed through, as gymnasium ignores them)."""
    check_batch_size(single_space, actions, num_envs)
    if isinstance(single_space, (gym.spaces.Tuple, gym.spaces.Dict)):
        return list(iterate(batch_space(single_space, num_envs), actions))
    per_slot = list(actions) if isinstance(actions, (list, tuple)) else [actions[i] for i in range(num_envs)]
    for i in range(num_envs) if active is None else np.flatnonzero(active).tolist():
        try:
            per_slot[i] = check_action(single_space, per_slot[i])
        except InvalidActionError as exc:
            raise InvalidActionError(f"sub-env {i}: {exc}") from None
    return per_slot
