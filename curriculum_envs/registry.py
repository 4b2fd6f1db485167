"""Gymnasium registration: ``Parametric<Domain>-v0`` and ``Curriculum<Domain>-v0`` ids.

* :func:`register_domain` — register a parametric env id and its curriculum twin (single-env
  entry point plus a vector entry point for ``gymnasium.make_vec``).
* :func:`make_curriculum_env` / :func:`make_curriculum_vector_env` — the entry points.
* :func:`curriculum_ids` — the ids registered by this package.

``gymnasium.make_vec("Curriculum...-v0", num_envs=32, teacher="curate")`` uses the vector entry
point and builds ONE :class:`~curriculum_envs.curriculum.CurriculumVectorEnv` whose single
teacher serves all sub-envs; ``asynchronous=True`` puts the sub-envs in worker processes.
Gymnasium's explicit ``vectorization_mode="sync"/"async"`` instead builds ``num_envs``
independent single curriculum envs, each with its own teacher: that case is detected and warned
about, so nobody trains with 32 independent curricula by accident.
"""

from __future__ import annotations

import sys
import warnings
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
from gymnasium.vector import AutoresetMode

from curriculum_envs.curriculum import CurriculumEnv, CurriculumVectorEnv
from curriculum_envs.errors import UnknownNameError
from curriculum_envs.teachers import Teacher

__all__ = [
    "register_domain",
    "make_curriculum_env",
    "make_curriculum_vector_env",
    "curriculum_ids",
    "IndependentCurriculaWarning",
]

_REGISTERED: list[str] = []


class IndependentCurriculaWarning(UserWarning):
    """A vector env was built from single curriculum envs: each sub-env has its own teacher."""


def _gymnasium_vectorizer_stacklevel() -> int | None:
    """When gymnasium's per-env vectorization (``make_vec`` or an async worker) is building
    this env: the ``stacklevel`` that makes a warning issued in its caller point at the code
    that called ``make_vec`` (so the one warning of all sub-envs is shown once); else None."""
    frame, depth = sys._getframe(2), 2  # the caller of make_curriculum_env is stacklevel 2
    while frame is not None:
        code = frame.f_code
        if code.co_name in ("make_vec", "_async_worker") and "gymnasium" in code.co_filename:
            if code.co_name == "make_vec" and frame.f_back is not None:
                return depth + 1  # make_vec's caller
            return depth  # an async worker has no caller of ours: point at it
        frame, depth = frame.f_back, depth + 1
    return None


def _check_base_id(base_id: str) -> None:
    if base_id not in gym.registry:
        raise UnknownNameError(f"unknown parametric env {base_id!r}; registered: {', '.join(curriculum_ids())}")


def make_curriculum_env(
    base_id: str,
    teacher: str | Teacher = "curate",
    teacher_kwargs: Mapping[str, Any] | None = None,
    seed: int | None = None,
    **env_kwargs: Any,
) -> CurriculumEnv:
    """Entry point of ``Curriculum<Domain>-v0``: a single env with its own teacher."""
    _check_base_id(base_id)
    stacklevel = _gymnasium_vectorizer_stacklevel()
    if stacklevel is not None:
        native = "procgen_suite" in str(gym.spec(base_id).entry_point)
        warnings.warn(
            f"building {base_id.replace('Parametric', 'Curriculum', 1)} inside gymnasium's sync/async vectorization: every "
            "sub-env gets its own independent teacher. For one teacher serving all sub-envs, call "
            "gymnasium.make_vec(id, num_envs=N, teacher=...) without vectorization_mode "
            + ("(one native Procgen env then steps all N slots in Procgen's own threads)." if native else
               "(add asynchronous=True for worker processes)."),
            IndependentCurriculaWarning,
            stacklevel=stacklevel,
        )
    env = gym.make(base_id, **env_kwargs)
    return CurriculumEnv(env, teacher, teacher_kwargs=teacher_kwargs, seed=seed)


def make_curriculum_vector_env(
    base_id: str,
    num_envs: int = 1,
    teacher: str | Teacher = "curate",
    teacher_kwargs: Mapping[str, Any] | None = None,
    asynchronous: bool = False,
    autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    seed: int | None = None,
    vector_kwargs: Mapping[str, Any] | None = None,
    max_episode_steps: int | None = None,
    **env_kwargs: Any,
) -> CurriculumVectorEnv:
    """Vector entry point of ``Curriculum<Domain>-v0``: one teacher for all ``num_envs`` sub-envs."""
    _check_base_id(base_id)
    if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    if max_episode_steps is not None:
        env_kwargs["max_episode_steps"] = max_episode_steps

    def make_sub_env() -> gym.Env:
        return gym.make(base_id, **env_kwargs)

    return CurriculumVectorEnv(
        [make_sub_env] * num_envs,
        teacher,
        teacher_kwargs=teacher_kwargs,
        asynchronous=asynchronous,
        autoreset_mode=autoreset_mode,
        seed=seed,
        vector_kwargs=vector_kwargs,
    )


def register_domain(name: str, entry_point: str, **kwargs: Any) -> tuple[str, str]:
    """Register ``Parametric<name>-v0`` (``entry_point``) and ``Curriculum<name>-v0``.

    ``kwargs`` go to the parametric env's registration (e.g. ``max_episode_steps``).
    Returns the two ids.
    """
    parametric_id, curriculum_id = f"Parametric{name}-v0", f"Curriculum{name}-v0"
    if parametric_id not in gym.registry:
        gym.register(parametric_id, entry_point=entry_point, **kwargs)
        _REGISTERED.append(parametric_id)
    if curriculum_id not in gym.registry:
        gym.register(
            curriculum_id,
            entry_point="curriculum_envs.registry:make_curriculum_env",
            vector_entry_point="curriculum_envs.registry:make_curriculum_vector_env",
            kwargs={"base_id": parametric_id},
            # the parametric env already enforces its own checks; avoid a second passive checker
            disable_env_checker=True,
        )
        _REGISTERED.append(curriculum_id)
    return parametric_id, curriculum_id


def curriculum_ids() -> list[str]:
    """Every env id this package registered."""
    return list(_REGISTERED)


# make_vec of the parametric id: the batched MultiRoom (backend="minigrid": Sync/Async MiniGrid envs)
register_domain(
    "MultiRoom",
    "curriculum_envs.multiroom:ParametricMultiRoom",
    vector_entry_point="curriculum_envs.multiroom_batched:make_multiroom_vector_env",
)

# BipedalWalker (8-D terrain space) and its zero-shot suite; imports lazily, needs the box2d extra
# only when an env is made.
from curriculum_envs.bipedal import register_bipedal_envs  # noqa: E402

register_bipedal_envs()

# The Procgen Curriculum Suite (ParametricLeaper-v0, CurriculumLeaper-v0, ...): registered
# whether or not the procgen extra is installed, so that making an env without it says what to
# install instead of "doesn't exist"; procgen itself is imported only when an env is made.
from curriculum_envs.procgen_suite.registry import register_procgen_envs  # noqa: E402

register_procgen_envs()
