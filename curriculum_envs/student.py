"""A simulated student: a cheap stand-in for an RL agent, to test and benchmark teachers in seconds.

* :class:`SimulatedStudent` — a model learner with a skill frontier over Θ: ``returns(tasks)``
  plays tasks, ``train(tasks)`` is one "PPO update" on a batch of tasks.
* :class:`CurriculumRun` — the record of one teacher driving one student.
* :func:`run_curriculum` — Algorithm 1's training loop with the student in place of PPO.
* :func:`compare_teachers` — updates-to-solve statistics of several teachers over seeds, as the
  paper's sample-efficiency tables report them.
* :func:`simulated_teacher_kwargs` — window and sync sizes that fit the simulated update size.
* :func:`summarize_updates` — success rate, mean ± std, median ± IQR, min, max of updates-to-solve.

The model keeps only what CURATE exploits (App. H.1, Fig. 12): training near the agent's
frontier raises its returns on nearby harder tasks, and tasks far beyond it return nothing and
teach nothing. Its equations and the measured effect of its defaults are in
``docs/simulated-student.md``.

Example:
    >>> from curriculum_envs.spaces import Axis, TaskSpace
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7)
    >>> student = SimulatedStudent(space, seed=0)
    >>> bool(student.expected_returns([[1], [2]])[0] > student.expected_returns([[1], [2]])[1])
    True
    >>> before = student.expected_returns([[2]])[0]
    >>> for _ in range(20):
    ...     student.train(np.array([[2.0]] * 8))
    >>> bool(student.expected_returns([[2]])[0] > before)
    True
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from curriculum_envs.episodes import Curriculum, resolve_teacher
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Teacher, canonical_teacher_name

__all__ = [
    "SimulatedStudent",
    "CurriculumRun",
    "run_curriculum",
    "compare_teachers",
    "simulated_teacher_kwargs",
    "summarize_updates",
]


def _logistic(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))  # σ(z), without overflow for large |z|


class SimulatedStudent:
    """A model learner whose competence over Θ rises when it trains near its frontier.

    Args:
        space: the task space Θ.
        seed: seeds the generator of the return noise (a run is reproducible).
        r_max: R_max, the return of a mastered task.
        width: w, how sharply the return falls past the frontier (normalized units).
        learning_rate: η, the frontier's move per update when every task is at the frontier.
        frontier_scale: δ_0, the decay of learnability beyond the frontier.
        inside_scale: δ_in, the decay of the gain from tasks inside the frontier.
        initial_skill: s at the start, on every axis (0: the easiest task returns R_max/2 per axis).
        noise: the standard deviation of a played episode's return around R(θ) where
            R(θ) = R_max/2; it shrinks to 0 towards R = 0 and R = R_max.

    Attributes:
        skill: the current s, shape (dim,), on the normalized axes.
        updates: how many times :meth:`train` was called.
    """

    def __init__(
        self,
        space: TaskSpace,
        *,
        seed: int | None = None,
        r_max: float = 1.0,
        width: float = 0.1,
        learning_rate: float = 0.02,
        frontier_scale: float = 0.25,
        inside_scale: float = 0.15,
        initial_skill: float = 0.0,
        noise: float = 0.05,
    ) -> None:
        if not isinstance(space, TaskSpace):
            raise TypeError(f"a simulated student needs a TaskSpace, got {type(space).__name__}")
        for label, value in (
            ("r_max", r_max),
            ("width", width),
            ("frontier_scale", frontier_scale),
            ("inside_scale", inside_scale),
        ):
            if not value > 0:
                raise ValueError(f"{label} must be positive, got {value!r}")
        if learning_rate < 0 or noise < 0:
            raise ValueError(f"learning_rate and noise must be non-negative, got {learning_rate!r}, {noise!r}")
        self.space = space
        self.rng = np.random.default_rng(seed)
        self.r_max = float(r_max)
        self.width = float(width)
        self.learning_rate = float(learning_rate)
        self.frontier_scale = float(frontier_scale)
        self.inside_scale = float(inside_scale)
        self.noise = float(noise)
        self.moving = (space.high - space.low) > 0  # fixed axes play no part in the return
        self.skill = np.full(space.dim, float(initial_skill))
        self.updates = 0

    def _normalized(self, tasks: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        array = np.asarray(tasks, dtype=np.float64)
        if array.ndim == 1:  # one task of a multi-axis space, or n tasks of a 1-D space
            array = array.reshape(1, -1) if self.space.dim > 1 else array.reshape(-1, 1)
        if array.ndim != 2 or array.shape[1] != self.space.dim:
            raise ValueError(f"tasks must have shape (n, {self.space.dim}), got {np.shape(tasks)}")
        return self.space.normalize(array)

    def expected_returns(self, tasks: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """R(θ) without noise, shape (n,): the student's true competence on each task."""
        x = self._normalized(tasks)
        factors = _logistic((self.skill - x) / self.width)
        return self.r_max * np.prod(np.where(self.moving, factors, 1.0), axis=1)

    def returns(self, tasks: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """The returns of one played episode per task: R(θ) + noise, clipped to [0, R_max].

        The noise is heteroscedastic, N(0, (2·noise·R_max)²·p(1 − p)) with p = R(θ)/R_max, the
        spread of an average of success/failure outcomes: largest (``noise``) on half-solved tasks
        and vanishing on tasks out of reach or mastered. A sparse-reward task beyond the agent's
        competence returns 0, not 0 ± noise; homoscedastic noise would let lucky draws on
        impossible tasks outweigh CURATE's small L_diff pull towards easy ones.

        Usable as a teacher's evaluator (``teacher.set_evaluator(student.returns)``).
        """
        expected = self.expected_returns(tasks)
        if self.noise > 0:
            p = expected / self.r_max
            scale = 2.0 * self.noise * self.r_max * np.sqrt(p * (1.0 - p))
            expected = expected + scale * self.rng.standard_normal(expected.shape)
        return np.clip(expected, 0.0, self.r_max)

    def gains(self, tasks: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
        """The per-task, per-axis move of s that training on each task would give, shape (n, dim)."""
        x = self._normalized(tasks)
        delta = x - self.skill  # δ: how far each task lies beyond the frontier
        beyond = np.maximum(delta, 0.0) / self.frontier_scale
        learnability = np.prod(np.where(self.moving, np.exp(-(beyond**2)), 1.0), axis=1, keepdims=True)
        inside = np.where(delta >= 0, 1.0, np.exp(-((delta / self.inside_scale) ** 2)))
        return self.learning_rate * learnability * np.where(self.moving, inside, 0.0)

    def train(self, tasks: np.ndarray | Sequence[Sequence[float]]) -> None:
        """One "PPO update" on a batch of episodes played on ``tasks``: s += mean of the gains."""
        gains = self.gains(tasks)
        if len(gains):
            self.skill = self.skill + gains.mean(axis=0)
        self.updates += 1


@dataclass
class CurriculumRun:
    """What one teacher did with one student, update by update.

    Attributes:
        teacher: the teacher's registered name.
        updates_to_solve: the first update after which R_t ≥ R_S, or None if it never was.
        target_returns: R_t (expected return on θ_t) after each update, shape (U,).
        train_returns: R_D, the mean training return of each update's episodes, shape (U,).
        tasks: the sampled tasks of each update, one (episodes_per_update, dim) array each.
        mean_tasks: the per-update mean task, shape (U, dim).
        std_tasks: the per-update standard deviation of the tasks, shape (U, dim).
        frames: training frames played in all.
    """

    teacher: str
    updates_to_solve: int | None
    target_returns: np.ndarray
    train_returns: np.ndarray
    tasks: list[np.ndarray] = field(repr=False)
    mean_tasks: np.ndarray = field(repr=False)
    std_tasks: np.ndarray = field(repr=False)
    frames: int = 0

    @property
    def solved(self) -> bool:
        """Whether the student solved θ_t within the budget."""
        return self.updates_to_solve is not None

    @property
    def num_updates(self) -> int:
        """Number of updates the run made."""
        return int(len(self.target_returns))


def run_curriculum(
    teacher: str | type[Teacher] | Teacher,
    student: SimulatedStudent,
    *,
    teacher_kwargs: Mapping[str, Any] | None = None,
    episodes_per_update: int,
    max_updates: int,
    episode_length: int,
    use_evaluator: bool = False,
    solved_threshold: float | None = None,
    replay_updates_only: bool | None = None,
) -> CurriculumRun:
    """Algorithm 1's loop with the simulated student in place of PPO.

    Each update: sample N_v = ``episodes_per_update`` tasks from the teacher, play them (the
    student's noisy returns, before it learns from them, as rollouts come before the update),
    report every episode to ``teacher.observe``, train the student on the batch, then evaluate the
    target θ_t (the expected return, without noise) and stop once R_S ≤ R_t. f_max is
    ``max_updates`` updates.

    Args:
        teacher: any teacher (a name, class or instance, as the curriculum envs take it); an
            instance must be fresh unless continuing is intended.
        student: the student, trained in place.
        teacher_kwargs: settings of a teacher built by name or class.
        episodes_per_update: episodes (tasks) per update, the paper's N_v parallel environments.
        max_updates: the budget f_max, in updates.
        episode_length: the frames each episode reports (drives frame-based windows).
        use_evaluator: install ``student.returns`` as the teacher's evaluator, so that curriculum
            updates evaluate synchronously instead of through training episodes.
        solved_threshold: R_S for the target; defaults to the space's ``solved_threshold``.
        replay_updates_only: train the student only on the episodes the teacher flags as replays
            (``teacher.is_replay_level``), as a PLR⊥ / ACCEL learner masks its gradients. ``None``
            follows the teacher's ``replay_updates_only`` attribute (True for Robust PLR and
            ACCEL, absent, i.e. False, elsewhere). An update with no replayed episode still
            counts: its frames were played.
    """
    space = teacher.space if isinstance(teacher, Teacher) else student.space
    curriculum = Curriculum(
        space, teacher, num_slots=max(int(episodes_per_update), 1), teacher_kwargs=teacher_kwargs, pin_levels=False
    )
    teacher = curriculum.teacher
    r_s = space.solved_threshold if solved_threshold is None else float(solved_threshold)
    if r_s is None:
        raise ValueError("run_curriculum needs R_S: declare solved_threshold on the space or pass solved_threshold=")
    if episodes_per_update < 1 or max_updates < 1 or episode_length < 1:
        raise ValueError(
            f"episodes_per_update, max_updates and episode_length must be positive, got "
            f"{episodes_per_update}, {max_updates}, {episode_length}"
        )
    if use_evaluator:
        teacher.set_evaluator(student.returns)
    if replay_updates_only is None:
        replay_updates_only = teacher.replay_updates_only
    target = space.target_task[None, :]
    tasks_log: list[np.ndarray] = []
    target_returns: list[float] = []
    train_returns: list[float] = []
    solved_at: int | None = None
    frames = 0
    for update in range(1, max_updates + 1):
        # Sample tasks (levels, for replay-based teachers) from the curriculum.
        draws = [curriculum.draw() for _ in range(episodes_per_update)]
        for slot, draw in enumerate(draws):
            curriculum.start(slot, draw)
        tasks = np.stack([draw.task for draw in draws])
        # Collect experience.
        returns = student.returns(tasks)
        ledger = curriculum.ledger
        ledger.episode_return[:] = returns
        ledger.length[:] = episode_length
        for slot in range(episodes_per_update):
            curriculum.finish(slot)
        frames += episodes_per_update * episode_length
        # Update policy (PLR⊥: on replayed levels only).
        replayed = np.array([draw.replay for draw in draws], dtype=bool)
        student.train(tasks[replayed] if replay_updates_only else tasks)
        # Evaluate the agent on the target task.
        r_t = float(student.expected_returns(target)[0])
        tasks_log.append(tasks)
        train_returns.append(float(returns.mean()))
        target_returns.append(r_t)
        if r_s <= r_t:
            solved_at = update
            break
    stacked = np.stack(tasks_log)
    return CurriculumRun(
        teacher=teacher.name,
        updates_to_solve=solved_at,
        target_returns=np.asarray(target_returns),
        train_returns=np.asarray(train_returns),
        tasks=tasks_log,
        mean_tasks=stacked.mean(axis=1),
        std_tasks=stacked.std(axis=1),
        frames=frames,
    )


def simulated_teacher_kwargs(name: str, *, episodes_per_update: int, episode_length: int) -> dict[str, Any]:
    """Frame windows sized for the simulated student, for the teachers that count frames.

    One R_D window is one update's frames (N_v episodes × episode length, as MultiRoom's 32 × 256
    = 8192 frames are one PPO update); CURATE's Δf_sync is 10 updates, since the student learns in
    tens of updates where PPO takes thousands. Other teachers get no extra arguments.
    """
    key = canonical_teacher_name(name)
    window = int(episodes_per_update * episode_length)
    if key == "curate":
        return {"window_frames": window, "sync_frames": 10 * window}
    if key == "incremental":
        return {"window_frames": window}
    return {}


def summarize_updates(updates: Sequence[int | None], max_updates: int) -> dict[str, Any]:
    """Table-9-style statistics of updates-to-solve; unsolved trials count as ``max_updates``."""
    values = np.array([max_updates if u is None else u for u in updates], dtype=np.float64)
    q1, median, q3 = np.percentile(values, [25, 50, 75]) if len(values) else (np.nan,) * 3
    return {
        "updates_to_solve": list(updates),
        "success_rate": float(np.mean([u is not None for u in updates])) if len(updates) else float("nan"),
        "mean": float(values.mean()) if len(values) else float("nan"),
        "std": float(values.std()) if len(values) else float("nan"),
        "median": float(median),
        "iqr": float(q3 - q1),
        "min": float(values.min()) if len(values) else float("nan"),
        "max": float(values.max()) if len(values) else float("nan"),
    }


def compare_teachers(
    space: TaskSpace,
    teacher_names: str | Iterable[str],
    seeds: int | Iterable[int],
    *,
    episodes_per_update: int = 32,
    max_updates: int = 400,
    episode_length: int = 256,
    use_evaluator: bool = False,
    teacher_kwargs: Mapping[str, Mapping[str, Any]] | None = None,
    student_kwargs: Mapping[str, Any] | None = None,
    return_runs: bool = False,
) -> dict[str, dict[str, Any]]:
    """Updates-to-solve of each teacher over seeds, on fresh students with the same seeds.

    Seed ``s`` seeds both the teacher and its student, so teachers are compared on the same
    students' noise. ``teacher_kwargs[name]`` overrides :func:`simulated_teacher_kwargs`.

    ``teacher_names`` may be one name and ``seeds`` one integer: a string is taken as a single
    teacher name, not iterated into one-letter names; :func:`curriculum_envs.bipedal.evaluate_zero_shot`
    takes ``names`` the same way.
    Either one empty raises ``ValueError`` (there would be nothing to compare, or NaN statistics).

    Returns:
        ``{name: summarize_updates(...)}`` — updates_to_solve (None = not solved), success_rate,
        mean, std, median, iqr, min, max — plus ``"runs"`` (the CurriculumRuns) if ``return_runs``.
    """
    names = [teacher_names] if isinstance(teacher_names, str) else list(teacher_names)
    seeds = [seeds] if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool) else list(seeds)
    if not names:
        raise ValueError("compare_teachers needs at least one teacher name in teacher_names, got none")
    if not seeds:
        raise ValueError("compare_teachers needs at least one seed in seeds, got none")
    overrides = dict(teacher_kwargs or {})
    results: dict[str, dict[str, Any]] = {}
    for name in names:
        options = {
            **simulated_teacher_kwargs(name, episodes_per_update=episodes_per_update, episode_length=episode_length),
            **dict(overrides.get(name, {})),
        }
        runs = []
        for seed in seeds:
            teacher = resolve_teacher(name, space, options, seed)
            student = SimulatedStudent(space, seed=seed, **dict(student_kwargs or {}))
            runs.append(
                run_curriculum(
                    teacher,
                    student,
                    episodes_per_update=episodes_per_update,
                    max_updates=max_updates,
                    episode_length=episode_length,
                    use_evaluator=use_evaluator,
                )
            )
        summary = summarize_updates([run.updates_to_solve for run in runs], max_updates)
        if return_runs:
            summary["runs"] = runs
        results[name] = summary
    return results
