"""Tests of ``curate-plot`` (agents_torchrl.plots) on synthetic but realistic run directories.

The run directories are written by :func:`write_run` below in the trainer's fixed format, so
the tests need no trained model; the numbers are chosen so means and spreads can be checked
against values computed by hand.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from agents_torchrl import plots
from curriculum_envs.spaces import Axis, TaskSpace

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

SPACE_1D = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, name="MultiRoom")
SPACE_2D = TaskSpace(
    [Axis("size", 1, 5, kind="int"), Axis("speed", 0.0, 1.0, kind="float", step=0.1)],
    target=(5, 1.0),
    solved_threshold=0.5,
    name="toy2d",
)


def write_run(
    root: Path,
    name: str,
    *,
    teacher: str,
    seed: int,
    space: TaskSpace,
    train: Sequence[float],
    target: Sequence[float],
    frames_per_update: int = 100,
    tasks: Callable[[int], list[list[float]]] | None = None,
    means: Callable[[int], list[float]] | None = None,
    with_result: bool = True,
) -> Path:
    """Write runs/NAME exactly as the trainer does: config, metrics, curriculum, result.

    ``tasks(u)`` gives the tasks sampled in update ``u`` (default: the easiest task three times);
    ``means(u)`` the teacher's curriculum mean (default: the mean of those tasks).
    """
    run = root / name
    run.mkdir(parents=True)
    n = len(train)
    tasks = tasks or (lambda u: [list(space.easiest)] * 3)
    means = means or (lambda u: np.mean(np.asarray(tasks(u), dtype=float), axis=0).tolist())
    config = {
        "env": "Toy-v0",
        "teacher": teacher,
        "preset": "test",
        "seed": seed,
        "frames": frames_per_update * n,
        "task_space": space.to_dict(),
        "lr": 2.5e-4,
    }
    (run / "config.json").write_text(json.dumps(config))
    with (run / "metrics.csv").open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["update", "frames", "train_return", "target_return", "fps", "curriculum_mean", "curriculum_std"]
        )
        for u in range(1, n + 1):
            writer.writerow(
                [
                    u,
                    u * frames_per_update,
                    train[u - 1],
                    target[u - 1],
                    1000.0,
                    json.dumps(means(u)),
                    json.dumps([0.5] * space.dim),
                ]
            )
    with (run / "curriculum.jsonl").open("w") as handle:
        for u in range(1, n + 1):
            record = {
                "update": u,
                "frames": u * frames_per_update,
                "tasks": tasks(u),
                "mean": means(u),
                "std": [0.5] * space.dim,
            }
            handle.write(json.dumps(record) + "\n")
    if with_result:
        solved = bool(max(target) >= (space.solved_threshold or 1.0))
        result = {
            "solved": solved,
            "updates_to_solve": n if solved else None,
            "frames_to_solve": n * frames_per_update if solved else None,
            "updates": n,
            "frames": n * frames_per_update,
            "target_return": float(target[-1]),
            "env": "Toy-v0",
            "teacher": teacher,
            "seed": seed,
        }
        (run / "result.json").write_text(json.dumps(result))
    (run / "checkpoint").mkdir()
    return run


def rooms_tasks(u: int) -> list[list[float]]:
    """An easiest-to-hardest 1-D curriculum: 4 episodes per update, drifting from 1 to 4 rooms."""
    level = min(4, 1 + (u - 1) // 5)
    return [[level], [level], [max(1, level - 1)], [level]]


@pytest.fixture
def runs_1d(tmp_path: Path) -> list[Path]:
    """2 teachers × 2 seeds on the 1-D space; curate seed 1 solves early (8 updates, not 12)."""
    u = np.arange(1, 13)
    return [
        write_run(
            tmp_path / "runs",
            "curate-s0",
            teacher="curate",
            seed=0,
            space=SPACE_1D,
            train=list(0.05 * u),
            target=list(0.05 * u),
            tasks=rooms_tasks,
        ),
        write_run(
            tmp_path / "runs",
            "curate-s1",
            teacher="curate",
            seed=1,
            space=SPACE_1D,
            train=list(0.05 * u[:8] + 0.1),
            target=list(0.1 * u[:8]),
            tasks=rooms_tasks,
        ),
        write_run(
            tmp_path / "runs",
            "dr-s0",
            teacher="domain_randomization",
            seed=0,
            space=SPACE_1D,
            train=[0.2] * 12,
            target=[0.0] * 12,
            frames_per_update=200,
            tasks=lambda u: [[1], [2], [3], [4]],
        ),
        write_run(
            tmp_path / "runs",
            "dr-s1",
            teacher="domain_randomization",
            seed=1,
            space=SPACE_1D,
            train=[0.4] * 12,
            target=[0.1] * 12,
            frames_per_update=200,
            tasks=lambda u: [[1], [2], [3], [4]],
        ),
    ]


def assert_png(path: Path) -> None:
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_SIGNATURE, path
    assert path.stat().st_size > 5_000, f"{path} is suspiciously small"
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
    assert image[..., :3].std() > 0.01, f"{path} looks blank"


# ----------------------------------------------------------------------------- reading
def test_load_run_reads_every_file(runs_1d: list[Path]) -> None:
    run = plots.load_run(runs_1d[1])
    assert run.teacher == "curate" and run.lookup("seed") == 1
    np.testing.assert_array_equal(run.metrics["update"], np.arange(1, 9))
    assert run.metrics["curriculum_mean"].shape == (8, 1)
    assert len(run.curriculum) == 8 and run.curriculum[0]["update"] == 1
    assert run.space == SPACE_1D


def test_missing_run_dir_names_the_path(tmp_path: Path) -> None:
    missing = tmp_path / "runs" / "nope"
    with pytest.raises(plots.RunDirectoryError, match="nope.*does not exist"):
        plots.load_run(missing)


def test_empty_run_dir_names_the_expected_file(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match=r"empty: expected config\.json"):
        plots.load_run(empty)
    (empty / "config.json").write_text(json.dumps({"teacher": "curate", "task_space": SPACE_1D.to_dict()}))
    with pytest.raises(plots.RunDirectoryError, match=r"expected metrics\.csv"):
        plots.load_run(empty)


def test_metrics_without_rows_or_columns_is_reported(tmp_path: Path) -> None:
    run = write_run(tmp_path, "r", teacher="curate", seed=0, space=SPACE_1D, train=[0.1], target=[0.1])
    (run / "metrics.csv").write_text("update,frames,train_return,target_return\n")
    with pytest.raises(plots.RunFormatError, match="metrics.csv: has a header but no rows"):
        plots.load_run(run)
    (run / "metrics.csv").write_text("update,frames\n1,100\n")
    with pytest.raises(plots.RunFormatError, match=r"missing column\(s\) \['train_return', 'target_return'\]"):
        plots.load_run(run)


def test_main_reports_missing_file_and_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "runs" / "empty"
    empty.mkdir(parents=True)
    assert plots.main([str(empty)]) == 1
    err = capsys.readouterr().err
    assert "curate-plot: error:" in err and str(empty) in err and "config.json" in err


@pytest.mark.parametrize("name", ["config.json", "metrics.csv", "curriculum.jsonl"])
def test_main_reports_a_binary_run_file_by_name(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str) -> None:
    run = write_run(tmp_path, "r", teacher="dr", seed=0, space=SPACE_1D, train=[0.1], target=[0.1])
    (run / name).write_bytes(b"\xfe\x00\xff\x00binary")
    assert plots.main([str(run)]) == 1
    err = capsys.readouterr().err.strip()
    assert (
        err
        == f"curate-plot: error: {run / name}: not valid UTF-8 text (byte offset 0); is it a file the trainer wrote?"
    )


def test_teacher_falls_back_to_config_without_result(tmp_path: Path) -> None:
    run = write_run(
        tmp_path, "r", teacher="incremental", seed=3, space=SPACE_1D, train=[0.1], target=[0.1], with_result=False
    )
    loaded = plots.load_run(run)
    assert loaded.result is None and plots.run_label(loaded) == "incremental"
    assert plots.run_label(loaded, ("teacher", "seed")) == "teacher=incremental, seed=3"


# ------------------------------------------------------------------------- aggregation
def test_grouping_by_teacher_and_minmax_band(runs_1d: list[Path]) -> None:
    runs = [plots.load_run(p) for p in runs_1d]
    series = plots.series_by_method(runs, "target_return", "updates")
    assert sorted(series) == ["curate", "domain_randomization"]
    curate = series["curate"]
    assert curate.runs == ("curate-s0", "curate-s1")
    np.testing.assert_array_equal(curate.x, np.arange(1, 13))
    # updates 1-8: seeds give 0.05u and 0.1u; updates 9-12: only seed 0 (seed 1 solved and stopped)
    u = np.arange(1, 9)
    np.testing.assert_allclose(curate.mean[:8], 0.075 * u)
    np.testing.assert_allclose(curate.low[:8], 0.05 * u)
    np.testing.assert_allclose(curate.high[:8], 0.1 * u)
    np.testing.assert_allclose(curate.mean[8:], 0.05 * np.arange(9, 13))
    np.testing.assert_array_equal(curate.count, [2] * 8 + [1] * 4)
    dr = series["domain_randomization"]
    np.testing.assert_allclose(dr.mean, 0.05)
    np.testing.assert_allclose(dr.low, 0.0)
    np.testing.assert_allclose(dr.high, 0.1)


def test_std_band(runs_1d: list[Path]) -> None:
    runs = [plots.load_run(p) for p in runs_1d]
    dr = plots.series_by_method(runs, "train_return", "updates", spread="std")["domain_randomization"]
    np.testing.assert_allclose(dr.mean, 0.3)
    np.testing.assert_allclose(dr.low, 0.2)  # population std of {0.2, 0.4} is 0.1
    np.testing.assert_allclose(dr.high, 0.4)
    curate = plots.series_by_method(runs, "train_return", "updates", spread="std")["curate"]
    np.testing.assert_allclose(curate.high[:8] - curate.mean[:8], 0.05)  # seeds differ by 0.1
    np.testing.assert_allclose(curate.high[8:], curate.mean[8:])  # one seed: no spread


def test_frames_are_interpolated_onto_a_common_grid(runs_1d: list[Path]) -> None:
    runs = [plots.load_run(p) for p in runs_1d]
    grid = np.array([50.0, 150.0, 800.0, 1000.0, 1300.0])
    curate = plots.series_by_method(runs, "target_return", "frames", grid=grid)["curate"]
    # seed 0: frames 100u → 0.05u, i.e. 0.0005 per frame on [100, 1200]
    # seed 1: frames 100u → 0.1u on [100, 800]
    assert np.isnan(curate.mean[0]) and curate.count[0] == 0  # before both runs: no extrapolation
    np.testing.assert_allclose(curate.mean[1], (0.075 + 0.15) / 2)
    np.testing.assert_allclose([curate.low[1], curate.high[1]], [0.075, 0.15])
    np.testing.assert_allclose(curate.mean[2], (0.4 + 0.8) / 2)
    np.testing.assert_allclose(curate.mean[3], 0.5)  # past seed 1's last frame: seed 0 alone
    assert curate.count.tolist() == [0, 2, 2, 1, 0]
    default = plots.series_by_method(runs, "target_return", "frames", num_points=50)
    assert default["domain_randomization"].x[-1] == 2400 and default["curate"].x.size == 50


# -------------------------------------------------------------------------- curriculum
def test_curriculum_history_fractions_and_block_average(runs_1d: list[Path]) -> None:
    run = plots.load_run(runs_1d[0])
    history = plots.curriculum_history(run, window=5)
    np.testing.assert_array_equal(history.values, [1, 2, 3, 4])
    assert history.fractions.shape == (3, 4)  # 12 updates in blocks of 5, 5, 2
    # updates 1-5: all four episodes in 1 room; 6-10: 3 × 2 rooms, 1 × 1 room; 11-12: 3 × 3, 1 × 2
    np.testing.assert_allclose(history.fractions[0], [1, 0, 0, 0])
    np.testing.assert_allclose(history.fractions[1], [0.25, 0.75, 0, 0])
    np.testing.assert_allclose(history.fractions[2], [0, 0.25, 0.75, 0])
    np.testing.assert_allclose(history.updates, [3, 8, 11.5])
    np.testing.assert_allclose(history.update_edges, [0.5, 5.5, 10.5, 12.5])
    np.testing.assert_allclose(history.mean, [1.0, 1.75, 2.75])
    mixed = plots.curriculum_history(run, window=10)
    np.testing.assert_allclose(mixed.fractions[0], [0.5 + 0.5 * 0.25, 0.5 * 0.75, 0, 0])
    np.testing.assert_allclose(mixed.fractions.sum(axis=1), 1.0)


def test_mean_path_starts_at_theta_i(tmp_path: Path) -> None:
    run = plots.load_run(
        write_run(
            tmp_path,
            "r2",
            teacher="curate",
            seed=0,
            space=SPACE_2D,
            train=[0.1] * 4,
            target=[0.1] * 4,
            tasks=lambda u: [[u, 0.2 * u], [u, 0.2 * u]],
            means=lambda u: [u + 0.5, 0.1 * u],
        )
    )
    track = plots.mean_path(run, window=2)
    np.testing.assert_allclose(track.theta_i, [1.5, 0.1])
    np.testing.assert_allclose(track.theta_t, [5, 1.0])
    np.testing.assert_allclose(track.path, [[2.0, 0.15], [4.0, 0.35]])
    np.testing.assert_allclose(track.updates, [1.5, 3.5])


# ------------------------------------------------------------------------------ figures
def test_main_single_run_writes_into_run_plots(runs_1d: list[Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert plots.main([str(runs_1d[0])]) == 0
    out = runs_1d[0] / "plots"
    printed = [Path(line) for line in capsys.readouterr().out.split()]
    expected = {out / "returns_vs_updates.png", out / "returns_vs_frames.png", out / "curriculum.png"}
    assert set(printed) == expected
    for path in printed:
        assert_png(path)


def test_main_several_runs_default_to_cwd_plots(
    runs_1d: list[Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert plots.main([str(p) for p in runs_1d] + ["--window", "3", "--spread", "std"]) == 0
    printed = [Path(line) for line in capsys.readouterr().out.split()]
    names = sorted(p.name for p in printed)
    assert names == sorted(
        ["returns_vs_updates.png", "returns_vs_frames.png"] + [f"{p.name}_curriculum.png" for p in runs_1d]
    )
    for path in printed:
        assert (work / path).resolve().parent == (work / "plots").resolve()
        assert_png(work / path)


def test_main_2d_runs_write_heat_map_and_axis_histories(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(0)

    def drifting(u: int) -> list[list[float]]:
        centre = np.array([1 + 4 * u / 30, u / 30])
        samples = centre + rng.normal(0, [0.7, 0.1], size=(16, 2))
        return SPACE_2D.discretize(samples).tolist()

    roots = []
    for teacher in ("curate", "domain_randomization"):
        for seed in (0, 1):
            target = list(np.linspace(0, 0.6 if teacher == "curate" else 0.2, 30) + 0.01 * seed)
            roots.append(
                write_run(
                    tmp_path / "runs",
                    f"{teacher}-{seed}",
                    teacher=teacher,
                    seed=seed,
                    space=SPACE_2D,
                    train=target,
                    target=target,
                    tasks=drifting,
                )
            )
    out = tmp_path / "figs"
    assert plots.main([str(p) for p in roots] + ["--out", str(out)]) == 0
    printed = [Path(line) for line in capsys.readouterr().out.split()]
    assert len(printed) == 2 + 2 * len(roots)
    assert {p.name for p in printed} >= {"curate-0_curriculum.png", "curate-0_curriculum_axes.png"}
    for path in printed:
        assert path.parent == out
        assert_png(path)
    series = plots.series_by_method([plots.load_run(p) for p in roots], "target_return")
    assert set(series) == {"curate", "domain_randomization"}
    np.testing.assert_allclose(series["curate"].mean[-1], 0.605)


def test_run_without_curriculum_still_gets_learning_curves(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = write_run(tmp_path, "r", teacher="target", seed=0, space=SPACE_1D, train=[0.0, 0.1], target=[0.0, 0.1])
    (run / "curriculum.jsonl").unlink()
    assert plots.main([str(run)]) == 0
    captured = capsys.readouterr()
    assert "curriculum.jsonl" in captured.err and "skipping" in captured.err
    assert {Path(p).name for p in captured.out.split()} == {"returns_vs_updates.png", "returns_vs_frames.png"}


# ------------------------------------------------------------------------- bad input
def test_text_in_a_numeric_column_names_row_column_and_value(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = write_run(tmp_path, "p", teacher="dr", seed=0, space=SPACE_1D, train=[0.1, 0.2, 0.3, 0.4], target=[0.1] * 4)
    metrics = run / "metrics.csv"
    rows = list(csv.reader(metrics.open(newline="")))
    rows[3][rows[0].index("train_return")] = "abc"  # data row 3
    with metrics.open("w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    assert plots.main([str(run), "--out", str(tmp_path / "plots")]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f"curate-plot: error: {metrics}: row 3 (line 4), column 'train_return': 'abc' is not a number"
    rows[0].append("note")  # a text column nothing plots is still dropped without complaint
    for row in rows[1:]:
        row.append("free text")
    rows[3][rows[0].index("train_return")] = "0.3"
    with metrics.open("w", newline="") as handle:
        csv.writer(handle).writerows(rows)
    assert "note" not in plots.read_metrics(metrics)


def test_unknown_group_by_key_is_refused_with_the_choices(
    runs_1d: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert plots.main([*map(str, runs_1d), "--group-by", "teacher,bogus", "--out", str(tmp_path / "plots")]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err.startswith(
            "curate-plot: error: --group-by 'bogus': no run's config.json or result.json has that key; choices: "
        )
        and "\n" not in err
    )
    choices = err.split("choices: ", 1)[1].split(", ")
    assert {"teacher", "seed", "env", "solved"} <= set(choices) and "bogus" not in choices
    assert not (tmp_path / "plots").exists()  # refused before drawing anything
    assert plots.main([*map(str, runs_1d), "--group-by", "teacher,seed", "--out", str(tmp_path / "plots")]) == 0
