"""One picture per game: the first frame of θ_e, the middle task and θ_t on one level seed.

* :func:`task_triplet` — (θ_e, middle, θ_t) of a task space; the middle rounds (low + high) / 2.
* :func:`render_triplet` — the three 512×512 first frames (Procgen's own renders), checked:
  each level's measured θ must equal its request.
* :func:`draw_map` — the whole level as a schematic under each frame: the tile grid (one colour
  per tile id) with every entity as its collision box (colour = entity type); for StarPilot, whose level
  is a schedule, the spawner timeline (spawn time × height, colour = type) and the finish line.
* :func:`main` — writes ``docs/procgen/<game>.png`` for every game of ``games.GAME_SPECS`` (the
  16 games; Leaper's Fig. 10 grid over all of Θ is ``curate-render-levels``).

Usage::

    python -m curriculum_envs.procgen_suite.render_suite                  # all 16 games, seed 0
    python -m curriculum_envs.procgen_suite.render_suite --games miner,Climber --seed 3 --mode hard

Games whose camera follows the agent (CaveFlyer, Climber, Jumper …) show the part of the level
around the start in the frame; the map row below shows all of it. The level seed of a game can
be overridden (:data:`SEEDS`): CaveFlyer's seed 0 is an empty cave at every θ, Jumper's a one-room cave.
Without ``--mode`` a game is drawn in easy mode unless :data:`MODES` says otherwise (Plunder: hard,
the only mode with panels; its other axes, the quota and the juice penalty, are not visible in a
first frame).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

import numpy as np

from curriculum_envs.procgen_suite.single import ParametricProcgenEnv

__all__ = ["task_triplet", "render_triplet", "draw_map", "main", "SEEDS", "MODES"]

SEEDS = {"CaveFlyer": 1, "Jumper": 1}
"""Per-game level seed of the pictures where seed 0 shows little (CaveFlyer: an empty cave; Jumper: a goal next to the start)."""

MODES = {"Plunder": "hard"}
"""Per-game distribution mode of the pictures where easy mode shows little (default: easy)."""


def task_triplet(space) -> list[list[int]]:
    """θ_e, the middle of Θ (rounded half up per axis) and θ_t, as integer lists."""
    low, high = space.low.astype(int), space.high.astype(int)
    middle = np.floor((low + high) / 2 + 0.5).astype(int)
    return [low.tolist(), middle.tolist(), high.tolist()]


def render_triplet(game: str, distribution_mode: str = "easy", level_seed: int = 0):
    """First frames and decoded states of θ_e, the middle task and θ_t on ``level_seed``.

    Returns (frames, states, tasks); raises if a level's θ reads back wrong.
    """
    from curriculum_envs.procgen_suite import codec

    env = ParametricProcgenEnv(game, distribution_mode, render_mode="rgb_array")
    try:
        tasks = task_triplet(env.metadata["task_space"])
        frames, states = [], []
        for theta in tasks:
            _, info = env.reset(options={"task": theta, "level_seed": level_seed})
            if info["measured_task"].tolist() != [float(v) for v in theta]:
                raise RuntimeError(f"{game}: measured θ {info['measured_task'].tolist()} differs from {theta}")
            frames.append(env.render())
            states.append(codec.decode(env.generator.make(theta, level_seed).state))
    finally:
        env.close()
    return frames, states, tasks


def draw_map(ax, state) -> None:
    """The whole level of a decoded state, schematically (see the module docstring)."""
    import matplotlib.pyplot as plt

    colours = plt.get_cmap("tab10")
    if state.game == "starpilot":
        offset = state.header.cur_time
        for e in state.tail.spawners:
            ax.scatter(e.spawn_time - offset, e.y, s=10, color=colours(e.type % 10))
        ax.axvline(500 - offset, color="black", linewidth=1)
        ax.set_xlim(0, 520)
        ax.set_ylim(0, state.base.main_height)
        ax.set_xlabel("spawn time (line: finish)", fontsize=7)
        ax.tick_params(labelsize=6)
        return
    grid = state.grid.as_array()
    ids = {v: k for k, v in enumerate(np.unique(grid))}
    tiles = np.vectorize(ids.get)(grid)
    ax.imshow(
        tiles, origin="lower", cmap="Pastel1", interpolation="nearest", extent=(0, grid.shape[1], 0, grid.shape[0])
    )
    from matplotlib.patches import Rectangle

    for e in state.entities:  # every entity as its collision box; the agent as a star
        if e.type == 0:
            ax.scatter(e.x, e.y, s=40, color="black", marker="*", zorder=3)
        else:
            ax.add_patch(
                Rectangle(
                    (e.x - e.rx, e.y - e.ry), 2 * e.rx, 2 * e.ry, color=colours(e.type % 10), alpha=0.85, linewidth=0
                )
            )
    ax.set_xlim(0, grid.shape[1])
    ax.set_ylim(0, grid.shape[0])
    ax.set_xticks([])
    ax.set_yticks([])


def chosen_specs(games: str) -> list:
    """The GameSpecs a ``--games`` value names (any case), all 16 when it is empty; an unknown
    name raises ValueError listing the games."""
    from curriculum_envs.procgen_suite.games import GAME_SPECS

    by_name = {name.lower(): spec for name, spec in GAME_SPECS.items()}
    wanted = [g.strip() for g in games.split(",") if g.strip()]
    unknown = [g for g in wanted if g.lower() not in by_name]
    if unknown:
        raise ValueError(f"unknown games {unknown}; the games are {', '.join(GAME_SPECS)}")
    return (
        list({by_name[g.lower()].name: by_name[g.lower()] for g in wanted}.values())
        if wanted
        else list(GAME_SPECS.values())
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m curriculum_envs.procgen_suite.render_suite``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", default="", help="comma-separated names, any case (default: all 16 games)")
    parser.add_argument(
        "--mode", default=None, choices=["easy", "hard"], help="default: easy, or the game's MODES entry"
    )
    parser.add_argument("--seed", type=int, default=0, help="level seed (default 0)")
    parser.add_argument("--out-dir", default=os.path.join("docs", "procgen"))
    args = parser.parse_args(argv)
    try:
        specs = chosen_specs(args.games)
    except ValueError as exc:
        parser.error(str(exc))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(args.out_dir, exist_ok=True)
    for spec in specs:
        seed = SEEDS.get(spec.name, args.seed) if args.seed == 0 else args.seed
        mode = args.mode or MODES.get(spec.name, "easy")
        frames, states, tasks = render_triplet(spec.name, mode, seed)
        names = spec.task_space(mode).names
        fig, axes = plt.subplots(2, 3, figsize=(9.6, 7.4), gridspec_kw={"height_ratios": [1, 1]})
        for k, (frame, state, theta, label) in enumerate(zip(frames, states, tasks, ("θ_e", "middle", "θ_t"))):
            axes[0][k].imshow(frame)
            axes[0][k].set_title(f"{label}:\n" + ", ".join(f"{n}={v}" for n, v in zip(names, theta)), fontsize=7)
            axes[0][k].axis("off")
            draw_map(axes[1][k], state)
        fig.suptitle(f"{spec.name} ({mode}), level seed {seed}: first frame and level map", fontsize=11)
        fig.tight_layout()
        path = os.path.join(args.out_dir, f"{spec.name.lower()}.png")
        fig.savefig(path, dpi=80)
        plt.close(fig)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
