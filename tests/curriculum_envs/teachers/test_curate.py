"""CURATE (curriculum_envs.teachers.curate and .curate_maths): Eq. 4-7 and App. B.1 by hand, and the teacher's behaviour."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from curriculum_envs.errors import CheckpointError
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import make_teacher, teacher_names
from curriculum_envs.teachers.base import Episode
from curriculum_envs.teachers.curate import Curate
from curriculum_envs.teachers.curate_maths import (
    automatic_hyperparameters,
    competence_reward,
    curriculum_reward,
    difficulty_penalty,
    discretized_gaussian_sample,
    distance_penalty,
    farthest_corner,
    orthogonal_distance,
    gaussian_factor,
    sample_gaussian,
)


def rooms_space(**kwargs) -> TaskSpace:
    return TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, **kwargs)


def box_space() -> TaskSpace:
    return TaskSpace([Axis("a", 0, 3, kind="int"), Axis("b", 0, 3, kind="int")], solved_threshold=8.0)


def continuous_space() -> TaskSpace:
    return TaskSpace([Axis("x", -1.0, 2.0), Axis("y", 0.0, 0.5)], solved_threshold=0.5)


def mixed_space() -> TaskSpace:
    return TaskSpace(
        [Axis("n", 0, 5, kind="int"), Axis("g", 0.1, 0.9), Axis("fixed", 2, 2, kind="int")],
        solved_threshold=0.6,
    )


def one_room_student(tasks: np.ndarray) -> np.ndarray:
    """Solves one-room tasks, fails the rest (the brief's synthetic student)."""
    return (np.atleast_2d(tasks)[:, 0] <= 1).astype(float)


def feed(teacher: Curate, student, steps: int, length: int = 10) -> list[list[float]]:
    """Agent-ignorant loop: play each sampled task at once and report its episode."""
    tasks = []
    for _ in range(steps):
        task = teacher.sample()
        tasks.append(task.tolist())
        teacher.observe(Episode(task, float(student(task)[0]), length))
    return tasks


# ---------------------------------------------------------------------- Eq. 5-7
def test_competence_reward_golden():
    assert competence_reward([0.35, 0.7, 1.0, 0.0, -0.7], 0.7).tolist() == [0.5, 0.0, 0.0, 0.0, -1.0]
    assert competence_reward(4.0, 8.0) == 0.5
    with pytest.raises(ValueError):
        competence_reward(0.1, 0.0)


def test_difficulty_penalty_golden():
    assert difficulty_penalty(np.array([3.0, 4.0]), np.zeros(2), 0.1) == pytest.approx(0.5)
    np.testing.assert_allclose(difficulty_penalty(np.array([[0.0, 0.0], [0.0, 2.0]]), np.zeros(2), 0.5), [0.0, 1.0])


def test_orthogonal_distance_golden_2d():
    theta_i, theta_t = np.zeros(2), np.array([2.0, 0.0])
    assert orthogonal_distance(np.array([1.0, 1.0]), theta_i, theta_t) == pytest.approx(1.0)
    assert orthogonal_distance(np.array([3.0, -4.0]), theta_i, theta_t) == pytest.approx(4.0)
    assert orthogonal_distance(np.array([1.0, 0.0]), np.zeros(2), np.array([1.0, 1.0])) == pytest.approx(
        1 / math.sqrt(2)
    )
    batch = orthogonal_distance(np.array([[5.0, 0.0], [1.0, 2.0]]), theta_i, theta_t)
    np.testing.assert_allclose(batch, [0.0, 2.0])
    # away from the origin: θ_i = (1, 1), θ_t = (3, 3), θ_j = (3, 1) is √2 off the diagonal
    assert orthogonal_distance(np.array([3.0, 1.0]), np.ones(2), np.full(2, 3.0)) == pytest.approx(math.sqrt(2))


def test_orthogonal_distance_is_safe_when_theta_t_equals_theta_i():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        value = orthogonal_distance(np.array([4.0, 5.0]), np.array([1.0, 1.0]), np.array([1.0, 1.0]))
    assert value == pytest.approx(5.0)


def test_distance_penalty_and_curriculum_reward_golden():
    assert distance_penalty(np.array([1.0, 1.0]), np.zeros(2), np.array([2.0, 0.0]), 0.25) == pytest.approx(0.25)
    thetas = np.array([[1.0, 1.0], [0.0, 0.0], [2.0, 0.0]])
    returns = [0.4, 1.0, 0.2]
    common = dict(solved_threshold=0.8, theta_e=np.zeros(2), theta_t=np.array([2.0, 0.0]))
    nu_diff = curriculum_reward(thetas, returns, lambda_theta=0.1, use_diff=True, **common)
    np.testing.assert_allclose(nu_diff, [0.5 - 0.1 * math.sqrt(2), 0.0, 0.25 - 0.2])
    nu_dist = curriculum_reward(thetas, returns, lambda_d=0.5, use_dist=True, theta_i=np.zeros(2), **common)
    np.testing.assert_allclose(nu_dist, [0.5 - 0.5, 0.0, 0.25])
    with pytest.raises(ValueError, match="θ_i"):
        curriculum_reward(thetas, returns, use_dist=True, **common)


# ---------------------------------------------------------------------- App. B.1
def test_automatic_hyperparameters_square_box():
    hp = automatic_hyperparameters(box_space())
    np.testing.assert_allclose(hp.mean0, [1.5, 1.5])
    np.testing.assert_allclose(np.diag(hp.cov0), [15 / 12, 15 / 12])  # 4 values: (n² − 1)/12
    np.testing.assert_allclose(hp.delta_mean, [0.3, 0.3])
    np.testing.assert_allclose(hp.cov_update, np.diag([0.36, 0.36]))
    assert hp.lambda_theta == pytest.approx(0.1 * 3 * math.sqrt(2))  # 0.1 · ‖θ_t − θ_e‖, as B.1 prints it
    assert hp.lambda_d == pytest.approx(0.5 / (3 / math.sqrt(2)))  # corner (3, 0) is 3/√2 off the line
    assert hp.corner.tolist() in ([3.0, 0.0], [0.0, 3.0])


def test_initial_update_starts_multiroom_in_one_room_as_in_app_f():
    # App. F: over 10 trials MultiRoom's initial curriculum was θ_i = 1.056 ± 0.073 (median
    # 1.000). A student that completes 1 room now and then (return 0.6, 10 % of the episodes) and
    # nothing else: with B.1's printed λ_θ = 0.1·‖θ_t − θ_e‖ the initial update lands there too
    # (the reciprocal reading gave a mean of 1.25 and a median of 1.14 here).
    ends = []
    for seed in range(10):
        luck = np.random.default_rng(seed + 100)
        teacher = Curate(rooms_space(), seed=seed)
        while teacher.updates == 0:
            task = teacher.sample()
            solved_by_chance = task[0] == 1 and luck.random() < 0.1
            teacher.observe(Episode(task, 0.6 if solved_by_chance else 0.0, 40))
        ends.append(float(teacher.theta_i[0]))
    assert np.median(ends) < 1.05 and np.mean(ends) < 1.12, ends


def test_automatic_hyperparameters_oblong_box():
    space = TaskSpace([Axis("a", 0.0, 4.0), Axis("b", 0.0, 2.0)])
    hp = automatic_hyperparameters(space)
    np.testing.assert_allclose(hp.delta_mean, [0.4, 0.2])
    np.testing.assert_allclose(np.diag(hp.cov_update), [0.64, 0.16])
    assert hp.lambda_theta == pytest.approx(0.1 * math.sqrt(20))
    # corner (4, 0): rejection from (2, 1)/√5 is (0.8, −1.6), of norm √3.2
    assert hp.lambda_d == pytest.approx(0.5 / math.sqrt(3.2))


def test_automatic_hyperparameters_1d_and_fixed_axes():
    hp = automatic_hyperparameters(rooms_space())
    assert hp.lambda_d == 0.0
    assert hp.lambda_theta == pytest.approx(0.3)
    np.testing.assert_allclose(hp.delta_mean, [0.3])
    np.testing.assert_allclose(hp.cov_update, [[0.36]])
    fixed = automatic_hyperparameters(mixed_space())
    assert fixed.cov_update[2, 2] == pytest.approx(1e-6)  # the floor of a zero-extent axis
    assert fixed.delta_mean[2] == 0.0
    np.linalg.cholesky(fixed.cov_update)
    np.linalg.cholesky(fixed.cov0)


def test_farthest_corner_local_search_beyond_sixteen_axes():
    space = TaskSpace([Axis(f"a{k}", 0.0, 1.0) for k in range(18)])
    corner = farthest_corner(space)
    # off the diagonal, a corner with k ones is √(k − k²/18) away: largest at k = 9
    assert corner.sum() == 9
    assert orthogonal_distance(corner, space.easiest, space.target_task) == pytest.approx(math.sqrt(4.5))


def test_discretized_gaussian_sample_keeps_continuous_draws_and_plays_valid_tasks():
    space = mixed_space()
    rng = np.random.default_rng(0)
    thetas, tasks = discretized_gaussian_sample(space, np.array([2.5, 0.5, 2.0]), np.diag([4.0, 1.0, 1e-6]), rng, 200)
    assert (thetas[:, 0] < 0).any() or (thetas[:, 0] > 5).any()  # unclipped continuous θ_j
    assert all(space.contains(task) for task in tasks)
    np.testing.assert_array_equal(tasks[:, 0], np.round(tasks[:, 0]))
    np.testing.assert_array_equal(tasks, space.discretize(thetas))


def test_gaussian_factor_golden_values():
    factor = gaussian_factor(np.array([[4.0, 2.0], [2.0, 3.0]]))
    np.testing.assert_allclose(factor, [[2.0, 0.0], [1.0, np.sqrt(2.0)]])  # Cholesky, by hand
    singular = np.array([[1.0, 1.0], [1.0, 1.0]])  # semi-definite: the eigen route
    np.testing.assert_allclose(gaussian_factor(singular) @ gaussian_factor(singular).T, singular, atol=1e-12)


def test_a_given_factor_gives_the_same_draws():
    mean, cov = np.array([1.0, -2.0]), np.array([[2.0, 0.3], [0.3, 0.5]])
    plain = sample_gaussian(mean, cov, np.random.default_rng(3), 50)
    given = sample_gaussian(mean, cov, np.random.default_rng(3), 50, factor=gaussian_factor(cov))
    np.testing.assert_array_equal(plain, given)


def test_sample_gaussian_handles_a_singular_covariance():
    draws = sample_gaussian(np.array([1.0, 2.0]), np.zeros((2, 2)), np.random.default_rng(0), 3)
    np.testing.assert_allclose(draws, [[1.0, 2.0]] * 3)


# -------------------------------------------------------------- the teacher
def test_registered_and_built_with_space_defaults():
    assert "curate" in teacher_names()
    space = rooms_space(teacher_defaults={"curate": {"samples_per_round": 4, "rounds": 3}})
    teacher = make_teacher("curate", space, seed=1)
    assert isinstance(teacher, Curate)
    assert (teacher.config.samples_per_round, teacher.config.rounds) == (4, 3)
    assert teacher.solved_threshold == 0.7


def test_constructor_validates_arguments():
    with pytest.raises(ValueError, match="solved threshold"):
        Curate(TaskSpace([Axis("rooms", 1, 4, kind="int")]))
    assert Curate(TaskSpace([Axis("rooms", 1, 4, kind="int")]), solved_threshold=0.3).solved_threshold == 0.3
    assert Curate(rooms_space(), sync_frames=4.194304e6).config.sync_frames == 4_194_304  # whole float
    for bad in ({"samples_per_round": 1}, {"epsilon": 0.0}, {"off_curriculum": 1.5}, {"rounds": 2.5}, {"eta_min": -1}):
        with pytest.raises(ValueError):
            Curate(rooms_space(), **bad)
    # a negative R_S (an env with negative returns): the error says why and where the fix is
    with pytest.raises(
        ValueError, match=r"R_S must be > 0, got -200.0: the competence reward R_j / R_S.*shift its rewards"
    ):
        Curate(TaskSpace([Axis("g", 2.0, 15.0)], solved_threshold=-200.0))


def test_initial_update_in_evaluator_mode_moves_towards_theta_e():
    means = []
    for seed in range(10):
        teacher = Curate(rooms_space(), seed=seed)
        teacher.set_evaluator(one_room_student)
        assert teacher.phase == "initial" and teacher.updates == 0
        task = teacher.sample()  # the whole initial update runs here
        assert rooms_space().contains(task)
        assert (teacher.updates, teacher.phase) == (1, "training")
        np.testing.assert_array_equal(teacher.theta_i, teacher.mean)
        assert teacher.mean[0] < 2.5  # left the centre μ_0 = 2.5 for the easy side
        means.append(teacher.mean[0])
    assert np.mean(means) < 1.75
    assert np.median(means) < 1.5


def test_agent_ignorant_initial_update_matches_evaluator_mode():
    evaluated = Curate(rooms_space(), seed=3)
    evaluated.set_evaluator(one_room_student)
    evaluated.sample()
    ignorant = Curate(rooms_space(), seed=3)
    steps = 0
    while ignorant.updates == 0:
        feed(ignorant, one_room_student, 1)
        steps += 1
    assert steps == 4 * 8  # N_r × N_s samples, each answered by its own episode
    np.testing.assert_allclose(ignorant.mean, evaluated.mean)
    np.testing.assert_allclose(ignorant.cov, evaluated.cov)


def test_agent_ignorant_matches_episodes_out_of_order():
    teacher = Curate(rooms_space(), seed=5)
    rng = np.random.default_rng(0)
    while teacher.updates == 0:
        batch = [teacher.sample() for _ in range(12)]  # 8 samples of the round, then π_c draws
        for k in rng.permutation(len(batch)):
            teacher.observe(Episode(batch[k], float(one_room_student(batch[k])[0]), 10))
    assert teacher.phase == "training"
    assert teacher.mean[0] < 2.5
    assert teacher.history[0][1].tolist() == teacher.theta_i.tolist()


def test_episodes_that_match_no_sample_do_not_count_as_returns():
    teacher = Curate(continuous_space(), seed=0)
    first = teacher.sample()
    assert teacher.pending_samples == 8
    other = np.array([1.234567, 0.1234567])  # a task of the space, but of no sample
    teacher.observe(Episode(other, 1.0, 10))
    assert teacher.pending_samples == 8
    teacher.observe(Episode(first, 0.0, 10))
    assert teacher.pending_samples == 7


def test_match_tolerance_accepts_float32_rounded_tasks():
    space = continuous_space()
    exact = Curate(space, seed=0)
    task = exact.sample()
    exact.observe(Episode(task.astype(np.float32).astype(np.float64), 0.0, 5))
    assert exact.pending_samples == 8
    tolerant = Curate(space, seed=0, match_tolerance=1e-6)
    task = tolerant.sample()
    tolerant.observe(Episode(task.astype(np.float32).astype(np.float64), 0.0, 5))
    assert tolerant.pending_samples == 7


def graded_student(skill: int):
    """Solves rooms ≤ skill, half-solves skill + 1, fails harder tasks."""

    def student(tasks: np.ndarray) -> np.ndarray:
        rooms = np.atleast_2d(tasks)[:, 0]
        return np.where(rooms <= skill, 1.0, np.where(rooms == skill + 1, 0.5, 0.0))

    return student


def test_solving_the_training_window_triggers_an_update_towards_theta_t():
    for seed in range(5):
        teacher = Curate(rooms_space(), seed=seed, window_frames=100)
        teacher.set_evaluator(graded_student(1))
        teacher.sample()
        before = teacher.mean[0]
        teacher.set_evaluator(graded_student(2))  # the agent got better: 2 rooms solved, 3 half
        for _ in range(9):
            teacher.observe(Episode(np.array([1.0]), 1.0, 10))
        assert teacher.updates == 1  # 90 < 100 frames: no window yet
        teacher.observe(Episode(np.array([1.0]), 1.0, 10))
        assert teacher.updates == 2 and teacher.last_rollout_return == 1.0
        assert teacher.mean[0] > before


def test_sync_update_starts_from_the_current_mean_in_agent_ignorant_mode():
    teacher = Curate(rooms_space(), seed=1, window_frames=10, sync_frames=50)
    feed(teacher, one_room_student, 32)
    mean = teacher.mean
    for _ in range(5):
        teacher.observe(Episode(np.array([4.0]), 0.0, 10))
    update = teacher.state_dict()["curate"]["update"]
    assert update["kind"] == "sync"
    assert update["mean"] == pytest.approx(mean.tolist())
    np.testing.assert_allclose(update["cov"], [[0.36]])


def test_sync_frames_trigger_an_update_without_solving():
    teacher = Curate(rooms_space(), seed=0, window_frames=10, sync_frames=100)
    teacher.set_evaluator(one_room_student)
    teacher.sample()
    for _ in range(9):
        teacher.observe(Episode(np.array([4.0]), 0.0, 10))
    assert teacher.updates == 1
    teacher.observe(Episode(np.array([4.0]), 0.0, 10))  # f − f_prev = 100 = Δf_sync
    assert teacher.updates == 2
    assert [frames for frames, _ in teacher.history] == [0, 100]


def test_no_trigger_while_an_agent_ignorant_update_is_in_progress():
    teacher = Curate(rooms_space(), seed=0, window_frames=10)
    feed(teacher, one_room_student, 32)
    assert teacher.phase == "training"
    mean = teacher.mean
    teacher.observe(Episode(np.array([1.0]), 1.0, 10))  # R_D = 1 ≥ R_S: a solve-triggered update
    assert teacher.phase == "updating"
    update = teacher.state_dict()["curate"]["update"]
    assert update["kind"] == "solved" and update["use_dist"] and not update["use_diff"]
    assert update["mean"] == pytest.approx(np.clip(mean + 0.3, 1, 4).tolist())  # μ + Δμ
    np.testing.assert_allclose(update["cov"], [[0.36]])  # Σ_u
    for _ in range(20):  # solved windows again, but no sample has been handed out: no new update
        teacher.observe(Episode(np.array([1.0]), 1.0, 10))
    assert (teacher.phase, teacher.updates) == ("updating", 1)
    feed(teacher, one_room_student, 2 * 8)
    assert (teacher.phase, teacher.updates) == ("training", 2)


def test_off_curriculum_draws_solved_tasks():
    teacher = Curate(rooms_space(), seed=0, off_curriculum=1.0)
    teacher.set_evaluator(one_room_student)
    tasks = [teacher.sample().tolist() for _ in range(20)]
    assert tasks == [[1.0]] * 20  # the only task seen solved


def random_student(seed: int):
    rng = np.random.default_rng(seed)
    return lambda tasks: rng.uniform(0.0, 1.0, size=np.atleast_2d(tasks).shape[0])


@pytest.mark.parametrize("make_space", [rooms_space, continuous_space, mixed_space, box_space])
def test_sampled_tasks_are_always_valid(make_space):
    space = make_space()
    teacher = Curate(space, seed=0, window_frames=20, sync_frames=40)
    tasks = feed(teacher, random_student(0), 300)
    assert teacher.updates >= 3
    for task in tasks:
        assert space.contains(task)
    ints = np.array(tasks)[:, space.integer_mask]
    np.testing.assert_array_equal(ints, np.round(ints))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), samples=st.integers(2, 6), evaluator=st.booleans())
