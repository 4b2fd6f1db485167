"""The slot protocol: a vector env whose slots can each be started on a given (task, level seed).

The curriculum layer decides which episode plays which task; an env that implements this
protocol only has to start a slot on what it is told and step all slots at once. The Procgen
vector env and the batched MultiRoom implement it natively; gymnasium's Sync/Async vector envs
of :class:`~curriculum_envs.parametric.ParametricEnv` are adapted to it.

The contract:

* :meth:`SlotVectorEnv.start_slots` is the only way an episode begins: it puts each named slot
  on its (task, level seed) and returns those slots' first observations, in the order given.
* :meth:`SlotVectorEnv.step_slots` advances the slots where ``active`` is True (all of them
  when it is None) by one action each. It never resets anything itself: a slot whose episode
  ended (terminated or truncated) must be started again before it is stepped again. A slot
  that is not active keeps its state; its entries in the returned arrays are its current
  observation, reward 0 and ``terminated = truncated = False``.
* An env that cannot leave a slot idle while others step (Procgen advances every slot in one C
  call) sets ``can_idle_slots = False``; the curriculum layer then never passes ``active``.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

__all__ = ["SlotVectorEnv"]


@runtime_checkable
class SlotVectorEnv(Protocol):
    """A batch of ``num_envs`` slots, each playing one episode of one (task, level seed) at a time."""

    num_envs: int
    single_observation_space: gym.Space
    single_action_space: gym.Space
    can_idle_slots: bool

    def start_slots(self, slots: np.ndarray, tasks: np.ndarray, level_seeds: np.ndarray) -> Any:
        """Begin episodes in ``slots`` (int, ``[k]``) on ``tasks`` (``[k, d]``) and ``level_seeds``
        (int64, ``[k]``); return their first observations batched over the ``k`` slots."""
        ...

    def step_slots(
        self, actions: Any, active: np.ndarray | None = None
    ) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step the active slots: ``(observations, rewards, terminated, truncated, infos)`` over all
        ``num_envs`` slots."""
        ...

    def close(self) -> None:
        """Release the env's resources."""
        ...
