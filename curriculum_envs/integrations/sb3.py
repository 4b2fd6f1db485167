"""Stable-Baselines3 integration: a curriculum vector env as an SB3 ``VecEnv``.

* :class:`CurriculumSB3VecEnv` — SB3's ``VecEnv`` API over a Gymnasium vector env in
  ``SAME_STEP`` autoreset (a :class:`~curriculum_envs.curriculum.CurriculumVectorEnv`, possibly
  wrapped); the teacher stays where it is and keeps receiving every finished episode.
* :func:`make_sb3_vec_env` — ``gymnasium.make_vec(id, ..., autoreset_mode=SAME_STEP)`` wrapped in it.
* :class:`MiniGridExtractor` — features extractor for ``MultiInputPolicy`` on small grid images
  (SB3's NatureCNN needs images of at least 36×36; MultiRoom's view is 7×7).

SB3's ``VecEnv`` differs from Gymnasium's ``VectorEnv``: ``step`` returns ``(obs, rewards, dones,
infos)`` with ``infos`` a list of dicts, a finished sub-env is reset inside the same step and its
last observation travels in ``infos[i]["terminal_observation"]``, and truncation is flagged by
``infos[i]["TimeLimit.truncated"]``. Gymnasium's ``SAME_STEP`` autoreset has exactly these
semantics (``final_obs`` / ``final_info``), so the adapter only reshapes; the curriculum wrapper
underneath has already attributed the finished episode to its task and told the teacher.

Per sub-env info keys: ``task``, ``level_seed``, ``episode_id``, ``replay`` (the episode the
returned observation belongs to) and, on the step an episode ends, ``episode_task``,
``episode_return``, ``episode_replay``, ``finished_episode_id`` (the finished one), ``terminal_observation``,
``TimeLimit.truncated`` and ``episode`` (``{"r", "l", "t"}`` as SB3's ``Monitor`` writes it, so
SB3 logs ``ep_rew_mean`` without a ``VecMonitor``). The sub-env's own last-step info is merged in;
its reset info is in ``reset_infos[i]``.

The Procgen curriculum envs (``CurriculumLeaper-v0``, ...) have no last frame to give: Procgen
resets a slot inside the step that ends its episode. Their done infos then carry no
``terminal_observation`` key (SB3's ``VecTransposeImage`` and ``VecNormalize`` would try to
transform a ``None``), and SB3's PPO does not bootstrap their time-outs (it needs that frame).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AsyncVectorEnv, AutoresetMode, SyncVectorEnv, VectorEnv

try:
    import torch
    from stable_baselines3.common.env_util import is_wrapped
    from stable_baselines3.common.preprocessing import get_flattened_obs_dim, is_image_space
    from stable_baselines3.common.preprocessing import is_image_space_channels_first
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from stable_baselines3.common.vec_env import VecEnv
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn
except ImportError as exc:  # pragma: no cover - exercised only without the extra
    raise ImportError(
        f"curriculum_envs.integrations.sb3 needs stable-baselines3 ({exc}); "
        "install it with: pip install 'curriculum-envs[sb3]'"
    ) from None

from curriculum_envs.parametric import LEVEL_SEED_KEY, TASK_KEY
from curriculum_envs.teachers import Teacher

__all__ = ["CurriculumSB3VecEnv", "make_sb3_vec_env", "MiniGridExtractor", "CURRICULUM_INFO_KEYS"]

CURRICULUM_INFO_KEYS = (
    TASK_KEY,
    LEVEL_SEED_KEY,
    "episode_id",
    "replay",
    "episode_task",
    "episode_return",
    "episode_replay",
    "finished_episode_id",
    "measured_task",  # the Procgen curriculum envs' own keys, with the same two meanings
    "episode_measured_task",
    "episode_level_seed",
    "episode_length",
)
"""Info keys written by the curriculum wrappers; on a finished step they are kept beside the
sub-env's last-step info (the others of the new episode's reset info go to ``reset_infos``)."""

_FINISHED_KEYS = (
    "episode_task",
    "episode_return",
    "episode_replay",
    "finished_episode_id",
    "episode_measured_task",
    "episode_level_seed",
    "episode_length",
)


def _unbatch(infos: Mapping[str, Any], index: int) -> dict[str, Any]:
    """Sub-env ``index``'s entries of a Gymnasium vector info dict (``_key`` masks honoured)."""
    single: dict[str, Any] = {}
    for key, value in infos.items():
        if key.startswith("_") or key in ("final_obs", "final_info"):
            continue
        mask = infos.get(f"_{key}")
        if mask is not None and not mask[index]:
            continue
        if isinstance(value, Mapping):
            single[key] = _unbatch(value, index)
        else:
            item = value[index]
            single[key] = item.copy() if isinstance(item, np.ndarray) else item
    return single


