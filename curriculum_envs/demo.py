"""``curate-demo``: the teachers compared on MultiRoom's task space with a simulated student (no network, seconds).

(``make demo`` runs the other demo, :mod:`agents_torchrl.demo`: minutes of real PPO training
with CURATE.) This one drives the teachers with :class:`SimulatedStudent` (App. H.1's transfer
structure without a network), which takes seconds instead of GPU-hours:

1. curate / incremental / domain_randomization / target each run Algorithm 1 against fresh
   students on θ_1 = rooms ∈ [1, 4], R_S = 0.7, over a few seeds.
2. The demo prints the curriculum CURATE learned in its representative run (the one closest to
   the median, as the paper's Fig. 11 shows), update by update: the mean and spread of the
   sampled rooms, their histogram, the training return R_D and the target return R_t.
3. Then the updates-to-solve of every teacher (unsolved runs count as the budget, as in the
   paper's tables), and a plot of that run's curriculum mean and target return against updates
   goes to ``demo_output/curriculum.png``.

Run it with ``curate-demo`` or ``python -m curriculum_envs.demo [--seeds N] [--output DIR]``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from curriculum_envs.errors import UnknownNameError
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.student import CurriculumRun, compare_teachers, simulated_teacher_kwargs
from curriculum_envs.teachers import make_teacher

__all__ = ["main", "demo_task_space", "format_curriculum", "format_comparison", "plot_run", "representative_run"]

EPISODES_PER_UPDATE = 32  # N_v, MultiRoom's parallel environments (Table 2)
EPISODE_LENGTH = 256  # frames per reported episode: one update is 32 × 256 = 8192 frames
MAX_UPDATES = 400  # f_max in updates; about twice what domain randomization needs here
COMPARED = ("curate", "incremental", "domain_randomization", "target")


def demo_task_space() -> TaskSpace:
    """MultiRoom's Θ: the package's declaration when the env module is importable, else the same
    space declared here (the demo needs no minigrid)."""
    try:
        from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
    except ImportError:
        return TaskSpace(
            [Axis("rooms", 1, 4, kind="int", description="number of rooms")], solved_threshold=0.7, name="MultiRoom"
        )
    return MULTIROOM_TASK_SPACE


def _histogram(space: TaskSpace, tasks: np.ndarray) -> str:
    """Counts per value for a single integer axis (``1:20 2:9 3:3 4:0``), else the mean task."""
    if space.dim == 1 and space.integer_mask[0]:
        values = np.arange(space.low[0], space.high[0] + 1)
        counts = [(int(v), int(np.sum(tasks[:, 0] == v))) for v in values]
        return " ".join(f"{v}:{c:<2d}" for v, c in counts)
    return "mean " + ", ".join(f"{m:.2f}" for m in tasks.mean(axis=0))


def format_curriculum(space: TaskSpace, run: CurriculumRun, *, max_rows: int = 40) -> str:
    """The learned curriculum as a table, one row per update (every k-th when there are many)."""
    names = ",".join(space.names)
    header = f"{'update':>6}  {'mean ' + names:>12}  {'std':>6}  {'sampled tasks':<28}  {'R_D':>5}  {'R_t':>5}"
    lines = [header, "-" * len(header)]
    stride = max(1, int(np.ceil(run.num_updates / max_rows)))
    for i in range(run.num_updates):
        if i % stride and i != run.num_updates - 1:
            continue
        mean = ", ".join(f"{m:.2f}" for m in run.mean_tasks[i])
        std = ", ".join(f"{s:.2f}" for s in run.std_tasks[i])
        lines.append(
            f"{i + 1:>6}  {mean:>12}  {std:>6}  {_histogram(space, run.tasks[i]):<28}  "
            f"{run.train_returns[i]:5.2f}  {run.target_returns[i]:5.2f}"
        )
    return "\n".join(lines)


def format_comparison(results: dict[str, dict], max_updates: int) -> str:
    """Updates-to-solve per teacher, in the layout of the paper's Table 9."""
    header = f"{'teacher':<22} {'solved':>7} {'mean ± std':>14} {'median':>7} {'min':>5} {'max':>5}   per seed"
    lines = [header, "-" * len(header)]
    for name, stats in results.items():
        runs = stats["updates_to_solve"]
        solved = sum(u is not None for u in runs)
        per_seed = " ".join("—" if u is None else str(u) for u in runs)
        lines.append(
            f"{name:<22} {solved:>3}/{len(runs):<3} {stats['mean']:>7.1f} ± {stats['std']:<5.1f}"
            f" {stats['median']:>7.1f} {stats['min']:>5.0f} {stats['max']:>5.0f}   {per_seed}"
        )
    lines.append(f"(unsolved runs count as the budget of {max_updates} updates)")
    return "\n".join(lines)


