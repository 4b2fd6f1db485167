"""Tests of the TorchRL reference learner (agents_torchrl): presets, networks, PPO, Algorithm 1 loop,
run directory, checkpoints / resume, CLI.

Everything here is tiny (a few envs, short rollouts, short episodes) so the file runs in about a
minute on two CPU cores; the learnability check lives in test_trainer_learning.py.
"""

from __future__ import annotations

import csv
import json
import logging
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from tensordict import TensorDict  # noqa: E402
from torchrl.data import Bounded, Categorical, Composite, Unbounded, UnboundedDiscrete  # noqa: E402
from torchrl.modules import set_recurrent_mode  # noqa: E402

from curriculum_envs.errors import CheckpointError, UnknownNameError  # noqa: E402

from agents_torchrl import checkpoint as ckpt  # noqa: E402
from agents_torchrl.cli import build_parser, config_from_args, main  # noqa: E402
from agents_torchrl.config import TrainConfig, parse_override  # noqa: E402
from agents_torchrl.envs import CurriculumInfoReader, PolicyEvaluator  # noqa: E402
from agents_torchrl.models import build_policy  # noqa: E402
from agents_torchrl.ppo import PPOUpdater, discounted_return_scale  # noqa: E402
from agents_torchrl.presets import get_preset, preset_for_env  # noqa: E402
from agents_torchrl.trainer import METRIC_COLUMNS, Trainer  # noqa: E402


def tiny_config(out: Path, **changes) -> TrainConfig:
    """A CURATE MultiRoom run small enough for a unit test (16-step episodes, 4 envs × 32 steps)."""
    base = dict(
        env="CurriculumMultiRoom-v0",
        teacher="curate",
        seed=0,
        frames=10**9,
        max_updates=2,
        out=str(out),
        ppo={"num_envs": 4, "rollout_length": 32, "epochs": 2},
        eval_episodes=4,
        eval_envs=4,
        checkpoint_every=1,
        progress=False,
        env_kwargs={"max_steps": 16},
        threads=1,  # several times faster than oversubscribed threads on a shared CPU
    )
    base.update(changes)
    return TrainConfig.from_dict(base)


# ------------------------------------------------------------------------------ presets
def test_presets_follow_table_2():
    mr = preset_for_env("CurriculumMultiRoom-v0").ppo
    assert (mr.gamma, mr.gae_lambda, mr.rollout_length, mr.epochs, mr.minibatches) == (0.995, 0.95, 256, 5, 1)
    assert (mr.num_envs, mr.lr, mr.adam_eps, mr.entropy_coef, mr.value_coef, mr.max_grad_norm) == (
        32,
        1e-4,
        1e-5,
        0.0,
        0.5,
        0.5,
    )
    assert mr.recurrent and mr.clip_value_loss and mr.normalize_advantage and not mr.normalize_returns
    pg = get_preset("procgen").ppo
    assert (pg.gamma, pg.rollout_length, pg.epochs, pg.minibatches, pg.num_envs, pg.lr, pg.entropy_coef) == (
        0.999,
        512,
        3,
        16,
        64,
        5e-4,
        0.01,
    )
    assert pg.minibatch_size == 2048 and pg.normalize_returns
    bp = get_preset("bipedal").ppo
    assert (bp.num_envs, bp.rollout_length, bp.epochs, bp.minibatches, bp.lr, bp.gamma, bp.gae_lambda) == (
        16,
        2048,
        5,
        32,
        3e-4,
        0.99,
        0.9,
    )
    assert bp.value_loss == "smooth_l1" and bp.entropy_coef == 1e-3 and bp.normalize_returns


def test_preset_errors_name_the_choices():
    with pytest.raises(UnknownNameError, match="multiroom"):
        preset_for_env("CartPole-v1")
    with pytest.raises(UnknownNameError, match="known"):
        get_preset("multiroom").ppo.with_overrides({"learning_rate": 1.0})
    with pytest.raises(ValueError, match="sequence_length"):
        get_preset("multiroom").ppo.with_overrides({"rollout_length": 100})


# ------------------------------------------------------------------------------- models
def _multiroom_specs():
    obs = Composite(image=UnboundedDiscrete((7, 7, 3), dtype=torch.uint8), direction=Categorical(4, shape=()))
    return obs, Categorical(7, shape=())


