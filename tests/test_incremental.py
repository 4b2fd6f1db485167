"""Algorithm 3 (golden values worked by hand from the box) and the incremental-curriculum teacher."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from curriculum_envs.errors import CheckpointError
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.teachers import make_teacher
from curriculum_envs.teachers.base import Episode
from curriculum_envs.teachers.incremental import IncrementalCurriculum, generate_incremental_curriculum

MULTIROOM = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7, name="MultiRoom")


def _orthogonal_error(curriculum: np.ndarray, theta_e: np.ndarray, theta_t: np.ndarray) -> float:
    v_sp = theta_t - theta_e
    v = curriculum - theta_e
    perp = v - np.outer(v @ v_sp / (v_sp @ v_sp), v_sp)
    return float(np.linalg.norm(perp, axis=1).sum())


# ------------------------------------------------------------------ Algorithm 3, golden values
def test_multiroom_curriculum_is_one_to_four():
    # App. C: "The incremental curriculum for MiniGrid MultiRoom is {1, 2, 3, 4}."
    np.testing.assert_array_equal(generate_incremental_curriculum([1], [4], 1), [[1], [2], [3], [4]])


def test_square_staircase_worked_by_hand():
    # (0,0) → (3,3), Δ=1. N'_init = 1: axis 0 steps once to (1,0), θ'_SP becomes (1,1); axis 1
    # steps while θ'[1] ≤ θ'_SP[1], i.e. to (1,1) then (1,2), θ'_SP = (2,2); axis 0 to (2,2),
    # (3,2), then axis 1 to (3,3). Error Σ|a−b|/√2 = 3/√2. N'_init = 2 gives error 5/√2 and
    # N'_init = 3 gives 9/√2, so N'_init = 1 wins.
    expected = [[0, 0], [1, 0], [1, 1], [1, 2], [2, 2], [3, 2], [3, 3]]
    curriculum = generate_incremental_curriculum([0, 0], [3, 3], 1)
    np.testing.assert_array_equal(curriculum, expected)
    assert _orthogonal_error(curriculum, np.zeros(2), np.full(2, 3.0)) == pytest.approx(3 / np.sqrt(2))


def test_and_binds_the_whole_or_group_with_initial_increments():
    # (0,0) → (4,1): the N'_init = 2 candidate [(1,0),(2,0),(2,1),(3,1),(4,1)] has error 6/√17,
    # less than N'_init = 1 (7/√17), 3 (7/√17) and 4 (10/√17). Reading the condition as
    # "a or (b and c)" would let N' < N'_init push axis 0 past θ_t.
    expected = [[0, 0], [1, 0], [2, 0], [2, 1], [3, 1], [4, 1]]
    np.testing.assert_array_equal(generate_incremental_curriculum([0, 0], [4, 1], 1), expected)


def test_zero_extent_axis_is_skipped():
    inner = generate_incremental_curriculum([0, 0], [2, 2], 1)
    np.testing.assert_array_equal(inner, [[0, 0], [1, 0], [1, 1], [1, 2], [2, 2]])
    # A fixed middle axis stays at its value; the others follow the 2-D staircase.
    middle = generate_incremental_curriculum([0, 5, 0], [2, 5, 2], 1)
    np.testing.assert_array_equal(middle[:, [0, 2]], inner)
    assert (middle[:, 1] == 5).all()
    # A fixed first axis: N'_init ranges over the first axis that moves.
    first = generate_incremental_curriculum([7, 0, 0], [7, 2, 2], 1)
    np.testing.assert_array_equal(first[:, 1:], inner)
    assert (first[:, 0] == 7).all()


def test_no_extent_at_all_is_one_point():
    np.testing.assert_array_equal(generate_incremental_curriculum([2, 3], [2, 3], 1), [[2, 3]])


def test_non_unit_steps():
    # Scaling axis 0 by 2 and using Δ=(2,1) is the (0,0)→(2,2) unit case scaled.
    np.testing.assert_array_equal(
        generate_incremental_curriculum([0, 0], [4, 2], [2, 1]), [[0, 0], [2, 0], [2, 1], [2, 2], [4, 2]]
    )
    # A step that does not divide the extent: the last increment is clipped at θ_t.
    np.testing.assert_allclose(generate_incremental_curriculum([0], [1], 0.4).ravel(), [0, 0.4, 0.8, 1.0])
    # Floating-point steps land on θ_t in exactly ceil(extent / step) increments.
    c = generate_incremental_curriculum([0, 0], [1, 2], [0.1, 0.2])
    assert len(c) == 1 + 10 + 10
    np.testing.assert_array_equal(c[-1], [1, 2])
    np.testing.assert_allclose(c[:4], [[0, 0], [0.1, 0], [0.1, 0.2], [0.1, 0.4]])


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(0, 5), min_size=1, max_size=3).flatmap(
        lambda extent: st.tuples(
            st.just(extent),
            st.lists(st.integers(-3, 3), min_size=len(extent), max_size=len(extent)),
            st.lists(st.sampled_from([0.5, 1.0, 2.0]), min_size=len(extent), max_size=len(extent)),
        )
    )
)
def test_properties(case):
    extent, start, step = case
    theta_e = np.array(start, dtype=float)
    theta_t = theta_e + np.array(extent, dtype=float)
    step = np.array(step)
    c = generate_incremental_curriculum(theta_e, theta_t, step)
    np.testing.assert_array_equal(c[0], theta_e)
    np.testing.assert_array_equal(c[-1], theta_t)
    moves = np.diff(c, axis=0)
    # One axis per increment, by at most Δ_θ, never backwards.
    assert ((moves != 0).sum(axis=1) == 1).all()
    assert (moves >= 0).all() and (moves <= step + 1e-12).all()
    assert len(c) == 1 + int(np.ceil(np.array(extent) / step).sum())


def test_least_error_over_initial_increments():
    # N'_init = N_Δ[1] = 5 is the candidate that walks axis 0 to its end before axis 1 moves; the
    # least-error choice must beat it.
    theta_e, theta_t = np.zeros(2), np.array([5.0, 2.0])
    c = generate_incremental_curriculum(theta_e, theta_t, 1)
    walk = np.array([[i, 0] for i in range(6)] + [[5, 1], [5, 2]], dtype=float)
    assert _orthogonal_error(c, theta_e, theta_t) < _orthogonal_error(walk, theta_e, theta_t)


def test_invalid_inputs_raise():
    with pytest.raises(ValueError, match="θ_t must be at least θ_e"):
        generate_incremental_curriculum([2], [1], 1)
    with pytest.raises(ValueError, match="positive"):
        generate_incremental_curriculum([0], [1], 0)
    with pytest.raises(ValueError, match="equal length"):
        generate_incremental_curriculum([0, 0], [1], 1)
    with pytest.raises(RuntimeError, match="no end after"):
        generate_incremental_curriculum([0], [1000], 1, max_iterations=10)


# ------------------------------------------------------------------------------ the teacher
def _feed(teacher: IncrementalCurriculum, episode_return: float, n: int, length: int = 10) -> None:
    for _ in range(n):
        teacher.observe(Episode(task=teacher.stage_task, episode_return=episode_return, length=length))


def test_registered_with_alias():
    assert isinstance(make_teacher("incremental", MULTIROOM), IncrementalCurriculum)
    assert isinstance(make_teacher("ic", MULTIROOM, window_frames=5), IncrementalCurriculum)


def test_advances_only_when_window_mean_reaches_threshold():
    teacher = IncrementalCurriculum(MULTIROOM, window_frames=40)
    assert teacher.sample().tolist() == [1.0]
    _feed(teacher, 0.6, 4)  # a full window below R_S = 0.7: stay
    assert teacher.stage == 0
    _feed(teacher, 0.9, 3)  # window not full yet
    assert teacher.stage == 0
    _feed(teacher, 0.9, 1)  # full window at mean 0.9 ≥ R_S: advance
    assert teacher.stage == 1 and teacher.sample().tolist() == [2.0]
    for _ in range(10):
        _feed(teacher, 1.0, 4)
    assert teacher.stage == 3 and teacher.sample().tolist() == [4.0]  # stays at θ_t


def test_window_ignores_episodes_of_other_tasks():
    teacher = IncrementalCurriculum(MULTIROOM, window_frames=20)
    _feed(teacher, 1.0, 2)
    assert teacher.stage == 1
    for _ in range(10):  # stale episodes of stage 0 still in flight
        teacher.observe(Episode(task=np.array([1.0]), episode_return=1.0, length=10))
    assert teacher.stage == 1


def test_solved_threshold_override():
    teacher = IncrementalCurriculum(MULTIROOM, window_frames=10, solved_threshold=0.3)
    _feed(teacher, 0.35, 1)
    assert teacher.stage == 1
    no_threshold = TaskSpace([Axis("rooms", 1, 4, kind="int")])
    with pytest.raises(ValueError, match="solved threshold"):
        IncrementalCurriculum(no_threshold)
    IncrementalCurriculum(no_threshold, solved_threshold=0.5)


def test_off_curriculum_replays_passed_stages_only():
    teacher = IncrementalCurriculum(MULTIROOM, seed=0, window_frames=10, off_curriculum=0.5)
    assert {float(teacher.sample()[0]) for _ in range(50)} == {1.0}  # nothing passed yet
    _feed(teacher, 1.0, 2)
    assert teacher.stage == 2
    draws = np.array([teacher.sample()[0] for _ in range(400)])
    assert set(draws.tolist()) == {1.0, 2.0, 3.0}
    assert 0.4 < (draws == 3.0).mean() < 0.6


def test_integer_axes_give_valid_tasks():
    space = TaskSpace(
        [Axis("a", 0, 5, kind="int", step=2), Axis("b", 1, 3, kind="int"), Axis("c", 0.0, 1.0, step=0.3)],
        solved_threshold=0.5,
    )
    teacher = IncrementalCurriculum(space)
    for stage in teacher.stages:
        space.validate(stage)
    np.testing.assert_array_equal(teacher.stages[0], space.theta_e)
    np.testing.assert_array_equal(teacher.stages[-1], space.target_task)


def test_describe():
    teacher = IncrementalCurriculum(MULTIROOM, window_frames=10)
    _feed(teacher, 1.0, 1)
    info = teacher.describe()
    assert info["stage"] == 1 and info["stage_task"] == [2.0] and info["num_stages"] == 4
    assert info["teacher"] == "incremental" and info["episodes"] == 1


def test_state_dict_is_json_and_resumes_the_same_sequence():
    def play(teacher: IncrementalCurriculum, n: int, rng: np.random.Generator) -> list[float]:
        out = []
        for _ in range(n):
            task = teacher.sample()
            out.append(float(task[0]))
            teacher.observe(Episode(task=task, episode_return=float(rng.uniform(0.5, 1.0)), length=7))
        return out

    teacher = IncrementalCurriculum(MULTIROOM, seed=3, window_frames=30, off_curriculum=0.3)
    play(teacher, 25, np.random.default_rng(0))
    saved = json.loads(json.dumps(teacher.state_dict()))
    continued = play(teacher, 40, np.random.default_rng(1))

    resumed = IncrementalCurriculum(MULTIROOM, seed=99, window_frames=30, off_curriculum=0.3)
    resumed.load_state_dict(saved)
    assert play(resumed, 40, np.random.default_rng(1)) == continued
    assert resumed.describe() == teacher.describe()
    assert len(set(continued)) > 1  # the sequence did move through stages


def test_load_state_dict_rejects_other_curricula():
    teacher = IncrementalCurriculum(MULTIROOM)
    state = teacher.state_dict()
    other = IncrementalCurriculum(TaskSpace([Axis("rooms", 1, 4, kind="int", step=2)], solved_threshold=0.7))
    with pytest.raises(CheckpointError):
        other.load_state_dict(state)
    broken = json.loads(json.dumps(state))
    broken["incremental"]["stage"] = 9
    with pytest.raises(CheckpointError, match="stage"):
        teacher.load_state_dict(broken)
    del broken["incremental"]
    with pytest.raises(CheckpointError):
        teacher.load_state_dict(broken)
    other_window = IncrementalCurriculum(MULTIROOM, seed=1, window_frames=10)
    _feed(other_window, 1.0, 1)
    before = other_window.state_dict()
    with pytest.raises(CheckpointError, match="settings"):
        other_window.load_state_dict(state)  # saved with window_frames=8192
    assert other_window.state_dict() == before  # a rejected state changes nothing


def test_invalid_arguments():
    with pytest.raises(ValueError, match="window_frames"):
        IncrementalCurriculum(MULTIROOM, window_frames=0)
    with pytest.raises(ValueError, match="off_curriculum"):
        IncrementalCurriculum(MULTIROOM, off_curriculum=1.5)


def test_increment_overrides_the_axis_steps_as_app_c_does():
    """App. C keeps Δ_θ = 1 on every axis; a space whose axes declare wider steps gets it back
    with ``increment=1``, and the setting is part of what a checkpoint must match."""
    wide = TaskSpace([Axis("gap", 0, 9, kind="int", step=3), Axis("size", 1, 3, kind="int")], solved_threshold=1.0)
    assert set(IncrementalCurriculum(wide).stages[:, 0].tolist()) == {0.0, 3.0, 6.0, 9.0}  # the axis's step
    unit = IncrementalCurriculum(wide, increment=1)
    assert len(unit.stages) == 1 + 9 + 2  # one stage per unit increment of each axis
    assert (np.abs(np.diff(unit.stages, axis=0)).sum(axis=1) == 1).all()
    np.testing.assert_array_equal(
        IncrementalCurriculum(wide, increment=[3, 1]).stages, IncrementalCurriculum(wide).stages
    )
    assert make_teacher("ic", wide, increment=1).num_stages == 12  # through teacher_kwargs too
    with pytest.raises(CheckpointError):
        IncrementalCurriculum(wide).load_state_dict(unit.state_dict())
    for bad in (0, -1, [1, 2, 3], "one", float("nan")):
        with pytest.raises(ValueError, match="increment"):
            IncrementalCurriculum(wide, increment=bad)


def test_a_checkpoint_saved_before_increment_was_a_setting_still_loads():
    teacher = IncrementalCurriculum(MULTIROOM)
    _feed(teacher, 1.0, 1)
    state = json.loads(json.dumps(teacher.state_dict()))
    del state["config"]["increment"]
    fresh = IncrementalCurriculum(MULTIROOM)
    fresh.load_state_dict(state)
    assert fresh.state_dict() == teacher.state_dict()