def test_sampled_tasks_are_valid_for_any_seed(seed, samples, evaluator):
    space = mixed_space()
    teacher = Curate(space, seed=seed, samples_per_round=samples, window_frames=15, sync_frames=30)
    if evaluator:
        teacher.set_evaluator(random_student(seed))
    for task in feed(teacher, random_student(seed + 1), 80):
        assert space.contains(task)


def test_same_seed_same_sequence():
    runs = [feed(Curate(box_space(), seed=7, window_frames=20), graded_student(1), 150) for _ in range(2)]
    assert runs[0] == runs[1]
    assert feed(Curate(box_space(), seed=8, window_frames=20), graded_student(1), 150) != runs[0]


@pytest.mark.parametrize("cut", [0, 1, 5, 31, 32, 40, 47, 60])
def test_state_dict_round_trip_continues_identically(cut):
    space = box_space()
    original = Curate(space, seed=11, window_frames=20, sync_frames=60, off_curriculum=0.2)
    student = graded_student(1)
    feed(original, student, cut)
    state = json.loads(json.dumps(original.state_dict()))
    restored = Curate(space, seed=999, window_frames=20, sync_frames=60, off_curriculum=0.2)
    restored.load_state_dict(state)
    assert restored.describe() == original.describe()
    assert feed(restored, student, 120) == feed(original, student, 120)
    assert restored.state_dict() == original.state_dict()