def test_multiroom_network_shapes_and_init():
    obs, act = _multiroom_specs()
    agent = build_policy("multiroom", obs, act)
    assert agent.recurrent and agent.primers
    encoder = agent.modules["encoder"].module
    assert encoder.conv.in_channels == 3 and encoder.conv.out_channels == 16 and encoder.conv.kernel_size == (3, 3)
    assert encoder.out_features == 16 * 5 * 5 + 5
    assert agent.modules["lstm"].lstm.hidden_size == 256
    # actor output initialised with gain 0.01: near-uniform initial policy over 7 actions
    assert agent.modules["actor_head"][-1].weight.abs().max() < 0.05
    td = TensorDict(
        {
            "image": torch.randint(0, 10, (5, 7, 7, 3), dtype=torch.uint8),
            "direction": torch.randint(0, 4, (5,)),
            "is_init": torch.ones(5, 1, dtype=torch.bool),
        },
        batch_size=[5],
    )
    out = agent.policy(td)
    assert out["logits"].shape == (5, 7) and out["action"].shape == (5,)
    assert out["next", "recurrent_state_h"].shape == (5, 1, 256)
    assert torch.allclose(out["logits"].softmax(-1), torch.full((5, 7), 1 / 7), atol=0.02)
    assert agent.value(td.clone())["state_value"].shape == (5, 1)


def test_multiroom_network_starts_from_dcds_initialization():
    """DCD's MultigridNetwork: orthogonal LSTM weights with zero biases, Xavier-uniform conv with
    zero bias, heads Linear(256→32) orthogonal with gain √2 (``init_tanh_``)."""
    obs, act = _multiroom_specs()
    agent = build_policy("multiroom", obs, act)
    for name, param in agent.modules["lstm"].lstm.named_parameters():
        if "bias" in name:
            assert torch.count_nonzero(param) == 0, name
        else:  # (4·256) × n with n ≤ 1024: orthonormal columns
            gram = param.detach().T @ param.detach()
            assert torch.allclose(gram, torch.eye(gram.shape[0]), atol=1e-4), name
    conv = agent.modules["encoder"].module.conv
    fan_in, fan_out = 3 * 9, 16 * 9
    assert conv.weight.abs().max() <= (6 / (fan_in + fan_out)) ** 0.5 and conv.weight.std() > 0.1
    assert torch.count_nonzero(conv.bias) == 0
    for head in ("actor_head", "critic_head"):
        first = agent.modules[head][0].weight.detach()  # 32 × 256: orthonormal rows scaled by √2
        assert torch.allclose(first @ first.T, 2 * torch.eye(32), atol=1e-4)


def test_value_loss_is_half_the_squared_error_times_value_coef(tmp_path):
    """PPO's value loss is value_coef · ½·max((V − R)², (V_clip − R)²) (baselines, DCD, CleanRL);
    TorchRL's l2 distance has no ½, so the updater must pass half the coefficient."""
    from torchrl.collectors import Collector
    from torchrl.modules import set_recurrent_mode

    trainer = Trainer(tiny_config(tmp_path / "vloss", teacher="dr"))
    try:
        collector = Collector(trainer.env, trainer.agent.policy, frames_per_batch=4 * 32, total_frames=-1)
        batch = next(iter(collector))
        collector.shutdown()
        updater = trainer.updater
        items = updater.split_items(updater.prepare(batch))
        with torch.no_grad():
            for p in trainer.agent.modules.parameters():  # move V away from the stored values
                p.add_(0.05 * torch.randn_like(p))
            losses = updater.minibatch_losses(items.clone())
            with set_recurrent_mode(True):
                value = trainer.agent.value(items.clone())["state_value"]
        target, old = items["value_target"], items["state_value"]
        clip = trainer.ppo.clip_epsilon
        clipped = old + (value - old).clamp(-clip, clip)
        expected = trainer.ppo.value_coef * 0.5 * torch.max((value - target) ** 2, (clipped - target) ** 2).mean()
        assert torch.allclose(losses["loss_critic"], expected, rtol=1e-5)
    finally:
        trainer.close()


@pytest.mark.parametrize("teacher", ["dr", "target"])
def test_advantages_from_collection_values_equal_the_critic_replay(tmp_path, teacher):
    """GAE over the values the acting policy recorded (next values from the following step, the
    critic run only on final and last observations) gives the advantages of the full recurrent
    replay of the critic, up to the rounding of a step-by-step LSTM against a sequence one."""
    from torchrl.collectors import Collector

    trainer = Trainer(tiny_config(tmp_path / "gae", teacher=teacher))
    try:
        collector = Collector(trainer.env, trainer.agent.acting_policy(), frames_per_batch=4 * 32, total_frames=-1)
        batch = next(iter(collector))
        collector.shutdown()
        assert "state_value" in batch.keys() and batch.get(("next", "done")).any()
        replayed = trainer.updater.compute_advantages(batch.clone().exclude("state_value"))
        recorded = trainer.updater.compute_advantages(batch.clone())
        for key in ("advantage", "value_target", "state_value", ("next", "state_value")):
            assert torch.allclose(recorded.get(key), replayed.get(key), atol=1e-5), key
    finally:
        trainer.close()


