"""Algorithm 1 of the paper end to end: :class:`Trainer` and its run directory.

* :class:`Trainer` — builds the curriculum env, the agent, the evaluator, the PPO updater and
  TorchRL's collector, then loops: collect (ROLLOUTAGENTONPARALLELTASKS) → PPO update
  (UPDATEAGENT) → evaluate on θ_t (EVALUATEAGENT) → stop at R_S or f_max.
* :func:`train` — ``Trainer(config).run()`` in one call.

The curriculum (sampling tasks, UPDATECURRICULUM on R_S ≤ R_D or Δf_sync) lives in the env:
the trainer never calls the teacher except to install the evaluator before the first reset
(so CURATE's initial update plays the real policy) and to save / restore its state. Two more
things pass through the env, both only for replay-based teachers (Robust PLR, ACCEL):

* learner scores — after GAE, the mean over each finished episode's steps of max(Â_t, 0)
  (``positive_value_loss``) or |Â_t| (``l1_value_loss``), the preset's ``score_function``, go
  back through ``env.report_scores(episode_ids, scores)`` (see :mod:`agents_torchrl.scores`);
* gradient masking — when the teacher asks for it (:func:`teacher_wants_replay_mask`), steps of
  episodes that are not replays (``info["replay"]`` False) get no policy gradient
  (:data:`~agents_torchrl.ppo.GRADIENT_MASK_KEY`); the critic still learns from every step.

Worker processes (``workers`` = N = ``ppo.num_envs``): the curriculum vector env runs its
sub-envs in gymnasium's ``AsyncVectorEnv`` while its one teacher stays in this process, so
every task is still chosen, and every finished episode observed, here. TorchRL's multi-process
collectors would give each process its own env copy, hence its own teacher; they are not used.

Run directory (``config.out``)::

    config.json       resolved config, plus the env's task space (``task_space.to_dict()``)
    metrics.csv       one row per PPO update (update, frames, train_return, target_return, fps,
                      curriculum_mean, curriculum_std as JSON lists, losses, ...)
    curriculum.jsonl  one object per update: update, frames, tasks started, mean, std, teacher
    result.json       solved, updates_to_solve, frames_to_solve, updates, frames, target_return, ...
    checkpoint/       model.pt, teacher.json, trainer.json (see agents_torchrl.checkpoint)
    torchrl_logs/     TorchRL CSVLogger output (or TensorBoard events with logger="tensorboard")
"""

from __future__ import annotations

import agents_torchrl.torch_stack  # noqa: F401  (first: names the torchrl extra if it is missing)

import base64
import csv
import json
import math
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from tqdm.auto import tqdm

from curriculum_envs.errors import CheckpointError
from curriculum_envs.teachers import Teacher

from agents_torchrl.checkpoint import (
    CHECKPOINT_DIR,
    TRAINER_FILE,
    atomic_write_json,
    checkpoint_exists,
    config_hash,
    load_checkpoint,
    save_checkpoint,
)
from agents_torchrl.config import TrainConfig
from agents_torchrl.envs import (
    PolicyEvaluator,
    evaluation_env_id,
    make_vector_env,
    reports_episodes,
    task_space_of_vector_env,
    to_torchrl,
    unbatched_observation_spec,
    with_agent_transforms,
)
from agents_torchrl.models import build_policy, check_env_fits
from agents_torchrl.ppo import GRADIENT_MASK_KEY, PPOUpdater
from agents_torchrl.scores import EpisodeScores

__all__ = ["Trainer", "train", "METRIC_COLUMNS", "episode_statistics", "teacher_wants_replay_mask"]

METRIC_COLUMNS = [
    "update",
    "frames",
    "train_return",
    "train_episodes",
    "target_return",
    "fps",
    "curriculum_mean",
    "curriculum_std",
    "loss_policy",
    "loss_value",
    "entropy",
    "kl_approx",
    "clip_fraction",
    "grad_norm",
    "wall_time",
    "gradient_fraction",
    "scores_reported",
]
"""Columns of ``metrics.csv``, in order."""


