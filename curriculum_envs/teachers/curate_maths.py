"""CURATE's maths as pure functions of arrays (no teacher state): Eq. 4-7, App. B.1, DISCRETIZEGAUSSIAN.

* :func:`competence_reward` — Eq. 5, R_comp = R_j / R_S on unsolved tasks, 0 on solved ones.
* :func:`difficulty_penalty` — Eq. 6, L_diff = λ_θ ‖θ_j − θ_e‖.
* :func:`orthogonal_distance`, :func:`distance_penalty` — Eq. 7, L_dist = λ_d ‖(θ_j−θ_i) ⊥ (θ_t−θ_i)‖.
* :func:`curriculum_reward` — Eq. 4, ν_j = R_comp − L_diff (initial update) or R_comp − L_dist.
* :func:`farthest_corner`, :func:`automatic_hyperparameters` — App. B.1's heuristics.
* :func:`gaussian_factor`, :func:`sample_gaussian`, :func:`discretized_gaussian_sample` — N(μ, Σ)
  and DISCRETIZEGAUSSIAN.

Kept apart from the teacher (:mod:`curriculum_envs.teachers.curate`) so golden values can be
checked by hand; the teacher only holds state and calls these in the order of the algorithm boxes.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from curriculum_envs.spaces import TaskSpace

__all__ = [
    "competence_reward",
    "difficulty_penalty",
    "orthogonal_distance",
    "distance_penalty",
    "curriculum_reward",
    "farthest_corner",
    "CurateHyperparameters",
    "automatic_hyperparameters",
    "LAMBDA_READINGS",
    "gaussian_factor",
    "sample_gaussian",
    "discretized_gaussian_sample",
]

LAMBDA_READINGS = ("bounded", "printed")
"""The two readings of App. B.1's λ_θ and λ_d formulas (see :func:`automatic_hyperparameters`)."""

_MAX_ENUMERATED_AXES = 16
"""Up to this many free axes, :func:`farthest_corner` checks all 2^k corners of the box."""


# ----------------------------------------------------------------------------- Eq. 4-7
def _scalar_or_array(values: np.ndarray) -> float | np.ndarray:
    return float(values) if values.ndim == 0 else values


def competence_reward(returns: float | Sequence[float] | np.ndarray, solved_threshold: float) -> float | np.ndarray:
    """Eq. 5: R_comp = (R_j / R_S)·1[R_j < R_S].

    Rewards competence on tasks not yet solved: the highest-return unsolved tasks score highest,
    and a solved task (R_j ≥ R_S) scores 0 because there is nothing left to learn there.

    >>> competence_reward([0.35, 0.7, 1.0, 0.0], solved_threshold=0.7).tolist()
    [0.5, 0.0, 0.0, 0.0]
    """
    threshold = float(solved_threshold)
    if not np.isfinite(threshold) or threshold <= 0:
        raise ValueError(f"the competence reward R_j / R_S needs a positive R_S, got {solved_threshold!r}")
    r = np.asarray(returns, dtype=np.float64)
    return _scalar_or_array(np.where(r < threshold, r / threshold, 0.0))


def difficulty_penalty(thetas: np.ndarray, theta_e: np.ndarray, lambda_theta: float) -> float | np.ndarray:
    """Eq. 6: L_diff = λ_θ ‖θ_j − θ_e‖₂, for one θ_j (shape (dim,)) or a batch (n, dim).

    A small pull towards the easiest task θ_e in the initial update, so that a curriculum whose
    samples all return zero still moves towards easy tasks instead of staying uniform.
    """
    theta = np.asarray(thetas, dtype=np.float64)
    return _scalar_or_array(float(lambda_theta) * np.linalg.norm(theta - np.asarray(theta_e, float), axis=-1))