def _random_procgen_batch(envs: int, steps: int) -> TensorDict:
    def frame():
        return {"pixels": torch.randint(0, 256, (envs, steps, 64, 64, 3), dtype=torch.uint8)}

    done = torch.rand(envs, steps, 1) < 0.05
    return TensorDict(
        {
            **frame(),
            "action": torch.randint(0, 15, (envs, steps)),
            "action_log_prob": torch.full((envs, steps), -2.7),
            "next": {**frame(), "reward": torch.rand(envs, steps, 1), "done": done, "terminated": done},
        },
        batch_size=[envs, steps],
    )


def test_procgen_impala_forward_backward_and_one_ppo_update():
    obs = Composite(pixels=UnboundedDiscrete((64, 64, 3), dtype=torch.uint8))
    agent = build_policy("procgen", obs, Categorical(15, shape=()))
    assert not agent.recurrent and agent.modules["trunk"].module.fc.in_features == 32 * 8 * 8
    cfg = get_preset("procgen").ppo.with_overrides({"num_envs": 2, "rollout_length": 16, "minibatches": 2, "epochs": 1})
    updater = PPOUpdater(agent, cfg)
    batch = _random_procgen_batch(2, 16)
    before = [p.detach().clone() for p in agent.modules.parameters()]
    stats = updater.update(batch)
    assert np.isfinite(stats.loss_policy) and np.isfinite(stats.loss_value) and stats.entropy > 2.5
    assert any(not torch.equal(a, b.detach()) for a, b in zip(before, agent.modules.parameters()))


def test_bipedal_network_is_separate_actor_critic_with_state_independent_std():
    obs = Composite(observation=Unbounded((24,)))
    act = Bounded(-1.0, 1.0, shape=(4,))
    agent = build_policy("bipedal", obs, act)
    actor, critic = agent.modules["actor"], agent.modules["critic"]
    assert torch.equal(actor.log_std.detach(), torch.zeros(4))
    assert not {id(p) for p in actor.parameters()} & {id(p) for p in critic.parameters()}
    assert [m.out_features for m in actor.mlp if isinstance(m, torch.nn.Linear)] == [64, 64, 4]
    td = agent.policy(TensorDict({"observation": torch.randn(3, 24)}, batch_size=[3]))
    assert td["action"].shape == (3, 4) and torch.allclose(td["scale"], torch.ones(3, 4))


def test_discounted_return_scale_restarts_at_episode_end():
    rewards = torch.tensor([[1.0, 1.0, 1.0]])
    dones = torch.tensor([[False, True, False]])
    returns, carry = discounted_return_scale(rewards, dones, torch.tensor([2.0]), gamma=0.5)
    assert returns.tolist() == [[2.0, 2.0, 1.0]] and carry.tolist() == [1.0]


# ----------------------------------------------------------------- recurrent replay
def test_curriculum_info_reader_writes_what_torchrls_default_reader_writes():
    from torchrl.envs.gym_like import default_info_dict_reader

    rows = np.empty(3, dtype=object)  # what a vector env makes of per-env arrays it cannot stack
    rows[:] = [np.array([1.0, 2.0]), np.array([3.0, 4.0]), np.array([5.0, 6.0])]
    keys = ["task", "episode_id", "replay"]
    specs = [
        Unbounded((3, 2), dtype=torch.float64),
        Unbounded((3,), dtype=torch.int64),
        Unbounded((3,), dtype=torch.bool),
    ]
    infos = [
        {
            "task": np.array([[0.5, 1.0], [2.0, 3.0], [4.0, 5.5]]),
            "_task": np.ones(3, dtype=bool),
            "episode_id": np.array([7, 8, 9]),
            "replay": np.array([True, False, True]),
        },
        {"task": np.array([[1.0, 2.0]] * 3), "episode_id": np.array([1, 2, 3])},  # "replay" missing: spec zeros
        {"task": rows, "episode_id": np.arange(3), "replay": np.zeros(3, dtype=bool)},  # object array: stacked
    ]
    for info in infos:
        lean = CurriculumInfoReader(keys, spec=specs)(info, TensorDict({}, batch_size=[3]))
        default = default_info_dict_reader(keys, spec=specs)(info, TensorDict({}, batch_size=[3]))
        assert sorted(lean.keys()) == sorted(default.keys()) == sorted(keys)
        for key in keys:
            assert lean.get(key).dtype == default.get(key).dtype, key
            assert torch.equal(lean.get(key), default.get(key)), key


