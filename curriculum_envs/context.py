"""Context in observations (opt-in): the current task θ, normalized to [0, 1] per axis.

* :class:`TaskContextObservation` — single envs (a ParametricEnv or a CurriculumEnv).
* :class:`VectorTaskContextObservation` — vector envs whose infos carry ``info["task"]``
  (a CurriculumVectorEnv, or a Sync/AsyncVectorEnv of ParametricEnvs).

Curricula work without them: the agent need not know θ. Context-aware agents (contextual RL,
"privileged" critics) get θ as ``obs["task"]`` (``mode="dict"``) or appended to a flat ``Box``
observation (``mode="concat"``). The context is ``task_space.normalize(θ)`` as float32, in a
``Box(0, 1, (dim,))``: each axis's low bound maps to 0 and its high bound (the hardest value) to 1.

The task comes from ``info["task"]`` at reset (every ParametricEnv reports it; a CurriculumEnv
reports the teacher's choice), so the wrappers go outside the curriculum wrapper or anywhere above
a ParametricEnv. In the vector case an observation always carries the task of the episode it
belongs to: in ``SAME_STEP`` autoreset, ``info["final_obs"]`` gets the finished episode's context
and the returned observation the new one's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import VectorEnv, VectorWrapper
from gymnasium.vector.utils import batch_space

from curriculum_envs.parametric import TASK_KEY, task_space_of
from curriculum_envs.spaces import TaskSpace

__all__ = ["TaskContextObservation", "VectorTaskContextObservation", "context_space", "OBS_KEY"]

ContextMode = Literal["dict", "concat"]

OBS_KEY = "obs"
"""In ``mode="dict"`` over a non-Dict observation, the key of the original observation."""


def context_space(task_space: TaskSpace) -> spaces.Box:
    """The space of the normalized context: ``Box(0, 1, (dim,), float32)``."""
    return spaces.Box(0.0, 1.0, shape=(task_space.dim,), dtype=np.float32)


def _context(task_space: TaskSpace, task: Any) -> np.ndarray:
    """Normalized task(s), float32, clipped to [0, 1] against rounding."""
    return np.clip(task_space.normalize(np.asarray(task, dtype=np.float64)), 0.0, 1.0).astype(np.float32)


def _context_observation_space(obs_space: gym.Space, task_space: TaskSpace, mode: str, key: str) -> gym.Space:
    """The observation space once the context is added (shared by the single and vector wrappers)."""
    ctx = context_space(task_space)
    if mode == "dict":
        if isinstance(obs_space, spaces.Dict):
            if key in obs_space.spaces:
                raise ValueError(
                    f"the observation already has a {key!r} entry; pass another key, e.g. key='task_context'"
                )
            return spaces.Dict({**obs_space.spaces, key: ctx})
        if key == OBS_KEY:
            raise ValueError(f"key {OBS_KEY!r} holds the original observation; pass another key")
        return spaces.Dict({OBS_KEY: obs_space, key: ctx})
    if mode == "concat":
        if not (
            isinstance(obs_space, spaces.Box)
            and len(obs_space.shape) == 1
            and np.issubdtype(obs_space.dtype, np.floating)
        ):
            raise ValueError(
                f"mode='concat' appends θ to a 1-D float Box observation, got {obs_space}; use mode='dict' "
                "(or gymnasium.wrappers.FlattenObservation first)"
            )
        dtype = obs_space.dtype
        return spaces.Box(
            low=np.concatenate([obs_space.low, ctx.low.astype(dtype)]),
            high=np.concatenate([obs_space.high, ctx.high.astype(dtype)]),
            dtype=dtype,
        )
    raise ValueError(f"mode must be 'dict' or 'concat', got {mode!r}")


def _check_key(key: Any) -> str:
    if not isinstance(key, str) or not key:
        raise ValueError(f"key must be a non-empty string, got {key!r}")
    return key


class TaskContextObservation(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Adds the current task θ, normalized to [0, 1] per axis, to a single env's observations.

    Args:
        env: a ParametricEnv, a :class:`~curriculum_envs.curriculum.CurriculumEnv` or any wrapper
            stack over one (its reset must report ``info["task"]``).
        mode: ``"dict"`` — a ``Dict`` observation gets a ``key`` entry; any other observation
            becomes ``{"obs": obs, key: context}``. ``"concat"`` — θ is appended to a 1-D float
            ``Box`` observation.
        key: the Dict key of the context (``mode="dict"``).

    Example:
        >>> import gymnasium as gym, curriculum_envs
        >>> env = TaskContextObservation(gym.make("CurriculumMultiRoom-v0", teacher="ic"))
        >>> obs, info = env.reset(seed=0)
        >>> sorted(obs), info["task"].tolist(), obs["task"].tolist()
        (['direction', 'image', 'task'], [1.0], [0.0])
        >>> env.observation_space["task"]
        Box(0.0, 1.0, (1,), float32)
    """

    def __init__(self, env: gym.Env, mode: ContextMode = "dict", key: str = TASK_KEY) -> None:
        gym.utils.RecordConstructorArgs.__init__(self, mode=mode, key=key)
        gym.Wrapper.__init__(self, env)
        self.task_space = task_space_of(env)
        self.mode = mode
        self.key = _check_key(key)
        self.observation_space = _context_observation_space(env.observation_space, self.task_space, mode, key)
        self.context: np.ndarray = _context(self.task_space, self.task_space.target_task)

    def observation(self, observation: Any) -> Any:
        """``observation`` with the current context added."""
        if self.mode == "concat":
            return np.concatenate([observation, self.context.astype(self.observation_space.dtype)])
        if isinstance(observation, Mapping) and isinstance(self.env.observation_space, spaces.Dict):
            return {**observation, self.key: self.context.copy()}
        return {OBS_KEY: observation, self.key: self.context.copy()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        if TASK_KEY not in info:
            raise RuntimeError(
                "TaskContextObservation needs reset to report info['task']: wrap a ParametricEnv or a CurriculumEnv"
            )
        self.context = _context(self.task_space, info[TASK_KEY])
        return self.observation(obs), info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self.observation(obs), reward, terminated, truncated, info


class VectorTaskContextObservation(VectorWrapper):
    """Adds each sub-env's current task θ, normalized to [0, 1] per axis, to vector observations.

    Args:
        env: a :class:`~curriculum_envs.curriculum.CurriculumVectorEnv` (any autoreset mode), or a
            vector env of ParametricEnvs; the task of each sub-env is read from ``info["task"]``
            whenever a sub-env reports it (at least at every reset).
        mode, key: as in :class:`TaskContextObservation`.

    The teacher stays reachable as ``envs.unwrapped.teacher``.

    Example:
        >>> import gymnasium as gym, curriculum_envs
        >>> envs = VectorTaskContextObservation(
        ...     gym.make_vec("CurriculumMultiRoom-v0", num_envs=3, teacher="ic"))
        >>> obs, info = envs.reset(seed=0)
        >>> obs["task"].shape, envs.single_observation_space["task"]
        ((3, 1), Box(0.0, 1.0, (1,), float32))
        >>> envs.close()
    """

    def __init__(self, env: VectorEnv, mode: ContextMode = "dict", key: str = TASK_KEY) -> None:
        super().__init__(env)
        self.task_space = task_space_of(env)
        self.mode = mode
        self.key = _check_key(key)
        self.single_observation_space = _context_observation_space(
            env.single_observation_space, self.task_space, mode, key
        )
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._contexts = np.tile(_context(self.task_space, self.task_space.target_task), (self.num_envs, 1))
        self._known = np.zeros(self.num_envs, dtype=bool)

    @property
    def contexts(self) -> np.ndarray:
        """The current context of every sub-env, shape (num_envs, dim)."""
        return self._contexts.copy()

    def _update(self, infos: Mapping[str, Any]) -> None:
        if TASK_KEY in infos:
            mask = np.asarray(infos.get(f"_{TASK_KEY}", np.ones(self.num_envs, dtype=bool)), dtype=bool)
            tasks = np.asarray(infos[TASK_KEY], dtype=np.float64).reshape(self.num_envs, -1)
            self._contexts[mask] = _context(self.task_space, tasks[mask])
            self._known |= mask
        if not self._known.all():
            raise RuntimeError(
                f"sub-envs {np.flatnonzero(~self._known).tolist()} reported no info['task'] at reset: "
                "VectorTaskContextObservation needs a CurriculumVectorEnv or a vector env of ParametricEnvs"
            )

    def _single(self, observation: Any, context: np.ndarray) -> Any:
        if self.mode == "concat":
            return np.concatenate([observation, context.astype(self.single_observation_space.dtype)])
        if isinstance(self.env.single_observation_space, spaces.Dict):
            return {**observation, self.key: context.copy()}
        return {OBS_KEY: observation, self.key: context.copy()}

    def _batch(self, observations: Any) -> Any:
        if self.mode == "concat":
            return np.concatenate([observations, self._contexts.astype(self.single_observation_space.dtype)], axis=1)
        if isinstance(self.env.single_observation_space, spaces.Dict):
            return {**observations, self.key: self._contexts.copy()}
        return {OBS_KEY: observations, self.key: self._contexts.copy()}

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        obs, infos = self.env.reset(seed=seed, options=options)
        mask = None if options is None else options.get("reset_mask")
        if mask is None:
            self._known[:] = False  # a full reset: every sub-env must report its task again
        else:
            self._known[np.asarray(mask, dtype=bool)] = False
        self._update(infos)
        return self._batch(obs), infos

    def step(self, actions: Any):
        obs, rewards, terminations, truncations, infos = self.env.step(actions)
        if "final_obs" in infos:  # SAME_STEP: the finished episode's last obs keeps its own context
            infos = dict(infos)
            final_obs = np.asarray(infos["final_obs"], dtype=object).copy()
            for i in np.flatnonzero(infos.get("_final_obs", np.zeros(self.num_envs, dtype=bool))):
                final_obs[i] = self._single(final_obs[i], self._contexts[i])
            infos["final_obs"] = final_obs
        self._update(infos)
        return self._batch(obs), rewards, terminations, truncations, infos
