"""Learnability check of the reference learner: PPO must improve on an easy task.

A broken PPO (wrong advantage sign, log-prob mismatch, optimizer not stepping, hidden states
leaking across episodes...) keeps MultiRoom θ = 1 (one room) near the random policy's return;
a working one raises it clearly within a small fixed budget. Seeds are fixed and the margin is
generous, so the check is not flaky.
"""

from __future__ import annotations

import csv

import pytest

pytest.importorskip("torchrl")

from agents_torchrl.config import TrainConfig  # noqa: E402
from agents_torchrl.trainer import Trainer  # noqa: E402


@pytest.mark.timeout(240)
def test_multiroom_one_room_return_rises(tmp_path):
    config = TrainConfig(
        env="CurriculumMultiRoom-v0",
        fixed_task=[1.0],
        seed=3,
        frames=10**9,
        max_updates=16,
        out=str(tmp_path / "learn"),
        ppo={"num_envs": 16, "rollout_length": 64, "epochs": 4, "lr": 1e-3},
        eval_episodes=48,
        eval_envs=48,
        checkpoint_every=100,
        progress=False,
        logger="none",
        threads=1,
    )
    trainer = Trainer(config)
    try:
        before = trainer.evaluator.evaluate_target(48)
        result = trainer.run()
    finally:
        trainer.close()
    assert trainer.teacher is None and result["updates"] == 16  # a fixed task: no curriculum
    with (tmp_path / "learn" / "metrics.csv").open() as handle:
        curve = [float(row["target_return"]) for row in csv.DictReader(handle)]
    after = sum(curve[-3:]) / 3  # 3 × 48 episodes: noise ≈ 0.03, far below the margin
    assert after >= before + 0.12, f"target return only went from {before:.3f} to {after:.3f}: {curve}"
