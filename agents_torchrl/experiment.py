"""``curate-experiment``: the paper's experiments (methods × seeds for one domain) in one command.

Every run is one ``curate-train`` process with the paper's protocol, which the trainer applies
per run: the agent is evaluated on the target task θ_t after every PPO update and training stops
once the target return reaches R_S, or at f_max frames. This module only plans the runs, runs
them in parallel worker processes (``--jobs``), skips finished run directories and resumes
unfinished ones (``curate-train --resume``), then prints the statistics of the paper's Table 1 and
writes the combined plots (:mod:`agents_torchrl.plots`).

* :data:`METHODS` — method name → (teacher, teacher kwargs): ``curate``, ``curate-0.3`` (CURATE
  with R_S = 0.3 for training tasks), ``ic``, ``dr``, ``nc``, ``robust_plr``, ``accel``.
* :data:`DOMAINS` — domain name → env id, the paper's f_max and number of trials.
* :data:`BUDGETS` — ``paper``, ``cpu``, ``hours``, ``tiny``: how f_max, the seeds and the batch are scaled
  for a machine without a GPU; the chosen budget is stated in the output.
* :func:`run_outcome`, :func:`table1_stats`, :func:`format_table` — Table 1's statistics as pure
  functions (golden-tested in ``tests/agents_torchrl/test_experiment.py``).

Layout of ``--out`` (default ``runs/experiment-<domain>-<budget>``)::

    <method>/seed<k>/      one curate-train run directory each (config.json, metrics.csv, ...)
    <method>/seed<k>.log   that run's console output
    table.md               the printed tables
    summary.json           per-method statistics and per-run outcomes
    plots/                 learning curves of all methods, curriculum histories per run

Example::

    curate-experiment --domain multiroom --budget tiny --jobs 2
    curate-experiment --domain multiroom --methods curate,ic --seeds 3 --budget cpu --jobs 2
    curate-experiment --domain multiroom --budget paper --ray auto --gpus-per-trial 0.25 --out /shared/table1

With ``--ray [ADDRESS]`` every run is a Ray Tune trial instead (:mod:`agents_torchrl.experiment_ray`):
same run directories and tables, Tune's state in ``<out>/tune/``.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from agents_torchrl.cli import frames_flag
from agents_torchrl.run_dir import RunDir, read_json_or_none

__all__ = [
    "METHODS",
    "DOMAINS",
    "BUDGETS",
    "Method",
    "Domain",
    "Budget",
    "RunSpec",
    "Outcome",
    "Table1Stats",
    "run_outcome",
    "last_update_tasks",
    "table1_stats",
    "format_table",
    "run_status",
    "plan_runs",
    "method_settings",
    "describe_settings",
    "train_command",
    "main",
]


# ------------------------------------------------------------------------- what to run
@dataclass(frozen=True)
class Method:
    """A row of Table 1: the teacher and its keyword arguments."""

    name: str
    teacher: str
    teacher_kwargs: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("curate", "curate", {}, "CURATE (ours)"),
        # Sec. 5.2: CURATE with R_S = 0.3 on training tasks (the target is still judged at 0.7).
        Method("curate-0.3", "curate", {"solved_threshold": 0.3}, "CURATE, R_S = 0.3"),
        # App. C: "we keep Δ_θ as 1 for all dimensions", whatever step a space declares.
        Method("ic", "incremental", {"increment": 1.0}, "Incremental"),
        Method("dr", "domain_randomization", {}, "Domain Rand."),
        Method("robust_plr", "robust_plr", {}, "Robust PLR"),
        Method("accel", "accel", {}, "ACCEL"),
        Method("nc", "target", {}, "Target"),
    )
}
"""Every method of the paper's Table 1, in its row order; names are the ``--methods`` values."""


@dataclass(frozen=True)
class Domain:
    """A domain of the paper: env id, f_max (Table 2) and the number of trials reported."""

    name: str
    env: str
    frames: int
    seeds: int
    default_methods: tuple[str, ...]


