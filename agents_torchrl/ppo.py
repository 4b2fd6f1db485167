"""One PPO update from a collected batch, assembled from TorchRL's parts.

* :class:`PPOUpdater` — GAE (:class:`~torchrl.objectives.value.GAE`, its recurrent variant for
  an LSTM agent) → :class:`~torchrl.objectives.ClipPPOLoss` → Adam with gradient clipping,
  minibatches drawn by a :class:`~torchrl.data.ReplayBuffer` without replacement.
* :class:`ReturnNormalizer` — Table 2's "return normalization": rewards divided by the running
  standard deviation of the discounted return (as gym's ``NormalizeReward``), applied to the
  batch before GAE so the logged returns stay raw.
* :func:`discounted_return_scale` — the pure function behind it.
* :func:`standardize`, :func:`masked_mean` — advantage normalization and loss reduction over the
  steps that may carry gradient (pure functions).

Gradient masking (PLR⊥: "gradient updates only occur on replayed levels"): a batch may carry a
boolean ``gradient_mask`` entry (``[env, time]``). Where it is False a step changes no parameter:
the policy loss, the entropy bonus and the value loss are means over the masked-in steps only,
and advantages are normalized over those steps (an actor and critic that share an encoder and an
LSTM would otherwise still learn from new levels through the critic). A batch whose mask is False
everywhere makes no optimizer step at all, so parameters and Adam's state stay as they were (the
reference code discards the step of an exploration rollout). Without the entry every step counts
(the ordinary PPO update). The loss is TorchRL's :class:`ClipPPOLoss` with ``reduction="none"``;
only the reduction is done here.

A recurrent agent: GAE runs on the whole ``[env, time]`` rows, then each row is cut into
sequences of ``sequence_length`` steps (see :class:`~agents_torchrl.presets.PPOConfig`); the
buffer stores sequences and the loss runs inside ``set_recurrent_mode(True)`` so the LSTM
replays each from the hidden state recorded at its first step and restarts at every
``is_init`` (episode start). A feed-forward
agent's batch is flattened and shuffled transition by transition.
"""

from __future__ import annotations

import agents_torchrl.torch_stack  # noqa: F401  (first: names the torchrl extra if it is missing)

import contextlib
import logging
import math
from collections.abc import Iterator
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

__all__ = [
    "GRADIENT_MASK_KEY",
    "PPOUpdater",
    "ReturnNormalizer",
    "UpdateStats",
    "discounted_return_scale",
    "masked_mean",
    "quiet_storage_info",
    "standardize",
    "value_loss_weight",
]

GRADIENT_MASK_KEY = "gradient_mask"
"""Batch entry (bool, ``[env, time]``): False where a step must give no policy gradient."""


def _below_warning(record: logging.LogRecord) -> bool:
    return record.levelno >= logging.WARNING


@contextlib.contextmanager
def quiet_storage_info() -> Iterator[None]:
    """Drop TorchRL's INFO / DEBUG log records while the block runs; warnings and errors pass.

    The first ``extend`` of a :class:`~torchrl.data.LazyTensorStorage` logs a coloured
    ``[torchrl][INFO] Initialized LazyTensorStorage with torch.Size([32, 32]) shape`` line to
    stdout, which lands in the middle of the trainer's progress bar and of the README's example
    output. A filter on TorchRL's logger for the duration of the block (not a level change that
    would outlive it, nor anything that touches the user's own buffers elsewhere) silences it.
    """
    torchrl_logger = logging.getLogger("torchrl")
    torchrl_logger.addFilter(_below_warning)
    try:
        yield
    finally:
        torchrl_logger.removeFilter(_below_warning)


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
    gradient_fraction: float = 1.0
    """Fraction of the batch's steps that carried gradient (1 without a gradient mask)."""
    gradient_steps: int = 0
    """Optimizer steps taken (0 when the gradient mask is False everywhere: no update)."""

    def to_dict(self) -> dict[str, float]:
        """The statistics as a plain dict (one row of ``metrics.csv``)."""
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


def standardize(values: torch.Tensor, mask: torch.Tensor | None = None, eps: float = 1e-6) -> torch.Tensor:
    """(x − mean) / std with mean and (unbiased) std over the entries where ``mask`` is True.

    Without a mask this is TorchRL's advantage normalization. Entries outside the mask are
    rescaled with the same statistics (they carry no gradient anyway). Fewer than two selected
    entries: only centred (std 1).
    """
    if mask is None:
        return (values - values.mean()) / values.std().clamp_min(eps)
    mask = mask.reshape(values.shape).to(torch.bool)
    selected = values[mask]
    if selected.numel() == 0:
        return values
    mean = selected.mean()
    std = selected.std().clamp_min(eps) if selected.numel() > 1 else values.new_ones(())
    return (values - mean) / std


