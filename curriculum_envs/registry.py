"""The entry points of the ``Curriculum<Domain>-v0`` ids, and :func:`register_domain` for new domains.

* :func:`make_curriculum_env` / :func:`make_curriculum_vector_env` — the entry points.
* :func:`register_domain` — register a parametric env id of your own and its curriculum twin.
* :func:`curriculum_ids` — the ids registered by this package (the data: :mod:`curriculum_envs.env_ids`).

``gymnasium.make_vec("Curriculum...-v0", num_envs=32, teacher="curate")`` uses the vector entry
point and builds ONE :class:`~curriculum_envs.curriculum.CurriculumVectorEnv` whose single
teacher serves all sub-envs. A domain with a batched vector env of its own (MultiRoom) runs the
curriculum over it; ``backend="minigrid"``, ``asynchronous=True`` (sub-envs in worker processes)
or ``max_episode_steps`` (a ``TimeLimit``) give gymnasium's vector env of single envs instead.
Gymnasium's explicit ``vectorization_mode="sync"/"async"`` instead builds ``num_envs``
independent single curriculum envs, each with its own teacher, and so do SB3's ``DummyVecEnv`` /
``SubprocVecEnv`` / ``make_vec_env`` over the id: those cases are detected and warned about
(:class:`IndependentCurriculaWarning`), so nobody trains with 32 independent curricula by accident.
"""

from __future__ import annotations

import difflib
import inspect
import sys
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
from gymnasium.vector import AutoresetMode

from curriculum_envs.curriculum import CurriculumEnv, CurriculumVectorEnv
from curriculum_envs.env_ids import domain, env_ids
from curriculum_envs.errors import UnknownNameError, UnknownSettingError
from curriculum_envs.teachers import Teacher

__all__ = [
    "register_domain",
    "make_curriculum_env",
    "make_curriculum_vector_env",
    "curriculum_ids",
    "IndependentCurriculaWarning",
    "env_settings",
]

_REGISTERED: list[str] = []  # ids of domains registered with register_domain

_BACKENDS = {"ParametricMultiRoom-v0": ("batched", "minigrid")}
"""Per parametric id with a batched vector env of its own, the ``backend=`` names it takes: the
batched env first (the default), then the one that asks for gymnasium's vector env of single envs
(``"minigrid"``: MiniGrid objects, reachable with ``call`` / ``get_attr``)."""


def _uses_native_slots(base_id: str, env_kwargs: Mapping[str, Any], asynchronous: bool) -> bool:
    """Whether ``make_vec(Curriculum…)`` runs over the domain's own batched vector env.

    It does whenever the parametric id has one, unless ``backend`` names the single-env backend,
    ``asynchronous=True`` asks for worker processes or ``max_episode_steps`` asks for a ``TimeLimit``
    (neither exists inside one batched env): those run over gymnasium's vector env of single envs.
    """
    backend, names = env_kwargs.get("backend"), _BACKENDS.get(base_id, ())
    if backend is not None and backend not in names:
        expected = ", ".join(repr(b) for b in names) or "none (this domain has one backend)"
        raise ValueError(f"{base_id}: backend must be one of {expected}, got {backend!r}")
    wants_single_envs = asynchronous or env_kwargs.get("max_episode_steps") is not None
    if gym.spec(base_id).vector_entry_point is None or (names and backend == names[1]):
        return False
    if backend is not None and wants_single_envs:  # the batched backend, named explicitly
        what = "asynchronous=True" if asynchronous else f"max_episode_steps={env_kwargs['max_episode_steps']!r}"
        raise ValueError(
            f"{base_id}: backend={backend!r} steps every slot in one process with its own horizon, so {what} does not "
            f"apply; use backend={names[1]!r} for it"
        )
    return not wants_single_envs


class IndependentCurriculaWarning(UserWarning):
    """A vector env was built from single curriculum envs: each sub-env has its own teacher."""


_VECTORIZERS: dict[tuple[str, str], Callable[[dict[str, Any]], Any]] = {
    ("make_vec", "gymnasium/envs/registration.py"): lambda local: local.get("num_envs"),
    ("__init__", "stable_baselines3/common/vec_env/dummy_vec_env.py"): lambda local: len(local.get("env_fns") or ()),
    ("make_vec_env", "stable_baselines3/common/env_util.py"): lambda local: local.get("n_envs"),
}
"""Functions that build several copies of one env in this process, each read for how many."""

_WORKERS = frozenset(
    {
        ("_async_worker", "gymnasium/vector/async_vector_env.py"),
        ("_worker", "stable_baselines3/common/vec_env/subproc_vec_env.py"),
    }
)
"""Worker-process loops of gymnasium's AsyncVectorEnv and SB3's SubprocVecEnv."""


