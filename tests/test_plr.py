"""Robust PLR: golden values of the weights, the buffer rule, replays, scores, checkpoints, wrappers."""

from __future__ import annotations

import doctest
import json

import numpy as np
import pytest

from curriculum_envs import CurriculumVectorEnv
from curriculum_envs.errors import CheckpointError
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE, ParametricMultiRoom
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import Episode, RobustPLR, make_teacher, teacher_names
from curriculum_envs.teachers.plr import PROCGEN_PLR_DEFAULTS
from curriculum_envs.teachers.plr_weights import (
    average_ranks,
    maxmc_score,
    neighbour_baseline,
    rank_weights,
    replacement_slot,
    replay_distribution,
    staleness_weights,
)

INTEGER = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7)
CONTINUOUS = TaskSpace([Axis("size", 0.0, 2.0, step=0.25), Axis("speed", -1.0, 1.0, step=0.5)], solved_threshold=0.7)
MIXED = TaskSpace(
    [Axis("rooms", 1, 6, kind="int"), Axis("size", 0.0, 1.0, step=0.1), Axis("fixed", 3.0, 3.0)], solved_threshold=0.7
)
SPACES = {"integer": INTEGER, "continuous": CONTINUOUS, "mixed": MIXED}


def test_module_doctests():
    import curriculum_envs.teachers.plr as plr_module
    import curriculum_envs.teachers.plr_weights as weights_module

    for module in (plr_module, weights_module):
        failures, tried = doctest.testmod(module)
        assert tried > 0 and failures == 0, module.__name__


# ------------------------------------------------------------------------------- weights
def test_rank_weights_hand_computed_buffer():
    # scores [0.5, 2.0, 1.0, 0.1] → ranks [3, 1, 2, 4]; β = 0.5 → h = rank^(−2) = [1/9, 1, 1/4, 1/16],
    # Σh = 205/144, so P_S = [16, 144, 36, 9] / 205.
    weights = rank_weights([0.5, 2.0, 1.0, 0.1], temperature=0.5)
    np.testing.assert_allclose(weights, np.array([16, 144, 36, 9]) / 205, rtol=1e-12)


def test_average_ranks_match_scipy_rankdata_with_ties():
    from scipy.stats import rankdata

    assert average_ranks(np.array([3.0, 1.0, 1.0])).tolist() == [3.0, 1.5, 1.5]
    assert average_ranks(np.array([])).shape == (0,)
    rng = np.random.default_rng(0)
    for size in (1, 2, 7, 50, 400, 4000):  # 4000: a full Procgen buffer (the sort is unstable)
        values = rng.integers(0, 6, size).astype(float) * 0.5  # many ties
        np.testing.assert_array_equal(average_ranks(values), rankdata(values, method="average"))
        values = rng.normal(size=size)
        np.testing.assert_array_equal(average_ranks(values), rankdata(values, method="average"))


def test_temperature_is_a_power_not_a_division():
    scores = [3.0, 2.0, 1.0]
    for beta in (0.1, 0.3, 1.0, 2.0):
        h = np.array([1.0, 2.0, 3.0]) ** (-1.0 / beta)
        np.testing.assert_allclose(rank_weights(scores, beta), h / h.sum(), rtol=1e-12)
    # Rank weights depend on the order only: rescaling the scores changes nothing.
    np.testing.assert_allclose(rank_weights([30.0, 20.0, 10.0], 0.3), rank_weights(scores, 0.3))


def test_rank_weights_extreme_temperatures_and_ties():
    tiny = rank_weights(np.arange(5000, dtype=float), temperature=1e-3)  # (1/rank)^1000 underflows
    assert np.isfinite(tiny).all() and tiny[-1] == pytest.approx(1.0) and tiny.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(rank_weights([1.0, 1.0, 1.0], 0.1), np.full(3, 1 / 3))
    # scores [3, 1, 1]: ranks [1, 2.5, 2.5] (tied levels share the average rank).
    h = np.array([1.0, 2.5**-2, 2.5**-2])
    np.testing.assert_allclose(rank_weights([3.0, 1.0, 1.0], 0.5), h / h.sum())
    assert rank_weights([7.0], 0.3).tolist() == [1.0]
    assert rank_weights([], 0.3).size == 0


