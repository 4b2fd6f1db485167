"""Every Gymnasium id of the package, as data: ids and ``"module:function"`` entry points.

:func:`register_envs` registers them (``import curriculum_envs`` calls it); nothing here imports
a domain, so registering costs no game module, no MiniGrid, no Procgen, no Box2D: each loads
when an env of its id is made. Every spec is plain data, so ``EnvSpec.to_json()`` works for all.

Each domain has a ``Parametric<Domain>-v0`` id (the env whose task is chosen at reset) and a
``Curriculum<Domain>-v0`` id (a teacher embedded: :func:`~curriculum_envs.registry.make_curriculum_env`,
and for ``gymnasium.make_vec`` a vector entry point with one teacher for all slots). A
parametric id may name a ``vector_entry_point`` of its own (a batched
:class:`~curriculum_envs.slots.SlotVectorEnv`): ``make_vec`` of its curriculum id then runs the
curriculum over that env instead of gymnasium's sync/async vector env of single envs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

__all__ = [
    "EnvRegistration",
    "ENV_REGISTRATIONS",
    "PROCGEN_GAMES",
    "PROCGEN_TERMINAL_GAMES",
    "BIPEDAL_ZERO_SHOT_IDS",
    "register_envs",
    "env_ids",
]

CURRICULUM_ENTRY_POINT = "curriculum_envs.registry:make_curriculum_env"
CURRICULUM_VECTOR_ENTRY_POINT = "curriculum_envs.registry:make_curriculum_vector_env"


@dataclass(frozen=True)
class EnvRegistration:
    """One ``gymnasium.register`` call, as data."""

    id: str
    entry_point: str
    vector_entry_point: str | None = None
    kwargs: dict[str, Any] = field(default_factory=dict)
    max_episode_steps: int | None = None
    reward_threshold: float | None = None
    disable_env_checker: bool = False

    def register(self) -> None:
        """Register this id with Gymnasium, unless it already is (importing the package twice, or a
        worker process that imported it, must not fail or replace a registration)."""
        if self.id not in gym.registry:
            gym.register(
                self.id,
                entry_point=self.entry_point,
                vector_entry_point=self.vector_entry_point,
                kwargs=dict(self.kwargs),
                max_episode_steps=self.max_episode_steps,
                reward_threshold=self.reward_threshold,
                disable_env_checker=self.disable_env_checker,
            )


def domain(
    name: str,
    entry_point: str,
    *,
    vector_entry_point: str | None = None,
    curriculum_vector_entry_point: str = CURRICULUM_VECTOR_ENTRY_POINT,
    kwargs: dict[str, Any] | None = None,
    max_episode_steps: int | None = None,
    reward_threshold: float | None = None,
) -> list[EnvRegistration]:
    """The two ids of a domain: ``Parametric<name>-v0`` and ``Curriculum<name>-v0``."""
    parametric_id = f"Parametric{name}-v0"
    return [
        EnvRegistration(
            parametric_id,
            entry_point,
            vector_entry_point=vector_entry_point,
            kwargs=dict(kwargs or {}),
            max_episode_steps=max_episode_steps,
            reward_threshold=reward_threshold,
        ),
        EnvRegistration(
            f"Curriculum{name}-v0",
            CURRICULUM_ENTRY_POINT,
            vector_entry_point=curriculum_vector_entry_point,
            kwargs={"base_id": parametric_id},
            # the parametric env already enforces its own checks; avoid a second passive checker
            disable_env_checker=True,
        ),
    ]


# ------------------------------------------------------------------------------ MultiRoom
MULTIROOM = domain(
    "MultiRoom",
    "curriculum_envs.multiroom:ParametricMultiRoom",
    # the batched MultiRoom (a SlotVectorEnv), also what make_vec("CurriculumMultiRoom-v0") runs the
    # curriculum over; backend="minigrid" gives gymnasium's vector env of MiniGrid envs instead
    vector_entry_point="curriculum_envs.multiroom_batched:make_multiroom_vector_env",
)

# -------------------------------------------------------------------------- BipedalWalker
BIPEDAL_MAX_EPISODE_STEPS = 2000
"""Episode horizon of every BipedalWalker id here (gymnasium's hardcore horizon); equals
:data:`curriculum_envs.bipedal.MAX_EPISODE_STEPS`."""
BIPEDAL_SOLVED_RETURN = 230.0
"""Equals :data:`curriculum_envs.bipedal.BIPEDAL_SOLVED_RETURN`."""

BIPEDAL_ZERO_SHOT_IDS = {
    "PitGap": "BipedalWalkerPitGap-v0",
    "Roughness": "BipedalWalkerRoughness-v0",
    "Stairs": "BipedalWalkerStairs-v0",
    "Stump": "BipedalWalkerStump-v0",
    "BipedalWalkerMax": "BipedalWalkerMax-v0",
}
"""The zero-shot suite's envs with a fixed θ (:data:`curriculum_envs.bipedal.ZERO_SHOT_SUITE`)."""

BIPEDAL = [
    *domain(
        "BipedalWalker",
        "curriculum_envs.bipedal:ParametricBipedalWalker",
        max_episode_steps=BIPEDAL_MAX_EPISODE_STEPS,
        reward_threshold=BIPEDAL_SOLVED_RETURN,
    ),
    *(
        EnvRegistration(
            env_id,
            "curriculum_envs.bipedal:make_zero_shot_env",
            kwargs={"name": name},
            max_episode_steps=BIPEDAL_MAX_EPISODE_STEPS,
            reward_threshold=BIPEDAL_SOLVED_RETURN,
        )
        for name, env_id in BIPEDAL_ZERO_SHOT_IDS.items()
    ),
]

# ------------------------------------------------------------------------------- Procgen
PROCGEN_GAMES = (
    "Leaper", "Maze", "BigFish", "BossFight", "Chaser", "Dodgeball", "Miner", "StarPilot", "Jumper", "Climber",
    "CaveFlyer", "FruitBot", "CoinRun", "Ninja", "Heist", "Plunder",
)  # fmt: skip
"""The games of the Procgen Curriculum Suite (the keys of
:data:`curriculum_envs.procgen_suite.games.GAME_SPECS`)."""

PROCGEN_TERMINAL_GAMES = (
    "BigFish", "BossFight", "CaveFlyer", "Chaser", "Climber", "Dodgeball", "FruitBot", "Miner", "Plunder", "StarPilot",
)  # fmt: skip
"""The games with intermediate rewards, which get ``<Game>Terminal`` ids (App. E.2;
:data:`curriculum_envs.procgen_suite.games.terminal_ids.TERMINAL_GAMES`)."""

PROCGEN = [
    *(
        registration
        for name in PROCGEN_GAMES
        for registration in domain(
            name,
            "curriculum_envs.procgen_suite.single:ParametricProcgenEnv",
            kwargs={"game": name},  # Procgen ends episodes at the game's own timeout: no TimeLimit
            curriculum_vector_entry_point="curriculum_envs.procgen_suite.vector:make_procgen_curriculum_vector_env",
        )
    ),
    *(
        registration
        for name in PROCGEN_TERMINAL_GAMES
        for registration in domain(
            f"{name}Terminal",
            "curriculum_envs.procgen_suite.games.terminal_ids:make_parametric_terminal",
            kwargs={"game": name},
            curriculum_vector_entry_point="curriculum_envs.procgen_suite.games.terminal_ids:make_terminal_curriculum_vector_env",
        )
    ),
]

ENV_REGISTRATIONS: tuple[EnvRegistration, ...] = (*MULTIROOM, *BIPEDAL, *PROCGEN)
"""Every id of the package, in registration order."""


def register_envs() -> list[str]:
    """Register every id of :data:`ENV_REGISTRATIONS` (idempotent); returns them."""
    for registration in ENV_REGISTRATIONS:
        registration.register()
    return env_ids()


def env_ids(prefix: str = "") -> list[str]:
    """The ids of :data:`ENV_REGISTRATIONS` whose name starts with ``prefix``."""
    return [r.id for r in ENV_REGISTRATIONS if r.id.startswith(prefix)]