def plot_run(space: TaskSpace, run: CurriculumRun, path: Path) -> Path:
    """Curriculum mean ± std (per axis) and R_t, R_D against updates, saved as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    updates = np.arange(1, run.num_updates + 1)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for k, name in enumerate(space.names):
        mean, std = run.mean_tasks[:, k], run.std_tasks[:, k]
        top.plot(updates, mean, label=f"mean {name}")
        top.fill_between(updates, mean - std, mean + std, alpha=0.25)
        top.axhline(space.target_task[k], color="grey", linestyle=":", linewidth=1)
    top.set_ylabel("task θ")
    top.set_title(f"{run.teacher} on {space.name or 'task space'} (simulated student)")
    top.legend(loc="lower right")
    bottom.plot(updates, run.target_returns, label="target return R_t")
    bottom.plot(updates, run.train_returns, label="training return R_D", alpha=0.7)
    if space.solved_threshold is not None:
        bottom.axhline(space.solved_threshold, color="red", linestyle="--", linewidth=1, label="R_S")
    bottom.set_xlabel("update")
    bottom.set_ylabel("return")
    bottom.set_ylim(-0.02, 1.02)
    bottom.legend(loc="upper left")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def representative_run(stats: dict, max_updates: int) -> tuple[int, CurriculumRun]:
    """The run closest to the median updates-to-solve (the paper's "representative trial")."""
    runs: list[CurriculumRun] = stats["runs"]
    values = [max_updates if run.updates_to_solve is None else run.updates_to_solve for run in runs]
    index = int(np.argmin([abs(v - stats["median"]) for v in values]))
    return index, runs[index]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``curate-demo``."""
    parser = argparse.ArgumentParser(
        prog="curate-demo",
        description="CURATE and the baseline teachers compared on MultiRoom's task space with a simulated "
        "student (no network; seconds). `make demo` runs the other demo, python -m agents_torchrl.demo: "
        "minutes of real PPO training with CURATE.",
    )
    parser.add_argument("--seeds", type=int, default=3, help="seeds per teacher in the comparison")
    parser.add_argument("--output", default="demo_output", help="folder for curriculum.png")
    parser.add_argument("--max-updates", type=int, default=MAX_UPDATES, help="budget f_max in updates")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.max_updates < 1:
        parser.error("--seeds and --max-updates must be positive")

    space = demo_task_space()
    sizes = {"episodes_per_update": EPISODES_PER_UPDATE, "episode_length": EPISODE_LENGTH}
    print(space.describe())
    available = []
    for candidate in COMPARED:
        try:
            make_teacher(candidate, space, **simulated_teacher_kwargs(candidate, **sizes))
        except UnknownNameError:
            print(f"(teacher {candidate!r} is not available in this checkout; left out)")
            continue
        available.append(candidate)
    seeds = range(args.seeds)
    results = compare_teachers(space, available, seeds, max_updates=args.max_updates, return_runs=True, **sizes)

    shown = "curate" if "curate" in results else "incremental"
    index, run = representative_run(results[shown], args.max_updates)
    outcome = f"solved θ_t after {run.updates_to_solve} updates" if run.solved else "did not solve θ_t"
    print(
        f"\n{shown} curriculum learned for the simulated student, seed {seeds[index]} (the run closest to "
        f"the median; returns of the curriculum samples arrive with training episodes) - {outcome}:"
    )
    print(format_curriculum(space, run))
    print(f"\nUpdates to solve θ_t over {args.seeds} seeds ({EPISODES_PER_UPDATE} episodes per update):")
    print(format_comparison(results, args.max_updates))

    path = plot_run(space, run, Path(args.output) / "curriculum.png")
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
