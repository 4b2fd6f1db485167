"""Past one process and one machine: a teacher hosted in a Ray actor, shared by env workers.

* :class:`TeacherActor` — the actor's body: builds any teacher inside the actor (from a name, a
  ``Teacher`` class or a ready instance, a task space and keyword arguments) and serves the
  :class:`~curriculum_envs.teachers.Teacher` interface. An actor runs one call at a time, so the
  teacher's state stays consistent however many workers talk to it.
* :data:`RayTeacher` — :class:`TeacherActor` as a Ray actor class: ``RayTeacher.remote("curate",
  space, seed=0)``; ``RayTeacher.options(name=..., get_if_exists=True)`` for a named actor.
* :class:`RemoteTeacher` — the client side, itself a ``Teacher``: pass it as ``teacher=`` to
  ``CurriculumVectorEnv`` / ``CurriculumEnv`` / ``gymnasium.make_vec`` in any process of the Ray
  cluster, on any machine; those wrappers work unchanged.
* :func:`host_teacher` — create (or find) the actor and return a ``RemoteTeacher`` for it. Finding
  a named actor that runs a different teacher (another teacher name, task space, or explicitly
  given settings or seed) raises :class:`TeacherMismatchError` instead of silently handing back
  the running one; to attach to whatever runs under a name, use ``RemoteTeacher.from_name``.

Data path, as with a local teacher, one hop each way: env worker → wrapper (records the episode)
→ ``RemoteTeacher.observe`` → actor; actor → ``RemoteTeacher.sample_level`` → wrapper → env.
``observe``, ``observe_score`` and ``abandon`` are sent without waiting; the next call that needs
an answer (``sample_level`` after an episode ends) collects them, so each finished episode costs
one round trip and errors in the actor still surface in the worker. Ray runs the calls of one
caller in the order they were sent, so a worker's next task is drawn after its last episode was
learned from.

Seeding: a shared teacher is seeded once, where it is created (``seed=``). A worker's
``env.reset(seed=s)`` seeds its own level seeds; it reaches the shared teacher only with
``RemoteTeacher(handle, forward_reseed=True)`` (otherwise every worker's reset would re-seed the
curriculum of all of them).

Needs ``pip install 'curriculum-envs[ray]'``.
"""

from __future__ import annotations

import dataclasses
import uuid
from collections.abc import Mapping
from typing import Any

import numpy as np

try:
    import ray
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        f"curriculum_envs.integrations.ray_teacher needs Ray ({exc}); "
        "install it with: pip install 'curriculum-envs[ray]'"
    ) from None

from curriculum_envs.episodes import resolve_teacher, teacher_name
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers import Episode, Evaluator, Teacher

__all__ = ["TeacherActor", "RayTeacher", "RemoteTeacher", "TeacherMismatchError", "host_teacher"]


class TeacherMismatchError(ValueError):
    """:func:`host_teacher` found a named actor that runs a different teacher than it was asked for.

    Ray's ``get_if_exists`` ignores the constructor arguments of an actor that already runs, so
    without this check a second ``host_teacher(name=...)`` with other arguments would train with
    the first one's teacher and task space and never say so."""


_CLIENT_ID_BITS = 40
"""A client's episode ids are offset by its number << 40 in the actor (2**40 episodes per client)."""

_MAX_PENDING = 256
"""Fire-and-forget calls a client keeps before it waits for them (bounds its memory)."""


def _same(a: Any, b: Any) -> bool:
    """Equality that also copes with values whose ``==`` is not a bool (numpy arrays)."""
    try:
        return bool(a == b)
    except (TypeError, ValueError):
        return repr(a) == repr(b)


def _space_summary(space: Mapping[str, Any]) -> str:
    axes = [axis.get("name") if isinstance(axis, Mapping) else axis for axis in space.get("axes", [])]
    return f"{space.get('name')!r} with axes {axes}"


