"""CleanRL-style single-file PPO on CurriculumMultiRoom-v0 (torch only).

Nothing of curriculum-envs is used beyond the env id: not even an import, since Gymnasium's
``"module:EnvId"`` form (``curriculum_envs:CurriculumMultiRoom-v0``) imports the package, which
registers the id. The teacher (CURATE by default) lives in the vector env and picks every
episode's room count; this loop is plain PPO on a Gymnasium vector env, after CleanRL's ``ppo.py``
(Huang et al.), adapted to MultiRoom's Dict observation (``image`` 7×7×3 codes, ``direction`` 0-3).
The only curriculum-specific things it touches are env kwargs (``teacher=``) and info keys
(``episode_return``), and it prints ``envs.teacher.describe()`` once at the end, for logs.

The env runs in ``SAME_STEP`` autoreset (the classic CleanRL semantics: a finished sub-env returns
the first observation of its next episode), so rollouts need no masking of reset steps.

    python examples/cleanrl_ppo_multiroom.py --total-timesteps 500000 --num-envs 16
"""

from __future__ import annotations

import argparse
import json
import random
import time

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from torch.distributions.categorical import Categorical


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--env-id",
        default="curriculum_envs:CurriculumMultiRoom-v0",
        help="'module:EnvId' makes gymnasium import the module that registers the id",
    )
    p.add_argument("--teacher", default="curate", help="curate, incremental, dr, target")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--total-timesteps", type=int, default=500_000)
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--num-steps", type=int, default=128, help="rollout length per sub-env")
    p.add_argument("--asynchronous", action="store_true", help="sub-envs in worker processes")
    p.add_argument("--learning-rate", type=float, default=5e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--num-minibatches", type=int, default=4)
    p.add_argument("--update-epochs", type=int, default=4)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.01)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--torch-threads", type=int, default=1)
    args = p.parse_args(argv)
    args.batch_size = args.num_envs * args.num_steps
    args.minibatch_size = args.batch_size // args.num_minibatches
    args.num_iterations = max(1, args.total_timesteps // args.batch_size)
    return args


def layer_init(layer: nn.Module, std: float = np.sqrt(2), bias_const: float = 0.0) -> nn.Module:
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    """Small CNN over the 7×7 view plus the one-hot direction; shared trunk, actor and critic heads."""

    def __init__(self, image_shape: tuple[int, int, int], n_directions: int, n_actions: int) -> None:
        super().__init__()
        height, width, channels = image_shape
        self.n_directions = n_directions
        self.cnn = nn.Sequential(
            layer_init(nn.Conv2d(channels, 16, 2)),
            nn.ReLU(),
            layer_init(nn.Conv2d(16, 32, 2)),
            nn.ReLU(),
            nn.Flatten(),
        )
        features = 32 * (height - 2) * (width - 2) + n_directions
        self.trunk = nn.Sequential(layer_init(nn.Linear(features, 128)), nn.Tanh())
        self.actor = layer_init(nn.Linear(128, n_actions), std=0.01)
        self.critic = layer_init(nn.Linear(128, 1), std=1.0)

    def features(self, image: torch.Tensor, direction: torch.Tensor) -> torch.Tensor:
        x = self.cnn(image.float().permute(0, 3, 1, 2))
        d = nn.functional.one_hot(direction.long(), self.n_directions).float()
        return self.trunk(torch.cat([x, d], dim=1))

    def get_value(self, image: torch.Tensor, direction: torch.Tensor) -> torch.Tensor:
        return self.critic(self.features(image, direction))

    def get_action_and_value(self, image, direction, action=None):
        hidden = self.features(image, direction)
        probs = Categorical(logits=self.actor(hidden))
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action), probs.entropy(), self.critic(hidden)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    random.seed(args.seed)
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.torch_threads)
    device = torch.device("cpu")

    envs = gym.make_vec(
        args.env_id,
        num_envs=args.num_envs,
        teacher=args.teacher,
        asynchronous=args.asynchronous,
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
    )
    obs_space, act_space = envs.single_observation_space, envs.single_action_space
    assert isinstance(act_space, gym.spaces.Discrete), "only discrete action spaces are supported"
    image_shape = obs_space["image"].shape
    agent = Agent(image_shape, int(obs_space["direction"].n), int(act_space.n)).to(device)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)

    # rollout storage
    images = torch.zeros((args.num_steps, args.num_envs, *image_shape), dtype=torch.uint8)
    directions = torch.zeros((args.num_steps, args.num_envs), dtype=torch.long)
    actions = torch.zeros((args.num_steps, args.num_envs), dtype=torch.long)
    logprobs = torch.zeros((args.num_steps, args.num_envs))
    rewards = torch.zeros((args.num_steps, args.num_envs))
    dones = torch.zeros((args.num_steps, args.num_envs))
    values = torch.zeros((args.num_steps, args.num_envs))

    global_step, episodes, recent_returns = 0, 0, []
    start_time = time.time()
    next_obs, _ = envs.reset(seed=args.seed)
    next_image, next_direction = torch.as_tensor(next_obs["image"]), torch.as_tensor(next_obs["direction"])
    next_done = torch.zeros(args.num_envs)

    for iteration in range(1, args.num_iterations + 1):
        frac = 1.0 - (iteration - 1.0) / args.num_iterations
        optimizer.param_groups[0]["lr"] = frac * args.learning_rate

        for step in range(args.num_steps):
            global_step += args.num_envs
            images[step], directions[step], dones[step] = next_image, next_direction, next_done
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_image, next_direction)
            values[step] = value.flatten()
            actions[step], logprobs[step] = action, logprob

            next_obs, reward, terminations, truncations, infos = envs.step(action.numpy())
            next_done = torch.as_tensor(np.logical_or(terminations, truncations), dtype=torch.float32)
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32)
            next_image, next_direction = torch.as_tensor(next_obs["image"]), torch.as_tensor(next_obs["direction"])
            # the curriculum env reports each finished episode's return (and the task it was played on)
            if "episode_return" in infos:
                finished = infos["_episode_return"]
                episodes += int(finished.sum())
                recent_returns = (recent_returns + infos["episode_return"][finished].tolist())[-100:]

        # bootstrap value (truncation treated as termination, as in CleanRL's ppo.py)
        with torch.no_grad():
            next_value = agent.get_value(next_image, next_direction).reshape(1, -1)
            advantages = torch.zeros_like(rewards)
            lastgaelam = 0
            for t in reversed(range(args.num_steps)):
                if t == args.num_steps - 1:
                    nextnonterminal, nextvalues = 1.0 - next_done, next_value
                else:
                    nextnonterminal, nextvalues = 1.0 - dones[t + 1], values[t + 1]
                delta = rewards[t] + args.gamma * nextvalues * nextnonterminal - values[t]
                advantages[t] = lastgaelam = delta + args.gamma * args.gae_lambda * nextnonterminal * lastgaelam
            returns = advantages + values

        b_images = images.reshape((-1, *image_shape))
        b_directions, b_actions = directions.reshape(-1), actions.reshape(-1)
        b_logprobs, b_advantages = logprobs.reshape(-1), advantages.reshape(-1)
        b_returns = returns.reshape(-1)

        b_inds = np.arange(args.batch_size)
        for _ in range(args.update_epochs):
            np.random.shuffle(b_inds)
            for start in range(0, args.batch_size, args.minibatch_size):
                mb = b_inds[start : start + args.minibatch_size]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(
                    b_images[mb], b_directions[mb], b_actions[mb]
                )
                ratio = (newlogprob - b_logprobs[mb]).exp()
                mb_adv = b_advantages[mb]
                mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(
                    -mb_adv * ratio, -mb_adv * torch.clamp(ratio, 1 - args.clip_coef, 1 + args.clip_coef)
                ).mean()
                v_loss = 0.5 * ((newvalue.view(-1) - b_returns[mb]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        mean_return = float(np.mean(recent_returns)) if recent_returns else float("nan")
        sps = int(global_step / (time.time() - start_time))
        print(
            f"iteration={iteration}/{args.num_iterations} step={global_step} sps={sps} "
            f"episodes={episodes} mean_return={mean_return:.3f}",
            flush=True,
        )

    # the curriculum's state, for logs (the only place the teacher is looked at)
    teacher = getattr(envs, "teacher", None)
    if teacher is not None:
        print("teacher:", json.dumps(teacher.describe(), default=str), flush=True)
    envs.close()


if __name__ == "__main__":
    main()