def test_recurrent_replay_reproduces_collection_log_probs(tmp_path):
    """Training re-runs the LSTM over stored sequences: it must give the collector's log-probs,
    which needs the stored hidden states and the resets at episode starts (is_init)."""
    trainer = Trainer(tiny_config(tmp_path / "rec", teacher="dr"))
    try:
        from torchrl.collectors import Collector

        collector = Collector(trainer.env, trainer.agent.policy, frames_per_batch=4 * 32, total_frames=-1)
        batch = next(iter(collector))
        collector.shutdown()
        assert batch["is_init"][:, 1:].any(), "episodes of 16 steps must restart inside a 32-step rollout"
        sequences = trainer.updater.split_items(batch)
        with torch.no_grad(), set_recurrent_mode(True):
            replay = trainer.agent.policy.get_dist(sequences.clone()).log_prob(sequences["action"])
        assert torch.allclose(replay, sequences["action_log_prob"], atol=1e-4)
        # Control: without the episode-start markers the replay leaks state and differs.
        leaky = sequences.clone()
        leaky["is_init"] = torch.zeros_like(leaky["is_init"])
        with torch.no_grad(), set_recurrent_mode(True):
            wrong = trainer.agent.policy.get_dist(leaky).log_prob(leaky["action"])
        assert not torch.allclose(wrong, sequences["action_log_prob"], atol=1e-4)
    finally:
        trainer.close()


def test_shared_trunk_critic_gives_the_full_critics_losses_and_gradients(tmp_path):
    """The PPO loss's critic is only the value head, reading the features the actor just computed
    (so the LSTM runs once per minibatch): losses and gradients must equal the full critic's."""
    import dataclasses

    from torchrl.collectors import Collector

    trainer = Trainer(tiny_config(tmp_path / "shared", teacher="dr"))
    try:
        collector = Collector(trainer.env, trainer.agent.policy, frames_per_batch=4 * 32, total_frames=-1)
        batch = next(iter(collector))
        collector.shutdown()
        shared = trainer.updater
        assert shared.loss.critic_network.in_keys == ["features"]
        full = PPOUpdater(dataclasses.replace(trainer.agent, loss_value=None), trainer.ppo)
        items = shared.split_items(shared.prepare(batch))
        with torch.no_grad():  # new parameters: features stored at collection time are now stale
            for p in trainer.agent.modules.parameters():
                p.add_(0.01 * torch.randn_like(p))

        def run(updater, key):
            updater.optimizer.zero_grad(set_to_none=True)
            losses = updater.minibatch_losses(items.clone())
            losses[key].backward()
            return losses, [
                torch.zeros_like(p) if p.grad is None else p.grad.clone() for p in trainer.agent.modules.parameters()
            ]

        for key in ("loss_total", "loss_critic"):
            (la, ga), (lb, gb) = run(full, key), run(shared, key)
            assert torch.allclose(la[key], lb[key]) and all(torch.allclose(a, b, atol=1e-6) for a, b in zip(ga, gb))
        lstm = trainer.agent.modules["lstm"]
        _, grads = run(shared, "loss_critic")
        lstm_grads = grads[: len(list(trainer.agent.modules["encoder"].parameters())) + len(list(lstm.parameters()))]
        assert any(g.abs().sum() > 0 for g in lstm_grads)  # the critic loss reaches the fresh LSTM features
    finally:
        trainer.close()