def test_staleness_weights_normalized_and_safe():
    np.testing.assert_allclose(staleness_weights([3, 0, 1, 4]), [3 / 8, 0, 1 / 8, 4 / 8])
    np.testing.assert_allclose(staleness_weights([0, 0, 0, 0]), np.full(4, 0.25))  # no 0/0
    assert staleness_weights([0]).tolist() == [1.0]


def test_replay_distribution_mixes_score_and_staleness():
    p_s = np.array([16, 144, 36, 9]) / 205
    p_c = np.array([3, 0, 1, 4]) / 8
    p = replay_distribution([0.5, 2.0, 1.0, 0.1], [3, 0, 1, 4], temperature=0.5, staleness_coef=0.3)
    np.testing.assert_allclose(p, 0.7 * p_s + 0.3 * p_c, rtol=1e-12)
    assert p.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(replay_distribution([0.5, 2.0], [0, 0], 0.5, 1.0), [0.5, 0.5])
    assert replay_distribution([0.0], [0], 0.3, 0.3).tolist() == [1.0]  # a single level, never 0/0


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: rank_weights([1.0], 0.0), "temperature"),
        (lambda: rank_weights([1.0], -1.0), "temperature"),
        (lambda: rank_weights([np.nan], 0.3), "finite"),
        (lambda: staleness_weights([-1.0]), "non-negative"),
        (lambda: replay_distribution([1.0], [1.0], 0.3, 1.5), "staleness coefficient"),
        (lambda: replay_distribution([1.0, 2.0], [1.0], 0.3, 0.3), "staleness counts"),
    ],
)
def test_weight_functions_reject_bad_inputs(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_replacement_slot_rule():
    support, scores = [0.5, 0.1, 0.4], [2.0, 1.0, 0.5]
    assert replacement_slot(support, scores, 1.0) == 1  # equal score: replaces
    assert replacement_slot(support, scores, 1.5) == 1
    assert replacement_slot(support, scores, 0.99) is None  # lower than the least-supported slot
    assert replacement_slot([0.2, 0.2], [0.0, 5.0], 0.0) == 0  # ties in support: the first slot


def test_maxmc_fallback_score():
    assert maxmc_score(1.0, 0.25) == 0.75
    assert maxmc_score(0.4, 0.4) == 0.0


# ----------------------------------------------------------------------------- the teacher
def _fill(teacher: RobustPLR, levels: list[tuple[float, int, float]]) -> None:
    for task, seed, episode_return in levels:
        teacher.observe(Episode(np.array([task]), episode_return, 10, level_seed=seed))


def test_teacher_weights_match_the_pure_functions():
    teacher = RobustPLR(INTEGER, seed=0, buffer_size=4, temperature=0.5, staleness_coef=0.3, min_fill=1.0)
    _fill(teacher, [(1, 11, 0.2), (2, 12, 0.5), (3, 13, 0.0), (4, 14, 0.0)])
    for slot, score in enumerate([0.5, 2.0, 1.0, 0.1]):
        level = teacher.state.levels[slot]
        teacher.observe_score(Episode(np.array(level.task), 0.0, 10, level_seed=level.level_seed), score)
    state = json.loads(json.dumps(teacher.state_dict()))  # staleness [3, 0, 1, 4], set through a checkpoint
    state["plr"]["state"].update(samples=4, new_levels=4)
    for level, last in zip(state["plr"]["state"]["levels"], [1, 4, 3, 0]):
        level["last_sampled"] = last
    teacher.load_state_dict(state)
    np.testing.assert_allclose(teacher.staleness(), [3, 0, 1, 4])
    p_s = np.array([16, 144, 36, 9]) / 205
    np.testing.assert_allclose(teacher.replay_weights(), 0.7 * p_s + 0.3 * np.array([3, 0, 1, 4]) / 8)


def test_buffer_replaces_lowest_support_only_with_a_score_at_least_its_own():
    teacher = RobustPLR(INTEGER, seed=0, buffer_size=2, staleness_coef=0.0, min_fill=1.0)
    _fill(teacher, [(1, 1, 0.0), (2, 2, 0.0)])
    teacher.observe_score(Episode(np.array([1.0]), 0.0, 10, level_seed=1), 0.5)
    teacher.observe_score(Episode(np.array([2.0]), 0.0, 10, level_seed=2), 0.2)  # least support
    # a new level whose return-based score 0 − V̂ = 0 − 0 is below 0.2 stays out ...
    _fill(teacher, [(3, 3, 0.0)])
    assert [level.level_seed for level in teacher.levels] == [1, 2]
    # ... and enters once the learner scores it at least 0.2, in the least-supported slot.
    teacher.observe_score(Episode(np.array([3.0]), 1.0, 10, level_seed=3), 0.2)
    assert [level.level_seed for level in teacher.levels] == [1, 3]
    teacher.observe_score(Episode(np.array([4.0]), 1.0, 10, level_seed=4), 0.19)
    assert [level.level_seed for level in teacher.levels] == [1, 3]
    assert teacher.state.rejections == 1  # level 3 waited for its learner score: no early refusal


def test_admission_waits_for_the_learner_score_once_a_learner_reports_them():
    """A level returning 0.9 (return-based score 0.9 − V̂ high) with learner score 0 must not
    evict a buffer level whose learner score is 0.05: both are compared on the learner's scale."""
    teacher = RobustPLR(INTEGER, seed=0, buffer_size=2, staleness_coef=0.0, min_fill=1.0)
    _fill(teacher, [(1, 1, 0.0), (2, 2, 0.0)])
    teacher.observe_score(Episode(np.array([1.0]), 0.0, 10, level_seed=1), 0.5)
    teacher.observe_score(Episode(np.array([2.0]), 0.0, 10, level_seed=2), 0.05)
    newcomer = Episode(np.array([3.0]), 0.9, 10, level_seed=3)
    teacher.observe(newcomer)
    assert [level.level_seed for level in teacher.levels] == [1, 2]  # not offered on its return score
    teacher.observe_score(newcomer, 0.0)
    assert [level.level_seed for level in teacher.levels] == [1, 2]  # 0 < 0.05: refused
    better = Episode(np.array([4.0]), 0.0, 10, level_seed=4)
    teacher.observe(better)
    teacher.observe_score(better, 0.06)
    assert [level.level_seed for level in teacher.levels] == [1, 4]
    # without any learner score, the return-based score decides at once (a plain gym.make user)
    plain = RobustPLR(INTEGER, seed=0, buffer_size=2, min_fill=1.0)
    _fill(plain, [(1, 1, 0.0), (2, 2, 0.5)])
    assert len(plain.levels) == 2 and plain.state.learner_scores == 0


def test_replay_is_decided_once_per_rollout_when_the_learner_announces_rollouts():
    teacher = RobustPLR(INTEGER, seed=5, buffer_size=8, min_fill=0.5, replay_prob=0.5)
    rng = np.random.default_rng(0)
    teacher.begin_rollout()
    assert teacher.rollout_replay is False  # cold buffer: an exploration rollout
    decisions = []
    for rollout in range(200):
        kinds = []
        for _ in range(6):
            task, seed = teacher.sample_level()
            kinds.append(teacher.is_replay_level(seed))
            teacher.observe(Episode(task, float(rng.random()), 10, level_seed=seed))
        assert len(set(kinds)) == 1 and kinds[0] == teacher.rollout_replay  # all-replay or all-new
        decisions.append(teacher.rollout_replay)
        teacher.begin_rollout()
    warm = decisions[2:]
    assert 0.35 < np.mean(warm) < 0.65  # replay_prob 0.5 per rollout (± 3σ over 198 rollouts)
    state = json.loads(json.dumps(teacher.state_dict()))
    restored = RobustPLR(INTEGER, seed=5, buffer_size=8, min_fill=0.5, replay_prob=0.5)
    restored.load_state_dict(state)
    assert restored.rollout_replay == teacher.rollout_replay
    assert _drive(restored, 20) == _drive(teacher, 20)
    # "episode": begin_rollout changes nothing, every level is decided on its own
    per_episode = RobustPLR(INTEGER, seed=5, buffer_size=8, min_fill=0.5, replay_decision="episode")
    per_episode.begin_rollout()
    assert per_episode.rollout_replay is None


def test_return_based_score_without_learner():
    """MaxMC without a critic: S = max return on the level − V̂(θ), V̂ the mean return of the
    nearest earlier episodes (before the scored one joins them)."""
    teacher = RobustPLR(INTEGER, seed=0, buffer_size=4, score_function="maxmc")
    _fill(teacher, [(2, 5, 0.2)])  # no earlier episode: V̂ falls back to the level's mean, S = 0
    assert teacher.scores().tolist() == [0.0]
    _fill(teacher, [(2, 5, 1.0)])  # V̂(2) = 0.2 (the one earlier episode), S = 1.0 − 0.2
    _fill(teacher, [(3, 6, 0.4)])  # V̂(3) = mean(0.2, 1.0) = 0.6 (both at distance 1/3), S = 0.4 − 0.6
    assert teacher.scores().tolist() == pytest.approx([0.8, -0.2])
    _fill(teacher, [(1, 7, 0.9)] * 3 + [(1, 8, 0.3)])
    # V̂(1) over the 6 earlier episodes, k = 16 > 6: all of them: (0.2 + 1 + 0.4 + 3 × 0.9) / 6
    assert teacher.scores()[3] == pytest.approx(0.3 - 4.3 / 6)
    teacher.observe_score(Episode(np.array([3.0]), 0.4, 10, level_seed=6), 0.9)  # the learner overrides
    assert teacher.scores()[:2].tolist() == pytest.approx([0.8, 0.9])


def test_neighbour_baseline_against_brute_force():
    rng = np.random.default_rng(0)
    tasks, returns = rng.integers(0, 4, size=(200, 2)) / 3.0, rng.random(200)
    for k in (1, 5, 16, 500):
        for x in tasks[:20]:
            d = np.sum((tasks - x) ** 2, axis=1)
            radius = np.sort(d)[min(k, d.size) - 1]
            assert neighbour_baseline(tasks, returns, x, k) == pytest.approx(returns[d <= radius].mean())
    assert neighbour_baseline(np.zeros((0, 2)), np.zeros(0), np.zeros(2), 3) is None


def test_replay_probability_and_warm_up():
    teacher = RobustPLR(INTEGER, seed=3, buffer_size=20, replay_prob=0.5, min_fill=0.5)
    kinds, returns = [], np.random.default_rng(0)
    for _ in range(4000):
        task, seed = teacher.sample_level()
        replay = teacher.is_replay_level(seed)
        if replay:
            assert (tuple(task), seed) in {level.key for level in teacher.state.levels}
        was_warm = teacher.is_warm
        kinds.append((replay, was_warm))
        teacher.observe(Episode(task, float(returns.random()), 10, level_seed=seed))
    warm = [replay for replay, was_warm in kinds if was_warm]
    cold = [replay for replay, was_warm in kinds[:10]]
    assert not any(cold)  # no replay before 10 of 20 slots are filled
    assert abs(np.mean(warm) - 0.5) < 0.04  # ± 5σ of a binomial over ~4000 draws
    assert teacher.describe()["replay_fraction"] == pytest.approx(np.mean([r for r, _ in kinds]))


@pytest.mark.parametrize("kind", sorted(SPACES))
def test_every_space_kind(kind):
    space = SPACES[kind]
    teacher = RobustPLR(space, seed=1, buffer_size=10, min_fill=0.5)
    replays = 0
    for step in range(200):
        task, seed = teacher.sample_level()
        assert space.contains(task) and isinstance(seed, int)
        assert np.all(task[space.integer_mask] == np.round(task[space.integer_mask]))
        replays += teacher.is_replay_level(seed)
        teacher.observe(Episode(task, float(step % 3) / 2, 5, level_seed=seed))
    assert replays > 50 and len(teacher.levels) == 10


def _drive(teacher, steps: int, start: int = 0) -> list:
    out = []
    for step in range(start, start + steps):
        task, seed = teacher.sample_level()
        out.append((task.tolist(), seed, teacher.is_replay_level(seed)))
        episode = Episode(task, float(np.sin(step)) ** 2, 7, level_seed=seed, episode_id=step)
        teacher.observe(episode)
        if step % 3 == 0:
            teacher.observe_score(episode, float(step % 5))
    return out


def test_state_dict_json_round_trip_reproduces_next_samples():
    teacher = RobustPLR(MIXED, seed=5, buffer_size=12, min_fill=0.25)
    _drive(teacher, 60)
    state = json.loads(json.dumps(teacher.state_dict()))
    restored = RobustPLR(MIXED, seed=99, buffer_size=12, min_fill=0.25)
    restored.load_state_dict(state)
    assert restored.state_dict() == teacher.state_dict()
    assert _drive(restored, 80, start=60) == _drive(teacher, 80, start=60)


def test_bad_checkpoints_change_nothing():
    teacher = RobustPLR(INTEGER, seed=0, buffer_size=4)
    _drive(teacher, 10)
    before = teacher.state_dict()
    other = RobustPLR(INTEGER, seed=0, buffer_size=8)
    with pytest.raises(CheckpointError, match="settings"):
        other.load_state_dict(before)
    broken = json.loads(json.dumps(before))
    broken["plr"]["state"]["levels"][0]["task"] = [9.0]
    with pytest.raises(CheckpointError, match="not a task"):
        teacher.load_state_dict(broken)
    broken = json.loads(json.dumps(before))  # 2**64 + 1 would alias seed 1: one level twice
    broken["plr"]["state"]["levels"][0]["level_seed"] = 2**64 + 1
    with pytest.raises(CheckpointError, match=r"levels\[0\].level_seed' must be a level seed below 2\*\*63"):
        teacher.load_state_dict(broken)
    assert teacher.state_dict() == before


def test_determinism_by_seed():
    def make(seed):
        return RobustPLR(CONTINUOUS, seed=seed, buffer_size=8)

    assert _drive(make(7), 100) == _drive(make(7), 100)
    assert _drive(make(7), 30) != _drive(make(8), 30)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"temperature": 0}, "temperature"),
        ({"temperature": float("nan")}, "temperature"),
        ({"staleness_coef": 1.2}, "staleness_coef"),
        ({"replay_prob": -0.1}, "replay_prob"),
        ({"buffer_size": 0}, "buffer_size"),
        ({"buffer_size": 2.5}, "buffer_size"),
        ({"min_fill": 2}, "min_fill"),
        ({"score_function": "value"}, "score_function"),
        ({"replay_decision": "batch"}, "replay_decision must be one of"),
    ],
)
def test_bad_hyperparameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        RobustPLR(INTEGER, **kwargs)


