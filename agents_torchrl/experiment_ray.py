"""``curate-experiment --ray``: the experiment's runs as Ray Tune trials, on one machine or a cluster.

Ray Tune schedules, places, retries and restores; this module only maps one run of the plan
(:class:`~agents_torchrl.experiment.RunSpec`) to one Tune trial and back:

* :func:`train_trial` — the trainable (Tune's function API): one ``curate-train`` run in the trial's
  process, reporting every PPO update to Tune (``tune.report``) and every trainer checkpoint as a
  ``tune.Checkpoint``; a retried or restored trial continues from the newest complete checkpoint,
  Tune's or the run directory's own.
* :func:`run_on_ray` — the experiment: a :class:`ray.tune.Tuner` over all runs (``grid_search``),
  each trial with the CPUs and GPU fraction asked for (``tune.with_resources``), retried up to
  ``max_failures`` times (``FailureConfig``); SIGINT or SIGTERM stop it through Tune (trials
  ended, experiment state written), and an interrupted or killed experiment is restored
  (``Tuner.restore``) by running the same command again.
* One writer per run directory, as everywhere (:class:`~agents_torchrl.run_dir.RunLock`): a trial
  touches its run directory only under the lock, and a retry on another node asks the cluster
  whether the process named in a lock left there still runs.
* :func:`add_arguments`, :func:`options_from_args` — the ``--ray`` flags of ``curate-experiment``.

Layout: the run directories are those of the local backend (``<out>/<method>/seed<k>/``, one
``seed<k>.log`` beside each), so the tables, ``summary.json`` and plots are made by the same code;
Tune's own state (``tuner.pkl``, experiment state, one folder per trial with its reported metrics
and its last checkpoint) is ``<out>/tune/<experiment>/``, where ``<experiment>`` is named after a
hash of the plan: the same command finds its experiment again, a changed plan (more seeds, a larger
f_max) starts a new one whose finished runs are skipped and unfinished ones resumed from their run
directories. Every process of the experiment reads and writes ``<out>``: on a cluster it must be
a folder every node mounts at the same path (NFS, a parallel file system).

Needs ``pip install 'curriculum-envs[ray]'`` (Ray with Tune and its dashboard).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import hashlib
import json
import os
import shutil
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents_torchrl.experiment import RunSpec, run_status, train_command
from agents_torchrl.run_dir import RunDir, RunLock, read_json_or_none

__all__ = [
    "TUNE_DIR",
    "LOCK_CHECK_TIMEOUT_S",
    "RayOptions",
    "add_arguments",
    "options_from_args",
    "experiment_name",
    "train_trial",
    "run_on_ray",
]

LOCK_CHECK_TIMEOUT_S = 120.0
"""How long a retried trial waits for the node named in a run directory's lock to say whether
the lock's process still runs there; without an answer the lock is kept (and the trial fails)."""

TUNE_DIR = "tune"
"""Folder of ``--out`` that is Tune's storage path (its experiments, trial folders, checkpoints)."""


@dataclass(frozen=True)
class RayOptions:
    """Where the trials run and what each one reserves.

    Attributes:
        address: the Ray cluster to join (``auto``, ``HOST:6379``, ``ray://HOST:10001``, ``local``
            for a new local instance); None: Ray's default (``RAY_ADDRESS``, else an instance
            started on this machine with ``ray start``, else a new local one).
        cpus_per_trial: CPUs Tune reserves per trial; also the trainer's torch threads.
        gpus_per_trial: GPUs per trial, a fraction to share one (0.25: four trials per GPU); a
            trial with a GPU trains on ``cuda``.
        max_failures: retries of a trial whose process failed, each from its last checkpoint.
    """

    address: str | None = None
    cpus_per_trial: float = 1.0
    gpus_per_trial: float = 0.0
    max_failures: int = 3

    def describe(self) -> str:
        """One line for the experiment's output: where the trials run and what each one gets."""
        where = f"Ray at {self.address}" if self.address else "Ray (local or RAY_ADDRESS)"
        return (
            f"{where}; each trial {self.cpus_per_trial:g} CPU(s), {self.gpus_per_trial:g} GPU, "
            f"up to {self.max_failures} retries"
        )