def test_a_loaded_state_draws_from_its_own_covariance():
    # the teacher factors Σ once per update; a teacher that has drawn (and factored) its own Σ
    # must draw from the loaded one after load_state_dict
    space = box_space()
    original = Curate(space, seed=11, window_frames=20, sync_frames=60)
    feed(original, graded_student(1), 80)
    restored = Curate(space, seed=999, window_frames=20, sync_frames=60)
    feed(restored, graded_student(2), 35)
    assert original.phase == restored.phase == "training" and not np.allclose(restored.cov, original.cov)
    restored.load_state_dict(json.loads(json.dumps(original.state_dict())))
    assert feed(restored, graded_student(1), 120) == feed(original, graded_student(1), 120)


def test_state_dict_round_trip_in_evaluator_mode():
    space = rooms_space()
    original = Curate(space, seed=2, window_frames=10)
    original.set_evaluator(graded_student(1))
    feed(original, graded_student(1), 5)
    restored = Curate(space, seed=0, window_frames=10)
    restored.set_evaluator(graded_student(1))
    restored.load_state_dict(json.loads(json.dumps(original.state_dict())))
    assert feed(restored, graded_student(2), 50) == feed(original, graded_student(2), 50)
    assert restored.updates == original.updates > 1


def test_describe_and_history():
    teacher = Curate(rooms_space(), seed=0)
    summary = teacher.describe()
    assert summary["phase"] == "initial" and summary["updates"] == 0 and summary["theta_i"] is None
    teacher.set_evaluator(one_room_student)
    teacher.sample()
    summary = teacher.describe()
    assert summary["teacher"] == "curate"
    assert summary["mean"] == teacher.mean.tolist()
    assert summary["std"] == pytest.approx(np.sqrt(np.diag(teacher.cov)).tolist())
    assert summary["theta_i"] == teacher.theta_i.tolist()
    assert summary["last_eta"] is not None and summary["last_R_D"] is None
    json.dumps(summary)
    assert len(teacher.history) == teacher.updates == 1


