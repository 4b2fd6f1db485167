"""One PPO update from a collected batch, assembled from TorchRL's parts.

* :class:`PPOUpdater` — GAE (:class:`~torchrl.objectives.value.GAE`, its recurrent variant for
  an LSTM agent) → :class:`~torchrl.objectives.ClipPPOLoss` → Adam with gradient clipping,
  minibatches drawn by a :class:`~torchrl.data.ReplayBuffer` without replacement.
* :class:`ReturnNormalizer` — Table 2's "return normalization": rewards divided by the running
  standard deviation of the discounted return (as gym's ``NormalizeReward``), applied to the
  batch before GAE so the logged returns stay raw.
* :func:`discounted_return_scale` — the pure function behind it.

A recurrent agent is trained on whole ``[env, time]`` rows: the buffer stores rows, GAE and the
loss run inside ``set_recurrent_mode(True)`` so the LSTM replays each row from the hidden state
recorded at its first step and restarts at every ``is_init`` (episode start). A feed-forward
agent's batch is flattened and shuffled transition by transition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.modules import set_recurrent_mode
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from agents_torchrl.models import Agent
from agents_torchrl.presets import PPOConfig

__all__ = ["PPOUpdater", "ReturnNormalizer", "discounted_return_scale", "UpdateStats"]


@dataclass
class UpdateStats:
    """Means over the minibatches of one PPO update."""

    loss_policy: float
    loss_value: float
    loss_entropy: float
    entropy: float
    kl_approx: float
    clip_fraction: float
    grad_norm: float

    def to_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def discounted_return_scale(
    rewards: torch.Tensor, dones: torch.Tensor, running: torch.Tensor, gamma: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Discounted returns G_t = γ·G_{t-1}·(1-done_{t-1}) + r_t along the last dim of ``[env, time]``.

    ``running`` holds each env's G from the previous batch (its episode may continue). Returns
    (G of every step, the running G to carry into the next batch).
    """
    returns = torch.empty_like(rewards)
    g = running.clone()
    for t in range(rewards.shape[-1]):
        g = gamma * g + rewards[..., t]
        returns[..., t] = g
        g = torch.where(dones[..., t], torch.zeros_like(g), g)
    return returns, g


class ReturnNormalizer:
    """Divides rewards by the running std of discounted returns (Welford over all steps seen)."""

    def __init__(self, num_envs: int, gamma: float, epsilon: float = 1e-8) -> None:
        self.gamma = gamma
        self.epsilon = epsilon
        self.running = torch.zeros(num_envs, dtype=torch.float64)
        self.count = 0
        self.mean = 0.0
        self.m2 = 0.0

    @property
    def std(self) -> float:
        var = self.m2 / self.count if self.count > 1 else 1.0
        return math.sqrt(var + self.epsilon)

    def __call__(self, batch: TensorDictBase) -> None:
        """Rescale ``("next", "reward")`` of an ``[env, time]`` batch in place."""
        reward = batch.get(("next", "reward"))
        done = batch.get(("next", "done")).squeeze(-1)
        returns, self.running = discounted_return_scale(
            reward.squeeze(-1).to(torch.float64), done, self.running.to(reward.device), self.gamma
        )
        flat = returns.reshape(-1)
        n, mean, m2 = flat.numel(), float(flat.mean()), float(((flat - flat.mean()) ** 2).sum())
        total = self.count + n
        delta = mean - self.mean
        self.mean += delta * n / total
        self.m2 += m2 + delta**2 * self.count * n / total
        self.count = total
        batch.set(("next", "reward"), reward / self.std)

    def state_dict(self) -> dict[str, Any]:
        return {"running": self.running.tolist(), "count": self.count, "mean": self.mean, "m2": self.m2}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.running = torch.tensor(state["running"], dtype=torch.float64)
        self.count, self.mean, self.m2 = int(state["count"]), float(state["mean"]), float(state["m2"])


