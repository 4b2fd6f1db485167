"""Parametric environments: Gymnasium envs whose task θ is chosen at reset.

* :class:`ParametricEnv` — base class; ``metadata["task_space"]`` declares Θ and
  ``reset(options={"task": θ, "level_seed": s})`` chooses the task and pins the level.
* :class:`ParametricWrapper` — turns any existing Gymnasium env into a ParametricEnv from a
  :class:`~curriculum_envs.spaces.TaskSpace` plus a small ``apply`` (set attributes) or
  ``rebuild`` (construct from kwargs) function, so new task spaces need no env class.
* :func:`task_space_of` — the task space of any env or wrapper stack, with a clear error.

The reset contract, shared by every domain:

* ``options["task"]`` may be an array, a list or an ``{axis: value}`` dict; it is validated
  and echoed as ``info["task"]`` (float64 array). No task means the target task θ_t.
* ``options["level_seed"]`` pins the level: the same θ and level seed always give the same
  initial state (replay-based teachers rely on it). It is echoed as ``info["level_seed"]``.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from curriculum_envs.errors import InvalidTaskError
from curriculum_envs.spaces import TaskSpace

__all__ = [
    "ParametricEnv", "ParametricWrapper", "task_space_of", "parse_reset_options", "check_level_seed", "TASK_KEY",
    "LEVEL_SEED_KEY", "LEVEL_SEED_LIMIT", "LEVEL_SEED_DRAW_BOUND",
]  # fmt: skip

TASK_KEY = "task"
LEVEL_SEED_KEY = "level_seed"


LEVEL_SEED_LIMIT = 2**63
"""Level seeds an env accepts: integers in [0, 2**63). The curriculum layer keeps them in int64
arrays, and a larger one would name the same level as a smaller one (Procgen's seed streams hash
64 bits)."""

LEVEL_SEED_DRAW_BOUND = 2**31 - 1
"""Level seeds the package draws itself (fresh levels of the curriculum envs and teachers) lie in
[0, LEVEL_SEED_DRAW_BOUND): every backend takes them as they are, Procgen's int32 seeds included,
with room for the one-seed reset range [s, s + 1) the Procgen vector env gives a slot."""


def check_level_seed(level_seed: Any) -> int | None:
    """``level_seed`` as an int (or None), or an :class:`InvalidTaskError` naming the bad value."""
    if level_seed is None:
        return None
    if (
        isinstance(level_seed, bool)
        or not isinstance(level_seed, (int, np.integer))
        or not 0 <= level_seed < LEVEL_SEED_LIMIT
    ):
        raise InvalidTaskError(f"level_seed must be a non-negative integer below 2**63 or None, got {level_seed!r}")
    return int(level_seed)


def parse_reset_options(space: TaskSpace, options: Mapping[str, Any] | None) -> tuple[np.ndarray, int | None]:
    """Validate reset options: return (θ as float64 array, level seed or None).

    Missing task → the target task θ_t.
    """
    if options is not None and not isinstance(options, Mapping):
        raise InvalidTaskError(f"reset options must be a dict, got {type(options).__name__}")
    options = options or {}
    task = options.get(TASK_KEY)
    theta = space.target_task.copy() if task is None else space.validate(task)
    return theta, check_level_seed(options.get(LEVEL_SEED_KEY))


_DOMAIN_RESET_OPTIONS = frozenset({TASK_KEY, LEVEL_SEED_KEY, "reset_mask"})
"""What a domain's reset reads, plus the vector envs' ``reset_mask`` (which may reach sub-envs)."""


def task_space_of(env: gym.Env | gym.vector.VectorEnv) -> TaskSpace:
    """The TaskSpace declared by ``env`` (looked up through wrappers)."""
    space = env.metadata.get("task_space") if hasattr(env, "metadata") else None
    if space is None and hasattr(env, "unwrapped"):
        space = env.unwrapped.metadata.get("task_space")
    if not isinstance(space, TaskSpace):
        raise TypeError(
            f"{env!r} declares no task space: expected metadata['task_space'] to be a TaskSpace "
            "(wrap the env with curriculum_envs.ParametricWrapper to declare one)"
        )
    return space


class ParametricEnv(gym.Env):
    """Base class of the domains: an env with a declared task space Θ.

    Subclasses set ``metadata["task_space"]`` (a class-level or per-instance TaskSpace) and, in
    their ``reset``, call :meth:`begin_task` to validate the options and seed the level.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    @property
    def task_space(self) -> TaskSpace:
        """The env's task space Θ (from its metadata)."""
        return task_space_of(self)

    current_task: np.ndarray | None = None
    current_level_seed: int | None = None

    def begin_task(self, seed: int | None, options: Mapping[str, Any] | None) -> tuple[np.ndarray, int | None]:
        """Validate ``options``, seed ``np_random`` (by the level seed when one is pinned).

        Call it first in ``reset``; it returns (θ, level_seed). With a level seed the env's
        generator is re-seeded from it alone, so the level does not depend on history.
        """
        theta, level_seed = parse_reset_options(self.task_space, options)
        unknown = sorted(set(options or {}) - _DOMAIN_RESET_OPTIONS)
        if unknown:  # a misspelt "task" would otherwise play θ_t without a word
            raise InvalidTaskError(
                f"unknown reset options {unknown}; {type(self).__name__} accepts {TASK_KEY!r} and {LEVEL_SEED_KEY!r}"
            )
        gym.Env.reset(self, seed=level_seed if level_seed is not None else seed)
        self.current_task = theta
        self.current_level_seed = level_seed
        return theta, level_seed

    def task_info(self) -> dict[str, Any]:
        """The ``info`` entries every reset reports: the task and the pinned level seed (-1 = none)."""
        task = self.current_task if self.current_task is not None else self.task_space.target_task
        seed = -1 if self.current_level_seed is None else self.current_level_seed
        return {TASK_KEY: task.copy(), LEVEL_SEED_KEY: seed}


