"""Tests of ``curate-eval`` (agents_torchrl.evaluate).

The grid, parsing, table and figure functions are pure and are tested without a model; the
end-to-end test trains a checkpoint for a couple of PPO updates with the trainer's own code.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from agents_torchrl import evaluate
from agents_torchrl.evaluate import TaskResult, parse_tasks, plot_results, task_grid, write_table
from curriculum_envs.errors import InvalidTaskError
from curriculum_envs.spaces import Axis, TaskSpace

ROOMS = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, name="MultiRoom")
PLANE = TaskSpace([Axis("x", 0, 3, kind="int"), Axis("y", 0, 3, kind="int")], solved_threshold=0.5, name="plane")
MIXED = TaskSpace([Axis("size", 1, 3, kind="int"), Axis("speed", 0.0, 1.0), Axis("fixed", 2.0, 2.0)])
CUBE = TaskSpace([Axis(name, 0.0, 1.0) for name in "abc"])


def assert_png(path: Path) -> None:
    assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 5_000
    image = matplotlib.image.imread(path)
    assert image.shape[0] > 200 and image[..., :3].std() > 0.01


# --------------------------------------------------------------------------------- grid
def test_task_grid_integer_axis_uses_every_value() -> None:
    np.testing.assert_array_equal(task_grid(ROOMS, 2), [[1], [2], [3], [4]])


def test_task_grid_mixed_axes_golden() -> None:
    grid = task_grid(MIXED, 3)
    assert grid.shape == (9, 3)
    expected = [[s, v, 2.0] for s in (1, 2, 3) for v in (0.0, 0.5, 1.0)]  # first axis slowest
    np.testing.assert_allclose(grid, expected)
    assert all(MIXED.contains(task) for task in grid)


def test_task_grid_2d_and_errors() -> None:
    grid = task_grid(PLANE)
    assert grid.shape == (16, 2)
    np.testing.assert_array_equal(grid[:5], [[0, 0], [0, 1], [0, 2], [0, 3], [1, 0]])
    with pytest.raises(ValueError, match="at least 2 to span continuous axis 'speed'"):
        task_grid(MIXED, 1)
    with pytest.raises(ValueError, match="integer"):
        task_grid(CUBE, 2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="grid over .* has 1000000 tasks"):
        task_grid(CUBE, 100)


# -------------------------------------------------------------------------------- parse
def test_parse_tasks_golden() -> None:
    np.testing.assert_array_equal(parse_tasks("1;2;4", ROOMS), [[1], [2], [4]])
    np.testing.assert_array_equal(parse_tasks(" 0,0 ; 3, 3 ;", PLANE), [[0, 0], [3, 3]])
    np.testing.assert_array_equal(parse_tasks("target;easiest", PLANE), [[3, 3], [0, 0]])
    assert parse_tasks("2", ROOMS).shape == (1, 1)
    assert evaluate.resolve_tasks("grid", ROOMS).shape == (4, 1)
    assert evaluate.resolve_tasks("3", ROOMS).tolist() == [[3.0]]


@pytest.mark.parametrize(
    ("text", "space", "message"),
    [
        ("", ROOMS, "no tasks in ''"),
        ("1;;2", ROOMS, "task 2 in '1;;2' is empty"),
        ("1;two", ROOMS, "task 2 \\('two'\\).*'two' is not a number"),
        ("1,2,4", ROOMS, "has 3 value\\(s\\); this space has 1 axes \\['rooms'\\].*separate tasks with ';'"),
        ("0,0;3", PLANE, "task 2 \\('3'\\).*has 1 value"),
        ("5", ROOMS, "axis 'rooms' got 5, outside its bounds \\[1, 4\\]"),
        ("0", ROOMS, "outside its bounds"),
        ("2.5", ROOMS, "integer axis"),
        ("0,-1", PLANE, "axis 'y' got -1"),
        ("nan", ROOMS, "finite"),
    ],
)
def test_parse_tasks_errors(text: str, space: TaskSpace, message: str) -> None:
    with pytest.raises(InvalidTaskError, match=message):
        parse_tasks(text, space)


# -------------------------------------------------------------------------------- table
def _results() -> list[TaskResult]:
    return [
        TaskResult({"rooms": 1}, (1.0, 0.5), solved_threshold=0.7),
        TaskResult({"rooms": 2}, (0.25, 0.75, 0.5), solved_threshold=0.7),
        TaskResult({"rooms": 4}, (0.0,), solved_threshold=0.7),
    ]


def test_task_result_statistics() -> None:
    first, second, third = _results()
    assert (first.mean, first.std, first.min, first.max, first.episodes) == (0.75, 0.25, 0.5, 1.0, 2)
    assert first.solved is True and second.solved is False and third.solved is False
    assert TaskResult({"rooms": 1}, (1.0,)).solved is None


def test_write_table_round_trips(tmp_path: Path) -> None:
    path = write_table(_results(), tmp_path / "eval" / "eval.csv")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["rooms", "episodes", "mean_return", "std_return", "min_return", "max_return", "solved"]
    assert rows[0]["rooms"] == "1" and rows[0]["mean_return"] == "0.75" and rows[0]["solved"] == "true"
    assert float(rows[1]["mean_return"]) == pytest.approx(0.5)
    assert float(rows[1]["std_return"]) == pytest.approx(np.std([0.25, 0.75, 0.5]))
    assert rows[2]["episodes"] == "1" and rows[2]["solved"] == "false"
    text = evaluate.format_table(_results())
    lines = text.splitlines()
    assert len(lines) == 5 and lines[0].split()[0] == "rooms" and "0.75" in lines[2]
    with pytest.raises(ValueError, match="no results"):
        write_table([], tmp_path / "empty.csv")


# --------------------------------------------------------------------------------- plot
def test_plot_results_1d_bar_chart(tmp_path: Path) -> None:
    tasks = task_grid(ROOMS)
    path = plot_results(ROOMS, tasks, [[1.0, 0.8], [0.6, 0.7], [0.2, 0.1], [0.0, 0.0]], tmp_path / "bars.png")
    assert path == tmp_path / "bars.png"
    assert_png(path)
    assert_png(plot_results(ROOMS, tasks, np.array([0.9, 0.6, 0.2, 0.0]), tmp_path / "means.png"))


def test_plot_results_2d_heat_map_and_partial_grid(tmp_path: Path) -> None:
    tasks = task_grid(PLANE)
    returns = 1.0 - tasks.sum(axis=1) / 6.0
    assert_png(plot_results(PLANE, tasks, returns, tmp_path / "heat.png"))
    partial = parse_tasks("0,0;3,3;1,2", PLANE)
    assert_png(plot_results(PLANE, partial, [[1.0], [0.0], [0.5, 0.4]], tmp_path / "partial.png"))


def test_plot_results_more_than_2d_is_table_only(tmp_path: Path) -> None:
    assert plot_results(CUBE, task_grid(CUBE, 2), np.zeros(8), tmp_path / "cube.png") is None
    assert not (tmp_path / "cube.png").exists()
    with pytest.raises(ValueError, match="4 tasks but 3 returns"):
        plot_results(ROOMS, task_grid(ROOMS), [0.0, 0.0, 0.0], tmp_path / "x.png")


# ---------------------------------------------------------------------------------- CLI
def test_main_reports_missing_run_dir(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert evaluate.main([str(tmp_path / "runs" / "missing")]) == 1
    err = capsys.readouterr().err
    assert "curate-eval: error:" in err and "missing" in err and "config.json" in err


def test_main_reports_bad_tasks_before_loading_a_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"env": "Toy-v0", "teacher": "curate", "task_space": ROOMS.to_dict()}))
    assert evaluate.main([str(run), "--tasks", "1;9"]) == 1
    assert "outside its bounds" in capsys.readouterr().err


@pytest.mark.parametrize(
    "device, message",
    [
        ("bogus", "device 'bogus' is not a torch device: expected e.g. 'cpu'"),
        ("cpu:x", "device 'cpu:x' is not a torch device"),
    ],
)
def test_main_reports_a_bad_device_before_loading_a_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], device: str, message: str
) -> None:
    pytest.importorskip("torch")
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"env": "Toy-v0", "teacher": "curate", "task_space": ROOMS.to_dict()}))
    assert evaluate.main([str(run), "--tasks", "1", "--device", device]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("curate-eval: error: ") and message in err and "Traceback" not in err and "\n" not in err, err


# ------------------------------------------------------------------- end to end (trained)
@pytest.fixture(scope="module")
def trained_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real run directory: the trainer's own code, 1 PPO update of 64 frames on MultiRoom.

    Tiny on purpose (2 envs, 32-step rollouts, 12-step episodes): the test checks that a
    checkpoint is reloaded and played, not that the agent learned anything.
    """
    trainer = pytest.importorskip(
        "agents_torchrl.trainer", reason="the reference learner (torch/torchrl) is not installed"
    )
    from agents_torchrl.config import TrainConfig

    out = tmp_path_factory.mktemp("runs") / "tiny"
    config = TrainConfig.from_dict(
        {
            "env": "CurriculumMultiRoom-v0",
            "teacher": "domain_randomization",
            "seed": 0,
            "frames": 64,
            "out": str(out),
            "max_updates": 1,
            "eval_episodes": 2,
            "eval_envs": 2,
            "progress": False,
            "logger": "none",
            "env_kwargs": {"max_steps": 12},
            "ppo": {"num_envs": 2, "rollout_length": 32, "minibatches": 1, "epochs": 1},
        }
    )
    trainer.train(config)
    assert (out / "checkpoint" / "model.pt").is_file()
    return out


