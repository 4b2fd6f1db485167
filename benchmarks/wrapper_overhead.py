"""What the curriculum layer costs at run time: CurriculumVectorEnv against the bare vector env.

Three vector envs over the same 32 ``ParametricMultiRoom-v0`` sub-envs (the same
``gymnasium.make`` stack), stepped with the same pre-drawn random actions:

* ``bare``     — gymnasium's SyncVectorEnv / AsyncVectorEnv, no curriculum at all;
* ``ours``     — :class:`curriculum_envs.CurriculumVectorEnv` with the CURATE teacher (agent-ignorant
  mode: REPS fits run inside ``step`` when a round's returns are in), level seeds pinned;
* ``syllabus`` — Syllabus (PyPI ``syllabus-rl``): its ``TaskWrapper`` task interface plus its
  ``GymnasiumSyncWrapper`` in every sub-env and its multiprocessing curriculum (a thread in the
  main process, queues to the sub-envs), ``buffer_size=2`` as its docs recommend. Reported as
  "not installed" when ``import syllabus`` fails.

MultiRoom's reset cost grows steeply with the number of rooms (about 0.24 ms for 1 room, 1.4 ms
for 4, against 0.1 ms per step), so all three must play the same episodes for the comparison to
measure machinery and not task mix: a recording pass of ``ours`` (same seed) notes the (rooms,
level seed) of every episode CURATE starts; ``bare`` (a MultiRoom subclass whose option-less
reset plays the next recorded episode of its slot — no wrapper layer on ``step``) and
``syllabus`` (a Syllabus ``Curriculum`` handing out the recorded episodes in order) replay them.
Syllabus thus runs the cheapest possible curriculum while ours runs CURATE: the comparison is
conservative for us.

All envs are built side by side, reset with the same seed and warmed up; then they are stepped
in interleaved blocks of ``--block-steps`` vector steps, the order rotating between blocks, so
the load of a shared machine changes little between the blocks compared (the blocks are the
repeats). Reported: median steps/s over blocks (one step = all sub-envs once); the ratio to
``bare`` and the wall overhead (t − t_bare) / t_bare as medians of per-block pairs; and the
overhead in CPU time summed over the blocks, with a bootstrap 90 % interval over blocks. CPU
time counts this process's threads plus its env worker processes (``/proc/PID/task/*/schedstat``)
and stays steady when other jobs load a shared machine, so the goal is judged on it.

Last, "our layer alone": the sub-envs' outputs of a sync run are recorded and replayed into a
fresh CurriculumVectorEnv, so only the curriculum machinery runs (``--compare-with`` replays
another version of curriculum.py beside it: before/after). ``--profile N`` adds a cProfile.

Usage::

    python benchmarks/wrapper_overhead.py                    # sync and async, 12 blocks of 40 steps
    python benchmarks/wrapper_overhead.py --modes sync --blocks 36
    git show HEAD:curriculum_envs/curriculum.py > /tmp/old.py
    python benchmarks/wrapper_overhead.py --layer-only --compare-with /tmp/old.py --profile 15
"""

from __future__ import annotations

import argparse
import gc
import importlib.util
import os
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import curriculum_envs  # noqa: F401  (registers ParametricMultiRoom-v0)
from curriculum_envs import CurriculumVectorEnv
from curriculum_envs.multiroom import ParametricMultiRoom

ENV_ID = "ParametricMultiRoom-v0"
REPLAY_ID = "BenchmarkReplayMultiRoom-v0"
ROOMS = (1, 2, 3, 4)
GOAL = 0.03
"""Overhead goal of the issue: the curriculum layer under 3 % of the bare env's time."""


# --------------------------------------------------------------------------- the sub-envs
Episode = tuple[int, int]
"""(rooms, level seed) of one recorded episode."""


