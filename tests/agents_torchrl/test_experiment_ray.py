"""``curate-experiment --ray``: the experiment's runs as Ray Tune trials on a local Ray instance.

One Ray instance with 2 CPUs serves the whole module (starting Ray takes seconds). Budgets are
the ``tiny`` one cut to 1–4 PPO updates of 128 frames, with 2 target episodes per evaluation.
Faults are injected at exact points through ``train_trial(after_report=...)``: a trial's process
kills itself right after a given update's report, or a trial hangs there while the test kills the
experiment's driver; nothing depends on timing.
"""

from __future__ import annotations

import functools
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
pytest.importorskip("ray.tune")

from agents_torchrl import experiment_ray  # noqa: E402
from agents_torchrl.experiment import BUDGETS, DOMAINS, main, plan_runs  # noqa: E402
from agents_torchrl.experiment_ray import RayOptions, experiment_name, run_on_ray, train_trial  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SETTINGS = {
    **BUDGETS["tiny"].settings,
    "eval_episodes": 2,
    "eval_envs": 2,
    "env_kwargs": {"max_steps": 16},
    "threads": 1,
}
FLAGS = [
    "--domain",
    "multiroom",
    "--budget",
    "tiny",
    "--set",
    "eval_episodes=2",
    "--set",
    "eval_envs=2",
    "--set",
    'env_kwargs={"max_steps": 16}',
    "--set",
    "threads=1",
    "--no-plots",
]

pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def cluster():
    """A fresh local Ray instance with 2 CPUs; its GCS address lets a second driver connect.

    Trial processes unpickle the fault hooks below by reference, so this folder goes on their
    PYTHONPATH. On a loaded machine the node's metrics agent can take longer to come up than the
    raylet waits for it by default, so that wait is raised.
    """
    os.environ.setdefault("RAY_agent_register_timeout_ms", "300000")
    if ray.is_initialized():
        ray.shutdown()
    path = os.pathsep.join(p for p in (str(Path(__file__).parent), str(ROOT), os.environ.get("PYTHONPATH")) if p)
    ray.init(
        address="local",
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        object_store_memory=100 * 1024**2,
        runtime_env={"env_vars": {"PYTHONPATH": path}},
    )
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


def _rows(run_dir: Path) -> list[int]:
    """The update numbers of ``metrics.csv``'s rows, in order."""
    lines = (run_dir / "metrics.csv").read_text().splitlines()[1:]
    return [int(line.split(",")[0]) for line in lines]


def _tasks(run_dir: Path) -> list:
    return [json.loads(line)["tasks"] for line in (run_dir / "curriculum.jsonl").read_text().splitlines()]


def _comparable(summary: dict) -> dict:
    """summary.json without the run directories' paths (the two experiments have different --out)."""
    runs = {m: [{k: v for k, v in r.items() if k != "dir"} for r in rs] for m, rs in summary["runs"].items()}
    return {**summary, "runs": runs}


def test_experiment_on_ray_matches_the_local_backend(cluster, tmp_path, capsys):
    on_ray, local = tmp_path / "ray", tmp_path / "local"
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    assert main([*FLAGS, "--methods", "dr,nc", "--frames", "128", "--out", str(on_ray), "--ray", cluster]) == 0
    # Tune leaves its SIGINT handler installed after a fit no signal ended: it is put back, so Ctrl-C works again
    assert {sig: signal.getsignal(sig) for sig in handlers} == handlers
    printed = capsys.readouterr().out
    assert printed.count("start  ") == 2 and printed.count("finish ") == 2
    assert "| dr | 0.000 (1) | 0.001 ± 0.000 |" in printed
    tune_dir = (
        on_ray / "tune" / experiment_name(plan_runs(DOMAINS["multiroom"], ["dr", "nc"], [0], on_ray, 128, SETTINGS))
    )
    assert (tune_dir / "tuner.pkl").is_file()
    for method in ("dr", "nc"):  # Tune's own trial folders beside the run directories, one checkpoint each
        trial = tune_dir / f"{method}-seed0"
        assert [p.name for p in trial.glob("checkpoint_*")] == ["checkpoint_000000"]
        assert json.loads((trial / "result.json").read_text().splitlines()[-1])["frames"] == 128
    # each trial's progress is in its actor's log, the file Ray's dashboard shows for that actor
    actor_logs = Path(ray._private.worker._global_node.get_logs_dir_path()).glob("worker-*.out")
    printed_by_trials = "".join(path.read_text(errors="replace") for path in actor_logs)
    for method in ("dr", "nc"):
        assert f"{method}-seed0 update 1: 128 frames, target return " in printed_by_trials

    assert main([*FLAGS, "--methods", "dr,nc", "--frames", "128", "--out", str(local), "--jobs", "2"]) == 0
    ours, theirs = (json.loads((folder / "summary.json").read_text()) for folder in (on_ray, local))
    assert _comparable(ours) == _comparable(theirs)
    for method in ("dr", "nc"):  # the same seed gives the same run, whichever backend ran it
        a, b = on_ray / method / "seed0", local / method / "seed0"
        assert _tasks(a) == _tasks(b)
        keys = ("updates", "frames", "target_return", "best_target_return", "solved")
        assert {k: json.loads((a / "result.json").read_text())[k] for k in keys} == {
            k: json.loads((b / "result.json").read_text())[k] for k in keys
        }

    # everything finished: a second call starts no trial (and no Ray work at all)
    capsys.readouterr()  # drop the local backend's output
    assert main([*FLAGS, "--methods", "dr,nc", "--frames", "128", "--out", str(on_ray), "--ray", cluster]) == 0
    again = capsys.readouterr().out
    assert again.count("skip   ") == 2 and "start  " not in again


