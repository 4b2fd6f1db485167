"""The run configuration: :class:`TrainConfig`, read from TOML / YAML files with overrides.

* :class:`TrainConfig` — what a run needs besides the preset: env id, teacher, seed, f_max,
  output folder, evaluation sizes, checkpoint frequency, device, logger, and ``ppo`` overrides
  of the preset's hyperparameters.
* :func:`load_config_file` — a ``.toml`` / ``.yaml`` / ``.yml`` / ``.json`` file as a dict.
* :func:`parse_override` — ``key=value`` strings (``ppo.lr=3e-4``) into nested dict entries.
* :func:`check_env_id` — an unregistered env id as an error naming close matches and the
  curriculum ids (before a preset is picked from it).

Example:
    >>> cfg = TrainConfig.from_dict({"env": "CurriculumMultiRoom-v0", "ppo": {"lr": 3e-4}})
    >>> resolved = cfg.resolve()
    >>> resolved["preset"], resolved["ppo"]["lr"], resolved["ppo"]["gamma"]
    ('multiroom', 0.0003, 0.995)
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from curriculum_envs.errors import UnknownNameError

from agents_torchrl.presets import PPOConfig, Preset, as_float, as_int, get_preset, preset_for_env

__all__ = ["TrainConfig", "DERIVED_KEYS", "check_env_id", "load_config_file", "parse_override", "merge"]

DERIVED_KEYS = frozenset({"task_space"})
"""Entries the trainer adds to ``config.json`` (facts about the env, not settings): ignored on input."""


@dataclass
class TrainConfig:
    """One training run. ``frames`` is f_max; ``preset`` None picks it from the env id.

    Beyond the obvious entries:

    * ``workers`` — 0: sub-envs stepped in the main process; N ≥ 1: every sub-env steps in its
      own worker process (gymnasium's ``AsyncVectorEnv`` inside the curriculum vector env, one
      teacher in the main process), so N must equal ``ppo.num_envs``.
    * ``score_function`` — the per-episode score reported to replay-based teachers (None: the
      preset's; ``"none"``: report nothing).
    * ``replay_gradient_mask`` — policy gradient only on replayed levels' steps (None: when the
      teacher asks for it, i.e. Robust PLR / ACCEL; True / False force it).
    * ``evaluator_episodes_per_task`` — EVALUATEAGENT's episodes per sampled θ_j, each on a fresh
      level, averaged into R_j. Alg. 2 evaluates "the agent ... on this task" without a count;
      4 is the smallest that reproduces App. F.1 on both domains with an untrained policy (20
      seeds, ``benchmarks/initial_update.py``): MultiRoom θ_i 1.058 ± 0.086, median 1.002 (paper
      1.056 ± 0.073, median 1.000); Leaper 13 of 20 trials mostly (R1, W0) (paper: 5 of 6), where
      one episode leaves 18 of 20 on the trivial (R0, W0), which App. F.1 never saw.
    * ``threads`` — torch's intra-op threads while the trainer lives (None: torch's default). On
      a shared or small CPU, 1 is often several times faster than oversubscribed threads.
    * ``time_limit`` — stop this invocation after so many seconds of training (checked after
      each update; a later ``--resume`` continues).
    """

    env: str = "CurriculumMultiRoom-v0"
    teacher: str = "curate"
    teacher_kwargs: dict[str, Any] = field(default_factory=dict)
    seed: int = 0
    frames: int = 100_000_000
    out: str = "runs/default"
    preset: str | None = None
    ppo: dict[str, Any] = field(default_factory=dict)
    eval_episodes: int = 128
    eval_envs: int = 64
    eval_every: int = 1
    evaluator_episodes_per_task: int = 4
    checkpoint_every: int = 10
    device: str = "cpu"
    logger: str = "csv"
    progress: bool = True
    fixed_task: list[float] | None = None
    solved_threshold: float | None = None
    max_updates: int | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    workers: int = 0
    score_function: str | None = None
    replay_gradient_mask: bool | None = None
    threads: int | None = None
    time_limit: float | None = None

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrainConfig:
        """A config from a mapping (a config file, a run's ``config.json``), checked by :meth:`validate`.

        The entries the trainer adds to ``config.json`` (:data:`DERIVED_KEYS`) are ignored; an
        unknown entry is an :class:`UnknownNameError` listing the known ones.
        """
        known = {f.name for f in dataclasses.fields(cls)}
        data = {k: v for k, v in data.items() if k not in DERIVED_KEYS}
        unknown = sorted(set(data) - known)
        if unknown:
            raise UnknownNameError(f"unknown config entries {unknown}; known: {', '.join(sorted(known))}")
        cfg = cls(**dict(data))
        cfg.validate()
        return cfg

    def validate(self) -> None:
        """Check and normalize every entry in place; a bad one raises ValueError naming the key and the value."""
        self.frames = as_int(self.frames, "frames")  # accepts 1e8
        self.seed = as_int(self.seed, "seed")
        if self.seed < 0:  # numpy's and gymnasium's seeding refuse it later, without naming the key
            raise ValueError(f"seed must be a non-negative integer, got {self.seed}")
        if not isinstance(self.env, str):
            raise ValueError(f"env must be a gym id string, got {self.env!r}")
        if not isinstance(self.teacher, str):  # a number from --set teacher=5 reached make_teacher's TypeError
            from curriculum_envs.teachers import teacher_names

            raise ValueError(
                f"teacher must be a teacher name (text), got {self.teacher!r}; known teachers: {', '.join(teacher_names())}"
            )
        if isinstance(self.out, os.PathLike):
            self.out = os.fspath(self.out)
        for name in ("teacher_kwargs", "ppo", "env_kwargs"):
            if not isinstance(getattr(self, name), Mapping):
                raise ValueError(
                    f"{name} must be a mapping of names to values (a JSON object), got {getattr(self, name)!r}"
                )
        for name in ("eval_episodes", "eval_envs", "eval_every", "evaluator_episodes_per_task", "checkpoint_every"):
            value = as_int(getattr(self, name), name)
            if value < 1:
                raise ValueError(f"{name} must be a positive integer, got {getattr(self, name)!r}")
            setattr(self, name, value)
        if self.frames < 1:
            raise ValueError(f"frames (f_max) must be positive, got {self.frames}")
        if self.logger not in ("csv", "tensorboard", "none"):
            raise ValueError(f"logger must be 'csv', 'tensorboard' or 'none', got {self.logger!r}")
        if self.max_updates is not None:
            self.max_updates = as_int(self.max_updates, "max_updates")
            if self.max_updates < 0:
                raise ValueError(f"max_updates must be a non-negative integer or null, got {self.max_updates}")
        if self.threads is not None:
            if isinstance(self.threads, bool) or as_int(self.threads, "threads") < 1:
                raise ValueError(f"threads must be a positive integer or null, got {self.threads!r}")
            self.threads = as_int(self.threads, "threads")
        if self.time_limit is not None:
            self.time_limit = as_float(self.time_limit, "time_limit (seconds)")
            if not self.time_limit > 0:
                raise ValueError(f"time_limit must be a positive number of seconds or null, got {self.time_limit!r}")
        workers = self.workers
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
            raise ValueError(f"workers must be a non-negative integer (0 = no worker processes), got {workers!r}")
        if self.score_function is not None and self.score_function not in (
            "positive_value_loss",
            "l1_value_loss",
            "none",
        ):
            raise ValueError(
                "score_function must be 'positive_value_loss', 'l1_value_loss', 'none' or None (the preset's), "
                f"got {self.score_function!r}"
            )
        if self.replay_gradient_mask is not None and not isinstance(self.replay_gradient_mask, bool):
            raise ValueError(
                f"replay_gradient_mask must be true, false or null (auto), got {self.replay_gradient_mask!r}"
            )
        if self.solved_threshold is not None:
            self.solved_threshold = as_float(self.solved_threshold, "solved_threshold")
            if not math.isfinite(self.solved_threshold):  # nan: a run that can never be solved
                raise ValueError(f"solved_threshold must be a finite number or null, got {self.solved_threshold!r}")
        if self.fixed_task is not None:
            entries = self.fixed_task if isinstance(self.fixed_task, list) else [self.fixed_task]
            self.fixed_task = [as_float(x, "fixed_task entry") for x in entries]

    def preset_obj(self) -> Preset:
        """The named preset, else the one picked from the env id (checked first: a misspelt id is
        reported as unknown, not as an env no preset matches)."""
        check_env_id(self.env)
        return get_preset(self.preset) if self.preset else preset_for_env(self.env)

    def ppo_config(self) -> PPOConfig:
        """The preset's PPO hyperparameters with this config's ``ppo`` overrides applied."""
        return self.preset_obj().ppo.with_overrides(self.ppo)

    def resolve(self) -> dict[str, Any]:
        """The fully resolved config (what ``config.json`` holds): preset named, every PPO value filled."""
        data = dataclasses.asdict(self)
        preset = self.preset_obj()
        data["preset"] = preset.name
        data["ppo"] = self.ppo_config().to_dict()
        data["score_function"] = self.score_function or preset.score_function
        if self.workers and self.workers != data["ppo"]["num_envs"]:
            raise ValueError(
                f"workers={self.workers}: gymnasium's AsyncVectorEnv runs one sub-env per worker process, so workers "
                f"must equal ppo.num_envs={data['ppo']['num_envs']} (or be 0 for no worker processes)"
            )
        return data


def check_env_id(env_id: str) -> None:
    """Raise :class:`UnknownNameError` naming close matches and this package's curriculum ids
    when ``env_id`` is not a registered gym id (instead of gymnasium's traceback later on)."""
    import gymnasium as gym

    from curriculum_envs import curriculum_ids  # importing the package registers its ids

    try:
        gym.spec(env_id)
        return
    except (gym.error.Error, ModuleNotFoundError):
        pass
    close = difflib.get_close_matches(env_id, list(gym.registry), n=3, cutoff=0.8)
    hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
    ours = sorted(i for i in curriculum_ids() if i.startswith("Curriculum") and "Terminal-" not in i)
    raise UnknownNameError(
        f"unknown env id {env_id!r}{hint} (curriculum ids: {', '.join(ours)}; Procgen games also have a "
        "...Terminal-v0 variant)"
    )


def load_config_file(path: str | Path) -> dict[str, Any]:
    """Read a TOML, YAML or JSON config file into a dict."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"cannot read config file {path}: {exc}") from None
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            data = tomllib.loads(text)
        elif suffix in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text) or {}
        elif suffix == ".json":
            data = json.loads(text)
        else:
            raise ValueError(f"config file {path} must end in .toml, .yaml, .yml or .json")
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"config file {path} is malformed: {exc}") from None
    except Exception as exc:  # yaml.YAMLError without importing yaml at module level
        if type(exc).__module__.startswith("yaml"):
            raise ValueError(f"config file {path} is malformed: {exc}") from None
        raise
    if not isinstance(data, dict):
        raise ValueError(f"config file {path} must hold a mapping at the top level, got {type(data).__name__}")
    return data


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        lowered = text.lower()
        if lowered in ("true", "false"):
            return lowered == "true"
        if lowered in ("none", "null"):
            return None
        return text


def parse_override(item: str) -> dict[str, Any]:
    """``"ppo.lr=3e-4"`` → ``{"ppo": {"lr": 0.0003}}`` (values parsed as JSON when they can be)."""
    if "=" not in item:
        raise ValueError(f"override {item!r} must look like key=value (e.g. ppo.lr=3e-4)")
    key, value = item.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ValueError(f"override {item!r} has an empty key")
    result: dict[str, Any] = {}
    node = result
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = _parse_value(value.strip())
    return result


def merge(base: Mapping[str, Any], update: Mapping[str, Any]) -> dict[str, Any]:
    """Recursive dict merge: ``update`` wins; nested mappings are merged, not replaced."""
    out = dict(base)
    for key, value in update.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out
