"""A single Procgen game as a :class:`~curriculum_envs.parametric.ParametricEnv` (``gymnasium.make``).

* :class:`ParametricProcgenEnv` — ``reset(options={"task": θ, "level_seed": s})`` builds the
  θ-level (seed jump, stale-field fixes, do(θ)) and loads it with ``set_state``.

One ``num=1`` Procgen env serves both as the level generator and as the played env: a reset
jumps it to the vanilla level, edits the decoded state and loads the result back.

Observation: the 64×64×3 uint8 frame; actions ``Discrete(15)``. ``info`` on reset and on every
step: ``task``, ``level_seed`` (the ParametricEnv contract), ``measured_task`` (θ read back from
the level's state) and ``prev_level_complete`` (Procgen's success flag, set on the step that
completes the level); on reset also ``procgen_seed``, the vanilla level the θ-level was built
from (not the level seed itself where the game chooses it: Maze's candidate of that size,
Leaper's lane-free base). Procgen ends an episode at the game's timeout itself: that end is
``truncated``, every other end ``terminated``. After an episode ends Procgen has already moved
on to an unrelated level: call ``reset`` (the observation of the done step is that level's
first frame; Procgen never shows an episode's last frame).

A game with a per-step rule (``GameSpec.step_hook``: Plunder's juice penalty, FruitBot-T's
health) gets its hook applied after every step, exactly as in the native vector env: the hook
may correct the reward, end the episode (``terminated``; Procgen's level is then abandoned and
``reset`` builds the next one), replace the step by a replay, paint the frame, and add info keys.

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

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND, ParametricEnv
from curriculum_envs.procgen_suite.hooks import StepOutcome
from curriculum_envs.procgen_suite.interface import (
    ACTION_SPACE,
    OBSERVATION_SPACE,
    RENDER_FPS,
    check_actions,
    check_procgen_options,
    resolve_spec,
)
from curriculum_envs.procgen_suite.levels import GameSpec, LevelGenerator

__all__ = ["ParametricProcgenEnv"]


def _procgen_options(owner: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`check_procgen_options`, with a keyword Procgen does not know refused as Python
    words it ("got an unexpected keyword argument 'frameskip'"): clients such as TorchRL's
    ``GymEnv`` pass Atari's ``frameskip`` and drop it (skipping frames themselves) only on that
    message."""
    unexpected = [name for name in options if not _is_procgen_option(name)]
    if unexpected:
        try:
            check_procgen_options(options)
        except TypeError as exc:
            raise TypeError(f"{owner}.__init__() got an unexpected keyword argument {unexpected[0]!r}: {exc}") from None
    return check_procgen_options(options)


def _is_procgen_option(name: str) -> bool:
    try:
        check_procgen_options({name: True})
    except TypeError:
        return False
    return True


class ParametricProcgenEnv(ParametricEnv):
    """One Procgen game whose task θ and level seed are chosen at reset.

    Args:
        game: a GameSpec or its name (``"Leaper"``, ``"maze"``).
        distribution_mode: ``"easy"`` or ``"hard"`` (the task space follows, Tables 5-8).
        render_mode: ``None`` or ``"rgb_array"`` (Procgen's 512×512 frame).
        **procgen_options: ``center_agent``, ``use_backgrounds``, ``use_monochrome_assets``,
            ``restrict_themes``, ``paint_vel_info``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS}

    def __init__(
        self,
        game: str | GameSpec = "Leaper",
        distribution_mode: str = "easy",
        render_mode: str | None = None,
        **procgen_options: Any,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.game_spec = resolve_spec(game)
        self.distribution_mode = distribution_mode
        space = self.game_spec.task_space(distribution_mode)
        options = _procgen_options(type(self).__name__, procgen_options)
        # a small cache: one per env, and a vector of single envs holds many of them
        self.generator = LevelGenerator(
            self.game_spec, distribution_mode, cache_size=64, render_mode=render_mode, **options
        )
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
        self._closed = False
        self._hook = (
            None if self.game_spec.step_hook is None else self.game_spec.step_hook(1, distribution_mode, **options)
        )

    def reset(
        self, *, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start task θ (``options["task"]``, default θ_t) on level ``options["level_seed"]``.

        Without a level seed one is drawn from the env's generator (seeded by ``seed``) and
        reported in ``info["level_seed"]``, so every episode can be replayed.
        """
        self._check_open()
        theta, level_seed = self.begin_task(seed, options)
        if level_seed is None:
            level_seed = int(self.np_random.integers(LEVEL_SEED_DRAW_BOUND))
            self.current_level_seed = level_seed
        level = self.generator.make(theta, level_seed)
        self.procgen.call_c_func("set_state", 0, level.state, len(level.state))
        self.measured_task = level.measured_task
        self._length = 0
        self._needs_reset = False
        _, ob, _ = self.procgen.observe()
        info = {**self.task_info(), "measured_task": level.measured_task.copy(), "procgen_seed": level.procgen_seed}
        info["prev_level_complete"] = False
        if self._hook is None:
            return ob["rgb"][0], info
        self._hook.start(0, level.measured_task, level.state)
        return self._paint(ob["rgb"][0]), self._hook_info(info)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._check_open()
        if self._needs_reset:
            raise RuntimeError("call reset() before step(): the episode has ended (or never started)")
        self._action[:] = check_actions(action, 1)
        self.procgen.act(self._action)
        rew, ob, first = self.procgen.observe()
        self._length += 1
        if self._hook is None:
            complete = bool(self.procgen._info["prev_level_complete"][0])
            done = bool(first[0])
            frame = ob["rgb"][0]
        else:  # the game's rule may change the reward, the end and the frame
            outcome = StepOutcome.of(
                self._action, rew, first.astype(bool), self.procgen._info["prev_level_complete"].astype(bool), ob["rgb"]
            )
            self._hook.after_step(self.procgen, outcome)
            complete, done = bool(outcome.complete[0]), bool(outcome.done[0])
            frame = self._paint(outcome.obs[0])
        truncated = done and not complete and self._length >= self.max_episode_steps
        terminated = done and not truncated
        self._needs_reset = done
        info = {**self.task_info(), "measured_task": self.measured_task.copy(), "prev_level_complete": complete}
        if self._hook is not None:
            info = self._hook_info(info)
        return frame, float(rew[0]), terminated, truncated, info

    def _paint(self, frame: np.ndarray) -> np.ndarray:
        frame = np.array(frame)  # a writable copy
        self._hook.paint(frame[None], np.zeros(1, dtype=np.int64))
        return frame

    def _hook_info(self, info: dict[str, Any]) -> dict[str, Any]:
        for key, value in self._hook.info().items():
            info[key] = value[0].item()
        return info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        frame = self.procgen.get_info()[0]["rgb"]
        return frame if self._hook is None else self._paint(frame)

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"{type(self).__name__}({self.game_spec.name}) is closed; make a new env")

    def __reduce_ex__(self, protocol: Any) -> Any:
        raise TypeError(
            f"{type(self).__name__}({self.game_spec.name}) cannot be pickled or copied: it runs a live Procgen "
            "env whose state lives in C. Make a new env (gymnasium.make) and reset it with the same "
            "options={'task': ..., 'level_seed': ...} to play the same level."
        )

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._hook is not None:
            self._hook.close()
        self.generator.close()
        super().close()
