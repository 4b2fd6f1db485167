"""The simulated student, its driver, and the teacher comparisons the project requires of CURATE.

Budgets (one update = 32 episodes × 256 frames, as MultiRoom's PPO update): the 1-D
MultiRoom-like space gets 250 updates, where the incremental curriculum needs about 70, CURATE
75-95, domain randomization about 210 and target-only never gets off zero; the 2-D space gets 300,
where incremental needs about 140, CURATE 130-250 and domain randomization about 470. Runs are
cached and shared between the CURATE tests, which dominate the time (about 1 s per 2-D run).
"""

from __future__ import annotations

import functools
import importlib.util

import numpy as np
import pytest
from scipy.stats import spearmanr

from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.student import (
    CurriculumRun,
    SimulatedStudent,
    compare_teachers,
    run_curriculum,
    simulated_teacher_kwargs,
    summarize_updates,
)
from curriculum_envs.teachers import Teacher, make_teacher

MULTIROOM = TaskSpace(
    [Axis("rooms", 1, 4, kind="int", description="number of rooms")], solved_threshold=0.7, name="MultiRoom"
)
SQUARE = TaskSpace([Axis("size", 0.0, 10.0), Axis("speed", 0.0, 5.0, step=0.5)], solved_threshold=0.7, name="square")
SPACES = {"multiroom": MULTIROOM, "square": SQUARE}
SIZES = {"episodes_per_update": 32, "episode_length": 256}
SEEDS = (0, 1, 2)
SEEDS_2D = (0, 1)
BUDGET_1D = 250
BUDGET_2D = 300

curate_available = pytest.mark.skipif(
    importlib.util.find_spec("curriculum_envs.teachers.curate") is None,
    reason="curriculum_envs/teachers/curate.py is not in this checkout yet",
)


def _run(name: str, space: TaskSpace, seed: int, budget: int, *, use_evaluator: bool = False) -> CurriculumRun:
    teacher = make_teacher(name, space, seed=seed, **simulated_teacher_kwargs(name, **SIZES))
    return run_curriculum(
        teacher, SimulatedStudent(space, seed=seed), max_updates=budget, use_evaluator=use_evaluator, **SIZES
    )


# ------------------------------------------------------------------------------ the student
def test_return_falls_with_difficulty():
    student = SimulatedStudent(MULTIROOM, seed=0)
    expected = student.expected_returns([[1], [2], [3], [4]])
    assert (np.diff(expected) < 0).all()
    assert expected[0] < MULTIROOM.solved_threshold  # nothing is solved at the start
    # Also after some training, and on every axis of a 2-D space.
    square = SimulatedStudent(SQUARE, seed=0, initial_skill=0.4)
    grid = np.linspace(0, 1, 6)
    for axis in range(2):
        tasks = np.tile([5.0, 2.5], (6, 1))
        tasks[:, axis] = SQUARE.low[axis] + grid * (SQUARE.high[axis] - SQUARE.low[axis])
        assert (np.diff(square.expected_returns(tasks)) < 0).all()


def test_played_returns_are_noisy_clipped_and_seeded():
    a, b = SimulatedStudent(MULTIROOM, seed=5), SimulatedStudent(MULTIROOM, seed=5)
    tasks = np.array([[1.0]] * 200 + [[4.0]] * 200)
    ra, rb = a.returns(tasks), b.returns(tasks)
    np.testing.assert_array_equal(ra, rb)
    assert ra.min() >= 0.0 and ra.max() <= 1.0
    assert abs(ra[:200].mean() - a.expected_returns([[1]])[0]) < 0.02
    assert ra[:200].std() > 0.01
    assert ra.shape == (400,)


def test_training_raises_returns_near_the_task_more_than_far_above():
    student = SimulatedStudent(MULTIROOM, seed=0)
    probe = np.array([[1.0], [2.0], [4.0]])
    before = student.expected_returns(probe)
    for _ in range(15):
        student.train(np.ones((32, 1)))
    gain = student.expected_returns(probe) - before
    assert gain[0] > gain[1] > gain[2] >= 0
    assert gain[0] > 0.2 and gain[2] < 1e-3


def test_gain_is_largest_just_beyond_the_frontier():
    space = TaskSpace([Axis("x", 0.0, 1.0)], solved_threshold=0.7)
    student = SimulatedStudent(space, seed=0, initial_skill=0.4)
    x = np.linspace(0.0, 1.0, 101)[:, None]
    gains = student.gains(x)[:, 0]
    peak = float(x[np.argmax(gains), 0])
    assert 0.4 <= peak <= 0.45
    assert gains[70] < 0.5 * gains.max()  # falls with the distance beyond the frontier
    assert gains[100] < 0.01 * gains.max()  # far beyond: teaches (almost) nothing
    assert gains[0] < 0.01 * gains.max()  # well inside: teaches (almost) nothing


