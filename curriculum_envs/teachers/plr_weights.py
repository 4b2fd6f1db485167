"""The maths of Prioritized Level Replay as pure functions of arrays (no teacher state).

* :func:`rank_weights` — P_S, rank prioritization: h_i = (1/rank_i)^(1/β), normalized.
* :func:`average_ranks` — the ranks it uses, ties sharing their mean rank.
* :func:`staleness_weights` — P_C, staleness c_i normalized (uniform when every c_i = 0).
* :func:`replay_distribution` — P = (1 − ρ)·P_S + ρ·P_C over the levels in the buffer.
* :func:`replacement_slot` — Robust PLR's buffer rule: the lowest-support slot, if the newcomer's
  score is at least that slot's score.
* :func:`maxmc_score` — the return-based score used when no learner score arrives.
* :func:`neighbour_baseline` — its value estimate: the mean return of the nearest recent episodes.
* :func:`easiness`, :func:`choose_easy_bases` — ACCEL's choice of the replayed levels to edit
  (:data:`BASE_ORDERS`).

Jiang et al. (2021b, Eq. 1-3): levels are ranked by score S_i (rank 1 = highest score) and
weighted by h(S_i) = (1/rank(S_i))^(1/β); the staleness term c_i counts the level samples since
level i was last sampled. Two bugs of reference implementations are avoided here: the weights
never divide by zero (the highest-ranked level has weight 1 before normalization, so the sum is at
least 1; an all-zero staleness gives the uniform distribution), and the temperature β is applied
as the power 1/β, never as a division of the scores.

Example (the buffer of ``tests/curriculum_envs/teachers/test_plr.py``, worked by hand there):
    >>> rank_weights([0.5, 2.0, 1.0, 0.1], temperature=0.5).round(4).tolist()
    [0.078, 0.7024, 0.1756, 0.0439]
    >>> replay_distribution([0.5, 2.0, 1.0, 0.1], [3, 0, 1, 4], 0.5, 0.3).round(4).tolist()
    [0.1671, 0.4917, 0.1604, 0.1807]
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "average_ranks",
    "rank_weights",
    "staleness_weights",
    "replay_distribution",
    "replacement_slot",
    "maxmc_score",
    "neighbour_baseline",
    "easiness",
    "choose_easy_bases",
    "BASE_ORDERS",
]


def _vector(values: Sequence[float] | np.ndarray, what: str) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64).reshape(-1)
    if not np.isfinite(array).all():
        raise ValueError(f"{what} must be finite, got {array!r}")
    return array


def average_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks 1 … n of ``values`` in ascending order, ties sharing the mean of the ranks they span
    (``scipy.stats.rankdata(values, method="average")``, which a golden test compares against;
    computed here because importing scipy.stats costs ≈ 0.5 s at ``import curriculum_envs``).
    """
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    n = x.size
    order = np.argsort(x)  # a tie group's members all get its mean rank: their order is irrelevant,
    # so the unstable sort (3× faster than a stable one on a 4000-level buffer) gives the same ranks
    ordered = x[order]
    starts = np.flatnonzero(np.r_[True, ordered[1:] != ordered[:-1]])  # first position of each tie group
    ends = np.r_[starts[1:], n]  # one past its last
    group_rank = (starts + ends + 1) / 2.0  # mean of the 1-based ranks starts+1 … ends
    ranks = np.empty(n)
    ranks[order] = np.repeat(group_rank, ends - starts)
    return ranks


def rank_weights(scores: Sequence[float] | np.ndarray, temperature: float) -> np.ndarray:
    """P_S: h_i = (1/rank_i)^(1/β) normalized over the given (seen) levels.

    rank_i = 1 for the highest score. Tied scores share the average of the ranks they span
    (scores [3, 1, 1] have ranks [1, 2.5, 2.5]), so tied levels get equal weight and a buffer whose
    scores are all equal is replayed uniformly. The reference implementation breaks ties by the
    order of an unstable argsort instead, which puts nearly all the mass of a tied buffer on one
    arbitrary level at small β.

    The power is computed in log space, exp(−log(rank_i)/β), which cannot overflow; the top level
    has weight exp(0) = 1, so the normalizer is at least 1 and never zero.

    Args:
        scores: S_i of each level, shape (n,); n = 0 gives an empty array.
        temperature: β > 0 (Table 2: 0.3 on MultiRoom, 0.1 on Procgen).
    """
    beta = float(temperature)
    if not np.isfinite(beta) or beta <= 0:
        raise ValueError(f"the rank temperature β must be a positive number, got {temperature!r}")
    s = _vector(scores, "level scores")
    if s.size == 0:
        return s
    ranks = average_ranks(-s)
    log_h = -np.log(ranks) / beta
    h = np.exp(log_h - log_h.max())
    return h / h.sum()


def staleness_weights(staleness: Sequence[float] | np.ndarray) -> np.ndarray:
    """P_C: c_i / Σ_j c_j, and the uniform distribution when every c_i is 0.

    c_i ≥ 0 is the number of level samples handed out since level i was last handed out
    (the reference's "power" staleness transform at temperature 1).
    """
    c = _vector(staleness, "staleness")
    if (c < 0).any():
        raise ValueError(f"staleness counts must be non-negative, got {c!r}")
    if c.size == 0:
        return c
    total = float(c.sum())
    return c / total if total > 0 else np.full(c.size, 1.0 / c.size)


