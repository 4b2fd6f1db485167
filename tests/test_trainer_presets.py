"""Each preset's network and PPO settings on its real curriculum env: a tiny run of two PPO updates.

``multiroom`` runs in tests/test_trainer.py (CURATE, resume, CLI); here ``procgen`` on
``CurriculumLeaper-v0`` (the Procgen Curriculum Suite) and ``bipedal`` on
``CurriculumBipedalWalker-v0``. Only the batch is shrunk (2 envs × 32 steps), everything else is
the preset's: IMPALA-CNN / Gaussian MLPs, return normalization, entropy, value-loss type. Procgen's
target-task evaluation is switched off here: a random IMPALA policy plays ~300 steps per Leaper
episode, about a minute on a shared CPU (the evaluator itself is tested on MultiRoom).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

pytest.importorskip("torchrl")

from curriculum_envs.spaces import TaskSpace  # noqa: E402

from agents_torchrl.config import TrainConfig  # noqa: E402
from agents_torchrl.trainer import Trainer  # noqa: E402


def run_preset(tmp_path, env: str, **changes):
    config = dict(
        env=env, teacher="dr", seed=0, frames=10**9, max_updates=2, out=str(tmp_path / env),
        ppo={"num_envs": 2, "rollout_length": 32, "minibatches": 2, "epochs": 1},
        eval_episodes=1, eval_envs=1, progress=False, logger="csv", checkpoint_every=100, threads=1,
    )
    config.update(changes)
    trainer = Trainer(TrainConfig.from_dict(config))
    try:
        space = trainer.task_space
        before = [p.detach().clone() for p in trainer.agent.modules.parameters()]
        result = trainer.run()
        moved = any(not np.array_equal(a.numpy(), b.detach().numpy())
                    for a, b in zip(before, trainer.agent.modules.parameters()))
    finally:
        trainer.close()
    out = tmp_path / env
    with (out / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    return result, json.loads((out / "config.json").read_text()), rows, space, moved


def test_procgen_preset_on_curriculum_leaper(tmp_path):
    pytest.importorskip("procgen")
    result, config, rows, space, moved = run_preset(tmp_path, "CurriculumLeaper-v0", eval_every=10**6)
    assert config["preset"] == "procgen" and config["score_function"] == "l1_value_loss"
    assert config["ppo"]["normalize_returns"] and config["ppo"]["entropy_coef"] == 0.01
    assert TaskSpace.from_dict(config["task_space"]) == space and space.dim == 2
    assert (result["updates"], result["frames"]) == (2, 128) and moved
    assert all(np.isfinite(float(r["loss_value"])) and float(r["entropy"]) > 2.0 for r in rows)  # 15 actions


def test_bipedal_preset_on_curriculum_bipedal_walker(tmp_path):
    pytest.importorskip("Box2D")
    result, config, rows, space, moved = run_preset(tmp_path, "CurriculumBipedalWalker-v0")
    assert config["preset"] == "bipedal" and config["score_function"] == "positive_value_loss"
    assert config["ppo"]["value_loss"] == "smooth_l1" and config["ppo"]["gae_lambda"] == 0.9
    assert TaskSpace.from_dict(config["task_space"]) == space and space.dim == 8
    assert (result["updates"], result["frames"]) == (2, 128) and moved
    assert [int(r["update"]) for r in rows] == [1, 2]
    assert all(np.isfinite(float(r["target_return"])) for r in rows)  # evaluated after every update
