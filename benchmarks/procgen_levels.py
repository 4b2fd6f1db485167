"""Procgen Curriculum Suite: how fast a θ-level starts, and what the curriculum costs per step.

Three measurements, each side by side with its baseline in the same run:

* **level start** — per game of ``GAME_SPECS``: ``LevelGenerator.make(θ, seed)`` (seed jump,
  stale-field fixes, do(θ), validation, encoding) on fresh seeds with θ uniform over Θ, against
  constructing a fresh ``ProcgenGym3Env(start_level=seed, num_levels=1)`` for the seed (build +
  first observation, and build + close, since an env per level must also be torn down); for games
  realized by state editing also ``make_from_reset`` (the vector env's route for fresh levels:
  the edit applied to the level Procgen just reset a slot to, no jump). Median
  and p99, wall clock and CPU time of this process (the machine may be shared: CPU time is what
  the work itself costs).
* **vector env** — steps/s of the native ``ProcgenCurriculumVectorEnv`` (64 slots, CURATE
  teacher, random actions, levels swapped in as episodes end) against a bare
  ``ProcgenGym3Env(num=64)`` of the same game with the same random actions, as a ratio. The two
  run in alternating blocks of 50 steps so a change in machine load hits both; the ratio is
  given over all blocks and as the median over adjacent pairs of blocks (robust to load bursts).
  The actions are fresh random ones every step (the same for both sides). A third Procgen env,
  the *replay*, starts each block in the curriculum's slot states and repeats its actions and
  its ``set_state`` calls (level swaps, a hook's corrected steps), playing the very same levels
  frame for frame (its ``get_state`` reads change nothing Procgen plays, so they count as the
  layer's cost, not Procgen's):
  *layer* = replay time ÷ curriculum time is the cost of the curriculum layer alone (teacher,
  level builds, bookkeeping); *levels* = bare time ÷ replay time is what the teacher's choice of
  levels and the two C calls do to Procgen's own speed (a teacher that picks short or cheap
  levels changes it either way). ratio = layer × levels.
* **Procgen's own cost of θ-levels** — a bare ``ProcgenGym3Env(num=64)`` whose slots hold levels
  of θ_e, the middle of Θ and θ_t, stepped with the no-op action (no layer, almost no episode
  ends), beside the same env on Procgen's default levels: how much of the *levels* factor a
  teacher's choice of levels costs in simulation and rendering alone.

Goals: level start median < 1 ms; vector env ≥ 0.9× bare Procgen.

Usage::

    python benchmarks/procgen_levels.py                        # every game, easy, defaults
    python benchmarks/procgen_levels.py --games Leaper --starts 500 --steps 3000
    python benchmarks/procgen_levels.py --only-start            # what benchmarks/procgen_reset.py runs
"""

from __future__ import annotations

import argparse
import os
import platform
import struct
import time
from collections.abc import Sequence

import numpy as np

from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.procgen_suite.codec import header_offsets
from curriculum_envs.procgen_suite.games import GAME_SPECS
from curriculum_envs.procgen_suite.levels import MAX_STATE_SIZE, LevelGenerator, make_procgen_env
from curriculum_envs.procgen_suite.vector import ProcgenCurriculumVectorEnv


def _stats(seconds: Sequence[float]) -> tuple[float, float]:
    """(median, p99) in milliseconds."""
    ms = np.asarray(seconds) * 1e3
    return float(np.median(ms)), float(np.percentile(ms, 99))


