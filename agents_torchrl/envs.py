"""Environments of the reference learner: the TorchRL training env and the evaluation envs.

* :func:`make_vector_env` — the Gymnasium vector env a run trains on: ``Curriculum*`` ids give
  a :class:`~curriculum_envs.CurriculumVectorEnv` (one teacher for all sub-envs, built by
  ``gymnasium.make_vec``); any other id (or a fixed task) gives a ``SyncVectorEnv``.
* :func:`to_torchrl` — TorchRL's :class:`~torchrl.envs.GymWrapper` over it (autoreset
  DISABLED: TorchRL resets finished sub-envs through ``reset(options={"reset_mask": m})``),
  reading ``info["task"]`` so every frame carries the task it was played on.
* :func:`with_agent_transforms` — ``InitTracker`` (episode starts, for the LSTM),
  ``RewardSum`` (episode returns) and the agent's recurrent-state primers.
* :class:`PolicyEvaluator` — Algorithm 1's EVALUATEAGENT and the teacher's evaluator hook:
  plays the current stochastic policy on requested tasks in its own ``Parametric*`` envs.
* :func:`evaluation_env_id` — the parametric env behind a curriculum id.
* :class:`FixedTask` — a wrapper that plays one task forever (training without a teacher).

The agent never sees the teacher: a curriculum env chooses tasks inside ``reset`` and reports
finished episodes to its teacher itself; the trainer only installs the evaluator.
"""

from __future__ import annotations

import agents_torchrl.torch_stack  # noqa: F401  (first: names the torchrl extra if it is missing)

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Composite, Unbounded
from torchrl.envs import Compose, GymWrapper, InitTracker, RewardSum, TransformedEnv
from torchrl.envs.gym_like import default_info_dict_reader
from torchrl.envs.utils import ExplorationType, set_exploration_type

import curriculum_envs  # noqa: F401  (registers the env ids)
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND, task_space_of
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import rng_state, restore_rng

from agents_torchrl.models import Agent

__all__ = [
    "CurriculumInfoReader",
    "FixedTask",
    "PolicyEvaluator",
    "evaluation_env_id",
    "is_curriculum_id",
    "make_vector_env",
    "reports_episodes",
    "task_space_of_vector_env",
    "to_torchrl",
    "unbatched_observation_spec",
    "with_agent_transforms",
]


def is_curriculum_id(env_id: str) -> bool:
    """True for ids whose vector entry point embeds a teacher (``Curriculum*-v0``)."""
    spec = gym.spec(env_id)
    return spec.vector_entry_point is not None and "base_id" in (spec.kwargs or {})


def evaluation_env_id(env_id: str) -> str:
    """The env evaluation episodes are played in: the parametric env behind a curriculum id."""
    spec = gym.spec(env_id)
    return str((spec.kwargs or {}).get("base_id", env_id))