# ------------------------------------------------------------ Algorithm 1 end to end
def test_tiny_curate_run_writes_the_run_directory(tmp_path):
    out = tmp_path / "run"
    trainer = Trainer(tiny_config(out))
    try:
        result = trainer.run()
        assert trainer.evaluator.calls >= 1  # CURATE's initial update asked the evaluator
    finally:
        trainer.close()
    assert result["updates"] == 2 and result["frames"] == 2 * 4 * 32
    assert set(result) >= {
        "solved",
        "updates_to_solve",
        "frames_to_solve",
        "updates",
        "frames",
        "target_return",
        "env",
        "teacher",
        "seed",
    }
    assert json.loads((out / "result.json").read_text()) == json.loads(json.dumps(result))
    config = json.loads((out / "config.json").read_text())
    assert config["preset"] == "multiroom" and config["ppo"]["gamma"] == 0.995 and config["ppo"]["num_envs"] == 4
    from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
    from curriculum_envs.spaces import TaskSpace

    assert TaskSpace.from_dict(config["task_space"]) == MULTIROOM_TASK_SPACE  # curate-plot needs no fallback
    with (out / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["update"]) for r in rows] == [1, 2] and rows[0]["frames"] == "128"
    assert set(METRIC_COLUMNS) <= set(rows[0])
    assert isinstance(json.loads(rows[1]["curriculum_mean"]), list)
    lines = [json.loads(x) for x in (out / "curriculum.jsonl").read_text().splitlines()]
    assert [x["update"] for x in lines] == [1, 2]
    assert lines[0]["tasks"] and all(1 <= t[0] <= 4 for x in lines for t in x["tasks"])
    assert lines[1]["teacher"]["teacher"] == "curate"
    assert (out / "torchrl_logs" / "scalars" / "target_return.csv").is_file()
    assert {p.name for p in (out / "checkpoint").iterdir()} == {"model.pt", "teacher.json", "trainer.json"}


def test_evaluator_hook_drives_curates_initial_update(tmp_path, monkeypatch):
    """The initial curriculum update uses the trainer's evaluator: what it returns moves μ.

    Returns of 0.5 (< R_S = 0.7, so Eq. 5's competence reward is 0.5 / 0.7) on one task only:
    the curriculum must lean towards that task.
    """
    means = {}
    for name, learnable in (("easy", 1.0), ("hard", 4.0)):
        calls = []

        def fake(self, tasks, learnable=learnable, calls=calls):
            calls.append(np.array(tasks))
            return np.where(np.asarray(tasks)[:, 0] == learnable, 0.5, 0.0)

        monkeypatch.setattr(PolicyEvaluator, "__call__", fake)
        trainer = Trainer(tiny_config(tmp_path / name))
        try:
            assert trainer.teacher.evaluator is trainer.evaluator
            trainer.env.reset()  # the first task request runs the initial update
            means[name] = trainer.teacher.describe()["mean"][0]
            assert calls, "the teacher never called the evaluator"
        finally:
            trainer.close()
    assert means["hard"] > means["easy"] + 0.25, means


def test_curates_initial_update_plays_the_real_policy_before_any_training_episode(tmp_path):
    """No stand-in: the first reset triggers CURATE's initial update (N_r = 4 rounds of N_s = 8
    tasks, Table 2), each task played evaluator_episodes_per_task = 4 times (the default) by the
    current policy in the evaluator's own envs."""
    trainer = Trainer(tiny_config(tmp_path / "init"))
    try:
        assert trainer.evaluator.calls == 0 and trainer.teacher.describe()["updates"] == 0
        trainer.env.reset()
        described = trainer.teacher.describe()
        assert trainer.config.evaluator_episodes_per_task == 4
        assert trainer.evaluator.calls == 4 and trainer.evaluator.episodes_played == 4 * 8 * 4
        assert trainer.evaluator.frames_played >= 4 * 8 * 4 and described["updates"] == 1
        assert described["episodes"] == 0  # no training episode has been played yet
        assert described["phase"] == "training"
    finally:
        trainer.close()


def test_real_evaluator_plays_the_policy(tmp_path):
    trainer = Trainer(tiny_config(tmp_path / "ev", teacher="dr"))
    try:
        returns = trainer.evaluator(np.array([[1.0], [4.0], [2.0]]))
        assert returns.shape == (3,) and np.all((returns >= 0) & (returns <= 1))
        assert trainer.evaluator.frames_played >= 3
        assert 0.0 <= trainer.evaluator.evaluate_target(5) <= 1.0
    finally:
        trainer.close()