def orthogonal_distance(thetas: np.ndarray, theta_i: np.ndarray, theta_t: np.ndarray) -> float | np.ndarray:
    """‖(θ_j − θ_i) ⊥ (θ_t − θ_i)‖₂: the distance of θ_j from the line through θ_i and θ_t.

    The vector rejection v − (v·u / u·u) u of v = θ_j − θ_i from u = θ_t − θ_i. When θ_t = θ_i
    there is no line; the projection onto the zero vector is zero, so the rejection is all of v
    and the result is ‖θ_j − θ_i‖ (no division by zero).

    >>> orthogonal_distance(np.array([1.0, 1.0]), np.zeros(2), np.array([2.0, 0.0]))
    1.0
    """
    theta = np.asarray(thetas, dtype=np.float64)
    v = theta - np.asarray(theta_i, dtype=np.float64)
    u = np.asarray(theta_t, dtype=np.float64) - np.asarray(theta_i, dtype=np.float64)
    uu = float(u @ u)
    rejection = v if uu == 0.0 else v - np.multiply.outer(v @ u / uu, u)
    return _scalar_or_array(np.linalg.norm(rejection, axis=-1))


def distance_penalty(
    thetas: np.ndarray, theta_i: np.ndarray, theta_t: np.ndarray, lambda_d: float
) -> float | np.ndarray:
    """Eq. 7: L_dist = λ_d ‖(θ_j − θ_i) ⊥ (θ_t − θ_i)‖₂.

    Task directedness: keeps later updates near the straight line from the learned starting point
    θ_i to the target θ_t instead of meandering through Θ.
    """
    return _scalar_or_array(float(lambda_d) * np.asarray(orthogonal_distance(thetas, theta_i, theta_t)))