class FixedTask(gym.Wrapper):
    """Plays task θ in every episode (``reset(options={"task": θ})``), keeping other options."""

    def __init__(self, env: gym.Env, task: Sequence[float] | np.ndarray) -> None:
        super().__init__(env)
        self.task = np.asarray(task, dtype=np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        return self.env.reset(seed=seed, options={**(options or {}), "task": self.task})


def make_vector_env(
    env_id: str,
    num_envs: int,
    *,
    teacher: str | None = "curate",
    teacher_kwargs: Mapping[str, Any] | None = None,
    seed: int | None = None,
    fixed_task: Sequence[float] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    workers: int = 0,
) -> gym.vector.VectorEnv:
    """The Gymnasium vector env to train on (autoreset DISABLED).

    A ``Curriculum*`` id without ``fixed_task`` embeds ``teacher``; otherwise the sub-envs are
    plain ``gym.make(id)`` envs (the parametric env behind a curriculum id), playing
    ``fixed_task`` when given. Sub-envs are seeded from ``seed``.

    ``workers`` > 0 steps every sub-env in its own worker process (gymnasium's
    ``AsyncVectorEnv``; ``workers`` must equal ``num_envs``). With a curriculum id that is the
    ``asynchronous=True`` mode of :class:`~curriculum_envs.CurriculumVectorEnv`: the teacher
    stays in this process and chooses every task; workers only step envs.
    """
    env_kwargs = dict(env_kwargs or {})
    disabled = gym.vector.AutoresetMode.DISABLED
    if workers and workers != num_envs:
        raise ValueError(f"workers={workers} must equal num_envs={num_envs} (one sub-env per worker process) or be 0")
    if is_curriculum_id(env_id) and fixed_task is None:
        extra: dict[str, Any] = {"asynchronous": True} if workers else {}
        try:
            return gym.make_vec(
                env_id,
                num_envs=num_envs,
                teacher=teacher or "curate",
                teacher_kwargs=dict(teacher_kwargs or {}),
                autoreset_mode=disabled,
                seed=seed,
                **extra,
                **env_kwargs,
            )
        except TypeError as exc:
            if workers and "asynchronous" in str(exc):
                raise ValueError(
                    f"{env_id}'s vector env has no worker-process mode ({exc}); train it with workers=0"
                ) from None
            raise
    single_id = evaluation_env_id(env_id)

    def make_one() -> gym.Env:
        env = gym.make(single_id, **env_kwargs)
        return FixedTask(env, fixed_task) if fixed_task is not None else env

    vector_cls = gym.vector.AsyncVectorEnv if workers else gym.vector.SyncVectorEnv
    vec = vector_cls([make_one for _ in range(num_envs)], autoreset_mode=disabled)
    if seed is not None:
        vec.reset(seed=seed)  # seeds every sub-env's generator (seed + i); later resets continue them
    return vec


def task_space_of_vector_env(vec: gym.vector.VectorEnv) -> TaskSpace | None:
    """The task space a vector env's sub-envs declare, or None for a non-parametric env."""
    space = getattr(vec, "task_space", None)
    if isinstance(space, TaskSpace):
        return space
    try:
        return task_space_of(vec.envs[0]) if hasattr(vec, "envs") else task_space_of(vec)
    except TypeError:
        return None


def reports_episodes(vec: gym.vector.VectorEnv) -> bool:
    """True for curriculum vector envs: they number episodes, flag replays and take learner scores."""
    return callable(getattr(vec, "report_scores", None)) and getattr(vec, "teacher", None) is not None


def to_torchrl(vec: gym.vector.VectorEnv, *, device: torch.device | str | None = None) -> GymWrapper:
    """TorchRL's GymWrapper over ``vec``, recording the curriculum's infos in every frame.

    Entries read from the infos: ``task`` (the task each frame was played on), and for a
    curriculum vector env also ``episode_id`` (which episode the frame belongs to) and
    ``replay`` (whether that episode replays a stored level, ``info["replay"]``).
    """
    env = GymWrapper(vec, categorical_action_encoding=True, device=device)
    space = task_space_of_vector_env(vec)
    if space is not None:
        n = vec.num_envs
        keys, specs = ["task"], [Unbounded((n, space.dim), dtype=torch.float64)]
        if reports_episodes(vec):
            keys += ["episode_id", "replay"]
            specs += [Unbounded((n,), dtype=torch.int64), Unbounded((n,), dtype=torch.bool)]
        env.set_info_dict_reader(CurriculumInfoReader(keys, spec=specs))
    return env


class CurriculumInfoReader(default_info_dict_reader):
    """TorchRL's default info reader for a fixed key list, with a lean per-step path.

    The curriculum vector env hands out fresh ``[num_envs, ...]`` numpy arrays every step, so
    each entry is wrapped with ``torch.from_numpy`` (no copy, same dtype) instead of going
    through tensordict's generic numpy conversion: about 5 µs instead of 40 µs per step for
    the three entries. What lands in the tensordict is the same (a missing key still gets the
    spec's zeros; an object array is still stacked).
    """

    def __call__(self, info_dict: dict[str, Any], tensordict: TensorDict) -> TensorDict:
        spec = self.info_spec
        for key in self.keys:
            value = info_dict.get(key)
            if value is None:
                tensordict.set(key, spec[key].zero())
                continue
            if not isinstance(value, np.ndarray):
                value = np.asarray(value)
            if value.dtype == object:
                value = np.stack(value)
            tensordict.set(key, torch.from_numpy(value))
        return tensordict


def with_agent_transforms(env: GymWrapper, agent: Agent) -> TransformedEnv:
    """InitTracker + RewardSum (+ the agent's recurrent-state primers) on the TorchRL env."""
    return TransformedEnv(env, Compose(InitTracker(), RewardSum(), *[p.clone() for p in agent.primers]))


class PolicyEvaluator:
    """Plays the current stochastic policy in separate envs: EVALUATEAGENT and the teacher's hook.

    ``evaluator(tasks)`` (tasks of shape (n, dim)) plays ``episodes_per_task`` episodes of each
    task and returns their mean returns, shape (n,) — the signature
    :meth:`curriculum_envs.teachers.Teacher.set_evaluator` expects. :meth:`evaluate_target`
    plays ``n`` episodes of the target task θ_t. Episodes run in waves of ``num_envs`` envs
    stepped together (one batched policy call per step); each episode gets a fresh level seed
    from the evaluator's own generator, so evaluation never disturbs the training envs.

    Args:
        env_id: a parametric env id (``ParametricMultiRoom-v0``) or any Gymnasium id.
        num_envs: envs stepped together.
        observation_spec: the per-env TorchRL observation spec (keys and dtypes to build).
        seed: seeds the level-seed generator.
        episodes_per_task: episodes averaged per requested task.
        device: where the policy runs.
        env_kwargs: passed to ``gym.make``.
        target_task: θ_t of :meth:`evaluate_target` (default: the task space's target task).
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        observation_spec: Composite,
        *,
        seed: int | None = None,
        episodes_per_task: int = 1,
        device: torch.device | str = "cpu",
        env_kwargs: Mapping[str, Any] | None = None,
        max_episode_steps: int = 100_000,
        target_task: Sequence[float] | None = None,
    ) -> None:
        if num_envs < 1 or episodes_per_task < 1:
            raise ValueError(f"num_envs and episodes_per_task must be positive, got {num_envs}, {episodes_per_task}")
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs or {})
        self.envs = [gym.make(env_id, **self.env_kwargs) for _ in range(num_envs)]
        self.batched = _has_slot_vector_env(env_id)
        self._slot_envs: dict[int, gym.vector.VectorEnv] = {}
        try:
            self.task_space: TaskSpace | None = task_space_of(self.envs[0])
        except TypeError:
            self.task_space = None
        self.target_task = None
        if target_task is not None:
            self.target_task = np.asarray(target_task, dtype=np.float64)
        elif self.task_space is not None:
            self.target_task = self.task_space.target_task.copy()
        self.observation_spec = observation_spec
        self._entries: list[tuple[str, torch.dtype]] | None = None
        self.episodes_per_task = episodes_per_task
        self.device = torch.device(device)
        self.max_episode_steps = max_episode_steps
        self.rng = np.random.default_rng(seed)
        self.agent: Agent | None = None
        self.calls = 0
        self.episodes_played = 0
        self.frames_played = 0

    def bind(self, agent: Agent) -> PolicyEvaluator:
        """Use ``agent``'s policy from now on (the trainer binds it once the network exists)."""
        self.agent = agent
        return self

    # ------------------------------------------------------------- public hooks
    def __call__(self, tasks: np.ndarray) -> np.ndarray:
        """Mean return of ``episodes_per_task`` episodes of each task; shape (n,)."""
        tasks = np.atleast_2d(np.asarray(tasks, dtype=np.float64))
        self.calls += 1
        repeated = np.repeat(tasks, self.episodes_per_task, axis=0)
        returns = self.play(repeated)
        return returns.reshape(len(tasks), self.episodes_per_task).mean(axis=1)

    def evaluate_target(self, episodes: int) -> float:
        """Mean return of ``episodes`` episodes of the target task θ_t (the env default without a task space)."""
        if self.target_task is None:
            return float(np.mean(self.play(None, count=episodes)))
        target = np.repeat(self.target_task[None, :], episodes, axis=0)
        return float(np.mean(self.play(target)))

    # ------------------------------------------------------------------ rollout
    def _observation_entries(self, observation: Mapping[str, Any]) -> list[tuple[str, torch.dtype]]:
        """(key, dtype) of the observation entries the policy reads, in the env's order; looked up once."""
        entries = self._entries
        if entries is None:
            known = set(self.observation_spec.keys())
            entries = self._entries = [(key, self.observation_spec[key].dtype) for key in observation if key in known]
        return entries

    def _observation_td(self, observations: list[Any]) -> TensorDict:
        data: dict[str, torch.Tensor] = {}
        if isinstance(observations[0], Mapping):
            for key, dtype in self._observation_entries(observations[0]):
                data[key] = torch.as_tensor(np.stack([o[key] for o in observations]), dtype=dtype)
        else:
            dtype = self.observation_spec["observation"].dtype
            data["observation"] = torch.as_tensor(np.stack(observations), dtype=dtype)
        return TensorDict(data, batch_size=[len(observations)], device=self.device)

    def _initial_states(self, n: int) -> dict[str, torch.Tensor]:
        states: dict[str, torch.Tensor] = {}
        assert self.agent is not None
        for primer in self.agent.primers:
            for key, spec in primer.primers.items(True, True):
                states[key] = torch.zeros((n, *spec.shape[-2:]), dtype=spec.dtype, device=self.device)
        return states

    def play(
        self, tasks: np.ndarray | None, count: int | None = None, *, on_episode_end: Callable[[int], Any] | None = None
    ) -> np.ndarray:
        """One episode per row of ``tasks`` (or ``count`` default episodes); returns their returns.

        ``on_episode_end(n)`` is called as episodes finish (``n`` of them at a time), so a long
        evaluation such as ``curate-eval``'s grid can drive a progress bar.
        """
        if self.agent is None:
            raise RuntimeError("PolicyEvaluator has no policy yet: the trainer binds the agent before the first reset")
        n = len(tasks) if tasks is not None else int(count or 0)
        returns = np.zeros(n, dtype=np.float64)
        if self.batched and tasks is not None and n:
            with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
                returns[:] = self._play_slots(tasks, on_episode_end)
            self.episodes_played += n
            return returns
        wave = len(self.envs)
        with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
            for start in range(0, n, wave):
                episode_ids = list(range(start, min(start + wave, n)))
                returns[episode_ids] = self._play_wave(tasks, episode_ids, on_episode_end)
        self.episodes_played += n
        return returns

    def _play_wave(
        self, tasks: np.ndarray | None, episode_ids: list[int], on_episode_end: Callable[[int], Any] | None = None
    ) -> np.ndarray:
        envs = self.envs[: len(episode_ids)]
        observations = []
        for env, episode in zip(envs, episode_ids):
            level_seed = int(self.rng.integers(LEVEL_SEED_DRAW_BOUND))
            if tasks is not None and self.task_space is not None:
                obs, _ = env.reset(options={"task": tasks[episode], "level_seed": level_seed})
            else:
                obs, _ = env.reset(seed=level_seed)
            observations.append(obs)
        active = list(range(len(envs)))  # positions into envs still playing
        totals = np.zeros(len(envs), dtype=np.float64)
        states = self._initial_states(len(envs))
        is_init = torch.ones(len(envs), 1, dtype=torch.bool, device=self.device)
        assert self.agent is not None
        for _ in range(self.max_episode_steps):
            td = self._observation_td([observations[i] for i in active])
            td.set("is_init", is_init)
            for key, value in states.items():
                td.set(key, value)
            td = self.agent.policy(td)
            actions = td.get("action").cpu().numpy()
            still: list[int] = []
            for row, position in enumerate(active):
                obs, reward, terminated, truncated, _ = envs[position].step(actions[row])
                totals[position] += float(reward)
                self.frames_played += 1
                observations[position] = obs
                if not (terminated or truncated):
                    still.append(row)
            if on_episode_end is not None and len(still) < len(active):
                on_episode_end(len(active) - len(still))
            if not still:
                break
            keep = torch.as_tensor(still, dtype=torch.long, device=self.device)
            states = {key: td.get(("next", key)).index_select(0, keep) for key in states}
            is_init = torch.zeros(len(still), 1, dtype=torch.bool, device=self.device)
            active = [active[row] for row in still]
        else:  # max_episode_steps cut the rest short: they are over too
            if on_episode_end is not None:
                on_episode_end(len(active))
        return totals

    def _play_slots(self, tasks: np.ndarray, on_episode_end: Callable[[int], Any] | None = None) -> np.ndarray:
        """Every episode at once on a vector env of the slot protocol (the batched MultiRoom).

        The same episodes as the one-env-per-episode waves: level seeds drawn in the same order,
        finished episodes dropped from the policy's batch in the same order, so with the same
        torch seed the sampled actions and returns are the same (tested).
        """
        n = len(tasks)
        env = self._slot_envs.get(n)
        if env is None:
            env = self._slot_envs[n] = gym.make_vec(self.env_id, num_envs=n, **self.env_kwargs)
        level_seeds = np.array([int(self.rng.integers(LEVEL_SEED_DRAW_BOUND)) for _ in range(n)], dtype=np.int64)
        observations, _ = env.start_slots(np.arange(n), np.asarray(tasks, dtype=np.float64), level_seeds)
        running = np.ones(n, dtype=bool)
        active = np.arange(n)  # slots still playing, in order
        totals = np.zeros(n, dtype=np.float64)
        states = self._initial_states(n)
        is_init = torch.ones(n, 1, dtype=torch.bool, device=self.device)
        actions = np.zeros(n, dtype=np.int64)
        assert self.agent is not None
        for _ in range(self.max_episode_steps):
            td = self._batched_observation_td(observations, active)
            td.set("is_init", is_init)
            for key, value in states.items():
                td.set(key, value)
            td = self.agent.policy(td)
            actions[active] = td.get("action").cpu().numpy()
            observations, rewards, terminated, truncated, _ = env.step_slots(actions, running)
            totals[active] += rewards[active]
            self.frames_played += len(active)
            ended = (terminated | truncated)[active]
            if on_episode_end is not None and ended.any():
                on_episode_end(int(ended.sum()))
            running[active[ended]] = False
            if ended.all():
                break
            still = torch.as_tensor(np.flatnonzero(~ended), dtype=torch.long, device=self.device)
            states = {key: td.get(("next", key)).index_select(0, still) for key in states}
            is_init = torch.zeros(len(still), 1, dtype=torch.bool, device=self.device)
            active = active[~ended]
        else:  # max_episode_steps cut the rest short: they are over too
            if on_episode_end is not None:
                on_episode_end(len(active))
        return totals

    def _batched_observation_td(self, observations: Mapping[str, np.ndarray], rows: np.ndarray) -> TensorDict:
        data = {
            key: torch.as_tensor(observations[key][rows], dtype=dtype)
            for key, dtype in self._observation_entries(observations)
        }
        return TensorDict(data, batch_size=[len(rows)], device=self.device)

    # --------------------------------------------------------------- checkpoint
    def state_dict(self) -> dict[str, Any]:
        """The evaluator's random state and counters, JSON-safe, for checkpoints."""
        return {
            "rng": rng_state(self.rng),
            "calls": self.calls,
            "episodes_played": self.episodes_played,
            "frames_played": self.frames_played,
        }

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore what :meth:`state_dict` saved."""
        self.rng = restore_rng(state["rng"])
        self.calls = int(state["calls"])
        self.episodes_played = int(state["episodes_played"])
        self.frames_played = int(state.get("frames_played", 0))

    def close(self) -> None:
        """Close the evaluation envs."""
        for env in self.envs:
            env.close()
        for vector_env in self._slot_envs.values():
            vector_env.close()
        self._slot_envs.clear()


def _has_slot_vector_env(env_id: str) -> bool:
    """Whether ``gym.make_vec(env_id)`` builds a vector env of the slot protocol (start any episode in any slot)."""
    try:
        probe = gym.make_vec(env_id, num_envs=1)
    except Exception:  # noqa: BLE001  (no vector entry point, or one that needs arguments: play env by env)
        return False
    try:
        return all(hasattr(probe, name) for name in ("start_slots", "step_slots")) and bool(
            getattr(probe, "can_idle_slots", False)
        )
    finally:
        probe.close()


def unbatched_observation_spec(env: GymWrapper | TransformedEnv) -> Composite:
    """The observation spec of one sub-env (batch dims dropped)."""
    spec = env.observation_spec
    return spec[(0,) * len(env.batch_size)] if env.batch_size else spec
