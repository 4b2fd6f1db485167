"""One CURATE teacher in a Ray actor, shared by env workers in several processes or machines.

Each worker is a Ray actor holding its own ``CurriculumMultiRoom-v0`` vector env; the env's
teacher is a ``RemoteTeacher`` for the shared actor, so every worker plays tasks the one
curriculum chose and reports every finished episode to it. The workers here act at random (stand
in your learner's rollout workers); the point is the plumbing.

    python examples/ray_shared_teacher.py                          # starts a local Ray instance
    python examples/ray_shared_teacher.py --address auto           # on a node of a running cluster
    python examples/ray_shared_teacher.py --address ray://HEAD:10001   # Ray Client, from outside
    RAY_ADDRESS=HEAD:6379 python examples/ray_shared_teacher.py        # same as --address HEAD:6379

On a cluster, every node needs curriculum-envs installed (``pip install 'curriculum-envs[ray]'``)
or a ``runtime_env``; nothing else changes.
"""

from __future__ import annotations

import argparse
import json
import os
import socket

import gymnasium as gym
import numpy as np
import ray

import curriculum_envs  # noqa: F401  (registers the env ids)
from curriculum_envs.integrations.ray_teacher import RemoteTeacher, host_teacher
from curriculum_envs.multiroom import MULTIROOM_TASK_SPACE

TEACHER_NAME = "multiroom-curriculum"
NAMESPACE = "curriculum-envs"


@ray.remote(num_cpus=1)
class EnvWorker:
    """A rollout worker: its own vector env, the shared teacher behind it."""

    def __init__(self, index: int, num_envs: int, seed: int) -> None:
        import curriculum_envs  # noqa: F401, F811  (registers the ids in this process)

        teacher = RemoteTeacher.from_name(TEACHER_NAME, namespace=NAMESPACE)
        self.envs = gym.make_vec("CurriculumMultiRoom-v0", num_envs=num_envs, teacher=teacher)
        self.envs.reset(seed=seed + 1000 * index)
        self.rng = np.random.default_rng(seed + index)
        self.index = index

    def run(self, steps: int) -> dict:
        returns = []
        for _ in range(steps):
            actions = self.rng.integers(0, self.envs.single_action_space.n, self.envs.num_envs)
            _, _, _, _, infos = self.envs.step(actions)
            if "episode_return" in infos:
                returns += infos["episode_return"][infos["_episode_return"]].tolist()
        self.envs.unwrapped.teacher.flush()  # every episode reached the actor before we answer
        return {"worker": self.index, "host": socket.gethostname(), "pid": os.getpid(), "episodes": len(returns)}

    def close(self) -> None:
        self.envs.close()


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--address", default=None, help="Ray cluster: 'auto', 'ray://host:10001', a GCS address")
    parser.add_argument("--num-cpus", type=int, default=None, help="CPUs of a local Ray instance")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--num-envs", type=int, default=4, help="sub-envs per worker")
    parser.add_argument("--steps", type=int, default=400, help="vector steps per worker and round")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--teacher", default="curate")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    if args.address is None and "RAY_ADDRESS" not in os.environ:  # a local instance, just for this run
        ray.init(num_cpus=args.num_cpus or max(args.workers, 1), include_dashboard=False, namespace=NAMESPACE)
    else:  # a running cluster: --address, else RAY_ADDRESS
        ray.init(address=args.address, namespace=NAMESPACE)
    teacher = host_teacher(args.teacher, MULTIROOM_TASK_SPACE, seed=args.seed, name=TEACHER_NAME, namespace=NAMESPACE)
    workers = [EnvWorker.remote(i, args.num_envs, args.seed) for i in range(args.workers)]
    total = 0
    for round_index in range(args.rounds):
        reports = ray.get([worker.run.remote(args.steps) for worker in workers])
        total += sum(report["episodes"] for report in reports)
        where = sorted({(report["host"], report["pid"]) for report in reports})
        print(
            f"round={round_index + 1} episodes={total} processes={len(where)} "
            f"teacher={json.dumps(teacher.describe(), default=str)}",
            flush=True,
        )
    ray.get([worker.close.remote() for worker in workers])
    episodes, _ = teacher.counts()
    print(f"episodes workers={total} teacher={episodes}")
    print("teacher:", json.dumps(teacher.describe(), default=str), flush=True)
    ray.shutdown()


if __name__ == "__main__":
    main()