class ReplayMultiRoom(ParametricMultiRoom):
    """MultiRoom whose option-less reset plays the next recorded (rooms, level seed), cycling.

    Lets the bare vector env play exactly the episodes the curriculum env played (same tasks,
    same layouts) without a wrapper layer: ``step`` is ParametricMultiRoom's own.
    """

    def __init__(self, episodes: Sequence[Episode] = ((4, 0),), **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._episodes = list(episodes)
        self._next = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options is None:
            rooms, level_seed = self._episodes[self._next % len(self._episodes)]
            self._next += 1
            options = {"task": [rooms], "level_seed": level_seed}
        return super().reset(seed=seed, options=options)


if REPLAY_ID not in gym.registry:
    gym.register(REPLAY_ID, entry_point=ReplayMultiRoom)


def make_plain() -> gym.Env:
    return gym.make(ENV_ID)


def replay_factory(episodes: Sequence[Episode]) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        return gym.make(REPLAY_ID, episodes=tuple(episodes))

    return make


# ------------------------------------------------------------------------------ syllabus
def syllabus_version() -> str | None:
    """Syllabus's version, or None when it does not import."""
    try:
        import importlib.metadata

        import syllabus  # noqa: F401
        from syllabus.core import GymnasiumSyncWrapper  # noqa: F401

        return importlib.metadata.version("syllabus-rl")
    except Exception:  # any import failure means: not available here
        return None


def build_syllabus(num_envs: int, episodes: Sequence[Episode], asynchronous: bool):
    """Syllabus's documented multiprocessing set-up around the same sub-envs.

    Its task is the index k of a recorded episode (as Syllabus does with level seeds): its
    curriculum hands out k = 0, 1, 2, ... in order and the task wrapper plays episodes[k].

    Returns (vector env, curriculum wrapper); stop the curriculum after closing the env.
    """
    from syllabus.core import Curriculum, GymnasiumSyncWrapper, TaskWrapper, make_multiprocessing_curriculum
    from syllabus.task_space import DiscreteTaskSpace

    table = list(episodes)

    class Sequential(Curriculum):
        """A Syllabus curriculum that hands out the recorded episodes in order."""

        def __init__(self, task_space: Any) -> None:
            super().__init__(task_space)
            self._next = 0

        def sample(self, k: int = 1) -> list[int]:
            tasks = [(self._next + j) % len(table) for j in range(k)]
            self._next += k
            return tasks

    class SyllabusMultiRoom(TaskWrapper):
        """Syllabus's task interface for ParametricMultiRoom: task k plays recorded episode k."""

        def __init__(self, env: gym.Env) -> None:
            super().__init__(env)
            self.task_space = DiscreteTaskSpace(len(table), list(range(len(table))))
            self.task = 0

        def reset(self, new_task: Any = None, **kwargs: Any):
            if new_task is not None:
                self.change_task(new_task)
            rooms, level_seed = table[int(self.task)]
            kwargs["options"] = {"task": [rooms], "level_seed": level_seed}
            obs, info = self.env.reset(**kwargs)
            info["task_completion"] = 0.0
            info["task"] = self.task
            return self.observation(obs), info

    task_space = DiscreteTaskSpace(len(table), list(range(len(table))))
    curriculum = make_multiprocessing_curriculum(Sequential(task_space), start=False)

    def make() -> gym.Env:
        env = SyllabusMultiRoom(make_plain())
        return GymnasiumSyncWrapper(env, env.task_space, curriculum.components, buffer_size=2)

    vector_cls = gym.vector.AsyncVectorEnv if asynchronous else gym.vector.SyncVectorEnv
    envs = vector_cls([make] * num_envs)
    curriculum.start()  # after the workers forked: no thread is copied into them
    return envs, curriculum


# ------------------------------------------------------------------------------- timing
def _worker_pids(envs: Any) -> list[int]:
    """Pids of the worker processes of an async vector env (ours wraps gymnasium's in .env)."""
    inner = envs.env if isinstance(envs, CurriculumVectorEnv) else envs
    return [p.pid for p in getattr(inner, "processes", [])]


def _thread_cpu_ns(pid: int) -> int:
    """CPU time of every thread of ``pid`` in ns (``/proc/PID/task/*/schedstat``; 0 if gone)."""
    total = 0
    try:
        for task in os.listdir(f"/proc/{pid}/task"):
            with open(f"/proc/{pid}/task/{task}/schedstat") as handle:
                total += int(handle.read().split()[0])
    except (FileNotFoundError, ProcessLookupError):
        pass
    return total


def cpu_seconds(pids: Sequence[int]) -> float:
    """CPU seconds used so far by this process (all threads) plus the given workers.

    Unlike wall time this does not grow when other jobs on a shared machine take the CPU, so
    it is the steadier measure of what each env costs.
    """
    return time.process_time() + sum(_thread_cpu_ns(pid) for pid in pids) * 1e-9


def record_episodes(num_envs: int, steps: int, seed: int, teacher: str) -> tuple[list[list[Episode]], list[Episode]]:
    """The episodes our curriculum env starts in ``steps`` sync vector steps with these seeds.

    Returns (per sub-env, in order; all of them in start order). Replayed by the bare env (each
    sub-env its own list) and by Syllabus (one global sequence), so all three play the same
    tasks on the same levels: MultiRoom's reset cost grows steeply with the room count.
    """
    envs = CurriculumVectorEnv([make_plain] * num_envs, teacher=teacher, seed=seed)
    per_env: list[list[Episode]] = [[] for _ in range(num_envs)]
    started: dict[int, Episode] = {}
    last = np.full(num_envs, -1)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 7, size=(steps, num_envs))

    def note(infos: dict[str, Any]) -> None:
        for i, episode_id in enumerate(infos["episode_id"]):
            if episode_id != last[i]:
                last[i] = episode_id
                episode = (int(infos["task"][i][0]), int(infos["level_seed"][i]))
                per_env[i].append(episode)
                started[int(episode_id)] = episode

    _, infos = envs.reset(seed=seed)
    note(infos)
    for a in actions:
        *_, infos = envs.step(a)
        note(infos)
    envs.close()
    return per_env, [started[k] for k in sorted(started)]


