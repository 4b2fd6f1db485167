"""What a CURATE update costs, against the episodes that feed it, for 1-D to 8-D task spaces.

For each dimension d a task space of d axes is built (integer axes on even positions, so
DISCRETIZEGAUSSIAN rounds some axes and clips all). Measured, in CPU time, medians of repeats:

* ``REPS fit`` — one round of Algorithm 2's maths: ν_j (Eq. 4-7) of N_s samples, REPSUPDATE
  (the dual's minimizer by a bracketed root search on g′, the weighted Gaussian fit) and clipping μ into Θ;
* ``discretize`` — drawing the next round's N_s samples θ_j ~ N(μ, Σ) and discretizing them;
* ``update`` — a whole UPDATECURRICULUM call through the teacher's API (``Curate`` with an
  evaluator that returns pre-drawn returns instantly): N_r rounds of the above plus bookkeeping;
  the initial update (N_r = 4) and a later one (N_r = 2) are both timed;
* ``sample`` — one training task from π_c (``teacher.sample_level()``), per episode.

The REPS fit is also timed with the BLAS limited to one thread (``threadpoolctl``): an earlier
``reps_weights`` minimized the dual with SciPy's L-BFGS-B, which calls the BLAS for its tiny
vectors, and OpenBLAS's thread hand-offs cost far more than the arithmetic on a small or shared
machine. The two columns now agree; the second guards against that coming back.

Against: the CPU time of one MultiRoom episode (80 random-action steps plus its reset, measured in
the same run, on a single env). An update of N_r rounds is fed by N_r × N_s episodes; the ratio
columns say what fraction of the feeding episodes' time the teacher adds (the domain's episodes
are the cheapest in the paper; BipedalWalker's 2000-step episodes cost far more).

Usage::

    python benchmarks/teacher_update.py                  # d = 1..8, N_s = 8, 20 repeats
    python benchmarks/teacher_update.py --samples 16 --dims 1,2,8
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable, Sequence

import gymnasium as gym
import numpy as np
from threadpoolctl import threadpool_limits

import curriculum_envs  # noqa: F401  (registers ParametricMultiRoom-v0)
from curriculum_envs import Axis, TaskSpace
from curriculum_envs.teachers import Episode
from curriculum_envs.teachers.curate import Curate
from curriculum_envs.teachers.curate_maths import (
    automatic_hyperparameters,
    curriculum_reward,
    discretized_gaussian_sample,
)
from curriculum_envs.teachers.reps import reps_update


def space_of(dim: int) -> TaskSpace:
    """d axes; even positions integer in [0, 4], odd ones continuous in [0, 1]."""
    axes = [Axis(f"a{i}", 0, 4, kind="int") if i % 2 == 0 else Axis(f"a{i}", 0.0, 1.0) for i in range(dim)]
    return TaskSpace(axes, solved_threshold=0.7, name=f"bench-{dim}d")


def median_cpu(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Median CPU seconds of one call of ``fn`` (each repeat times ``inner`` calls)."""
    fn()  # warm-up: imports, caches
    times = []
    for _ in range(repeats):
        start = time.process_time()
        for _ in range(inner):
            fn()
        times.append((time.process_time() - start) / inner)
    return float(np.median(times))


def time_round(space: TaskSpace, samples: int, repeats: int, rng: np.random.Generator) -> tuple[float, float, float]:
    """(REPS fit, REPS fit with 1 BLAS thread, discretize) CPU seconds of one round, N_s = ``samples``."""
    hyper = automatic_hyperparameters(space)
    thetas, _ = discretized_gaussian_sample(space, hyper.mean0, hyper.cov0, rng, samples)
    returns = rng.uniform(0.0, 1.0, samples)

    def fit() -> None:
        nu = curriculum_reward(
            thetas,
            returns,
            solved_threshold=0.7,
            theta_e=space.easiest,
            theta_t=space.target_task,
            lambda_theta=hyper.lambda_theta,
            lambda_d=hyper.lambda_d,
            use_dist=True,
            theta_i=hyper.mean0,
        )
        mean, _, _ = reps_update(thetas, nu, 0.75, 0.05)
        space.clip(mean)

    def discretize() -> None:
        discretized_gaussian_sample(space, hyper.mean0, hyper.cov0, rng, samples)

    with threadpool_limits(limits=1):
        single = median_cpu(fit, repeats)
    return median_cpu(fit, repeats), single, median_cpu(discretize, repeats, inner=10)