def test_evaluator_plays_all_episodes_at_once_on_the_batched_multiroom_as_env_by_env(tmp_path):
    """On the batched MultiRoom the evaluator starts every episode in its own slot and steps them
    together; with the same torch seed it plays exactly the episodes the env-by-env waves play."""
    trainer = Trainer(tiny_config(tmp_path / "ev", teacher="dr"))
    evaluator = trainer.evaluator
    try:
        assert evaluator.batched and len(evaluator.envs) == 4  # the env-by-env waves hold 4 episodes
        successes = 0
        for round_ in range(6):  # one wave each, so both paths sample actions for the same batches
            tasks = np.random.default_rng(round_).integers(1, 5, size=(4, 1)).astype(float)
            played = {}
            for batched in (True, False):
                evaluator.batched = batched
                evaluator.rng = np.random.default_rng(round_)
                frames = evaluator.frames_played
                torch.manual_seed(round_)
                played[batched] = (evaluator.play(tasks), evaluator.frames_played - frames)
            assert np.array_equal(played[True][0], played[False][0]) and played[True][1] == played[False][1]
            successes += int((played[True][0] > 0).sum())
        assert successes > 0  # some episodes reached the goal
        evaluator.batched = True
        assert evaluator.play(np.ones((9, 1))).shape == (9,) and len(evaluator._slot_envs) == 2  # 9 at once
    finally:
        trainer.close()


def test_time_limit_stops_after_the_update_that_crosses_it_and_threads_are_restored(tmp_path):
    threads = torch.get_num_threads()
    trainer = Trainer(tiny_config(tmp_path / "tl", teacher="dr", max_updates=5, time_limit=1e-3, threads=1))
    try:
        assert torch.get_num_threads() == 1
        result = trainer.run()
    finally:
        trainer.close()
    assert result["updates"] == 1 and torch.get_num_threads() == threads
    assert ckpt.load_checkpoint(tmp_path / "tl")["trainer"]["updates"] == 1  # saved when it stopped


# ----------------------------------------------------------------- checkpoints, resume
def test_resume_continues_with_same_counters_and_teacher_state(tmp_path):
    out = tmp_path / "resume"
    first = Trainer(tiny_config(out))
    try:
        first.run()
        teacher_state = first.teacher.state_dict()
        weights = {k: v.clone() for k, v in first.agent.modules.state_dict().items()}
    finally:
        first.close()
    saved_teacher = json.loads((out / "checkpoint" / "teacher.json").read_text())["teacher"]
    assert saved_teacher == json.loads(json.dumps(teacher_state))
    second = Trainer(tiny_config(out, max_updates=3), resume=True)
    try:
        assert (second.update_count, second.frames) == (2, 256)
        assert second.teacher.state_dict() == saved_teacher
        assert all(torch.equal(v, second.agent.modules.state_dict()[k]) for k, v in weights.items())
        result = second.run()
    finally:
        second.close()
    assert (result["updates"], result["frames"]) == (3, 384)
    with (out / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["update"]) for r in rows] == [1, 2, 3] and [int(r["frames"]) for r in rows] == [128, 256, 384]


def test_a_second_run_of_the_same_trainer_goes_on_stepping_its_env(tmp_path):
    """run() → raise max_updates → run() again, in one process: the collector of the first run must
    leave the trainer's env open (the batched MultiRoom refuses to step once closed)."""
    trainer = Trainer(tiny_config(tmp_path / "twice", teacher="dr", max_updates=1))
    try:
        trainer.run()
        trainer.config.max_updates = 2
        result = trainer.run()
    finally:
        trainer.close()
    assert (result["updates"], result["frames"]) == (2, 256)


def test_existing_checkpoint_without_resume_is_refused(tmp_path):
    out = tmp_path / "dup"
    Trainer(tiny_config(out, max_updates=1)).run()
    with pytest.raises(CheckpointError, match="--resume"):
        Trainer(tiny_config(out, max_updates=1))