def test_registered_names_and_domain_defaults():
    assert {"robust_plr", "plr", "accel", "alp_gmm"} <= set(teacher_names())
    plr = make_teacher("plr", MULTIROOM_TASK_SPACE)
    assert plr.name == "robust_plr"
    config = plr.config
    assert (config.score_function, config.temperature, config.staleness_coef) == ("positive_value_loss", 0.3, 0.3)
    assert (config.replay_prob, config.buffer_size) == (0.5, 4000)
    procgen = make_teacher("robust_plr", INTEGER, **PROCGEN_PLR_DEFAULTS).config
    assert (procgen.score_function, procgen.temperature, procgen.staleness_coef) == ("l1_value_loss", 0.1, 0.1)


# -------------------------------------------------------------------- through the wrapper
def test_multiroom_vector_env_replay_flags_and_score_channel():
    """Real MultiRoom: replays are flagged in info, learner scores reach the teacher's levels."""
    envs = CurriculumVectorEnv(
        [ParametricMultiRoom] * 2,
        teacher="robust_plr",
        teacher_kwargs={"buffer_size": 4, "min_fill": 0.5},
        seed=0,
    )
    teacher = envs.teacher
    assert isinstance(teacher, RobustPLR)
    obs, infos = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    finished = []  # (episode id, replay flag, task, level seed)
    for _ in range(2000):
        obs, rewards, term, trunc, infos = envs.step(rng.integers(0, 3, size=2))
        for i in np.flatnonzero(term | trunc):
            episode_id, replay = int(infos["finished_episode_id"][i]), bool(infos["replay"][i])
            finished.append((episode_id, replay, infos["episode_task"][i].tolist(), int(infos["level_seed"][i])))
        if len(finished) >= 16 and any(flag for _, flag, _, _ in finished):
            break
    envs.close()
    replayed = [item for item in finished if item[1]]
    assert replayed and len(replayed) < len(finished)
    assert all(seed >= 0 for _, _, _, seed in finished)
    # every replay is a level whose earlier episode finished before it (levels enter the buffer then)
    for k, (_, flag, task, seed) in enumerate(finished):
        if flag:
            assert (tuple(task), seed) in {(tuple(t), s) for _, _, t, s in finished[:k]}
    # before any report, every level is ranked by the return-based fallback score
    assert all(level.learner_score is None for level in teacher.levels)
    assert teacher.scores().tolist() == [level.return_score for level in teacher.levels]
    ids = [episode_id for episode_id, *_ in finished]
    scores = [0.1 * (k + 1) for k in range(len(ids))]
    assert envs.report_scores(ids, scores) == len(ids)
    assert teacher.state.learner_scores == len(ids)
    latest = {}
    for (_, _, task, seed), score in zip(finished, scores):
        latest[(tuple(task), seed)] = score
    for level in teacher.levels:
        if level.key in latest:
            assert level.learner_score == pytest.approx(latest[level.key])
    assert envs.report_scores(ids[:1], [1.0]) == 0  # already reported: ignored