DOMAINS: dict[str, Domain] = {
    d.name: d
    for d in (
        Domain(
            "multiroom",
            "CurriculumMultiRoom-v0",
            100_000_000,
            10,
            ("curate", "curate-0.3", "ic", "dr", "robust_plr", "accel", "nc"),
        ),
        Domain("leaper", "CurriculumLeaper-v0", 150_000_000, 10, ("curate", "ic", "dr", "robust_plr", "accel", "nc")),
        # Fig. 6 reports 4 trials; Table 2 states no f_max for BipedalWalker, the trainer's 1e8 is used.
        Domain("bipedal", "CurriculumBipedalWalker-v0", 100_000_000, 4, ("curate", "dr", "robust_plr", "accel")),
    )
}


@dataclass(frozen=True)
class Budget:
    """How a budget scales the paper's protocol.

    Attributes:
        frames_fraction: f_max = max(one PPO batch, round(paper f_max × fraction)).
        seeds: trials per method (None: the paper's number).
        settings: trainer config entries (``--set`` keys), e.g. a smaller PPO batch.
        description: one line for the output.
    """

    name: str
    frames_fraction: float
    seeds: int | None
    settings: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""


BUDGETS: dict[str, Budget] = {
    b.name: b
    for b in (
        Budget(
            "paper",
            1.0,
            None,
            {},
            "the paper's protocol: full f_max, the paper's number of trials, Table 2's PPO batch",
        ),
        Budget(
            "cpu",
            0.02,
            3,
            {"eval_episodes": 64},
            "a few CPU hours per run: f_max / 50, 3 seeds by default, Table 2's PPO batch, 64 target episodes per "
            "evaluation",
        ),
        Budget(
            "hours",
            0.01,
            1,
            {"ppo.num_envs": 16, "ppo.rollout_length": 128, "eval_episodes": 32, "eval_envs": 32},
            "a few hours on a 2-core CPU for all methods: f_max / 100, 1 seed by default, 16 envs × 128 steps "
            "per PPO update (2048 frames; Table 2: 32 × 256), 32 target episodes per evaluation",
        ),
        Budget(
            "tiny",
            5.12e-6,
            1,
            {
                "ppo.num_envs": 4,
                "ppo.rollout_length": 32,
                "ppo.epochs": 2,
                "eval_episodes": 8,
                "eval_envs": 8,
                "checkpoint_every": 1,
            },
            "a smoke test of minutes: 4 envs × 32 steps per PPO update, f_max = 4 updates, 1 seed by default, "
            "8 target episodes per evaluation",
        ),
    )
}


@dataclass(frozen=True)
class RunSpec:
    """One curate-train run of the experiment."""

    method: str
    seed: int
    out: Path
    env: str
    teacher: str
    teacher_kwargs: Mapping[str, Any]
    frames: int
    settings: Mapping[str, Any]


def method_settings(domain: Domain, methods: Sequence[str]) -> dict[str, dict[str, Any]]:
    """Per method, the teacher settings its runs get on ``domain``: the task space's declared
    ``teacher_defaults`` for that teacher, then the method's own (the teacher's other
    settings keep the defaults its docstring gives)."""
    import gymnasium as gym

    from curriculum_envs.parametric import task_space_of
    from curriculum_envs.teachers.base import canonical_teacher_name, declared_teacher_defaults

    from agents_torchrl.envs import evaluation_env_id

    env = gym.make(evaluation_env_id(domain.env))
    try:
        space = task_space_of(env)
    finally:
        env.close()
    settings = {}
    for name in methods:
        method = METHODS[name]
        teacher = canonical_teacher_name(method.teacher)
        settings[name] = {**declared_teacher_defaults(space, teacher), **method.teacher_kwargs}
    return settings


def describe_settings(settings: Mapping[str, Mapping[str, Any]]) -> str:
    """One line per method: ``name (teacher): key=value, ...``."""
    lines = []
    for name, values in settings.items():
        shown = ", ".join(f"{k}={v}" for k, v in values.items()) or "the teacher's defaults"
        lines.append(f"  {name} ({METHODS[name].teacher}): {shown}")
    return "\n".join(lines)


def _budget_frames(domain: Domain, budget: Budget, frames_per_batch: int) -> int:
    return max(frames_per_batch, int(round(domain.frames * budget.frames_fraction)))


def _frames_per_batch(domain: Domain, settings: Mapping[str, Any]) -> int:
    from agents_torchrl.presets import preset_for_env

    ppo = preset_for_env(domain.env).ppo
    envs = int(settings.get("ppo.num_envs", ppo.num_envs))
    rollout = int(settings.get("ppo.rollout_length", ppo.rollout_length))
    return envs * rollout


