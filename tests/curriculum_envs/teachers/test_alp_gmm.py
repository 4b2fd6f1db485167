"""ALP-GMM: ALP against a brute-force nearest neighbour, bootstrap, refits, rounding, checkpoints."""

from __future__ import annotations

import doctest
import json
import math

import numpy as np
import pytest

import curriculum_envs.teachers.alp_gmm as alp_gmm_module
from curriculum_envs.errors import CheckpointError
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import ALPGMM, Episode, make_teacher
from curriculum_envs.teachers.alp_gmm import (
    MIN_ALP_HISTORY,
    absolute_learning_progress,
    fit_alp_gmm,
    nearest_previous,
    sample_mixture_task,
)

INTEGER = TaskSpace([Axis("rooms", 1, 4, kind="int"), Axis("doors", 0, 5, kind="int")], solved_threshold=0.7)
CONTINUOUS = TaskSpace([Axis("size", 0.0, 2.0), Axis("speed", -1.0, 1.0)], solved_threshold=0.7)
MIXED = TaskSpace(
    [Axis("rooms", 1, 6, kind="int"), Axis("size", 0.0, 10.0), Axis("fixed", 3.0, 3.0)], solved_threshold=0.7
)
SPACES = {"integer": INTEGER, "continuous": CONTINUOUS, "mixed": MIXED}
SMALL = {"fit_rate": 40, "components": [2, 3]}


def brute_force_alp(tasks: list[list[float]], rewards: list[float], min_history: int) -> list[float]:
    """The definition, with plain Python loops: |r_n − r_m|, m the nearest earlier task (latest on ties)."""
    alps = []
    for n, (task, reward) in enumerate(zip(tasks, rewards)):
        if n < min_history:
            alps.append(0.0)
            continue
        best, best_distance = None, math.inf
        for m in range(n):
            distance = math.sqrt(sum((a - b) ** 2 for a, b in zip(task, tasks[m])))
            if distance <= best_distance:
                best, best_distance = m, distance
        alps.append(abs(reward - rewards[best]))
    return alps


def test_module_doctests():
    failures, tried = doctest.testmod(alp_gmm_module)
    assert tried > 0 and failures == 0


@pytest.mark.parametrize("min_history", [1, MIN_ALP_HISTORY])
def test_alp_matches_brute_force_nearest_neighbour(min_history):
    rng = np.random.default_rng(0)
    tasks = rng.random((120, 3))
    tasks[60:70] = tasks[10:20]  # exact repeats: ties go to the latest earlier task
    rewards = rng.random(120)
    expected = brute_force_alp(tasks.tolist(), rewards.tolist(), min_history)
    np.testing.assert_allclose(absolute_learning_progress(tasks, rewards, min_history=min_history), expected)


def test_nearest_previous_ties_and_empty():
    assert nearest_previous(np.zeros((0, 2)), np.zeros(2)) is None
    assert nearest_previous(np.array([[0.0], [1.0], [0.0]]), np.array([0.2])) == 2


@pytest.mark.parametrize("kind", sorted(SPACES))
def test_teacher_alp_equals_brute_force_on_normalized_tasks(kind):
    space = SPACES[kind]
    teacher = ALPGMM(space, seed=1, **SMALL)
    rng = np.random.default_rng(1)
    tasks, rewards = [], []
    for _ in range(90):
        task = teacher.sample()
        reward = float(rng.random())
        teacher.observe(Episode(task, reward, 10))
        tasks.append(space.normalize(task).tolist())
        rewards.append(reward)
    _, _, alps = teacher.history
    np.testing.assert_allclose(alps, brute_force_alp(tasks, rewards, MIN_ALP_HISTORY))


def test_bootstrap_is_uniform_then_periodic_refits():
    teacher = ALPGMM(CONTINUOUS, seed=0, fit_rate=30, bootstrap=50, components=[2, 3])
    fits_at = []
    for episode in range(1, 131):
        task = teacher.sample()
        if episode <= 50:
            assert teacher.mixture is None  # bootstrap: uniform tasks, no mixture yet
        teacher.observe(Episode(task, float(task[0] < 1.0), 10))
        if teacher.fits > len(fits_at):
            fits_at.append(episode)
    # the first fit once the bootstrap is over (at a multiple of fit_rate), then every fit_rate episodes
    assert fits_at == [60, 90, 120]
    assert teacher.describe()["components"] in (2, 3)


def test_samples_follow_the_high_alp_region():
    """Learning progress only where size < 0.5: after a fit, most GMM samples land there."""
    space = TaskSpace([Axis("size", 0.0, 1.0)], solved_threshold=0.7)
    teacher = ALPGMM(space, seed=3, fit_rate=200, components=[2, 3, 4], random_task_ratio=0.0)
    rng = np.random.default_rng(3)
    for _ in range(200):
        task = teacher.sample()
        reward = float(rng.random()) if task[0] < 0.5 else 0.0  # noisy (high ALP) vs flat (zero ALP)
        teacher.observe(Episode(task, reward, 10))
    assert teacher.fits == 1
    samples = np.array([teacher.sample()[0] for _ in range(400)])
    assert np.mean(samples < 0.5) > 0.8


