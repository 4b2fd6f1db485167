"""What every Procgen env of the suite shares: its spaces, options, actions and game lookup.

Both the single env (:mod:`~curriculum_envs.procgen_suite.single`) and the native vector env
(:mod:`~curriculum_envs.procgen_suite.vector`) read their checks from here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from curriculum_envs.procgen_suite.levels import GameSpec

__all__ = [
    "OBSERVATION_SPACE", "ACTION_SPACE", "RENDER_FPS", "resolve_spec", "check_procgen_options", "check_actions",
]  # fmt: skip

OBSERVATION_SPACE = spaces.Box(0, 255, shape=(64, 64, 3), dtype=np.uint8)
"""Every Procgen game: a 64×64 RGB frame."""
ACTION_SPACE = spaces.Discrete(15)
"""Every Procgen game: 15 actions (8 directions, 6 special keys, no-op)."""
RENDER_FPS = 15
"""Procgen's own frame rate for videos (its interactive viewer runs at 15 frames per second)."""

_PROCGEN_OPTIONS = frozenset(
    {"center_agent", "use_backgrounds", "use_monochrome_assets", "restrict_themes", "paint_vel_info"}
)


def resolve_spec(game: str | GameSpec) -> GameSpec:
    """A GameSpec from itself, a domain name (``"Leaper"``), a Procgen name or an env id."""
    if isinstance(game, GameSpec):
        return game
    from curriculum_envs.procgen_suite.games import GAME_SPECS  # every game module: loaded when an env is made

    if isinstance(game, str):
        key = game.removeprefix("Parametric").removeprefix("Curriculum").split("-")[0].lower()
        for spec in GAME_SPECS.values():
            if key in (spec.name.lower(), spec.game):
                return spec
    raise ValueError(f"unknown Procgen curriculum game {game!r}; known: {', '.join(GAME_SPECS)}")


def check_procgen_options(options: Mapping[str, Any]) -> dict[str, Any]:
    """The Procgen options as bools, or a clear error naming what is unknown or not a bool."""
    unknown = sorted(set(options) - _PROCGEN_OPTIONS)
    if unknown:
        raise TypeError(
            f"unknown Procgen options {unknown}; supported: {sorted(_PROCGEN_OPTIONS)} "
            "(levels are chosen by the task and level seed, not num_levels / start_level)"
        )
    not_bool = {k: v for k, v in options.items() if not isinstance(v, (bool, np.bool_))}
    if not_bool:
        raise TypeError(f"Procgen options are True or False, got {not_bool}")
    return {k: bool(v) for k, v in options.items()}


def check_actions(actions: Any, count: int) -> np.ndarray:
    """``count`` Procgen actions as int32, or a clear error: whole numbers in 0 … 14.

    Procgen reads −1 as "force a reset" and casts whatever it gets to an int, so a float
    action (a policy's raw output) would be silently truncated: non-integral values are refused.
    """
    array = np.asarray(actions)
    if array.size != count:
        raise ValueError(
            f"step got {array.size} actions for {count} slot{'s' if count != 1 else ''}; expected one per slot"
        )
    array = array.reshape(count)
    if not (np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.bool_)):
        if not np.issubdtype(array.dtype, np.floating):
            raise TypeError(
                f"Procgen actions are integers 0 to {ACTION_SPACE.n - 1}, got {array.dtype} values {array.tolist()[:4]}"
            )
        fractional = array[~np.isfinite(array) | (array != np.round(array))]
        if fractional.size:
            raise ValueError(
                f"action {fractional[0]!r} is not a whole number; Procgen's actions are 0 to {ACTION_SPACE.n - 1}"
            )
    if array.min() < 0 or array.max() >= ACTION_SPACE.n:  # Procgen reads −1 as "force a reset"
        bad = array[(array < 0) | (array >= ACTION_SPACE.n)][0]
        raise ValueError(
            f"action {int(bad)} is outside Procgen's {ACTION_SPACE.n} actions; expected 0 to {ACTION_SPACE.n - 1}"
        )
    return array.astype(np.int32, copy=False)