def plan_runs(
    domain: Domain,
    methods: Sequence[str],
    seeds: Sequence[int],
    out: Path,
    frames: int,
    settings: Mapping[str, Any],
) -> list[RunSpec]:
    """Every (method, seed) run, in Table 1 order then seed order.

    A repeated method or seed raises ``ValueError``: two runs would share one run directory.
    """
    for label, values in (("methods", list(methods)), ("seeds", list(seeds))):
        repeated = sorted({v for v in values if values.count(v) > 1}, key=values.index)
        if repeated:
            raise ValueError(f"plan_runs: {label} {repeated} repeated; each (method, seed) run needs its own directory")
    runs = []
    for name in methods:
        method = METHODS[name]
        for seed in seeds:
            runs.append(
                RunSpec(
                    name,
                    seed,
                    out / name / f"seed{seed}",
                    domain.env,
                    method.teacher,
                    dict(method.teacher_kwargs),
                    frames,
                    dict(settings),
                )
            )
    return runs


def train_command(run: RunSpec, *, resume: bool, python: str = sys.executable) -> list[str]:
    """The curate-train command line of a run (fresh, or resuming its checkpoint)."""
    base = [python, "-m", "agents_torchrl.cli"]
    if resume:
        # config.json holds the rest; f_max may have been raised since (a larger budget)
        return base + ["--resume", str(run.out), "--frames", str(run.frames), "--no-progress"]
    command = base + [
        "--env",
        run.env,
        "--teacher",
        run.teacher,
        "--teacher-kwargs",
        json.dumps(dict(run.teacher_kwargs)),
        "--seed",
        str(run.seed),
        "--frames",
        str(run.frames),
        "--out",
        str(run.out),
        "--no-progress",
    ]
    for key, value in run.settings.items():
        command += ["--set", f"{key}={json.dumps(value)}"]
    return command