ApplyFn = Callable[[gym.Env, dict[str, float | int]], None]
RebuildFn = Callable[[dict[str, float | int]], gym.Env]


def _refuse_misspelt_options(options: Mapping[str, Any] | None) -> None:
    """A wrapper passes reset options other than ``task`` / ``level_seed`` on to the wrapped env,
    which by Gymnasium's convention ignores keys it does not know: a misspelt ``"tsk"`` would then
    play θ_t without a word. Keys that read like ours are refused; any other key goes through."""
    for key in options or {}:
        if key in (TASK_KEY, LEVEL_SEED_KEY) or not isinstance(key, str):
            continue
        close = difflib.get_close_matches(key, (TASK_KEY, LEVEL_SEED_KEY), n=1, cutoff=0.75)
        if close:
            raise InvalidTaskError(
                f"reset option {key!r} looks like a misspelt {close[0]!r}; ParametricWrapper reads "
                f"{TASK_KEY!r} and {LEVEL_SEED_KEY!r} and passes other options to the wrapped env"
            )


class ParametricWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs, ParametricEnv):
    """Declare a task space on any Gymnasium env, without writing an env class.

    Exactly one of:

    * ``apply(env, task)`` — mutates the wrapped env for ``task`` (a ``{axis: value}`` dict),
      e.g. sets physics attributes on ``env.unwrapped``; called before every reset.
    * ``rebuild(task)`` — constructs a fresh env for ``task`` (e.g. from constructor kwargs);
      called when the task changes. Its spaces must match the first env's.

    Example:
        >>> import gymnasium as gym
        >>> from curriculum_envs import Axis, TaskSpace, ParametricWrapper
        >>> space = TaskSpace([Axis("pole_length", 0.25, 1.5, description="half pole length (m)")],
        ...                   solved_threshold=475.0)
        >>> def set_pole(env, task):
        ...     cartpole = env.unwrapped
        ...     cartpole.length = task["pole_length"]
        ...     cartpole.polemass_length = cartpole.masspole * cartpole.length
        >>> env = ParametricWrapper(gym.make("CartPole-v1"), space, apply=set_pole)
        >>> obs, info = env.reset(seed=0, options={"task": {"pole_length": 0.5}})
        >>> float(env.unwrapped.length), info["task"].tolist()
        (0.5, [0.5])
    """

    def __init__(
        self,
        env: gym.Env,
        space: TaskSpace,
        *,
        apply: ApplyFn | None = None,
        rebuild: RebuildFn | None = None,
    ) -> None:
        if (apply is None) == (rebuild is None):
            raise TypeError("ParametricWrapper needs exactly one of apply= or rebuild=")
        if not isinstance(space, TaskSpace):
            raise TypeError(f"space must be a TaskSpace, got {type(space).__name__}")
        gym.utils.RecordConstructorArgs.__init__(self, space=space, apply=apply, rebuild=rebuild)
        gym.Wrapper.__init__(self, env)
        self._apply = apply
        self._rebuild = rebuild
        self._built_for: np.ndarray | None = None
        self.metadata = {**env.metadata, "task_space": space}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        theta, level_seed = parse_reset_options(self.task_space, options)
        _refuse_misspelt_options(options)
        task = self.task_space.as_mapping(theta)
        if self._rebuild is not None:
            if self._built_for is None or not np.array_equal(self._built_for, theta):
                self._swap_env(self._rebuild(task))
                self._built_for = theta
        else:
            self._apply(self.env, task)
        self.current_task, self.current_level_seed = theta, level_seed
        inner_options = {k: v for k, v in (options or {}).items() if k not in (TASK_KEY, LEVEL_SEED_KEY)}
        obs, info = self.env.reset(seed=level_seed if level_seed is not None else seed, options=inner_options or None)
        return obs, {**info, **self.task_info()}

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        return self.env.step(action)

    def _swap_env(self, new_env: gym.Env) -> None:
        if not isinstance(new_env, gym.Env):
            raise TypeError(f"rebuild must return a gymnasium.Env, got {type(new_env).__name__}")
        if new_env.observation_space != self.observation_space or new_env.action_space != self.action_space:
            raise ValueError(
                "rebuild returned an env with different spaces: "
                f"{new_env.observation_space}/{new_env.action_space} vs {self.observation_space}/{self.action_space}"
            )
        if new_env is not self.env:
            self.env.close()
        self.env = new_env