def builders(
    num_envs: int,
    recorded: tuple[list[list[Episode]], list[Episode]],
    asynchronous: bool,
    teacher: str,
    seed: int,
    with_syllabus: bool,
):
    """name → constructor returning (vector env, cleanup)."""
    vector_cls = gym.vector.AsyncVectorEnv if asynchronous else gym.vector.SyncVectorEnv
    per_env, in_order = recorded

    def bare():
        return vector_cls([replay_factory(episodes) for episodes in per_env]), lambda: None

    def ours():
        envs = CurriculumVectorEnv([make_plain] * num_envs, teacher=teacher, asynchronous=asynchronous, seed=seed)
        return envs, lambda: None

    result: dict[str, Callable[[], tuple[Any, Callable[[], None]]]] = {"bare": bare, "ours": ours}
    if with_syllabus:

        def syllabus():
            envs, curriculum = build_syllabus(num_envs, in_order, asynchronous)
            return envs, curriculum.stop

        result["syllabus"] = syllabus
    return result


def run_mode(
    mode: str, args: argparse.Namespace, recorded: tuple[list[list[Episode]], list[Episode]], with_syllabus: bool
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Per-kind lists of (wall, CPU) seconds, one per block of ``--block-steps`` vector steps.

    All envs live side by side and are stepped block by block in rotating order, so the load
    of a shared machine changes little between the blocks that are compared.
    """
    asynchronous = mode == "async"
    rng = np.random.default_rng(args.seed)
    total = args.warmup + args.blocks * args.block_steps
    actions = rng.integers(0, 7, size=(total, args.envs))
    kinds = builders(args.envs, recorded, asynchronous, args.teacher, args.seed, with_syllabus)
    built = {name: build() for name, build in kinds.items()}
    times: dict[str, list[float]] = {name: [] for name in built}
    cpu: dict[str, list[float]] = {name: [] for name in built}
    pids = {name: _worker_pids(envs) for name, (envs, _) in built.items()}
    try:
        for envs, _ in built.values():
            envs.reset(seed=args.seed)
            for a in actions[: args.warmup]:
                envs.step(a)
        names = list(built)
        for b in range(args.blocks):
            block = actions[args.warmup + b * args.block_steps : args.warmup + (b + 1) * args.block_steps]
            for name in names[b % len(names) :] + names[: b % len(names)]:
                envs = built[name][0]
                cpu_start, start = cpu_seconds(pids[name]), time.perf_counter()
                for a in block:
                    envs.step(a)
                times[name].append(time.perf_counter() - start)
                cpu[name].append(cpu_seconds(pids[name]) - cpu_start)
            line = "  ".join(f"{n} {args.block_steps / times[n][-1]:6.1f}" for n in names)
            print(f"  [{mode}] block {b + 1}/{args.blocks} steps/s: {line}", flush=True)
    finally:
        for envs, cleanup in built.values():
            envs.close()
            cleanup()
    return times, cpu


def summarize(
    times: dict[str, list[float]], cpu: dict[str, list[float]], steps: int
) -> list[tuple[str, float, float, float, float, float, float, float]]:
    """(name, steps/s, ratio to bare, wall overhead, CPU overhead, its 90 % interval (low, high),
    CPU µs per step), over blocks.

    The ratio and the wall overhead (t − t_bare) / t_bare are medians of per-block pairs; the
    CPU overhead compares the CPU time summed over all blocks (what a run pays in total), with a
    bootstrap interval over blocks (seeded); the CPU µs per step is the median CPU time of a
    block over its steps (all sub-envs once).
    """
    bare, bare_cpu = np.asarray(times["bare"]), np.asarray(cpu["bare"])
    resample = np.random.default_rng(0).integers(0, len(bare_cpu), size=(2000, len(bare_cpu)))
    rows = []
    for name, seconds in times.items():
        t, c = np.asarray(seconds), np.asarray(cpu[name])
        boot = c[resample].sum(axis=1) / bare_cpu[resample].sum(axis=1) - 1.0
        low, high = np.percentile(boot, [5, 95])
        rows.append(
            (
                name,
                steps / float(np.median(t)),
                float(np.median(bare / t)),
                float(np.median((t - bare) / bare)),
                float(c.sum() / bare_cpu.sum() - 1.0),
                float(low),
                float(high),
                float(np.median(c)) / steps * 1e6,
            )
        )
    return rows


def load_wrapper_class(path: Path) -> type:
    """``CurriculumVectorEnv`` from another version of curriculum.py (e.g. ``git show HEAD:...``)."""
    spec = importlib.util.spec_from_file_location(f"curriculum_{abs(hash(str(path)))}", path)
    if spec is None or spec.loader is None:
        raise SystemExit(f"--compare-with {path}: not a Python file")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.CurriculumVectorEnv


def _sub_env_calls(envs: Any) -> tuple[str, ...]:
    """The methods through which a version of CurriculumVectorEnv reaches its sub-envs: the slot
    protocol's (start and step) or, in versions before it, the vector env's step."""
    return ("start_slots", "step_slots") if hasattr(envs.env, "step_slots") else ("step",)


def replayed_machinery(args: argparse.Namespace, classes: Mapping[str, type]) -> tuple[dict[str, float], float]:
    """({name: µs per vector step of that wrapper class's layer alone}, µs per step of the sub-envs).

    The sub-envs' outputs of a sync run are recorded, then replayed into fresh wrappers with the
    same seed (their inner ``step`` returns the recording), so only the curriculum machinery
    runs: attribution, info building, teacher calls, level seeds. CPU time, best of
    ``--replays`` interleaved repeats; insensitive to the sub-envs' own cost. The slot adapter's
    loop over the sub-envs is not included (it is in the interleaved comparison).
    """
    steps = args.warmup + args.blocks * args.block_steps
    actions = np.random.default_rng(args.seed).integers(0, 7, size=(steps, args.envs))
    envs = CurriculumVectorEnv([make_plain] * args.envs, teacher=args.teacher, seed=args.seed)
    recording: list[Any] = []
    names = _sub_env_calls(envs)

    def recorder(inner: Callable[..., Any]) -> Callable[..., Any]:
        def record(*a: Any, **kw: Any) -> Any:
            recording.append(inner(*a, **kw))
            return recording[-1]

        return record

    for name in names:
        setattr(envs.env, name, recorder(getattr(envs.env, name)))
    envs.reset(seed=args.seed)
    spent = 0.0
    for a in actions:
        before = time.process_time()
        envs.step(a)
        spent += time.process_time() - before
    envs.close()
    gc.collect()
    gc.freeze()  # the recording's objects would otherwise slow every collection down
    best = {name: float("inf") for name in classes}
    for r in range(args.replays):
        names = list(classes)
        for name in names[r % len(names) :] + names[: r % len(names)]:
            replay = classes[name]([make_plain] * args.envs, teacher=args.teacher, seed=args.seed)
            outputs = iter(recording)
            for call in _sub_env_calls(replay):
                setattr(replay.env, call, lambda *a, outputs=outputs, **kw: next(outputs))
            replay.reset(seed=args.seed)
            start = time.process_time()
            for a in actions:
                replay.step(a)
            best[name] = min(best[name], time.process_time() - start)
            replay.close()
    gc.unfreeze()
    layer = {name: seconds / steps * 1e6 for name, seconds in best.items()}
    whole = spent / steps * 1e6
    return layer, whole - layer["current"]


def profile_step(args: argparse.Namespace, top: int) -> None:
    """cProfile of our sync env over the warm-up + blocks' steps: where a vector step goes."""
    import cProfile
    import pstats

    envs = CurriculumVectorEnv([make_plain] * args.envs, teacher=args.teacher, seed=args.seed)
    actions = np.random.default_rng(args.seed).integers(
        0, 7, size=(args.warmup + args.blocks * args.block_steps, args.envs)
    )
    envs.reset(seed=args.seed)
    profiler = cProfile.Profile()
    profiler.enable()
    for a in actions:
        envs.step(a)
    profiler.disable()
    envs.close()
    stats = pstats.Stats(profiler)
    print(f"\ncProfile of {len(actions)} sync steps of CurriculumVectorEnv ({args.teacher}), by own time:")
    stats.sort_stats("tottime").print_stats(top)
    print("the curriculum layer's functions, by cumulative time:")
    stats.sort_stats("cumulative").print_stats(r"curriculum_envs/(curriculum|teachers|spaces|parametric)", top)


def interleaved(
    args: argparse.Namespace,
    modes: Sequence[str],
    recorded: tuple[list[list[Episode]], list[Episode]],
    version: str | None,
) -> None:
    """The side-by-side comparison of bare, ours and Syllabus: prints its table."""
    tables = {}
    for mode in modes:
        times, cpu = run_mode(mode, args, recorded, version is not None)
        tables[mode] = summarize(times, cpu, args.block_steps)

    header = (
        f"{'mode':<6} {'env':<12} {'steps/s':>8} {'ratio to bare':>14} {'wall overhead':>14} "
        f"{'CPU overhead':>13} {'(90% interval)':>16} {'CPU µs/step':>12}"
    )
    print("\n" + header + "\n" + "-" * len(header))
    for mode, rows in tables.items():
        for name, sps, ratio, wall, cpu_overhead, low, high, cpu_us in rows:
            label = {"ours": f"ours/{args.teacher}"}.get(name, name)
            interval = f"[{low * 100:.1f}, {high * 100:.1f}]%"
            print(
                f"{mode:<6} {label:<12} {sps:8.1f} {ratio:14.3f} {wall * 100:13.1f}% "
                f"{cpu_overhead * 100:12.1f}% {interval:>16} {cpu_us:12.0f}"
            )
        if version is None and not args.no_syllabus:
            print(f"{mode:<6} {'syllabus':<12} not installed")
    verdicts = []
    for mode, rows in tables.items():
        ours = next(r for r in rows if r[0] == "ours")
        verdicts.append(
            f"{mode}: {ours[4] * 100:.1f}% CPU, {ours[3] * 100:.1f}% wall "
            f"({'meets' if ours[4] < GOAL else 'misses'} the {GOAL:.0%} goal on CPU time)"
        )
    print("\nour overhead — " + "; ".join(verdicts))
    print(
        "(one step = all sub-envs once; CPU = this process's threads + its env worker processes, "
        "so it is steady under load from other jobs; wall time is not)"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", type=int, default=32)
    parser.add_argument("--blocks", type=int, default=12, help="timed blocks (the repeats)")
    parser.add_argument("--block-steps", type=int, default=40, help="vector steps per timed block")
    parser.add_argument("--warmup", type=int, default=100, help="untimed vector steps before the blocks")
    parser.add_argument("--modes", default="sync,async", help="comma-separated: sync, async")
    parser.add_argument("--teacher", default="curate", help="our teacher (default curate)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-syllabus", action="store_true", help="skip the Syllabus peer")
    parser.add_argument("--layer-only", action="store_true", help="only the replayed measurement of our layer")
    parser.add_argument(
        "--profile",
        type=int,
        metavar="TOP",
        default=0,
        help="also print a cProfile of our sync env step (the TOP functions)",
    )
    parser.add_argument("--replays", type=int, default=5, help="interleaved repeats of the replayed measurement")
    parser.add_argument(
        "--compare-with",
        type=Path,
        metavar="CURRICULUM_PY",
        help="another curriculum.py (e.g. from git show HEAD:curriculum_envs/curriculum.py): "
        "its layer is replayed beside the current one, before/after",
    )
    args = parser.parse_args(argv)
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    bad = [m for m in modes if m not in ("sync", "async")]
    if bad:
        parser.error(f"--modes: unknown {bad}; expected sync and/or async")

    version = None if args.no_syllabus else syllabus_version()
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"python {platform.python_version()}, gymnasium {gym.__version__}, numpy {np.__version__}"
    )
    print(f"syllabus-rl: {version or ('skipped' if args.no_syllabus else 'not installed')}")
    recorded = record_episodes(args.envs, args.warmup + args.blocks * args.block_steps + 1, args.seed, args.teacher)
    rooms = np.array([episode[0] for episode in recorded[1]])
    mix = ", ".join(f"{n} room{'s' if n > 1 else ''}: {np.mean(rooms == n):.2f}" for n in ROOMS)
    print(f"{len(rooms)} episodes of {args.teacher}, replayed by bare and syllabus on the same levels — {mix}")
    print(
        f"{args.envs} MultiRoom sub-envs, random actions; {args.warmup} warm-up steps, then {args.blocks} "
        f"interleaved blocks of {args.block_steps} steps each; medians over blocks\n"
    )

    classes: dict[str, type] = {"current": CurriculumVectorEnv}
    if args.compare_with is not None:
        classes["compared"] = load_wrapper_class(args.compare_with)
    if not args.layer_only:
        interleaved(args, modes, recorded, version)
    layer, sub_envs = replayed_machinery(args, classes)
    print(
        f"\nour layer alone ({args.teacher}; sub-env outputs replayed, sync, CPU, best of {args.replays}): "
        f"{layer['current']:.1f} µs per vector step = {layer['current'] / sub_envs * 100:.2f}% of the "
        f"{sub_envs:.0f} µs the sub-envs take"
    )
    if "compared" in layer:
        print(
            f"  {args.compare_with}: {layer['compared']:.1f} µs per vector step "
            f"({layer['compared'] / sub_envs * 100:.2f}%); current / compared = {layer['current'] / layer['compared']:.2f}"
        )
    if args.profile:
        profile_step(args, args.profile)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
