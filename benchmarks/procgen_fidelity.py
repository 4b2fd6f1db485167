"""Fidelity of the Procgen Curriculum Suite game modules: requested θ against θ read back.

For every game of ``games.OTHER_GAME_SPECS`` and both distribution modes, levels are generated over
a grid of tasks × level seeds (every value of 1-D axes up to 30 values; otherwise the corners
plus random interior tasks) and two numbers are printed per axis:

* ``exact`` — the fraction of levels whose measured θ (``GameSpec.measure`` on the decoded
  level bytes) equals the request on that axis. For ``count`` axes this is θ read from the
  level's content; for ``dist`` axes (a probability or a range bound) and ``record`` axes
  (CoinRun's and Ninja's difficulty and sections, which the content does not reveal) it is the
  level's θ record after its consistency check against the content (see games/_common.py).
* ``stat`` — for ``dist`` axes only, the parameter estimated from the content of all levels of
  each task, against the request: mean |θ̂ − θ| over the tasks, where θ̂ comes from the realized
  spike rate (Jumper), the enemy count relative to θ_max (Climber), the means of the uniform
  gaps / group sizes / fire times (StarPilot, on levels with θ_1 = 500), or FruitBot's mean
  door-less gap (θ̂_2 = 80 − 100·(mean − 0.1)), mean bad-item count (θ̂_3 = mean − 4.5) and
  door rate among walls taller than 5 rows (θ̂_4 = rate / 2.5 %). For CaveFlyer the column gives
  the share of levels with an empty cave (no object at any θ), where θ comes from the record.
  For ``hook`` axes (Plunder's juice penalty, a change of the game's dynamics applied by its
  step hook) ``exact`` is the θ record and ``stat`` compares the request with the penalty
  measured in play (:func:`plunder_penalty_in_play`).

Usage::

    python benchmarks/procgen_fidelity.py                 # the docs table (8 / 64 seeds per task)
    python benchmarks/procgen_fidelity.py --seeds 4 --stat-seeds 16 --games Jumper,Miner

Games with a distribution axis (and CaveFlyer, for its empty-cave share) use ``--stat-seeds``
level seeds per task (the estimates' sampling error shrinks with it); the others ``--seeds``.

The markdown table it prints is docs/procgen-fidelity.md's.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.procgen_suite import codec
from curriculum_envs.procgen_suite.games import OTHER_GAME_SPECS
from curriculum_envs.procgen_suite.games.climber import ENEMY as CLIMBER_ENEMY
from curriculum_envs.procgen_suite.games.jumper import SPIKE
from curriculum_envs.procgen_suite.games.starpilot import spawner_groups
from curriculum_envs.procgen_suite.levels import LevelGenerator

DIST_AXES = {
    ("Jumper", 0), ("Climber", 1), ("StarPilot", 1), ("StarPilot", 2), ("StarPilot", 3),
    ("FruitBot", 1), ("FruitBot", 2), ("FruitBot", 3),
}  # fmt: skip
"""(game, axis) pairs that parameterize a distribution: θ recorded, checked, estimated statistically."""

RECORD_AXES = {("CoinRun", 0), ("CoinRun", 1), ("Ninja", 0), ("Ninja", 1)}
"""(game, axis) pairs kept in the θ record and checked against the course, with no estimator here."""

HOOK_AXES = {("Plunder", 1)}
"""(game, axis) pairs that change the game's dynamics (a step hook): θ in the record, estimated in play."""