def test_fixed_axes_do_not_matter():
    space = TaskSpace([Axis("rooms", 1, 4, kind="int"), Axis("fixed", 2.0, 2.0)], solved_threshold=0.7)
    student = SimulatedStudent(space, seed=0)
    one_d = SimulatedStudent(MULTIROOM, seed=0)
    np.testing.assert_allclose(student.expected_returns([[1, 2], [3, 2]]), one_d.expected_returns([[1], [3]]))


def test_student_validates_shapes_and_arguments():
    student = SimulatedStudent(SQUARE, seed=0)
    with pytest.raises(ValueError, match="shape"):
        student.expected_returns(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="width"):
        SimulatedStudent(SQUARE, width=0)
    with pytest.raises(TypeError):
        SimulatedStudent("not a space")  # type: ignore[arg-type]


# ------------------------------------------------------------------------------ the driver
def test_run_records_every_update_and_stops_when_solved():
    run = _run("incremental", MULTIROOM, 0, BUDGET_1D)
    assert run.solved and run.teacher == "incremental"
    n = run.num_updates
    assert run.updates_to_solve == n
    assert run.target_returns[-1] >= 0.7 > run.target_returns[:-1].max()
    assert len(run.tasks) == n and run.tasks[0].shape == (32, 1)
    assert run.mean_tasks.shape == (n, 1) and run.std_tasks.shape == (n, 1)
    np.testing.assert_allclose(run.mean_tasks[:, 0], [t.mean() for t in run.tasks])
    assert run.frames == n * 32 * 256
    # The incremental curriculum walks 1, 2, 3, 4 and never back.
    assert (np.diff(run.mean_tasks[:, 0]) >= 0).all()
    assert run.mean_tasks[0, 0] == 1 and run.mean_tasks[-1, 0] == 4


def test_unsolved_run_uses_the_whole_budget():
    run = _run("target", MULTIROOM, 0, 30)
    assert not run.solved and run.updates_to_solve is None and run.num_updates == 30


def test_summarize_counts_failures_as_the_budget():
    stats = summarize_updates([10, None, 30], 100)
    assert stats["success_rate"] == pytest.approx(2 / 3)
    assert stats["mean"] == pytest.approx(140 / 3)
    assert stats["median"] == 30 and stats["max"] == 100 and stats["min"] == 10


def test_baselines_order_on_multiroom():
    # Easiest-to-hardest beats uniform, which beats training on θ_t alone (which never solves).
    results = compare_teachers(
        MULTIROOM, ["incremental", "domain_randomization", "target"], SEEDS, max_updates=BUDGET_1D, **SIZES
    )
    ic, dr, nc = (results[n] for n in ("incremental", "domain_randomization", "target"))
    assert ic["success_rate"] == 1.0 and dr["success_rate"] == 1.0 and nc["success_rate"] == 0.0
    assert ic["max"] < dr["min"]


def test_compare_teachers_takes_one_name_and_one_seed_as_such():
    """A string is one teacher name (not the teachers 'c', 'u', ...), an int one seed; the
    results equal those of the one-element lists."""
    one = compare_teachers(MULTIROOM, "incremental", 0, max_updates=5, **SIZES)
    listed = compare_teachers(MULTIROOM, ["incremental"], [0], max_updates=5, **SIZES)
    assert list(one) == ["incremental"] and one == listed
    with pytest.raises(ValueError, match="at least one teacher name"):
        compare_teachers(MULTIROOM, [], [0], max_updates=5, **SIZES)
    with pytest.raises(ValueError, match="at least one seed"):
        compare_teachers(MULTIROOM, "incremental", [], max_updates=5, **SIZES)


# ------------------------------------------------------------------------------ CURATE
FRAMES_PER_UPDATE = SIZES["episodes_per_update"] * SIZES["episode_length"]


@functools.lru_cache(maxsize=None)
def _cached(name: str, space_key: str, seed: int, budget: int, use_evaluator: bool) -> tuple[CurriculumRun, Teacher]:
    """One run per configuration, shared by the tests below (CURATE runs dominate the time)."""
    space = SPACES[space_key]
    teacher = make_teacher(name, space, seed=seed, **simulated_teacher_kwargs(name, **SIZES))
    student = SimulatedStudent(space, seed=seed)
    run = run_curriculum(teacher, student, max_updates=budget, use_evaluator=use_evaluator, **SIZES)
    return run, teacher