def _kill_after_update_3(update: int, *, marker: str) -> None:
    """In the trial's process, once: tear the run directory's checkpoint (of update 2), then SIGKILL.

    ``checkpoint_every=2``: update 2 reported a checkpoint and update 3 none, and Tune asks for
    update 3's report only after registering update 2's checkpoint, so Tune holds exactly that one.
    The torn ``model.pt`` is what a kill between two checkpoint files leaves behind.
    """
    if update != 3 or os.path.exists(marker):
        return
    run_dir = Path(marker).parent / "dr" / "seed0"
    (run_dir / "checkpoint" / "model.pt").write_bytes(b"torn")
    Path(marker).write_text(str(os.getpid()))
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_killed_trial_is_retried_from_its_last_tune_checkpoint(cluster, tmp_path, capsys):
    out = tmp_path / "exp"
    marker = out / "killed"
    runs = plan_runs(DOMAINS["multiroom"], ["dr"], [0], out, 512, {**SETTINGS, "checkpoint_every": 2})
    trainable = functools.partial(train_trial, after_report=functools.partial(_kill_after_update_3, marker=str(marker)))
    outcomes = run_on_ray(runs, out, RayOptions(cpus_per_trial=2, max_failures=1), trainable=trainable)
    assert [(run.method, code) for run, code in outcomes] == [("dr", 0)]
    assert marker.is_file() and int(marker.read_text()) != os.getpid()  # the trial's own process died
    printed = capsys.readouterr().out
    assert "retry  dr seed 0: its process failed (failure 1)" in printed
    run_dir = out / "dr" / "seed0"
    log = (out / "dr" / "seed0.log").read_text()
    assert "restoring Tune's checkpoint of update 2 (run directory's: None)" in log
    assert log.count("--resume") == 1
    assert log.count("--threads 2") == 2  # both attempts hold the 2 CPUs declared for the trial
    result = json.loads((run_dir / "result.json").read_text())
    assert (result["updates"], result["frames"]) == (4, 512)
    assert _rows(run_dir) == [1, 2, 3, 4]  # update 3 of the killed attempt was dropped, then trained again
    progress = (out / "tune" / experiment_name(runs) / "dr-seed0" / "progress.csv").read_text().splitlines()
    header = progress[0].split(",")
    last = dict(zip(header, progress[-1].split(",")))
    assert (last["update"], last["resumed_from"]) == ("4", "2")


_INTERRUPTED_DRIVER = """
import functools, os, sys, time
from pathlib import Path
import ray
import ray.tune
from agents_torchrl.experiment import DOMAINS, plan_runs
from agents_torchrl.experiment_ray import RayOptions, run_on_ray, train_trial

address, out, settings = sys.argv[1], Path(sys.argv[2]), {settings!r}

def hang_after_update_1(update, *, marker):
    # only nc's trial: dr's must run to its end while nc's hangs, whichever reaches update 1 first
    if update == 1 and ray.tune.get_context().get_trial_name() == "nc-seed0" and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        time.sleep(600)  # until the test kills this experiment's driver (Ray then ends this process)

ray.init(address=address, log_to_driver=False)
runs = plan_runs(DOMAINS["multiroom"], ["dr", "nc"], [0], out, 256, settings)
hook = functools.partial(hang_after_update_1, marker=str(out / "hung"))
run_on_ray(runs, out, RayOptions(), trainable=functools.partial(train_trial, after_report=hook))
"""


