"""A kill, an interrupt or a second writer at any point leaves a run directory that resumes.

Faults are injected at named points (a function patched to raise KeyboardInterrupt or to send
the process a signal), never by timing. The real-run tests use tiny CURATE MultiRoom runs
(4 envs × 32 steps per update, a checkpoint every update, one thread).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from torchrl.objectives import ClipPPOLoss  # noqa: E402

from curriculum_envs.errors import CheckpointError  # noqa: E402

from agents_torchrl import checkpoint as ckpt  # noqa: E402
from agents_torchrl import run_dir as run_files  # noqa: E402
from agents_torchrl.cli import main as train_main  # noqa: E402
from agents_torchrl.envs import PolicyEvaluator  # noqa: E402
from agents_torchrl.ppo import PPOUpdater  # noqa: E402
from agents_torchrl.run_dir import RunDir, RunLock, RunLockedError, RunWriteError  # noqa: E402
from agents_torchrl.trainer import Trainer  # noqa: E402

from tests.agents_torchrl.test_trainer import tiny_config  # noqa: E402


def _updates_in_logs(out: Path) -> tuple[list[int], list[int]]:
    with (out / "metrics.csv").open() as handle:
        metrics = [int(r["update"]) for r in csv.DictReader(handle)]
    curriculum = [json.loads(line)["update"] for line in (out / "curriculum.jsonl").read_text().splitlines()]
    return metrics, curriculum


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory) -> Path:
    """A run directory after 2 updates, checkpointed after each; tests copy it."""
    out = tmp_path_factory.mktemp("runs") / "base"
    trainer = Trainer(tiny_config(out))
    try:
        trainer.run()
    finally:
        trainer.close()
    return out


def _copy(run: Path, tmp_path: Path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(run, out)
    return out


def _tiny_save(folder: Path, updates: int) -> None:
    ckpt.save_checkpoint(
        folder,
        model={"agent": {"w": torch.full((3,), float(updates))}},
        teacher={"step": updates},
        trainer={"updates": updates},
    )


# ------------------------------------------------------------------ checkpoints (whole)
def test_a_save_killed_while_writing_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    _tiny_save(tmp_path, 1)
    real_fsync, calls = os.fsync, []

    def killed_at_third_file(fd):  # the third file synced is trainer.json
        calls.append(fd)
        if len(calls) == 3:
            raise KeyboardInterrupt
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", killed_at_third_file)
    with pytest.raises(KeyboardInterrupt):
        _tiny_save(tmp_path, 2)
    monkeypatch.setattr(os, "fsync", real_fsync)
    state = ckpt.load_checkpoint(tmp_path)  # model.pt and teacher.json of update 2 never mix with update 1
    assert state["trainer"]["updates"] == 1 and state["teacher"] == {"step": 1}
    assert torch.equal(state["model"]["agent"]["w"], torch.full((3,), 1.0))
    notes = ckpt.tidy_checkpoint(tmp_path)
    assert any(".checkpoint.new" in n for n in notes) and not (tmp_path / ".checkpoint.new").exists()


def test_a_save_killed_between_its_renames_keeps_a_complete_checkpoint(tmp_path, monkeypatch):
    _tiny_save(tmp_path, 1)
    real_replace, calls = os.replace, []

    def killed_at_second_rename(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:
            raise KeyboardInterrupt
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", killed_at_second_rename)
    with pytest.raises(KeyboardInterrupt):
        _tiny_save(tmp_path, 2)
    monkeypatch.setattr(os, "replace", real_replace)
    assert ckpt.checkpoint_exists(tmp_path)
    assert ckpt.load_checkpoint(tmp_path)["trainer"]["updates"] == 1  # read from the kept previous folder
    assert any("restored" in n for n in ckpt.tidy_checkpoint(tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["checkpoint"]
    assert ckpt.load_checkpoint(tmp_path)["trainer"]["updates"] == 1
    _tiny_save(tmp_path, 3)
    assert ckpt.load_checkpoint(tmp_path)["trainer"]["updates"] == 3


@pytest.mark.parametrize("edit", [{"updates": 9}, {"solved": True}, {"frames": 10**6}])
def test_an_edited_trainer_json_is_refused(tmp_path, edit):
    _tiny_save(tmp_path, 8)
    path = tmp_path / "checkpoint" / "trainer.json"
    record = json.loads(path.read_text())
    record.update(edit)
    path.write_text(json.dumps(record))
    with pytest.raises(CheckpointError, match="trainer.json does not match its own checksum"):
        ckpt.load_checkpoint(tmp_path)


# --------------------------------------------------------------------------- the lock
def test_a_second_writer_is_refused_naming_the_running_process(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = tmp_path / ".lock"
        lock.write_text(
            json.dumps({"pid": holder.pid, "host": os.uname().nodename, "command": "curate-train x", "started": "now"})
        )
        with pytest.raises(RunLockedError, match=f"in use by process {holder.pid} .'curate-train x'"):
            RunLock.acquire(tmp_path)
        assert json.loads(lock.read_text())["pid"] == holder.pid  # the holder's lock is untouched
    finally:
        holder.kill()
        holder.wait()
    taken = RunLock.acquire(tmp_path)  # the holder is gone: its lock is stale
    assert any(f"from process {holder.pid}, which is no longer running" in n for n in taken.notes)
    assert json.loads((tmp_path / ".lock").read_text())["pid"] == os.getpid()
    with pytest.raises(RunLockedError, match=f"process {os.getpid()}"):
        RunLock.acquire(tmp_path)
    taken.release()
    assert not (tmp_path / ".lock").exists()


def test_two_trainers_on_one_run_directory(tmp_path, capsys):
    out = tmp_path / "run"
    first = Trainer(tiny_config(out, max_updates=1))
    try:
        assert train_main(["--resume", str(out), "--no-progress"]) == 2  # the first still runs there
        assert f"in use by process {os.getpid()}" in capsys.readouterr().err
        first.run()
    finally:
        first.close()
    assert not (out / ".lock").exists()
    assert _updates_in_logs(out) == ([1], [1])


# ---------------------------------------------------------------------- interrupts
def _interrupt_once(monkeypatch, owner, name, signals=1):
    """Make ``owner.name`` send this process ``signals`` SIGINTs the first time it is called."""
    original, fired = getattr(owner, name), []

    def patched(*args, **kwargs):
        if not fired:
            fired.append(True)
            for _ in range(signals):
                os.kill(os.getpid(), signal.SIGINT)
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, patched)


def _cli_run(out: Path, *extra: str) -> list[str]:
    return [
        "--env",
        "CurriculumMultiRoom-v0",
        "--teacher",
        "curate",
        "--out",
        str(out),
        "--no-progress",
        "--threads",
        "1",
        "--checkpoint-every",
        "1",
        "--set",
        "ppo.num_envs=4",
        "--set",
        "ppo.rollout_length=32",
        "--set",
        "ppo.epochs=1",
        "--set",
        "eval_episodes=2",
        "--set",
        "eval_envs=2",
        "--set",
        "env_kwargs.max_steps=16",
        *extra,
    ]


@pytest.mark.parametrize("where", ["target evaluation", "PPO loss"])
def test_ctrl_c_finishes_the_update_and_writes_its_row_and_checkpoint(tmp_path, monkeypatch, capsys, where):
    out = tmp_path / "run"
    if where == "target evaluation":
        _interrupt_once(monkeypatch, PolicyEvaluator, "evaluate_target")
    else:
        _interrupt_once(monkeypatch, PPOUpdater, "minibatch_losses")
    assert train_main(_cli_run(out, "--max-updates", "3")) == 130
    err = capsys.readouterr().err
    assert "stopping at the end of this PPO update" in err and "checkpoint of update 1 kept" in err
    assert RunDir(out).saved_update() == 1 and _updates_in_logs(out) == ([1], [1])
    monkeypatch.undo()
    assert train_main(["--resume", str(out), "--max-updates", "2", "--no-progress"]) == 0
    assert _updates_in_logs(out) == ([1, 2], [1, 2])


def test_a_second_ctrl_c_inside_the_ppo_loss_stops_at_once_with_the_run_consistent(tmp_path, monkeypatch, capsys):
    out = tmp_path / "run"
    assert train_main(_cli_run(out, "--max-updates", "1")) == 0
    _interrupt_once(monkeypatch, ClipPPOLoss, "forward", signals=2)
    assert train_main(["--resume", str(out), "--max-updates", "3", "--no-progress"]) == 130
    err = capsys.readouterr().err
    assert "Converting a tensordict" not in err and "checkpoint of update 1 kept" in err
    assert not (out / ".lock").exists()
    monkeypatch.undo()
    assert train_main(["--resume", str(out), "--max-updates", "2", "--no-progress"]) == 0
    assert _updates_in_logs(out) == ([1, 2], [1, 2])


# ------------------------------------------------------------------ logs on resume
def test_resume_tidies_a_killed_save_and_repairs_torn_logs(finished_run, tmp_path, capsys):
    out = _copy(finished_run, tmp_path)
    (out / ".checkpoint.new").mkdir()
    (out / ".checkpoint.new" / "model.pt").write_bytes(b"x" * 1000)
    (out / "checkpoint" / ".model.pt.abc.tmp").write_bytes(b"x" * 1000)
    (out / ".config.json.abc.tmp").write_text("{")
    with (out / "metrics.csv").open("a") as handle:
        handle.write("1")  # the first cell of row 10 (or 17), cut short by a kill
    with (out / "curriculum.jsonl").open("a") as handle:
        handle.write('{"update": 3, "tas')
    trainer = Trainer(tiny_config(out, max_updates=3), resume=True)
    try:
        trainer.run()
    finally:
        trainer.close()
    err = capsys.readouterr().err
    assert "torn row" in err and "torn last line" in err and ".checkpoint.new" in err
    assert _updates_in_logs(out) == ([1, 2, 3], [1, 2, 3])  # the torn "1" is no second row of update 1
    assert not list(out.glob(".*.tmp")) and not list((out / "checkpoint").glob(".*.tmp"))
    assert not (out / ".checkpoint.new").exists()


def test_resume_writes_a_missing_metrics_header_and_rewrites_logs_whole(finished_run, tmp_path, monkeypatch):
    out = _copy(finished_run, tmp_path)
    (out / "metrics.csv").unlink()
    before = (out / "curriculum.jsonl").read_text()
    real_fsync = os.fsync

    def killed(fd):
        raise KeyboardInterrupt

    # a kill while the logs are rewritten leaves them as they were
    original = Trainer._write_run_files

    def write_then_kill(self, resume):
        monkeypatch.setattr(os, "fsync", killed)
        try:
            original(self, resume)
        finally:
            monkeypatch.setattr(os, "fsync", real_fsync)

    monkeypatch.setattr(Trainer, "_write_run_files", write_then_kill)
    with pytest.raises(KeyboardInterrupt):
        Trainer(tiny_config(out, max_updates=3), resume=True)
    assert (out / "curriculum.jsonl").read_text() == before and not (out / ".lock").exists()
    monkeypatch.undo()
    trainer = Trainer(tiny_config(out, max_updates=3), resume=True)
    try:
        trainer.run()
    finally:
        trainer.close()
    assert _updates_in_logs(out) == ([3], [1, 2, 3])  # rows 1-2 are lost with the file, the header is not


# ------------------------------------------------------------------------ writability
def test_an_unwritable_run_directory_fails_before_any_env_is_built(tmp_path, monkeypatch, capsys):
    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(run_files.tempfile, "mkstemp", disk_full)
    assert train_main(_cli_run(tmp_path / "run", "--max-updates", "1")) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"curate-train: error: cannot write the run's checkpoints and logs in {tmp_path / 'run'}: "
        "No space left on device"
    )


def test_a_full_disk_during_a_save_says_which_checkpoint_is_kept(finished_run, tmp_path, monkeypatch):
    out = _copy(finished_run, tmp_path)
    trainer = Trainer(tiny_config(out, max_updates=3), resume=True)
    try:

        def disk_full(path, data):
            raise OSError(28, "No space left on device")

        monkeypatch.setattr(ckpt, "_write_synced", disk_full)
        with pytest.raises(
            RunWriteError, match="checkpoint of update 3 .*No space left on device; the checkpoint of update 2 is kept"
        ):
            trainer.run()
    finally:
        trainer.close()
    monkeypatch.undo()
    assert ckpt.load_checkpoint(out)["trainer"]["updates"] == 2


def test_curate_eval_checks_its_output_folder_before_evaluating(finished_run, tmp_path, monkeypatch, capsys):
    from agents_torchrl import evaluate

    def must_not_run(*args, **kwargs):
        raise AssertionError("evaluated although the results could not be written")

    monkeypatch.setattr(evaluate, "evaluate_run", must_not_run)
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert evaluate.main([str(finished_run), "--tasks", "1", "--out", str(blocker / "eval")]) == 1
    err = capsys.readouterr().err
    assert (
        f"cannot write curate-eval's table and figure in {blocker / 'eval'}" in err and "nothing was evaluated" in err
    )