def _where(code: Any) -> tuple[str, str]:
    return code.co_name, code.co_filename.replace("\\", "/")


def _vectorizer_stacklevel() -> int | None:
    """When a per-env vectorizer (gymnasium's ``make_vec`` or async worker, SB3's
    ``DummyVecEnv`` / ``make_vec_env`` or ``SubprocVecEnv`` worker) is building this env among
    others: the ``stacklevel`` that makes a warning issued in its caller point at the code that
    called the vectorizer (so the one warning of all sub-envs is shown once); else None. A
    vectorizer of one env builds one teacher, as it should: no warning."""
    frame, depth = sys._getframe(2), 2  # the caller of make_curriculum_env is stacklevel 2
    outermost: tuple[int, Any] | None = None
    while frame is not None:
        name, filename = _where(frame.f_code)
        if any(name == n and filename.endswith(f) for n, f in _WORKERS):
            return depth  # a worker has no caller of ours: point at it
        for (n, f), count in _VECTORIZERS.items():
            if name == n and filename.endswith(f):
                outermost = (depth, count(frame.f_locals))
        frame, depth = frame.f_back, depth + 1
    if outermost is None:
        return None
    depth, count = outermost
    if isinstance(count, int) and count <= 1:
        return None
    return depth + 1  # the vectorizer's caller


def _gymnasium_make_time_limit() -> int | None:
    """The ``max_episode_steps`` of the ``gymnasium.make`` call building this env, if any.

    ``gymnasium.make(id, max_episode_steps=N)`` wraps whatever the entry point returns in a
    ``TimeLimit``: outside the curriculum layer, whose teacher would then never hear of the
    episodes it truncates. The entry point reads N here and puts the limit inside instead (the
    outer one, at the same N, then changes nothing)."""
    frame = sys._getframe(2)
    while frame is not None:
        code = frame.f_code
        if code.co_name == "make" and "gymnasium" in code.co_filename and code.co_filename.endswith("registration.py"):
            limit = frame.f_locals.get("max_episode_steps")
            return limit if isinstance(limit, int) and not isinstance(limit, bool) and limit > 0 else None
        frame = frame.f_back
    return None


def _check_base_id(base_id: str) -> None:
    if base_id not in gym.registry:
        raise UnknownNameError(f"unknown parametric env {base_id!r}; registered: {', '.join(curriculum_ids())}")


_MAKE_SETTINGS = frozenset({"max_episode_steps", "disable_env_checker"})
"""What ``gymnasium.make`` reads itself before the entry point sees the rest."""


def _keyword_names(creator: Any) -> frozenset[str] | None:
    """The keywords ``creator`` (a class or function) takes, following ``**kwargs`` up a class's
    MRO to the ``__init__`` that closes them; None when they stay open (any keyword may be read)."""
    names: set[str] = set()
    functions = (
        [c.__dict__["__init__"] for c in creator.__mro__ if "__init__" in c.__dict__]
        if inspect.isclass(creator)
        else [creator]
    )
    for function in functions:
        try:
            parameters = inspect.signature(function).parameters.values()
        except (TypeError, ValueError):
            return None
        kinds = {p.kind for p in parameters}
        names.update(
            p.name for p in parameters if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name != "self"
        )
        if inspect.Parameter.VAR_KEYWORD not in kinds:
            return frozenset(names)
    return None


def env_settings(env_id: str) -> frozenset[str] | None:
    """The keyword settings ``gymnasium.make(env_id, ...)`` accepts: ``gymnasium.make``'s own and
    its entry point's (less the ``fixed_settings`` an env class declares it refuses), or None when
    the entry point takes any keyword (it then checks them itself).

    Example:
        >>> sorted(env_settings("ParametricBipedalWalker-v0"))
        ['disable_env_checker', 'fixed_task', 'max_episode_steps', 'render_mode']
    """
    entry_point = gym.spec(env_id).entry_point
    try:
        creator = gym.envs.registration.load_env_creator(entry_point) if isinstance(entry_point, str) else entry_point
    except (ImportError, AttributeError, ValueError):
        return None
    names = _keyword_names(creator)
    if names is None:
        return None
    return (names - frozenset(getattr(creator, "fixed_settings", ()))) | _MAKE_SETTINGS


