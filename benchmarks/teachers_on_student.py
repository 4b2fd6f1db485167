"""Updates to solve the target task θ_t for every teacher, on the simulated student, over seeds.

Every teacher of the package drives a fresh :class:`~curriculum_envs.student.SimulatedStudent`
through :func:`~curriculum_envs.student.compare_teachers` (seed s seeds both the teacher and its
student, so teachers meet the same students' noise): 32 episodes per update, 256 frames per
episode, stopping at the first update after which the target return R_t ≥ R_S. Unsolved runs
count as the budget.

What each teacher gets:

* the task space's own ``teacher_defaults`` (MultiRoom: Table 2's CURATE settings; Robust PLR
  β 0.3, ρ 0.3, replay 0.5, buffer 4000; ACCEL replay 0.8, edit rate 1.0, 3 edits from θ_e), and
  :func:`~curriculum_envs.student.simulated_teacher_kwargs` (R_D windows of one update);
* Robust PLR and ACCEL train the student on replayed levels only (PLR⊥'s gradient masking, see
  ``run_curriculum``), and since the student reports no learner scores they rank levels by the
  return-based fallback score (max return − V̂(θ), a critic-free MaxMC);
* ALP-GMM uses its reference settings (fit every 250 episodes, 2-10 Gaussians, 20% random tasks).

Spaces: ``multiroom`` (θ = rooms ∈ {1..4}, the package's declaration) and ``mixed`` (rooms ∈
{1..4} × a continuous size ∈ [0, 10] with step 1: an integer and a continuous axis together).

Usage::

    python benchmarks/teachers_on_student.py                           # both spaces, 5 seeds
    python benchmarks/teachers_on_student.py --spaces multiroom --seeds 3 --max-updates 600
    python benchmarks/teachers_on_student.py --lambda-readings      # CURATE under each λ_θ / λ_d reading

It prints one table per space (solved runs, mean ± std, median, min, max, per-seed updates) and
each teacher's wall time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np
import sklearn

from curriculum_envs.demo import format_comparison
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE
from curriculum_envs.spaces import Axis, TaskSpace
from curriculum_envs.student import compare_teachers

TEACHERS = ("curate", "incremental", "dr", "nc", "robust_plr", "accel", "alp_gmm")
SIZES = {"episodes_per_update": 32, "episode_length": 256}

MIXED_SPACE = TaskSpace(
    [
        Axis("rooms", 1, 4, kind="int", step=1, description="number of rooms"),
        Axis("size", 0.0, 10.0, step=1.0, description="a continuous difficulty"),
    ],
    solved_threshold=0.7,
    name="mixed rooms × size",
)
"""An integer and a continuous axis; no teacher_defaults, so every teacher runs on its defaults."""

SPACES = {"multiroom": MULTIROOM_TASK_SPACE, "mixed": MIXED_SPACE}


def machine() -> str:
    """One line naming the machine and the library versions the numbers come from."""
    return (
        f"{platform.node()} · {platform.processor() or platform.machine()} · {os.cpu_count()} CPUs · "
        f"Python {platform.python_version()} · numpy {np.__version__} · scikit-learn {sklearn.__version__}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--spaces", default="multiroom,mixed", help=f"comma-separated, of {sorted(SPACES)}")
    parser.add_argument("--teachers", default=",".join(TEACHERS), help="comma-separated teacher names")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per teacher (0 .. n-1)")
    parser.add_argument("--max-updates", type=int, default=800, help="budget in updates (unsolved runs count as it)")
    parser.add_argument(
        "--lambda-readings",
        action="store_true",
        help="run CURATE under App. B.1's readings of λ_θ and of λ_d (the defaults and each other one)",
    )
    args = parser.parse_args(argv)
    spaces = [name.strip() for name in args.spaces.split(",") if name.strip()]
    unknown = sorted(set(spaces) - set(SPACES))
    if unknown:
        parser.error(f"unknown spaces {unknown}; expected some of {sorted(SPACES)}")
    if args.seeds < 1 or args.max_updates < 1:
        parser.error("--seeds and --max-updates must be positive")
    teachers = [name.strip() for name in args.teachers.split(",") if name.strip()]

    print("command:", " ".join(["python", *sys.argv]))
    print("machine:", machine())
    seeds = range(args.seeds)
    for space_name in spaces:
        space = SPACES[space_name]
        results, seconds = {}, {}
        for name in teachers:
            variants = {name: {}}
            if name == "curate" and args.lambda_readings:
                variants = {
                    "curate[λθ printed, λd bounded]": {},  # the defaults
                    "curate[λθ bounded]": {"lambda_theta_reading": "bounded"},
                    "curate[λd printed]": {"lambda_d_reading": "printed"},
                }
            for label, kwargs in variants.items():
                start = time.perf_counter()
                run = compare_teachers(
                    space,
                    [name],
                    seeds,
                    max_updates=args.max_updates,
                    teacher_kwargs={name: kwargs} if kwargs else None,
                    **SIZES,
                )
                results[label] = run[name]
                seconds[label] = time.perf_counter() - start
        print(
            f"\n## {space.name} ({space_name}): updates to solve θ_t = {space.target_task.tolist()}, "
            f"{args.seeds} seeds, {SIZES['episodes_per_update']} episodes per update"
        )
        print(format_comparison(results, args.max_updates))
        print("wall time per teacher (all seeds): " + ", ".join(f"{n} {s:.1f} s" for n, s in seconds.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
