"""The slot protocol: a vector env whose slots can each be started on a given (task, level seed).

The curriculum layer (:class:`~curriculum_envs.curriculum.CurriculumVectorEnv` around a
:class:`~curriculum_envs.episodes.Curriculum`) decides which episode plays which task; an env
that implements this protocol only has to start a slot on what it is told and step all slots at
once. A batched env implements it natively; :class:`VectorSlots` adapts gymnasium's Sync/Async
vector envs of :class:`~curriculum_envs.parametric.ParametricEnv` to it.

The contract:

* :meth:`SlotVectorEnv.start_slots` is the only way an episode begins: it puts each named slot
  on its (task, level seed) and returns ``(observations, infos)``: the first observations of
  those slots batched in the order given, and a gymnasium vector info dict over all
  ``num_envs`` slots whose ``_key`` masks are set for the started slots (their reset infos).
  A level seed of −1 lets the slot play a level of its own choosing. (An env may return the
  observations alone; the curriculum layer then reports no reset infos.)
* :meth:`SlotVectorEnv.step_slots` advances the slots where ``active`` is True (all of them
  when it is None) by one action each. It never resets anything itself: a slot whose episode
  ended (terminated or truncated) must be started again before it is stepped again. A slot
  that is not active keeps its state; its entries in the returned arrays are its current
  observation (the first one, if it was just started), reward 0 and ``terminated = truncated =
  False``.
* An env that cannot leave a slot idle while others step (one C call advances every slot)
  sets ``can_idle_slots = False``; the curriculum layer then never passes ``active`` (and
  offers no ``NEXT_STEP`` autoreset).
* Optional: ``seed_slots(seed)`` seeds the slots' own generators for the levels they choose
  themselves (``reset(seed=s)`` of the curriculum env calls it before it starts the slots).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import concatenate, create_empty_array

from curriculum_envs.actions import check_actions
from curriculum_envs.parametric import LEVEL_SEED_KEY, TASK_KEY

__all__ = ["SlotVectorEnv", "VectorSlots", "read_row", "write_rows", "merge_infos", "select_rows"]


@runtime_checkable
class SlotVectorEnv(Protocol):
    """A batch of ``num_envs`` slots, each playing one episode of one (task, level seed) at a time."""

    num_envs: int
    single_observation_space: gym.Space
    single_action_space: gym.Space
    can_idle_slots: bool

    def start_slots(self, slots: np.ndarray, tasks: np.ndarray, level_seeds: np.ndarray) -> tuple[Any, dict[str, Any]]:
        """Begin episodes in ``slots`` (int, ``[k]``) on ``tasks`` (``[k, d]``) and ``level_seeds``
        (int64, ``[k]``, −1: any level); return their first observations batched over the ``k``
        slots and their reset infos as a vector info over all slots."""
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


# ------------------------------------------------------------------------ batch helpers
def read_row(space: gym.Space, batch: Any, index: int) -> Any:
    """Row ``index`` of a batch of ``space`` values (a copy)."""
    if isinstance(space, gym.spaces.Dict):
        return {key: read_row(sub, batch[key], index) for key, sub in space.spaces.items()}
    if isinstance(space, gym.spaces.Tuple):
        return tuple(read_row(sub, part, index) for sub, part in zip(space.spaces, batch))
    return copy.deepcopy(batch[index])


def write_rows(space: gym.Space, batch: Any, rows: Sequence[int], values: Any) -> None:
    """Write ``values`` (a batch over ``rows``, in order) into rows ``rows`` of ``batch`` in place."""
    if isinstance(space, gym.spaces.Dict):
        for key, sub in space.spaces.items():
            write_rows(sub, batch[key], rows, values[key])
        return
    if isinstance(space, gym.spaces.Tuple):
        for sub, part, value in zip(space.spaces, batch, values):
            write_rows(sub, part, rows, value)
        return
    for k, row in enumerate(rows):
        batch[row] = values[k]


def merge_infos(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """Merge the vector info ``extra`` into ``base`` in place: where ``extra``'s mask is set, its
    values win. Returns ``base``."""
    for key, value in extra.items():
        if key.startswith("_"):
            continue
        mask = extra.get(f"_{key}")
        if isinstance(value, dict):
            base[key] = merge_infos(dict(base.get(key, {})), value)
            continue
        if key not in base or mask is None:
            base[key] = value
            if mask is not None:
                base[f"_{key}"] = mask.copy()
            continue
        old, old_mask = base[key], base.get(f"_{key}")
        try:
            where = mask.reshape(mask.shape + (1,) * (np.ndim(value) - 1))
            base[key] = np.where(where, value, old)
        except (ValueError, TypeError):  # shapes or kinds that do not combine: the new one wins
            base[key] = value
            old_mask = None
        base[f"_{key}"] = mask.copy() if old_mask is None else (old_mask | mask)
    return base


def select_rows(infos: dict[str, Any], rows: np.ndarray) -> dict[str, Any]:
    """The entries of a vector info for the slots where ``rows`` is True (masks narrowed)."""
    selected: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_") or key in ("final_info", "final_obs"):
            continue
        if isinstance(value, dict):
            inner = select_rows(value, rows)
            if inner:
                selected[key] = inner
            continue
        mask = infos.get(f"_{key}")
        mask = rows.copy() if mask is None else (mask & rows)
        if mask.any():
            selected[key], selected[f"_{key}"] = value, mask
    return selected


# ------------------------------------------------------------------------------ adapter
class VectorSlots(VectorEnv):
    """Gymnasium's SyncVectorEnv / AsyncVectorEnv of ParametricEnvs as a :class:`SlotVectorEnv`.

    The sub-envs run with autoreset ``DISABLED``; a slot starts by a reset with the task and
    level seed in its options. In async mode, starting some slots or stepping only the active
    ones sends gymnasium's worker messages to exactly those workers (a masked gymnasium reset
    would wait on all N), so an episode that ends costs one round trip to its own worker only.
    """

    can_idle_slots = True

    def __init__(
        self, env_fns: Sequence[Callable[[], gym.Env]], *, asynchronous: bool = False, **vector_kwargs: Any
    ) -> None:
        if not env_fns:
            raise ValueError("a slot vector env needs at least one sub-env constructor")
        vector_cls = AsyncVectorEnv if asynchronous else SyncVectorEnv
        self.env: SyncVectorEnv | AsyncVectorEnv = vector_cls(
            list(env_fns), autoreset_mode=AutoresetMode.DISABLED, **vector_kwargs
        )
        self.asynchronous = asynchronous
        self.num_envs = self.env.num_envs
        self.single_observation_space = self.env.single_observation_space
        self.single_action_space = self.env.single_action_space
        self.observation_space = self.env.observation_space
        self.action_space = self.env.action_space
        self.metadata = dict(self.env.metadata)
        self.render_mode = self.env.render_mode
        self._slot_obs: list[Any] = [None] * self.num_envs  # sync: each slot's current observation
        self._seeds: list[int | None] = [None] * self.num_envs  # seeds for each slot's next start

    @property
    def envs(self) -> list[gym.Env]:
        """The sub-envs (sync mode only, as ``SyncVectorEnv.envs``)."""
        return self.env.envs

    def seed_slots(self, seed: int | Sequence[int] | None) -> None:
        """The next start of slot i seeds its sub-env with ``seed + i`` (or ``seed[i]``)."""
        if seed is None:
            self._seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            self._seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"reset got {len(seeds)} seeds for {self.num_envs} sub-envs; expected one per sub-env")
            self._seeds = seeds

    def _reset_kwargs(self, slot: int, task: np.ndarray, level_seed: int) -> dict[str, Any]:
        seed, self._seeds[slot] = self._seeds[slot], None
        options = {
            TASK_KEY: np.asarray(task, dtype=np.float64).tolist(),
            LEVEL_SEED_KEY: None if level_seed < 0 else int(level_seed),
        }
        return {"seed": seed, "options": options}

    def start_slots(self, slots: np.ndarray, tasks: np.ndarray, level_seeds: np.ndarray) -> tuple[Any, dict[str, Any]]:
        """Reset the sub-envs of ``slots`` with their task and level seed in the reset options
        (:meth:`SlotVectorEnv.start_slots`); async mode messages only those slots' workers."""
        slots = [int(i) for i in np.asarray(slots).reshape(-1)]
        kwargs = [self._reset_kwargs(i, task, int(seed)) for i, task, seed in zip(slots, tasks, level_seeds)]
        infos: dict[str, Any] = {}
        if isinstance(self.env, SyncVectorEnv):
            rows = []
            for i, reset_kwargs in zip(slots, kwargs):
                obs, info = self.env.envs[i].reset(**reset_kwargs)
                self._slot_obs[i] = obs
                rows.append(obs)
                infos = self._add_info(infos, info, i)
        else:
            env = self.env
            env._assert_is_running()
            for i, reset_kwargs in zip(slots, kwargs):
                env.parent_pipes[i].send(("reset", reset_kwargs))
            replies = [env.parent_pipes[i].recv() for i in slots]
            env._raise_if_errors([success for _, success in replies])
            rows = []
            for i, ((obs, info), _) in zip(slots, replies):
                if env.shared_memory:
                    obs = read_row(self.single_observation_space, env.observations, i)
                else:
                    write_rows(
                        self.single_observation_space, env.observations, [i], _one(self.single_observation_space, obs)
                    )
                rows.append(obs)
                infos = self._add_info(infos, info, i)
        batch = create_empty_array(self.single_observation_space, len(rows))
        return concatenate(self.single_observation_space, rows, batch), infos

    def step_slots(self, actions: Any, active: np.ndarray | None = None):
        """Step the active slots, after every one of their actions is checked
        (:func:`~curriculum_envs.actions.check_actions`): a bad action is refused before any
        sub-env moves or any worker is sent a message (an exception in one of gymnasium's async
        workers ends it, and every later call of the vector env would fail)."""
        if active is not None and active.all():
            active = None
        per_slot = check_actions(self.single_action_space, actions, self.num_envs, active)
        if active is None and isinstance(self.env, AsyncVectorEnv):
            return self.env.step(actions)
        n = self.num_envs
        rewards = np.zeros(n, dtype=np.float64)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        infos: dict[str, Any] = {}
        indices = range(n) if active is None else np.flatnonzero(active).tolist()
        if isinstance(self.env, SyncVectorEnv):
            for i in indices:
                obs, rewards[i], terminated[i], truncated[i], info = self.env.envs[i].step(per_slot[i])
                self._slot_obs[i] = obs
                infos = self._add_info(infos, info, i)
            batch = create_empty_array(self.single_observation_space, n)
            return (
                concatenate(self.single_observation_space, self._slot_obs, batch),
                rewards,
                terminated,
                truncated,
                infos,
            )
        env = self.env
        env._assert_is_running()
        for i in indices:
            env.parent_pipes[i].send(("step", per_slot[i]))
        replies = [env.parent_pipes[i].recv() for i in indices]
        env._raise_if_errors([success for _, success in replies])
        for i, (result, _) in zip(indices, replies):
            obs, reward, term, trunc, info = result
            rewards[i], terminated[i], truncated[i] = reward, term, trunc
            if not env.shared_memory:
                write_rows(
                    self.single_observation_space, env.observations, [i], _one(self.single_observation_space, obs)
                )
            infos = self._add_info(infos, info, i)
        return copy.deepcopy(env.observations), rewards, terminated, truncated, infos

    # ----------------------------------------------------------- pass-through
    def render(self):
        return self.env.render()

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call method ``name`` of every sub-env (gymnasium's ``call``): one result per slot."""
        return self.env.call(name, *args, **kwargs)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Attribute ``name`` of every sub-env (gymnasium's ``get_attr``): one value per slot."""
        return self.env.get_attr(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Set attribute ``name`` of every sub-env (gymnasium's ``set_attr``: one value, or one per slot)."""
        self.env.set_attr(name, values)

    def close_extras(self, **kwargs: Any) -> None:
        self.env.close(**kwargs)


def _one(space: gym.Space, value: Any) -> Any:
    """``value`` as a batch of one, for :func:`write_rows`."""
    if isinstance(space, gym.spaces.Dict):
        return {key: _one(sub, value[key]) for key, sub in space.spaces.items()}
    if isinstance(space, gym.spaces.Tuple):
        return tuple(_one(sub, part) for sub, part in zip(space.spaces, value))
    return [value]
