"""The incremental curriculum (IC): a hand-crafted-style staircase from θ_e to θ_t (App. C).

* :func:`generate_incremental_curriculum` — Algorithm 3 (GENERATEINCREMENTALCURRICULUM) as a
  pure function: the least-error staircase approximation of the straight line θ_e → θ_t.
* :class:`IncrementalCurriculum` — the teacher that plays those stages in order and advances one
  stage whenever the training return R_D of a window of finished episodes reaches R_S.

The paper's incremental baseline approximates what a domain expert would write by hand: visit
tasks in increasing difficulty, one axis increment at a time (so the training distribution never
jumps along several axes at once), staying as close as possible to the shortest path. For
MiniGrid MultiRoom the curriculum is ``{1, 2, 3, 4}``:

    >>> generate_incremental_curriculum([1], [4], 1).ravel().tolist()
    [1.0, 2.0, 3.0, 4.0]
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from curriculum_envs.errors import CheckpointError
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Episode, Teacher, register_teacher

__all__ = ["generate_incremental_curriculum", "IncrementalCurriculum", "IncrementalState"]

_REL_TOL = 1e-9
"""Relative tolerance for "this axis has reached θ_t" under floating-point steps."""


def _orthogonal_error(theta: np.ndarray, theta_e: np.ndarray, v_sp: np.ndarray) -> float:
    """‖v_θ' ⊥ v_SP‖₂: the distance of θ' from the shortest-path line (Alg. 3, error lines)."""
    v_theta = theta - theta_e
    h_e = float(v_theta @ v_sp) / float(v_sp @ v_sp)
    v_perp = v_theta - h_e * v_sp
    return float(np.linalg.norm(v_perp))


def generate_incremental_curriculum(
    theta_e: Sequence[float] | np.ndarray,
    theta_t: Sequence[float] | np.ndarray,
    step: float | Sequence[float] | np.ndarray = 1.0,
    *,
    max_iterations: int = 1_000_000,
) -> np.ndarray:
    """Algorithm 3: the incremental curriculum of least error to the straight line θ_e → θ_t.

    Each axis d is incremented by Δ_θ[d] (``step``), cyclically over the axes; on axis d the
    increments continue while θ'[d] has not passed θ'_SP[d], the shortest-path point reached by
    the previous axis (or while fewer than N'_Δ,init increments were taken in total), and never
    past θ_t[d]. One candidate is built per initial increment N'_Δ,init = 1..N_Δ[first axis], and
    the candidate whose summed orthogonal distance from the line is least is returned (the first
    one on ties).

    Deviations from the box, none of which changes the result where the box is defined:

    * axes with zero extent (v_SP[d] = 0) take no increments and are skipped in the
      shortest-path update, whose h_SP would divide by v̂_SP[d] = 0; N'_Δ,init then ranges over
      the first axis with non-zero extent;
    * θ'[d] is computed as min(θ_e[d] + k·Δ_θ[d], θ_t[d]) from the increment count k instead of by
      repeated addition, and a value within a relative 1e-9 of θ_t[d] snaps to it, so that
      floating-point steps (0.1, 0.2, ...) land on θ_t in exactly N_Δ[d] = ceil(v_SP[d]/Δ_θ[d])
      increments and the loop ends; likewise θ'[d] ≤ θ'_SP[d] is tested with that slack, since
      θ'_SP[d] recomputed from θ'[d] itself may round a hair below it (which would stall the
      loop where exact arithmetic has a tie);
    * θ_e = θ_t gives the one-point curriculum [θ_e].

    Args:
        theta_e: easiest task parameters θ_e, shape (dim,).
        theta_t: target task parameters θ_t, shape (dim,), with θ_t ≥ θ_e on every axis.
        step: the increment Δ_θ, a positive scalar or one value per axis (the paper uses 1).
        max_iterations: a cap on the loop passes; reaching it raises ``RuntimeError``.

    Returns:
        The curriculum C_i,min, shape (K, dim): row 0 is θ_e, the last row is θ_t, and each row
        differs from the previous one on exactly one axis.

    Example (the hand-worked 2-D case of the tests):
        >>> generate_incremental_curriculum([0, 0], [3, 3], 1).tolist()
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 2.0], [2.0, 2.0], [3.0, 2.0], [3.0, 3.0]]
    """
    theta_e = np.atleast_1d(np.asarray(theta_e, dtype=np.float64))
    theta_t = np.atleast_1d(np.asarray(theta_t, dtype=np.float64))
    if theta_e.ndim != 1 or theta_e.shape != theta_t.shape:
        raise ValueError(f"θ_e and θ_t must be 1-D of equal length, got shapes {theta_e.shape} and {theta_t.shape}")
    if not (np.isfinite(theta_e).all() and np.isfinite(theta_t).all()):
        raise ValueError(f"θ_e and θ_t must be finite, got {theta_e} and {theta_t}")
    if (theta_t < theta_e).any():
        raise ValueError(
            f"θ_t must be at least θ_e on every axis (axes are ordered by difficulty), got {theta_e} → {theta_t}"
        )
    n_d = theta_e.shape[0]  # N_d
    delta = np.broadcast_to(np.asarray(step, dtype=np.float64), (n_d,)).copy()  # Δ_θ
    if not (np.isfinite(delta).all() and (delta > 0).all()):
        raise ValueError(f"the increment Δ_θ must be positive and finite on every axis, got {delta}")

    v_sp = theta_t - theta_e  # shortest path curriculum vector v_SP
    if not (v_sp > 0).any():
        return theta_e[None, :].copy()
    v_sp_hat = v_sp / np.linalg.norm(v_sp)  # v̂_SP
    moving = v_sp > 0
    # N_Δ: steps per axis; the tolerance keeps ceil(0.3 / 0.1) at 3, not 4.
    n_delta = np.where(moving, np.ceil(v_sp / delta - _REL_TOL), 0).astype(np.int64)
    n_sigma = int(n_delta.sum())  # N_ΣΔ
    first = int(np.argmax(moving))  # the first axis with non-zero extent plays "dimension 1"

    tol = _REL_TOL * np.maximum.reduce([np.abs(theta_e), np.abs(theta_t), delta])  # per-axis rounding slack

    def value(d: int, k: int) -> float:
        raw = min(theta_e[d] + k * delta[d], theta_t[d])
        return theta_t[d] if theta_t[d] - raw <= tol[d] else raw

    candidates: list[np.ndarray] = []  # C_i
    errors: list[float] = []  # e_i
    iterations = 0
    # Loop over all possible initial increments N'_Δ,init.
    for n_init in range(1, int(n_delta[first]) + 1):
        theta = theta_e.copy()  # θ'
        theta_sp = theta_e.copy()  # θ'_SP
        k = np.zeros(n_d, dtype=np.int64)  # increments taken per axis
        n_taken = 0  # N'_Δ
        curriculum = [theta_e.copy()]  # C'_i
        error = 0.0  # e'_i
        while n_taken < n_sigma:
            iterations += 1
            if iterations > max_iterations:
                raise RuntimeError(
                    f"generate_incremental_curriculum: no end after {max_iterations} passes "
                    f"(θ_e={theta_e}, θ_t={theta_t}, Δ_θ={delta}); pass a larger step or max_iterations"
                )
            taken_before = n_taken
            for d in range(n_d):
                if not moving[d]:
                    continue  # zero extent: no increments, and h_SP would divide by v̂_SP[d] = 0
                # (θ'[d] ≤ θ'_SP[d] up to rounding: θ'_SP[d] recomputed from θ'[d] must count as equal.)
                while ((theta[d] <= theta_sp[d] + tol[d]) or (n_taken < n_init)) and (theta[d] < theta_t[d]):
                    # Increment the environment parameter along dimension d.
                    k[d] += 1
                    theta[d] = value(d, int(k[d]))
                    # Update steps taken and add to the incremental curriculum.
                    n_taken += 1
                    curriculum.append(theta.copy())
                    # Error with respect to the shortest path.
                    error += _orthogonal_error(theta, theta_e, v_sp)
                # Update the point on the shortest path.
                h_sp = (theta[d] - theta_e[d]) / v_sp_hat[d]
                theta_sp = h_sp * v_sp_hat + theta_e
            if n_taken == taken_before:
                raise RuntimeError(
                    f"generate_incremental_curriculum: stalled at θ'={theta} with {n_taken}/{n_sigma} "
                    f"increments (θ_e={theta_e}, θ_t={theta_t}, Δ_θ={delta})"
                )
        candidates.append(np.stack(curriculum))
        errors.append(error)
    # Choose the incremental curriculum with the least error.
    best = candidates[int(np.argmin(errors))]
    best[-1] = theta_t  # exact θ_t (already equal up to the snap above)
    return best


def _increment(space: TaskSpace, increment: float | Sequence[float]) -> np.ndarray:
    """Δ_θ as a float array of the space's dim (a number applies to every axis), or a ValueError.

    Text (``'1'``, ``['1']``) is refused: numpy would read it as the number, so a quoted value in
    a config file would pass unnoticed while every other setting rejects it."""
    try:
        values = np.asarray(increment)
        if values.dtype.kind not in "iuf":  # text, bools, None, ragged lists
            raise TypeError(increment)
        delta = np.broadcast_to(values.astype(np.float64), (space.dim,)).copy()
    except (TypeError, ValueError):
        expected = (
            "a number" if space.dim == 1 else f"a number or {space.dim} numbers (one per axis {list(space.names)})"
        )
        raise ValueError(f"increment Δ_θ must be {expected}, got {increment!r}") from None
    if not (np.isfinite(delta).all() and (delta > 0).all()):
        raise ValueError(f"increment Δ_θ must be positive and finite on every axis, got {increment!r}")
    return delta


@dataclass
class IncrementalState:
    """The teacher's own state: where it is on the staircase and the open R_D window.

    The window only counts episodes played on the current stage's task: off-curriculum replays of
    easier stages, and episodes of the previous stage still in flight when the stage advanced,
    would otherwise inflate R_D and advance the curriculum before the stage is solved.
    """

    stage: int = 0
    window_frames: int = 0
    window_episodes: int = 0
    window_return_sum: float = 0.0
    advances_at_frame: list[int] = field(default_factory=list)  # frames_observed at each advance


@register_teacher(aliases=("ic",))
class IncrementalCurriculum(Teacher):
    """The incremental curriculum baseline: Algorithm 3's stages, advanced when R_S ≤ R_D.

    Every episode plays the current stage's task (but the ``off_curriculum`` fraction, which
    rehearses a passed stage); once the finished episodes on that task since
    the last check add up to ``window_frames`` frames, their mean return R_D is compared with R_S
    (App. D: "R_S is used by the incremental curriculum baseline to indicate when it is time to
    advance"), the curriculum advances one stage if it is reached, and a new window opens. The
    last stage (θ_t) is kept for good.

    Args:
        space: the task space Θ; the staircase runs from θ_e to θ_t with Δ_θ = the axes' ``step``.
        seed: seeds the generator used by ``off_curriculum``.
        solved_threshold: R_S; defaults to the space's training threshold.
        window_frames: frames of finished episodes that form one R_D window (like CURATE's).
        off_curriculum: the fraction of episodes drawn uniformly from the stages already passed,
            to rehearse them; 0 plays the current stage only, as in the paper.
        increment: Δ_θ, one number for every axis or one per axis (default: the axes' ``step``).
            App. C keeps Δ_θ = 1 on every axis in its experiments (``increment=1``) and notes that
            the best value is domain-specific; the Procgen suite's wide axes declare about a
            tenth of their range as their step (StarPilot's finish time [1, 500] would otherwise
            take 499 stages).

    Example:
        >>> from curriculum_envs.spaces import Axis
        >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int")], solved_threshold=0.7)
        >>> teacher = IncrementalCurriculum(space, window_frames=10)
        >>> teacher.sample().tolist(), teacher.describe()["num_stages"]
        ([1.0], 4)
        >>> teacher.observe(Episode(np.array([1.0]), 0.9, 10))
        >>> teacher.sample().tolist()
        [2.0]
    """

    name = "incremental"

    def __init__(
        self,
        space: TaskSpace,
        *,
        seed: int | None = None,
        solved_threshold: float | None = None,
        window_frames: int = 8192,
        off_curriculum: float = 0.0,
        increment: float | Sequence[float] | None = None,
    ) -> None:
        super().__init__(space, seed=seed)
        if solved_threshold is not None and not math.isfinite(float(solved_threshold)):
            raise ValueError(f"solved_threshold must be finite, got {solved_threshold!r}")
        if int(window_frames) != window_frames or window_frames < 1:
            raise ValueError(f"window_frames must be a positive integer, got {window_frames!r}")
        if not 0.0 <= float(off_curriculum) <= 1.0:
            raise ValueError(f"off_curriculum is a fraction of episodes in [0, 1], got {off_curriculum!r}")
        self.solved_threshold = None if solved_threshold is None else float(solved_threshold)
        self.window_frames = int(window_frames)
        self.off_curriculum = float(off_curriculum)
        self.increment = space.steps if increment is None else _increment(space, increment)
        self.stages = self.curriculum_for(space, self.increment)
        self.state = IncrementalState()
        self.r_s = self.train_threshold if self.solved_threshold is None else self.solved_threshold

    @staticmethod
    def curriculum_for(space: TaskSpace, increment: np.ndarray | None = None) -> np.ndarray:
        """Algorithm 3 on the space's θ_e, θ_t and Δ_θ (default: the axis steps), mapped to
        playable tasks.

        Integer axes have whole-number steps and bounds, so the points are already valid; the
        discretization (clip, round integer axes) and the removal of consecutive duplicates it
        could create are a safety net for any other declaration.
        """
        raw = generate_incremental_curriculum(
            space.theta_e, space.target_task, space.steps if increment is None else increment
        )
        points = space.discretize(raw)
        keep = np.ones(len(points), dtype=bool)
        keep[1:] = np.any(points[1:] != points[:-1], axis=1)
        return points[keep]

    # ------------------------------------------------------------- views
    @property
    def stage(self) -> int:
        """Index of the current stage of the staircase."""
        return self.state.stage

    @property
    def num_stages(self) -> int:
        """Number of stages from θ_e to θ_t."""
        return int(len(self.stages))

    @property
    def stage_task(self) -> np.ndarray:
        """The current stage's task."""
        return self.stages[self.state.stage].copy()

    # ------------------------------------------------------------- teacher
    def sample(self) -> np.ndarray:
        stage = self.state.stage
        if self.off_curriculum > 0.0 and stage > 0 and self.rng.random() < self.off_curriculum:
            return self.stages[int(self.rng.integers(0, stage))].copy()
        return self.stages[stage].copy()

    def observe(self, episode: Episode) -> None:
        super().observe(episode)
        state = self.state
        current = self.stages[state.stage]
        task = episode.task  # checked by Teacher.observe: float64, shape (dim,)
        if not np.allclose(task, current):
            return  # not the current stage: does not count towards its R_D
        state.window_frames += episode.length
        state.window_episodes += 1
        state.window_return_sum += episode.episode_return
        if state.window_frames < self.window_frames:
            return
        r_d = state.window_return_sum / state.window_episodes
        if self.r_s <= r_d and state.stage < self.num_stages - 1:
            state.stage += 1
            state.advances_at_frame.append(self.frames_observed)
        state.window_frames = 0
        state.window_episodes = 0
        state.window_return_sum = 0.0

    def describe(self) -> dict[str, Any]:
        info = super().describe()
        info.update(
            stage=self.state.stage,
            stage_task=[float(v) for v in self.stage_task],
            num_stages=self.num_stages,
        )
        return info

    # ------------------------------------------------------------ checkpoint
    def _config(self) -> dict[str, Any]:
        return {
            "solved_threshold": self.r_s,
            "window_frames": self.window_frames,
            "off_curriculum": self.off_curriculum,
            "increment": self.increment.tolist(),
        }

    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        state["incremental"] = asdict(self.state)
        state["stages"] = self.stages.tolist()
        state["config"] = self._config()
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict`; a malformed or mismatched one raises
        :class:`CheckpointError` before anything changes.

        The settings must match this teacher's: with another R_S, window, off-curriculum rate or
        Δ_θ the resumed run would not continue the saved one.
        """
        self.check_state_origin(state)  # another teacher's or another space's state says so first
        try:
            stages = np.asarray(state["stages"], dtype=np.float64)
            config = dict(state["config"])
            if "increment" not in config and config:  # saved before Δ_θ was a setting: the axis steps,
                config["increment"] = self.space.steps.tolist()  # which the stage check below confirms
            own = dict(state["incremental"])
            loaded = IncrementalState(
                stage=int(own["stage"]),
                window_frames=int(own["window_frames"]),
                window_episodes=int(own["window_episodes"]),
                window_return_sum=float(own["window_return_sum"]),
                advances_at_frame=[int(f) for f in own.get("advances_at_frame", [])],
            )
        except (KeyError, TypeError, ValueError, OverflowError) as exc:  # 10**400 overflows a float
            raise CheckpointError(f"{self.name}: corrupt teacher state ({exc!r})") from None
        if stages.shape != self.stages.shape or not np.array_equal(stages, self.stages):
            raise CheckpointError(
                f"{self.name}: the saved stages {stages.tolist()} differ from this space's curriculum"
            )
        if config != self._config():
            raise CheckpointError(
                f"{self.name}: state was saved with settings {config}, this teacher has {self._config()}"
            )
        if not 0 <= loaded.stage < self.num_stages:
            raise CheckpointError(f"{self.name}: saved stage {loaded.stage} outside 0..{self.num_stages - 1}")
        if loaded.window_frames < 0 or loaded.window_episodes < 0:
            raise CheckpointError(f"{self.name}: negative window counts in {own}")
        super().load_state_dict(state)
        self.state = loaded
