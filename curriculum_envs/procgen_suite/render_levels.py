"""Render a grid of θ-levels to one PNG (the paper's Fig. 10 for Leaper), for a person to look at.

* :func:`render_level_grid` — the first frame of every θ of a two-axis game on one level seed,
  as one RGB array (rows: θ_1, columns: θ_2).
* :func:`main` — the ``curate-render-levels`` console script.

Usage::

    curate-render-levels --out leaper_levels.png              # Leaper, θ ∈ {0..3}², level seed 0
    curate-render-levels --game Leaper --mode hard --max 5 --seed 3 --out hard.png
    python -m curriculum_envs.procgen_suite.render_levels --game Maze --out maze.png

Frames are Procgen's own 512×512 renders (``--small`` uses the 64×64 observations instead).
"""

from __future__ import annotations

import argparse
import itertools
import sys
from collections.abc import Sequence

import numpy as np

from curriculum_envs.errors import CurriculumEnvsError
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.procgen_suite.single import ParametricProcgenEnv
from curriculum_envs.procgen_suite.games import GAME_SPECS
from curriculum_envs.procgen_suite.interface import resolve_spec

__all__ = ["render_level_grid", "main"]


def render_level_grid(
    game: str = "Leaper",
    *,
    distribution_mode: str = "easy",
    level_seed: int = 0,
    max_value: int = 3,
    hires: bool = True,
) -> tuple[np.ndarray, list[tuple[int, ...]]]:
    """First frames of every θ whose first two entries run over {low … min(high, max_value)}
    (at least ``low``) on ``level_seed``; any further axes stay at θ_t.

    Returns (frames of shape (rows, cols, H, W, 3), the θ of each frame in row-major order, first
    two entries only). A one-axis game gives a single row.
    """
    env = ParametricProcgenEnv(game, distribution_mode, render_mode="rgb_array" if hires else None)
    try:
        space = env.task_space
        values = [range(int(a.low), int(max(a.low, min(a.high, max_value))) + 1) for a in space.axes[:2]]
        thetas = list(itertools.product(*values))
        frames = []
        for theta in thetas:
            full = list(theta) + [float(v) for v in space.target_task[len(theta) :]]
            obs, info = env.reset(options={"task": full, "level_seed": level_seed})
            if not np.array_equal(info["measured_task"][: len(theta)], np.asarray(theta, dtype=float)):
                raise RuntimeError(
                    f"{game}: measured θ {info['measured_task'].tolist()} differs from the request {full}"
                )
            frames.append(env.render() if hires else obs)
    finally:
        env.close()
    shape = (len(values[0]), len(values[1]) if len(values) > 1 else 1)
    return np.stack(frames).reshape(*shape, *frames[0].shape), thetas


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``curate-render-levels``."""
    parser = argparse.ArgumentParser(prog="curate-render-levels", description=__doc__.split("\n\n")[0])
    parser.add_argument("--game", default="Leaper", help=f"suite game: {', '.join(GAME_SPECS)} (default Leaper)")
    parser.add_argument("--mode", default="easy", choices=["easy", "hard"], help="distribution mode")
    parser.add_argument("--seed", type=int, default=0, help="level seed (default 0)")
    parser.add_argument(
        "--max",
        type=int,
        default=3,
        dest="max_value",
        help="largest value drawn on each of the first two axes (default 3)",
    )
    parser.add_argument("--small", action="store_true", help="use the 64×64 observations")
    parser.add_argument("--out", default="procgen_levels.png", help="output PNG path")
    args = parser.parse_args(argv)
    if args.max_value < 0:
        parser.error(f"--max must be a non-negative integer, got {args.max_value}")
    if not 0 <= args.seed < LEVEL_SEED_DRAW_BOUND:
        parser.error(f"--seed must be a level seed in [0, {LEVEL_SEED_DRAW_BOUND}), got {args.seed}")
    try:
        game = resolve_spec(args.game).name  # before any env: an unknown game is a usage error
    except ValueError as exc:
        print(f"{parser.prog}: error: --game: {exc}", file=sys.stderr)
        return 2
    try:
        frames, thetas = render_level_grid(
            game, distribution_mode=args.mode, level_seed=args.seed, max_value=args.max_value, hires=not args.small
        )
    except (CurriculumEnvsError, ImportError) as exc:  # a bad task or level seed; procgen not installed
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, cols = frames.shape[:2]
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.6 * rows), squeeze=False)
    labels = {"Leaper": ("R", "W")}.get(game, ("θ1=", "θ2="))
    for k, theta in enumerate(thetas):
        ax = axes[k // cols][k % cols]
        ax.imshow(frames[k // cols, k % cols])
        ax.set_title(", ".join(f"{label}{v}" for label, v in zip(labels, theta)), fontsize=10)
        ax.axis("off")
    space = resolve_spec(game).task_space(args.mode)
    clipped = [f"{a.name} ≤ {a.high:g}" for a in space.axes[:2] if args.max_value > a.high]
    if clipped:
        print(f"--max {args.max_value} is beyond Θ: drawn up to {', '.join(clipped)}")
    fixed = ", ".join(f"{a.name}={v:g}" for a, v in zip(space.axes[2:], space.target_task[2:]))
    fig.suptitle(f"{game} ({args.mode}), level seed {args.seed}" + (f"; at θ_t: {fixed}" if fixed else ""), fontsize=12)
    fig.tight_layout()
    fig.savefig(args.out, dpi=80)
    plt.close(fig)
    print(f"wrote {args.out}: {len(thetas)} levels")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