class CurriculumSB3VecEnv(VecEnv):
    """A Gymnasium vector env (``SAME_STEP`` autoreset) seen through SB3's ``VecEnv`` API.

    Args:
        venv: a :class:`~curriculum_envs.curriculum.CurriculumVectorEnv` built with
            ``autoreset_mode=AutoresetMode.SAME_STEP``, or a Gymnasium vector wrapper around one
            (e.g. :class:`~curriculum_envs.context.VectorTaskContextObservation`). Any other
            ``SAME_STEP`` vector env works too; it just has no ``teacher``.

    ``teacher``, ``task_space`` and :meth:`report_scores` reach the curriculum underneath, also
    through SB3's own wrappers (``VecTransposeImage``, ``VecNormalize`` forward attributes).
    ``seed(s)`` then ``reset()`` seeds the curriculum as ``venv.reset(seed=s)`` does.

    Example:
        >>> import gymnasium as gym, curriculum_envs
        >>> envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=2, teacher="dr",
        ...                     autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
        >>> vec_env = CurriculumSB3VecEnv(envs)
        >>> _ = vec_env.seed(0)
        >>> obs = vec_env.reset()
        >>> obs["image"].shape, vec_env.reset_infos[0]["task"].shape
        ((2, 7, 7, 3), (1,))
        >>> obs, rewards, dones, infos = vec_env.step(np.array([0, 1]))
        >>> len(infos), vec_env.teacher.name
        (2, 'domain_randomization')
        >>> vec_env.close()
    """

    def __init__(self, venv: VectorEnv) -> None:
        if not isinstance(venv, VectorEnv):
            raise TypeError(
                f"CurriculumSB3VecEnv wraps a gymnasium VectorEnv (e.g. gymnasium.make_vec(...)), "
                f"got {type(venv).__name__}"
            )
        mode = venv.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
        if AutoresetMode(mode) != AutoresetMode.SAME_STEP:
            raise ValueError(
                f"CurriculumSB3VecEnv needs autoreset_mode SAME_STEP (SB3 resets a finished sub-env "
                f"inside the step), got {AutoresetMode(mode).value}: build the env with "
                "gymnasium.make_vec(id, num_envs=N, teacher=..., autoreset_mode=gymnasium.vector."
                "AutoresetMode.SAME_STEP), or use make_sb3_vec_env(id, num_envs=N, teacher=...)"
            )
        self.venv = venv
        self._backend = self._find_backend(venv)
        super().__init__(venv.num_envs, venv.single_observation_space, venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(self.num_envs, dtype=np.float64)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._t_start = time.time()

    @staticmethod
    def _find_backend(venv: VectorEnv) -> SyncVectorEnv | AsyncVectorEnv | None:
        """The Sync/AsyncVectorEnv holding the sub-envs (for get_attr, env_method, ...)."""
        base = venv.unwrapped
        inner = getattr(base, "env", None)
        inner = getattr(inner, "env", inner)  # a slot adapter (VectorSlots) holds the vector env
        if isinstance(inner, (SyncVectorEnv, AsyncVectorEnv)):
            return inner
        return base if isinstance(base, (SyncVectorEnv, AsyncVectorEnv)) else None

    # ------------------------------------------------------------ curriculum
    @property
    def teacher(self) -> Teacher:
        """The teacher of the curriculum vector env underneath."""
        teacher = getattr(self.venv.unwrapped, "teacher", None)
        if teacher is None:
            raise AttributeError(f"{type(self.venv.unwrapped).__name__} has no teacher (not a CurriculumVectorEnv)")
        return teacher

    @property
    def task_space(self):
        """The task space Θ of the sub-envs."""
        return self.venv.unwrapped.metadata["task_space"]

    def report_scores(self, episode_ids: Iterable[int], scores: Iterable[float]) -> int:
        """Forward learner scores of finished episodes (see ``CurriculumVectorEnv.report_scores``)."""
        return self.venv.unwrapped.report_scores(episode_ids, scores)

    # ------------------------------------------------------------ VecEnv API
    def reset(self) -> VecEnvObs:
        seed = self._seeds[0] if any(s is not None for s in self._seeds) else None
        options = self._options[0] if any(self._options) else None
        if options is not None and any(o != options for o in self._options):
            raise ValueError(
                "CurriculumSB3VecEnv resets all sub-envs in one call: set_options(dict) with the same "
                f"options for every sub-env, got {self._options!r}"
            )
        obs, infos = self.venv.reset(seed=seed, options=options)
        self.reset_infos = [_unbatch(infos, i) for i in range(self.num_envs)]
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async(actions)")
        obs, rewards, terminations, truncations, infos = self.venv.step(self._actions)
        self._actions = None
        rewards = np.asarray(rewards, dtype=np.float32)
        dones = np.logical_or(terminations, truncations)
        self._returns += rewards
        self._lengths += 1
        final_obs = infos.get("final_obs")
        final_info = infos.get("final_info", {})
        list_infos: list[dict[str, Any]] = []
        for i in range(self.num_envs):
            current = _unbatch(infos, i)
            if not dones[i]:
                for key in _FINISHED_KEYS:
                    current.pop(key, None)
                list_infos.append(current)
                continue
            # SAME_STEP: `current` is the new episode's reset info plus the curriculum's keys.
            info = _unbatch(final_info, i)
            info.update({key: current[key] for key in CURRICULUM_INFO_KEYS if key in current})
            self.reset_infos[i] = {k: v for k, v in current.items() if k not in _FINISHED_KEYS}
            if final_obs is not None:  # Procgen never shows an episode's last frame: then no key at all,
                # since SB3's wrappers (VecTransposeImage, VecNormalize) test only for the key's presence
                info["terminal_observation"] = final_obs[i]
            info["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
            info["episode"] = {
                "r": float(self._returns[i]),
                "l": int(self._lengths[i]),
                "t": round(time.time() - self._t_start, 6),
            }
            self._returns[i] = 0.0
            self._lengths[i] = 0
            list_infos.append(info)
        return obs, rewards, dones.astype(bool), list_infos

    def close(self) -> None:
        self.venv.close()

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.render_mode != "rgb_array":
            warnings.warn(f"render_mode is {self.render_mode!r}; get_images() needs 'rgb_array'", stacklevel=2)
            return [None] * self.num_envs
        return list(self.venv.render())

    # ------------------------------------------------------ sub-env access
    def _require_backend(self) -> SyncVectorEnv | AsyncVectorEnv:
        if self._backend is None:
            raise AttributeError(
                f"{type(self.venv.unwrapped).__name__} keeps its sub-envs out of reach (no Sync/AsyncVectorEnv)"
            )
        return self._backend

    def _per_env(self, indices: VecEnvIndices, command: str, data: Any) -> list[Any]:
        """Run a Gymnasium worker command (``_call`` / ``_setattr``) on the chosen sub-envs only."""
        backend = self._require_backend()
        targets = list(self._get_indices(indices))
        if isinstance(backend, SyncVectorEnv):
            results = []
            for i in targets:
                env = backend.envs[i]
                if command == "_setattr":
                    env.set_wrapper_attr(*data)
                    results.append(None)
                else:
                    name, args, kwargs = data
                    attr = env.get_wrapper_attr(name)
                    results.append(attr(*args, **kwargs) if callable(attr) else attr)
            return results
        backend._assert_is_running()
        for i in targets:
            backend.parent_pipes[i].send((command, data))
        replies = [backend.parent_pipes[i].recv() for i in targets]
        backend._raise_if_errors([ok for _, ok in replies])
        return [result for result, _ in replies]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        backend = self._require_backend()
        if isinstance(backend, SyncVectorEnv):
            return [backend.envs[i].get_wrapper_attr(attr_name) for i in self._get_indices(indices)]
        return self._per_env(indices, "_call", (attr_name, (), {}))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._per_env(indices, "_setattr", (attr_name, value))

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        return self._per_env(indices, "_call", (method_name, method_args, method_kwargs))

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        """Sync sub-envs are inspected; sub-envs in worker processes report False."""
        backend = self._backend
        targets = list(self._get_indices(indices))
        if isinstance(backend, SyncVectorEnv):
            return [is_wrapped(backend.envs[i], wrapper_class) for i in targets]
        return [False] * len(targets)

    def __repr__(self) -> str:
        return f"CurriculumSB3VecEnv({self.venv!r})"


def make_sb3_vec_env(env_id: str, num_envs: int = 1, **kwargs: Any) -> CurriculumSB3VecEnv:
    """``gymnasium.make_vec(env_id, num_envs, autoreset_mode=SAME_STEP, **kwargs)`` as an SB3 VecEnv.

    ``kwargs`` go to the curriculum's vector entry point: ``teacher``, ``teacher_kwargs``,
    ``asynchronous``, ``seed``, env options.

    Example:
        >>> import curriculum_envs
        >>> vec_env = make_sb3_vec_env("CurriculumMultiRoom-v0", num_envs=2, teacher="ic")
        >>> vec_env.num_envs, vec_env.teacher.name
        (2, 'incremental')
        >>> vec_env.close()
    """
    if "autoreset_mode" in kwargs and AutoresetMode(kwargs["autoreset_mode"]) != AutoresetMode.SAME_STEP:
        raise ValueError(f"SB3 needs autoreset_mode SAME_STEP, got {kwargs['autoreset_mode']!r}")
    kwargs["autoreset_mode"] = AutoresetMode.SAME_STEP
    try:
        venv = gym.make_vec(env_id, num_envs=num_envs, **kwargs)
    except TypeError as exc:
        from curriculum_envs.registry import curriculum_ids

        if str(env_id).split(":")[-1] in curriculum_ids():
            raise
        raise TypeError(
            f"make_sb3_vec_env makes a curriculum vector env, and {env_id!r} is not one of this package's "
            f"ids ({exc}); for another env use SB3's own make_vec_env, or wrap a CurriculumVectorEnv of "
            "your ParametricWrapper envs in CurriculumSB3VecEnv"
        ) from None
    return CurriculumSB3VecEnv(venv)


class MiniGridExtractor(BaseFeaturesExtractor):
    """Features of a ``Dict`` observation with small grid images, for SB3's ``MultiInputPolicy``.

    Image entries (3-D ``Box``, channels first or last) go through two 2×2 convolutions (the
    standard MiniGrid encoder); every other entry is flattened (``Discrete`` arrives one-hot).
    The parts are concatenated and projected to ``features_dim``.

    Use it as ``PPO("MultiInputPolicy", env, policy_kwargs={"features_extractor_class":
    MiniGridExtractor, "normalize_images": False})``: minigrid images hold small integer codes,
    not pixels, so dividing by 255 only shrinks them.

    Example:
        >>> from curriculum_envs.multiroom import ParametricMultiRoom
        >>> space = ParametricMultiRoom().observation_space
        >>> extractor = MiniGridExtractor(space, features_dim=32)
        >>> obs = {"image": torch.zeros(5, 7, 7, 3), "direction": torch.zeros(5, 4)}
        >>> tuple(extractor(obs).shape)
        (5, 32)
    """

    def __init__(self, observation_space: spaces.Dict, features_dim: int = 64) -> None:
        if not isinstance(observation_space, spaces.Dict):
            raise TypeError(f"MiniGridExtractor takes a Dict observation space, got {observation_space}")
        super().__init__(observation_space, features_dim)
        self._channels_first: dict[str, bool] = {}
        extractors: dict[str, torch.nn.Module] = {}
        total = 0
        for key, subspace in observation_space.spaces.items():
            if is_image_space(subspace, normalized_image=True):
                first = is_image_space_channels_first(subspace)
                channels, height, width = subspace.shape if first else np.roll(subspace.shape, 1)
                self._channels_first[key] = first
                extractors[key] = torch.nn.Sequential(
                    torch.nn.Conv2d(int(channels), 16, kernel_size=2),
                    torch.nn.ReLU(),
                    torch.nn.Conv2d(16, 32, kernel_size=2),
                    torch.nn.ReLU(),
                    torch.nn.Flatten(),
                )
                total += 32 * max(int(height) - 2, 1) * max(int(width) - 2, 1)
            else:
                extractors[key] = torch.nn.Flatten()
                total += get_flattened_obs_dim(subspace)
        self.extractors = torch.nn.ModuleDict(extractors)
        self.linear = torch.nn.Sequential(torch.nn.Linear(total, features_dim), torch.nn.ReLU())

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        parts = []
        for key, extractor in self.extractors.items():
            value = observations[key].float()
            if key in self._channels_first and not self._channels_first[key]:
                value = value.permute(0, 3, 1, 2)
            parts.append(extractor(value))
        return self.linear(torch.cat(parts, dim=1))
