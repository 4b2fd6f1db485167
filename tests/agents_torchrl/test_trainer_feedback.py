"""What the reference learner feeds back to replay-based teachers, and training with env worker processes.

* gradient masking (Robust PLR⊥: policy gradient only on replayed levels) — off for ``dr``, on
  for ``robust_plr``, where steps of non-replayed episodes get exactly zero policy-gradient weight;
* learner scores (positive value loss / L1 value loss) reach the teacher through ``report_scores``;
* ``workers=2``: sub-envs step in worker processes, the teacher stays in the main process, and
  every finished episode reaches it exactly once with the task it was handed.

Tiny MultiRoom runs (16-step episodes, a few envs × 32 steps), seconds each.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("torchrl")

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND  # noqa: E402
from curriculum_envs.teachers import DomainRandomization, Episode, register_teacher  # noqa: E402

from agents_torchrl.config import TrainConfig  # noqa: E402
from agents_torchrl.ppo import GRADIENT_MASK_KEY, masked_mean, standardize  # noqa: E402
from agents_torchrl.scores import EpisodeScores, step_scores  # noqa: E402
from agents_torchrl.trainer import Trainer, teacher_wants_replay_mask  # noqa: E402


def tiny(out: Path, **changes) -> TrainConfig:
    base = dict(
        env="CurriculumMultiRoom-v0",
        teacher="dr",
        seed=0,
        frames=10**9,
        max_updates=2,
        out=str(out),
        ppo={"num_envs": 4, "rollout_length": 32, "epochs": 1},
        eval_episodes=2,
        eval_envs=2,
        checkpoint_every=100,
        progress=False,
        logger="none",
        env_kwargs={"max_steps": 16},
        threads=1,
    )
    base.update(changes)
    return TrainConfig.from_dict(base)


def run_capturing_batches(trainer: Trainer) -> list:
    """Run the trainer, keeping every batch the PPO update received (after GAE and feedback)."""
    batches = []
    update = trainer.updater.update

    def recording(batch):
        batches.append(batch.clone())
        return update(batch)

    trainer.updater.update = recording
    trainer.run()
    return batches


# ------------------------------------------------------------------------- pure functions
def test_standardize_and_masked_mean_use_only_masked_in_steps():
    values = torch.tensor([1.0, 3.0, 100.0, -50.0])
    mask = torch.tensor([True, True, False, False])
    # mean 2, unbiased std sqrt(2) over the first two entries only
    assert torch.allclose(standardize(values, mask), (values - 2.0) / 2.0**0.5)
    assert torch.allclose(standardize(values), (values - values.mean()) / values.std())
    assert torch.allclose(standardize(values, torch.ones(4, dtype=torch.bool)), standardize(values))
    assert masked_mean(values, mask).item() == 2.0 and masked_mean(values).item() == 13.5
    assert masked_mean(values, torch.zeros(4, dtype=torch.bool)).item() == 0.0
    inf = torch.tensor([1.0, float("inf")])
    assert masked_mean(inf, torch.tensor([True, False])).item() == 1.0  # masked-out inf does not leak


def test_step_scores_and_episode_scores_across_batches():
    adv = np.array([-1.0, 2.0, -3.0])
    assert step_scores(adv, "positive_value_loss").tolist() == [0.0, 2.0, 0.0]
    assert step_scores(adv, "l1_value_loss").tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="score_function"):
        step_scores(adv, "maxmc")
    scores = EpisodeScores("l1_value_loss")
    # env 0 plays episode 5 across both batches; env 1 finishes episode 6 in the first batch, then plays 7
    ids1 = np.array([[5, 5], [6, 6]])
    assert scores.add(ids1, np.array([[1.0, -1.0], [4.0, 2.0]]), np.array([[False, False], [False, True]])) == (
        [6],
        [3.0],
    )
    ids2 = np.array([[5, 5], [7, 7]])
    assert scores.add(ids2, np.array([[-2.0, 4.0], [1.0, 1.0]]), np.array([[False, True], [False, False]])) == (
        [5],
        [2.0],
    )  # (1 + 1 + 2 + 4) / 4
    assert scores.open_episodes == [7]
    assert scores.add(np.array([[-1]]), np.array([[9.0]]), np.array([[True]])) == ([], [])


# ------------------------------------------------------------------------- no replay teacher
def test_domain_randomization_masks_nothing_and_gets_no_scores(tmp_path):
    trainer = Trainer(tiny(tmp_path / "dr"))
    try:
        assert not teacher_wants_replay_mask(trainer.teacher)
        assert not trainer.mask_replays and trainer.episode_scores is None
        batches = run_capturing_batches(trainer)
    finally:
        trainer.close()
    assert len(batches) == 2 and all(GRADIENT_MASK_KEY not in b.keys() for b in batches)
    assert all(not b["replay"].any() for b in batches)  # DR never replays
    with (tmp_path / "dr" / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [float(r["gradient_fraction"]) for r in rows] == [1.0, 1.0]
    assert [int(r["scores_reported"]) for r in rows] == [0, 0]


# ------------------------------------------------------------------------- Robust PLR
def plr_trainer(out: Path, **teacher_kwargs) -> Trainer:
    # a tiny buffer that is warm after one level, so replays start within the first update;
    # replay decided per episode, so that every batch mixes replayed and new episodes
    kwargs = {"buffer_size": 8, "min_fill": 0.125, "replay_prob": 0.5, "replay_decision": "episode", **teacher_kwargs}
    return Trainer(tiny(out, teacher="robust_plr", max_updates=3, teacher_kwargs=kwargs))


def test_robust_plr_masks_non_replayed_steps_and_receives_scores(tmp_path):
    trainer = plr_trainer(tmp_path / "plr")
    observed_scores: list[tuple[Episode, float]] = []
    observe_score = trainer.teacher.observe_score

    def recording(episode, score):
        observed_scores.append((episode, score))
        observe_score(episode, score)

    trainer.teacher.observe_score = recording
    try:
        assert trainer.mask_replays and trainer.episode_scores.score_function == "positive_value_loss"
        batches = run_capturing_batches(trainer)
        teacher = trainer.teacher
        updater = trainer.updater
        # the mask is the replay flag of each step's episode
        for batch in batches:
            assert torch.equal(batch[GRADIENT_MASK_KEY], batch["replay"])
        last = batches[-1]
        mask = last[GRADIENT_MASK_KEY]
        assert mask.any() and not mask.all(), "the run must mix replayed and new episodes"

        # Zero policy-gradient weight on masked steps: changing their advantages changes nothing
        # in the policy loss's gradient; changing a masked-in step's advantage does.
        items = updater.split_items(last)

        def policy_grads(td):
            updater.optimizer.zero_grad(set_to_none=True)
            updater.minibatch_losses(td)["loss_objective"].backward()
            return [
                p.grad.clone() if p.grad is not None else torch.zeros_like(p)
                for p in updater.loss.actor_network_params.values(True, True)
            ]

        base = policy_grads(items)
        flat_mask = items[GRADIENT_MASK_KEY]
        noisy = items.clone()
        noise = torch.randn_like(noisy["advantage"]) * 100
        keep = flat_mask.unsqueeze(-1).expand_as(noise)
        noisy["advantage"] = torch.where(keep, noisy["advantage"], noise)
        assert all(torch.allclose(a, b, atol=1e-6) for a, b in zip(base, policy_grads(noisy)))
        control = items.clone()
        control["advantage"] = torch.where(keep, noise, control["advantage"])
        assert not all(torch.allclose(a, b, atol=1e-6) for a, b in zip(base, policy_grads(control)))
        assert any(g.abs().sum() > 0 for g in base)

        # No gradient of any loss from masked steps: the critic shares the encoder and the LSTM
        # with the actor, so value targets of new levels must not move them either.
        def all_grads(td):
            updater.optimizer.zero_grad(set_to_none=True)
            updater.minibatch_losses(td)["loss_total"].backward()
            return [p.grad.clone() if p.grad is not None else torch.zeros_like(p) for p in updater.parameters()]

        base = all_grads(items)
        shifted = items.clone()
        targets = shifted["value_target"]
        shifted["value_target"] = torch.where(keep, targets, targets + 50.0)
        assert all(torch.allclose(a, b, atol=1e-5) for a, b in zip(base, all_grads(shifted)))
        reported = trainer.scores_reported
    finally:
        trainer.close()
    # scores reached the teacher, once per matched finished episode, and became level scores
    assert reported > 0 and teacher.state.learner_scores == reported == len(observed_scores)
    ids = [episode.episode_id for episode, _ in observed_scores]
    assert len(set(ids)) == len(ids)
    assert all(score >= 0 and np.isfinite(score) for _, score in observed_scores)  # max(Â, 0) means
    assert any(level.learner_score is not None for level in teacher.levels)
    with (tmp_path / "plr" / "metrics.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    fractions = [float(r["gradient_fraction"]) for r in rows]
    assert all(0.0 <= f < 1.0 for f in fractions) and max(fractions) > 0.0
    assert sum(int(r["scores_reported"]) for r in rows) == reported


def _snapshot(trainer: Trainer) -> tuple[dict, dict]:
    import copy

    return copy.deepcopy(trainer.agent.modules.state_dict()), copy.deepcopy(trainer.updater.optimizer.state_dict())


def _same(a, b) -> bool:
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_a_batch_without_replay_steps_changes_no_parameter_and_no_optimizer_state(tmp_path):
    trainer = plr_trainer(tmp_path / "none")
    try:
        batches = run_capturing_batches(trainer)  # three real updates: Adam has moments by now
        batch = batches[-1].clone()
        batch.set(GRADIENT_MASK_KEY, torch.zeros_like(batch[GRADIENT_MASK_KEY]))
        parameters, optimizer = _snapshot(trainer)
        assert optimizer["state"], "Adam must hold state for the check to mean something"
        stats = trainer.updater.update(batch)
        after_parameters, after_optimizer = _snapshot(trainer)
    finally:
        trainer.close()
    assert stats.gradient_steps == 0 and stats.gradient_fraction == 0.0
    assert _same(parameters, after_parameters)
    assert _same(optimizer, after_optimizer)


def test_robust_plr_rollouts_are_all_replay_or_all_exploration(tmp_path):
    """DCD's PLR⊥: one replay decision per rollout; an exploration rollout makes no gradient update."""
    trainer = Trainer(
        tiny(
            tmp_path / "cycles",
            teacher="robust_plr",
            max_updates=6,
            teacher_kwargs={"buffer_size": 8, "min_fill": 0.125, "replay_prob": 0.5},
        )
    )
    records = []
    update = trainer.updater.update

    def recording(batch):
        decision = trainer.teacher.rollout_replay
        before = _snapshot(trainer)[0]
        stats = update(batch)
        records.append((decision, batch.clone(), stats, _same(before, _snapshot(trainer)[0])))
        return stats

    trainer.updater.update = recording
    try:
        result = trainer.run()
    finally:
        trainer.close()
    decisions = [decision for decision, _, _, _ in records]
    assert decisions[0] is False  # the buffer is cold before the first rollout
    assert True in decisions and False in decisions[1:], decisions
    for decision, batch, stats, unchanged in records:
        started = batch["is_init"].squeeze(-1)[:, 1:]  # episodes started inside this rollout
        replay = batch["replay"].squeeze(-1)[:, 1:]
        if decision:
            assert replay[started].all()
            assert stats.gradient_steps > 0 and not unchanged
        else:
            assert not replay[started].any()
            assert stats.gradient_steps == 0 and unchanged
            assert not batch[GRADIENT_MASK_KEY].any()
    replay_rollouts = sum(bool(d) for d in decisions)
    assert trainer.gradient_updates == result["gradient_updates"] == replay_rollouts < result["updates"] == 6


