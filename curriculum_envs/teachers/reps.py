"""Episodic Relative Entropy Policy Search (REPS): the REPSUPDATE step of CURATE's Algorithm 2.

* :func:`reps_dual` — the dual g(η) of the REPS problem and its derivative g'(η).
* :func:`reps_weights` — the temperature η* that minimizes the dual and the sample weights it gives.
* :func:`weights_kl` — KL of the reweighted sample distribution from the uniform one (the bound ε).
* :func:`weighted_gaussian_fit` — the weighted maximum-likelihood Gaussian N(μ', Σ') of samples.
* :func:`reps_update` — samples θ_j and curriculum rewards ν_j in, the next (μ, Σ) and η out.

REPS keeps the curriculum policy's search local: among all distributions over the evaluated
samples θ_j it picks the one with the largest expected curriculum reward ν whose KL divergence
from the sampling distribution stays below ε. That distribution reweights the samples by
exp(ν_j / η); fitting a Gaussian to the reweighted samples gives the next (μ, Σ).

Everything here is a pure function of arrays, with no teacher state, so that each piece can be
checked against hand-computed values.

Example:
    >>> import numpy as np
    >>> weights, eta = reps_weights([0.0, 0.0, 0.0], epsilon=0.75, eta_min=0.05)
    >>> weights.tolist(), eta
    ([0.3333333333333333, 0.3333333333333333, 0.3333333333333333], 0.05)
    >>> weights, eta = reps_weights([0.0, 0.5, 1.0, 0.2], epsilon=0.75, eta_min=0.05)
    >>> int(np.argmax(weights)), bool(abs(weights_kl(weights) - 0.75) < 1e-6)
    (2, True)
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["reps_dual", "reps_weights", "weights_kl", "weighted_gaussian_fit", "reps_update"]

ArrayLike = Sequence[float] | np.ndarray


def _as_rewards(rewards: ArrayLike) -> np.ndarray:
    nu = np.asarray(rewards, dtype=np.float64)
    if nu.ndim != 1 or nu.size == 0:
        raise ValueError(f"REPS needs a non-empty 1-D array of rewards ν, got shape {nu.shape}")
    if not np.isfinite(nu).all():
        raise ValueError(f"REPS rewards ν must be finite, got {nu!r}")
    return nu


def _check_positive(value: float, what: str) -> float:
    number = float(value)
    if not np.isfinite(number) or number <= 0:
        raise ValueError(f"{what} must be a positive finite number, got {value!r}")
    return number


def reps_dual(eta: float, rewards: ArrayLike, epsilon: float) -> tuple[float, float]:
    """The REPS dual g(η) and its derivative g'(η), with the max-subtraction trick.

    g(η) = η ε + ν_max + η log((1/N) Σ_i exp((ν_i − ν_max)/η)). Subtracting ν_max makes every
    exponent ≤ 0 and the largest one exactly 0, so the sum is ≥ 1: the exponentials cannot
    overflow and the logarithm never sees zero. g is convex in η > 0; its minimizer η* is the
    temperature at which the reweighted samples are exactly ε (in KL) away from uniform.
    """
    nu = _as_rewards(rewards)
    eta = _check_positive(eta, "temperature η")
    advantage = nu - nu.max()
    with np.errstate(over="ignore", under="ignore"):
        # advantage/η may underflow to -inf for a tiny η; exp(-inf) = 0 is the right limit.
        weights = np.exp(advantage / eta)
    total = float(weights.sum())  # ≥ 1: the best sample contributes exp(0)
    log_mean = float(np.log(total / nu.size))
    value = eta * epsilon + float(nu.max()) + eta * log_mean
    gradient = epsilon + log_mean - float(weights @ advantage) / (eta * total)
    return value, gradient


def reps_weights(rewards: ArrayLike, epsilon: float, eta_min: float) -> tuple[np.ndarray, float]:
    """Normalized REPS sample weights and the temperature η* that produced them.

    η* minimizes the dual :func:`reps_dual` over [η_min, ∞). As g is convex, η* is η_min when
    g'(η_min) ≥ 0 and otherwise the root of g' (increasing), found by bracketing and Brent's
    method. The search runs in units where the rewards span exactly 1 (ν shifted by ν_max and
    divided by its range) and over log η, so its start and tolerances fit every reward scale;
    η* is reported back in reward units.

    Degenerate inputs give uniform weights and η* = η_min, never a division by zero or a warning:
    when all ν_i are equal (all zero included) or there is a single sample, the dual reduces to
    η ε + ν_max, whose minimum on [η_min, ∞) is η_min, and every weight exp(0) is the same.

    Args:
        rewards: ν_j, one curriculum reward per sample, finite.
        epsilon: ε, the relative-entropy bound (the paper uses 0.75).
        eta_min: η_min, the smallest temperature allowed (the paper uses 0.05); keeps the weights
            from collapsing onto the single best sample when the KL bound cannot be met.

    Returns:
        (weights, η*): non-negative weights summing to 1, and η* in the units of ``rewards``.
    """
    nu = _as_rewards(rewards)
    epsilon = _check_positive(epsilon, "relative entropy bound ε")
    eta_min = _check_positive(eta_min, "minimum temperature η_min")
    n = nu.size
    # Halves keep the range finite even for rewards near ±1.8e308; units cancel below.
    half_range = float(nu.max() / 2.0 - nu.min() / 2.0)
    if n == 1 or half_range == 0.0:
        return np.full(n, 1.0 / n), eta_min
    # u_i = (ν_i − ν_max) / (ν_max − ν_min) ∈ [−1, 0]; η_u = η / (ν_max − ν_min).
    unit = (nu / 2.0 - nu.max() / 2.0) / half_range
    lower = (eta_min / 2.0) / half_range
    if not np.isfinite(lower):  # range so small that exp(u/η_min) is 1 for every sample
        return np.full(n, 1.0 / n), eta_min

    def slope(log_eta: float) -> float:
        return reps_dual(math.exp(log_eta), unit, epsilon)[1]

    log_lower = math.log(lower)
    # g is convex: if it already rises at η_min, the bound is the minimizer (the KL bound cannot
    # be reached, e.g. with N ≤ e^ε samples, or rewards spread much less than η_min).
    if slope(log_lower) >= 0.0:
        log_eta = log_lower
    else:
        # g' is increasing and negative at η_min: bracket its root by doubling steps in log η, then
        # Brent's method. A scalar root search needs no BLAS, whose thread hand-offs made the
        # earlier L-BFGS-B fit cost tens of milliseconds on a small shared machine.
        high, step = max(log_lower, 0.0) + 1.0, 1.0
        while slope(high) <= 0.0:
            step *= 2.0
            high += step
        log_eta = root_finder()(slope, log_lower, high, xtol=1e-13, rtol=4 * np.finfo(float).eps)
    eta_unit = math.exp(log_eta)
    with np.errstate(over="ignore", under="ignore"):
        weights = np.exp(unit / eta_unit)
    weights = weights / weights.sum()
    eta = min(eta_unit * 2.0 * half_range, sys.float_info.max)
    return weights, float(max(eta, eta_min))


def root_finder() -> Callable[..., float]:
    """scipy's Brent root finder, imported on first use rather than with the package (importing
    scipy.optimize costs ≈ 0.35 s). :class:`~curriculum_envs.teachers.curate.Curate` asks for it
    when it is made, so that cost is paid there and not as a stall in the middle of training, at
    the first update."""
    from scipy.optimize import brentq

    return brentq


def weights_kl(weights: ArrayLike) -> float:
    """KL(p ‖ uniform) = Σ_i p_i log(N p_i) of normalized sample weights p (0 log 0 = 0).

    This is the KL divergence REPS bounds by ε: at an interior η* (not at η_min) it equals ε.
    """
    p = np.asarray(weights, dtype=np.float64)
    if p.ndim != 1 or p.size == 0 or not np.isfinite(p).all() or (p < 0).any() or p.sum() <= 0:
        raise ValueError(f"weights must be a non-empty 1-D array of non-negative finite numbers, got {p!r}")
    p = p / p.sum()
    positive = p[p > 0]
    return float(np.sum(positive * np.log(p.size * positive)))


def weighted_gaussian_fit(
    samples: np.ndarray, weights: ArrayLike, ridge: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Weighted maximum-likelihood Gaussian of samples: REPS's new (μ, Σ).

    μ' = Σ d_i θ_i / Σ d_i and Σ' = Σ d_i (θ_i − μ')(θ_i − μ')ᵀ / Z with the unbiased
    normalizer Z = Σ d_i − Σ d_i² / Σ d_i, which corrects for the effective sample size of the
    weights just as N − 1 does for equal weights. When one sample carries (numerically) all the
    weight, Z → 0 and the unbiased estimate is 0/0; the biased normalizer Σ d_i is used instead,
    which gives the (near-)zero spread those weights describe. ``ridge``·I is added so Σ' stays
    positive definite and can be sampled from (Cholesky) in the next round.

    Args:
        samples: θ_i, shape (N, dim).
        weights: d_i ≥ 0, shape (N,), not all zero; their scale does not matter.
        ridge: added to the diagonal of Σ'.

    Returns:
        (μ', Σ') with shapes (dim,) and (dim, dim); Σ' is symmetric.
    """
    theta = np.asarray(samples, dtype=np.float64)
    if theta.ndim != 2 or theta.shape[0] == 0:
        raise ValueError(f"samples must have shape (N, dim) with N ≥ 1, got {theta.shape}")
    if not np.isfinite(theta).all():
        raise ValueError("samples must be finite")
    d = np.asarray(weights, dtype=np.float64)
    if d.shape != (theta.shape[0],):
        raise ValueError(f"expected {theta.shape[0]} weights, got shape {d.shape}")
    if not np.isfinite(d).all() or (d < 0).any() or d.sum() <= 0:
        raise ValueError(f"weights must be non-negative, finite and not all zero, got {d!r}")
    ridge = float(ridge)
    if not np.isfinite(ridge) or ridge < 0:
        raise ValueError(f"ridge must be a non-negative finite number, got {ridge!r}")
    p = d / d.sum()
    mean = p @ theta
    centred = theta - mean
    scatter = (p[:, None] * centred).T @ centred
    z = 1.0 - float(p @ p)  # Z / Σ d_i for the normalized weights
    cov = scatter / z if z > 1e-12 else scatter
    cov = (cov + cov.T) / 2.0 + ridge * np.eye(theta.shape[1])
    return mean, cov


def reps_update(
    samples: np.ndarray, rewards: ArrayLike, epsilon: float, eta_min: float, ridge: float = 1e-6
) -> tuple[np.ndarray, np.ndarray, float]:
    """REPSUPDATE(θ_eval, ν_eval, ε, η) of Algorithm 2: the next (μ, Σ) and the temperature η*.

    Reweights the samples θ_j by exp(ν_j / η*) (:func:`reps_weights`) and fits the weighted
    Gaussian (:func:`weighted_gaussian_fit`). Clipping μ to the task space is the caller's job:
    this function knows nothing about Θ.
    """
    theta = np.asarray(samples, dtype=np.float64)
    nu = _as_rewards(rewards)
    if theta.ndim != 2 or theta.shape[0] != nu.size:
        raise ValueError(f"samples of shape {theta.shape} do not match {nu.size} rewards")
    weights, eta = reps_weights(nu, epsilon, eta_min)
    mean, cov = weighted_gaussian_fit(theta, weights, ridge=ridge)
    return mean, cov, eta
