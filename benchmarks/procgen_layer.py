"""The curriculum layer's cost on every Procgen game, under each teacher: the layer factor table.

For each game (and distribution mode) and each teacher, :func:`procgen_levels.time_vector_env`
runs the native ``ProcgenCurriculumVectorEnv`` beside a Procgen env that *replays* it (starts
each block in the curriculum's slot states, repeats its actions and its ``set_state`` calls, so
it plays the very same levels frame for frame) and beside bare Procgen on its own levels, in
alternating blocks. It prints:

* **layer** = replay time ÷ curriculum time: what the layer costs (teacher, level builds,
  bookkeeping, state reads, a game's step hook) against Procgen playing the same levels. The goal
  is layer ≥ 0.9 for every game under CURATE, DR and Robust PLR.
* **ratio** = bare time ÷ curriculum time, for information: it also moves with what the
  teacher's levels cost Procgen itself (a 3×3 Maze costs more per frame than Procgen's own).

Usage::

    python benchmarks/procgen_layer.py                               # 16 games, easy, 3 teachers
    python benchmarks/procgen_layer.py --games Plunder Leaper --modes easy hard --steps 1000
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path

from curriculum_envs.procgen_suite.games import GAME_SPECS

TEACHERS = ("curate", "dr", "robust_plr")
LAYER_GOAL = 0.9


def _procgen_levels():
    path = Path(__file__).resolve().with_name("procgen_levels.py")
    spec = importlib.util.spec_from_file_location("procgen_levels_benchmark", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--games", nargs="*", default=list(GAME_SPECS), choices=list(GAME_SPECS), metavar="GAME")
    parser.add_argument("--modes", nargs="*", default=["easy"], choices=["easy", "hard"])
    parser.add_argument("--teachers", nargs="*", default=list(TEACHERS))
    parser.add_argument("--steps", type=int, default=1000, help="vector steps timed per side, game and teacher")
    parser.add_argument("--envs", type=int, default=64, help="slots of the vector envs")
    args = parser.parse_args(argv)
    bench = _procgen_levels()
    print(f"machine: {bench.machine()}")
    print(
        f"{args.envs} slots, random actions, {args.steps} steps per side; layer = replay ÷ curriculum, ratio = bare ÷ curriculum"
    )
    header = f"{'game':<17} {'mode':<5}" + "".join(f" | {t + ' layer':>17} {'ratio':>6}" for t in args.teachers)
    print(header)
    missed = []
    for name in args.games:
        for mode in args.modes:
            if mode not in GAME_SPECS[name].task_spaces:
                continue
            cells = []
            for teacher in args.teachers:
                r = bench.time_vector_env(name, mode, args.steps, args.envs, teacher=teacher)
                cells.append(f" | {r['layer_ratio']:17.2f} {r['ratio']:6.2f}")
                if r["layer_ratio"] < LAYER_GOAL:
                    missed.append(f"{name} {mode} {teacher}: layer {r['layer_ratio']:.2f}")
            print(f"{name:<17} {mode:<5}" + "".join(cells), flush=True)
    print(f"\ngoal: layer >= {LAYER_GOAL} everywhere: " + ("met" if not missed else "missed by " + "; ".join(missed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