def test_main_evaluates_a_trained_checkpoint(trained_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert evaluate.main([str(trained_run), "--tasks", "1;2", "--episodes", "2", "--envs", "2"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0].split()[:3] == ["rooms", "episodes", "mean_return"]
    with (trained_run / "eval" / "eval.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["rooms"] for row in rows] == ["1", "2"] and {row["episodes"] for row in rows} == {"2"}
    assert all(0.0 <= float(row["mean_return"]) <= 1.0 for row in rows)
    assert str(trained_run / "eval" / "eval.png") in out
    assert_png(trained_run / "eval" / "eval.png")


def test_evaluate_run_is_reproducible_and_validates(trained_run: Path) -> None:
    tasks = np.array([[1.0], [1.0]])
    first = evaluate.evaluate_run(trained_run, tasks, episodes=2, device="cpu", seed=7, num_envs=2)
    again = evaluate.evaluate_run(trained_run, tasks, episodes=2, device="cpu", seed=7, num_envs=2)
    assert first == again
    assert [r.task for r in first] == [{"rooms": 1}, {"rooms": 1}] and first[0].solved_threshold == 0.7
    with pytest.raises(InvalidTaskError, match="outside its bounds"):
        evaluate.evaluate_run(trained_run, np.array([[7.0]]), episodes=1)


def test_main_reports_a_corrupt_checkpoint(
    trained_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(trained_run, broken)
    (broken / "checkpoint" / "model.pt").write_bytes(b"not a model")
    assert evaluate.main([str(broken), "--tasks", "1", "--episodes", "1"]) == 1
    err = capsys.readouterr().err
    assert "curate-eval: error:" in err and "model.pt" in err


def test_curate_plot_reads_the_trainers_run_directory(trained_run: Path, tmp_path: Path) -> None:
    """The plots and the trainer agree on the run-directory format (a real one, not a fake)."""
    from agents_torchrl import plots

    assert plots.main([str(trained_run), "--out", str(tmp_path / "plots")]) == 0
    for name in ("returns_vs_updates.png", "returns_vs_frames.png", "curriculum.png"):
        assert_png(tmp_path / "plots" / name)
    run = plots.load_run(trained_run)
    assert run.space is not None and run.space.names == ("rooms",)
    assert plots.run_label(run) == "domain_randomization"


def test_main_says_what_it_will_play_and_shows_progress(
    trained_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The workload is said before playing starts, and a bar counts the episodes played (a
    BipedalWalker grid printed nothing for minutes)."""
    assert (
        evaluate.main(
            [str(trained_run), "--tasks", "1;2;3", "--episodes", "2", "--envs", "2", "--out", str(tmp_path / "ev")]
        )
        == 0
    )
    err = capsys.readouterr().err
    first = err.strip().splitlines()[0]
    assert first == f"curate-eval: {trained_run}: 3 tasks × 2 episodes = 6 episodes", err
    assert "6/6" in err and "episode" in err.split(first, 1)[1]  # the bar reached every episode
    assert (
        evaluate.main(
            [str(trained_run), "--tasks", "1", "--episodes", "1", "--no-progress", "--out", str(tmp_path / "ev2")]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert err.strip() == f"curate-eval: {trained_run}: 1 task × 1 episode = 1 episodes"


def test_workload_line_names_the_step_limit() -> None:
    line = evaluate.workload_line(Path("runs/bip"), {"env": "CurriculumBipedalWalker-v0"}, 1152, 1)
    assert line == "curate-eval: runs/bip: 1152 tasks × 1 episode = 1152 episodes of up to 2000 steps each"
    capped = evaluate.workload_line(
        Path("r"), {"env": "CurriculumBipedalWalker-v0", "env_kwargs": {"max_episode_steps": 50}}, 2, 3
    )
    assert capped.endswith("2 tasks × 3 episodes = 6 episodes of up to 50 steps each")


@pytest.mark.parametrize("option", ["--points", "--episodes", "--envs"])
@pytest.mark.parametrize("value", ["0", "-2"])
def test_counts_below_one_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, value: str
) -> None:
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main([str(tmp_path / "run"), option, value])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == f"curate-eval: error: argument {option}: expected a positive integer (at least 1), got {int(value)}"


def test_play_reports_every_finished_episode(trained_run: Path) -> None:
    from agents_torchrl import checkpoint, envs, models

    state = checkpoint.load_checkpoint(trained_run)
    config = state["config"]
    spec_env = envs.to_torchrl(
        envs.make_vector_env("ParametricMultiRoom-v0", 1, teacher=None, env_kwargs=config["env_kwargs"])
    )
    try:
        agent = models.build_policy("multiroom", spec_env.observation_spec, spec_env.action_spec)
        evaluator = envs.PolicyEvaluator(
            "ParametricMultiRoom-v0",
            2,
            envs.unbatched_observation_spec(spec_env),
            seed=0,
            env_kwargs=config["env_kwargs"],
        ).bind(agent)
    finally:
        spec_env.close()
    finished: list[int] = []
    cut: list[int] = []
    try:
        evaluator.play(np.array([[1.0], [2.0], [3.0]]), on_episode_end=finished.append)
        evaluator.max_episode_steps = 1  # cut short after one step: those episodes are over too
        evaluator.play(np.array([[4.0], [4.0]]), on_episode_end=cut.append)
    finally:
        evaluator.close()
    assert sum(finished) == 3 and all(n >= 1 for n in finished)
    assert cut == [2]  # four rooms are not crossed in one step: both reported when the limit cut them
