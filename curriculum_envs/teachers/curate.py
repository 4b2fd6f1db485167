"""CURATE: a Gaussian curriculum policy π_c over Θ, learned by REPS policy search (Alg. 1 and 2).

* :class:`CurateConfig` — the teacher's settings (plain JSON values).
* :class:`CurriculumUpdate` — the loop state of one UPDATECURRICULUM call in progress.
* :class:`Curate` — the teacher (registered as ``"curate"``).

The maths (Eq. 4-7, App. B.1, DISCRETIZEGAUSSIAN) are pure functions in
:mod:`curriculum_envs.teachers.curate_maths`; the teacher only holds state and calls them in the
order of the algorithm boxes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from curriculum_envs.errors import CheckpointError
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Episode, Teacher, register_teacher
from curriculum_envs.teachers.curate_maths import (
    LAMBDA_READINGS,
    automatic_hyperparameters,
    curriculum_reward,
    discretized_gaussian_sample,
    gaussian_factor,
)
from curriculum_envs.teachers.readers import SettingReader, StateReader
from curriculum_envs.teachers.reps import reps_update, root_finder

__all__ = ["CurateConfig", "CurriculumUpdate", "Curate"]


# ------------------------------------------------------------------------ the teacher
_SETTINGS = SettingReader("curate")
_STATE = StateReader("curate: ")


def _check_int(value: Any, what: str, minimum: int) -> int:
    return _SETTINGS.integer(value, what, minimum)


def _check_float(
    value: Any, what: str, *, minimum: float = 0.0, strict: bool = False, maximum: float | None = None
) -> float:
    return _SETTINGS.number(
        value, what, minimum=minimum, strict=strict, maximum=float("inf") if maximum is None else maximum
    )


@dataclass(frozen=True)
class CurateConfig:
    """The settings of a :class:`Curate` teacher (see its arguments); all plain JSON values.

    Saved in the teacher's ``state_dict`` so a checkpoint is only loaded into a teacher that
    would continue it identically.
    """

    solved_threshold: float
    initial_rounds: int
    rounds: int
    samples_per_round: int
    epsilon: float
    eta_min: float
    sync_frames: int
    window_frames: int
    off_curriculum: float
    lambda_theta: float | None
    lambda_d: float | None
    lambda_theta_reading: str
    lambda_d_reading: str
    ridge: float
    match_tolerance: float
    solved_memory: int

    def __post_init__(self) -> None:
        threshold = self.solved_threshold
        number = isinstance(threshold, (int, float, np.integer, np.floating)) and not isinstance(threshold, bool)
        if number and np.isfinite(threshold) and threshold <= 0:  # the one mistake worth its own message
            raise ValueError(
                f"curate: solved_threshold R_S must be > 0, got {threshold!r}: the competence reward R_j / R_S "
                "(Eq. 5) needs a positive R_S. For an env with negative returns, shift its rewards and R_S "
                "(README, 'Your own env, no env class needed')"
            )
        checked = {
            "solved_threshold": _check_float(self.solved_threshold, "solved_threshold R_S", strict=True),
            "initial_rounds": _check_int(self.initial_rounds, "initial_rounds N_r", 1),
            "rounds": _check_int(self.rounds, "rounds N_r", 1),
            "samples_per_round": _check_int(self.samples_per_round, "samples_per_round N_s", 2),
            "epsilon": _check_float(self.epsilon, "epsilon ε", strict=True),
            "eta_min": _check_float(self.eta_min, "eta_min η", strict=True),
            "sync_frames": _check_int(self.sync_frames, "sync_frames Δf_sync", 1),
            "window_frames": _check_int(self.window_frames, "window_frames", 1),
            "off_curriculum": _check_float(self.off_curriculum, "off_curriculum", maximum=1.0),
            "ridge": _check_float(self.ridge, "ridge"),
            "match_tolerance": _check_float(self.match_tolerance, "match_tolerance"),
            "solved_memory": _check_int(self.solved_memory, "solved_memory", 0),
        }
        for name in ("lambda_theta_reading", "lambda_d_reading"):
            if getattr(self, name) not in LAMBDA_READINGS:
                raise ValueError(
                    f"curate: {name} must be one of {LAMBDA_READINGS} (App. B.1's λ formulas), got {getattr(self, name)!r}"
                )
        for name in ("lambda_theta", "lambda_d"):
            value = getattr(self, name)
            checked[name] = None if value is None else _check_float(value, name)
        for name, value in checked.items():
            object.__setattr__(self, name, value)


_KINDS = ("initial", "solved", "sync")


_bad = _STATE.bad
_state_array = _STATE.array
_state_int = _STATE.integer
_state_float = _STATE.number
_state_covariance = _STATE.covariance


@dataclass
class CurriculumUpdate:
    """Algorithm 2's loop state while an UPDATECURRICULUM call is in progress.

    In agent-ignorant mode an update spans many ``sample``/``observe`` calls: the round's N_s
    samples are played as training tasks and their returns R_j arrive with finished episodes.

    Attributes:
        kind: why the update runs: ``"initial"``, ``"solved"`` (R_S ≤ R_D) or ``"sync"`` (Δf_sync).
        use_diff, use_dist: which loss Eq. 4 applies.
        rounds: N_r for this update.
        round_index: rounds already completed.
        mean, cov: the (μ, Σ) being searched; θ_j of the current round were drawn from them.
        thetas: the current round's continuous θ_j, shape (N_s, dim).
        tasks: discretize(θ_j), the tasks played.
        handed_out: how many of ``tasks`` ``sample()`` has returned (in order).
        returns: R_j per sample, None while outstanding.
        episode_ids: the episode each handed-out sample was started for (None: not told), so
            that R_j is that episode's return and not the first equal task's to finish.
    """

    kind: str
    use_diff: bool
    use_dist: bool
    rounds: int
    round_index: int
    mean: np.ndarray
    cov: np.ndarray
    thetas: np.ndarray
    tasks: np.ndarray
    handed_out: int = 0
    returns: list[float | None] | None = None
    episode_ids: list[int | None] | None = field(
        default=None, compare=False
    )  # not saved: a resumed run starts new episodes

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain JSON values."""
        return {
            "kind": self.kind,
            "use_diff": self.use_diff,
            "use_dist": self.use_dist,
            "rounds": self.rounds,
            "round_index": self.round_index,
            "mean": self.mean.tolist(),
            "cov": self.cov.tolist(),
            "thetas": self.thetas.tolist(),
            "tasks": self.tasks.tolist(),
            "handed_out": self.handed_out,
            "returns": list(self.returns or []),
        }

    @classmethod
    def from_dict(cls, data: Any, space: TaskSpace, samples_per_round: int) -> CurriculumUpdate:
        """Parse and check a saved update; raises :class:`CheckpointError` naming the bad entry."""
        if not isinstance(data, Mapping):
            raise _bad("update", f"must be a mapping or null, got {data!r}")
        expected = {field.name for field in fields(cls)} - {"episode_ids"}  # episode_ids are not saved
        if set(data) != expected:
            raise _bad("update", f"has keys {sorted(data)}; expected {sorted(expected)}")
        if data["kind"] not in _KINDS:
            raise _bad("update.kind", f"is {data['kind']!r}; expected one of {_KINDS}")
        for flag in ("use_diff", "use_dist"):
            if not isinstance(data[flag], bool):
                raise _bad(f"update.{flag}", f"must be a boolean, got {data[flag]!r}")
        dim, n = space.dim, samples_per_round
        rounds = _state_int(data["rounds"], "update.rounds", 1)
        round_index = _state_int(data["round_index"], "update.round_index")
        if round_index >= rounds:
            raise _bad("update.round_index", f"({round_index}) must be < rounds ({rounds})")
        tasks = _state_array(data["tasks"], (n, dim), "update.tasks")
        if not np.array_equal(space.discretize(tasks), tasks):
            raise _bad("update.tasks", "holds tasks outside the task space")
        handed_out = _state_int(data["handed_out"], "update.handed_out")
        if handed_out > n:
            raise _bad("update.handed_out", f"({handed_out}) exceeds N_s = {n}")
        raw_returns = data["returns"]
        if not isinstance(raw_returns, list) or len(raw_returns) != n:
            raise _bad("update.returns", f"must be a list of {n} entries")
        returns = [_state_float(r, f"update.returns[{j}]", optional=True) for j, r in enumerate(raw_returns)]
        if any(r is not None for r in returns[handed_out:]):
            raise _bad("update.returns", "has returns for samples not handed out")
        if all(r is not None for r in returns):
            raise _bad("update.returns", "is complete but the round was not finished")
        return cls(
            kind=data["kind"],
            use_diff=data["use_diff"],
            use_dist=data["use_dist"],
            rounds=rounds,
            round_index=round_index,
            mean=_state_array(data["mean"], (dim,), "update.mean"),
            cov=_state_covariance(data["cov"], dim, "update.cov"),
            thetas=_state_array(data["thetas"], (n, dim), "update.thetas"),
            tasks=tasks,
            handed_out=handed_out,
            returns=returns,
        )


