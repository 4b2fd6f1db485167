"""benchmarks/procgen_levels.py runs end to end on a small configuration (the figures
themselves are the benchmark's job, not a test's), and its replay retraces the curriculum."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

pytest.importorskip("procgen")

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "procgen_levels.py"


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