def corrupt(state: dict, path: tuple, value) -> dict:
    state = json.loads(json.dumps(state))
    node = state
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return state


@pytest.mark.parametrize(
    "path, value, message",
    [
        (("curate",), KeyError, "'curate'"),
        (("curate", "mean"), [1.0, 2.0], "'mean'"),
        (("curate", "cov"), [[-1.0]], "'cov'"),
        (("curate", "updates"), -1, "'updates'"),
        (("curate", "config", "samples_per_round"), 16, "samples_per_round"),
        (("curate", "update", "kind"), "bogus", "'update.kind'"),
        (("curate", "update", "handed_out"), 99, "'update.handed_out'"),
        (("curate", "update", "tasks"), [[9.0]] * 8, "'update.tasks'"),
        (("curate", "solved_tasks"), [[0.5]], "'solved_tasks[0]'"),
        (("teacher",), "target", "not 'curate'"),
    ],
)
def test_malformed_states_are_rejected_and_change_nothing(path, value, message):
    teacher = Curate(rooms_space(), seed=0)
    feed(teacher, one_room_student, 3)
    good = teacher.state_dict()
    fresh = Curate(rooms_space(), seed=1)
    before = fresh.state_dict()
    with pytest.raises(CheckpointError, match=message.replace("[", r"\[").replace("]", r"\]")):
        fresh.load_state_dict(corrupt(good, path, value))
    assert fresh.state_dict() == before