class TeacherActor:
    """Hosts one teacher; the body of the :data:`RayTeacher` actor.

    Args:
        teacher: a teacher name (``"curate"``, ``"dr"``, ...), a ``Teacher`` subclass (built here
            with ``space`` and ``teacher_kwargs``) or a ready instance (a copy travels to the actor).
        space: the task space Θ, a ``TaskSpace`` or its ``to_dict()``.
        teacher_kwargs: keyword arguments for a teacher built by name or class.
        seed: seeds a teacher built by name or class.
        creation_id: set by :func:`host_teacher` to tell an actor it created from a running one
            it found by name (see :meth:`created_with`).

    Tasks travel as lists, episodes as :class:`~curriculum_envs.teachers.Episode`; batched methods
    (``observe`` takes a list) keep the number of calls low.

    Example (the class runs as it is, without Ray, too):
        >>> from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
        >>> host = TeacherActor("ic", MULTIROOM_TASK_SPACE.to_dict())
        >>> host.spec()["name"], host.sample_level()
        ('incremental', ([1.0], None, False))
        >>> host.observe([Episode(np.array([1.0]), episode_return=0.9, length=10)])
        1
    """

    def __init__(
        self,
        teacher: str | type[Teacher] | Teacher,
        space: TaskSpace | Mapping[str, Any],
        teacher_kwargs: Mapping[str, Any] | None = None,
        seed: int | None = None,
        *,
        creation_id: str | None = None,
    ) -> None:
        space = space if isinstance(space, TaskSpace) else TaskSpace.from_dict(space)
        self.teacher = resolve_teacher(teacher, space, teacher_kwargs, seed)
        self._created_with = {
            "creation_id": creation_id,
            "teacher": self.teacher.name,
            "space": space.to_dict(),
            "teacher_kwargs": dict(teacher_kwargs or {}),
            "seed": seed,
        }
        self._clients = 0

    def created_with(self) -> dict[str, Any]:
        """The arguments this actor was built from (teacher by its registered name), so that
        :func:`host_teacher` can refuse to attach to a named actor built from other ones."""
        return dict(self._created_with)

    def spec(self) -> dict[str, Any]:
        """What a client needs to stand in for the teacher: its name and task space."""
        return {"name": self.teacher.name, "space": self.teacher.space.to_dict()}

    def connect(self) -> dict[str, Any]:
        """:meth:`spec` plus this client's number, which keeps its episode ids apart from the
        other clients' (every wrapper numbers its episodes from 0)."""
        self._clients += 1
        return {**self.spec(), "client": self._clients}

    def assign_episode(self, episode_id: int) -> None:
        """Tie the draw just handed out to ``episode_id`` (:meth:`Teacher.assign_episode`); clients
        send ids already offset by their client number, so ids of different clients never meet."""
        self.teacher.assign_episode(episode_id)

    def sample(self) -> list[float]:
        """The teacher's next task, as a list (Ray ships plain values)."""
        return np.asarray(self.teacher.sample(), dtype=np.float64).tolist()

    def sample_batch(self, n: int) -> list[list[float]]:
        """The teacher's next ``n`` tasks, as lists."""
        return np.asarray(self.teacher.sample_batch(n), dtype=np.float64).tolist()

    def sample_level(self, offered_seed: int | None = None) -> tuple[list[float], int | None, bool]:
        """(task, level seed or None, whether that level is a replay); ``offered_seed``: the
        client env's :meth:`Teacher.offer_fresh_seed` for this call."""
        if offered_seed is not None:
            self.teacher.offer_fresh_seed(offered_seed)
        task, level_seed = self.teacher.sample_level()
        replay = bool(self.teacher.is_replay_level(level_seed))
        return np.asarray(task, dtype=np.float64).tolist(), level_seed, replay

    def observe(self, episodes: list[Episode]) -> int:
        """Learn from finished episodes, in order; returns how many."""
        for episode in episodes:
            self.teacher.observe(episode)
        return len(episodes)

    def observe_score(self, scored: list[tuple[Episode, float]]) -> None:
        """Hand the teacher each (episode, learner score) pair."""
        for episode, score in scored:
            self.teacher.observe_score(episode, score)

    def abandon(self, tasks: list[tuple[list[float], int | None]]) -> None:
        """Tell the teacher these (task, level seed) handouts were never played."""
        for task, level_seed in tasks:
            self.teacher.abandon(np.asarray(task, dtype=np.float64), level_seed)

    def reseed(self, seed: int | None) -> None:
        """Reseed the hosted teacher."""
        self.teacher.reseed(seed)

    def set_evaluator(self, evaluator: Evaluator | None) -> None:
        """Install (or remove) the hosted teacher's evaluator."""
        self.teacher.set_evaluator(evaluator)

    def describe(self) -> dict[str, Any]:
        """The hosted teacher's ``describe()``."""
        return self.teacher.describe()

    def state_dict(self) -> dict[str, Any]:
        """The hosted teacher's ``state_dict()``."""
        return self.teacher.state_dict()

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Load a state into the hosted teacher."""
        self.teacher.load_state_dict(state)

    def counts(self) -> tuple[int, int]:
        """(episodes observed, frames observed), over all clients."""
        return self.teacher.episodes_observed, self.teacher.frames_observed

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """A teacher-specific method (called with ``args``) or attribute (returned) by name."""
        attr = getattr(self.teacher, name)
        return attr(*args, **kwargs) if callable(attr) else attr


RayTeacher = ray.remote(num_cpus=0)(TeacherActor)
""":class:`TeacherActor` as a Ray actor class. It reserves no CPU (a teacher's work is small)."""


def _rebuild_remote(handle: Any, forward_reseed: bool, timeout: float | None = None) -> RemoteTeacher:
    return RemoteTeacher(handle, forward_reseed=forward_reseed, timeout=timeout)


class RemoteTeacher(Teacher):
    """A ``Teacher`` whose state lives in a :data:`RayTeacher` actor; plug it in anywhere a teacher goes.

    Args:
        handle: the actor handle (``RayTeacher.remote(...)``, ``ray.get_actor(name)``).
        forward_reseed: forward ``reseed`` (``env.reset(seed=...)``) to the shared teacher.
        timeout: seconds to wait for any answer of the actor before ``ray.get`` raises
            ``ray.exceptions.GetTimeoutError`` (``None``: wait as long as it takes). Set it where
            a lost or unschedulable actor must fail a job instead of stalling it (CI, batch jobs).

    ``episodes_observed`` / ``frames_observed`` count what *this* client sent; :meth:`describe`,
    :meth:`counts` and :meth:`state_dict` are the shared teacher's, over all clients. The object
    pickles as its handle, so it can be passed to Ray tasks and actors.

    Example (a local Ray instance):
        >>> import ray, gymnasium as gym, curriculum_envs
        >>> from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
        >>> _ = ray.init(num_cpus=1, include_dashboard=False, ignore_reinit_error=True)
        >>> teacher = host_teacher("dr", MULTIROOM_TASK_SPACE, seed=0)
        >>> envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher=teacher)
        >>> obs, info = envs.reset(seed=0)
        >>> teacher.name, info["task"].shape
        ('domain_randomization', (2, 1))
        >>> envs.close()
    """

    def __init__(self, handle: Any, *, forward_reseed: bool = False, timeout: float | None = None) -> None:
        if timeout is not None and not timeout > 0:
            raise ValueError(f"timeout must be a positive number of seconds or None, got {timeout!r}")
        self.timeout = timeout
        spec = ray.get(handle.connect.remote(), timeout=timeout)
        super().__init__(TaskSpace.from_dict(spec["space"]))
        self._id_offset = int(spec["client"]) << _CLIENT_ID_BITS  # episode ids unique over all clients
        self.name = spec["name"]  # the hosted teacher's name, for logs and repr
        self.handle = handle
        self.forward_reseed = forward_reseed
        self._pending: list[Any] = []
        self._last_level: tuple[int | None, bool] = (None, False)
        self._offered_seed: int | None = None  # offer_fresh_seed, sent with the next sample_level

    @classmethod
    def from_name(cls, name: str, namespace: str | None = None, **kwargs: Any) -> RemoteTeacher:
        """Connect to a named teacher actor (``RayTeacher.options(name=...)``, :func:`host_teacher`)."""
        return cls(ray.get_actor(name, namespace=namespace), **kwargs)

    def __reduce__(self):
        return _rebuild_remote, (self.handle, self.forward_reseed, self.timeout)

    def __repr__(self) -> str:
        return f"RemoteTeacher({self.name}, {self.handle!r})"

    # ------------------------------------------------------------ transport
    def _send(self, ref: Any) -> None:
        """A call whose answer is not needed now; collected by the next blocking call."""
        self._pending.append(ref)
        if len(self._pending) >= _MAX_PENDING:
            self.flush()

    def _get(self, ref: Any) -> Any:
        """Wait for ``ref`` and for every call sent before it (their errors surface here)."""
        refs, self._pending = [*self._pending, ref], []
        return ray.get(refs, timeout=self.timeout)[-1]

    def flush(self) -> None:
        """Wait until the actor has handled every call this client sent."""
        refs, self._pending = self._pending, []
        if refs:
            ray.get(refs, timeout=self.timeout)

    # ------------------------------------------------------------- interface
    def sample(self) -> np.ndarray:
        return np.asarray(self._get(self.handle.sample.remote()), dtype=np.float64)

    def sample_batch(self, n: int) -> np.ndarray:
        if not n:
            return np.zeros((0, self.space.dim))
        return np.asarray(self._get(self.handle.sample_batch.remote(n)), dtype=np.float64)

    def offer_fresh_seed(self, level_seed: int) -> None:
        """Sent with the next :meth:`sample_level` call (no round trip of its own)."""
        self._offered_seed = int(level_seed)

    def sample_level(self) -> tuple[np.ndarray, int | None]:
        offered, self._offered_seed = self._offered_seed, None
        task, level_seed, replay = self._get(self.handle.sample_level.remote(offered))
        self._last_level = (level_seed, replay)
        return np.asarray(task, dtype=np.float64), level_seed

    def is_replay_level(self, level_seed: int | None) -> bool:
        seed, replay = self._last_level
        return replay and seed == level_seed

    def assign_episode(self, episode_id: int) -> None:
        self._send(self.handle.assign_episode.remote(self._id_offset + int(episode_id)))

    def _shared(self, episode: Episode) -> Episode:
        """``episode`` with its id made unique over all clients of the actor."""
        if episode.episode_id is None:
            return episode
        return dataclasses.replace(episode, episode_id=self._id_offset + int(episode.episode_id))

    def observe(self, episode: Episode) -> None:
        super().observe(episode)
        self._send(self.handle.observe.remote([self._shared(episode)]))

    def observe_score(self, episode: Episode, score: float) -> None:
        self._send(self.handle.observe_score.remote([(self._shared(episode), float(score))]))

    def abandon(self, task: np.ndarray, level_seed: int | None = None) -> None:
        seed = None if level_seed is None else int(level_seed)
        self._send(self.handle.abandon.remote([(np.asarray(task, dtype=np.float64).tolist(), seed)]))

    def reseed(self, seed: int | None) -> None:
        """Forwarded only with ``forward_reseed=True`` (see the module docs on seeding)."""
        if self.forward_reseed:
            self._get(self.handle.reseed.remote(seed))

    def set_evaluator(self, evaluator: Evaluator | None) -> None:
        """Installs ``evaluator`` in the actor: it is pickled and runs there, on the actor's machine."""
        super().set_evaluator(evaluator)
        self._get(self.handle.set_evaluator.remote(evaluator))

    def describe(self) -> dict[str, Any]:
        return self._get(self.handle.describe.remote())

    def counts(self) -> tuple[int, int]:
        """(episodes, frames) the shared teacher observed, from all clients."""
        return tuple(self._get(self.handle.counts.remote()))

    def state_dict(self) -> dict[str, Any]:
        return self._get(self.handle.state_dict.remote())

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self._get(self.handle.load_state_dict.remote(dict(state)))

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """A method or attribute of the hosted teacher that the Teacher interface does not cover."""
        return self._get(self.handle.call.remote(name, *args, **kwargs))


def host_teacher(
    teacher: str | type[Teacher] | Teacher,
    space: TaskSpace,
    *,
    teacher_kwargs: Mapping[str, Any] | None = None,
    seed: int | None = None,
    name: str | None = None,
    namespace: str | None = None,
    lifetime: str | None = None,
    timeout: float | None = None,
    **actor_options: Any,
) -> RemoteTeacher:
    """Start a :data:`RayTeacher` actor (or, given ``name``, find the running one) and connect to it.

    Args:
        teacher, space, teacher_kwargs, seed: what the actor builds (see :class:`TeacherActor`).
        name, namespace: make it a named actor; with a name, an actor of that name that already
            runs is reused (``get_if_exists``), so every driver or worker may call this with the
            same arguments. If the running actor hosts another teacher name or task space, or
            was built with other ``teacher_kwargs`` or ``seed`` than ones given here (``None``
            means "whatever it has"), :class:`TeacherMismatchError` names what differs: Ray
            would otherwise ignore these arguments and hand back the running teacher silently.
            To attach to a named actor whatever it hosts, use ``RemoteTeacher.from_name``.
        lifetime: ``"detached"`` keeps the actor alive after the creating driver exits.
        timeout: the returned client's ``timeout`` (see :class:`RemoteTeacher`).
        **actor_options: more of Ray's ``.options()`` (``resources``, ``scheduling_strategy``, ...).
    """
    options = dict(actor_options)
    if name is not None:
        options.update(name=name, get_if_exists=True)
    if namespace is not None:
        options["namespace"] = namespace
    if lifetime is not None:
        options["lifetime"] = lifetime
    creation_id = uuid.uuid4().hex
    handle = RayTeacher.options(**options).remote(
        teacher, space.to_dict(), teacher_kwargs, seed, creation_id=creation_id
    )
    if name is not None:
        running = ray.get(handle.created_with.remote(), timeout=timeout)
        if running["creation_id"] != creation_id:  # found, not created: Ray ignored our arguments
            _check_same_teacher(name, running, teacher, space, teacher_kwargs, seed)
    return RemoteTeacher(handle, timeout=timeout)


def _check_same_teacher(
    name: str,
    running: Mapping[str, Any],
    teacher: str | type[Teacher] | Teacher,
    space: TaskSpace,
    teacher_kwargs: Mapping[str, Any] | None,
    seed: int | None,
) -> None:
    """Raise :class:`TeacherMismatchError` listing how the running actor ``name`` differs from
    what :func:`host_teacher` was asked to build; settings and seed only where they were given."""
    differences = []
    wanted = teacher_name(teacher)
    if running["teacher"] != wanted:
        differences.append(f"teacher {running['teacher']!r} (asked for {wanted!r})")
    if running["space"] != space.to_dict():
        differences.append(
            f"task space {_space_summary(running['space'])} (asked for {_space_summary(space.to_dict())})"
        )
    if teacher_kwargs is not None and not _same(running["teacher_kwargs"], dict(teacher_kwargs)):
        differences.append(f"teacher_kwargs {running['teacher_kwargs']!r} (asked for {dict(teacher_kwargs)!r})")
    if seed is not None and running["seed"] != seed:
        differences.append(f"seed {running['seed']!r} (asked for {seed!r})")
    if differences:
        raise TeacherMismatchError(
            f"a teacher actor named {name!r} already runs with "
            + "; ".join(differences)
            + ". Pass the arguments it was created with, pick another name, or attach to it as it is "
            "with RemoteTeacher.from_name(name, namespace=...)"
        )
