"""benchmarks/procgen_levels.py runs end to end on a small configuration (the figures
themselves are the benchmark's job, not a test's), and its replay retraces the curriculum."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

pytest.importorskip("procgen")

SCRIPT = Path(__file__).resolve().parents[3] / "benchmarks" / "procgen_levels.py"


def _load():
    spec = importlib.util.spec_from_file_location("procgen_levels_benchmark", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("game", ["Leaper", "Maze"])
def test_vector_env_benchmark_runs_and_its_replay_retraces_the_curriculum(game):
    bench = _load()
    result = bench.time_vector_env(game, "easy", steps=300, num_envs=8, block=50)  # raises if the replay diverges
    assert result["steps"] == 300 and result["levels_loaded"] > 0
    for key in ("ratio", "layer_ratio", "levels_ratio"):
        assert math.isfinite(result[key]) and result[key] > 0
    assert math.isclose(result["ratio"], result["layer_ratio"] * result["levels_ratio"], rel_tol=1e-9)
    if game == "Leaper":
        assert result["built_ahead"] > 0.5


def test_level_start_benchmark_reports_every_figure(capsys):
    bench = _load()
    assert bench.main(["--games", "Maze", "--starts", "5", "--only-start"]) == 0
    row = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("Maze"))
    numbers = [float(v) for v in row.replace("|", " ").replace("×", " ").split()[1:]]
    median, p99 = numbers[0], numbers[1]
    assert 0 < median <= p99, row  # milliseconds of real level starts
    assert numbers[4] == 1.0, row  # Maze's predictor is exact: one seed jump per level start


def test_level_cost_benchmark_times_each_theta_level_beside_procgens_own():
    bench = _load()
    result = bench.time_level_cost("Maze", "easy", steps=20, num_envs=4, rounds=1)
    for label in ("default", "θ_e", "middle", "θ_t"):
        assert math.isfinite(result[f"{label}_ms"]) and result[f"{label}_ms"] > 0
        assert result[f"{label}_ends_per_step"] == 0, "a Maze agent that stands still never reaches the cheese"
    for label in ("θ_e", "middle", "θ_t"):
        assert math.isclose(result[f"{label}_vs_default"], result["default_ms"] / result[f"{label}_ms"], rel_tol=1e-9)


def test_goal_lines_name_what_misses_a_goal():
    bench = _load()
    starts = {"Leaper": {"wall_median": 0.8}, "Maze": {"wall_median": 1.2}, "BigFish": {"wall_median": 0.5}}
    vectors = {
        "Leaper": {"ratio": 0.93, "layer_ratio": 0.85, "levels_ratio": 1.09},
        "Maze": {"ratio": 0.72, "layer_ratio": 0.90, "levels_ratio": 0.80},
        "BigFish": {"ratio": 0.70, "layer_ratio": 0.70, "levels_ratio": 1.0},
    }
    leaper, maze, bigfish = bench.goal_lines(starts, vectors)
    assert leaper == "Leaper     level start 0.80 ms (met); vector env 0.93× (met)"
    assert maze == "Maze       level start 1.20 ms (missed); vector env 0.72× (missed: *levels* 0.80 < 0.9)"
    assert bigfish.endswith("vector env 0.70× (missed: *layer* 0.70 < 0.9)")
    assert bench.goal_lines({"Maze": {"wall_median": 0.4}}, {}) == ["Maze       level start 0.40 ms (met)"]
