"""ALP-GMM (Portelas et al., 2020): sample tasks where the absolute learning progress is high.

* :func:`nearest_previous` — the nearest earlier task of a history (the latest one on ties).
* :func:`absolute_learning_progress` — ALP of a whole sequence of (task, reward) pairs.
* :func:`proportional_choice` — an index drawn with probability proportional to weights.
* :class:`MixtureParams` — a fitted Gaussian mixture over (θ, ALP), as plain lists.
* :func:`fit_alp_gmm` — fit GMMs of several sizes with scikit-learn, keep the best by AIC/BIC.
* :func:`sample_mixture_task` — a task from the component chosen by its mean ALP.
* :class:`AlpGmmConfig`, :class:`ALPGMM` — the teacher (registered as ``"alp_gmm"``, ``"alpgmm"``).

The algorithm (Portelas et al., 2020, Alg. 1), in the order of :meth:`ALPGMM.observe` /
:meth:`ALPGMM.sample`:

1. ALP: for each finished episode on task θ_new with (normalized) reward r_new, find the nearest
   previous task θ_old of the history and its reward r_old; alp_new = |r_new − r_old| (0 while the
   history holds fewer than 6 earlier episodes, as in the reference). (θ_new, r_new) joins the
   history.
2. Refit: after the bootstrap, every ``fit_rate`` episodes fit GMMs with k ∈ ``components``
   Gaussians on the last ``fit_rate`` points (θ, alp) and keep the one of lowest AIC.
3. Sample: during the bootstrap, and otherwise with probability ``random_task_ratio``, draw a
   uniform task; else pick a Gaussian with probability proportional to its mean ALP and draw θ
   from its θ-marginal, clipped to Θ.

Task spaces of any kind: θ is normalized to [0, 1] per axis (``space.normalize``) for the
nearest-neighbour distance and the mixture, so axes in different units weigh alike; sampled
points are mapped back and discretized, i.e. integer axes are handled by rounding (and uniform
draws are discrete-uniform on them). Deviations from the reference implementation
(TeachMyAgent): distances are taken on normalized tasks (the reference uses raw values), ties
between equally near previous tasks go to the latest one (the reference's k-d tree picks any),
and the history is capped at ``history_size`` episodes (the reference keeps all), so checkpoints
stay bounded.

Rewards are normalized with ``reward_range`` = (low, high) to [0, 1], clipped, as the reference
does with the env's reward bounds; ``None`` uses returns as they are (right for returns in [0, 1]).

Example:
    >>> from curriculum_envs.spaces import Axis, TaskSpace
    >>> space = TaskSpace([Axis("rooms", 1, 4, kind="int"), Axis("speed", 0.0, 1.0)])
    >>> teacher = ALPGMM(space, seed=0, fit_rate=20, components=[2, 3])
    >>> for _ in range(40):
    ...     task = teacher.sample()
    ...     teacher.observe(Episode(task, float(task[1] < 0.5), 10))
    >>> teacher.describe()["fits"], space.contains(teacher.sample())
    (2, True)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from curriculum_envs.errors import CheckpointError
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.spaces import TaskSpace
from curriculum_envs.teachers.base import Episode, Teacher, register_teacher
from curriculum_envs.teachers.readers import MAGNITUDE_LIMIT, SettingReader, StateReader

__all__ = [
    "nearest_previous",
    "absolute_learning_progress",
    "proportional_choice",
    "MixtureParams",
    "fit_alp_gmm",
    "sample_mixture_task",
    "AlpGmmConfig",
    "ALPGMM",
    "MIN_ALP_HISTORY",
]

MIN_ALP_HISTORY = 6
"""ALP is 0 until the history holds this many earlier episodes (the reference's ``len > 5``)."""


# ------------------------------------------------------------------------------ pure maths
def nearest_previous(history: np.ndarray, x: np.ndarray) -> int | None:
    """The row of ``history`` (n, dim) nearest to ``x`` in Euclidean distance; the last on ties.

    Returns None for an empty history.

    >>> nearest_previous(np.array([[0.0], [1.0], [0.0]]), np.array([0.2]))
    2
    """
    h = np.asarray(history, dtype=np.float64)
    if h.shape[0] == 0:
        return None
    d = np.sum((h - np.asarray(x, dtype=np.float64)) ** 2, axis=1)
    return int(np.flatnonzero(d == d.min())[-1])


def absolute_learning_progress(
    tasks: np.ndarray, rewards: Sequence[float] | np.ndarray, *, min_history: int = MIN_ALP_HISTORY
) -> np.ndarray:
    """ALP of every episode of a sequence: alp_n = |r_n − r_nn(n)|, nn(n) the nearest earlier task.

    alp_n = 0 while fewer than ``min_history`` episodes precede n. Tasks should be normalized
    (the teacher passes ``space.normalize(θ)``).

    >>> tasks = np.array([[0.0], [1.0], [0.1], [0.9]])
    >>> absolute_learning_progress(tasks, [0.0, 1.0, 0.5, 0.25], min_history=1).tolist()
    [0.0, 1.0, 0.5, 0.75]
    """
    x = np.atleast_2d(np.asarray(tasks, dtype=np.float64))
    r = np.asarray(rewards, dtype=np.float64).reshape(-1)
    if x.shape[0] != r.shape[0]:
        raise ValueError(f"{x.shape[0]} tasks but {r.shape[0]} rewards")
    alp = np.zeros(r.shape[0])
    for n in range(min_history, r.shape[0]):
        alp[n] = abs(r[n] - r[nearest_previous(x[:n], x[n])])
    return alp


def proportional_choice(weights: Sequence[float] | np.ndarray, rng: np.random.Generator) -> int:
    """An index with probability ∝ max(w_i, 0); uniform when no weight is positive."""
    w = np.clip(np.asarray(weights, dtype=np.float64).reshape(-1), 0.0, None)
    total = float(w.sum())
    if not total > 0:
        return int(rng.integers(w.size))
    return int(rng.choice(w.size, p=w / total))


@dataclass(frozen=True)
class MixtureParams:
    """A Gaussian mixture over (normalized θ, ALP): the last coordinate is the ALP."""

    weights: list[float]
    means: list[list[float]]
    covariances: list[list[list[float]]]
    criterion: float

    @property
    def components(self) -> int:
        """Number of Gaussians in the mixture."""
        return len(self.weights)

    @property
    def mean_alps(self) -> np.ndarray:
        """The ALP coordinate of each component's mean (what sampling is proportional to)."""
        return np.asarray(self.means, dtype=np.float64)[:, -1]


def fit_alp_gmm(
    points: np.ndarray,
    components: Sequence[int],
    seed: int,
    *,
    criterion: str = "aic",
    n_init: int = 1,
    reg_covar: float = 1e-6,
) -> MixtureParams:
    """Step 2: fit a full-covariance GMM for each k in ``components`` (k ≤ number of points), keep
    the lowest AIC (or BIC); the first on ties. Uses scikit-learn's ``GaussianMixture``.

    Args:
        points: (n, dim + 1) rows (normalized θ, alp).
        components: the candidate numbers of Gaussians (the reference: 2..10).
        seed: ``random_state`` of every fit (the teacher draws it from its generator).
    """
    try:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.mixture import GaussianMixture
        from threadpoolctl import threadpool_limits
    except ImportError as exc:  # pragma: no cover - the dependency is declared
        raise ImportError("ALP-GMM fits its mixture with scikit-learn: pip install scikit-learn") from exc
    data = np.asarray(points, dtype=np.float64)
    candidates = [int(k) for k in components if int(k) <= data.shape[0]]
    if not candidates:
        raise ValueError(f"no candidate size in {list(components)} fits {data.shape[0]} points")
    best: MixtureParams | None = None
    for k in candidates:
        gmm = GaussianMixture(
            n_components=k, covariance_type="full", random_state=int(seed), n_init=int(n_init), reg_covar=reg_covar
        )
        # One BLAS thread: the matrices are (dim+1)², and a thread pool only adds contention
        # (3-4× slower on a loaded 2-core machine).
        with warnings.catch_warnings(), threadpool_limits(limits=1):
            warnings.simplefilter("ignore", ConvergenceWarning)  # repeated points (integer axes)
            gmm.fit(data)
        value = float(gmm.aic(data) if criterion == "aic" else gmm.bic(data))
        if best is None or value < best.criterion:
            best = MixtureParams(
                weights=gmm.weights_.tolist(),
                means=gmm.means_.tolist(),
                covariances=gmm.covariances_.tolist(),
                criterion=value,
            )
    assert best is not None
    return best


def sample_mixture_task(space: TaskSpace, mixture: MixtureParams, rng: np.random.Generator) -> np.ndarray:
    """Step 3: a Gaussian ∝ its mean ALP, then θ from its θ-marginal, clipped and discretized."""
    index = proportional_choice(mixture.mean_alps, rng)
    mean = np.asarray(mixture.means[index], dtype=np.float64)[:-1]
    cov = np.asarray(mixture.covariances[index], dtype=np.float64)[:-1, :-1]
    x = np.clip(rng.multivariate_normal(mean, cov), 0.0, 1.0)
    return space.discretize(space.low + x * (space.high - space.low))


# ------------------------------------------------------------------------------ the teacher
@dataclass(frozen=True)
class AlpGmmConfig:
    """The settings of an :class:`ALPGMM` teacher (see its arguments); plain JSON values."""

    fit_rate: int
    bootstrap: int
    random_task_ratio: float
    components: list[int]
    criterion: str
    n_init: int
    reg_covar: float
    history_size: int
    reward_range: list[float] | None

    def __post_init__(self) -> None:
        read = SettingReader("alp_gmm")
        fit_rate = read.integer(self.fit_rate, "fit_rate", 2)
        object.__setattr__(self, "fit_rate", fit_rate)
        object.__setattr__(self, "bootstrap", read.integer(self.bootstrap, "bootstrap", 0))
        object.__setattr__(self, "n_init", read.integer(self.n_init, "n_init", 1))
        history = read.integer(self.history_size, "history_size", 1)
        if history < fit_rate:
            raise ValueError(f"alp_gmm: history_size ({history}) must be at least fit_rate ({fit_rate})")
        object.__setattr__(self, "history_size", history)
        object.__setattr__(self, "random_task_ratio", read.fraction(self.random_task_ratio, "random_task_ratio"))
        components = read.integers(self.components, "components", 1)
        if min(components) > fit_rate:
            raise ValueError(f"alp_gmm: components {self.components!r} need at least one size ≤ fit_rate {fit_rate}")
        object.__setattr__(self, "components", components)
        if self.criterion not in ("aic", "bic"):
            raise ValueError(f"alp_gmm: criterion must be 'aic' or 'bic', got {self.criterion!r}")
        object.__setattr__(self, "reg_covar", read.number(self.reg_covar, "reg_covar", minimum=0.0, strict=True))
        if self.reward_range is not None:
            object.__setattr__(self, "reward_range", list(read.interval(self.reward_range, "reward_range")))


_bad = StateReader("alp_gmm: ").bad


@register_teacher(aliases=("alpgmm",))
class ALPGMM(Teacher):
    """ALP-GMM: a Gaussian mixture over (θ, ALP), refitted periodically, sampled by mean ALP.

    See the module docstring for the steps and the deviations from the reference.

    Args:
        space: the task space Θ (integer, continuous or mixed axes).
        seed: seeds the teacher's generator (task draws and the mixture fits' random states).
        fit_rate: episodes between two fits, and the points each fit uses (250).
        bootstrap: episodes of uniform tasks before the first fit (default: ``fit_rate``).
        random_task_ratio: the fraction of uniform tasks after the bootstrap (0.2).
        components: the numbers of Gaussians tried at each fit (2..10).
        criterion: ``"aic"`` (the reference) or ``"bic"`` to choose among them.
        n_init: EM restarts per fit (1).
        reg_covar: added to every covariance's diagonal (scikit-learn's default 1e-6).
        history_size: earlier episodes the nearest-neighbour search looks at (≥ ``fit_rate``).
        reward_range: (low, high) bounds normalizing returns to [0, 1]; None keeps them as they are.

    Example:
        >>> from curriculum_envs.spaces import Axis, TaskSpace
        >>> teacher = ALPGMM(TaskSpace([Axis("size", 0.0, 2.0)]), seed=0, fit_rate=10, components=[2])
        >>> teacher.sample().shape, teacher.describe()["fits"]
        ((1,), 0)
    """

    name = "alp_gmm"

    def __init__(
        self,
        space: TaskSpace,
        *,
        seed: int | None = None,
        fit_rate: int = 250,
        bootstrap: int | None = None,
        random_task_ratio: float = 0.2,
        components: Sequence[int] = tuple(range(2, 11)),
        criterion: str = "aic",
        n_init: int = 1,
        reg_covar: float = 1e-6,
        history_size: int = 10_000,
        reward_range: Sequence[float] | None = None,
    ) -> None:
        super().__init__(space, seed=seed)
        self.config = AlpGmmConfig(
            fit_rate=fit_rate,
            bootstrap=fit_rate if bootstrap is None else bootstrap,
            random_task_ratio=random_task_ratio,
            components=components,
            criterion=criterion,
            n_init=n_init,
            reg_covar=reg_covar,
            history_size=history_size,
            reward_range=reward_range,
        )
        capacity = 2 * self.config.history_size
        self._x = np.zeros((capacity, space.dim))  # normalized tasks, chronological
        self._r = np.zeros(capacity)  # normalized rewards
        self._alp = np.zeros(capacity)
        self._n = 0  # rows in use; the history is the last history_size of them
        self.mixture: MixtureParams | None = None
        self.fits = 0

    # ------------------------------------------------------------------ views
    @property
    def history(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(normalized tasks, normalized rewards, ALPs) of the history, oldest first."""
        lo = max(0, self._n - self.config.history_size)
        return self._x[lo : self._n].copy(), self._r[lo : self._n].copy(), self._alp[lo : self._n].copy()

    def normalize_reward(self, episode_return: float) -> float:
        """The return scaled to [0, 1] by ``reward_range`` (clipped); unchanged without one."""
        bounds = self.config.reward_range
        if bounds is None:
            return float(episode_return)
        return float(np.clip((episode_return - bounds[0]) / (bounds[1] - bounds[0]), 0.0, 1.0))

    # ---------------------------------------------------------------- teacher
    def sample(self) -> np.ndarray:
        # Step 3: uniform during the bootstrap / with probability random_task_ratio, else the GMM.
        config = self.config
        bootstrapping = self.episodes_observed < config.bootstrap or self.mixture is None
        if bootstrapping or self.rng.random() < config.random_task_ratio:
            return self.space.sample(self.rng)
        return sample_mixture_task(self.space, self.mixture, self.rng)

    def observe(self, episode: Episode) -> None:
        super().observe(episode)  # checked first (Teacher.check_episode): a task of the space, a finite return
        task, episode_return = episode.task, episode.episode_return
        # Step 1: alp_new = |r_new − r_old| against the nearest earlier task of the history.
        x, r = self.space.normalize(task), self.normalize_reward(episode_return)
        lo = max(0, self._n - self.config.history_size)
        alp = 0.0
        if self._n - lo >= MIN_ALP_HISTORY:
            alp = abs(r - float(self._r[lo + nearest_previous(self._x[lo : self._n], x)]))
        self._append(x, r, alp)
        # Step 2: after the bootstrap, refit every fit_rate episodes on the last fit_rate points.
        config = self.config
        if self.episodes_observed >= config.bootstrap and self.episodes_observed % config.fit_rate == 0:
            start = max(0, self._n - config.fit_rate)
            points = np.column_stack([self._x[start : self._n], self._alp[start : self._n]])
            seed = int(self.rng.integers(LEVEL_SEED_DRAW_BOUND))
            self.mixture = fit_alp_gmm(
                points,
                config.components,
                seed,
                criterion=config.criterion,
                n_init=config.n_init,
                reg_covar=config.reg_covar,
            )
            self.fits += 1

    def _append(self, x: np.ndarray, r: float, alp: float) -> None:
        if self._n == self._x.shape[0]:  # keep the last history_size rows, once per history_size episodes
            keep = self.config.history_size
            for array in (self._x, self._r, self._alp):
                array[:keep] = array[self._n - keep : self._n]
            self._n = keep
        self._x[self._n], self._r[self._n], self._alp[self._n] = x, r, alp
        self._n += 1

    def describe(self) -> dict[str, Any]:
        info = super().describe()
        _, _, alps = self.history
        info.update(
            fits=self.fits,
            components=None if self.mixture is None else self.mixture.components,
            mean_alp=float(alps.mean()) if alps.size else None,
            history=int(alps.size),
        )
        return info

    # ------------------------------------------------------------ checkpoint
    def state_dict(self) -> dict[str, Any]:
        state = super().state_dict()
        tasks, rewards, alps = self.history
        state["alp_gmm"] = {
            "config": asdict(self.config),
            "tasks": tasks.tolist(),
            "rewards": rewards.tolist(),
            "alps": alps.tolist(),
            "mixture": None if self.mixture is None else asdict(self.mixture),
            "fits": self.fits,
        }
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict`; a malformed or mismatched one raises
        :class:`CheckpointError` and changes nothing."""
        self.check_state_origin(state)  # another teacher's or another space's state says so first
        data = state.get("alp_gmm")
        keys = {"config", "tasks", "rewards", "alps", "mixture", "fits"}
        if not isinstance(data, Mapping) or set(data) != keys:
            raise _bad("alp_gmm", f"must be a mapping with the keys {sorted(keys)}")
        if data["config"] != asdict(self.config):
            raise CheckpointError(
                f"alp_gmm: state was saved with settings {data['config']}, this teacher has {asdict(self.config)}"
            )
        try:
            tasks = np.asarray(data["tasks"], dtype=np.float64).reshape(-1, self.space.dim)
            rewards = np.asarray(data["rewards"], dtype=np.float64).reshape(-1)
            alps = np.asarray(data["alps"], dtype=np.float64).reshape(-1)
        except (TypeError, ValueError, OverflowError):
            raise _bad("tasks", "are not numeric arrays of the space's dimension") from None
        n = tasks.shape[0]
        if not (rewards.shape[0] == alps.shape[0] == n <= self.config.history_size):
            raise _bad("tasks", f"({n}), rewards and alps must have one row each, at most {self.config.history_size}")
        arrays = np.concatenate([tasks.ravel(), rewards, alps])
        if not np.isfinite(arrays).all() or ((tasks < 0) | (tasks > 1)).any() or (alps < 0).any():
            raise _bad("tasks", "hold non-finite values, normalized tasks outside [0, 1] or negative ALPs")
        if arrays.size and float(np.abs(arrays).max()) > MAGNITUDE_LIMIT:
            raise _bad("rewards", f"hold values of magnitude above {MAGNITUDE_LIMIT:g}")
        fits = data["fits"]
        if isinstance(fits, bool) or not isinstance(fits, int) or fits < 0:
            raise _bad("fits", f"must be a non-negative integer, got {fits!r}")
        mixture = None if data["mixture"] is None else self._parse_mixture(data["mixture"])
        if (mixture is None) != (fits == 0):
            raise _bad("mixture", f"is {'missing' if mixture is None else 'present'} after {fits} fits")
        previous = Teacher.state_dict(self)
        try:
            super().load_state_dict(state)
        except CheckpointError:
            Teacher.load_state_dict(self, previous)
            raise
        self._x[:] = 0.0
        self._r[:] = 0.0
        self._alp[:] = 0.0
        self._x[:n], self._r[:n], self._alp[:n] = tasks, rewards, alps
        self._n = n
        self.mixture, self.fits = mixture, fits

    def _parse_mixture(self, value: Any) -> MixtureParams:
        keys = {"weights", "means", "covariances", "criterion"}
        if not isinstance(value, Mapping) or set(value) != keys:
            raise _bad("mixture", f"must be a mapping with the keys {sorted(keys)}")
        d = self.space.dim + 1
        try:
            weights = np.asarray(value["weights"], dtype=np.float64)
            means = np.asarray(value["means"], dtype=np.float64)
            covs = np.asarray(value["covariances"], dtype=np.float64)
            criterion = float(value["criterion"])
        except (TypeError, ValueError, OverflowError):
            raise _bad("mixture", "is not numeric") from None
        k = weights.shape[0] if weights.ndim == 1 else -1
        if k < 1 or means.shape != (k, d) or covs.shape != (k, d, d):
            raise _bad("mixture", f"has shapes {weights.shape}, {means.shape}, {covs.shape} for {d}-D points")
        if not (np.isfinite(weights).all() and np.isfinite(means).all() and np.isfinite(covs).all()):
            raise _bad("mixture", "holds non-finite values")
        if (weights < 0).any() or not math.isclose(float(weights.sum()), 1.0, rel_tol=1e-6):
            raise _bad("mixture.weights", "must be non-negative and sum to 1")
        for i, cov in enumerate(covs):
            if not np.allclose(cov, cov.T, atol=1e-9) or float(np.linalg.eigvalsh(cov).min()) < -1e-9:
                raise _bad(f"mixture.covariances[{i}]", "is not symmetric positive semi-definite")
        return MixtureParams(weights.tolist(), means.tolist(), covs.tolist(), criterion)