def _check_env_kwargs(base_id: str, env_kwargs: Mapping[str, Any]) -> None:
    """Refuse settings the parametric env does not take, naming them and the accepted ones, before
    any env is built (minigrid's ``__init__() got an unexpected keyword argument`` names neither
    the id nor what it takes; in a worker process it ends the worker)."""
    accepted = env_settings(base_id)
    unknown = sorted(set(env_kwargs) - accepted) if accepted is not None else []
    if unknown:
        close = [match for key in unknown for match in difflib.get_close_matches(key, accepted, n=1)]
        hint = f" (did you mean {', '.join(repr(m) for m in close)}?)" if close else ""
        raise UnknownSettingError(
            f"{base_id} takes no setting {', '.join(repr(k) for k in unknown)}{hint}; it accepts {sorted(accepted)}"
        )


def make_curriculum_env(
    base_id: str,
    teacher: str | Teacher = "curate",
    teacher_kwargs: Mapping[str, Any] | None = None,
    seed: int | None = None,
    **env_kwargs: Any,
) -> CurriculumEnv:
    """Entry point of ``Curriculum<Domain>-v0``: a single env with its own teacher."""
    _check_base_id(base_id)
    _check_env_kwargs(base_id, env_kwargs)
    stacklevel = _vectorizer_stacklevel()
    if stacklevel is not None:
        native = "procgen_suite" in str(gym.spec(base_id).entry_point)
        warnings.warn(
            f"building {base_id.replace('Parametric', 'Curriculum', 1)} inside a per-env vectorization (gymnasium's "
            "sync/async vectorization_mode, SB3's DummyVecEnv / SubprocVecEnv / make_vec_env): every sub-env gets its "
            "own independent teacher. For one teacher serving all sub-envs, call "
            "gymnasium.make_vec(id, num_envs=N, teacher=...) without vectorization_mode "
            + (
                "(one native Procgen env then steps all N slots in Procgen's own threads)"
                if native
                else "(add asynchronous=True for worker processes)"
            )
            + "; for SB3, curriculum_envs.integrations.sb3.make_sb3_vec_env(id, num_envs=N, ...).",
            IndependentCurriculaWarning,
            stacklevel=stacklevel,
        )
    limit = _gymnasium_make_time_limit()
    env = gym.make(base_id, **env_kwargs) if limit is None else gym.make(base_id, max_episode_steps=limit, **env_kwargs)
    return CurriculumEnv(env, teacher, teacher_kwargs=teacher_kwargs, seed=seed)


class _SubEnv:
    """``gym.make(base_id, **kwargs)`` as a picklable module-level callable: a worker process that
    starts from a fresh interpreter (spawn, forkserver) imports this package, and with it the
    ids, when it unpickles the constructor."""

    def __init__(self, base_id: str, kwargs: dict[str, Any]) -> None:
        self.base_id, self.kwargs = base_id, kwargs

    def __call__(self) -> gym.Env:
        return gym.make(self.base_id, **self.kwargs)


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
    if _uses_native_slots(base_id, env_kwargs, asynchronous):
        env_kwargs.pop("backend", None)
        slots = gym.make_vec(base_id, num_envs=num_envs, vectorization_mode="vector_entry_point", **env_kwargs)
        return CurriculumVectorEnv(
            slots, teacher, teacher_kwargs=teacher_kwargs, autoreset_mode=autoreset_mode, seed=seed
        )

    env_kwargs.pop("backend", None)
    _check_env_kwargs(base_id, env_kwargs)
    return CurriculumVectorEnv(
        [_SubEnv(base_id, dict(env_kwargs))] * num_envs,
        teacher,
        teacher_kwargs=teacher_kwargs,
        asynchronous=asynchronous,
        autoreset_mode=autoreset_mode,
        seed=seed,
        vector_kwargs=vector_kwargs,
    )


def register_domain(name: str, entry_point: str | Any, **kwargs: Any) -> tuple[str, str]:
    """Register ``Parametric<name>-v0`` (``entry_point``) and ``Curriculum<name>-v0``.

    ``kwargs`` go to the parametric env's registration (``max_episode_steps``,
    ``reward_threshold``, ``vector_entry_point``, ``kwargs``). Returns the two ids.
    """
    parametric, curriculum = domain(name, "unused")
    if parametric.id not in gym.registry:
        gym.register(parametric.id, entry_point=entry_point, **kwargs)
    curriculum.register()
    for env_id in (parametric.id, curriculum.id):
        if env_id not in _REGISTERED and env_id not in env_ids():
            _REGISTERED.append(env_id)
    return parametric.id, curriculum.id


def curriculum_ids() -> list[str]:
    """Every env id this package registered (its own and those of :func:`register_domain`)."""
    return env_ids() + list(_REGISTERED)