def test_evaluator_with_the_wrong_number_of_returns_is_a_clear_error():
    teacher = Curate(rooms_space(), seed=0)
    before = teacher.state_dict()
    teacher.set_evaluator(lambda tasks: np.zeros(3))
    with pytest.raises(ValueError, match="3 returns for 8 tasks"):
        teacher.sample()
    assert teacher.state_dict() == before  # the failed update left no trace
    teacher.set_evaluator(one_room_student)
    teacher.sample()
    assert teacher.updates == 1


def test_non_finite_episode_return_is_refused():
    teacher = Curate(rooms_space(), seed=0)
    with pytest.raises(ValueError, match="finite"):
        teacher.observe(Episode(np.array([1.0]), float("nan"), 10))


def test_abandoned_evaluation_sample_is_offered_again():
    """A reset that cuts an episode short hands its task back; the round does not stall."""
    from curriculum_envs.teachers import Episode, make_teacher
    from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE

    teacher = make_teacher("curate", MULTIROOM_TASK_SPACE, seed=3)
    first = teacher.sample()
    second = teacher.sample()
    teacher.abandon(first)
    again = teacher.sample()
    np.testing.assert_array_equal(again, first)
    assert teacher.pending_samples == 8  # nothing returned yet, nothing lost
    # every sample of the round still gets its return and the round completes
    handed = [second, again] + [teacher.sample() for _ in range(6)]
    for task in handed:
        teacher.observe(Episode(task, 0.0, 10))
    assert teacher.pending_samples == 8  # the next round started with fresh samples
    teacher.abandon(np.array([9.0]))  # unknown task: ignored, no error