# ------------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``--ray`` flags (a group of their own in ``curate-experiment --help``)."""
    group = parser.add_argument_group(
        "Ray cluster", "run every (method, seed) as a Ray Tune trial instead of a local process (--jobs)"
    )
    group.add_argument(
        "--ray",
        nargs="?",
        const="",
        metavar="ADDRESS",
        help="run on Ray: no ADDRESS for Ray's default (RAY_ADDRESS, else a local instance), "
        "'auto' on a cluster node, HOST:6379, or 'local' for a new local instance",
    )
    group.add_argument(
        "--cpus-per-trial", type=float, metavar="N", help="CPUs reserved per trial, also its torch threads (default 1)"
    )
    group.add_argument(
        "--gpus-per-trial",
        type=float,
        metavar="G",
        help="GPUs per trial, a fraction shares one, e.g. 0.25 (default 0; a trial with a GPU trains on cuda)",
    )
    group.add_argument(
        "--max-failures", type=int, metavar="N", help="retries of a failed trial from its last checkpoint (default 3)"
    )


def options_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> RayOptions | None:
    """The parsed ``--ray`` flags (None without ``--ray``); bad values are argparse errors."""
    given = {name: getattr(args, name) for name in ("cpus_per_trial", "gpus_per_trial", "max_failures")}
    if args.ray is None:
        named = [f"--{name.replace('_', '-')}" for name, value in given.items() if value is not None]
        if named:
            parser.error(f"{', '.join(named)} only apply to Ray trials: add --ray [ADDRESS]")
        return None
    if args.jobs != 1:
        parser.error(
            f"--jobs {args.jobs} is for local processes; with --ray the cluster's free resources "
            "and --cpus-per-trial / --gpus-per-trial decide how many trials run at a time"
        )
    defaults = RayOptions()
    cpus = defaults.cpus_per_trial if given["cpus_per_trial"] is None else given["cpus_per_trial"]
    gpus = defaults.gpus_per_trial if given["gpus_per_trial"] is None else given["gpus_per_trial"]
    failures = defaults.max_failures if given["max_failures"] is None else given["max_failures"]
    if not cpus > 0:
        parser.error(f"--cpus-per-trial must be a positive number of CPUs, got {cpus}")
    if not gpus >= 0 or (gpus > 1 and not float(gpus).is_integer()):
        parser.error(f"--gpus-per-trial must be a fraction in [0, 1] or a whole number of GPUs, got {gpus}")
    if failures < 0:
        parser.error(f"--max-failures must be 0 or more, got {failures}")
    return RayOptions(args.ray or None, float(cpus), float(gpus), int(failures))


# ------------------------------------------------------------------------ trial config
def _trial_config(run: RunSpec) -> dict[str, Any]:
    """A run as a JSON-safe Tune config (absolute run directory: trial processes have other cwds)."""
    return {**dataclasses.asdict(run), "out": str(Path(run.out).resolve())}


def _run_of(config: Mapping[str, Any]) -> RunSpec:
    return RunSpec(**{**config, "out": Path(config["out"])})


def experiment_name(runs: Sequence[RunSpec]) -> str:
    """``tune-<hash>`` of the plan without its folder: the same plan gets the same Tune experiment
    (restored), a different one a new experiment; moving ``--out`` keeps the name."""
    plan = [{k: v for k, v in dataclasses.asdict(run).items() if k != "out"} for run in runs]
    digest = hashlib.sha256(json.dumps(plan, sort_keys=True, default=str).encode()).hexdigest()
    return f"tune-{digest[:12]}"


def _trial_name(trial: Any) -> str:
    run = trial.config["run"]
    return f"{run['method']}-seed{run['seed']}"