class PPOUpdater:
    """Runs UPDATEAGENT of Algorithm 1: GAE, then ``epochs × minibatches`` clipped-PPO steps.

    Args:
        agent: the network (:func:`agents_torchrl.models.build_policy`).
        config: the PPO hyperparameters.
        device: where the loss is computed (the batch is moved there).
    """

    def __init__(self, agent: Agent, config: PPOConfig, device: torch.device | str = "cpu") -> None:
        self.agent = agent
        self.config = config
        self.device = torch.device(device)
        self.recurrent = agent.recurrent
        self.loss = ClipPPOLoss(
            actor_network=agent.policy,
            critic_network=agent.value,
            clip_epsilon=config.clip_epsilon,
            entropy_bonus=config.entropy_coef > 0,
            entropy_coeff=config.entropy_coef if config.entropy_coef > 0 else None,
            critic_coeff=config.value_coef,
            loss_critic_type=config.value_loss,
            normalize_advantage=config.normalize_advantage,
            clip_value=config.clip_value_loss,
        )
        if self.recurrent:
            self.gae = GAE.for_recurrent(
                gamma=config.gamma, lmbda=config.gae_lambda, value_network=agent.value, average_gae=False
            )
        else:
            self.gae = GAE(gamma=config.gamma, lmbda=config.gae_lambda, value_network=agent.value, average_gae=False)
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=config.lr, eps=config.adam_eps)
        # Items are env rows [T] for a recurrent agent, single transitions otherwise.
        items = config.num_envs if self.recurrent else config.frames_per_batch
        self.buffer = ReplayBuffer(
            storage=LazyTensorStorage(items, device=self.device),
            sampler=SamplerWithoutReplacement(drop_last=False),
            batch_size=items // config.minibatches,
        )
        self.normalizer = ReturnNormalizer(config.num_envs, config.gamma) if config.normalize_returns else None

    def parameters(self):
        return self.loss.parameters()

    @torch.no_grad()
    def compute_advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """GAE over an ``[env, time]`` batch (writes ``advantage``, ``value_target``, ``state_value``)."""
        if self.normalizer is not None:
            self.normalizer(batch)
        with set_recurrent_mode(self.recurrent):
            self.gae(batch)
        return batch

    def update(self, batch: TensorDictBase) -> UpdateStats:
        """One PPO update on a freshly collected ``[env, time]`` batch."""
        if batch.ndim != 2:
            raise ValueError(f"expected an [env, time] batch, got batch size {tuple(batch.batch_size)}")
        batch = batch.to(self.device)
        self.compute_advantages(batch)
        items = batch if self.recurrent else batch.reshape(-1)
        self.buffer.empty()
        self.buffer.extend(items)
        sums: dict[str, float] = {}
        steps = 0
        for _ in range(self.config.epochs):
            for _ in range(self.config.minibatches):
                minibatch = self.buffer.sample()
                with set_recurrent_mode(self.recurrent):
                    losses = self.loss(minibatch)
                total = losses["loss_objective"] + losses["loss_critic"]
                if "loss_entropy" in losses.keys():
                    total = total + losses["loss_entropy"]
                self.optimizer.zero_grad(set_to_none=True)
                total.backward()
                grad_norm = torch.nn.utils.clip_grad_norm_(self.loss.parameters(), self.config.max_grad_norm)
                self.optimizer.step()
                steps += 1
                for name, key in (
                    ("loss_policy", "loss_objective"),
                    ("loss_value", "loss_critic"),
                    ("loss_entropy", "loss_entropy"),
                    ("entropy", "entropy"),
                    ("kl_approx", "kl_approx"),
                    ("clip_fraction", "clip_fraction"),
                ):
                    if key in losses.keys():
                        sums[name] = sums.get(name, 0.0) + float(losses[key].detach().mean())
                sums["grad_norm"] = sums.get("grad_norm", 0.0) + float(grad_norm)
        means = {name: sums.get(name, 0.0) / steps for name in UpdateStats.__dataclass_fields__}
        return UpdateStats(**means)

    # ------------------------------------------------------------------ checkpoint
    def state_dict(self) -> dict[str, Any]:
        return {"optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.optimizer.load_state_dict(state["optimizer"])