def test_a_restored_teacher_offers_again_the_samples_whose_returns_never_came():
    """A state saved while the round's θ_j were being played: in the restored (new) process those
    episodes do not exist, so the samples are offered again and the round can finish. On a
    continuous space no later episode ever matches them by chance."""
    space = TaskSpace([Axis("a", 0.0, 1.0), Axis("b", 0.0, 2.0)], solved_threshold=0.7)
    saved = make_teacher("curate", space, seed=0, samples_per_round=4, initial_rounds=1)
    in_flight = [saved.sample() for _ in range(3)]
    saved.observe(Episode(in_flight[1], episode_return=0.5, length=10))  # one of them came back
    restored = make_teacher("curate", space, seed=1, samples_per_round=4, initial_rounds=1)
    restored.load_state_dict(json.loads(json.dumps(saved.state_dict())))
    assert restored.pending_samples == 3
    offered = [restored.sample() for _ in range(3)]
    expected = [in_flight[0], in_flight[2], saved.sample()]  # the two lost ones first, then the unplayed one
    for task, want in zip(offered, expected):
        np.testing.assert_array_equal(task, want)
    for task in offered:
        restored.observe(Episode(task, episode_return=0.1, length=10))
    assert restored.updates == 1 and restored.phase == "training"


def test_reseeding_a_teacher_that_learned_nothing_replays_a_fresh_teachers_tasks():
    space = TaskSpace([Axis("a", 0.0, 1.0)], solved_threshold=0.7)
    fresh = make_teacher("curate", space, seed=0)
    expected = [fresh.sample() for _ in range(5)]
    teacher = make_teacher("curate", space, seed=7)
    [teacher.sample() for _ in range(5)]  # a round handed out, no return yet
    teacher.reseed(0)
    np.testing.assert_array_equal(np.stack([teacher.sample() for _ in range(5)]), np.stack(expected))
    teacher.observe(Episode(expected[0], episode_return=0.2, length=10))  # now it has learned something
    pending = teacher.pending_samples
    teacher.reseed(0)
    assert teacher.pending_samples == pending, "a reseed keeps a round that has returns"