def _wait_for(condition, what: str, seconds: float = 240.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.2)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_an_interrupted_experiment_is_restored_and_no_trial_runs_twice(cluster, tmp_path, capsys):
    out = tmp_path / "exp"
    out.mkdir()
    script = tmp_path / "driver.py"
    script.write_text(textwrap.dedent(_INTERRUPTED_DRIVER.format(settings=SETTINGS)))
    with (tmp_path / "driver.log").open("w") as log:
        driver = subprocess.Popen(
            [sys.executable, str(script), cluster, str(out)], stdout=log, stderr=subprocess.STDOUT
        )
    try:
        # nc hangs after its first update; the driver dies once dr has finished
        done = out / "dr" / "seed0" / "result.json"
        _wait_for(
            lambda: (out / "hung").is_file() and done.is_file() or driver.poll() is not None,
            "the first trial to finish and the second to hang",
        )
        assert driver.poll() is None, (tmp_path / "driver.log").read_text()
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait(timeout=30)
    hung = int((out / "hung").read_text())
    _wait_for(lambda: not _alive(hung), "Ray to end the trial process of the dead driver", 60)
    finished_rows = (out / "dr" / "seed0" / "metrics.csv").read_bytes()
    assert _rows(out / "nc" / "seed0") == [1]

    assert main([*FLAGS, "--methods", "dr,nc", "--frames", "256", "--out", str(out), "--ray", cluster]) == 0
    printed = capsys.readouterr().out
    assert "restoring the Tune experiment" in printed
    assert "start  nc seed 0" in printed
    assert (out / "dr" / "seed0" / "metrics.csv").read_bytes() == finished_rows  # dr was not trained again
    assert (out / "dr" / "seed0.log").read_text().count("$ ray trial") == 1
    assert _rows(out / "nc" / "seed0") == [1, 2]  # continued from update 1's checkpoint
    assert (out / "nc" / "seed0.log").read_text().count("--resume") == 1
    summary = json.loads((out / "summary.json").read_text())
    assert {m: [(r["updates"], r["frames"]) for r in rs] for m, rs in summary["runs"].items()} == {
        "dr": [(2, 256)],
        "nc": [(2, 256)],
    }


_STOPPED_DRIVER = """
import functools, os, sys, time
from pathlib import Path
import ray
import ray.tune
from agents_torchrl import experiment_ray
from agents_torchrl.experiment import main

address, out = sys.argv[1], Path(sys.argv[2])

def hang_after_update_1(update, *, marker):
    if update == 1:
        Path(marker).write_text(str(os.getpid()))
        time.sleep(600)  # until Tune stops this trial

ray.init(address=address, log_to_driver=False)
experiment_ray.train_trial = functools.partial(experiment_ray.train_trial,
                                               after_report=functools.partial(hang_after_update_1, marker=str(out / "hung")))
sys.exit(main({flags!r} + ["--methods", "nc", "--frames", "256", "--out", str(out), "--ray", address]))
"""


def test_sigterm_stops_a_ray_experiment_with_its_checkpoints_and_the_restore_hint(cluster, tmp_path):
    out = tmp_path / "exp"
    out.mkdir()
    script = tmp_path / "driver.py"
    script.write_text(textwrap.dedent(_STOPPED_DRIVER.format(flags=FLAGS)))
    with (tmp_path / "driver.log").open("w") as log:
        driver = subprocess.Popen(
            [sys.executable, str(script), cluster, str(out)], stdout=log, stderr=subprocess.STDOUT
        )
    try:
        _wait_for(lambda: (out / "hung").is_file() or driver.poll() is not None, "the trial's first update")
        driver.send_signal(signal.SIGTERM)
        code = driver.wait(timeout=120)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    said = (tmp_path / "driver.log").read_text()
    assert code == 130, said
    assert (
        "curate-experiment: interrupted; checkpoints kept: nc/seed0 (update 1); rerun the same command to "
        "restore the Tune experiment" in said
    )
    assert _rows(out / "nc" / "seed0") == [1] and not (out / "nc" / "seed0" / "result.json").exists()
    _wait_for(lambda: not _alive(int((out / "hung").read_text())), "Tune to end the stopped trial's process", 60)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--cpus-per-trial", "2"], "only apply to Ray trials: add --ray"),
        (["--ray", "--jobs", "2"], "--jobs 2 is for local processes"),
        (["--ray", "--cpus-per-trial", "0"], "--cpus-per-trial must be a positive number of CPUs, got 0.0"),
        (["--ray", "--gpus-per-trial", "1.5"], "--gpus-per-trial must be a fraction in [0, 1] or a whole number"),
        (["--ray", "--max-failures", "-1"], "--max-failures must be 0 or more, got -1"),
    ],
)
def test_bad_ray_flags_are_refused_before_anything_starts(tmp_path, capsys, flags, message):
    out = tmp_path / "exp"
    with pytest.raises(SystemExit) as exit_info:
        main([*FLAGS, "--methods", "dr", "--out", str(out), *flags])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_the_plan_names_the_tune_experiment(tmp_path):
    plan = functools.partial(plan_runs, DOMAINS["multiroom"], ["dr", "nc"], [0])
    name = experiment_name(plan(tmp_path / "a", 256, SETTINGS))
    assert name == experiment_name(plan(tmp_path / "b", 256, dict(reversed(SETTINGS.items()))))  # folder, key order
    assert name != experiment_name(plan(tmp_path / "a", 512, SETTINGS))
    assert experiment_ray.TUNE_DIR == "tune"