def time_teacher(space: TaskSpace, samples: int, repeats: int, seed: int) -> tuple[float, float, float]:
    """(initial update, later update, one sample) CPU seconds through Curate's API."""
    values = np.random.default_rng(seed).uniform(0.0, 0.6, 4096)  # below R_S: no task is solved

    def evaluator(tasks: np.ndarray) -> np.ndarray:
        return values[: len(tasks)]

    def fresh() -> Curate:
        teacher = Curate(space, seed=seed, samples_per_round=samples, window_frames=80)
        teacher.set_evaluator(evaluator)
        return teacher

    initial, later, sample = [], [], []
    for _ in range(repeats):
        teacher = fresh()
        start = time.process_time()
        teacher.sample()  # runs the initial update (N_r = 4) synchronously first
        initial.append(time.process_time() - start)
        # a rollout window whose return reaches R_S triggers a "solved" update (N_r = 2)
        task = teacher.sample()
        start = time.process_time()
        teacher.observe(Episode(task, episode_return=1.0, length=80))
        later.append(time.process_time() - start)
        start = time.process_time()
        for _ in range(50):
            teacher.sample_level()
        sample.append((time.process_time() - start) / 50)
    return float(np.median(initial)), float(np.median(later)), float(np.median(sample))


def episode_seconds(episodes: int, seed: int) -> float:
    """Median CPU seconds of one MultiRoom episode (reset + random actions until it ends)."""
    env = gym.make("ParametricMultiRoom-v0")
    rng = np.random.default_rng(seed)
    space = env.unwrapped.metadata["task_space"]
    times = []
    env.reset(seed=seed)
    for k in range(episodes):
        task = space.sample(rng, 1)[0]
        start = time.process_time()
        env.reset(options={"task": task, "level_seed": k})
        done = False
        while not done:
            _, _, terminated, truncated, _ = env.step(int(rng.integers(7)))
            done = terminated or truncated
        times.append(time.process_time() - start)
    env.close()
    return float(np.median(times))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dims", default="1,2,3,4,5,6,7,8", help="comma-separated task-space dimensions")
    parser.add_argument("--samples", type=int, default=8, help="N_s, samples per REPS round (MultiRoom: 8)")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--episodes", type=int, default=40, help="MultiRoom episodes timed")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        dims = [int(d) for d in args.dims.split(",") if d.strip()]
    except ValueError:
        parser.error(f"--dims must be comma-separated integers, got {args.dims!r}")
    if not dims or min(dims) < 1:
        parser.error(f"--dims must be positive, got {args.dims!r}")

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"python {platform.python_version()}, numpy {np.__version__}; CPU time, medians of {args.repeats} repeats"
    )
    episode = episode_seconds(args.episodes, args.seed)
    print(
        f"MultiRoom episode (reset + 80 random steps, uniform rooms): {episode * 1e3:.2f} ms CPU "
        f"(median of {args.episodes})"
    )
    n_s = args.samples
    print(
        f"N_s = {n_s}; an initial update (N_r = 4) is fed by {4 * n_s} episodes "
        f"({4 * n_s * episode * 1e3:.0f} ms), a later one (N_r = 2) by {2 * n_s} ({2 * n_s * episode * 1e3:.0f} ms)\n"
    )

    header = (
        f"{'dim':>3} {'REPS fit':>10} {'(1 thread)':>10} {'discretize':>11} {'initial upd':>12} {'later upd':>10} "
        f"{'sample':>8} {'initial/eps':>12} {'later/eps':>10} {'sample/ep':>10}"
    )
    print(header + "\n" + "-" * len(header))
    rng = np.random.default_rng(args.seed)
    for dim in dims:
        space = space_of(dim)
        fit, single, discretize = time_round(space, n_s, args.repeats, rng)
        initial, later, sample = time_teacher(space, n_s, max(3, args.repeats // 4), args.seed)
        print(
            f"{dim:>3} {fit * 1e3:8.2f}ms {single * 1e3:8.2f}ms {discretize * 1e6:9.0f}µs {initial * 1e3:10.2f}ms {later * 1e3:8.2f}ms "
            f"{sample * 1e6:6.0f}µs {initial / (4 * n_s * episode):11.2%} {later / (2 * n_s * episode):9.2%} "
            f"{sample / episode:9.3%}"
        )
    print(
        "\n(1 thread): the same fit with BLAS limited to one thread (threadpoolctl); it should match "
        "the default column now that the dual is solved without the BLAS"
    )
    print(
        "ratios: teacher time / CPU time of the MultiRoom episodes that feed it (one per sample θ_j; "
        "one per training task for 'sample')"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