def episode_statistics(batch: TensorDictBase) -> tuple[np.ndarray, np.ndarray]:
    """(returns of the episodes that ended in ``batch``, tasks of the episodes that started in it).

    Returns come from TorchRL's ``RewardSum`` at ``("next", "done")``; tasks from the ``task``
    entry (``info["task"]``) at ``is_init`` frames. Tasks are empty for an env without tasks.
    """
    done = batch.get(("next", "done")).squeeze(-1)
    returns = batch.get(("next", "episode_reward")).squeeze(-1)[done].double().cpu().numpy()
    if "task" in batch.keys():
        started = batch.get("is_init").squeeze(-1)
        tasks = batch.get("task")[started].double().cpu().numpy()
    else:
        tasks = np.zeros((0, 0))
    return returns, tasks


def teacher_wants_replay_mask(teacher: Teacher | None) -> bool:
    """Whether ``teacher`` wants policy gradients only on replayed levels (PLR⊥'s robustness).

    Teachers declare it with :attr:`Teacher.replay_updates_only` (True for Robust PLR and ACCEL).
    """
    return bool(getattr(teacher, "replay_updates_only", False))


def _rng_to_json(state: torch.Tensor) -> str:
    return base64.b64encode(state.numpy().tobytes()).decode()


def _rng_from_json(text: str) -> torch.Tensor:
    return torch.frombuffer(bytearray(base64.b64decode(text)), dtype=torch.uint8).clone()


def _torch_device(name: Any) -> torch.device:
    """``torch.device(name)``, else a ValueError naming the value and torch's device types.

    torch raises a bare RuntimeError (``Expected one of cpu, cuda, ... at start of device
    string: bogus``) that the CLI would print as a traceback; a misspelt ``--device`` is a
    usage error, so it becomes one line naming what was given and what is accepted.
    """
    try:
        return torch.device(name)
    except (RuntimeError, TypeError, ValueError) as exc:
        found = re.search(r"Expected one of (.+?) device type", str(exc))
        types = f"; torch's device types: {found.group(1)}" if found else ""
        raise ValueError(
            f"device {name!r} is not a torch device: expected e.g. 'cpu', 'cuda', 'cuda:1' or 'mps'{types}"
        ) from None