@pytest.mark.parametrize("kind", sorted(SPACES))
def test_every_space_kind_samples_valid_tasks_integer_axes_rounded(kind):
    space = SPACES[kind]
    teacher = ALPGMM(space, seed=2, **SMALL)
    for step in range(160):
        task = teacher.sample()
        assert space.contains(task)
        assert np.all(task[space.integer_mask] == np.round(task[space.integer_mask]))
        teacher.observe(Episode(task, float(step % 5) / 4, 10))
    assert teacher.fits == 4
    gmm_tasks = np.array([sample_mixture_task(space, teacher.mixture, teacher.rng) for _ in range(100)])
    assert all(space.contains(task) for task in gmm_tasks)


def test_fit_keeps_the_lowest_aic_and_drops_sizes_above_the_data():
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.normal(0.2, 0.02, (50, 2)), rng.normal(0.8, 0.02, (50, 2))])
    mixture = fit_alp_gmm(points, [1, 2, 500], seed=0)
    assert mixture.components == 2
    with pytest.raises(ValueError, match="no candidate"):
        fit_alp_gmm(points[:3], [5], seed=0)


def _drive(teacher, steps, start=0):
    out = []
    for step in range(start, start + steps):
        task = teacher.sample()
        out.append(task.tolist())
        teacher.observe(Episode(task, float(np.sin(step)) ** 2, 10))
    return out


def test_state_dict_json_round_trip_reproduces_next_samples():
    teacher = ALPGMM(MIXED, seed=4, **SMALL)
    _drive(teacher, 100)
    assert teacher.fits == 2
    state = json.loads(json.dumps(teacher.state_dict()))
    restored = ALPGMM(MIXED, seed=0, **SMALL)
    restored.load_state_dict(state)
    assert restored.state_dict() == teacher.state_dict()
    assert _drive(restored, 60, 100) == _drive(teacher, 60, 100)


def test_determinism_and_bad_checkpoints():
    assert _drive(ALPGMM(INTEGER, seed=5, **SMALL), 90) == _drive(ALPGMM(INTEGER, seed=5, **SMALL), 90)
    teacher = ALPGMM(INTEGER, seed=5, **SMALL)
    _drive(teacher, 45)
    state = json.loads(json.dumps(teacher.state_dict()))
    with pytest.raises(CheckpointError, match="settings"):
        ALPGMM(INTEGER, seed=5, fit_rate=41, components=[2, 3]).load_state_dict(state)
    broken = json.loads(json.dumps(state))
    broken["alp_gmm"]["alps"][0] = -1.0
    before = teacher.state_dict()
    with pytest.raises(CheckpointError, match="negative"):
        teacher.load_state_dict(broken)
    assert teacher.state_dict() == before


def test_reward_range_normalizes_returns():
    teacher = ALPGMM(CONTINUOUS, seed=0, reward_range=(-100, 300), **SMALL)
    assert teacher.normalize_reward(100.0) == 0.5 and teacher.normalize_reward(1000.0) == 1.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"fit_rate": 1}, "fit_rate"),
        ({"bootstrap": -1}, "bootstrap"),
        ({"random_task_ratio": 1.5}, "random_task_ratio"),
        ({"components": []}, "components"),
        ({"components": [300]}, "components"),
        ({"criterion": "loglik"}, "criterion"),
        ({"history_size": 10}, "history_size"),
        ({"reward_range": (1, 1)}, "reward_range"),
        ({"reg_covar": 0}, "reg_covar"),
    ],
)
def test_bad_hyperparameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ALPGMM(CONTINUOUS, **kwargs)


def test_registered_with_alias():
    assert make_teacher("alpgmm", CONTINUOUS, seed=0).name == "alp_gmm"


def test_history_cap_limits_the_neighbour_search_to_the_last_episodes():
    space = TaskSpace([Axis("size", 0.0, 1.0)], solved_threshold=0.7)
    teacher = ALPGMM(space, seed=0, fit_rate=20, components=[2], history_size=25)
    rng = np.random.default_rng(0)
    tasks, rewards, alps = [], [], []
    for _ in range(130):  # crosses the internal compaction (at 2 × history_size rows) twice
        task = teacher.sample()
        reward = float(rng.random())
        teacher.observe(Episode(task, reward, 10))
        x = space.normalize(task).tolist()
        window_tasks, window_rewards = tasks[-25:], rewards[-25:]
        alps.append(brute_force_alp(window_tasks + [x], window_rewards + [reward], MIN_ALP_HISTORY)[-1])
        tasks.append(x)
        rewards.append(reward)
    history_tasks, history_rewards, history_alps = teacher.history
    assert history_tasks.shape == (25, 1)
    np.testing.assert_allclose(history_tasks[:, 0], np.array(tasks[-25:])[:, 0])
    np.testing.assert_allclose(history_alps, alps[-25:])