def masked_mean(values: torch.Tensor, mask: torch.Tensor | None = None) -> torch.Tensor:
    """Mean of ``values`` over the entries where ``mask`` is True (0 when none is); plain mean without a mask.

    Masked-out entries are selected away, not multiplied by 0, so a non-finite value there cannot leak.
    """
    if mask is None:
        return values.mean()
    mask = mask.reshape(values.shape).to(torch.bool)
    return torch.where(mask, values, torch.zeros_like(values)).sum() / mask.sum().clamp_min(1)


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
        """Standard deviation of the discounted returns seen so far (1 before two samples)."""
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
        """The normalizer's running statistics, JSON-safe, for checkpoints."""
        return {"running": self.running.tolist(), "count": self.count, "mean": self.mean, "m2": self.m2}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` saved."""
        self.running = torch.tensor(state["running"], dtype=torch.float64)
        self.count, self.mean, self.m2 = int(state["count"]), float(state["mean"]), float(state["m2"])


def value_loss_weight(config: PPOConfig) -> float:
    """The factor TorchRL's critic loss is scaled by so that ``value_coef`` means what PPO papers mean.

    PPO's value loss (Schulman et al.'s baselines, DCD's ``algos/ppo.py``, CleanRL) is
    ``value_coef · ½·max((V − R)², (V_clip − R)²)``; TorchRL's ``"l2"`` distance is the squared
    error without the ½. Table 2's value-loss coefficient 0.5 is therefore passed as 0.25 for
    ``"l2"``; the L1 and smooth-L1 losses carry no such factor.
    """
    return config.value_coef * (0.5 if config.value_loss == "l2" else 1.0)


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
            # the shared trunk runs once: the critic head reads the actor's fresh features
            critic_network=agent.loss_value if agent.loss_value is not None else agent.value,
            clip_epsilon=config.clip_epsilon,
            entropy_bonus=True,  # with coefficient 0 it is only logged
            entropy_coeff=config.entropy_coef,
            critic_coeff=value_loss_weight(config),
            loss_critic_type=config.value_loss,
            normalize_advantage=False,  # done in update(), over the steps that carry gradient
            clip_value=config.clip_value_loss,
            reduction="none",  # per-step losses: update() reduces them (gradient masking)
        )
        self.loss.loss_mask_key = None
        if self.recurrent:
            self.gae = GAE.for_recurrent(
                gamma=config.gamma, lmbda=config.gae_lambda, value_network=agent.value, average_gae=False
            )
        else:
            self.gae = GAE(gamma=config.gamma, lmbda=config.gae_lambda, value_network=agent.value, average_gae=False)
        # GAE over values recorded during collection (Agent.acting_policy): no critic replay.
        self.gae_recorded = GAE(gamma=config.gamma, lmbda=config.gae_lambda, value_network=None, average_gae=False)
        self.optimizer = torch.optim.Adam(self.loss.parameters(), lr=config.lr, eps=config.adam_eps)
        # Items are sequences [sequence_length] for a recurrent agent, single transitions otherwise.
        items = config.num_sequences if self.recurrent else config.frames_per_batch
        self.buffer = ReplayBuffer(
            storage=LazyTensorStorage(items, device=self.device),
            sampler=SamplerWithoutReplacement(drop_last=False),
            batch_size=items // config.minibatches,
        )
        self.normalizer = ReturnNormalizer(config.num_envs, config.gamma) if config.normalize_returns else None

    def parameters(self):
        """The parameters the optimizer trains (actor and critic, through the loss module)."""
        return self.loss.parameters()

    def prepare(self, batch: TensorDictBase) -> TensorDictBase:
        """Move an ``[env, time]`` batch to the device and compute its advantages (GAE).

        :meth:`update` calls it when the batch has no ``advantage`` yet; a trainer that needs
        the advantages first (for per-episode scores) calls it itself, then :meth:`update`.
        """
        if batch.ndim != 2:
            raise ValueError(f"expected an [env, time] batch, got batch size {tuple(batch.batch_size)}")
        batch = batch.to(self.device)
        self.compute_advantages(batch)
        return batch

    @torch.no_grad()
    def compute_advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """GAE over an ``[env, time]`` batch (writes ``advantage``, ``value_target``, ``state_value``).

        A batch collected with :meth:`~agents_torchrl.models.Agent.acting_policy` carries the
        critic's ``state_value`` of every step; the value of each next observation is then the
        next step's recorded value, and only the observations no later step saw (each row's last
        one and the last observation of every finished episode) are evaluated here. Otherwise the
        critic is replayed over the whole batch and its next observations.
        """
        if self.normalizer is not None:
            self.normalizer(batch)
        if "state_value" in batch.keys():
            batch.set(("next", "state_value"), self.next_values(batch))
            self.gae_recorded(batch)
            return batch
        with set_recurrent_mode(self.recurrent):
            self.gae(batch)
        return batch

    def next_values(self, batch: TensorDictBase) -> torch.Tensor:
        """V of every step's next observation, from the recorded values where the next step is its successor."""
        values = batch.get("state_value")
        done = batch.get(("next", "done")).squeeze(-1)
        following = torch.zeros_like(done)
        following[:, :-1] = ~done[:, :-1]  # the next observation is the next step's own observation
        next_values = torch.empty_like(values)
        next_values[:, :-1] = values[:, 1:]
        unseen = ~following
        if unseen.any():
            last = batch.get("next")[unseen]  # final observations, with the states after their step
            next_values[unseen] = self.agent.value(last.clone(False)).get("state_value")
        return next_values

    def split_items(self, batch: TensorDictBase) -> TensorDictBase:
        """The buffer's items: ``[sequences, sequence_length]`` (recurrent) or ``[transitions]``."""
        if not self.recurrent:
            return batch.reshape(-1)
        envs, steps = batch.batch_size
        length = self.config.sequence_length
        if steps % length:
            raise ValueError(f"rollout of {steps} steps is not a multiple of sequence_length={length}")
        return batch.reshape(envs, steps // length, length).reshape(-1, length)

    def minibatch_losses(self, minibatch: TensorDictBase) -> dict[str, torch.Tensor]:
        """TorchRL's per-step ClipPPOLoss on one minibatch, reduced over the steps that carry gradient.

        Returns ``loss_objective`` (policy), ``loss_critic``, ``loss_entropy`` and their sum
        ``loss_total`` (scalars with gradients), plus TorchRL's logged diagnostics. Steps where
        the minibatch's ``gradient_mask`` is False count in no mean.
        """
        mask = minibatch.get(GRADIENT_MASK_KEY, None)
        if self.config.normalize_advantage:
            minibatch = minibatch.clone(False)
            minibatch.set("advantage", standardize(minibatch.get("advantage"), mask))
        with set_recurrent_mode(self.recurrent):
            per_step = self.loss(minibatch)
        losses = {key: per_step.get(key) for key in per_step.keys() if isinstance(key, str)}
        losses["loss_objective"] = masked_mean(per_step.get("loss_objective"), mask)
        losses["loss_critic"] = masked_mean(per_step.get("loss_critic"), mask)
        losses["loss_total"] = losses["loss_objective"] + losses["loss_critic"]
        if "loss_entropy" in losses:
            losses["loss_entropy"] = masked_mean(per_step.get("loss_entropy"), mask)
            losses["loss_total"] = losses["loss_total"] + losses["loss_entropy"]
        return losses

    def update(self, batch: TensorDictBase) -> UpdateStats:
        """One PPO update on a freshly collected ``[env, time]`` batch (see :meth:`prepare`)."""
        if batch.ndim != 2:
            raise ValueError(f"expected an [env, time] batch, got batch size {tuple(batch.batch_size)}")
        if "advantage" not in batch.keys():
            batch = self.prepare(batch)
        gradient_fraction = 1.0
        if GRADIENT_MASK_KEY in batch.keys():
            gradient_fraction = float(batch.get(GRADIENT_MASK_KEY).float().mean())
            if gradient_fraction == 0.0:  # no step may change a parameter: no update at all
                nothing = {name: math.nan for name in UpdateStats.__dataclass_fields__}
                return UpdateStats(**{**nothing, "gradient_fraction": 0.0, "gradient_steps": 0})
        items = self.split_items(batch)
        self.buffer.empty()
        with quiet_storage_info():  # the storage is allocated (and says so at INFO) on the first extend
            self.buffer.extend(items)
        sums: dict[str, float] = {}
        steps = 0
        for _ in range(self.config.epochs):
            for _ in range(self.config.minibatches):
                minibatch = self.buffer.sample()
                mask = minibatch.get(GRADIENT_MASK_KEY, None)
                if mask is not None and not bool(mask.any()):
                    continue  # Adam's momentum would still move the parameters on a zero gradient
                losses = self.minibatch_losses(minibatch)
                total = losses["loss_total"]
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
                    if key in losses:
                        sums[name] = sums.get(name, 0.0) + float(losses[key].detach().mean())
                sums["grad_norm"] = sums.get("grad_norm", 0.0) + float(grad_norm)
        means = {name: sums.get(name, 0.0) / max(steps, 1) for name in UpdateStats.__dataclass_fields__}
        means["gradient_fraction"] = gradient_fraction
        means["gradient_steps"] = steps
        return UpdateStats(**means)

    # ------------------------------------------------------------------ checkpoint
    def state_dict(self) -> dict[str, Any]:
        """The optimizer's state, for checkpoints."""
        return {"optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore the optimizer's state."""
        self.optimizer.load_state_dict(state["optimizer"])