def _after_initial_update(run: CurriculumRun, teacher: Teacher) -> np.ndarray:
    """The per-update mean tasks from the first update played after the initial UPDATECURRICULUM.

    With an evaluator the initial update runs before the first task; without one its N_r rounds
    are played as training episodes over the first few updates, while π_c is still the Gaussian
    closest to U(Θ), so those updates are not part of the learned curriculum.
    """
    first_frames = teacher.history[0][0]
    return run.mean_tasks[first_frames // FRAMES_PER_UPDATE :]


MODES = pytest.mark.parametrize("use_evaluator", [False, True], ids=["episodes", "evaluator"])


@curate_available
@MODES
def test_curate_starts_easy_and_progresses_easiest_to_hardest(use_evaluator):
    low, high = MULTIROOM.low[0], MULTIROOM.high[0]
    starts = []
    for seed in SEEDS:
        run, teacher = _cached("curate", "multiroom", seed, BUDGET_1D, use_evaluator)
        mean = _after_initial_update(run, teacher)[:, 0]
        # After the initial update its mean θ_i = μ is in the easier half (the box starts at the
        # centre, μ_0 = 2.5) ...
        assert teacher.theta_i[0] < (low + high) / 2, f"seed {seed}: θ_i = {teacher.theta_i}"
        starts.append(teacher.theta_i[0])
        # Easiest to hardest: the per-update mean rises with the update index, up to noise,
        rho = spearmanr(np.arange(len(mean)), mean).statistic
        assert rho > 0.7, f"seed {seed}: Spearman ρ = {rho:.2f}"
        # and ends at the target;
        assert mean[-1] > 3.5, f"seed {seed}: last mean task {mean[-1]:.2f}"
    # averaged over seeds, θ_i is in the easiest quarter.
    assert np.mean(starts) < low + (high - low) / 4, f"θ_i per seed: {starts}"


@curate_available
@MODES
def test_curate_solves_where_target_only_does_not(use_evaluator):
    for seed in SEEDS:
        curate, _ = _cached("curate", "multiroom", seed, BUDGET_1D, use_evaluator)
        assert curate.solved, f"seed {seed}: CURATE did not solve θ_t in {BUDGET_1D} updates"
        assert _cached("incremental", "multiroom", seed, BUDGET_1D, use_evaluator)[0].solved
        nc, _ = _cached("target", "multiroom", seed, BUDGET_1D, use_evaluator)
        assert not nc.solved and nc.target_returns[-1] < 0.01


@curate_available
@MODES
def test_curate_stays_near_the_line_to_the_target_in_2d(use_evaluator):
    diagonal = float(np.linalg.norm(SQUARE.high - SQUARE.low))
    for seed in SEEDS_2D:
        run, teacher = _cached("curate", "square", seed, BUDGET_2D, use_evaluator)
        assert run.solved, f"seed {seed}: CURATE did not solve the 2-D target in {BUDGET_2D} updates"
        assert not _cached("target", "square", seed, BUDGET_2D, use_evaluator)[0].solved
        assert _cached("incremental", "square", seed, BUDGET_2D, use_evaluator)[0].solved
        # θ_i lies in the easier half of the box ...
        theta_i, theta_t = teacher.theta_i, SQUARE.target_task
        assert SQUARE.normalize(theta_i).sum() < 1.0, f"seed {seed}: θ_i = {theta_i}"
        # ... and the curriculum mean stays near the straight line θ_i → θ_t: its mean distance
        # from the line (L_dist's own measure, Eq. 7) is small against the box's diagonal. A
        # curriculum that walked one axis to its end first would average about 0.2 diagonals.
        mean = _after_initial_update(run, teacher)
        v, rel = theta_t - theta_i, mean - theta_i
        distance = np.linalg.norm(rel - np.outer(rel @ v / (v @ v), v), axis=1)
        relative = distance.mean() / diagonal
        assert relative < 0.1, f"seed {seed}: mean distance from the line {relative:.3f} diagonals"
        # Progress along the line, not just near it.
        progress = rel @ v / (v @ v)
        assert spearmanr(np.arange(len(progress)), progress).statistic > 0.5
        # the student generalizes to θ_t before the curriculum gets there: it solved it from 0.78
        # to 0.96 of the way in the runs seen (B.1's printed λ_θ starts θ_i nearer θ_e)
        assert progress[-1] > 0.7


# ------------------------------------------------------------------------------ the demo
def test_demo_runs_and_writes_the_plot(tmp_path, monkeypatch, capsys):
    from curriculum_envs import demo

    monkeypatch.chdir(tmp_path)
    assert demo.main(["--seeds", "2"]) == 0
    out = capsys.readouterr().out
    png = tmp_path / "demo_output" / "curriculum.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "R_t" in out and "domain_randomization" in out and "incremental" in out