def task_grid(space, rng: np.random.Generator, interior: int = 12, full_limit: int = 30) -> list[tuple[int, ...]]:
    axes = [np.arange(int(a.low), int(a.high) + 1) for a in space.axes]
    if space.dim == 1 and axes[0].size <= full_limit:
        return [(int(v),) for v in axes[0]]
    if space.dim == 1:
        return sorted({(int(v),) for v in np.linspace(axes[0][0], axes[0][-1], full_limit).round()})
    corners = list(itertools.product(*[(int(a[0]), int(a[-1])) for a in axes]))
    inside = [tuple(int(rng.choice(a)) for a in axes) for _ in range(interior)]
    if space.name.startswith("StarPilot"):  # StarPilot's estimators need θ_1 = 500
        inside += [(500, *(int(rng.choice(a)) for a in axes[1:])) for _ in range(interior // 2)]
    return corners + inside


def _stat_estimates(
    name: str, gen: LevelGenerator, theta: tuple[int, ...], states: list, seeds: list[int]
) -> dict[int, float]:
    """θ̂ per distribution axis from the content of the levels of one task."""
    out: dict[int, float] = {}
    if name == "Jumper":
        kept = sum(sum(e.type == SPIKE for e in s.entities) for s in states)
        vanilla = sum(sum(e.type == SPIKE for e in gen.jumper.vanilla(seed).entities) for seed in seeds)
        out[0] = 20.0 * kept / max(vanilla, 1)
    elif name == "Climber":
        top = int(gen.task_space.high[1])
        if theta[1] != top:
            full = [codec.decode(gen.make([theta[0], top], seed).state) for seed in seeds]
            kept = sum(sum(e.type == CLIMBER_ENEMY for e in s.entities) for s in states)
            base = sum(sum(e.type == CLIMBER_ENEMY for e in s.entities) for s in full)
            if base:
                out[1] = top * kept / base
        else:
            out[1] = float(top)
    elif name == "StarPilot" and theta[0] == 500:
        gaps, sizes, fires = [], [], []
        for s in states:
            groups = spawner_groups(s.tail.spawners)
            starts = [g[0].spawn_time for g in groups]
            gaps += list(np.diff(starts))
            flyers = [g for g in groups if g[0].type in (4, 8)]
            sizes += [len(g) for g in flyers]
            fires += [e.fire_time for g in flyers for e in g]
        # a group cut by the 500 limit biases nothing: gaps between kept groups are complete
        out[1] = 30 - (2 * np.mean(gaps) - 29) if gaps else np.nan
        out[2] = 2 * np.mean(sizes) - 1 if sizes else np.nan
        out[3] = 100 - (2 * np.mean(fires) - 99) if fires else np.nan
    elif name == "CaveFlyer" and theta[0] == 3:  # share of empty caves (θ from the record there)
        out["empty"] = float(np.mean([not any(e.type in (2, 3, 5) for e in s.entities) for s in states]))
    elif name == "FruitBot":
        width = states[0].base.main_width
        pcts, bads, doors, eligible = [], [], 0, 0
        for s in states:
            rows = sorted({e.y for e in s.entities if e.type == 1})
            door_rows = {e.y for e in s.entities if e.type == 10}
            for k, y in enumerate(rows):
                tall = y - (rows[k - 1] if k else 0) > 5
                eligible += tall
                doors += y in door_rows
                if y not in door_rows:
                    pcts.append(1 - sum(2 * e.rx for e in s.entities if e.type == 1 and e.y == y) / width)
            bads.append(sum(e.type == 4 for e in s.entities))
        if theta[1] >= 2:  # below, the 98 % cap of the gap biases the mean
            out[1] = 80 - 100 * (np.mean(pcts) - 0.1)
        out[2] = np.mean(bads) - 4.5
        if len(theta) > 3 and eligible:
            out[3] = doors / eligible / 0.025
    elif name == "Plunder":
        out[1] = plunder_penalty_in_play(gen.distribution_mode, theta, seeds[0])
    return out


def plunder_penalty_in_play(mode: str, theta: tuple[int, ...], level_seed: int, steps: int = 600) -> float:
    """θ̂_2 = 100 × the juice a friendly ship costs in play, in the env with Plunder's hook.

    Random moving and firing; before every step the env's state is also stepped with vanilla
    dynamics in a scratch env (juice set to 0.5), which gives the step's friendly kills k and
    vanilla's juice change; the env's own juice change differs from it by (0.1 − p)·k, so
    p̂ = Σ (0.1·k − (Δ_env − Δ_vanilla)) / Σ k over the steps with kills (steps that end the
    episode or clamp the juice at 1 are skipped). NaN if no friendly ship was hit.
    """
    from curriculum_envs.procgen_suite.games.plunder import friendly_kills, juice_left, with_juice
    from curriculum_envs.procgen_suite.hooks import ScratchStepper
    from curriculum_envs.procgen_suite.single import ParametricProcgenEnv

    env, vanilla = ParametricProcgenEnv("Plunder", mode), ScratchStepper("plunder", mode)
    rng = np.random.default_rng(level_seed)
    lost, kills = 0.0, 0
    try:
        env.reset(options={"task": list(theta), "level_seed": level_seed})
        for _ in range(steps):
            action = int(rng.choice([1, 4, 7, 9, 10]))
            before = vanilla.read(env.procgen, 0)
            probe = with_juice(before, 0.5)
            probe_after, _, probe_done, _ = vanilla.step(probe, action)
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset(options={"task": list(theta), "level_seed": int(rng.integers(LEVEL_SEED_DRAW_BOUND))})
                continue
            after = vanilla.read(env.procgen, 0)
            k = 0 if probe_done else friendly_kills(probe, probe_after)
            if not k or juice_left(after) >= 1.0 - 1e-6:
                continue
            lost += 0.1 * k - ((juice_left(after) - juice_left(before)) - (juice_left(probe_after) - 0.5))
            kills += k
    finally:
        env.close()
        vanilla.close()
    return 100.0 * lost / kills if kills else float("nan")


def fidelity(spec, mode: str, seeds: int, rng: np.random.Generator) -> list[dict]:
    gen = LevelGenerator(spec, mode, cache_size=0)
    space = gen.task_space
    tasks = task_grid(space, rng)
    exact = np.zeros(space.dim)
    errors: dict[int, list[float]] = {}
    empties: list[float] = []  # CaveFlyer: levels with no object at θ_t (vanilla's chunk_size 0)
    levels = 0
    t0 = time.perf_counter()
    seed_list = [int(s) for s in rng.integers(0, LEVEL_SEED_DRAW_BOUND, size=seeds)]
    for theta in tasks:
        states = []
        for seed in seed_list:
            state = codec.decode(gen.make(list(theta), seed).state)
            measured = spec.measure(state)
            exact += measured == np.asarray(theta, dtype=np.float64)
            states.append(state)
            levels += 1
        for axis, estimate in _stat_estimates(spec.name, gen, theta, states, seed_list).items():
            if axis == "empty":
                empties.append(estimate)
            elif np.isfinite(estimate):
                errors.setdefault(axis, []).append(abs(estimate - theta[axis]))
    elapsed = time.perf_counter() - t0
    gen.close()
    rows = []
    for axis, ax in enumerate(space.axes):
        hook = (spec.name, axis) in HOOK_AXES
        dist = (spec.name, axis) in DIST_AXES or hook
        kind = "hook" if hook else "dist" if dist else "record" if (spec.name, axis) in RECORD_AXES else "count"
        stat = f"{np.mean(errors[axis]):.2f} ({len(errors[axis])} tasks)" if errors.get(axis) else "–"
        if empties:
            stat = f"θ from the record on {100 * np.mean(empties):.0f} % of levels (empty caves)"
        rows.append(
            {
                "game": spec.name, "mode": mode, "axis": f"{ax.name} [{int(ax.low)}, {int(ax.high)}]",
                "kind": kind, "levels": levels, "tasks": len(tasks),
                "exact": exact[axis] / levels, "stat": stat if dist or empties else "–", "ms": 1000 * elapsed / levels,
            }
        )  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, default=8, help="level seeds per task")
    parser.add_argument(
        "--stat-seeds", type=int, default=64, help="level seeds per task for games with distribution axes"
    )
    parser.add_argument("--games", default="", help="comma-separated game names (default: every game module)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the task grid and the level seeds")
    args = parser.parse_args()
    wanted = {g.strip() for g in args.games.split(",") if g.strip()}
    rng = np.random.default_rng(args.seed)
    print("| game | mode | axis | kind | tasks × seeds | exact | stat: mean abs(θ̂ − θ) | ms/level |")
    print("|---|---|---|---|---|---|---|---|")
    for spec in OTHER_GAME_SPECS:
        if wanted and spec.name not in wanted:
            continue
        for mode in ("easy", "hard"):
            statistical = spec.name == "CaveFlyer" or any(game == spec.name for game, _ in DIST_AXES)
            seeds = args.stat_seeds if statistical else args.seeds
            for row in fidelity(spec, mode, seeds, rng):
                print(
                    f"| {row['game']} | {row['mode']} | {row['axis']} | {row['kind']} | "
                    f"{row['tasks']} × {seeds} | {row['exact']:.3f} | {row['stat']} | {row['ms']:.1f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