def curriculum_reward(
    thetas: np.ndarray,
    returns: Sequence[float] | np.ndarray,
    *,
    solved_threshold: float,
    theta_e: np.ndarray,
    theta_t: np.ndarray,
    lambda_theta: float = 0.0,
    lambda_d: float = 0.0,
    use_diff: bool = False,
    use_dist: bool = False,
    theta_i: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 4: ν_j = R_comp − L_diff (``use_diff``, the initial update) and/or − L_dist (``use_dist``).

    Written as Algorithm 2 computes it, so both flags may be set; CURATE sets exactly one.

    Args:
        thetas: the continuous samples θ_j, shape (N_s, dim).
        returns: R_j, shape (N_s,).
        theta_i: the start of the learned curriculum; required with ``use_dist``.
    """
    theta = np.atleast_2d(np.asarray(thetas, dtype=np.float64))
    r = np.asarray(returns, dtype=np.float64).reshape(-1)
    if r.shape[0] != theta.shape[0]:
        raise ValueError(f"{r.shape[0]} returns for {theta.shape[0]} samples θ_j")
    # Alg. 2: ν_j ← R_j / R_S if R_j < R_S else 0 (Eq. 5)
    nu = np.asarray(competence_reward(r, solved_threshold), dtype=np.float64).reshape(-1)
    if use_diff:  # Alg. 2: ν_j ← ν_j − λ_θ ‖θ_j − θ_e‖ (Eq. 6)
        nu = nu - np.asarray(difficulty_penalty(theta, theta_e, lambda_theta)).reshape(-1)
    if use_dist:  # Alg. 2: ν_j ← ν_j − λ_d ‖(θ_j − θ_i) ⊥ (θ_t − θ_i)‖ (Eq. 7)
        if theta_i is None:
            raise ValueError("the orthogonal distance loss L_dist needs θ_i")
        nu = nu - np.asarray(distance_penalty(theta, theta_i, theta_t, lambda_d)).reshape(-1)
    return nu


# ------------------------------------------------------------------------- App. B.1
def farthest_corner(space: TaskSpace) -> np.ndarray:
    """θ_d: the corner of the box Θ farthest from the line through θ_e and θ_t.

    The distance to a line is convex, so its maximum over the box lies at a corner. Up to 16
    axes of positive extent every corner is checked; beyond that (2^k corners would be too many)
    a single-axis-flip local search from θ_e returns a local maximum. Fixed axes stay fixed.
    """
    theta_e, theta_t = space.easiest, space.target_task
    free = np.flatnonzero(space.high > space.low)
    base = space.low.copy()

    def distance(corner: np.ndarray) -> np.ndarray:
        return np.asarray(orthogonal_distance(corner, theta_e, theta_t))

    if free.size == 0:  # a single task: it is every corner
        return base
    if free.size <= _MAX_ENUMERATED_AXES:
        choices = np.array(list(itertools.product((0, 1), repeat=int(free.size))), dtype=bool)
        choices = choices.reshape(-1, free.size)
        corners = np.repeat(base[None, :], choices.shape[0], axis=0)
        corners[:, free] = np.where(choices, space.high[free], space.low[free])
        return corners[int(np.argmax(distance(corners)))]
    corner, best = base, float(distance(base))
    improved = True
    while improved:
        improved = False
        for axis in free:
            flipped = corner.copy()
            flipped[axis] = space.high[axis] if corner[axis] == space.low[axis] else space.low[axis]
            value = float(distance(flipped))
            if value > best:
                corner, best, improved = flipped, value, True
    return corner


@dataclass(frozen=True)
class CurateHyperparameters:
    """App. B.1's automatically determined quantities for one task space.

    Attributes:
        mean0, cov0: INITIALIZERANDOMCURRICULUMPOLICY's (μ_0, Σ_0), the Gaussian closest to U(Θ).
        delta_mean: Δμ, the curriculum advancement on solve.
        cov_update: Σ_u, the covariance every later update starts from.
        lambda_theta: λ_θ, weight of L_diff (Eq. 6).
        lambda_d: λ_d, weight of L_dist (Eq. 7).
        corner: θ_d, the corner used for λ_d.
    """

    mean0: np.ndarray
    cov0: np.ndarray
    delta_mean: np.ndarray
    cov_update: np.ndarray
    lambda_theta: float
    lambda_d: float
    corner: np.ndarray


def automatic_hyperparameters(
    space: TaskSpace, min_variance: float = 1e-6, *, theta_reading: str = "printed", d_reading: str = "bounded"
) -> CurateHyperparameters:
    """App. B.1 with θ_e = ``space.easiest`` and θ_t = ``space.target_task``.

    1. INITIALIZERANDOMCURRICULUMPOLICY: μ_0 = the centre of the box and Σ_0 =
       ``space.uniform_gaussian()``, the moment-matched Gaussian, which is the exact KL(U‖N)
       minimizer, so no numerical optimization is needed. (B.1 writes μ_0 = (θ_e + θ_t)/2, the
       same point when θ_t = max(Θ).)
    2. Δμ = (θ_t − θ_e)/10, the advancement on solve.
    3. Σ_u = diag(((θ_t − θ_e)/5)²); axes where θ_t = θ_e get ``min_variance`` so Σ_u stays
       positive definite.
    4. λ_θ, weight of L_diff = λ_θ ‖θ_j − θ_e‖. B.1 prints "λ_θ ← 0.1 ‖θ_t − θ_e‖" and adds
       "this means that the penalty on the curriculum reward will be no worse than 0.1", which
       only the reciprocal satisfies. ``theta_reading="bounded"`` takes λ_θ = 0.1 / ‖θ_t − θ_e‖ (the
       penalty is 0.1 at θ_t, whatever the space's extent); ``"printed"`` takes the product,
       whose largest penalty 0.1·‖θ_t − θ_e‖² grows with the square of the extent (0.9 on
       MultiRoom, 1.8 on Leaper, ≈ 46 on BipedalWalker). λ_θ = 0 when θ_t = θ_e.
    5. λ_d, weight of L_dist, with θ_d the corner of Θ farthest from the θ_e→θ_t line
       (:func:`farthest_corner`) and D = ‖(θ_d − θ_e) ⊥ (θ_t − θ_e)‖ its distance: B.1 prints
       "λ_d ← 0.5 D". ``d_reading="bounded"`` takes λ_d = 0.5 / D (L_dist is 0.5 at the most off-line
       corner), ``"printed"`` the product (L_dist = 0.5 D² there: 2.25 at Leaper's corner,
       above R_comp ≤ 1). λ_d = 0 when no corner lies off the line (e.g. any 1-D space, where
       L_dist is 0 anyway).

    The defaults are the printed λ_θ and the bounded λ_d; :class:`~curriculum_envs.teachers.curate.Curate`'s
    docstring gives the evidence.

    >>> from curriculum_envs.spaces import Axis
    >>> box = TaskSpace([Axis("a", 0, 3, kind="int"), Axis("b", 0, 3, kind="int")])
    >>> hp = automatic_hyperparameters(box)
    >>> hp.delta_mean.tolist(), np.diag(hp.cov_update).round(4).tolist()
    ([0.3, 0.3], [0.36, 0.36])
    >>> round(hp.lambda_theta, 5), round(hp.lambda_d, 5)
    (0.42426, 0.2357)
    >>> other = automatic_hyperparameters(box, theta_reading="bounded", d_reading="printed")
    >>> round(other.lambda_theta, 5), round(other.lambda_d, 5)
    (0.02357, 1.06066)
    """
    for name, reading in (("theta_reading", theta_reading), ("d_reading", d_reading)):
        if reading not in LAMBDA_READINGS:
            raise ValueError(f"{name} must be one of {LAMBDA_READINGS} (App. B.1's λ formulas), got {reading!r}")
    theta_e, theta_t = space.easiest, space.target_task
    span = theta_t - theta_e
    mean0, cov0 = space.uniform_gaussian(min_variance=min_variance)
    delta_mean = span / 10.0
    cov_update = np.diag(np.maximum((span / 5.0) ** 2, min_variance))
    scale = max(1.0, float(np.linalg.norm(space.high - space.low)))
    length = float(np.linalg.norm(span))
    corner = farthest_corner(space)
    off_line = float(orthogonal_distance(corner, theta_e, theta_t))
    if theta_reading == "printed":
        lambda_theta = 0.1 * length
    else:
        lambda_theta = 0.1 / length if length > 1e-12 * scale else 0.0
    if d_reading == "printed":
        lambda_d = 0.5 * off_line
    else:
        lambda_d = 0.5 / off_line if off_line > 1e-12 * scale else 0.0
    return CurateHyperparameters(mean0, cov0, delta_mean, cov_update, lambda_theta, lambda_d, corner)


# ------------------------------------------------------------------ DISCRETIZEGAUSSIAN
def gaussian_factor(cov: np.ndarray) -> np.ndarray:
    """A factor L with L Lᵀ = Σ: the Cholesky factor, or for a Σ that is only positive
    semi-definite (no ridge) its eigen-decomposition with negative round-off eigenvalues clipped
    to 0. Kept apart from the draws so a teacher can factor Σ once per update, not once per task."""
    sigma = np.asarray(cov, dtype=np.float64)
    try:
        return np.linalg.cholesky(sigma)
    except np.linalg.LinAlgError:
        eigenvalues, eigenvectors = np.linalg.eigh((sigma + sigma.T) / 2.0)
        return eigenvectors * np.sqrt(np.clip(eigenvalues, 0.0, None))


def sample_gaussian(
    mean: np.ndarray, cov: np.ndarray, rng: np.random.Generator, n: int, *, factor: np.ndarray | None = None
) -> np.ndarray:
    """n draws from N(μ, Σ), shape (n, dim), as μ + z Lᵀ with L = :func:`gaussian_factor` (Σ)
    (or the ``factor`` given, which must be that of ``cov``)."""
    mu = np.asarray(mean, dtype=np.float64)
    factor = gaussian_factor(cov) if factor is None else factor
    z = rng.standard_normal((int(n), mu.shape[0]))
    return mu + z @ factor.T


def discretized_gaussian_sample(
    space: TaskSpace,
    mean: np.ndarray,
    cov: np.ndarray,
    rng: np.random.Generator,
    n: int,
    *,
    factor: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Draw θ_j ~ N(μ, Σ) and map them to playable tasks: (continuous θ_j, discretize(θ_j)).

    DISCRETIZEGAUSSIAN as a sampler: clip into the bounds and round integer axes
    (``space.discretize``). CURATE scores ν_j on the continuous θ_j and plays the discrete task.
    """
    thetas = sample_gaussian(mean, cov, rng, n, factor=factor)
    return thetas, space.discretize(thetas)