@register_teacher(aliases=())
class Curate(Teacher):
    """CURATE (Algorithm 1's curriculum side, Algorithm 2 for every update).

    The curriculum policy π_c is a Gaussian N(μ, Σ) over Θ, discretized to playable tasks. It is
    learned by REPS policy search on sampled tasks θ_j, rewarded by ν_j (Eq. 4-7):

    * the **initial update** (use_diff, L_diff) runs before the first training task, starting
      from the Gaussian closest to U(Θ); afterwards θ_i ← μ, the start of the learned curriculum;
    * after every window of ``window_frames`` finished training frames, R_D is the mean training
      return in that window: if R_S ≤ R_D the agent has mastered π_c and an update starts from
      (μ + Δμ, Σ_u); else, if Δf_sync frames passed since the last update, one starts from
      (μ, Σ_u); both use L_dist around θ_i. No trigger fires while an update is in progress.

    Two ways to obtain the returns R_j of the samples (Algorithm 2's EVALUATEAGENT):

    * **evaluator mode** — with an evaluator installed (:meth:`set_evaluator`), each update runs
      completely inside the call that triggers it (the first :meth:`sample`, or :meth:`observe`).
      If the evaluator fails, the teacher is left as it was before the update and the error
      propagates.
    * **agent-ignorant mode** (no evaluator, the default) — the N_s samples of each round are
      handed out by :meth:`sample` as ordinary training tasks, before any draw from π_c. The
      curriculum envs tell the teacher which episode plays each sample (:meth:`assign_episode`),
      and that episode's return is R_j however long it runs: short, successful episodes of an
      equal task drawn from π_c cannot answer for it (first come, first served would fill R_j
      with them first). For a sample no episode was assigned to, a finished episode whose task
      equals it (``np.array_equal``, or within ``match_tolerance``) supplies its R_j. When all N_s returns are in, REPS runs and the
      next round starts, or the update ends. Other episodes are ordinary training episodes. An
      update keeps the mode it started in.

    Args:
        space: the task space Θ; θ_e = ``space.easiest``, θ_t = ``space.target_task``.
        seed: seeds the teacher's generator (all sampling goes through it).
        solved_threshold: R_S for training tasks; defaults to the space's training threshold.
            Must be positive (Eq. 5 divides by it).
        initial_rounds: N_r of the initial update (Table 2: 4).
        rounds: N_r of every later update (Table 2: 2).
        samples_per_round: N_s (Table 2: 8 on MultiRoom, 16 on Leaper).
        epsilon: REPS relative entropy bound ε (0.75).
        eta_min: REPS minimum temperature η (0.05).
        sync_frames: Δf_sync, the most frames between updates (MultiRoom: 2^20 ≈ 1.049e6).
        window_frames: frames of finished training episodes that form one rollout and one R_D
            (MultiRoom: 32 envs × 256 steps = 8192).
        off_curriculum: a fraction of the training tasks drawn from π_c is instead drawn
            uniformly from tasks the teacher has seen solved (R ≥ R_S, in any episode or
            evaluation), to rehearse them; 0 (the paper) disables it. Falls back to π_c while no
            task has been solved. Never replaces an update's samples.
        lambda_theta, lambda_d: override App. B.1's automatic λ_θ / λ_d (e.g. λ_d = 0 for the
            App. G ablation); None keeps the automatic value.
        lambda_theta_reading: App. B.1 item 4 prints "λ_θ ← 0.1 ‖θ_t − θ_e‖" and says "the
            penalty on the curriculum reward will be no worse than 0.1", which only the
            reciprocal satisfies. ``"printed"`` (default) takes the product: with the trainer's
            evaluator and an untrained policy (20 seeds, ``benchmarks/initial_update.py``) it
            reproduces App. F.1's MultiRoom θ_i (1.056 ± 0.073, median 1.000) at 1 episode per
            θ_j (1.047 ± 0.082) and at the trainer's 4 (1.058 ± 0.086), where the reciprocal
            gives 1.206 ± 0.319 at 1 episode; on Leaper both readings put 13 of 20 trials on
            (R1, W0) at 4 episodes; on the simulated student the product is also a little
            faster to θ_t. ``"bounded"`` takes 0.1 / ‖θ_t − θ_e‖.
        lambda_d_reading: App. B.1 item 5 prints "λ_d ← 0.5 ‖(θ_d − θ_e) ⊥ (θ_t − θ_e)‖".
            ``"bounded"`` (default) takes 0.5 / D, so L_dist is 0.5 at the most off-line
            corner; the paper reports no number that tells the readings apart, and the printed
            product (``"printed"``) grows with the square of the space's extent (2.25 at
            Leaper's corner, above R_comp ≤ 1).
        ridge: added to the diagonal of every fitted Σ to keep it positive definite.
        match_tolerance: 0 matches episodes to samples by exact equality; a positive value
            accepts an absolute difference up to it (for wrappers that round tasks to float32).
        solved_memory: how many distinct solved tasks ``off_curriculum`` remembers (oldest go).

    Example:
        >>> from curriculum_envs.spaces import Axis
        >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7)
        >>> teacher = Curate(space, seed=0)
        >>> teacher.set_evaluator(lambda tasks: (tasks[:, 0] <= 1).astype(float))
        >>> task = teacher.sample()          # runs the initial update first
        >>> teacher.updates, teacher.phase, space.contains(task)
        (1, 'training', True)
    """

    name = "curate"

    def __init__(
        self,
        space: TaskSpace,
        *,
        seed: int | None = None,
        solved_threshold: float | None = None,
        initial_rounds: int = 4,
        rounds: int = 2,
        samples_per_round: int = 8,
        epsilon: float = 0.75,
        eta_min: float = 0.05,
        sync_frames: int = 1_048_576,
        window_frames: int = 8192,
        off_curriculum: float = 0.0,
        lambda_theta: float | None = None,
        lambda_d: float | None = None,
        lambda_theta_reading: str = "printed",
        lambda_d_reading: str = "bounded",
        ridge: float = 1e-6,
        match_tolerance: float = 0.0,
        solved_memory: int = 1024,
    ) -> None:
        super().__init__(space, seed=seed)
        root_finder()  # scipy's import (≈ 0.35 s) now, not as a stall at the first update
        self.config = CurateConfig(
            solved_threshold=self.train_threshold if solved_threshold is None else solved_threshold,
            initial_rounds=initial_rounds,
            rounds=rounds,
            samples_per_round=samples_per_round,
            epsilon=epsilon,
            eta_min=eta_min,
            sync_frames=sync_frames,
            window_frames=window_frames,
            off_curriculum=off_curriculum,
            lambda_theta=lambda_theta,
            lambda_d=lambda_d,
            lambda_theta_reading=lambda_theta_reading,
            lambda_d_reading=lambda_d_reading,
            ridge=ridge,
            match_tolerance=match_tolerance,
            solved_memory=solved_memory,
        )
        hyper = automatic_hyperparameters(
            space, theta_reading=self.config.lambda_theta_reading, d_reading=self.config.lambda_d_reading
        )
        if lambda_theta is not None:
            hyper = replace(hyper, lambda_theta=self.config.lambda_theta)
        if lambda_d is not None:
            hyper = replace(hyper, lambda_d=self.config.lambda_d)
        self.hyperparameters = hyper
        # Alg. 1, Initialize: π_c, μ, Σ ← INITIALIZERANDOMCURRICULUMPOLICY(); f_prev ← 0
        self._mean = hyper.mean0.copy()
        self._cov = hyper.cov0.copy()
        self._factor_of: np.ndarray | None = None  # the Σ that self._factor factors
        self._factor = np.zeros((0, 0))
        self._theta_i: np.ndarray | None = None
        self._updates = 0
        self._update: CurriculumUpdate | None = None
        self._last_handed: int | None = None  # the sample sample() just handed out, for assign_episode
        self._history: list[tuple[int, np.ndarray]] = []
        self._last_update_frames = 0
        self._rollout_frames = 0
        self._rollout_return_sum = 0.0
        self._rollout_episodes = 0
        self._last_rollout_return: float | None = None
        self._last_eta: float | None = None
        self._solved: list[tuple[float, ...]] = []
        self._solved_set: set[tuple[float, ...]] = set()

    # ------------------------------------------------------------------ views
    @property
    def solved_threshold(self) -> float:
        """R_S used for Eq. 5 and the solve trigger."""
        return self.config.solved_threshold

    @property
    def mean(self) -> np.ndarray:
        """μ of the current curriculum policy π_c."""
        return self._mean.copy()

    @property
    def cov(self) -> np.ndarray:
        """Σ of the current curriculum policy π_c."""
        return self._cov.copy()

    @property
    def theta_i(self) -> np.ndarray | None:
        """θ_i, μ after the initial update (None before it finishes)."""
        return None if self._theta_i is None else self._theta_i.copy()

    @property
    def updates(self) -> int:
        """Completed UPDATECURRICULUM calls, the initial one included."""
        return self._updates

    @property
    def history(self) -> list[tuple[int, np.ndarray]]:
        """(frames observed, μ) after each completed update, for plotting the curriculum."""
        return [(frames, mean.copy()) for frames, mean in self._history]

    @property
    def phase(self) -> str:
        """``"initial"`` until the initial update ends, ``"updating"`` during a later one, else
        ``"training"``."""
        if self._updates == 0:
            return "initial"
        return "updating" if self._update is not None else "training"

    @property
    def last_rollout_return(self) -> float | None:
        """R_D of the last complete rollout window."""
        return self._last_rollout_return

    @property
    def pending_samples(self) -> int:
        """Samples θ_j of the current round whose return R_j has not arrived yet."""
        if self._update is None or self._update.returns is None:
            return 0
        return sum(r is None for r in self._update.returns)

    # ---------------------------------------------------------- Algorithm 1
    def sample(self) -> np.ndarray:
        # Alg. 1: π_c, μ, Σ ← UPDATECURRICULUM(π_c, μ, Σ, π, use_diff=True), before training starts.
        if self._updates == 0 and self._update is None:
            self._begin_update("initial")
        # Alg. 2, EVALUATEAGENT(π, M_θj), agent-ignorant: the round's θ_j are played for training.
        update = self._update
        if update is not None and update.handed_out < update.tasks.shape[0]:
            task = update.tasks[update.handed_out].copy()
            self._last_handed = update.handed_out
            update.handed_out += 1
            return task
        self._last_handed = None
        # Alg. 1: θ ~ π_c; M_θ ← TASKGENERATOR(θ)
        return self._sample_curriculum()

    def observe(self, episode: Episode) -> None:
        super().observe(episode)  # checked first (Teacher.check_episode): a task of the space, a finite return
        task, episode_return = episode.task, episode.episode_return
        self._remember_solved(task, episode_return)
        update = self._update
        if update is not None:
            # Alg. 2: R_j ← EVALUATEAGENT(π, M_θj), the return of a handed-out sample's episode.
            j = self._match(update, task, episode.episode_id)
            if j is not None:
                update.returns[j] = episode_return
                if all(r is not None for r in update.returns):
                    self._finish_round(np.array(update.returns, dtype=np.float64))
            return  # no triggers while an update is in progress
        if self._updates == 0:
            return  # the initial update has not run yet
        # Alg. 1: D, R_D ← ROLLOUTAGENTONPARALLELTASKS; f ← f + NUMFRAMES(D)
        self._rollout_frames += episode.length
        self._rollout_return_sum += episode_return
        self._rollout_episodes += 1
        if self._rollout_frames < self.config.window_frames:
            return
        rollout_return = self._rollout_return_sum / self._rollout_episodes
        self._last_rollout_return = rollout_return
        self._reset_rollout()
        if self.solved_threshold <= rollout_return:
            # Alg. 1: if R_S ≤ R_D: UPDATECURRICULUM(π_c, μ + Δμ, Σ_u, π, use_dist, θ_i)
            self._begin_update("solved")
        elif self.config.sync_frames <= self.frames_observed - self._last_update_frames:
            # Alg. 1: elif Δf_sync ≤ f − f_prev: UPDATECURRICULUM(π_c, μ, Σ_u, π, use_dist, θ_i)
            self._begin_update("sync")

    def abandon(self, task: np.ndarray, level_seed: int | None = None) -> None:
        """A handed-out task will never be observed (a reset cut its episode short).

        If it is one of the round's θ_j still waiting for its R_j, it goes back to the front of
        the queue so the next ``sample()`` offers it again — otherwise the round would wait for a
        return that never comes. The sample is swapped with the last handed-out one, keeping each
        (θ_j, task_j, R_j) triple together, so no extra state is needed.
        """
        update = self._update
        if update is None:
            return
        j = self._match(update, np.asarray(task, dtype=np.float64).reshape(-1), abandoning=True)
        if j is None:
            return
        last = update.handed_out - 1
        for array in (update.thetas, update.tasks):
            array[[j, last]] = array[[last, j]]
        update.returns[j], update.returns[last] = update.returns[last], update.returns[j]
        ids = self._episode_ids(update)
        ids[j], ids[last] = ids[last], None
        update.handed_out = last

    def assign_episode(self, episode_id: int) -> None:
        """Ties the sample θ_j just handed out (if it was one) to the episode that plays it."""
        j, self._last_handed = self._last_handed, None
        update = self._update
        if j is not None and update is not None and j < update.handed_out and update.returns[j] is None:
            self._episode_ids(update)[j] = int(episode_id)

    @staticmethod
    def _episode_ids(update: CurriculumUpdate) -> list[int | None]:
        if update.episode_ids is None or len(update.episode_ids) != len(update.returns or ()):
            update.episode_ids = [None] * len(update.returns or ())
        return update.episode_ids

    # ---------------------------------------------------------- Algorithm 2
    def _begin_update(self, kind: str) -> None:
        """UPDATECURRICULUM's Initialize: μ ← μ_0, Σ ← Σ_0; then the first round's samples."""
        snapshot = self.state_dict() if self.evaluator is not None else None
        hyper = self.hyperparameters
        if kind == "initial":
            mean0, cov0, rounds = hyper.mean0, hyper.cov0, self.config.initial_rounds
        elif kind == "solved":
            # Alg. 1's μ + Δμ, kept inside Θ (not in the box): at θ_t a further advance would
            # centre the round's samples outside the space, where every draw is clipped to the bound
            mean0 = self.space.clip(self._mean + hyper.delta_mean)
            cov0, rounds = hyper.cov_update, self.config.rounds
        else:
            mean0, cov0, rounds = self._mean, hyper.cov_update, self.config.rounds
        empty = np.zeros((0, self.space.dim))
        self._update = CurriculumUpdate(
            kind=kind,
            use_diff=kind == "initial",
            use_dist=kind != "initial",
            rounds=rounds,
            round_index=0,
            mean=np.array(mean0, dtype=np.float64),
            cov=np.array(cov0, dtype=np.float64),
            thetas=empty,
            tasks=empty,
        )
        self._reset_rollout()
        self._draw_round()
        if snapshot is None:
            return  # agent-ignorant: the returns arrive through observe()
        try:
            while self._update is not None:
                # Alg. 2: R_j ← EVALUATEAGENT(π, M_θj) for the whole round at once.
                tasks = self._update.tasks
                returns = self.evaluate(tasks)
                for task, value in zip(tasks, returns):
                    self._remember_solved(task, float(value))
                self._finish_round(returns)
        except Exception:
            self.load_state_dict(snapshot)
            raise

    def _draw_round(self) -> None:
        """Alg. 2: reset buffers; θ_j ~ N(μ, Σ) and M_θj ← TASKGENERATOR(θ_j) for j = 1..N_s."""
        update = self._update
        assert update is not None
        update.thetas, update.tasks = discretized_gaussian_sample(
            self.space, update.mean, update.cov, self.rng, self.config.samples_per_round
        )
        update.handed_out = 0
        update.returns = [None] * self.config.samples_per_round
        update.episode_ids = [None] * self.config.samples_per_round

    def _finish_round(self, returns: np.ndarray) -> None:
        """Alg. 2: ν_j (Eq. 4-7) on the continuous θ_j; REPSUPDATE; π_c ← DISCRETIZEGAUSSIAN(μ, Σ)."""
        update = self._update
        assert update is not None
        hyper = self.hyperparameters
        nu = curriculum_reward(
            update.thetas,
            returns,
            solved_threshold=self.solved_threshold,
            theta_e=self.space.easiest,
            theta_t=self.space.target_task,
            lambda_theta=hyper.lambda_theta,
            lambda_d=hyper.lambda_d,
            use_diff=update.use_diff,
            use_dist=update.use_dist,
            theta_i=self._theta_i,
        )
        # Alg. 2: μ, Σ ← REPSUPDATE(θ_eval, ν_eval, ε, η); μ is kept inside Θ.
        config = self.config
        mean, cov, eta = reps_update(update.thetas, nu, config.epsilon, config.eta_min, ridge=config.ridge)
        update.mean, update.cov = self.space.clip(mean), cov
        self._last_eta = eta
        # Alg. 2: π_c ← DISCRETIZEGAUSSIAN(μ, Σ)
        self._mean, self._cov = update.mean.copy(), update.cov.copy()
        update.round_index += 1
        if update.round_index < update.rounds:
            self._draw_round()
        else:
            self._finish_update()

    def _finish_update(self) -> None:
        """End of UPDATECURRICULUM; Alg. 1: θ_i ← μ after the initial update; f_prev ← f."""
        update = self._update
        assert update is not None
        self._update = None
        self._updates += 1
        if update.kind == "initial":
            self._theta_i = self._mean.copy()
        self._last_update_frames = self.frames_observed
        self._history.append((self.frames_observed, self._mean.copy()))
        self._reset_rollout()

    # ------------------------------------------------------------- helpers
    def _sample_curriculum(self) -> np.ndarray:
        if self.config.off_curriculum > 0.0 and self.rng.random() < self.config.off_curriculum and self._solved:
            return np.array(self._solved[int(self.rng.integers(len(self._solved)))], dtype=np.float64)
        if self._factor_of is not self._cov:  # Σ changes only at updates (and state loads)
            self._factor, self._factor_of = gaussian_factor(self._cov), self._cov
        _, tasks = discretized_gaussian_sample(self.space, self._mean, self._cov, self.rng, 1, factor=self._factor)
        return tasks[0]

    def _match(
        self, update: CurriculumUpdate, task: np.ndarray, episode_id: int | None = None, *, abandoning: bool = False
    ) -> int | None:
        """The handed-out sample still waiting for a return that ``task`` answers.

        An observed episode answers the sample assigned to it (``episode_id``), else the first
        unassigned sample of an equal task. An abandoned task gives back, among the samples of
        an equal task, the one assigned to the newest episode (the envs hand cut-short episodes
        back newest first), else the first.
        """
        if task.shape != (self.space.dim,) or update.returns is None:
            return None
        ids = self._episode_ids(update)
        if episode_id is not None and not abandoning:
            for j in range(update.handed_out):
                if ids[j] == episode_id and update.returns[j] is None:
                    return j
        waiting = [j for j in range(update.handed_out) if update.returns[j] is None]
        candidates = [j for j in waiting if ids[j] is None]
        if abandoning:
            candidates = sorted((j for j in waiting if ids[j] is not None), key=lambda j: -ids[j]) + candidates
        tolerance = self.config.match_tolerance
        for j in candidates:
            candidate = update.tasks[j]
            if tolerance == 0.0:
                equal = np.array_equal(candidate, task)
            else:
                equal = np.allclose(candidate, task, rtol=0.0, atol=tolerance)
            if equal:
                return j
        return None

    def _remember_solved(self, task: np.ndarray, episode_return: float) -> None:
        if self.config.solved_memory == 0 or episode_return < self.solved_threshold:
            return
        key = tuple(float(v) for v in np.asarray(task).reshape(-1))
        if key in self._solved_set or not self.space.contains(np.array(key)):
            return
        self._solved.append(key)
        self._solved_set.add(key)
        if len(self._solved) > self.config.solved_memory:
            self._solved_set.discard(self._solved.pop(0))

    def _reset_rollout(self) -> None:
        self._rollout_frames = 0
        self._rollout_return_sum = 0.0
        self._rollout_episodes = 0

    # -------------------------------------------------------- logs, state
    def describe(self) -> dict[str, Any]:
        summary = super().describe()
        summary.update(
            {
                "mean": self._mean.tolist(),
                "std": np.sqrt(np.clip(np.diag(self._cov), 0.0, None)).tolist(),
                "updates": self._updates,
                "phase": self.phase,
                "theta_i": None if self._theta_i is None else self._theta_i.tolist(),
                "last_R_D": self._last_rollout_return,
                "last_eta": self._last_eta,
            }
        )
        return summary

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["curate"] = {
            "config": asdict(self.config),
            "mean": self._mean.tolist(),
            "cov": self._cov.tolist(),
            "theta_i": None if self._theta_i is None else self._theta_i.tolist(),
            "updates": self._updates,
            "history": [[frames, mean.tolist()] for frames, mean in self._history],
            "last_update_frames": self._last_update_frames,
            "rollout": {
                "frames": self._rollout_frames,
                "return_sum": self._rollout_return_sum,
                "episodes": self._rollout_episodes,
            },
            "last_R_D": self._last_rollout_return,
            "last_eta": self._last_eta,
            "solved_tasks": [list(task) for task in self._solved],
            "update": None if self._update is None else self._update.to_dict(),
        }
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict`; a malformed one raises :class:`CheckpointError` and changes nothing."""
        previous = Teacher.state_dict(self)
        super().load_state_dict(state)
        try:
            parsed = self._parse_state(state.get("curate"))
        except CheckpointError:
            Teacher.load_state_dict(self, previous)
            raise
        for name, value in parsed.items():
            setattr(self, name, value)
        self._offer_unreturned_again()

    def _offer_unreturned_again(self) -> None:
        """Samples θ_j handed out before the state was saved whose returns R_j never came go back
        to the front of the queue, behind nothing: a restored teacher runs in a new process (a
        resumed training), where the episodes that would have returned them no longer exist.
        Without this the round would wait for ever (a continuous space never plays the exact
        task again by chance). Each (θ_j, task_j, R_j) triple stays together."""
        update = self._update
        if update is None or update.returns is None:
            return
        handed = range(update.handed_out)
        returned = [j for j in handed if update.returns[j] is not None]
        order = (
            returned
            + [j for j in handed if update.returns[j] is None]
            + list(range(update.handed_out, len(update.returns)))
        )
        update.thetas, update.tasks = update.thetas[order], update.tasks[order]
        update.returns = [update.returns[j] for j in order]
        update.handed_out = len(returned)

    def reseed(self, seed: int | None) -> None:
        """Re-seed the generator; a teacher that has learned nothing yet also redraws the initial
        round's samples, so ``reset(seed=s)`` replays a fresh teacher's tasks exactly (what it
        has learned is kept: its samples and its policy are its state, not its randomness)."""
        super().reseed(seed)
        update = self._update
        if self._updates == 0 and update is not None and all(r is None for r in update.returns):
            self._update = None  # the next sample() begins the initial update from the new generator

    def _parse_state(self, data: Any) -> dict[str, Any]:
        """Check a saved ``state["curate"]`` entry by entry; returns the attributes to set."""
        if not isinstance(data, Mapping):
            raise _bad("curate", f"must be a mapping, got {type(data).__name__}")
        expected = {
            "config", "mean", "cov", "theta_i", "updates", "history", "last_update_frames",
            "rollout", "last_R_D", "last_eta", "solved_tasks", "update",
        }  # fmt: skip
        if set(data) != expected:
            missing, unknown = sorted(expected - set(data)), sorted(set(data) - expected)
            raise _bad("curate", f"is missing {missing} and has unknown {unknown}")
        config = data["config"]
        mine = asdict(self.config)
        if not isinstance(config, Mapping) or set(config) != set(mine):
            raise _bad("config", f"must have the keys {sorted(mine)}")
        differing = [
            f"{key}: saved {config[key]!r}, this teacher {mine[key]!r}" for key in mine if config[key] != mine[key]
        ]
        if differing:
            raise CheckpointError("curate: state was saved with other settings (" + "; ".join(differing) + ")")
        dim = self.space.dim
        updates = _state_int(data["updates"], "updates")
        theta_i = None if data["theta_i"] is None else _state_array(data["theta_i"], (dim,), "theta_i")
        if (theta_i is None) != (updates == 0):
            raise _bad("theta_i", f"is {data['theta_i']!r} after {updates} updates")
        history_raw = data["history"]
        if not isinstance(history_raw, list) or len(history_raw) != updates:
            raise _bad("history", f"must be a list of {updates} [frames, mean] pairs")
        history = []
        for k, item in enumerate(history_raw):
            if not isinstance(item, list) or len(item) != 2:
                raise _bad(f"history[{k}]", f"must be [frames, mean], got {item!r}")
            frames = _state_int(item[0], f"history[{k}].frames")
            history.append((frames, _state_array(item[1], (dim,), f"history[{k}].mean")))
        rollout = data["rollout"]
        if not isinstance(rollout, Mapping) or set(rollout) != {"frames", "return_sum", "episodes"}:
            raise _bad("rollout", "must have the keys ['episodes', 'frames', 'return_sum']")
        solved_raw = data["solved_tasks"]
        if not isinstance(solved_raw, list):
            raise _bad("solved_tasks", "must be a list of tasks")
        solved = []
        for k, task in enumerate(solved_raw):
            array = _state_array(task, (dim,), f"solved_tasks[{k}]")
            if not self.space.contains(array):
                raise _bad(f"solved_tasks[{k}]", f"= {task!r} is not a task of the space")
            solved.append(tuple(float(v) for v in array))
        if len(set(solved)) != len(solved) or len(solved) > self.config.solved_memory:
            raise _bad("solved_tasks", "has repeated tasks or more than solved_memory")
        update = None
        if data["update"] is not None:
            update = CurriculumUpdate.from_dict(data["update"], self.space, self.config.samples_per_round)
            if (update.kind == "initial") != (updates == 0):
                raise _bad("update.kind", f"is {update.kind!r} after {updates} completed updates")
        return {
            "_mean": _STATE.within(_state_array(data["mean"], (dim,), "mean"), self.space, "mean", margin=1.0),
            "_cov": _state_covariance(data["cov"], dim, "cov"),
            "_theta_i": theta_i,
            "_updates": updates,
            "_history": history,
            "_last_update_frames": _state_int(data["last_update_frames"], "last_update_frames"),
            "_rollout_frames": _state_int(rollout["frames"], "rollout.frames"),
            "_rollout_return_sum": _state_float(rollout["return_sum"], "rollout.return_sum"),
            "_rollout_episodes": _state_int(rollout["episodes"], "rollout.episodes"),
            "_last_rollout_return": _state_float(data["last_R_D"], "last_R_D", optional=True),
            "_last_eta": _state_float(data["last_eta"], "last_eta", optional=True),
            "_solved": solved,
            "_solved_set": set(solved),
            "_update": update,
        }
