"""Hyperparameter presets of the reference learner, one per column of the paper's Table 2.

* :class:`PPOConfig` — every PPO hyperparameter the trainer reads (frozen dataclass, JSON-safe).
* :data:`PRESETS` — ``multiroom`` (Table 2, MiniGrid column), ``procgen`` (Table 2, Procgen
  column: Leaper and Maze, T = 500), ``procgen-t1000`` / ``-t4000`` / ``-t6000`` (the other
  Procgen games: App. D.3's rollout of the nearest power of two of T with minibatches of 2048
  samples, picked from the game's name, -T variants included), ``bipedal`` (the BipedalWalker agent of the CURATE code base), ``mlp`` (small Tanh
  MLPs for your own env with flat observations and Discrete or Box actions; ``--preset mlp``).
* :func:`get_preset`, :func:`preset_for_env` — look a preset up by name or by gym id.

A preset bundles the network (``model``, see :mod:`agents_torchrl.models`) with its PPO
settings, because the two were tuned together; a run may still override any single field
(``dataclasses.replace`` / :meth:`PPOConfig.with_overrides`).

Example:
    >>> preset = preset_for_env("CurriculumMultiRoom-v0")
    >>> preset.name, preset.ppo.gamma, preset.ppo.num_envs, preset.ppo.recurrent
    ('multiroom', 0.995, 32, True)
    >>> preset.ppo.frames_per_batch, preset.ppo.minibatch_size
    (8192, 8192)
    >>> get_preset("procgen").ppo.minibatch_size   # 64 envs × 512 steps / 16 minibatches
    2048
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from curriculum_envs.errors import UnknownNameError

__all__ = [
    "PPOConfig",
    "Preset",
    "PRESETS",
    "PROCGEN_EPISODE_LENGTHS",
    "PROCGEN_MINIBATCH_SAMPLES",
    "get_preset",
    "preset_for_env",
    "preset_names",
]

ValueLoss = Literal["l2", "smooth_l1", "l1"]


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters (names follow Table 2 of the paper).

    ``frames_per_batch`` = ``num_envs × rollout_length`` frames are collected per PPO update;
    each of ``epochs`` passes over them is split into ``minibatches`` minibatches. A recurrent
    agent is trained on whole ``[env, time]`` rows, so ``num_envs`` must be divisible by
    ``minibatches`` there; a feed-forward agent on shuffled single transitions.
    """

    gamma: float = 0.99
    gae_lambda: float = 0.95
    rollout_length: int = 256
    epochs: int = 4
    minibatches: int = 4
    clip_epsilon: float = 0.2
    clip_value_loss: bool = False
    num_envs: int = 16
    lr: float = 3e-4
    adam_eps: float = 1e-5
    entropy_coef: float = 0.0
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    normalize_advantage: bool = True
    normalize_returns: bool = False
    value_loss: ValueLoss = "l2"
    recurrent: bool = False
    sequence_length: int = 32

    def __post_init__(self) -> None:
        for name in ("rollout_length", "epochs", "minibatches", "num_envs", "sequence_length"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"PPOConfig.{name} must be a positive integer, got {value!r}")
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"PPOConfig.{name} must lie in [0, 1], got {getattr(self, name)!r}")
        # NaN passes every comparison below unless refused here (clip_epsilon=nan trained silently)
        for name in ("lr", "adam_eps", "clip_epsilon", "max_grad_norm", "entropy_coef", "value_coef"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"PPOConfig.{name} must be a finite number, got {value!r}")
        for name in ("lr", "adam_eps", "clip_epsilon", "max_grad_norm"):
            if getattr(self, name) <= 0:
                raise ValueError(f"PPOConfig.{name} must be positive, got {getattr(self, name)!r}")
        for name in ("entropy_coef", "value_coef"):
            if getattr(self, name) < 0:
                raise ValueError(f"PPOConfig.{name} must be ≥ 0, got {getattr(self, name)!r}")
        if self.value_loss not in ("l2", "smooth_l1", "l1"):
            raise ValueError(f"PPOConfig.value_loss must be 'l2', 'smooth_l1' or 'l1', got {self.value_loss!r}")
        if self.recurrent and self.rollout_length % self.sequence_length:
            raise ValueError(
                f"rollout_length={self.rollout_length} must be a multiple of sequence_length={self.sequence_length}"
            )
        if self.recurrent and self.num_sequences % self.minibatches:
            raise ValueError(
                f"a recurrent agent trains on whole sequences: num_envs × rollout_length / sequence_length = "
                f"{self.num_sequences} must be divisible by minibatches={self.minibatches}"
            )
        if not self.recurrent and self.frames_per_batch % self.minibatches:
            raise ValueError(
                f"num_envs × rollout_length = {self.frames_per_batch} is not divisible by minibatches={self.minibatches}"
            )

    @property
    def frames_per_batch(self) -> int:
        """Frames collected per PPO update (``num_envs × rollout_length``)."""
        return self.num_envs * self.rollout_length

    @property
    def num_sequences(self) -> int:
        """Sequences of ``sequence_length`` steps per batch (recurrent agents)."""
        return self.num_envs * (self.rollout_length // self.sequence_length)

    @property
    def minibatch_size(self) -> int:
        """Transitions per minibatch."""
        return self.frames_per_batch // self.minibatches

    def with_overrides(self, overrides: Mapping[str, Any]) -> PPOConfig:
        """A copy with some fields replaced; unknown names raise with the list of known ones."""
        known = {f.name: f for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - set(known))
        if unknown:
            raise UnknownNameError(f"unknown PPO hyperparameter(s) {unknown}; known: {', '.join(sorted(known))}")
        coerced = {}
        for name, value in overrides.items():
            current = getattr(self, name)
            if isinstance(current, bool):
                coerced[name] = _as_bool(value, name)
            elif isinstance(current, int):
                coerced[name] = as_int(value, f"ppo.{name}")
            elif isinstance(current, float):
                coerced[name] = as_float(value, f"ppo.{name}")
            else:
                coerced[name] = value
        return dataclasses.replace(self, **coerced)

    def to_dict(self) -> dict[str, Any]:
        """The preset as plain JSON values (written into ``config.json``)."""
        return dataclasses.asdict(self)


def as_int(value: Any, name: str) -> int:
    """``value`` as an integer (``8``, ``"8"``, ``1e8``); anything else raises a ValueError that
    names the setting, so ``--set ppo.num_envs=abc`` says which key was wrong and what it takes."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    number: Any = value
    if isinstance(value, str):
        try:
            return int(value.strip())
        except ValueError:
            try:
                number = float(value)
            except ValueError:
                number = None
    if isinstance(number, float) and number.is_integer():
        return int(number)
    raise ValueError(f"{name} must be an integer, got {value!r}")


def as_float(value: Any, name: str) -> float:
    """``value`` as a float (``3e-4``, ``"3e-4"``, ``1``); anything else raises a ValueError naming the setting."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    raise ValueError(f"{name} must be a number (e.g. 3e-4), got {value!r}")


def _as_bool(value: Any, name: str) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("1", "true", "yes", "on", "0", "false", "no", "off"):
        return value.lower() in ("1", "true", "yes", "on")
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    raise ValueError(f"PPO hyperparameter {name} must be a boolean, got {value!r}")


PROCGEN_EPISODE_LENGTHS: dict[str, int] = {
    "Maze": 500, "Leaper": 500,
    "CaveFlyer": 1000, "Chaser": 1000, "Climber": 1000, "CoinRun": 1000, "Dodgeball": 1000, "FruitBot": 1000,
    "Heist": 1000, "Jumper": 1000, "Miner": 1000, "Ninja": 1000, "StarPilot": 1000,
    "BossFight": 4000, "Plunder": 4000,
    "BigFish": 6000,
}  # fmt: skip
"""Each Procgen game's maximum episode length T (the paper's Table 4; the -T variants keep it)."""

PROCGEN_MINIBATCH_SAMPLES = 2048
"""App. D.3: "we select minibatches per epoch such that each minibatch has 2048 samples"."""


def _power_of_two(steps: int) -> int:
    """The power of two nearest to ``steps`` (the lower one on a tie): App. D.3's PPO rollout."""
    lower = 1 << (int(steps).bit_length() - 1)
    return lower if steps - lower <= 2 * lower - steps else 2 * lower


@dataclass(frozen=True)
class Preset:
    """A network (``model``, a name known to :func:`agents_torchrl.models.build_policy`) and its PPO settings.

    ``env_patterns`` are substrings of gym ids that select this preset (case-insensitive).
    ``score_function`` is the per-episode score the learner reports to replay-based teachers
    (Robust PLR, ACCEL) through ``env.report_scores``: ``"positive_value_loss"`` (mean of
    max(Â_t, 0); MultiRoom, BipedalWalker) or ``"l1_value_loss"`` (mean |Â_t|; Procgen).
    """

    name: str
    model: str
    ppo: PPOConfig
    env_patterns: tuple[str, ...] = field(default=())
    description: str = ""
    score_function: str = "positive_value_loss"


PRESETS: dict[str, Preset] = {
    # Table 2, MiniGrid column: the DCD MiniGrid agent (Jiang et al., 2021a).
    "multiroom": Preset(
        name="multiroom",
        model="multiroom",
        ppo=PPOConfig(
            gamma=0.995,
            gae_lambda=0.95,
            rollout_length=256,
            epochs=5,
            minibatches=1,
            clip_epsilon=0.2,
            clip_value_loss=True,
            num_envs=32,
            lr=1e-4,
            adam_eps=1e-5,
            entropy_coef=0.0,
            value_coef=0.5,
            max_grad_norm=0.5,
            normalize_advantage=True,
            normalize_returns=False,
            value_loss="l2",
            recurrent=True,
        ),
        env_patterns=("multiroom", "minigrid"),
        description="DCD MiniGrid agent: conv + direction embedding + LSTM(256), Table 2 MiniGrid column",
    ),
    # Table 2, Procgen column: IMPALA-CNN of Cobbe et al. (2020) as used by PLR.
    "procgen": Preset(
        name="procgen",
        model="procgen",
        ppo=PPOConfig(
            gamma=0.999,
            gae_lambda=0.95,
            rollout_length=512,
            epochs=3,
            minibatches=16,
            clip_epsilon=0.2,
            clip_value_loss=True,
            num_envs=64,
            lr=5e-4,
            adam_eps=1e-5,
            entropy_coef=0.01,
            value_coef=0.5,
            max_grad_norm=0.5,
            normalize_advantage=True,
            normalize_returns=True,
            value_loss="l2",
            recurrent=False,
        ),
        env_patterns=("procgen", "leaper", "maze"),
        description="IMPALA-CNN 16/32/32, Table 2 Procgen column (T = 500: Leaper, Maze)",
        score_function="l1_value_loss",
    ),
    # App. D.3 for the other games: rollout = the nearest power of two of the game's episode
    # length T (Table 4), minibatches of 2048 samples; everything else as Table 2's Procgen column.
    **{
        f"procgen-t{length}": Preset(
            name=f"procgen-t{length}",
            model="procgen",
            ppo=PPOConfig(
                gamma=0.999,
                gae_lambda=0.95,
                rollout_length=_power_of_two(length),
                epochs=3,
                minibatches=64 * _power_of_two(length) // PROCGEN_MINIBATCH_SAMPLES,
                clip_epsilon=0.2,
                clip_value_loss=True,
                num_envs=64,
                lr=5e-4,
                adam_eps=1e-5,
                entropy_coef=0.01,
                value_coef=0.5,
                max_grad_norm=0.5,
                normalize_advantage=True,
                normalize_returns=True,
                value_loss="l2",
                recurrent=False,
            ),
            env_patterns=tuple(game.lower() for game, steps in PROCGEN_EPISODE_LENGTHS.items() if steps == length),
            description=f"IMPALA-CNN 16/32/32, Table 2 Procgen column with App. D.3's rollout for T = {length}: "
            f"{_power_of_two(length)} steps, minibatches of {PROCGEN_MINIBATCH_SAMPLES}",
            score_function="l1_value_loss",
        )
        for length in sorted(set(PROCGEN_EPISODE_LENGTHS.values()) - {500})
    },
    # BipedalWalker agent (not in Table 2): separate Tanh MLPs, state-independent log-std.
    "bipedal": Preset(
        name="bipedal",
        model="bipedal",
        ppo=PPOConfig(
            gamma=0.99,
            gae_lambda=0.9,
            rollout_length=2048,
            epochs=5,
            minibatches=32,
            clip_epsilon=0.2,
            clip_value_loss=False,
            num_envs=16,
            lr=3e-4,
            adam_eps=1e-5,
            entropy_coef=1e-3,
            value_coef=0.5,
            max_grad_norm=0.5,
            normalize_advantage=True,
            normalize_returns=True,
            value_loss="smooth_l1",
            recurrent=False,
        ),
        env_patterns=("bipedal",),
        description="separate 64-64 Tanh MLPs, diagonal Gaussian, BipedalWalker",
    ),
    # Your own env with flat vector observations (not in the paper): never picked from an env id,
    # ask for it with --preset mlp. Common small-env PPO settings (as CleanRL's ppo.py).
    "mlp": Preset(
        name="mlp",
        model="mlp",
        ppo=PPOConfig(
            gamma=0.99,
            gae_lambda=0.95,
            rollout_length=128,
            epochs=4,
            minibatches=4,
            clip_epsilon=0.2,
            num_envs=8,
            lr=2.5e-4,
            entropy_coef=0.01,
        ),
        description="separate 64-64 Tanh MLPs for flat Box observations; categorical (Discrete) or "
        "diagonal Gaussian (Box) actions",
    ),
}
"""The built-in presets, by name."""


def preset_names() -> list[str]:
    """The names of the built-in presets, sorted."""
    return sorted(PRESETS)


def get_preset(name: str | Preset) -> Preset:
    """The preset called ``name`` (a Preset is returned as it is)."""
    if isinstance(name, Preset):
        return name
    try:
        return PRESETS[name.strip().lower()]
    except (KeyError, AttributeError):
        raise UnknownNameError(f"unknown preset {name!r}; known presets: {', '.join(preset_names())}") from None


def preset_for_env(env_id: str) -> Preset:
    """The preset whose ``env_patterns`` match ``env_id`` (e.g. ``CurriculumMultiRoom-v0`` → multiroom)."""
    lowered = env_id.lower()
    matches = [p for p in PRESETS.values() if any(pattern in lowered for pattern in p.env_patterns)]
    if len(matches) != 1:
        raise UnknownNameError(
            f"cannot pick a preset for env {env_id!r} ({'several match' if matches else 'none matches'}); "
            f"pass one of {', '.join(preset_names())} explicitly (--preset)"
        )
    return matches[0]
