"""Stable-Baselines3 PPO on CurriculumMultiRoom-v0 with the CURATE teacher.

The teacher lives inside the env: SB3 sees an ordinary ``VecEnv`` and never knows a curriculum
exists. ``CurriculumSB3VecEnv`` only translates Gymnasium's vector API (``SAME_STEP`` autoreset)
to SB3's; every finished episode still reaches the teacher with the task it was played on.

    python examples/sb3_ppo_multiroom.py --total-timesteps 200000 --num-envs 8

Needs ``pip install 'curriculum-envs[sb3]'``.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger

import curriculum_envs  # noqa: F401  (registers the env ids)
from curriculum_envs.integrations.sb3 import MiniGridExtractor, make_sb3_vec_env


class CurriculumLog(BaseCallback):
    """Counts the episodes SB3 saw finish and prints the teacher's state after every rollout."""

    def __init__(self) -> None:
        super().__init__()
        self.episodes = 0
        self.returns: list[float] = []

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"]):
            if done:
                self.episodes += 1
                self.returns.append(float(info["episode_return"]))
        return True

    def _on_rollout_end(self) -> None:
        recent = self.returns[-100:]
        mean = float(np.mean(recent)) if recent else float("nan")
        print(
            f"steps={self.num_timesteps} episodes={self.episodes} mean_return={mean:.3f} "
            f"teacher={json.dumps(self.training_env.teacher.describe(), default=str)}",
            flush=True,
        )


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--total-timesteps", type=int, default=200_000)
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--n-steps", type=int, default=128, help="rollout length per sub-env")
    parser.add_argument("--teacher", default="curate")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--asynchronous", action="store_true", help="sub-envs in worker processes")
    parser.add_argument("--torch-threads", type=int, default=1, help="small networks train fastest on one")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    torch.set_num_threads(args.torch_threads)
    env = make_sb3_vec_env(
        "CurriculumMultiRoom-v0", num_envs=args.num_envs, teacher=args.teacher, asynchronous=args.asynchronous
    )
    model = PPO(
        "MultiInputPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=min(256, args.n_steps * args.num_envs),
        n_epochs=4,
        learning_rate=5e-4,
        ent_coef=0.01,
        policy_kwargs={"features_extractor_class": MiniGridExtractor, "normalize_images": False},
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    # The example prints its own log lines; SB3's default logger would also leave an empty
    # SB3-<date> folder in the temp directory on every run.
    model.set_logger(Logger(folder=None, output_formats=[]))
    log = CurriculumLog()
    model.learn(total_timesteps=args.total_timesteps, callback=log)
    teacher = env.teacher
    print(f"sb3 episodes={log.episodes} teacher episodes={teacher.episodes_observed}")
    print("teacher:", json.dumps(teacher.describe(), default=str), flush=True)
    env.close()


if __name__ == "__main__":
    main()