def test_array_mirrors_stay_equal_to_the_levels():
    """The vectorized S_i / staleness mirrors agree with the buffer's levels after replacements."""
    teacher = RobustPLR(MIXED, seed=2, buffer_size=6, min_fill=0.5)
    _drive(teacher, 300)
    assert teacher.state.insertions > 6  # the buffer has been through replacements
    levels = teacher.levels
    np.testing.assert_array_equal(teacher.scores(), [level.score for level in levels])
    np.testing.assert_array_equal(teacher.staleness(), [teacher.state.samples - level.last_sampled for level in levels])
    expected = replay_distribution([level.score for level in levels], teacher.staleness(), 0.3, 0.3)
    np.testing.assert_allclose(teacher.replay_weights(), expected)


def test_abandon_forgets_the_handout_of_that_level_not_another_of_the_same_task():
    space = TaskSpace([Axis("x", 0, 0, kind="int")])  # one task: every handout has the same θ
    teacher = RobustPLR(space, seed=0, buffer_size=8)
    (task_a, seed_a), (task_b, seed_b) = teacher.sample_level(), teacher.sample_level()
    assert task_a.tolist() == task_b.tolist() and seed_a != seed_b
    teacher.abandon(task_b, seed_b)
    assert [h.level_seed for h in teacher.state.outstanding] == [seed_a]
    teacher.abandon(task_a)  # without a seed: the oldest handout of the task
    assert teacher.state.outstanding == []


