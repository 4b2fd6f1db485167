"""The scripts in examples/ run as users run them: in a subprocess, briefly, and exit 0."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"


def run_example(name: str, *args: str) -> list[str]:
    result = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert result.returncode == 0, f"{name} failed:\n{result.stdout[-2000:]}\n{result.stderr[-4000:]}"
    return result.stdout.splitlines()


def teacher_state(lines: list[str]) -> dict:
    """The JSON of the last ``teacher: {...}`` line."""
    line = [line for line in lines if line.startswith("teacher:")][-1]
    return json.loads(line.split(":", 1)[1])


def test_cleanrl_example_needs_nothing_of_ours_beyond_the_env_id():
    source = (EXAMPLES / "cleanrl_ppo_multiroom.py").read_text()
    imported = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            imported |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            imported.add((node.module or "").split(".")[0])
    assert imported == {"__future__", "argparse", "json", "random", "time", "gymnasium", "numpy", "torch"}
    assert '"curriculum_envs:CurriculumMultiRoom-v0"' in source  # gymnasium imports the package itself


def test_cleanrl_example_trains_briefly():
    lines = run_example(
        "cleanrl_ppo_multiroom.py", "--total-timesteps", "1024", "--num-envs", "4", "--num-steps", "128"
    )
    iterations = [line for line in lines if line.startswith("iteration=")]
    assert len(iterations) == 2 and "step=1024" in iterations[-1]  # 256 steps per sub-env: ≥ 3 episodes each
    episodes = int(iterations[-1].split("episodes=")[1].split()[0])
    state = teacher_state(lines)
    assert state["teacher"] == "curate" and state["episodes"] == episodes > 0


def test_sb3_example_trains_briefly():
    pytest.importorskip("stable_baselines3")
    lines = run_example("sb3_ppo_multiroom.py", "--total-timesteps", "512", "--num-envs", "4", "--n-steps", "128")
    summary = next(line for line in lines if line.startswith("sb3 episodes="))
    seen_by_sb3, seen_by_teacher = (int(part.split("=")[1]) for part in summary.split() if "=" in part)
    assert seen_by_sb3 == seen_by_teacher > 0
    assert teacher_state(lines)["episodes"] == seen_by_teacher