def time_level_starts(name: str, mode: str, starts: int, seed: int = 0) -> dict[str, float]:
    """Time ``starts`` θ-level starts of one game, and fresh env construction for comparison."""
    spec = GAME_SPECS[name]
    generator = LevelGenerator(spec, mode, cache_size=0)
    space = generator.task_space
    rng = np.random.default_rng(seed)
    tasks = [space.sample(rng) for _ in range(starts)]
    seeds = rng.integers(0, LEVEL_SEED_DRAW_BOUND, size=starts).tolist()
    for task, level_seed in zip(tasks[:20], seeds[:20]):  # warm-up (first calls, caches)
        generator.make(task, level_seed + 1)
    wall, cpu, jumps, procgen_seeds = [], [], generator.jumps, []
    for task, level_seed in zip(tasks, seeds):
        w0, c0 = time.perf_counter(), time.process_time()
        level = generator.make(task, level_seed)
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
        procgen_seeds.append(level.procgen_seed)
    jumps_per_start = (generator.jumps - jumps) / starts
    adopted = []
    if spec.intervene is not None:  # the vector env's route for fresh levels: no seed jump
        resets = _natural_reset_states(generator, seeds[: min(starts, 200)], seed)
        for (raw, level_seed), task in zip(resets, tasks):
            w0 = time.perf_counter()
            generator.make_from_reset(raw, task, level_seed)
            adopted.append(time.perf_counter() - w0)
    generator.close()

    fresh_build, fresh_total = [], []
    for procgen_seed in procgen_seeds[: max(20, starts // 5)]:  # an env for the level's vanilla seed
        w0 = time.perf_counter()
        env = make_procgen_env(spec.game, 1, mode, start_level=int(procgen_seed), num_levels=1, num_threads=0)
        env.observe()
        w1 = time.perf_counter()
        env.close()
        fresh_build.append(w1 - w0)
        fresh_total.append(time.perf_counter() - w0)
    result = {}
    result["wall_median"], result["wall_p99"] = _stats(wall)
    result["cpu_median"], result["cpu_p99"] = _stats(cpu)
    result["fresh_build_median"], _ = _stats(fresh_build)
    result["fresh_total_median"], result["fresh_total_p99"] = _stats(fresh_total)
    result["jumps_per_start"] = jumps_per_start
    result["from_reset_median"], result["from_reset_p99"] = _stats(adopted) if adopted else (float("nan"), float("nan"))
    return result


def _natural_reset_states(generator: LevelGenerator, level_seeds: Sequence[int], seed: int) -> list[tuple[bytes, int]]:
    """(state, level seed): a bare Procgen env right after natural episode ends (random play),
    each reset sent to a level seed's base seed, as the vector env sends its slots' resets."""
    env = make_procgen_env(generator.spec.game, 1, generator.distribution_mode, rand_seed=seed, num_threads=0)
    rng = np.random.default_rng(seed)
    resets = []
    for level_seed in level_seeds:
        data = bytearray(env.get_state()[0])
        base = generator.base_seed(level_seed)
        struct.pack_into("<ii", data, header_offsets(bytes(data))["level_seed_low"], base, base + 1)
        env.set_state([bytes(data)])
        env.act(rng.integers(0, 15, size=1).astype(np.int32))
        while not env.observe()[2][0]:
            env.act(rng.integers(0, 15, size=1).astype(np.int32))
        resets.append((env.get_state()[0], int(level_seed)))
    env.close()
    return resets


WARM_UP_STEPS = 200
"""Untimed curriculum steps before the timed blocks: steady-state throughput is what is compared."""


def time_vector_env(
    name: str, mode: str, steps: int, num_envs: int = 64, block: int = 50, seed: int = 0, teacher: str = "curate"
) -> dict[str, float]:
    """Steps/s of the native curriculum vector env and of bare Procgen, in alternating blocks."""
    spec = GAME_SPECS[name]
    curriculum = ProcgenCurriculumVectorEnv(name, num_envs, teacher, distribution_mode=mode, seed=seed)
    curriculum.reset(seed=seed)
    bare = make_procgen_env(spec.game, num_envs, mode, rand_seed=seed)  # Procgen's defaults: 4 threads
    rounds = max(1, steps // block)
    # one fresh random action per slot and step (block k is the same for both sides): a block
    # replayed every round would give each slot the same 50 moves over and over, a steady drift
    # that ends episodes more often than random play does
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 15, size=(rounds + 1, block, num_envs)).astype(np.int32)

    def run_curriculum(k: int) -> float:
        t0 = time.perf_counter()
        for a in actions[k]:
            curriculum.step(a)
        return time.perf_counter() - t0

    def run_bare(k: int) -> float:
        t0 = time.perf_counter()
        for a in actions[k]:
            bare.act(a)
            bare.observe()
        return time.perf_counter() - t0

    # the replay: a third Procgen env that starts each block in the curriculum's slot states and
    # repeats the block's actions and the curriculum's set_state calls, so it plays the same
    # levels step for step; curriculum vs replay is the cost of our layer alone (state reads
    # included), replay vs bare what the teacher's levels and the swaps do to Procgen's speed
    replay = make_procgen_env(spec.game, num_envs, mode, rand_seed=seed)
    calls: list[list[tuple[str, int, bytes | None]]] = [[] for _ in range(block)]
    at_step = [0]
    call_c_func = curriculum.env.call_c_func

    def recording(name: str, index: int, *args):
        if name == "set_state":
            calls[at_step[0]].append((name, int(index), args[0]))
        return call_c_func(name, index, *args)

    curriculum.env.call_c_func = recording
    buffer = replay._ffi.new(f"char[{MAX_STATE_SIZE}]")

    def replay_calls(step_calls: list[tuple[str, int, bytes | None]]) -> None:
        for name, index, data in step_calls:
            if data is None:
                n = replay.call_c_func("get_state", index, buffer, MAX_STATE_SIZE)
                bytes(replay._ffi.buffer(buffer, n))
            else:
                replay.call_c_func("set_state", index, data, len(data))

    def run_curriculum_and_replay(k: int, check: bool = False) -> tuple[float, float]:
        for step_calls in calls:
            step_calls.clear()
        replay.set_state(curriculum.env.get_state())
        seen = []
        t0 = time.perf_counter()
        for j, a in enumerate(actions[k]):
            at_step[0] = j
            out = curriculum.step(a)
            if check:
                seen.append((out[0].copy(), out[1].copy(), out[2] | out[3]))
        c = time.perf_counter() - t0
        t0 = time.perf_counter()
        for j, (a, step_calls) in enumerate(zip(actions[k], calls)):
            replay.act(a)
            rew, _, first = replay.observe()
            replay_calls(step_calls)
            if check:  # the same rewards, episode ends and (after the swaps) frames
                frames = replay.observe()[1]["rgb"]
                obs, reward, done = seen[j]
                if not (np.array_equal(reward, rew) and np.array_equal(done, first) and np.array_equal(obs, frames)):
                    raise AssertionError(f"the replay left the curriculum's trajectory at step {j} of a block")
        return c, time.perf_counter() - t0

    warm = np.random.default_rng(seed + 1)  # untimed steps first: the teacher's first updates and caches
    for _ in range(WARM_UP_STEPS):
        curriculum.step(warm.integers(0, 15, size=num_envs).astype(np.int32))
    run_curriculum_and_replay(rounds, check=True), run_bare(rounds)  # warm-up; checks the replay
    episodes0, loads0, ahead0 = curriculum.episodes_finished, curriculum.levels_loaded, curriculum.levels_built_ahead
    t_curriculum, t_bare, t_replay, ratios = 0.0, 0.0, 0.0, []
    for k in range(rounds):  # alternate which side goes first; pair adjacent blocks
        if k % 2:
            b = run_bare(k)
            c, r = run_curriculum_and_replay(k)
        else:
            c, r = run_curriculum_and_replay(k)
            b = run_bare(k)
        t_curriculum += c
        t_bare += b
        t_replay += r
        ratios.append(b / c)
    n = rounds * block
    result = {
        "curriculum_steps_per_s": n / t_curriculum,
        "bare_steps_per_s": n / t_bare,
        "ratio": t_bare / t_curriculum,
        "ratio_median_pair": float(np.median(ratios)),
        "layer_ratio": t_replay / t_curriculum,
        "levels_ratio": t_bare / t_replay,
        "episodes_per_step": (curriculum.episodes_finished - episodes0) / n,
        "levels_loaded": curriculum.levels_loaded - loads0,
        "built_ahead": (curriculum.levels_built_ahead - ahead0) / max(1, curriculum.levels_loaded - loads0),
        "steps": n,
    }
    curriculum.close()
    bare.close()
    replay.close()
    return result


NOOP = 4
"""Procgen's no-op action (the empty key combination): the agent stands still."""


def time_level_cost(
    name: str, mode: str, steps: int = 200, num_envs: int = 64, rounds: int = 3, seed: int = 0
) -> dict[str, float]:
    """Procgen's own ms/step on levels of fixed θ (θ_e, the middle of Θ, θ_t), beside its own
    default levels, with no-op actions and no layer at all.

    Every slot of one bare env is loaded with a θ-level (``set_state``, untimed) and stepped
    ``steps`` times with the no-op action, so the agent stands still and episodes rarely end:
    the figure is what a level costs Procgen to simulate and render, apart from resets. The
    default row is the same env on Procgen's own levels. Blocks alternate over ``rounds``. A
    curriculum that favours cheap or costly levels moves the vector env's *levels* factor by
    this much whatever its layer costs.
    """
    spec = GAME_SPECS[name]
    generator = LevelGenerator(spec, mode, cache_size=0)
    space = generator.task_space
    tasks = {"θ_e": space.low, "middle": space.discretize((space.low + space.high) / 2), "θ_t": space.high}
    levels = {
        label: [generator.make(task, seed + 1000 * k + i).state for i in range(num_envs)]
        for k, (label, task) in enumerate(tasks.items())
    }
    generator.close()
    env = make_procgen_env(spec.game, num_envs, mode, rand_seed=seed)
    default = env.get_state()
    noop = np.full(num_envs, NOOP, dtype=np.int32)
    seconds = dict.fromkeys(["default", *tasks], 0.0)
    ends = dict.fromkeys(seconds, 0)
    for _ in range(rounds):
        for label in seconds:
            if label == "default":
                env.set_state(default)
            else:
                for i, data in enumerate(levels[label]):
                    env.call_c_func("set_state", i, data, len(data))
            env.act(noop)  # warm-up step (the first frame after the loads)
            env.observe()
            t0 = time.perf_counter()
            for _ in range(steps):
                env.act(noop)
                ends[label] += int(env.observe()[2].sum())
            seconds[label] += time.perf_counter() - t0
    env.close()
    n = rounds * steps
    result = {f"{label}_ms": seconds[label] / n * 1e3 for label in seconds}
    result.update({f"{label}_ends_per_step": ends[label] / n for label in seconds})
    result.update({f"{label}_vs_default": seconds["default"] / seconds[label] for label in tasks})
    return result


LEVEL_START_GOAL_MS = 1.0
RATIO_GOAL = 0.9


def goal_lines(starts: dict[str, dict[str, float]], vectors: dict[str, dict[str, float]]) -> list[str]:
    """One line per game: each issue-4 goal met or missed, and for a missed ratio which factor
    misses it (*levels* below the goal means Procgen's own cost of the teacher's levels does,
    whatever the layer costs)."""
    lines = []
    for name, start in starts.items():
        median = start["wall_median"]
        parts = [f"level start {median:.2f} ms ({'met' if median < LEVEL_START_GOAL_MS else 'missed'})"]
        vector = vectors.get(name)
        if vector is not None:
            ratio = vector["ratio"]
            verdict = "met" if ratio >= RATIO_GOAL else "missed"
            if ratio < RATIO_GOAL:
                culprit = "levels" if vector["levels_ratio"] < RATIO_GOAL else "layer"
                verdict += f": *{culprit}* {vector[culprit + '_ratio']:.2f} < {RATIO_GOAL}"
            parts.append(f"vector env {ratio:.2f}× ({verdict})")
        lines.append(f"{name:<10} " + "; ".join(parts))
    return lines


def machine() -> str:
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load average {load:.1f}, Python {platform.python_version()}"


def main(argv: Sequence[str] | None = None, *, only_start: bool = False) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--games", nargs="*", default=list(GAME_SPECS), help=f"games (default: all of {list(GAME_SPECS)})"
    )
    parser.add_argument("--mode", default="easy", choices=["easy", "hard"])
    parser.add_argument("--starts", type=int, default=300, help="level starts timed per game")
    parser.add_argument("--steps", type=int, default=2000, help="vector steps timed per side and game")
    parser.add_argument("--envs", type=int, default=64, help="slots of the vector envs")
    parser.add_argument("--only-start", action="store_true", help="only the level-start part")
    parser.add_argument(
        "--teacher", default="curate", help="the vector env's teacher (default curate, as the goal states)"
    )
    args = parser.parse_args(argv)
    only_start = only_start or args.only_start
    unknown = sorted(set(args.games) - set(GAME_SPECS))
    if unknown:
        parser.error(f"unknown games {unknown}; known: {list(GAME_SPECS)}")
    print(f"machine: {machine()}")
    print(f"\nlevel start ({args.mode}, {args.starts} starts per game, θ uniform over Θ, fresh seeds; ms)")
    print(
        f"{'game':<10} {'median':>7} {'p99':>7} {'cpu med':>8} {'cpu p99':>8} {'jumps':>6} | {'from reset':>10} {'p99':>7} | {'fresh env build':>15} {'build+close':>12} {'p99':>7} | {'speed-up':>8}"
    )
    starts, vectors = {}, {}
    for name in args.games:
        r = starts[name] = time_level_starts(name, args.mode, args.starts)
        print(
            f"{name:<10} {r['wall_median']:7.3f} {r['wall_p99']:7.3f} {r['cpu_median']:8.3f} {r['cpu_p99']:8.3f} "
            f"{r['jumps_per_start']:6.2f} | {r['from_reset_median']:10.3f} {r['from_reset_p99']:7.3f} | "
            f"{r['fresh_build_median']:15.3f} {r['fresh_total_median']:12.3f} "
            f"{r['fresh_total_p99']:7.3f} | {r['fresh_total_median'] / r['wall_median']:7.1f}×"
        )
    if only_start:
        print(f"\ngoal (level start median < {LEVEL_START_GOAL_MS:g} ms):")
        print("\n".join(goal_lines(starts, {})))
        return 0
    print(
        f"\nvector env ({args.mode}, {args.envs} slots, {args.teacher}, random actions, {args.steps} steps per side; steps/s)"
    )
    print(
        f"{'game':<10} {'curriculum':>10} {'bare':>8} {'ratio':>6} {'pair median':>12} | {'replay':>7} {'layer':>6} {'levels':>7} | "
        f"{'episodes/step':>14} {'built ahead':>12}"
    )
    for name in args.games:
        r = vectors[name] = time_vector_env(name, args.mode, args.steps, args.envs, teacher=args.teacher)
        print(
            f"{name:<10} {r['curriculum_steps_per_s']:10.1f} {r['bare_steps_per_s']:8.1f} {r['ratio']:6.2f} {r['ratio_median_pair']:12.2f} | "
            f"{r['curriculum_steps_per_s'] / r['layer_ratio']:7.1f} {r['layer_ratio']:6.2f} {r['levels_ratio']:7.2f} | "
            f"{r['episodes_per_step']:14.3f} {r['built_ahead']:11.0%}"
        )
    print(
        f"\nProcgen's own cost of θ-levels ({args.mode}, {args.envs} slots, bare env, no-op actions, no layer; "
        "ms/step, and default levels ÷ θ-levels as speed)"
    )
    print(
        f"{'game':<10} {'default':>8} | {'θ_e':>7} {'speed':>6} | {'middle':>7} {'speed':>6} | {'θ_t':>7} {'speed':>6} | {'ends/step':>9}"
    )
    for name in args.games:
        r = time_level_cost(name, args.mode, num_envs=args.envs)
        ends = max(r[f"{label}_ends_per_step"] for label in ("default", "θ_e", "middle", "θ_t"))
        print(
            f"{name:<10} {r['default_ms']:8.3f} | {r['θ_e_ms']:7.3f} {r['θ_e_vs_default']:6.2f} | "
            f"{r['middle_ms']:7.3f} {r['middle_vs_default']:6.2f} | {r['θ_t_ms']:7.3f} {r['θ_t_vs_default']:6.2f} | {ends:9.3f}"
        )
    print(f"\ngoals: level start median < {LEVEL_START_GOAL_MS:g} ms; vector env ratio >= {RATIO_GOAL:g}")
    print("\n".join(goal_lines(starts, vectors)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
