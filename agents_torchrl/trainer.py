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
  episodes that are not replays (``info["replay"]`` False) change no parameter
  (:data:`~agents_torchrl.ppo.GRADIENT_MASK_KEY`), and a rollout the teacher decided to explore
  makes no update at all (``teacher.begin_rollout()`` before each rollout; PLR⊥'s "gradient
  updates only occur on replayed levels"). ``gradient_updates`` counts the updates that took an
  optimizer step: the "PPO updates" of the paper's Table 1.

Worker processes (``workers`` = N = ``ppo.num_envs``): the curriculum vector env runs its
sub-envs in gymnasium's ``AsyncVectorEnv`` while its one teacher stays in this process, so
every task is still chosen, and every finished episode observed, here. TorchRL's multi-process
collectors would give each process its own env copy, hence its own teacher; they are not used.

The run directory (``config.out``) and what each of its files holds: :mod:`agents_torchrl.run_dir`.
"""

from __future__ import annotations

import agents_torchrl.torch_stack  # noqa: F401  (first: names the torchrl extra if it is missing)

import base64
import contextlib
import csv
import io
import json
import math
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from tqdm.auto import tqdm

from curriculum_envs.errors import CheckpointError
from curriculum_envs.teachers import Teacher
from curriculum_envs.teachers.readers import StateReader

from agents_torchrl.checkpoint import (
    TRAINER_FILE,
    checkpoint_exists,
    config_hash,
    load_checkpoint,
    save_checkpoint,
    tidy_checkpoint,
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
from agents_torchrl.run_dir import (
    RunDir,
    RunLock,
    RunWriteError,
    atomic_write_json,
    atomic_write_text,
    check_writable,
    read_text,
)
from agents_torchrl.scores import EpisodeScores

__all__ = ["Trainer", "train", "METRIC_COLUMNS", "episode_statistics", "teacher_wants_replay_mask", "torch_device"]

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


def torch_device(name: Any) -> torch.device:
    """``torch.device(name)``, else a ValueError naming the value and torch's device types.

    torch raises a bare RuntimeError (``Expected one of cpu, cuda, ... at start of device
    string: bogus``) that a console script would print as a traceback; a misspelt ``--device`` is
    a usage error, so it becomes one line naming what was given and what is accepted. A CUDA
    device on a machine without one is refused the same way, before any model is built.
    """
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError, ValueError) as exc:
        found = re.search(r"Expected one of (.+?) device type", str(exc))
        types = f"; torch's device types: {found.group(1)}" if found else ""
        raise ValueError(
            f"device {name!r} is not a torch device: expected e.g. 'cpu', 'cuda', 'cuda:1' or 'mps'{types}"
        ) from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {name!r}: no CUDA device is available here (torch.cuda.is_available() is False)")
    return device


class _CounterReader:
    """Typed reads of ``trainer.json``'s counters (:class:`StateReader`), each error naming the
    file, the key and the value: a plain ``int(counters["updates"])`` reported ``invalid literal
    for int() with base 10: 'x'`` without saying where; a negative count only failed later, deep
    inside numpy's seeding.
    """

    def __init__(self, counters: dict[str, Any], path: Path) -> None:
        self.counters, self.read = counters, StateReader(f"checkpoint file {path}: ")

    def count(self, key: str, *, optional: bool = False) -> Any:
        value = self.counters.get(key, None if optional else 0)
        return None if value is None and optional else self.read.integer(value, key)

    def number(self, key: str, default: float) -> float:
        """A number; NaN and ±inf are what the trainer writes before a first evaluation."""
        value = self.counters.get(key, default)
        if isinstance(value, float) and not math.isfinite(value):
            return value
        return self.read.number(value, key)

    def flag(self, key: str) -> bool:
        value = self.counters.get(key, False)
        if not isinstance(value, bool):
            raise self.read.bad(key, f"must be true or false, got {value!r}")
        return value


@contextlib.contextmanager
def _workers_ignore_interrupts() -> Iterator[None]:
    """Ignore SIGINT while env worker processes start, so they inherit the ignoring: a Ctrl-C in
    the terminal reaches every process of its group, and a worker it killed would break the
    update the trainer is finishing (see :meth:`Trainer._defer_interrupts`)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _as_list(value: Any) -> list[float] | None:
    if value is None:
        return None
    array = np.atleast_1d(np.asarray(value, dtype=np.float64))
    return [float(x) for x in array]


def _csv_line(cells: list[Any]) -> str:
    out = io.StringIO()
    csv.writer(out).writerow(cells)
    return out.getvalue()


def _kept_metric_rows(path: Path, updates: int) -> tuple[list[list[str]], list[str]]:
    """The rows of ``metrics.csv`` for updates 1..``updates`` (one each), and notes on what was dropped.

    A row with another number of cells than the header, or an update that is not a whole
    number, is torn (a kill mid-write: ``"1"`` may be the start of ``"17,..."``) and dropped
    rather than kept as a duplicate of update 1.
    """
    rows = list(csv.reader(io.StringIO(read_text(path, error=CheckpointError), newline="")))
    if not rows:
        return [], []
    width, kept, seen, torn = len(rows[0]), [], set(), 0
    for row in rows[1:]:
        if not row:
            continue
        try:
            update = int(row[0])
        except ValueError:
            update = None
        if len(row) != width or update is None:
            torn += 1
            continue
        if update <= updates and update not in seen:
            seen.add(update)
            kept.append(row)
    notes = [f"{path}: dropped {torn} torn row(s) (cut short by a kill while being written)"] if torn else []
    return kept, notes


def _kept_curriculum_lines(path: Path, updates: int) -> tuple[list[str], list[str]]:
    """The lines of ``curriculum.jsonl`` for updates 1..``updates``, and notes on what was dropped.

    A last line that is not JSON was cut short by a kill and is dropped (said in a note); a
    bad line before it is damage the trainer did not cause, a :class:`CheckpointError` naming it.
    """
    lines = [line for line in read_text(path, error=CheckpointError).splitlines() if line.strip()]
    kept, notes = [], []
    for number, line in enumerate(lines, start=1):
        try:
            update = json.loads(line)["update"]
            if isinstance(update, bool) or not isinstance(update, int):
                raise TypeError(update)
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            if number == len(lines):
                notes.append(f"{path}: dropped its torn last line (cut short by a kill while being written)")
                break
            raise CheckpointError(
                f"{path}:{number}: not a curriculum record ({exc!r}); fix or delete that line to resume"
            ) from None
        if update <= updates:
            kept.append(line)
    return kept, notes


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
        self.paths = RunDir(self.run_dir)
        self.device = torch_device(config.device)
        self.hash = config_hash(self.resolved)
        self._created_run_dir = not self.run_dir.exists()  # a refused run leaves no folder behind
        check_writable(self.run_dir, "the run's checkpoints and logs")
        self._lock: RunLock | None = RunLock.acquire(self.run_dir)  # until run() ends or close()
        try:
            checkpoint = self._open_run_dir(resume)
            counters = checkpoint["trainer"] if checkpoint else {}
            read = _CounterReader(counters, self.paths.checkpoint / TRAINER_FILE)
            self.update_count = read.count("updates")
            self.frames = read.count("frames")
            self.solved = read.flag("solved")
            self.updates_to_solve = read.count("updates_to_solve", optional=True)
            self.frames_to_solve = read.count("frames_to_solve", optional=True)
            self.target_return = read.number("target_return", float("nan"))
            self.best_target_return = read.number("best_target_return", float("-inf"))
            self.wall_time = read.number("wall_time", 0.0)
            self.scores_reported = read.count("scores_reported")
            self.gradient_updates = read.count("gradient_updates")
            self.gradient_updates_to_solve = read.count("gradient_updates_to_solve", optional=True)
        except BaseException:
            self._release_lock()
            raise

        self.saved_updates: int | None = self.update_count if checkpoint else None
        """The PPO update of the newest checkpoint on disk (None before the first)."""
        self._stop_requested = self._stop_now = False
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

    def _open_run_dir(self, resume: bool) -> dict[str, Any] | None:
        """Tidy what a killed run left, check the run directory fits ``resume``; the checkpoint or None."""
        for note in tidy_checkpoint(self.run_dir):
            self._say(note)
        for note in self._lock.notes if self._lock is not None else []:
            self._say(note)
        if not resume and checkpoint_exists(self.run_dir):
            raise CheckpointError(
                f"{self.run_dir} already holds a checkpoint: pass --resume {self.run_dir} to continue it, or "
                "choose another --out"
            )
        if not resume:
            return None
        return load_checkpoint(self.run_dir, expected_config_hash=self.hash, expected_config=self.resolved)

    def _say(self, message: str) -> None:
        print(f"{self.run_dir.name}: {message}", file=sys.stderr, flush=True)

    def _release_lock(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None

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
        self._release_lock()
        if self._created_run_dir:
            try:
                self.run_dir.rmdir()  # only if nothing was written into it
            except OSError:
                pass

    def _build(
        self, config: TrainConfig, resume: bool, checkpoint: dict[str, Any] | None, counters: dict[str, Any]
    ) -> None:
        """Envs, agent, evaluator, PPO, logger and run files (the constructor's second half)."""
        torch.manual_seed(config.seed)
        np.random.seed(config.seed % 2**32)
        # 1. The training env, with its teacher. A resumed run re-seeds the level sequence
        #    (the teacher's own generator is restored from the checkpoint below).
        env_seed = config.seed if self.update_count == 0 else config.seed + 7919 * self.update_count
        with _workers_ignore_interrupts():  # the trainer, not its env workers, decides what a Ctrl-C stops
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
        check_env_fits(
            self.resolved["preset"], self.vec.single_observation_space, self.vec.single_action_space, config.env
        )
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

    def _begin_rollout(self) -> None:
        """Tell the teacher a rollout starts (Robust PLR and ACCEL decide replay for all of it)."""
        if self.teacher is not None:
            self.teacher.begin_rollout()

    def _feed_back(self, batch: TensorDictBase) -> int:
        """Report the finished episodes' scores of a prepared batch; mark its gradient mask. Returns scores matched."""
        if self.mask_replays:
            mask = batch.get("replay").clone()
            if getattr(self.teacher, "rollout_replay", None) is False:
                mask.zero_()  # an exploration rollout: no update, whatever episodes ran into it
            batch.set(GRADIENT_MASK_KEY, mask)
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
            "gradient_updates": self.gradient_updates,
            "gradient_updates_to_solve": self.gradient_updates_to_solve,
            "evaluator": self.evaluator.state_dict(),
            "return_normalizer": None if self.updater.normalizer is None else self.updater.normalizer.state_dict(),
            "rng": {
                "torch": _rng_to_json(torch.get_rng_state()),
                "numpy": [np_state[0], np_state[1].tolist(), int(np_state[2]), int(np_state[3]), float(np_state[4])],
            },
        }

    def save(self) -> Path:
        """Write the checkpoint now, as a whole (the previous one is kept until it is complete)."""
        try:
            folder = save_checkpoint(
                self.run_dir,
                model={"agent": self.agent.modules.state_dict(), "updater": self.updater.state_dict()},
                teacher=None if self.teacher is None else self.teacher.state_dict(),
                trainer=self.state(),
            )
        except OSError as exc:
            kept = "no checkpoint" if self.saved_updates is None else f"the checkpoint of update {self.saved_updates}"
            raise RunWriteError(
                f"cannot write the checkpoint of update {self.update_count} in {self.run_dir}: "
                f"{exc.strerror or exc}; {kept} is kept"
            ) from None
        self.saved_updates = self.update_count
        return folder

    # ---------------------------------------------------------------- outputs
    def _make_logger(self):
        if self.config.logger == "none":
            return None
        if self.config.logger == "tensorboard":
            try:
                from torchrl.record.loggers.tensorboard import TensorboardLogger

                return TensorboardLogger(exp_name=RunDir.LOGS, log_dir=str(self.run_dir))
            except ImportError as exc:
                raise ValueError(
                    f"logger='tensorboard' needs the tensorboard package ({exc}): pip install tensorboard "
                    "(or the curriculum-envs[tensorboard] extra), or use logger='csv'"
                ) from None
        from torchrl.record.loggers.csv import CSVLogger

        return CSVLogger(exp_name=RunDir.LOGS, log_dir=str(self.run_dir))

    def _write_run_files(self, resume: bool) -> None:
        """config.json, and metrics.csv / curriculum.jsonl holding exactly the checkpoint's updates.

        On resume the logs are cut back to the checkpoint (rows written after it, by a run
        killed before its next checkpoint, are played again), and rewritten whole
        (:func:`atomic_write_text`): a kill during the rewrite leaves the old file. A torn last
        line (a kill in the middle of a write) is dropped and said; a missing metrics.csv gets
        its header.
        """
        atomic_write_json(self.paths.config, self.resolved)
        header = _csv_line(METRIC_COLUMNS)
        if not resume:
            atomic_write_text(self.paths.metrics, header)
            atomic_write_text(self.paths.curriculum, "")
            return
        metrics, curriculum = self.paths.metrics, self.paths.curriculum
        if metrics.is_file():
            rows, notes = _kept_metric_rows(metrics, self.update_count)
            atomic_write_text(metrics, header + "".join(_csv_line(r) for r in rows))
        else:
            atomic_write_text(metrics, header)
            notes = [f"{metrics} was missing: written anew with its header (the rows of earlier updates are lost)"]
        if curriculum.is_file():
            lines, more = _kept_curriculum_lines(curriculum, self.update_count)
            notes += more
            atomic_write_text(curriculum, "".join(line + "\n" for line in lines))
        for note in notes:
            self._say(note)

    def _curriculum_summary(self, tasks: np.ndarray) -> tuple[list[float] | None, list[float] | None, dict[str, Any]]:
        described = self.teacher.describe() if self.teacher is not None else {}
        mean, std = _as_list(described.get("mean")), _as_list(described.get("std"))
        if mean is None and tasks.size:
            mean, std = _as_list(tasks.mean(axis=0)), _as_list(tasks.std(axis=0))
        if mean is None and self.config.fixed_task is not None:
            mean, std = list(self.config.fixed_task), [0.0] * len(self.config.fixed_task)
        return mean, std, described

    def _record(self, row: dict[str, Any], tasks: np.ndarray, described: dict[str, Any]) -> None:
        line = _csv_line([json.dumps(row[c]) if c.startswith("curriculum_") else row[c] for c in METRIC_COLUMNS])
        entry = {
            "update": row["update"],
            "frames": row["frames"],
            "tasks": tasks.tolist(),
            "mean": row["curriculum_mean"],
            "std": row["curriculum_std"],
            "teacher": json.loads(json.dumps(described, default=str)),
        }
        try:
            with self.paths.metrics.open("a", newline="") as handle:
                handle.write(line)
            with self.paths.curriculum.open("a") as handle:
                handle.write(json.dumps(entry) + "\n")
        except OSError as exc:
            kept = "no checkpoint" if self.saved_updates is None else f"the checkpoint of update {self.saved_updates}"
            raise RunWriteError(
                f"cannot append update {row['update']} to the logs in {self.run_dir}: {exc.strerror or exc}; "
                f"{kept} is kept (resume cuts the logs back to it)"
            ) from None
        if self.logger is not None:
            step = row["frames"]
            for key in (
                "train_return",
                "target_return",
                "fps",
                "loss_policy",
                "loss_value",
                "entropy",
                "kl_approx",
                "clip_fraction",
                "grad_norm",
            ):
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
        """Table 1's statistics of the run so far (what ``result.json`` holds)."""
        return {
            "solved": self.solved,
            "updates_to_solve": self.updates_to_solve,
            "frames_to_solve": self.frames_to_solve,
            "updates": self.update_count,
            "gradient_updates": self.gradient_updates,
            "gradient_updates_to_solve": self.gradient_updates_to_solve,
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
            return (
                f"f_max {self.config.frames} frames is rounded up to {updates} PPO update{plural} of {batch} "
                f"frames ({shape}): {updates * batch} frames in all"
            )
        return (
            f"f_max {self.config.frames} frames with {self.frames} done: the remaining {remaining} are rounded up "
            f"to {updates} more PPO update{plural} of {batch} frames ({shape}), ending at "
            f"{self.frames + updates * batch} frames"
        )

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
        bar = tqdm(
            total=planned,
            initial=self.frames,
            unit="frame",
            unit_scale=True,
            disable=not cfg.progress,
            dynamic_ncols=True,
            desc=Path(cfg.out).name,
        )
        if self._lock is None:  # a second run() of this trainer
            self._lock = RunLock.acquire(self.run_dir)
        self._stop_requested = self._stop_now = False
        restore_signals = self._defer_interrupts()
        try:
            if not self._done():
                # No ("collector", "traj_ids"): nothing reads them (episodes are keyed by the env's
                # episode_id), and tracking them is per-step work on the collection hot path.
                self._begin_rollout()
                self.collector = Collector(
                    self.env,
                    self.agent.acting_policy(),
                    frames_per_batch=self.ppo.frames_per_batch,
                    total_frames=-1,
                    device=self.device,
                    track_traj_ids=False,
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
                    self.gradient_updates += stats.gradient_steps > 0
                    self._begin_rollout()  # before the collector gathers the next batch
                    # Evaluate agent on target task (EVALUATEAGENT) → Determine whether to continue.
                    if self.update_count % cfg.eval_every == 0:
                        self.target_return = self.evaluator.evaluate_target(cfg.eval_episodes)
                        self.best_target_return = max(self.best_target_return, self.target_return)
                        if self.solved_threshold is not None and self.target_return >= self.solved_threshold:
                            self.solved = True
                            self.updates_to_solve, self.frames_to_solve = self.update_count, self.frames
                            self.gradient_updates_to_solve = self.gradient_updates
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
                    if self.update_count % cfg.checkpoint_every == 0 or self._done() or self._stop_requested:
                        saved = self.save()
                    if on_update is not None:
                        on_update(row, saved)
                    if self._done() or self._stop_requested:
                        break
            else:
                self.save()
        except Exception:
            if self._stop_now:  # the interrupt surfaced as another error (TorchRL's loss wraps it)
                raise KeyboardInterrupt from None
            raise
        finally:
            restore_signals()
            bar.close()
            if self.collector is not None:
                self.collector.shutdown(close_env=False)  # the env is the trainer's: a later run() steps it on
                self.collector = None
            if self._stop_requested or self._stop_now:
                self._release_lock()
        if self._stop_requested:
            raise KeyboardInterrupt
        result = self.result()
        atomic_write_json(self.paths.result, result)
        self._release_lock()
        return result

    def _defer_interrupts(self) -> Callable[[], None]:
        """Make SIGINT / SIGTERM stop the run at the end of the current update (whose row and
        checkpoint are then written); a second one stops at once, keeping the newest checkpoint.
        Returns the function that puts the previous handlers back.

        An interrupt inside an update would otherwise leave a checkpoint without its log row, or
        surface in TorchRL's loss as an unrelated RuntimeError with nothing saved.
        """
        if threading.current_thread() is not threading.main_thread():
            return lambda: None
        previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

        def handler(signum: int, frame: Any) -> None:
            if self._stop_requested:
                self._stop_now = True
                raise KeyboardInterrupt
            self._stop_requested = True
            self._say(
                f"{signal.Signals(signum).name}: stopping at the end of this PPO update (its log row and "
                "checkpoint are written); interrupt again to stop now and keep "
                + ("no checkpoint" if self.saved_updates is None else f"the checkpoint of update {self.saved_updates}")
            )

        for sig in previous:
            signal.signal(sig, handler)

        def restore() -> None:
            for sig, old in previous.items():
                signal.signal(sig, old)

        return restore

    def close(self) -> None:
        """Shut down the collector, the evaluator and the env."""
        self._release_lock()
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
