"""Steps per second of BatchedMultiRoom against gymnasium's SyncVectorEnv of MiniGrid MultiRoom.

Both run CURATE (Table 2's MultiRoom settings, the same teacher seed) choosing every episode's
rooms, with the same pre-drawn random actions, side by side in interleaved blocks:

* **baseline** — ``CurriculumVectorEnv`` over gymnasium's ``SyncVectorEnv`` of N
  ``ParametricMultiRoom`` (MiniGrid) envs, ``NEXT_STEP`` autoreset: what
  ``gymnasium.make_vec("CurriculumMultiRoom-v0", num_envs=N)`` builds with ``backend="minigrid"``;
* **batched** — :class:`~curriculum_envs.multiroom_batched.BatchedMultiRoom` driven through its
  slot protocol by :class:`SlotCurriculum`, which embeds the teacher exactly as
  ``CurriculumVectorEnv`` does (same calls in the same order: ``sample_level`` per slot in index
  order, a level seed drawn when the teacher gives none, ``observe`` of finished episodes, the
  restart on the next step).

BatchedMultiRoom plays exactly MiniGrid, so the teacher sees the same episodes in both and hands
out the same tasks and level seeds: the script checks that every episode started in one run was
started, with the same task and level seed, in the other. It prints steps/s (one step = all N
slots once, wall and CPU time of this process), the ratio, and the share of the batched run's
time spent in the curriculum layer (teacher calls and bookkeeping, outside the env's own calls).

Usage::

    python benchmarks/multiroom_batched.py                          # 32 and 256 slots
    python benchmarks/multiroom_batched.py --num-envs 32 --steps 400 --blocks 8
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from curriculum_envs.curriculum import CurriculumVectorEnv
from curriculum_envs.parametric import LEVEL_SEED_DRAW_BOUND
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE, ParametricMultiRoom
from curriculum_envs.multiroom_batched import BatchedMultiRoom
from curriculum_envs.teachers import Episode, make_teacher


class SlotCurriculum:
    """A teacher choosing every episode of a slot env, as ``CurriculumVectorEnv`` (NEXT_STEP) does.

    ``env_seconds`` accumulates the time spent inside the env's ``start_slots`` / ``step_slots``;
    the rest of :meth:`step` is the curriculum layer.
    """

    def __init__(self, envs: BatchedMultiRoom, teacher: str, seed: int) -> None:
        self.envs, self.space, n = envs, MULTIROOM_TASK_SPACE, envs.num_envs
        self.teacher = make_teacher(teacher, self.space, seed=seed)
        self.level_rng = np.random.default_rng(seed)
        self.task = np.zeros((n, self.space.dim))
        self.level_seed = np.zeros(n, dtype=np.int64)
        self.episode_id = np.zeros(n, dtype=np.int64)
        self.episode_return = np.zeros(n)
        self.length = np.zeros(n, dtype=np.int64)
        self.pending: list[tuple[np.ndarray, int] | None] = [None] * n
        self.restart = np.zeros(n, dtype=bool)
        self.next_id = 0
        self.started: list[tuple[int, tuple[float, ...], int]] = []
        self.env_seconds = 0.0

    def _draw(self) -> tuple[np.ndarray, int]:
        task, level_seed = self.teacher.sample_level()
        task = self.space.validate(task)
        self.teacher.is_replay_level(level_seed)
        if level_seed is None:
            level_seed = int(self.level_rng.integers(LEVEL_SEED_DRAW_BOUND))
        return task, level_seed

    def _begin(self, slots: np.ndarray, draws: list[tuple[np.ndarray, int]]) -> dict[str, np.ndarray]:
        tasks = np.stack([task for task, _ in draws])
        seeds = np.array([seed for _, seed in draws], dtype=np.int64)
        began = time.perf_counter()
        obs, _ = self.envs.start_slots(slots, tasks, seeds)
        self.env_seconds += time.perf_counter() - began
        for k, i in enumerate(slots.tolist()):
            self.task[i], self.level_seed[i], self.episode_id[i] = tasks[k], seeds[k], self.next_id
            self.episode_return[i], self.length[i] = 0.0, 0
            self.started.append((self.next_id, tuple(tasks[k]), int(seeds[k])))
            self.next_id += 1
        return obs

    def reset(self, seed: int) -> dict[str, np.ndarray]:
        self.teacher.reseed(seed)
        self.level_rng = np.random.default_rng(seed)
        slots = np.arange(self.envs.num_envs)
        return self._begin(slots, [self._draw() for _ in slots])

    def step(self, actions: np.ndarray):
        began = time.perf_counter()
        restarting = np.flatnonzero(self.restart)
        if restarting.size:
            obs, reward, terminated, truncated, _ = self.envs.step_slots(actions, ~self.restart)
        else:
            obs, reward, terminated, truncated, _ = self.envs.step_slots(actions)
        self.env_seconds += time.perf_counter() - began
        self.episode_return += reward
        self.length += 1
        if restarting.size:
            first = self._begin(restarting, [self.pending[i] for i in restarting.tolist()])
            obs = {key: value.copy() for key, value in obs.items()}
            for key in obs:
                obs[key][restarting] = first[key]
        done = terminated | truncated
        finished = np.flatnonzero(done)
        for i in finished.tolist():
            self.teacher.observe(
                Episode(
                    self.task[i].copy(),
                    float(self.episode_return[i]),
                    int(self.length[i]),
                    int(self.level_seed[i]),
                    int(self.episode_id[i]),
                )
            )
        for i in finished.tolist():
            self.pending[i] = self._draw()
        self.restart = done
        return obs, reward, terminated, truncated


def _starts_of_baseline(infos: dict, previous: np.ndarray | None, record: list) -> np.ndarray:
    ids = infos["episode_id"]
    new = np.ones(len(ids), dtype=bool) if previous is None else ids != previous
    for i in np.flatnonzero(new).tolist():
        record.append((int(ids[i]), tuple(infos["task"][i]), int(infos["level_seed"][i])))
    return ids.copy()


def compare(num_envs: int, steps: int, blocks: int, seed: int = 0, teacher: str = "curate") -> dict[str, float]:
    """Interleave ``blocks`` blocks of both runs over ``steps`` steps; return the figures."""
    actions = np.random.default_rng(seed).integers(0, 7, (steps, num_envs))
    baseline = CurriculumVectorEnv([ParametricMultiRoom] * num_envs, teacher, seed=seed)
    batched = SlotCurriculum(BatchedMultiRoom(num_envs), teacher, seed)
    baseline_starts: list = []
    _, infos = baseline.reset(seed=seed)
    ids = _starts_of_baseline(infos, None, baseline_starts)
    batched.reset(seed)
    wall = {"baseline": 0.0, "batched": 0.0}
    env_seconds = 0.0  # the batched run's time inside the env, over the timed blocks
    cpu = {"baseline": 0.0, "batched": 0.0}
    bounds = np.linspace(0, steps, blocks + 1).astype(int)
    for start, stop in zip(bounds[:-1], bounds[1:]):
        began, began_cpu = time.perf_counter(), time.process_time()
        for t in range(start, stop):
            _, _, _, _, infos = baseline.step(actions[t])
            ids = _starts_of_baseline(infos, ids, baseline_starts)
        wall["baseline"] += time.perf_counter() - began
        cpu["baseline"] += time.process_time() - began_cpu
        began, began_cpu = time.perf_counter(), time.process_time()
        env_before = batched.env_seconds
        for t in range(start, stop):
            batched.step(actions[t])
        wall["batched"] += time.perf_counter() - began
        cpu["batched"] += time.process_time() - began_cpu
        env_seconds += batched.env_seconds - env_before
    baseline.close()
    batched.envs.close()
    if sorted(baseline_starts) != sorted(batched.started):
        first = next(a != b for a, b in zip(sorted(baseline_starts), sorted(batched.started)))
        raise AssertionError(f"the two runs started different episodes (first difference: {first})")
    layer = wall["batched"] - env_seconds
    return {
        "num_envs": num_envs,
        "steps": steps,
        "episodes": len(batched.started),
        "rooms": np.bincount([int(task[0]) for _, task, _ in batched.started], minlength=5)[1:].tolist(),
        "baseline_sps": steps / wall["baseline"],
        "batched_sps": steps / wall["batched"],
        "ratio_wall": wall["baseline"] / wall["batched"],
        "ratio_cpu": cpu["baseline"] / cpu["batched"],
        "layer_share": layer / env_seconds,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[32, 256])
    parser.add_argument("--steps", type=int, nargs="+", default=[600, 200], help="steps per slot count")
    parser.add_argument("--blocks", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--teacher", default="curate")
    args = parser.parse_args()
    steps = args.steps if len(args.steps) == len(args.num_envs) else args.steps[:1] * len(args.num_envs)
    print(
        "| slots | steps | episodes (rooms 1/2/3/4) | Sync steps/s | batched steps/s | ratio (wall) | ratio (CPU) | layer / env |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for num_envs, count in zip(args.num_envs, steps):
        r = compare(num_envs, count, args.blocks, args.seed, args.teacher)
        print(
            f"| {r['num_envs']} | {r['steps']} | {r['episodes']} ({'/'.join(map(str, r['rooms']))}) | {r['baseline_sps']:.1f} | "
            f"{r['batched_sps']:.0f} | {r['ratio_wall']:.1f}× | {r['ratio_cpu']:.1f}× | {100 * r['layer_share']:.1f} % |",
            flush=True,
        )


if __name__ == "__main__":
    main()
