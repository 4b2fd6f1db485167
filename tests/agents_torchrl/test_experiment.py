"""curate-experiment: Table 1's statistics (golden values), run planning and resumption, and one
tiny real experiment end to end (two methods × one seed, two parallel trainer processes)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from agents_torchrl.experiment import (
    BUDGETS,
    DOMAINS,
    METHODS,
    Outcome,
    _budget_frames,
    _frames_per_batch,
    format_table,
    last_update_tasks,
    main,
    plan_runs,
    run_outcome,
    run_status,
    table1_stats,
    train_command,
)

MULTIROOM = DOMAINS["multiroom"]


# ---------------------------------------------------------------------- Table 1 statistics
def test_table1_stats_golden_values_count_unsolved_trials():
    # updates 1, 2, 3, 4 solved and one unsolved trial that ran 10 updates (it still counts)
    outcomes = [Outcome(True, u, 100 * u) for u in (1, 2, 3, 4)] + [Outcome(False, 10, 1000)]
    s = table1_stats(outcomes)
    assert (s.trials, s.solved, s.success_rate) == (5, 4, 0.8)
    assert s.mean == 4.0
    assert s.std == pytest.approx(math.sqrt(10.0))  # population std: (9 + 4 + 1 + 0 + 36) / 5
    assert (s.median, s.iqr, s.min, s.max) == (3.0, 2.0, 1.0, 10.0)  # percentiles 25 → 2, 75 → 4
    frames = table1_stats(outcomes, "frames")
    assert (frames.mean, frames.median, frames.max) == (400.0, 300.0, 1000.0)


def test_table1_stats_of_one_trial_and_of_all_failures():
    target = table1_stats([Outcome(False, 12207, 100_000_000)] * 3)  # the paper's Target row
    assert (target.success_rate, target.mean, target.std, target.iqr) == (0.0, 12207.0, 0.0, 0.0)
    single = table1_stats([Outcome(True, 1530, 0)])
    assert (single.std, single.iqr, single.median) == (0.0, 0.0, 1530.0)


def test_table1_stats_rejects_bad_input():
    with pytest.raises(ValueError, match="at least one"):
        table1_stats([])
    with pytest.raises(ValueError, match="'updates' or 'frames'"):
        table1_stats([Outcome(True, 1, 1)], key="episodes")


def test_run_outcome_uses_updates_to_solve_or_the_updates_run():
    solved = {"solved": True, "updates_to_solve": 1530, "frames_to_solve": 12_533_760, "updates": 1530, "frames": 1}
    assert run_outcome(solved) == Outcome(True, 1530, 12_533_760)
    unsolved = {
        "solved": False,
        "updates_to_solve": None,
        "frames_to_solve": None,
        "updates": 12208,
        "frames": 100_007_936,
    }
    assert run_outcome(unsolved) == Outcome(False, 12208, 100_007_936)
    with pytest.raises(ValueError, match="lacks updates"):
        run_outcome({"solved": True, "updates_to_solve": None, "frames_to_solve": None})
    # PLR⊥ / ACCEL: exploration rollouts make no gradient update and are not PPO updates
    plr = {**solved, "gradient_updates_to_solve": 760, "gradient_updates": 760}
    assert run_outcome(plr) == Outcome(True, 760, 12_533_760)
    assert run_outcome({**unsolved, "gradient_updates_to_solve": None, "gradient_updates": 6100}).updates == 6100


def test_format_table_matches_the_papers_layout():
    rows = [
        ("curate", table1_stats([Outcome(True, 1162, 0), Outcome(True, 1530, 0), Outcome(True, 2274, 0)])),
        ("nc", table1_stats([Outcome(False, 12207, 0)])),
    ]
    text = format_table(rows, scale=1e3, unit="PPO updates ×10³").splitlines()
    assert text[0] == "| Method | Success Rate | Mean (PPO updates ×10³) | Median | Min | Max |"
    # mean 1.655, population std 0.463, median 1.530, IQR (1.902 − 1.346) = 0.556
    assert text[2] == "| curate | 1.000 (3) | 1.655 ± 0.463 | 1.530 ± 0.556 | 1.162 | 2.274 |"
    assert text[3] == "| nc | 0.000 (1) | 12.207 ± 0.000 | 12.207 ± 0.000 | 12.207 | 12.207 |"


# ------------------------------------------------------------------------- planning runs
def test_methods_and_budgets_follow_the_paper():
    assert list(METHODS)[:4] == ["curate", "curate-0.3", "ic", "dr"]
    assert METHODS["curate-0.3"].teacher == "curate"
    assert METHODS["curate-0.3"].teacher_kwargs == {"solved_threshold": 0.3}
    assert (MULTIROOM.frames, MULTIROOM.seeds) == (100_000_000, 10)
    paper = BUDGETS["paper"]
    assert _budget_frames(MULTIROOM, paper, _frames_per_batch(MULTIROOM, paper.settings)) == 100_000_000
    assert _frames_per_batch(MULTIROOM, {}) == 32 * 256  # Table 2's batch
    tiny = BUDGETS["tiny"]
    batch = _frames_per_batch(MULTIROOM, tiny.settings)
    assert batch == 128 and _budget_frames(MULTIROOM, tiny, batch) == 512  # 4 PPO updates
    hours = BUDGETS["hours"]
    batch = _frames_per_batch(MULTIROOM, hours.settings)
    assert batch == 16 * 128 and _budget_frames(MULTIROOM, hours, batch) == 1_000_000  # f_max / 100
    assert hours.seeds == 1 and hours.settings["eval_episodes"] == 32


def test_plan_runs_and_train_commands(tmp_path):
    runs = plan_runs(MULTIROOM, ["curate-0.3", "nc"], [0, 1], tmp_path, 512, {"eval_episodes": 8})
    assert [(r.method, r.seed) for r in runs] == [("curate-0.3", 0), ("curate-0.3", 1), ("nc", 0), ("nc", 1)]
    assert runs[1].out == tmp_path / "curate-0.3" / "seed1"
    command = train_command(runs[0], resume=False, python="python")
    assert command[:3] == ["python", "-m", "agents_torchrl.cli"]

    def flag(name: str) -> str:
        return command[command.index(name) + 1]

    assert flag("--teacher") == "curate" and json.loads(flag("--teacher-kwargs")) == {"solved_threshold": 0.3}
    assert flag("--seed") == "0" and flag("--frames") == "512" and flag("--set") == "eval_episodes=8"
    assert "--no-progress" in command
    assert train_command(runs[0], resume=True, python="python") == [
        "python",
        "-m",
        "agents_torchrl.cli",
        "--resume",
        str(runs[0].out),
        "--frames",
        "512",
        "--no-progress",
    ]
    with pytest.raises(ValueError, match=r"methods \['nc'\] repeated"):
        plan_runs(MULTIROOM, ["nc", "dr", "nc"], [0], tmp_path, 512, {})
    with pytest.raises(ValueError, match=r"seeds \[1\] repeated"):
        plan_runs(MULTIROOM, ["nc"], [1, 1], tmp_path, 512, {})


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--frames", "0"], "--frames must be a positive whole number of frames (f_max, e.g. 1e8), got 0.0"),
        (["--frames", "1.5"], "--frames must be a positive whole number of frames (f_max, e.g. 1e8), got 1.5"),
        (["--frames", "nan"], "--frames must be a positive whole number of frames (f_max, e.g. 1e8), got nan"),
        (["--first-seed", "-1"], "--first-seed must be a non-negative integer (trainer seeds are), got -1"),
        (["--methods", ""], "--methods is empty"),
        (["--methods", " , "], "--methods is empty"),
        (["--methods", "dr,,nc"], "--methods 'dr,,nc' has an empty name"),
    ],
)
def test_bad_arguments_are_refused_before_any_run_starts(tmp_path, capsys, flags, message):
    """A usage error (exit 2, one error line) from the experiment itself, before any trainer
    process starts, instead of every run failing alone (or an empty --methods running all
    seven methods)."""
    out = tmp_path / "exp"
    with pytest.raises(SystemExit) as exited:
        main(["--budget", "tiny", "--methods", "dr", *flags, "--no-plots", "--out", str(out)])
    assert exited.value.code == 2
    errors = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert len(errors) == 1 and errors[0].startswith(f"curate-experiment: error: {message}")
    assert not out.exists()


def test_repeated_methods_run_once_with_a_note(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["--budget", "tiny", "--methods", "dr,nc,dr", "--no-run", "--no-plots", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "note: --methods repeats dr; running each once" in captured.err
    assert "methods: dr, nc; 1 job(s)" in captured.out
    assert "Not finished (left out of the tables): dr/seed0, nc/seed0" in captured.out.splitlines()


def _write_run(run_dir: Path, *, teacher="target", seed=0, result=None, checkpoint=False) -> None:
    run_dir.mkdir(parents=True)
    config = {"env": "CurriculumMultiRoom-v0", "teacher": teacher, "seed": seed, "teacher_kwargs": {}}
    (run_dir / "config.json").write_text(json.dumps(config))
    if result is not None:
        (run_dir / "result.json").write_text(json.dumps(result))
    if checkpoint:
        (run_dir / "checkpoint").mkdir()
        (run_dir / "checkpoint" / "trainer.json").write_text("{}")


def test_run_status_skips_finished_resumes_unfinished_and_refuses_other_runs(tmp_path):
    (run,) = plan_runs(MULTIROOM, ["nc"], [0], tmp_path, 1024, {})
    assert run_status(run) == "new"
    _write_run(run.out, result={"solved": False, "frames": 512}, checkpoint=True)
    assert run_status(run) == "resume"  # f_max was raised from 512 to 1024 frames
    (run.out / "result.json").write_text(json.dumps({"solved": False, "frames": 1024}))
    assert run_status(run) == "done"
    (run.out / "result.json").write_text(json.dumps({"solved": True, "frames": 256}))
    assert run_status(run) == "done"  # solved before f_max
    (other,) = plan_runs(MULTIROOM, ["dr"], [0], tmp_path, 1024, {})
    _write_run(other.out, teacher="target")
    with pytest.raises(ValueError, match="different run"):
        run_status(other)


def test_last_update_tasks_reads_the_last_line(tmp_path):
    assert last_update_tasks(tmp_path) is None  # no curriculum.jsonl
    lines = [{"update": 1, "tasks": [[1.0], [2.0]]}, {"update": 2, "tasks": [[3.0], [4.0], [4.0]]}]
    (tmp_path / "curriculum.jsonl").write_text("".join(json.dumps(line) + "\n" for line in lines))
    np.testing.assert_array_equal(last_update_tasks(tmp_path), [[3.0], [4.0], [4.0]])
    np.testing.assert_array_equal(last_update_tasks(tmp_path, tail_bytes=60), [[3.0], [4.0], [4.0]])
    (tmp_path / "curriculum.jsonl").write_text('{"update": 1, "tasks": [[1.0]]}\n{"update": 2, "tas')
    np.testing.assert_array_equal(last_update_tasks(tmp_path), [[1.0]])  # the final line was cut short by a kill


# -------------------------------------------------------------------------- end to end
def _experiment(out: Path, *args: str) -> subprocess.CompletedProcess:
    command = [
        sys.executable,
        "-m",
        "agents_torchrl.experiment",
        "--domain",
        "multiroom",
        "--budget",
        "tiny",
        "--out",
        str(out),
        "--set",
        "eval_episodes=2",
        "--set",
        "eval_envs=2",
        "--set",
        'env_kwargs={"max_steps": 16}',
        *args,
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)


def test_tiny_experiment_runs_in_parallel_resumes_and_skips(tmp_path):
    out = tmp_path / "exp"
    first = _experiment(out, "--methods", "dr,nc", "--frames", "128", "--jobs", "2")
    assert first.returncode == 0, first.stdout + first.stderr
    assert "budget tiny: f_max = 128 frames" in first.stdout and "1 seed(s) per method (paper 10)" in first.stdout
    for method in ("dr", "nc"):
        result = json.loads((out / method / "seed0" / "result.json").read_text())
        assert (result["updates"], result["frames"]) == (1, 128)
    assert "| dr | " in first.stdout and "| nc | " in first.stdout
    table = (out / "table.md").read_text()
    assert "| dr | 0.000 (1) | 0.001 ± 0.000 |" in table  # 1 update, unsolved
    summary = json.loads((out / "summary.json").read_text())
    assert summary["methods"]["nc"]["frames"]["max"] == 128
    assert "nc (4.00)" in table  # Target only plays θ_t = 4 rooms
    assert (out / "plots" / "returns_vs_updates.png").is_file()

    # a larger f_max resumes the unfinished run from its checkpoint
    second = _experiment(out, "--methods", "dr", "--frames", "256", "--no-plots")
    assert second.returncode == 0, second.stdout + second.stderr
    assert "(resuming)" in second.stdout
    result = json.loads((out / "dr" / "seed0" / "result.json").read_text())
    assert (result["updates"], result["frames"]) == (2, 256)

    # finished runs are skipped: nothing is trained again
    third = _experiment(out, "--methods", "dr,nc", "--frames", "128", "--no-plots")
    assert third.returncode == 0, third.stdout + third.stderr
    assert third.stdout.count("skip ") == 2 and "start " not in third.stdout


def test_a_directory_with_files_no_trainer_wrote_is_refused_and_left_alone(tmp_path):
    (run,) = plan_runs(MULTIROOM, ["nc"], [0], tmp_path, 1024, {})
    run.out.mkdir(parents=True)
    (run.out / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"holds files that no curate-train run wrote \(notes.txt\); it is left"):
        run_status(run)
    assert (run.out / "notes.txt").read_text() == "mine"
    (run.out / "notes.txt").unlink()
    (run.out / "metrics.csv").write_text("update\n")  # a trainer killed before its first checkpoint
    assert run_status(run) == "new"


def test_a_signal_stops_the_queue_and_reaches_the_running_trainer(tmp_path):
    """SIGTERM to curate-experiment reaches its running trainer (no orphan), and no queued run
    starts after it."""
    import signal
    import threading
    import time

    from agents_torchrl.experiment import _Runs, _child_environment, run_all

    settings = {
        "ppo.num_envs": 4,
        "ppo.rollout_length": 32,
        "eval_episodes": 2,
        "eval_envs": 2,
        "env_kwargs": {"max_steps": 16},
        "checkpoint_every": 1,
    }
    first, second = plan_runs(MULTIROOM, ["dr", "nc"], [0], tmp_path, 128 * 10_000, settings)
    messages: list[str] = []
    runner = _Runs(_child_environment(1), messages.append)
    outcome: list = []
    worker = threading.Thread(target=lambda: outcome.extend(run_all([first, second], 1, messages.append, runner)))
    worker.start()
    deadline = time.monotonic() + 120
    while not runner._children and time.monotonic() < deadline:  # the first trainer has started
        time.sleep(0.05)
    (child,) = list(runner._children)
    runner.interrupt(signal.SIGTERM)
    worker.join(timeout=300)
    assert not worker.is_alive()
    assert child.poll() is not None  # no orphan: the trainer ended with the experiment
    assert runner.not_started == [second] and not second.out.exists()
    assert runner.stopped == [first] and any(m.startswith("stop   dr seed 0") for m in messages)


def test_each_method_runs_with_the_papers_settings_for_its_domain_and_the_output_says_them(tmp_path, capsys):
    """App. C: IC's Δ_θ is 1 on every axis; Sec. 5.2: IC on the Procgen suite and Sec. 5.3: CURATE
    on BipedalWalker sample 25 % of their episodes off-curriculum; the plan printed names them."""
    from agents_torchrl.experiment import DOMAINS, method_settings
    from curriculum_envs.teachers import make_teacher

    leaper = method_settings(DOMAINS["leaper"], ["ic", "curate"])
    assert leaper["ic"]["increment"] == 1.0 and leaper["ic"]["off_curriculum"] == 0.25
    assert leaper["curate"].get("off_curriculum", 0.0) == 0.0
    bipedal = method_settings(DOMAINS["bipedal"], ["curate"])
    assert bipedal["curate"]["off_curriculum"] == 0.25
    multiroom = method_settings(DOMAINS["multiroom"], ["ic"])
    assert multiroom["ic"].get("off_curriculum", 0.0) == 0.0
    # Δ_θ = 1 whatever step the space declares: BipedalWalker's axes step by 0.2-0.4
    space = gym.make("ParametricBipedalWalker-v0").unwrapped.metadata["task_space"]
    ic = make_teacher("ic", space, increment=1.0)
    assert np.all(np.abs(np.diff(ic.stages, axis=0)).max(axis=1) <= 1.0 + 1e-9)
    assert len(ic.stages) < len(make_teacher("ic", space).stages)

    out = tmp_path / "plan"
    assert (
        main(["--domain", "leaper", "--budget", "tiny", "--methods", "ic", "--no-run", "--no-plots", "--out", str(out)])
        == 0
    )
    printed = capsys.readouterr().out
    assert "ic (incremental): window_frames=32768, off_curriculum=0.25, increment=1.0" in printed