class _CounterReader:
    """Typed reads of ``trainer.json``'s counters, each error naming the file, the key and the type.

    The file is JSON a person may edit (or a crash may leave half-written by another tool), and
    a plain ``int(counters["updates"])`` reported ``invalid literal for int() with base 10: 'x'``
    without saying where; a negative count only failed later, deep inside numpy's seeding.
    """

    def __init__(self, counters: dict[str, Any], path: Path) -> None:
        self.counters, self.path = counters, path

    def _bad(self, key: str, expected: str) -> CheckpointError:
        return CheckpointError(f"checkpoint file {self.path}: {key!r} must be {expected}, got {self.counters[key]!r}")

    def count(self, key: str, *, optional: bool = False) -> Any:
        value = self.counters.get(key, None if optional else 0)
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise self._bad(key, "a non-negative integer" + (" or null" if optional else ""))
        return value

    def number(self, key: str, default: float) -> float:
        value = self.counters.get(key, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self._bad(key, "a number")
        return float(value)

    def flag(self, key: str) -> bool:
        value = self.counters.get(key, False)
        if not isinstance(value, bool):
            raise self._bad(key, "true or false")
        return value


def _as_list(value: Any) -> list[float] | None:
    if value is None:
        return None
    array = np.atleast_1d(np.asarray(value, dtype=np.float64))
    return [float(x) for x in array]


class Trainer:
    """Trains one agent on one env with one teacher, per Algorithm 1.

    Args:
        config: the run configuration.
        resume: continue the run in ``config.out`` from its checkpoint (same curriculum state,
            same counters). Without it, an existing checkpoint there is an error, not silently
            overwritten.
    """

    def __init__(self, config: TrainConfig, *, resume: bool = False) -> None:
        config.validate()
        self.config = config
        self.resolved = config.resolve()
        self.ppo = config.ppo_config()
        self.run_dir = Path(config.out)
        self.device = _torch_device(config.device)
        self.hash = config_hash(self.resolved)
        if not resume and checkpoint_exists(self.run_dir):
            raise CheckpointError(
                f"{self.run_dir} already holds a checkpoint: pass --resume {self.run_dir} to continue it, or "
                "choose another --out"
            )
        checkpoint = load_checkpoint(self.run_dir, expected_config_hash=self.hash, expected_config=self.resolved) if resume else None
        counters = checkpoint["trainer"] if checkpoint else {}
        read = _CounterReader(counters, self.run_dir / CHECKPOINT_DIR / TRAINER_FILE)
        self.update_count = read.count("updates")
        self.frames = read.count("frames")
        self.solved = read.flag("solved")
        self.updates_to_solve = read.count("updates_to_solve", optional=True)
        self.frames_to_solve = read.count("frames_to_solve", optional=True)
        self.target_return = read.number("target_return", float("nan"))
        self.best_target_return = read.number("best_target_return", float("-inf"))
        self.wall_time = read.number("wall_time", 0.0)
        self.scores_reported = read.count("scores_reported")

        self._previous_threads: int | None = None
        if config.threads is not None:
            self._previous_threads = torch.get_num_threads()
            torch.set_num_threads(config.threads)
        self._run_started = time.perf_counter()
        try:
            self._build(config, resume, checkpoint, counters)
        except BaseException:
            self._abandon_construction()
            raise

    def _abandon_construction(self) -> None:
        """Undo what a failed constructor did: close the envs built so far, restore torch's threads."""
        for name in ("vec", "evaluator"):
            part = getattr(self, name, None)
            if part is not None:
                try:
                    part.close()
                except Exception:  # noqa: BLE001 - the original error matters, not this one
                    pass
        if self._previous_threads is not None:
            torch.set_num_threads(self._previous_threads)
            self._previous_threads = None

    def _build(self, config: TrainConfig, resume: bool, checkpoint: dict[str, Any] | None,
               counters: dict[str, Any]) -> None:
        """Envs, agent, evaluator, PPO, logger and run files (the constructor's second half)."""
        torch.manual_seed(config.seed)
        np.random.seed(config.seed % 2**32)
        # 1. The training env, with its teacher. A resumed run re-seeds the level sequence
        #    (the teacher's own generator is restored from the checkpoint below).
        env_seed = config.seed if self.update_count == 0 else config.seed + 7919 * self.update_count
        self.vec = make_vector_env(
            config.env,
            self.ppo.num_envs,
            teacher=config.teacher,
            teacher_kwargs=config.teacher_kwargs,
            seed=env_seed,
            fixed_task=config.fixed_task,
            env_kwargs=config.env_kwargs,
            workers=config.workers,
        )
        self.teacher = getattr(self.vec, "teacher", None)
        self.task_space = task_space_of_vector_env(self.vec)
        if self.task_space is not None:
            self.resolved["task_space"] = self.task_space.to_dict()  # curate-plot / curate-eval read it
        solved = config.solved_threshold
        if solved is None and self.task_space is not None:
            solved = self.task_space.solved_threshold
        self.solved_threshold: float | None = solved
        # 2. The agent, from the env's specs, once the preset's network is known to fit them.
        check_env_fits(self.resolved["preset"], self.vec.single_observation_space, self.vec.single_action_space,
                       config.env)
        base = to_torchrl(self.vec, device=self.device)
        self.agent = build_policy(self.resolved["preset"], base.observation_spec, base.action_spec, device=self.device)
        # 3. The evaluator: installed before anything resets the env, so CURATE's initial
        #    update (run at the first task request) plays the current policy.
        eval_kwargs = {k: v for k, v in config.env_kwargs.items()}
        self.evaluator = PolicyEvaluator(
            evaluation_env_id(config.env),
            config.eval_envs,
            unbatched_observation_spec(base),
            seed=config.seed + 1_000_003,
            episodes_per_task=config.evaluator_episodes_per_task,
            device=self.device,
            env_kwargs=eval_kwargs,
            target_task=config.fixed_task,  # training on one fixed task: that task is the target
        ).bind(self.agent)
        if self.teacher is not None:
            self.teacher.set_evaluator(self.evaluator)
        # 4. PPO, and what it feeds back to a replay-based teacher.
        self.updater = PPOUpdater(self.agent, self.ppo, self.device)
        self.mask_replays, self.episode_scores = self._feedback_setup()
        if checkpoint is not None:
            self._restore(checkpoint)
        # 5. TorchRL's collector over the transformed env (its first reset happens here).
        self.env = with_agent_transforms(base, self.agent)
        self.collector: Collector | None = None
        self.logger = self._make_logger()
        self._write_run_files(resume)

    def _feedback_setup(self) -> tuple[bool, EpisodeScores | None]:
        """(mask non-replay steps?, score accumulator or None), from the config and the teacher."""
        episodic = reports_episodes(self.vec)
        mask = self.config.replay_gradient_mask
        if mask is None:
            mask = episodic and teacher_wants_replay_mask(self.teacher)
        elif mask and not episodic:
            raise ValueError(
                f"replay_gradient_mask=true needs a curriculum env that flags replays (info['replay']); "
                f"{self.config.env} with teacher={self.config.teacher!r} has none"
            )
        score_function = self.resolved["score_function"]
        teacher_score = getattr(self.teacher, "score_function", None)
        wants_scores = episodic and score_function != "none" and teacher_score not in (None, "maxmc")
        return bool(mask), EpisodeScores(score_function) if wants_scores else None

    def _feed_back(self, batch: TensorDictBase) -> int:
        """Report the finished episodes' scores of a prepared batch; mark its gradient mask. Returns scores matched."""
        if self.mask_replays:
            batch.set(GRADIENT_MASK_KEY, batch.get("replay").clone())
        if self.episode_scores is None:
            return 0
        ids, scores = self.episode_scores.add(
            batch.get("episode_id").cpu().numpy(),
            batch.get("advantage").squeeze(-1).double().cpu().numpy(),
            batch.get(("next", "done")).squeeze(-1).cpu().numpy(),
        )
        return int(self.vec.report_scores(ids, scores)) if ids else 0

    # ------------------------------------------------------------------ state
    def _restore(self, checkpoint: dict[str, Any]) -> None:
        try:
            self.agent.modules.load_state_dict(checkpoint["model"]["agent"])
            self.updater.load_state_dict(checkpoint["model"]["updater"])
        except (KeyError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise CheckpointError(f"checkpoint of {self.run_dir} does not fit this agent: {first}") from None
        trainer = checkpoint["trainer"]
        if self.updater.normalizer is not None and trainer.get("return_normalizer") is not None:
            self.updater.normalizer.load_state_dict(trainer["return_normalizer"])
        if self.teacher is not None:
            if checkpoint["teacher"] is None:
                raise CheckpointError(f"checkpoint of {self.run_dir} has no teacher state but the run has a teacher")
            self.teacher.load_state_dict(checkpoint["teacher"])
        try:
            self.evaluator.load_state_dict(trainer["evaluator"])
            torch.set_rng_state(_rng_from_json(trainer["rng"]["torch"]))
            np.random.set_state(tuple(trainer["rng"]["numpy"]))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError, RuntimeError) as exc:
            raise CheckpointError(f"checkpoint of {self.run_dir} has corrupt trainer state: {exc!r}") from None

    def state(self) -> dict[str, Any]:
        """The JSON-safe counters and RNG states written to ``trainer.json``."""
        np_state = np.random.get_state()
        return {
            "config_hash": self.hash,
            "config": self.resolved,
            "updates": self.update_count,
            "frames": self.frames,
            "solved": self.solved,
            "updates_to_solve": self.updates_to_solve,
            "frames_to_solve": self.frames_to_solve,
            "target_return": self.target_return,
            "best_target_return": self.best_target_return,
            "wall_time": self.wall_time,
            "scores_reported": self.scores_reported,
            "evaluator": self.evaluator.state_dict(),
            "return_normalizer": None if self.updater.normalizer is None else self.updater.normalizer.state_dict(),
            "rng": {
                "torch": _rng_to_json(torch.get_rng_state()),
                "numpy": [np_state[0], np_state[1].tolist(), int(np_state[2]), int(np_state[3]), float(np_state[4])],
            },
        }

    def save(self) -> Path:
        """Write the checkpoint now (atomic per file; trainer.json last)."""
        return save_checkpoint(
            self.run_dir,
            model={"agent": self.agent.modules.state_dict(), "updater": self.updater.state_dict()},
            teacher=None if self.teacher is None else self.teacher.state_dict(),
            trainer=self.state(),
        )

    # ---------------------------------------------------------------- outputs
    def _make_logger(self):
        if self.config.logger == "none":
            return None
        if self.config.logger == "tensorboard":
            try:
                from torchrl.record.loggers.tensorboard import TensorboardLogger

                return TensorboardLogger(exp_name="torchrl_logs", log_dir=str(self.run_dir))
            except ImportError as exc:
                raise ValueError(
                    f"logger='tensorboard' needs the tensorboard package ({exc}): pip install tensorboard "
                    "(or the curriculum-envs[tensorboard] extra), or use logger='csv'"
                ) from None
        from torchrl.record.loggers.csv import CSVLogger

        return CSVLogger(exp_name="torchrl_logs", log_dir=str(self.run_dir))

    def _write_run_files(self, resume: bool) -> None:
        self.run_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_json(self.run_dir / "config.json", self.resolved)
        metrics, curriculum = self.run_dir / "metrics.csv", self.run_dir / "curriculum.jsonl"
        if not resume:
            with metrics.open("w", newline="") as handle:
                csv.writer(handle).writerow(METRIC_COLUMNS)
            curriculum.write_text("")
            return
        # Drop rows written after the checkpoint (a crash between checkpoint and exit).
        if metrics.is_file():
            with metrics.open(newline="") as handle:
                rows = list(csv.reader(handle))
            kept = [rows[0]] + [r for r in rows[1:] if r and int(r[0]) <= self.update_count] if rows else [METRIC_COLUMNS]
            with metrics.open("w", newline="") as handle:
                csv.writer(handle).writerows(kept)
        if curriculum.is_file():
            lines = [ln for ln in curriculum.read_text().splitlines() if ln.strip()]
            kept_lines = [ln for ln in lines if json.loads(ln)["update"] <= self.update_count]
            curriculum.write_text("".join(ln + "\n" for ln in kept_lines))

    def _curriculum_summary(self, tasks: np.ndarray) -> tuple[list[float] | None, list[float] | None, dict[str, Any]]:
        described = self.teacher.describe() if self.teacher is not None else {}
        mean, std = _as_list(described.get("mean")), _as_list(described.get("std"))
        if mean is None and tasks.size:
            mean, std = _as_list(tasks.mean(axis=0)), _as_list(tasks.std(axis=0))
        if mean is None and self.config.fixed_task is not None:
            mean, std = list(self.config.fixed_task), [0.0] * len(self.config.fixed_task)
        return mean, std, described

    def _record(self, row: dict[str, Any], tasks: np.ndarray, described: dict[str, Any]) -> None:
        with (self.run_dir / "metrics.csv").open("a", newline="") as handle:
            csv.writer(handle).writerow(
                [json.dumps(row[c]) if c.startswith("curriculum_") else row[c] for c in METRIC_COLUMNS]
            )
        entry = {
            "update": row["update"],
            "frames": row["frames"],
            "tasks": tasks.tolist(),
            "mean": row["curriculum_mean"],
            "std": row["curriculum_std"],
            "teacher": json.loads(json.dumps(described, default=str)),
        }
        with (self.run_dir / "curriculum.jsonl").open("a") as handle:
            handle.write(json.dumps(entry) + "\n")
        if self.logger is not None:
            step = row["frames"]
            for key in ("train_return", "target_return", "fps", "loss_policy", "loss_value", "entropy", "kl_approx",
                        "clip_fraction", "grad_norm"):
                value = row[key]
                if isinstance(value, (int, float)) and math.isfinite(value):
                    self.logger.log_scalar(key, float(value), step=step)
            for key, value in described.items():
                if isinstance(value, bool) or value is None:
                    continue
                if isinstance(value, (int, float)):
                    self.logger.log_scalar(f"teacher/{key}", float(value), step=step)
                elif isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
                    for i, v in enumerate(value):
                        self.logger.log_scalar(f"teacher/{key}_{i}", float(v), step=step)

    def result(self) -> dict[str, Any]:
        return {
            "solved": self.solved,
            "updates_to_solve": self.updates_to_solve,
            "frames_to_solve": self.frames_to_solve,
            "updates": self.update_count,
            "frames": self.frames,
            "target_return": self.target_return,
            "best_target_return": self.best_target_return if math.isfinite(self.best_target_return) else None,
            "solved_threshold": self.solved_threshold,
            "env": self.config.env,
            "teacher": None if self.teacher is None else self.config.teacher,
            "seed": self.config.seed,
            "wall_time": self.wall_time,
        }

    # ------------------------------------------------------------------- loop
    def _done(self) -> bool:
        if self.solved or self.frames >= self.config.frames:
            return True
        limit = self.config.time_limit
        if limit is not None and time.perf_counter() - self._run_started >= limit:
            return True
        return self.config.max_updates is not None and self.update_count >= self.config.max_updates

    def planned_updates(self) -> int:
        """PPO updates this invocation runs unless θ_t is solved or ``time_limit`` stops it first.

        PPO trains on whole batches of ``num_envs × rollout_length`` frames, so f_max is reached
        by rounding the frames still to play up to whole updates (``max_updates`` may cap them).
        """
        if self.solved:
            return 0
        updates = -(-max(self.config.frames - self.frames, 0) // self.ppo.frames_per_batch)  # ceil
        if self.config.max_updates is not None:
            updates = min(updates, max(self.config.max_updates - self.update_count, 0))
        return updates

    def budget_note(self) -> str | None:
        """A line saying that f_max is rounded up to whole PPO updates, or None when it is not.

        Without it, ``--frames 100`` silently trained 8192 frames (one MultiRoom batch) and the
        progress bar claimed 100/100. None when f_max is a whole number of batches away, or when
        ``max_updates`` stops the run before f_max.
        """
        remaining = self.config.frames - self.frames
        updates = self.planned_updates()
        batch = self.ppo.frames_per_batch
        if remaining <= 0 or remaining % batch == 0 or updates * batch < remaining:
            return None
        shape = f"{self.ppo.num_envs} envs × {self.ppo.rollout_length} steps"
        plural = "s" if updates != 1 else ""
        if self.frames == 0:
            return (f"f_max {self.config.frames} frames is rounded up to {updates} PPO update{plural} of {batch} "
                    f"frames ({shape}): {updates * batch} frames in all")
        return (f"f_max {self.config.frames} frames with {self.frames} done: the remaining {remaining} are rounded up "
                f"to {updates} more PPO update{plural} of {batch} frames ({shape}), ending at "
                f"{self.frames + updates * batch} frames")

    def run(self, on_update: Callable[[dict[str, Any], Path | None], None] | None = None) -> dict[str, Any]:
        """Train until R_S on θ_t, f_max frames, or ``max_updates``; returns ``result.json``'s content.

        Says first when f_max is rounded up to whole PPO updates (:meth:`budget_note`); the
        progress bar counts the frames really collected, out of the frames the planned updates
        collect. ``on_update(row, checkpoint)`` is called after every PPO update with its
        ``metrics.csv`` row and the checkpoint folder when one was just written (else None): how a
        scheduler such as Ray Tune hears of progress and checkpoints.
        """
        cfg = self.config
        self._run_started = time.perf_counter()
        note = self.budget_note()
        if note is not None:
            print(f"{Path(cfg.out).name}: {note}", file=sys.stderr, flush=True)
        planned = self.frames + self.planned_updates() * self.ppo.frames_per_batch
        bar = tqdm(total=planned, initial=self.frames, unit="frame", unit_scale=True,
                   disable=not cfg.progress, dynamic_ncols=True, desc=Path(cfg.out).name)
        try:
            if not self._done():
                # No ("collector", "traj_ids"): nothing reads them (episodes are keyed by the env's
                # episode_id), and tracking them is per-step work on the collection hot path.
                self.collector = Collector(
                    self.env, self.agent.acting_policy(), frames_per_batch=self.ppo.frames_per_batch, total_frames=-1,
                    device=self.device, track_traj_ids=False,
                )
                started = time.perf_counter()
                for batch in self.collector:
                    # Collect experience (ROLLOUTAGENTONPARALLELTASKS) → Update policy (UPDATEAGENT).
                    returns, tasks = episode_statistics(batch)
                    batch = self.updater.prepare(batch)  # GAE (the scores need the advantages)
                    reported = self._feed_back(batch)
                    self.scores_reported += reported
                    stats = self.updater.update(batch)
                    self.collector.update_policy_weights_()
                    self.frames += int(batch.numel())
                    self.update_count += 1
                    # Evaluate agent on target task (EVALUATEAGENT) → Determine whether to continue.
                    if self.update_count % cfg.eval_every == 0:
                        self.target_return = self.evaluator.evaluate_target(cfg.eval_episodes)
                        self.best_target_return = max(self.best_target_return, self.target_return)
                        if self.solved_threshold is not None and self.target_return >= self.solved_threshold:
                            self.solved = True
                            self.updates_to_solve, self.frames_to_solve = self.update_count, self.frames
                    elapsed = time.perf_counter() - started
                    started += elapsed
                    self.wall_time += elapsed
                    mean, std, described = self._curriculum_summary(tasks)
                    row = {
                        "update": self.update_count,
                        "frames": self.frames,
                        "train_return": float(returns.mean()) if returns.size else float("nan"),
                        "train_episodes": int(returns.size),
                        "target_return": self.target_return,
                        "fps": batch.numel() / max(elapsed, 1e-9),
                        "curriculum_mean": mean,
                        "curriculum_std": std,
                        **{k: v for k, v in stats.to_dict().items() if k in METRIC_COLUMNS},
                        "wall_time": self.wall_time,
                        "scores_reported": reported,
                    }
                    self._record(row, tasks, described)
                    bar.update(int(batch.numel()))
                    bar.set_postfix(
                        fps=f"{row['fps']:.0f}",
                        R_train=f"{row['train_return']:.3f}",
                        R_target=f"{self.target_return:.3f}",
                        mean=_fmt(mean),
                        std=_fmt(std),
                        refresh=False,
                    )
                    saved = None
                    if self.update_count % cfg.checkpoint_every == 0 or self._done():
                        saved = self.save()
                    if on_update is not None:
                        on_update(row, saved)
                    if self._done():
                        break
            else:
                self.save()
        finally:
            bar.close()
            if self.collector is not None:
                self.collector.shutdown()
                self.collector = None
        result = self.result()
        atomic_write_json(self.run_dir / "result.json", result)
        return result

    def close(self) -> None:
        if self.collector is not None:
            self.collector.shutdown()
        self.evaluator.close()
        if not self.env.is_closed:
            self.env.close()
        if self._previous_threads is not None:
            torch.set_num_threads(self._previous_threads)
            self._previous_threads = None


def _fmt(values: list[float] | None) -> str:
    return "-" if values is None else "[" + ",".join(f"{v:.2f}" for v in values) + "]"


def train(config: TrainConfig, *, resume: bool = False) -> dict[str, Any]:
    """Train per ``config`` and return the result (``result.json``)."""
    trainer = Trainer(config, resume=resume)
    try:
        return trainer.run()
    finally:
        trainer.close()