def test_corrupt_or_mismatched_checkpoints_raise_checkpoint_error(tmp_path):
    out = tmp_path / "bad"
    trainer = Trainer(tiny_config(out, max_updates=1))
    trainer.run()
    trainer.close()
    folder = out / "checkpoint"
    state = ckpt.load_checkpoint(out)
    assert set(state) == {"config", "model", "teacher", "trainer"} and state["trainer"]["updates"] == 1
    # a different configuration
    with pytest.raises(CheckpointError, match="different configuration"):
        Trainer(tiny_config(out, seed=1), resume=True)
    # a truncated model file
    model = (folder / "model.pt").read_bytes()
    (folder / "model.pt").write_bytes(model[: len(model) // 2])
    with pytest.raises(CheckpointError, match="model.pt"):
        ckpt.load_checkpoint(out)
    # a truncated file whose hash was "fixed up": torch must not be reached with a traceback
    trainer_json = json.loads((folder / "trainer.json").read_text())
    import hashlib

    trainer_json["sha256"]["model.pt"] = hashlib.sha256(model[: len(model) // 2]).hexdigest()
    trainer_json["record_sha256"] = ckpt._record_digest(trainer_json)  # re-hashed on purpose
    (folder / "trainer.json").write_text(json.dumps(trainer_json))
    with pytest.raises(CheckpointError, match="cannot be loaded"):
        ckpt.load_checkpoint(out)
    # garbage trainer.json
    (folder / "trainer.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid.*corrupt"):
        ckpt.load_checkpoint(out)
    (folder / "trainer.json").unlink()
    with pytest.raises(CheckpointError, match="missing"):
        ckpt.load_checkpoint(out)


def test_non_weight_objects_in_model_file_are_rejected(tmp_path):
    ckpt.save_checkpoint(
        tmp_path, model={"agent": {"w": torch.zeros(1)}, "evil": Path("x")}, teacher=None, trainer={"updates": 0}
    )
    with pytest.raises(CheckpointError, match="cannot be loaded as weights"):
        ckpt.load_checkpoint(tmp_path)


# ---------------------------------------------------------------------- bipedal preset
def test_bipedal_preset_trains_on_a_continuous_gymnasium_env(tmp_path):
    config = TrainConfig.from_dict(
        dict(
            env="Pendulum-v1",
            preset="bipedal",
            teacher="none",
            seed=0,
            frames=256,
            out=str(tmp_path / "pend"),
            ppo={"num_envs": 2, "rollout_length": 64, "minibatches": 4, "epochs": 2},
            eval_episodes=2,
            eval_envs=2,
            progress=False,
            logger="none",
        )
    )
    trainer = Trainer(config)
    try:
        assert trainer.teacher is None and trainer.updater.normalizer is not None
        result = trainer.run()
    finally:
        trainer.close()
    assert (result["updates"], result["frames"]) == (2, 256) and result["teacher"] is None
    assert np.isfinite(result["target_return"]) and result["target_return"] < 0  # Pendulum returns are negative


# --------------------------------------------------------------------------------- CLI
def test_cli_config_file_with_overrides(tmp_path):
    config_file = tmp_path / "run.toml"
    config_file.write_text('env = "CurriculumMultiRoom-v0"\nteacher = "dr"\nseed = 4\n[ppo]\nlr = 0.001\nepochs = 3\n')
    args = build_parser().parse_args(
        ["--config", str(config_file), "--seed", "7", "--frames", "1e6", "--set", "ppo.lr=3e-4", "--out", "x"]
    )
    cfg = config_from_args(args)
    assert (cfg.teacher, cfg.seed, cfg.frames, cfg.out) == ("dr", 7, 1_000_000, "x")
    assert cfg.ppo_config().lr == 3e-4 and cfg.ppo_config().epochs == 3 and cfg.ppo_config().gamma == 0.995
    assert parse_override("eval_episodes=256") == {"eval_episodes": 256}


def test_cli_reports_errors_in_one_line(tmp_path, capsys):
    assert main(["--resume", str(tmp_path / "nothing")]) == 2
    assert "no config.json" in capsys.readouterr().err
    assert main(["--env", "CurriculumMultiRoom-v0", "--set", "ppo.nonsense=1", "--out", str(tmp_path / "y")]) == 2
    assert "unknown PPO hyperparameter" in capsys.readouterr().err
    try:
        import tensorboard  # noqa: F401
    except ImportError:  # the optional logger is missing: one line naming the fix, no traceback
        threads = torch.get_num_threads()
        assert (
            main(
                [
                    "--env",
                    "CurriculumMultiRoom-v0",
                    "--logger",
                    "tensorboard",
                    "--out",
                    str(tmp_path / "tb"),
                    "--set",
                    "ppo.num_envs=2",
                    "--set",
                    "ppo.rollout_length=32",
                    "--threads",
                    "1",
                ]
            )
            == 2
        )
        err = capsys.readouterr().err
        assert "pip install tensorboard" in err and "curriculum-envs[tensorboard]" in err
        assert torch.get_num_threads() == threads  # the failed trainer gave its thread setting back


def test_cli_trains_and_resumes(tmp_path, capsys):
    out = tmp_path / "cli"
    common = [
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
    ]
    assert (
        main(
            [
                "--env",
                "CurriculumMultiRoom-v0",
                "--teacher",
                "dr",
                "--out",
                str(out),
                "--max-updates",
                "1",
                "--no-progress",
                *common,
            ]
        )
        == 0
    )
    assert main(["--resume", str(out), "--max-updates", "2", "--no-progress"]) == 0
    assert json.loads((out / "result.json").read_text())["updates"] == 2
    assert "2 updates" in capsys.readouterr().out


def test_demo_config_is_a_short_curate_multiroom_run():
    from agents_torchrl.demo import demo_config

    cfg = demo_config("x", minutes=3.0)
    resolved = cfg.resolve()
    assert (cfg.env, cfg.teacher, resolved["preset"], cfg.threads) == (
        "CurriculumMultiRoom-v0",
        "curate",
        "multiroom",
        1,
    )
    assert cfg.time_limit == 180.0 and resolved["ppo"]["num_envs"] * resolved["ppo"]["rollout_length"] == 2048
    # CURATE updates every 4 PPO updates, so a few-minute run moves the curriculum several times
    assert cfg.teacher_kwargs["sync_frames"] == 4 * 2048 and cfg.frames >= 16 * 2048


# ------------------------------------------------------------- f_max and whole PPO updates
class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.DEBUG)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def test_frame_budget_is_rounded_up_to_whole_updates_and_the_bar_counts_real_frames(tmp_path, capsys):
    """f_max = 100 with 4 envs × 32 steps runs one whole update of 128 frames: the trainer says so
    first, and the bar reads 128/128 (it read 100/100 while 128 frames were played)."""
    out = tmp_path / "f100"
    torchrl_logger = logging.getLogger("torchrl")
    handler = _Records()
    torchrl_logger.addHandler(handler)
    try:
        trainer = Trainer(tiny_config(out, teacher="dr", frames=100, max_updates=None, progress=True))
        try:
            assert trainer.planned_updates() == 1
            result = trainer.run()
        finally:
            trainer.close()
    finally:
        torchrl_logger.removeHandler(handler)
    assert not [r.getMessage() for r in handler.records if r.levelno < logging.WARNING]  # no INFO in the bar
    err = capsys.readouterr().err
    assert (result["updates"], result["frames"]) == (1, 128)
    assert "f100: f_max 100 frames is rounded up to 1 PPO update of 128 frames (4 envs × 32 steps)" in err
    assert "128/128" in err and "/100 " not in err
    resumed = Trainer(tiny_config(out, teacher="dr", frames=300, max_updates=None, progress=True), resume=True)
    try:
        assert resumed.planned_updates() == 2
        result = resumed.run()
    finally:
        resumed.close()
    err = capsys.readouterr().err
    assert (result["updates"], result["frames"]) == (3, 384)
    assert (
        "the remaining 172 are rounded up to 2 more PPO updates of 128 frames (4 envs × 32 steps), ending at 384" in err
    )
    assert "384/384" in err and "/300 " not in err


def test_no_budget_note_when_f_max_is_whole_updates_or_max_updates_stops_first(tmp_path):
    trainer = Trainer(tiny_config(tmp_path / "whole", teacher="dr", frames=256, max_updates=None))
    try:
        assert trainer.budget_note() is None and trainer.planned_updates() == 2
        trainer.config.frames, trainer.config.max_updates = 200, 1  # f_max not reached: nothing rounded
        assert trainer.budget_note() is None and trainer.planned_updates() == 1
        trainer.config.max_updates = None
        assert "rounded up to 2 PPO updates of 128 frames" in trainer.budget_note()
    finally:
        trainer.close()


# ------------------------------------------------------------------ TorchRL's log lines
def test_ppo_update_silences_torchrls_storage_info_line_but_not_its_warnings():
    from torchrl.data import LazyTensorStorage, ReplayBuffer

    from agents_torchrl.ppo import quiet_storage_info

    torchrl_logger = logging.getLogger("torchrl")
    handler = _Records()
    torchrl_logger.addHandler(handler)
    try:
        ReplayBuffer(storage=LazyTensorStorage(4)).extend(TensorDict({"x": torch.zeros(4)}, [4]))
        assert any("Initialized LazyTensorStorage" in r.getMessage() for r in handler.records)  # unfiltered: logged
        handler.records.clear()
        with quiet_storage_info():
            ReplayBuffer(storage=LazyTensorStorage(4)).extend(TensorDict({"x": torch.zeros(4)}, [4]))
            torchrl_logger.warning("a warning still shows")
        assert [r.getMessage() for r in handler.records] == ["a warning still shows"]
        assert not torchrl_logger.filters  # nothing left behind
    finally:
        torchrl_logger.removeHandler(handler)