# --------------------------------------------------------------------------- run state
def last_update_tasks(run_dir: Path, tail_bytes: int = 1 << 20) -> np.ndarray | None:
    """The tasks the curriculum handed out during the run's last PPO update, shape (episodes, dim):
    the last complete line of ``curriculum.jsonl`` (None when there is none).

    Why: when no trial solves θ_t within the budget, Table 1 says only "unsolved"; how far each
    curriculum had moved towards θ_t by then is the comparison that is left.
    """
    path = RunDir(run_dir).curriculum
    try:
        with path.open("rb") as handle:
            handle.seek(0, 2)
            size = handle.tell()
            handle.seek(max(0, size - tail_bytes))
            lines = handle.read().decode("utf-8", errors="replace").strip().splitlines()
    except OSError:
        return None
    for line in reversed(lines):  # the last complete line (a kill may have cut the final one short)
        try:
            tasks = np.asarray(json.loads(line)["tasks"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            continue
        if tasks.ndim == 2 and tasks.shape[0] > 0:
            return tasks
    return None


def _foreign_entries(folder: Path) -> list[str]:
    """Names in ``folder`` that are not part of a run directory (a trainer killed before its
    first checkpoint leaves only run files; anything else is someone else's)."""
    layout = {
        RunDir.CONFIG,
        RunDir.METRICS,
        RunDir.CURRICULUM,
        RunDir.RESULT,
        RunDir.CHECKPOINT,
        RunDir.LOGS,
        RunDir.LOCK,
        RunDir.CHECKPOINT_NEW,
        RunDir.CHECKPOINT_PREVIOUS,
        RunDir.EVAL,
    }
    try:
        names = sorted(p.name for p in folder.iterdir())
    except (FileNotFoundError, NotADirectoryError):
        return [] if not folder.exists() else [folder.name]
    return [n for n in names if n not in layout and not (n.startswith(".") and n.endswith(".tmp"))]


def run_status(run: RunSpec) -> str:
    """``"done"`` (skip), ``"resume"`` (a checkpoint to continue) or ``"new"`` (start afresh).

    A run is done when its ``result.json`` says it solved θ_t or spent this budget's f_max.
    A run directory made for another method, seed or env raises ``ValueError``: results of
    different runs are never mixed; so does a directory holding files no trainer wrote (it is
    never written into, nor deleted).
    """
    config = read_json_or_none(RunDir(run.out).config)
    foreign = _foreign_entries(run.out) if config is None else []
    if foreign:
        raise ValueError(
            f"{run.out} exists and holds files that no curate-train run wrote ({', '.join(foreign[:5])}"
            f"{', ...' if len(foreign) > 5 else ''}); it is left as it is: move them, or choose another --out"
        )
    if config is not None:
        expected = {
            "env": run.env,
            "teacher": run.teacher,
            "seed": run.seed,
            "teacher_kwargs": dict(run.teacher_kwargs),
        }
        found = {key: config.get(key) for key in expected}
        if found != expected:
            raise ValueError(f"{run.out} holds a different run ({found}); expected {expected}: choose another --out")
    result = read_json_or_none(RunDir(run.out).result)
    if result is not None and (result.get("solved") or int(result.get("frames", 0)) >= run.frames):
        return "done"
    if RunDir(run.out).has_checkpoint():
        return "resume"
    return "new"


# ------------------------------------------------------------------------ statistics
@dataclass(frozen=True)
class Outcome:
    """One trial: solved or not, and the PPO updates / frames it took (or ran, unsolved)."""

    solved: bool
    updates: int
    frames: int


def run_outcome(result: Mapping[str, Any]) -> Outcome:
    """A trial's outcome from its ``result.json``.

    Table 1: "trials that do not solve the task still count towards summary statistics" — an
    unsolved trial counts with the updates and frames it ran (up to f_max). Updates are PPO
    updates that took a gradient step (``gradient_updates``): a Robust PLR or ACCEL rollout that
    explored new levels makes none, as in the reference code's count; a result without that
    entry counts every rollout.
    """
    solved = bool(result.get("solved"))
    if solved:
        updates = result.get("gradient_updates_to_solve", result.get("updates_to_solve"))
        frames = result.get("frames_to_solve")
    else:
        updates, frames = result.get("gradient_updates", result.get("updates")), result.get("frames")
    if updates is None or frames is None:
        raise ValueError(
            f"result.json lacks updates/frames for a {'solved' if solved else 'finished'} run: {dict(result)}"
        )
    return Outcome(solved, int(updates), int(frames))


@dataclass(frozen=True)
class Table1Stats:
    """Table 1's columns for one method: success rate (n), mean ± std, median ± IQR, min, max.

    ``std`` is the population standard deviation (ddof = 0, so one trial gives 0, as the
    paper's Target row does); ``iqr`` is the 75th minus the 25th percentile (linear
    interpolation). Values are in the unit given to :func:`table1_stats` (updates or frames).
    """

    trials: int
    solved: int
    success_rate: float
    mean: float
    std: float
    median: float
    iqr: float
    min: float
    max: float


def table1_stats(outcomes: Sequence[Outcome], key: str = "updates") -> Table1Stats:
    """Table 1's statistics over trials of one method; ``key`` is ``"updates"`` or ``"frames"``.

    >>> s = table1_stats([Outcome(True, 1, 0), Outcome(True, 2, 0), Outcome(True, 3, 0),
    ...                   Outcome(True, 4, 0), Outcome(False, 10, 0)])
    >>> s.success_rate, s.mean, round(s.std, 4), s.median, s.iqr, s.min, s.max
    (0.8, 4.0, 3.1623, 3.0, 2.0, 1.0, 10.0)
    """
    if key not in ("updates", "frames"):
        raise ValueError(f"key must be 'updates' or 'frames', got {key!r}")
    if not outcomes:
        raise ValueError("Table 1 statistics need at least one finished trial")
    values = np.array([getattr(o, key) for o in outcomes], dtype=np.float64)
    solved = sum(o.solved for o in outcomes)
    q25, q50, q75 = np.percentile(values, [25, 50, 75])
    return Table1Stats(
        trials=len(outcomes),
        solved=solved,
        success_rate=solved / len(outcomes),
        mean=float(values.mean()),
        std=float(values.std()),
        median=float(q50),
        iqr=float(q75 - q25),
        min=float(values.min()),
        max=float(values.max()),
    )


def format_table(rows: Sequence[tuple[str, Table1Stats]], *, scale: float, unit: str) -> str:
    """Table 1 as a Markdown table; values divided by ``scale`` (1e3 for "×10³ updates").

    >>> print(format_table([("dr", table1_stats([Outcome(True, 1500, 0), Outcome(False, 2500, 0)]))],
    ...                    scale=1e3, unit="PPO updates ×10³"))
    | Method | Success Rate | Mean (PPO updates ×10³) | Median | Min | Max |
    |---|---|---|---|---|---|
    | dr | 0.500 (2) | 2.000 ± 0.500 | 2.000 ± 0.500 | 1.500 | 2.500 |
    """
    lines = [f"| Method | Success Rate | Mean ({unit}) | Median | Min | Max |", "|---|---|---|---|---|---|"]
    for name, s in rows:
        v = [x / scale for x in (s.mean, s.std, s.median, s.iqr, s.min, s.max)]
        lines.append(
            f"| {name} | {s.success_rate:.3f} ({s.trials}) | {v[0]:.3f} ± {v[1]:.3f} | {v[2]:.3f} ± {v[3]:.3f} "
            f"| {v[4]:.3f} | {v[5]:.3f} |"
        )
    return "\n".join(lines)


# ---------------------------------------------------------------------------- running
def _child_environment(jobs: int) -> dict[str, str]:
    """The environment of each trainer: math libraries limited to this job's share of the CPUs."""
    env = dict(os.environ)
    threads = str(max(1, (os.cpu_count() or 1) // max(1, jobs)))
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env.setdefault(name, threads)
    return env


class _Runs:
    """The trainer processes of one experiment, and its stop: a signal stops the queue (no run
    starts after it) and is forwarded to every running trainer, which finishes its PPO update,
    writes its checkpoint and exits (a second signal stops them at once, keeping their newest
    checkpoint). Trainers run in their own sessions, so only what this process forwards reaches them.
    """

    def __init__(self, env: Mapping[str, str], say: Any) -> None:
        self.env, self.say = dict(env), say
        self.stopping = threading.Event()
        self.signals = 0
        self._children: set[subprocess.Popen] = set()
        self._lock = threading.Lock()
        self.stopped: list[RunSpec] = []
        self.not_started: list[RunSpec] = []

    def interrupt(self, signum: int, frame: Any = None) -> None:
        """Signal handler: stop the queue, forward ``signum`` to the running trainers."""
        self.signals += 1
        self.stopping.set()
        with self._lock:
            children = list(self._children)
        for child in children:
            try:
                child.send_signal(signum)
            except OSError:  # already gone
                pass
        name = signal.Signals(signum).name
        if self.signals == 1:
            self.say(
                f"{name}: no further run starts; the {len(children)} running trainer(s) finish their PPO update "
                "and write a checkpoint (interrupt again to stop them now)"
            )
        else:
            self.say(f"{name}: stopping the {len(children)} running trainer(s) now; each keeps its newest checkpoint")

    def execute(self, run: RunSpec, status: str) -> tuple[RunSpec, int | None]:
        """Run one trainer to its end; ``(run, exit code)``, the code None when the run never started."""
        if self.stopping.is_set():
            self.not_started.append(run)
            return run, None
        run.out.parent.mkdir(parents=True, exist_ok=True)
        command = train_command(run, resume=status == "resume")
        log = run.out.parent / f"{run.out.name}.log"
        started = time.monotonic()
        with log.open("a") as handle:
            handle.write(f"$ {' '.join(command)}\n")
            handle.flush()
            with self._lock:
                if self.stopping.is_set():
                    self.not_started.append(run)
                    return run, None
                self.say(
                    f"start  {run.method} seed {run.seed} ({'resuming' if status == 'resume' else 'new'}) → {run.out}"
                )
                child = subprocess.Popen(
                    command, stdout=handle, stderr=subprocess.STDOUT, env=self.env, start_new_session=True
                )
                self._children.add(child)
            try:
                code = child.wait()
            finally:
                with self._lock:
                    self._children.discard(child)
        result = read_json_or_none(RunDir(run.out).result)
        if code == 0 and result is not None:
            state = "solved" if result.get("solved") else "not solved"
            self.say(
                f"finish {run.method} seed {run.seed}: {state} after {result.get('updates')} updates / "
                f"{result.get('frames')} frames ({time.monotonic() - started:.0f} s)"
            )
        elif self.stopping.is_set():
            self.stopped.append(run)
            saved = RunDir(run.out).saved_update()
            self.say(
                f"stop   {run.method} seed {run.seed}: "
                + ("no checkpoint yet" if saved is None else f"checkpoint of update {saved} kept")
            )
        else:
            tail = log.read_text().strip().splitlines()[-3:]
            self.say(f"FAILED {run.method} seed {run.seed} (exit {code}); see {log}: " + " | ".join(tail))
        return run, code


def run_all(
    runs: Sequence[RunSpec], jobs: int, say: Any, runner: _Runs | None = None
) -> list[tuple[RunSpec, int | None]]:
    """Run every run that is not done, ``jobs`` trainer processes at a time (see :class:`_Runs`)."""
    todo = []
    for run in runs:
        status = run_status(run)
        if status == "done":
            say(f"skip   {run.method} seed {run.seed}: finished in {run.out}")
        else:
            todo.append((run, status))
    runner = runner if runner is not None else _Runs(_child_environment(jobs), say)
    outcomes: list[tuple[RunSpec, int | None]] = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = [pool.submit(runner.execute, run, status) for run, status in todo]
        for future in concurrent.futures.as_completed(futures):
            outcomes.append(future.result())
    return outcomes


def collect(runs: Sequence[RunSpec]) -> dict[str, list[tuple[RunSpec, Outcome]]]:
    """Finished trials per method (runs without a final result.json are left out)."""
    table: dict[str, list[tuple[RunSpec, Outcome]]] = {}
    for run in runs:
        if run_status(run) != "done":
            continue
        result = read_json_or_none(RunDir(run.out).result)
        assert result is not None
        table.setdefault(run.method, []).append((run, run_outcome(result)))
    return table


def write_plots(runs: Sequence[RunSpec], out: Path, say: Any) -> list[Path]:
    """Combined learning curves (grouped by method, so CURATE and CURATE-0.3 stay apart) and
    per-run curriculum histories, via :func:`agents_torchrl.plots.make_plots`."""
    from agents_torchrl.plots import RunDirectoryError, RunFormatError, load_run, make_plots

    loaded = []
    for run in runs:
        try:
            item = load_run(run.out)
        except (RunDirectoryError, RunFormatError) as exc:
            say(f"plots: leaving out {run.out}: {exc}")
            continue
        if not np.asarray(item.metrics.get("update", [])).size:
            continue
        item.config["method"] = run.method  # the group label; result.json has no "method"
        loaded.append(item)
    if not loaded:
        return []
    return make_plots(loaded, out / "plots", keys=("method",), warn=lambda m: say(f"plots: {m}"))


# -------------------------------------------------------------------------------- CLI
def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="curate-experiment",
        description="Run methods × seeds for one domain with the CURATE paper's protocol (target evaluation "
        "after every PPO update, stop at R_S or f_max), in parallel, resumably, and print Table 1.",
    )
    parser.add_argument("--domain", default="multiroom", choices=sorted(DOMAINS))
    parser.add_argument("--methods", help=f"comma-separated, from {', '.join(METHODS)} (default: the domain's)")
    parser.add_argument(
        "--budget",
        default="paper",
        choices=list(BUDGETS),
        help="; ".join(f"{b.name}: {b.description}" for b in BUDGETS.values()),
    )
    parser.add_argument("--seeds", type=int, help="trials per method (default: the budget's)")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--frames", type=float, help="f_max per run (default: the budget's)")
    parser.add_argument("--jobs", type=int, default=1, help="trainer processes at a time")
    parser.add_argument("--out", type=Path, help="experiment folder (default runs/experiment-<domain>-<budget>)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra trainer config entry for every run (curate-train --set), repeatable",
    )
    parser.add_argument("--no-run", action="store_true", help="only summarize what is already there")
    parser.add_argument("--no-plots", action="store_true")
    from agents_torchrl.experiment_ray import add_arguments

    add_arguments(parser)
    return parser


def _parse_settings(items: Sequence[str]) -> dict[str, Any]:
    settings = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set {item!r} must look like key=value (e.g. ppo.lr=3e-4)")
        key, value = item.split("=", 1)
        try:
            settings[key.strip()] = json.loads(value)
        except json.JSONDecodeError:
            settings[key.strip()] = value
    return settings


def _methods_flag(parser: argparse.ArgumentParser, value: str | None, domain: Domain) -> list[str]:
    """``--methods`` as a list of names: the domain's when absent; an empty value or an empty
    item is refused (``--methods ''`` must not quietly mean "all of them"); a repeated name is
    run once, with a note (it would otherwise list the same run directory twice)."""
    if value is None:
        return list(domain.default_methods)
    methods = [m.strip() for m in value.split(",")]
    if not any(methods):
        parser.error(
            f"--methods is empty; give comma-separated names from {', '.join(METHODS)}, "
            "or leave it out for the domain's"
        )
    if "" in methods:
        parser.error(f"--methods {value!r} has an empty name; give comma-separated names from {', '.join(METHODS)}")
    unique = list(dict.fromkeys(methods))
    if len(unique) < len(methods):
        repeated = sorted({m for m in methods if methods.count(m) > 1}, key=methods.index)
        print(f"curate-experiment: note: --methods repeats {', '.join(repeated)}; running each once", file=sys.stderr)
    return unique


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``curate-experiment`` (``agents_torchrl.experiment:main``)."""
    parser = _parser()
    args = parser.parse_args(argv)
    domain, budget = DOMAINS[args.domain], BUDGETS[args.budget]
    methods = _methods_flag(parser, args.methods, domain)
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        parser.error(f"--methods: unknown {unknown}; known: {', '.join(METHODS)}")
    from curriculum_envs.teachers import teacher_names

    missing = [m for m in methods if METHODS[m].teacher not in teacher_names()]
    if missing:
        parser.error(f"--methods: {missing} need teachers that are not registered here")
    if args.jobs < 1:
        parser.error(f"--jobs must be at least 1, got {args.jobs}")
    from agents_torchrl.experiment_ray import options_from_args

    ray_options = options_from_args(parser, args)
    # checked here, not only by each trainer: there every run would start and fail on its own
    if args.first_seed < 0:
        parser.error(f"--first-seed must be a non-negative integer (trainer seeds are), got {args.first_seed}")
    try:
        frames_given = None if args.frames is None else frames_flag(args.frames)  # curate-train's own check
    except ValueError as exc:
        parser.error(str(exc))
    try:
        settings = {**budget.settings, **_parse_settings(args.set)}
    except ValueError as exc:
        parser.error(str(exc))
    seeds_n = args.seeds if args.seeds is not None else (budget.seeds or domain.seeds)
    if seeds_n < 1:
        parser.error(f"--seeds must be at least 1, got {seeds_n}")
    batch = _frames_per_batch(domain, settings)
    frames = frames_given if frames_given is not None else _budget_frames(domain, budget, batch)
    out = args.out or Path("runs") / f"experiment-{domain.name}-{budget.name}"
    seeds = list(range(args.first_seed, args.first_seed + seeds_n))

    lock = threading.Lock()

    def say(message: str) -> None:
        with lock:
            print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)

    statement = (
        f"domain {domain.name} ({domain.env}); budget {budget.name}: f_max = {frames:,} frames "
        f"(paper {domain.frames:,}, ×{frames / domain.frames:.3g}), {seeds_n} seed(s) per method (paper {domain.seeds}), "
        f"{batch:,} frames per PPO update; {budget.description}"
    )
    if args.set:
        statement += f"; extra settings {args.set}"
    print(f"curate-experiment: {statement}")
    backend = f"{args.jobs} job(s)" if ray_options is None else ray_options.describe()
    print(f"methods: {', '.join(methods)}; {backend}; output {out}")
    print(
        f"teacher settings on {domain.name} (the paper's for this domain):\n{describe_settings(method_settings(domain, methods))}"
    )
    runs = plan_runs(domain, methods, seeds, out, frames, settings)
    runner = _Runs(_child_environment(args.jobs), say)
    # The local backend forwards SIGINT / SIGTERM to its trainers; Ray Tune handles them itself
    # during the Ray backend's run (see agents_torchrl.experiment_ray.run_on_ray).
    handled = (signal.SIGINT, signal.SIGTERM) if ray_options is None else ()
    previous = {sig: signal.signal(sig, runner.interrupt) for sig in handled}
    interrupted: list[RunSpec] = []
    try:
        if args.no_run:
            outcomes = []
        elif ray_options is None:
            outcomes = run_all(runs, args.jobs, say, runner)
        else:
            from agents_torchrl.experiment_ray import run_on_ray

            outcomes = run_on_ray(runs, out, ray_options, say)
            interrupted = [r for r, code in outcomes if code is None]
        failures = [r for r, code in outcomes if code not in (0, None) and r not in runner.stopped]
        table = collect(runs)
    except ValueError as exc:
        print(f"curate-experiment: error: {exc}", file=sys.stderr)
        return 2
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if runner.stopping.is_set() or interrupted:
        stopped = runner.stopped or interrupted
        saved = [
            f"{r.method}/seed{r.seed}"
            + (f" (update {u})" if (u := RunDir(r.out).saved_update()) is not None else " (none)")
            for r in stopped
        ]
        waiting = (
            f"{len(runner.not_started)} queued run(s) not started; rerun the same command to continue"
            if ray_options is None
            else "rerun the same command to restore the Tune experiment"
        )
        print(
            f"curate-experiment: interrupted; checkpoints kept: {', '.join(saved) or 'none'}; {waiting}",
            file=sys.stderr,
        )
        return 130

    rows = [(m, table1_stats([o for _, o in table[m]])) for m in methods if m in table]
    frame_rows = [(m, table1_stats([o for _, o in table[m]], "frames")) for m in methods if m in table]
    finished = {(r.method, r.seed) for trials in table.values() for r, _ in trials}
    pending = [f"{r.method}/seed{r.seed}" for r in runs if (r.method, r.seed) not in finished]
    text = "\n".join(
        [
            f"Budget: {statement}",
            "",
            "PPO updates to solve the target task (×10³; unsolved trials count with the updates they ran):",
            "",
            format_table(rows, scale=1e3, unit="PPO updates ×10³") if rows else "(no finished trial yet)",
            "",
            "Frames to solve the target task (×10⁶):",
            "",
            format_table(frame_rows, scale=1e6, unit="frames ×10⁶") if frame_rows else "(no finished trial yet)",
        ]
    )
    results = {m: [read_json_or_none(RunDir(r.out).result) or {} for r, _ in table[m]] for m in table}
    best = {
        m: [x["best_target_return"] for x in v if x.get("best_target_return") is not None] for m, v in results.items()
    }
    thresholds = {x.get("solved_threshold") for v in results.values() for x in v} - {None}
    best_line = "; ".join(f"{m} {np.mean(v):.3f}" for m, v in best.items() if v)
    if best_line:
        needs = f", solving needs R_S = {', '.join(f'{t:g}' for t in sorted(thresholds))}" if thresholds else ""
        text += f"\n\nBest target return reached (mean over trials{needs}): {best_line}"
    last_tasks = {
        m: [t.mean(axis=0) for r, _ in table[m] if (t := last_update_tasks(r.out)) is not None] for m in table
    }
    tasks_line = "; ".join(
        f"{m} ({', '.join(f'{x:.2f}' for x in np.mean(v, axis=0))})" for m, v in last_tasks.items() if v
    )
    if tasks_line:
        text += f"\n\nMean θ of the episodes of each trial's last PPO update (mean over trials): {tasks_line}"
    if pending:
        text += f"\n\nNot finished (left out of the tables): {', '.join(pending)}"
    print("\n" + text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text(text + "\n")
    summary = {
        "domain": domain.name,
        "env": domain.env,
        "budget": budget.name,
        "frames": frames,
        "seeds": seeds,
        "settings": settings,
        "statement": statement,
        "methods": {m: {"updates": asdict(s), "frames": asdict(f)} for (m, s), (_, f) in zip(rows, frame_rows)},
        "runs": {m: [{"seed": r.seed, "dir": str(r.out), **asdict(o)} for r, o in table[m]] for m in table},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if not args.no_plots:
        for path in write_plots(runs, out, say):
            print(f"plot: {path}")
    if failures:
        print(
            f"curate-experiment: {len(failures)} run(s) failed: "
            + ", ".join(f"{r.method}/seed{r.seed}" for r in failures),
            file=sys.stderr,
        )
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
