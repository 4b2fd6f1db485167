"""Every state vanilla Procgen writes must pass the validator: a sweep over thousands of seeds.

A level Procgen itself generates is valid by definition, so
:func:`~curriculum_envs.procgen_suite.validation.validate` must accept it. For each of the 16
games in easy and hard mode this script jumps a ``SeedJumper`` to ``--seeds`` level seeds and
validates the first state of each level (the state every level start, seed conditioning and
state edit builds on), then plays ``--play-steps`` random steps on a few of them and validates
the state every ``--every`` steps (states during play are what a hook replays and what a copy
of an env carries). It prints, per game and mode, how many states were checked and refused, and
the first refusal's message; the exit status is 1 if any state was refused.

The in-suite test (``tests/curriculum_envs/procgen_suite/test_procgen_codec.py``) runs the same check over a few dozen seeds
per game; this script is the thousands, run by hand and recorded in ``benchmarks/README.md``.

Usage::

    python benchmarks/procgen_vanilla_validity.py                   # 16 games × easy/hard × 2000 seeds
    python benchmarks/procgen_vanilla_validity.py --games fruitbot --seeds 20000
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from curriculum_envs.procgen_suite import codec, validation
from curriculum_envs.procgen_suite.codec import ProcgenStateError
from curriculum_envs.procgen_suite.levels import DISTRIBUTION_MODES, SeedJumper


def sweep(game: str, mode: str, seeds: range, play_levels: int, play_steps: int, every: int) -> tuple[int, int, str]:
    """(states checked, states refused, first refusal) for one game and mode."""
    mode_id = DISTRIBUTION_MODES[mode]
    jumper = SeedJumper(game, mode)
    checked = refused = 0
    first = ""

    def check(raw: bytes, where: str) -> None:
        nonlocal checked, refused, first
        checked += 1
        try:
            validation.validate(codec.decode(raw), game=game, distribution_mode=mode_id)
        except ProcgenStateError as exc:
            refused += 1
            first = first or f"{where}: {exc}"

    rng = np.random.default_rng(0)
    try:
        for seed in seeds:
            check(jumper.jump(seed), f"seed {seed}")
        for seed in seeds[:play_levels]:
            jumper.jump(seed)
            for step in range(1, play_steps + 1):
                jumper.env.act(rng.integers(0, 15, size=1).astype(np.int32))
                if step % every == 0:
                    check(jumper.read_state(), f"seed {seed} step {step}")
    finally:
        jumper.close()
    return checked, refused, first


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--games", nargs="*", default=list(codec.GAMES), choices=codec.GAMES, metavar="GAME")
    parser.add_argument("--modes", nargs="*", default=list(DISTRIBUTION_MODES), choices=list(DISTRIBUTION_MODES))
    parser.add_argument("--seeds", type=int, default=2000, help="level seeds per game and mode (0 .. N-1)")
    parser.add_argument("--play-levels", type=int, default=20, help="levels played with random actions")
    parser.add_argument("--play-steps", type=int, default=500, help="random steps per played level")
    parser.add_argument("--every", type=int, default=25, help="validate every N steps of play")
    args = parser.parse_args(argv)
    total_checked = total_refused = 0
    print(f"{'game':<10} {'mode':<5} {'checked':>8} {'refused':>8} {'s':>6}  first refusal")
    for game in args.games:
        for mode in args.modes:
            start = time.perf_counter()
            checked, refused, first = sweep(
                game, mode, range(args.seeds), args.play_levels, args.play_steps, args.every
            )
            total_checked += checked
            total_refused += refused
            print(
                f"{game:<10} {mode:<5} {checked:>8} {refused:>8} {time.perf_counter() - start:>6.1f}  {first[:150]}",
                flush=True,
            )
    print(f"all: {total_checked} vanilla states checked, {total_refused} refused")
    return 1 if total_refused else 0


if __name__ == "__main__":
    sys.exit(main())