def replay_distribution(
    scores: Sequence[float] | np.ndarray,
    staleness: Sequence[float] | np.ndarray,
    temperature: float,
    staleness_coef: float,
) -> np.ndarray:
    """P_replay = (1 − ρ)·P_S + ρ·P_C over the buffer's levels (Jiang et al., 2021b, Eq. 3).

    Args:
        scores: S_i, shape (n,).
        staleness: c_i, shape (n,).
        temperature: β of :func:`rank_weights`.
        staleness_coef: ρ ∈ [0, 1].
    """
    rho = float(staleness_coef)
    if not 0.0 <= rho <= 1.0:
        raise ValueError(f"the staleness coefficient ρ must lie in [0, 1], got {staleness_coef!r}")
    p_s = rank_weights(scores, temperature)
    p_c = staleness_weights(staleness)
    if p_s.shape != p_c.shape:
        raise ValueError(f"{p_s.size} scores but {p_c.size} staleness counts")
    return (1.0 - rho) * p_s + rho * p_c


def replacement_slot(
    support: Sequence[float] | np.ndarray, scores: Sequence[float] | np.ndarray, score: float
) -> int | None:
    """Where a new level of score ``score`` enters a full buffer, or None if it does not.

    The slot with the least replay support (the smallest P_replay, the first on ties) is replaced
    only if the newcomer's score is at least that slot's score (Robust PLR's ``replay_support``
    buffer priority).

    >>> replacement_slot([0.5, 0.1, 0.4], [2.0, 1.0, 0.5], 1.0), replacement_slot([0.5, 0.1, 0.4], [2.0, 1.0, 0.5], 0.9)
    (1, None)
    """
    p = _vector(support, "replay support")
    s = _vector(scores, "level scores")
    if p.size == 0 or p.size != s.size:
        raise ValueError(f"replacement needs a non-empty buffer with one score per slot, got {p.size} and {s.size}")
    slot = int(np.argmin(p))
    return slot if float(score) >= s[slot] else None


def maxmc_score(max_return: float, value_estimate: float) -> float:
    """The return-based level score: MaxMC = the best return ever seen on the level − V.

    Robust PLR's MaxMC score is the mean over an episode's steps of (max return on the level −
    V(s_t)). Without a learner there is no V(s_t); the teacher's stand-in for it is
    :func:`neighbour_baseline`, the mean return of the recent episodes nearest in Θ (what the
    agent usually gets on such tasks). The score is then high where the agent has done better on
    this level than it usually does on its task (the frontier, where returns vary), ≈ 0 on tasks
    it always solves or always fails, and negative on levels it has only done worse on.

    >>> maxmc_score(1.0, 0.25)
    0.75
    """
    return float(max_return) - float(value_estimate)


def neighbour_baseline(tasks: np.ndarray, returns: np.ndarray, task: np.ndarray, neighbours: int) -> float | None:
    """V̂(θ): the mean return of the ``neighbours`` recent episodes nearest to θ (all ties included).

    ``tasks`` (n, dim) should be normalized (the teacher passes ``space.normalize``); every episode
    at a distance no greater than the k-th smallest is averaged, so on integer spaces V̂(θ) is the
    mean return of all recent episodes of exactly θ once there are k of them. None when n = 0.

    >>> neighbour_baseline(np.array([[0.0], [0.0], [1.0], [0.5]]), np.array([1.0, 0.0, 4.0, 2.0]), np.array([0.0]), 1)
    0.5
    """
    x = np.asarray(tasks, dtype=np.float64)
    if x.shape[0] == 0:
        return None
    r = np.asarray(returns, dtype=np.float64).reshape(-1)
    if isinstance(neighbours, bool) or int(neighbours) != neighbours or neighbours < 1:
        raise ValueError(f"the number of neighbours must be a positive integer, got {neighbours!r}")
    distance = np.sum((x - np.asarray(task, dtype=np.float64)) ** 2, axis=1)
    k = min(int(neighbours), distance.size)
    radius = np.partition(distance, k - 1)[k - 1]
    return float(r[distance <= radius].mean())


def easiness(mean_returns: Sequence[float] | np.ndarray, mean_abs_gae: Sequence[float] | np.ndarray) -> np.ndarray:
    """ACCEL's "easy" value of a replayed level: mean return − clamp(mean |GAE|, −1, 1).

    >>> easiness([1.0, 0.5], [0.2, 3.0]).tolist()
    [0.8, -0.5]
    """
    r = _vector(mean_returns, "mean returns")
    g = _vector(mean_abs_gae, "mean |GAE|")
    if r.shape != g.shape:
        raise ValueError(f"{r.size} mean returns but {g.size} mean |GAE| values")
    return r - np.clip(g, -1.0, 1.0)


BASE_ORDERS = ("lowest", "highest")
"""Which end of ACCEL's easiness ranking :func:`choose_easy_bases` takes."""


def choose_easy_bases(values: Sequence[float] | np.ndarray, count: int, order: str = "lowest") -> np.ndarray:
    """Indices of the ``count`` levels ACCEL edits: the LOWEST easiness first by default.

    ``"lowest"`` is what the reference code the paper ran does (DCD's ``adversarial_runner``
    sorts mean return − clamped mean |GAE| ascending and takes the first four, under a comment
    that says "take top 4"); ``"highest"`` takes the top, as that comment and ACCEL's "easy"
    name suggest. Ties keep the earlier level first.

    >>> choose_easy_bases([0.1, 0.9, 0.5, 0.9], 2).tolist()
    [0, 2]
    >>> choose_easy_bases([0.1, 0.9, 0.5, 0.9], 2, order="highest").tolist()
    [1, 3]
    """
    v = _vector(values, "easiness values")
    if isinstance(count, bool) or int(count) != count or count < 1:
        raise ValueError(f"the number of base levels must be a positive integer, got {count!r}")
    if order not in BASE_ORDERS:
        raise ValueError(f"order must be one of {BASE_ORDERS}, got {order!r}")
    order_index = np.argsort(v if order == "lowest" else -v, kind="stable")
    return order_index[: int(count)]
