"""Each preset's network and PPO settings on its real curriculum env: a tiny run of two PPO updates.

``multiroom`` runs in tests/agents_torchrl/test_trainer.py (CURATE, resume, CLI); here ``procgen`` on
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

import curriculum_envs  # noqa: E402
from curriculum_envs.spaces import TaskSpace  # noqa: E402

from agents_torchrl.config import TrainConfig  # noqa: E402
from agents_torchrl.trainer import Trainer  # noqa: E402


def run_preset(tmp_path, env: str, **changes):
    config = dict(
        env=env,
        teacher="dr",
        seed=0,
        frames=10**9,
        max_updates=2,
        out=str(tmp_path / env),
        ppo={"num_envs": 2, "rollout_length": 32, "minibatches": 2, "epochs": 1},
        eval_episodes=1,
        eval_envs=1,
        progress=False,
        logger="csv",
        checkpoint_every=100,
        threads=1,
    )
    config.update(changes)
    trainer = Trainer(TrainConfig.from_dict(config))
    try:
        space = trainer.task_space
        before = [p.detach().clone() for p in trainer.agent.modules.parameters()]
        result = trainer.run()
        moved = any(
            not np.array_equal(a.numpy(), b.detach().numpy())
            for a, b in zip(before, trainer.agent.modules.parameters())
        )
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


# --------------------------------------------------------- your own env: which presets fit it
def _register_cartpole() -> str:
    """The README's "your own env" CartPole (pole length as the task), registered as users do."""
    import gymnasium as gym

    from curriculum_envs import Axis, ParametricWrapper
    from curriculum_envs.registry import register_domain

    space = TaskSpace([Axis("pole_length", 0.25, 1.5)], solved_threshold=475.0)

    def set_pole(env, task):
        cartpole = env.unwrapped
        cartpole.length = task["pole_length"]
        cartpole.polemass_length = cartpole.masspole * cartpole.length

    def make(**kwargs):
        return ParametricWrapper(gym.make("CartPole-v1", **kwargs), space, apply=set_pole)

    return register_domain("TrainerCartPole", make)[1]


@pytest.mark.parametrize(
    "preset, needs",
    [
        ("bipedal", "continuous Box actions"),
        ("multiroom", "'image' (H×W×C Box) and 'direction'"),
        ("procgen", "one image observation"),
    ],
)
def test_a_preset_that_does_not_fit_the_env_is_refused_up_front(tmp_path, preset, needs):
    env = _register_cartpole()
    config = TrainConfig.from_dict(
        dict(
            env=env,
            preset=preset,
            teacher="dr",
            out=str(tmp_path / preset),
            frames=256,
            ppo={"num_envs": 2, "rollout_length": 64},
            progress=False,
            logger="none",
        )
    )
    with pytest.raises(ValueError) as raised:
        Trainer(config)
    message = str(raised.value)
    assert message.startswith(
        f"preset {preset!r} does not fit env {env!r}: the env has observations "
        "Box((4,), float32) and actions Discrete(2)"
    )
    assert needs in message and "preset(s) that fit: mlp (--preset)" in message
    assert not (tmp_path / preset).exists()  # refused before any run file


def test_cli_names_the_fitting_preset_in_one_line(tmp_path, capsys):
    from agents_torchrl import cli

    env = _register_cartpole()
    assert (
        cli.main(
            [
                "--env",
                env,
                "--preset",
                "bipedal",
                "--out",
                str(tmp_path / "r"),
                "--no-progress",
                "--logger",
                "none",
                "--max-updates",
                "0",
            ]
        )
        == 2
    )
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"curate-train: error: preset 'bipedal' does not fit env {env!r}") and "\n" not in err


def test_mlp_preset_trains_on_your_own_discrete_env(tmp_path):
    """A real short run (2 updates of 2 envs × 64 steps) of the mlp preset on the CartPole curriculum."""
    env = _register_cartpole()
    result, config, rows, space, moved = run_preset(
        tmp_path, env, preset="mlp", ppo={"num_envs": 2, "rollout_length": 64, "minibatches": 2}
    )
    assert config["preset"] == "mlp" and config["ppo"]["entropy_coef"] == 0.01
    assert space.names == ("pole_length",) and (result["updates"], result["frames"]) == (2, 256) and moved
    assert all(float(r["entropy"]) > 0.5 for r in rows)  # a categorical policy over 2 actions, near uniform
    assert all(float(r["target_return"]) >= 1.0 for r in rows)  # CartPole pays 1 per step survived


def test_mlp_preset_builds_a_gaussian_policy_for_box_actions():
    import torch
    from torchrl.data import Bounded, Composite, Unbounded

    from agents_torchrl.models import build_policy

    agent = build_policy("mlp", Composite(observation=Unbounded((3,))), Bounded(-2.0, 2.0, (1,)))
    from tensordict import TensorDict

    td = agent.policy(TensorDict({"observation": torch.zeros(5, 3)}, [5]))
    assert agent.preset == "mlp" and td["action"].shape == (5, 1) and {"loc", "scale"} <= set(td.keys())


def test_every_procgen_game_and_its_terminal_variant_gets_app_d3s_rollout_without_a_preset():
    """App. D.3: rollout = the nearest power of two of the game's episode length, 2048-sample minibatches."""
    from curriculum_envs.procgen_suite import GAME_SPECS

    from agents_torchrl.presets import PROCGEN_EPISODE_LENGTHS, preset_for_env

    assert len(GAME_SPECS) == 16
    nearest = {500: 512, 1000: 1024, 4000: 4096, 6000: 4096}
    for game, spec in GAME_SPECS.items():
        assert PROCGEN_EPISODE_LENGTHS[game] == spec.max_episode_steps, game
        ids = [f"Curriculum{game}-v0"]
        if f"Curriculum{game}Terminal-v0" in curriculum_envs.curriculum_ids():
            ids.append(f"Curriculum{game}Terminal-v0")
        for env_id in ids:
            ppo = preset_for_env(env_id).ppo
            assert ppo.rollout_length == nearest[spec.max_episode_steps], env_id
            assert ppo.minibatch_size == 2048 and ppo.num_envs == 64, env_id
            assert TrainConfig(env=env_id).resolve()["ppo"]["rollout_length"] == ppo.rollout_length