def test_a_space_of_one_task_gets_a_curate_teacher_that_plays_it():
    """Every axis fixed (a domain with its variation switched off): the corner search had no axis
    to flip and crashed at construction; the other teachers already handled such a space."""
    single = TaskSpace([Axis("a", 3, 3, kind="int"), Axis("b", 0.5, 0.5)], solved_threshold=1.0)
    np.testing.assert_array_equal(farthest_corner(single), [3.0, 0.5])
    teacher = Curate(single, seed=0)
    for k in range(100):
        task = teacher.sample()
        np.testing.assert_array_equal(task, [3.0, 0.5])
        teacher.observe(Episode(task, float(k % 3), 100))
    assert teacher.updates >= 1


def test_lambda_readings_of_app_b1():
    """B.1 prints products; the bounded readings make the largest penalties 0.1 (L_diff at θ_t)
    and 0.5 (L_dist at θ_d). Defaults: printed λ_θ, bounded λ_d."""
    space = box_space()
    length, off_line = 3 * math.sqrt(2), 3 / math.sqrt(2)
    bounded = automatic_hyperparameters(space, theta_reading="bounded", d_reading="bounded")
    printed = automatic_hyperparameters(space, theta_reading="printed", d_reading="printed")
    assert bounded.lambda_theta * length == pytest.approx(0.1) and bounded.lambda_d * off_line == pytest.approx(0.5)
    assert printed.lambda_theta == pytest.approx(0.1 * length) and printed.lambda_d == pytest.approx(0.5 * off_line)
    teacher = Curate(space, seed=0, lambda_theta_reading="bounded", lambda_d_reading="printed")
    assert teacher.hyperparameters.lambda_theta == pytest.approx(bounded.lambda_theta)
    assert teacher.hyperparameters.lambda_d == pytest.approx(printed.lambda_d)
    default = Curate(space, seed=0).hyperparameters
    assert (default.lambda_theta, default.lambda_d) == (printed.lambda_theta, bounded.lambda_d)
    with pytest.raises(ValueError, match="lambda_theta_reading must be one of"):
        Curate(space, lambda_theta_reading="reciprocal")