def test_an_offered_fresh_seed_names_the_next_new_level_only():
    """offer_fresh_seed: the env's ready seed becomes the next *new* level's seed; a replay
    keeps its own, and the offer holds for one sample_level call."""
    space = TaskSpace([Axis("x", 0, 3, kind="int")], solved_threshold=1.0)
    plr = RobustPLR(space, seed=0, buffer_size=2, min_fill=1.0, replay_prob=1.0)
    plr.offer_fresh_seed(777)
    task, seed = plr.sample_level()
    assert seed == 777 and not plr.is_replay_level(seed)
    plr.observe(Episode(task, 1.0, 10, seed, 0))
    _, unoffered = plr.sample_level()  # the offer was used up: a seed drawn by the teacher
    assert unoffered != 777
    plr.observe(Episode(_, 0.5, 10, unoffered, 1))
    assert plr.is_warm
    plr.offer_fresh_seed(888)
    task, seed = plr.sample_level()  # replay_prob 1: a buffer level, with its own seed
    assert plr.is_replay_level(seed) and seed in (777, unoffered)
    assert plr._offered_seed is None  # not left for a later new level
    twin = RobustPLR(space, seed=0)
    twin.offer_fresh_seed(5)
    assert twin.sample_level()[1] == 5
    assert make_teacher("curate", space, seed=0).offer_fresh_seed(5) is None  # the default ignores it