# ------------------------------------------------------------------------- the trial
def _verified_updates(run_dir: Path) -> int | None:
    """PPO updates of ``run_dir``'s checkpoint when it is complete and untorn, else None."""
    from agents_torchrl.checkpoint import checkpoint_exists, load_checkpoint
    from curriculum_envs.errors import CheckpointError

    if not checkpoint_exists(run_dir):
        return None
    try:
        counters = load_checkpoint(run_dir)["trainer"]
    except CheckpointError:
        return None
    updates = counters.get("updates")
    return updates if isinstance(updates, int) and not isinstance(updates, bool) else None


def _take_tune_checkpoint(run: RunSpec, checkpoint: Any, log: Any) -> None:
    """Install Tune's last checkpoint of the trial into the run directory when it is newer than
    the run directory's own complete checkpoint (or that one is missing or torn).

    Tune's copy is the last one *reported*, so complete; the run directory's may be newer (a kill
    after a save that Tune had not yet registered, or an experiment state older than the kill).
    It is installed as the trainer saves (:func:`~agents_torchrl.checkpoint.save_checkpoint`):
    copied into ``.checkpoint.new/``, then renamed into place, so a kill at any moment leaves a
    complete checkpoint or one that the next attempt replaces again. The caller holds the run
    directory's lock.
    """
    paths = RunDir(run.out)
    own = _verified_updates(run.out)
    staging = paths.checkpoint_new  # the trainer's tidy-up removes it if a kill leaves it
    shutil.rmtree(staging, ignore_errors=True)
    try:
        with checkpoint.as_directory() as folder:
            shutil.copytree(folder, staging / RunDir.CHECKPOINT)
        theirs = _verified_updates(staging)
        if theirs is None or (own is not None and own >= theirs):
            return
        print(f"restoring Tune's checkpoint of update {theirs} (run directory's: {own})", file=log, flush=True)
        if paths.checkpoint.exists():
            shutil.rmtree(paths.checkpoint_previous, ignore_errors=True)
            os.replace(paths.checkpoint, paths.checkpoint_previous)
        os.replace(staging / RunDir.CHECKPOINT, paths.checkpoint)
        shutil.rmtree(paths.checkpoint_previous, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


@functools.cache
def _remote_process_alive() -> Any:
    import ray

    @ray.remote(num_cpus=0, max_retries=0)
    def process_alive(pid: int) -> bool:
        # self-contained: importing this package in a fresh worker would take seconds
        import os

        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:  # it exists, under another user
            return True
        return True

    return process_alive


def _release_lock_of_lost_attempt(run_dir: Path, log: Any) -> None:
    """Remove ``run_dir``'s lock when its holder ran on another node and runs no more.

    A trial retried or restored on another node than its last attempt finds that attempt's lock
    (on a shared folder), which :class:`~agents_torchrl.run_dir.RunLock` refuses, as it cannot
    check a process on another host. The cluster can: the lock is stale when no live Ray node
    has the holder's host name (the node died with it), or when a zero-CPU task on that node
    finds no such process. A live holder keeps its lock (and the trainer refuses to start).
    Locks of this host are left to ``RunLock``.
    """
    import ray
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    path = RunDir(run_dir).lock
    holder = read_json_or_none(path)
    if holder is None or holder.get("host") == socket.gethostname():
        return
    host, pid = holder.get("host"), holder.get("pid")
    if not isinstance(pid, int) or isinstance(pid, bool):
        return
    nodes = [n for n in ray.nodes() if n.get("Alive") and n.get("NodeManagerHostname") == host]
    for node in nodes:  # every live node of that name (containers may share one)
        strategy = NodeAffinitySchedulingStrategy(node["NodeID"], soft=False)
        try:
            if ray.get(
                _remote_process_alive().options(scheduling_strategy=strategy).remote(pid), timeout=LOCK_CHECK_TIMEOUT_S
            ):
                return
        except (ray.exceptions.RayError, TimeoutError) as exc:  # unknown: RunLock refuses, naming the holder
            print(
                f"{run_dir.name}: kept the lock of process {pid} on node {host}: the node did not say whether it "
                f"still runs ({type(exc).__name__})",
                file=log,
                flush=True,
            )
            return
    if read_json_or_none(path) != holder:  # taken meanwhile
        return
    with contextlib.suppress(FileNotFoundError):
        path.unlink()
    where = "a node that has left the cluster" if not nodes else f"node {host}, where it no longer runs"
    print(
        f"{run_dir.name}: removed the lock of process {pid} on {where} (an earlier attempt of this trial)",
        file=log,
        flush=True,
    )


def _final_metrics(result: Mapping[str, Any], resumed_from: int) -> dict[str, Any]:
    keys = ("solved", "updates", "frames", "updates_to_solve", "frames_to_solve", "target_return", "best_target_return")
    return {"update": result.get("updates"), **{k: result.get(k) for k in keys}, "resumed_from": resumed_from}


def train_trial(config: Mapping[str, Any], *, after_report: Callable[[int], None] | None = None) -> None:
    """Tune's trainable: train one run of the plan, reporting every PPO update.

    ``config["run"]`` is the run (:func:`_trial_config`). A run that is already done reports its
    result without training. Otherwise the trainer is ``curate-train``'s (the same command line as
    the local backend, so the same seed gives the same run) with ``--threads`` the trial's CPUs and
    ``--device cuda`` when the trial holds a GPU. Each report carries ``update``, ``frames``,
    returns, ``solved`` and ``resumed_from`` (the update this attempt started from), and a
    ``tune.Checkpoint`` of the trainer's checkpoint folder when one was written. ``after_report``
    is called with the update number after each report (where tests inject faults).
    """
    import ray
    from ray import tune

    run = _run_of(config["run"])
    run.out.parent.mkdir(parents=True, exist_ok=True)
    context = tune.get_context()
    console = sys.stdout  # the trial actor's log (Ray's dashboard); the run's own output goes to its .log
    with (
        (run.out.parent / f"{run.out.name}.log").open("a") as log,
        contextlib.redirect_stdout(log),
        contextlib.redirect_stderr(log),
    ):
        _release_lock_of_lost_attempt(run.out, log)
        checkpoint = tune.get_checkpoint()
        if checkpoint is not None:
            with RunLock.acquire(run.out) as lock:  # one writer of the run directory, as for the trainer
                for note in lock.notes:
                    print(f"{run.out.name}: {note}", file=log, flush=True)
                _take_tune_checkpoint(run, checkpoint, log)
        status = run_status(run)
        if status == "done":
            result = read_json_or_none(RunDir(run.out).result) or {}
            print(f"ray trial {context.get_trial_name()}: finished before, nothing to train", flush=True)
            tune.report(_final_metrics(result, int(result.get("updates") or 0)))
            return
        from agents_torchrl.checkpoint import check_resume_config  # torch: only for a run that trains
        from agents_torchrl.cli import build_parser, config_from_args
        from agents_torchrl.trainer import Trainer

        cpus = context.get_trial_resources().required_resources.get("CPU", 1)
        argv = train_command(run, resume=status == "resume")[3:] + ["--threads", str(max(1, int(cpus)))]
        if ray.get_gpu_ids():
            argv += ["--device", "cuda"]
        print(
            f"$ ray trial {context.get_trial_name()} (attempt in {context.get_trial_id()}): curate-train "
            f"{' '.join(argv)}",
            flush=True,
        )
        train_config = config_from_args(build_parser().parse_args(argv))
        if status == "resume":
            check_resume_config(run.out, train_config.resolve())
        trainer = Trainer(train_config, resume=status == "resume")
        resumed_from = trainer.update_count
        reported = False

        def report(row: dict[str, Any], saved: Path | None) -> None:
            nonlocal reported
            metrics = {key: row[key] for key in ("update", "frames", "train_return", "target_return", "fps")}
            metrics.update(
                solved=trainer.solved, best_target_return=trainer.best_target_return, resumed_from=resumed_from
            )
            tune.report(metrics, checkpoint=None if saved is None else tune.Checkpoint.from_directory(str(saved)))
            reported = True
            print(
                f"{context.get_trial_name()} update {row['update']}: {row['frames']} frames, "
                f"target return {row['target_return']:.3f}",
                file=console,
                flush=True,
            )
            if after_report is not None:
                after_report(int(row["update"]))

        try:
            result = trainer.run(on_update=report)
        except Exception:
            traceback.print_exc(file=log)  # Tune keeps it too (error.txt), but the run's log is where people look
            raise
        finally:
            trainer.close()
        if not reported:  # nothing left to train (e.g. f_max reached before a kill wrote result.json)
            tune.report(_final_metrics(result, resumed_from))
        state = "solved" if result["solved"] else "not solved"
        print(f"{run.out}: {state} after {result['updates']} updates / {result['frames']} frames", flush=True)


# ---------------------------------------------------------------------- the experiment
def _say(message: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {message}", flush=True)


def _narrator() -> Any:
    """A Tune callback that prints the local backend's start / finish / FAILED lines, plus retries.

    It is pickled with the experiment (``Tuner.restore`` brings it back), so it holds nothing but
    ``max_failures``.
    """
    from ray import tune

    class Narrator(tune.Callback):
        def on_trial_start(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            run = _run_of(trial.config["run"])
            _say(f"start  {run.method} seed {run.seed} (Ray trial {trial.trial_id}) → {run.out}")

        def on_trial_recover(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            run = _run_of(trial.config["run"])
            _say(
                f"retry  {run.method} seed {run.seed}: its process failed (failure {trial.num_failures}); "
                "continuing from its last checkpoint"
            )

        def on_trial_complete(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            run = _run_of(trial.config["run"])
            result = read_json_or_none(RunDir(run.out).result) or {}
            state = "solved" if result.get("solved") else "not solved"
            _say(
                f"finish {run.method} seed {run.seed}: {state} after {result.get('updates')} updates / "
                f"{result.get('frames')} frames"
            )

        def on_trial_error(self, iteration: int, trials: list, trial: Any, **info: Any) -> None:
            run = _run_of(trial.config["run"])
            _say(
                f"FAILED {run.method} seed {run.seed} after {trial.num_failures} failure(s); see "
                f"{run.out.parent / (run.out.name + '.log')} and {trial.path}"
            )

    return Narrator()


def _connect(address: str | None, say: Callable[[str], None]) -> None:
    """Join (or start) Ray unless this process is already connected (then that instance is used)."""
    import ray

    if ray.is_initialized():
        return
    # Trial output stays in the run logs and the dashboard: forwarding one line per PPO update of
    # every trial would bury Tune's table.
    context = ray.init(address=address, log_to_driver=False)
    resources = ray.cluster_resources()
    url = getattr(context, "dashboard_url", None)
    say(
        f"Ray {ray.__version__}: {resources.get('CPU', 0):g} CPUs, {resources.get('GPU', 0):g} GPUs in the cluster"
        + (f"; dashboard http://{url}" if url else "; no dashboard (pip install 'ray[default]')")
    )


def run_on_ray(
    runs: Sequence[RunSpec],
    out: Path,
    options: RayOptions,
    say: Callable[[str], None] = _say,
    *,
    trainable: Callable[..., None] | None = None,
) -> list[tuple[RunSpec, int | None]]:
    """Run every run that is not done as a Tune trial; returns (run, code) for each trial run:
    0 done, 1 failed (its retries spent), None stopped by an interrupt (SIGINT / SIGTERM; the
    same command restores it).

    The Tune experiment is ``out/tune/<experiment_name(runs)>``: when it exists (an interrupted
    command) it is restored with ``Tuner.restore``, finished trials skipped and unfinished or
    errored ones continued from their last checkpoints; otherwise a new ``Tuner`` starts.
    ``trainable`` replaces :func:`train_trial` (a ``functools.partial`` of it, for tests); it
    must keep that function's name, which Tune checks on restore.
    """
    todo = []
    for run in runs:
        if run_status(run) == "done":
            say(f"skip   {run.method} seed {run.seed}: finished in {run.out}")
        else:
            todo.append(run)
    if not todo:
        return []
    try:
        from ray import tune
    except ImportError as exc:
        raise ImportError(
            f"curate-experiment --ray needs Ray Tune ({exc}): pip install 'curriculum-envs[ray]'"
        ) from None
    _connect(options.address, say)
    storage = (Path(out) / TUNE_DIR).resolve()
    name = experiment_name(runs)
    path = storage / name
    function = trainable if trainable is not None else functools.partial(train_trial)
    resources = {"cpu": options.cpus_per_trial, "gpu": options.gpus_per_trial}
    wrapped = tune.with_resources(function, resources)
    param_space = {"run": tune.grid_search([_trial_config(run) for run in runs])}
    if _restorable(path):
        say(
            f"restoring the Tune experiment {path}: finished trials are kept, the others continue from their "
            "checkpoints"
        )
        tuner = tune.Tuner.restore(
            str(path), trainable=wrapped, param_space=param_space, resume_unfinished=True, resume_errored=True
        )
    else:
        say(f"Tune experiment {path}: {len(runs)} trial(s), {options.describe()}")
        tuner = tune.Tuner(
            wrapped,
            param_space=param_space,
            tune_config=tune.TuneConfig(trial_name_creator=_trial_name, trial_dirname_creator=_trial_name),
            run_config=tune.RunConfig(
                name=name,
                storage_path=str(storage),
                failure_config=tune.FailureConfig(max_failures=options.max_failures),
                checkpoint_config=tune.CheckpointConfig(num_to_keep=1),
                callbacks=[_narrator()],
                verbose=1,
            ),
        )
    with _sigterm_as_sigint():
        try:
            grid = tuner.fit()
        except KeyboardInterrupt:  # a second interrupt, while Tune was stopping
            grid = None
    if grid is None:
        return [(run, 0 if run_status(run) == "done" else None) for run in todo]
    outcomes: list[tuple[RunSpec, int | None]] = []
    for result in grid:
        run = _run_of(result.config["run"])
        done = run_status(run) == "done"
        outcomes.append((run, 0 if done else 1 if result.error is not None else None))
    unfinished = [f"{run.method}/seed{run.seed}" for run, code in outcomes if code != 0]
    if unfinished:
        say(f"not finished: {', '.join(unfinished)}; run the same command again to restore the Tune experiment {path}")
    return outcomes


def _restorable(path: Path) -> bool:
    """Whether ``path`` holds a Tune experiment to restore: its ``tuner.pkl`` and at least one
    experiment state (a driver killed before Tune wrote its first state leaves only the former,
    which ``Tuner.restore`` cannot resume)."""
    from ray import tune

    return tune.Tuner.can_restore(str(path)) and any(path.glob("experiment_state-*.json"))


@contextlib.contextmanager
def _sigterm_as_sigint() -> Any:
    """SIGTERM stops the experiment as Ctrl-C does: Tune ends its trials, writes the experiment
    state one last time and returns (a second signal stops at once). The handlers are put back
    afterwards: Tune leaves its own SIGINT (and SIGUSR1) handler installed after a fit that no
    signal ended, and it would swallow the next Ctrl-C. Outside the main thread, where no handler
    can be set, nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    tunes = (signal.SIGINT, signal.SIGTERM, *([signal.SIGUSR1] if hasattr(signal, "SIGUSR1") else []))
    previous = {sig: signal.getsignal(sig) for sig in tunes}
    signal.signal(signal.SIGTERM, lambda signum, frame: signal.raise_signal(signal.SIGINT))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
