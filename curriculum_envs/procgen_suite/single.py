"""A single Procgen game as a :class:`~curriculum_envs.parametric.ParametricEnv` (``gymnasium.make``).

* :class:`ParametricProcgenEnv` — ``reset(options={"task": θ, "level_seed": s})`` builds the
  θ-level (seed jump, stale-field fixes, do(θ)) and loads it with ``set_state``.

One ``num=1`` Procgen env serves both as the level generator and as the played env: a reset
jumps it to the vanilla level, edits the decoded state and loads the result back.

Observation: the 64×64×3 uint8 frame; actions ``Discrete(15)``. ``info`` on reset and on every
step: ``task``, ``level_seed`` (the ParametricEnv contract), ``measured_task`` (θ read back from
the level's state) and ``prev_level_complete`` (Procgen's success flag, set on the step that
completes the level). Procgen ends an episode at the game's timeout itself: that end is
``truncated``, every other end ``terminated``. After an episode ends Procgen has already moved
on to an unrelated level: call ``reset`` (the observation of the done step is that level's
first frame; Procgen never shows an episode's last frame).

Example:
    >>> env = ParametricProcgenEnv("Leaper")
    >>> obs, info = env.reset(options={"task": {"road_lanes": 1, "water_lanes": 2}, "level_seed": 0})
    >>> obs.shape, info["task"].tolist(), info["measured_task"].tolist(), info["level_seed"]
    ((64, 64, 3), [1.0, 2.0], [1.0, 2.0], 0)
    >>> env.close()
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from curriculum_envs.parametric import ParametricEnv
from curriculum_envs.procgen_suite.levels import GameSpec, LevelGenerator
from curriculum_envs.procgen_suite.vector import ACTION_SPACE, OBSERVATION_SPACE, check_procgen_options, resolve_spec

__all__ = ["ParametricProcgenEnv"]

_LEVEL_SEED_BOUND = 2**31 - 1


class ParametricProcgenEnv(ParametricEnv):
    """One Procgen game whose task θ and level seed are chosen at reset.

    Args:
        game: a GameSpec or its name (``"Leaper"``, ``"maze"``).
        distribution_mode: ``"easy"`` or ``"hard"`` (the task space follows, Tables 5-8).
        render_mode: ``None`` or ``"rgb_array"`` (Procgen's 512×512 frame).
        **procgen_options: ``center_agent``, ``use_backgrounds``, ``use_monochrome_assets``,
            ``restrict_themes``, ``paint_vel_info``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, game: str | GameSpec = "Leaper", distribution_mode: str = "easy", render_mode: str | None = None, **procgen_options: Any) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.game_spec = resolve_spec(game)
        self.distribution_mode = distribution_mode
        space = self.game_spec.task_space(distribution_mode)
        options = check_procgen_options(procgen_options)
        # a small cache: one per env, and a vector of single envs holds many of them
        self.generator = LevelGenerator(self.game_spec, distribution_mode, cache_size=64, render_mode=render_mode, **options)
        self.procgen = self.generator.env
        self.metadata = {**type(self).metadata, "task_space": space}
        self.observation_space = OBSERVATION_SPACE
        self.action_space = ACTION_SPACE
        self.render_mode = render_mode
        self.max_episode_steps = self.game_spec.max_episode_steps
        self.measured_task: np.ndarray | None = None
        self._action = np.zeros(1, dtype=np.int32)
        self._length = 0
        self._needs_reset = True

    def reset(self, *, seed: int | None = None, options: Mapping[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start task θ (``options["task"]``, default θ_t) on level ``options["level_seed"]``.

        Without a level seed one is drawn from the env's generator (seeded by ``seed``) and
        reported in ``info["level_seed"]``, so every episode can be replayed.
        """
        theta, level_seed = self.begin_task(seed, options)
        if level_seed is None:
            level_seed = int(self.np_random.integers(_LEVEL_SEED_BOUND))
            self.current_level_seed = level_seed
        level = self.generator.make(theta, level_seed)
        self.procgen.call_c_func("set_state", 0, level.state, len(level.state))
        self.measured_task = level.measured_task
        self._length = 0
        self._needs_reset = False
        _, ob, _ = self.procgen.observe()
        info = {**self.task_info(), "measured_task": level.measured_task.copy(), "procgen_seed": level.procgen_seed}
        return ob["rgb"][0], {**info, "prev_level_complete": False}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError("call reset() before step(): the episode has ended (or never started)")
        self._action[0] = int(action)
        self.procgen.act(self._action)
        rew, ob, first = self.procgen.observe()
        self._length += 1
        complete = bool(self.procgen._info["prev_level_complete"][0])
        done = bool(first[0])
        truncated = done and not complete and self._length >= self.max_episode_steps
        terminated = done and not truncated
        self._needs_reset = done
        info = {**self.task_info(), "measured_task": self.measured_task.copy(), "prev_level_complete": complete}
        return ob["rgb"][0], float(rew[0]), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        return self.procgen.get_info()[0]["rgb"]

    def close(self) -> None:
        self.generator.close()
        super().close()