def _checkpoint(run_dir: Path, updates: int) -> None:
    import torch

    from agents_torchrl.checkpoint import save_checkpoint

    save_checkpoint(
        run_dir,
        model={"agent": {"weight": torch.full((2,), float(updates))}},
        teacher=None,
        trainer={"updates": updates},
    )


def test_a_retry_continues_from_the_newest_complete_checkpoint(tmp_path):
    from ray import tune

    run = plan_runs(DOMAINS["multiroom"], ["dr"], [0], tmp_path / "exp", 512, SETTINGS)[0]
    _checkpoint(tmp_path / "tune-copy-of-2", 2)
    tune_copy = tune.Checkpoint.from_directory(str(tmp_path / "tune-copy-of-2" / "checkpoint"))
    log = (tmp_path / "log").open("w")

    _checkpoint(run.out, 3)  # the run directory's own is newer (saved after Tune's last report): kept
    experiment_ray._take_tune_checkpoint(run, tune_copy, log)
    assert json.loads((run.out / "checkpoint" / "trainer.json").read_text())["updates"] == 3

    (run.out / "checkpoint" / "model.pt").write_bytes(b"torn")  # torn by a kill between two files: Tune's wins
    experiment_ray._take_tune_checkpoint(run, tune_copy, log)
    assert experiment_ray._verified_updates(run.out) == 2

    _checkpoint(run.out, 1)  # older than Tune's: Tune's wins
    experiment_ray._take_tune_checkpoint(run, tune_copy, log)
    assert experiment_ray._verified_updates(run.out) == 2
    log.close()
    assert (tmp_path / "log").read_text().count("restoring Tune's checkpoint of update 2") == 2
    assert sorted(p.name for p in run.out.parent.iterdir()) == ["seed0"]  # no staging folder left behind
    assert sorted(p.name for p in run.out.iterdir()) == ["checkpoint"]


def _lock(run_dir: Path, pid: int, host: str) -> None:
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / ".lock").write_text(
        json.dumps(
            {"pid": pid, "host": host, "command": "default_worker.py", "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        )
    )


def test_a_lock_left_on_another_node_is_removed_only_when_its_holder_is_gone(cluster, tmp_path, monkeypatch):
    """A trial retried on another node finds the lock of its earlier attempt, which RunLock cannot
    check there: the cluster says whether that node, and that process on it, still run."""
    import socket

    run_dir, log = tmp_path / "seed0", (tmp_path / "log").open("w")
    _lock(run_dir, 4242, "a-node-that-left")
    experiment_ray._release_lock_of_lost_attempt(run_dir, log)
    assert not (run_dir / ".lock").exists()

    this_node = socket.gethostname()
    monkeypatch.setattr(experiment_ray.socket, "gethostname", lambda: "another-node")  # the retry runs elsewhere
    _lock(run_dir, os.getpid(), this_node)  # its holder runs: kept (the trainer then refuses to start)
    experiment_ray._release_lock_of_lost_attempt(run_dir, log)
    assert json.loads((run_dir / ".lock").read_text())["pid"] == os.getpid()

    ended = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True, check=True
    )
    _lock(run_dir, int(ended.stdout), this_node)  # its holder has ended: removed
    experiment_ray._release_lock_of_lost_attempt(run_dir, log)
    assert not (run_dir / ".lock").exists()
    log.close()
    said = (tmp_path / "log").read_text()
    assert "removed the lock of process 4242 on a node that has left the cluster" in said
    assert f"removed the lock of process {ended.stdout.strip()} on node {this_node}, where it no longer runs" in said
    assert said.count("removed the lock") == 2 and "kept the lock" not in said  # every answer came from the node


def test_sigterm_stops_the_experiment_as_ctrl_c_does():
    """Tune stops an experiment gracefully on SIGINT only; SIGTERM (a scheduler's stop, a closed
    session) takes the same path, and the previous handler is back afterwards."""
    before = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    with pytest.raises(KeyboardInterrupt), experiment_ray._sigterm_as_sigint():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler runs before this ends
    assert {sig: signal.getsignal(sig) for sig in before} == before