def test_replay_mask_can_be_forced_off(tmp_path):
    trainer = Trainer(tiny(tmp_path / "off", teacher="robust_plr", replay_gradient_mask=False, max_updates=1))
    try:
        assert not trainer.mask_replays and trainer.episode_scores is not None
    finally:
        trainer.close()
    with pytest.raises(ValueError, match="flags replays"):
        Trainer(tiny(tmp_path / "forced", teacher="dr", fixed_task=[1.0], replay_gradient_mask=True))


# ------------------------------------------------------------------------- worker processes
@register_teacher
class RecordingTeacher(DomainRandomization):
    """Domain randomization that pins its own level seeds and records what it hands out and observes."""

    name = "recording_test_teacher"

    def __init__(self, space, *, seed=None):
        super().__init__(space, seed=seed)
        self.handed_out: list[tuple[tuple[float, ...], int]] = []
        self.observed: list[Episode] = []

    def sample_level(self):
        task = self.sample()
        level_seed = int(self.rng.integers(LEVEL_SEED_DRAW_BOUND))
        self.handed_out.append((tuple(float(x) for x in task), level_seed))
        return task, level_seed

    def observe(self, episode):
        super().observe(episode)
        self.observed.append(episode)


def test_two_workers_every_finished_episode_reaches_the_teacher_once_with_its_task(tmp_path):
    trainer = Trainer(
        tiny(
            tmp_path / "workers",
            teacher="recording_test_teacher",
            workers=2,
            ppo={"num_envs": 2, "rollout_length": 32, "epochs": 1},
        )
    )
    try:
        from gymnasium.vector import AsyncVectorEnv

        inner = trainer.vec.env.env  # the slot adapter's gymnasium vector env
        assert isinstance(inner, AsyncVectorEnv)
        pids = {process.pid for process in inner.processes}
        assert len(pids) == 2 and os.getpid() not in pids  # two real worker processes
        batches = run_capturing_batches(trainer)
        teacher = trainer.teacher
    finally:
        trainer.close()
    observed = teacher.observed
    finished = sum(int(b["next", "done"].sum()) for b in batches)
    assert finished >= 4 and len(observed) == finished  # 16-step episodes, 2 × 32 steps × 2 updates
    ids = [episode.episode_id for episode in observed]
    assert len(set(ids)) == len(ids), "an episode reached the teacher twice"
    handed = {seed: task for task, seed in teacher.handed_out}
    assert len(handed) == len(teacher.handed_out)
    for episode in observed:  # each finished episode carries the task handed out with its level
        assert episode.level_seed in handed
        assert tuple(episode.task.tolist()) == handed[episode.level_seed]
    # ... and the frames of each finished episode in the batches were played on that task
    by_id = {episode.episode_id: episode for episode in observed}
    for batch in batches:
        done = batch["next", "done"].squeeze(-1)
        for env, step in done.nonzero().tolist():
            episode = by_id[int(batch["episode_id"][env, step])]
            assert batch["task"][env, step].tolist() == episode.task.tolist()
    assert batches[0]["task"].shape[-1] == 1


def test_workers_must_match_num_envs(tmp_path):
    with pytest.raises(ValueError, match="workers=3"):
        tiny(tmp_path / "w", workers=3).resolve()
