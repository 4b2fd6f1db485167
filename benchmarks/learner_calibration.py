"""Frames to a mean training return of 0.7 and 0.9 on fixed MultiRoom tasks: the reference learner
against minimal PPO loops with the same hyperparameters, side by side.

The instrument check before any curriculum comparison: on a fixed task (a fresh level per
episode) a learner that cannot reach the success threshold in reasonable frames makes every
teacher look bad. Learners:

* ``reference`` — :class:`agents_torchrl.trainer.Trainer` with the ``multiroom`` preset (Table 2),
  target evaluation off, so only training frames count.
* ``minimal-mlp`` — a single-file PPO (below): MLP 64-64 (Tanh) on image/10 and a one-hot
  direction, separate actor and critic.
* ``minimal-conv`` — the same loop with the reference learner's network minus its LSTM (DCD's
  encoder feeding both 32-unit heads): the feed-forward twin of ``minimal-lstm``.
* ``minimal-conv-separate`` / ``minimal-mlp-shared`` — the shared-trunk question from both sides:
  ``minimal-conv`` with an encoder each for actor and critic, ``minimal-mlp`` with one trunk.
* ``minimal-lstm`` — the same loop with the reference learner's network (DCD's encoder,
  LSTM(256), 32-unit heads) and ``--bptt``-step truncated backpropagation.
* ``minimal-lstm-separate`` — the same, but actor and critic each with their own encoder and
  LSTM (the reference and DCD share them).

All use Table 2's MultiRoom settings unless overridden: 32 envs × 256 steps, lr 1e-4, 5 epochs,
1 minibatch, γ 0.995, λ 0.95, clip 0.2 (value clipping too), no entropy bonus, grad norm 0.5,
advantage normalization. The training return of an update is the mean return of the episodes
that ended in its rollout; a learner "reaches" a level the first update that mean is at or above it.

Usage::

    python benchmarks/learner_calibration.py --rooms 1 --seeds 0 1 2 --learners reference minimal-mlp
    python benchmarks/learner_calibration.py --rooms 2 --max-frames 2e6 --set reference:ppo.sequence_length=256

Prints one row per (learner, rooms, seed) as it finishes and a summary table (median frames to
0.7 and 0.9, how many seeds got there within ``--max-frames``). ``--csv`` also writes every
update's training return.
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import curriculum_envs  # noqa: F401  (registers the ids)
from agents_torchrl.config import TrainConfig, merge, parse_override
from agents_torchrl.envs import FixedTask
from agents_torchrl.models import MULTIROOM_HIDDEN, MultiRoomEncoder
from agents_torchrl.trainer import Trainer

ENV_ID = "ParametricMultiRoom-v0"
LEVELS = (0.7, 0.9)


@dataclass
class Settings:
    """Table 2's MultiRoom PPO settings (the ``multiroom`` preset)."""

    envs: int = 32
    rollout: int = 256
    lr: float = 1e-4
    epochs: int = 5
    minibatches: int = 1
    gamma: float = 0.995
    lam: float = 0.95
    clip: float = 0.2
    entropy: float = 0.0
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    bptt: int = 32


@dataclass
class Curve:
    """Training return after every update."""

    frames: list[int] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)
    lengths: list[float] = field(default_factory=list)
    kls: list[float] = field(default_factory=list)  # KL(π_old ‖ π_new) on the batch after each update (minimal loops)
    seconds: float = 0.0

    label: str = ""
    report_every: int = 0

    def add(self, frames: int, mean_return: float, mean_length: float) -> None:
        self.frames.append(frames)
        self.returns.append(mean_return)
        self.lengths.append(mean_length)
        if self.report_every and len(self.frames) % self.report_every == 0:
            kl = f", policy KL per update {self.kls[-1]:.1e}" if self.kls else ""
            print(
                f"  {self.label}: {frames / 1e6:.2f} M frames, training return {mean_return:.3f}, "
                f"episode length {mean_length:.1f}{kl}",
                file=sys.stderr,
                flush=True,
            )

    def frames_to(self, level: float) -> int | None:
        for frames, value in zip(self.frames, self.returns):
            if value >= level:
                return frames
        return None

    def reached(self, level: float) -> bool:
        return self.frames_to(level) is not None


# ------------------------------------------------------------------------------ minimal PPO
class MlpAgent(nn.Module):
    """Separate Tanh MLPs 64-64 on the flattened image/10 and a one-hot direction."""

    recurrent = False

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__()
        inputs = 7 * 7 * 3 + 4

        def mlp(out: int, gain: float) -> nn.Sequential:
            layers = [nn.Linear(inputs, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, out)]
            for layer in layers:
                if isinstance(layer, nn.Linear):
                    nn.init.orthogonal_(layer.weight, np.sqrt(2) if layer is not layers[-1] else gain)
                    nn.init.zeros_(layer.bias)
            return nn.Sequential(*layers)

        self.actor, self.critic = mlp(num_actions, 0.01), mlp(1, 1.0)

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        x = torch.cat([image.flatten(-3).float() / 10.0, nn.functional.one_hot(direction.long(), 4).float()], -1)
        return self.actor(x), self.critic(x).squeeze(-1), state

    def initial_state(self, batch: int) -> Any:
        return None


class OneHotEncoder(nn.Module):
    """DCD's encoder on a one-hot image: each cell's object (11), colour (6) and state (3) indices as
    20 binary channels instead of the three indices / 10, then the same conv 3×3 → 16, ReLU, and
    direction Linear(4 → 5)."""

    SIZES = (11, 6, 3)

    def __init__(self) -> None:
        super().__init__()
        self.conv = nn.Conv2d(sum(self.SIZES), 16, kernel_size=3)
        nn.init.xavier_uniform_(self.conv.weight), nn.init.zeros_(self.conv.bias)
        self.direction_fc = nn.Linear(4, 5)
        self.out_features = 16 * 5 * 5 + 5

    def forward(self, image: torch.Tensor, direction: torch.Tensor) -> torch.Tensor:
        batch = image.shape[:-3]
        x = image.reshape(-1, 7, 7, 3).long()
        planes = torch.cat([nn.functional.one_hot(x[..., i].clamp(0, n - 1), n) for i, n in enumerate(self.SIZES)], -1)
        x = nn.functional.relu(self.conv(planes.float().permute(0, 3, 1, 2)).flatten(1))
        d = self.direction_fc(nn.functional.one_hot(direction.reshape(-1).long(), 4).float())
        return torch.cat([x, d], -1).reshape(*batch, self.out_features)


class MlpEncoder(nn.Module):
    """:class:`MlpAgent`'s input (flattened image/10 ‖ one-hot direction) through Tanh 64-64."""

    out_features = 64

    def __init__(self) -> None:
        super().__init__()
        self.layers = nn.Sequential(nn.Linear(7 * 7 * 3 + 4, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh())
        for layer in (self.layers[0], self.layers[2]):
            nn.init.orthogonal_(layer.weight, np.sqrt(2)), nn.init.zeros_(layer.bias)

    def forward(self, image: torch.Tensor, direction: torch.Tensor) -> torch.Tensor:
        x = torch.cat([image.flatten(-3).float() / 10.0, nn.functional.one_hot(direction.long(), 4).float()], -1)
        return self.layers(x)


class ConvAgent(nn.Module):
    """The reference learner's network without its LSTM: DCD's encoder feeding both 32-unit heads."""

    recurrent = False

    encoder_cls: type[nn.Module] = MultiRoomEncoder

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__()
        self.encoder = self.encoder_cls()
        self.actor, self.critic = _heads(self.encoder.out_features, num_actions)

    def initial_state(self, batch: int) -> Any:
        return None

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        features = self.encoder(image, direction)
        return self.actor(features), self.critic(features).squeeze(-1), state


class SeparateConvAgent(nn.Module):
    """:class:`ConvAgent` with an encoder of its own for the actor and for the critic (no shared trunk)."""

    recurrent = False

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__()
        self.actor_net, self.critic_net = ConvAgent(num_actions), ConvAgent(num_actions)

    def initial_state(self, batch: int) -> Any:
        return None

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        return (
            self.actor_net(image, direction, starts, state)[0],
            self.critic_net(image, direction, starts, state)[1],
            state,
        )


class SharedMlpAgent(nn.Module):
    """:class:`MlpAgent`'s input and 64-64 Tanh layers as one trunk shared by a linear actor and critic."""

    recurrent = False

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__()
        self.trunk = nn.Sequential(nn.Linear(7 * 7 * 3 + 4, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh())
        self.actor, self.critic = nn.Linear(64, num_actions), nn.Linear(64, 1)
        for layer, gain in (
            (self.trunk[0], np.sqrt(2)),
            (self.trunk[2], np.sqrt(2)),
            (self.actor, 0.01),
            (self.critic, 1.0),
        ):
            nn.init.orthogonal_(layer.weight, gain), nn.init.zeros_(layer.bias)

    def initial_state(self, batch: int) -> Any:
        return None

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        x = torch.cat([image.flatten(-3).float() / 10.0, nn.functional.one_hot(direction.long(), 4).float()], -1)
        features = self.trunk(x)
        return self.actor(features), self.critic(features).squeeze(-1), state


class OneHotConvAgent(ConvAgent):
    """:class:`ConvAgent` on :class:`OneHotEncoder`."""

    encoder_cls = OneHotEncoder


def _heads(width: int, num_actions: int) -> tuple[nn.Sequential, nn.Sequential]:
    """DCD's actor and critic heads (Linear → 32 Tanh → out) with DCD's initialization: orthogonal
    √2 hidden layer, gain 0.01 (actor) / 1 (critic) output layer, zero biases."""
    heads = []
    for out, gain in ((num_actions, 0.01), (1, 1.0)):
        head = nn.Sequential(nn.Linear(width, 32), nn.Tanh(), nn.Linear(32, out))
        nn.init.orthogonal_(head[0].weight, np.sqrt(2)), nn.init.zeros_(head[0].bias)
        nn.init.orthogonal_(head[2].weight, gain), nn.init.zeros_(head[2].bias)
        heads.append(head)
    return heads[0], heads[1]


class LstmAgent(nn.Module):
    """The reference learner's layers (DCD's encoder, LSTM(256), 32-unit Tanh heads) in one module."""

    recurrent = True

    encoder_cls: type[nn.Module] = MultiRoomEncoder

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__()
        self.encoder = self.encoder_cls()
        self.lstm = nn.LSTM(self.encoder.out_features, MULTIROOM_HIDDEN, batch_first=True)
        self.actor, self.critic = _heads(MULTIROOM_HIDDEN, num_actions)
        # DCD's initialization, as the reference learner's (MultiRoomEncoder inits its conv)
        for name, param in self.lstm.named_parameters():
            nn.init.zeros_(param) if "bias" in name else nn.init.orthogonal_(param)

    def initial_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        return torch.zeros(1, batch, MULTIROOM_HIDDEN), torch.zeros(1, batch, MULTIROOM_HIDDEN)

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        """``image [B, T, 7, 7, 3]``; the state is zeroed where ``starts [B, T]`` marks an episode start."""
        x = self.encoder(image, direction)
        h, c = state
        outputs = []
        for t in range(x.shape[1]):
            keep = (~starts[:, t]).float().view(1, -1, 1)
            y, (h, c) = self.lstm(x[:, t : t + 1], (h * keep, c * keep))
            outputs.append(y)
        features = torch.cat(outputs, 1)
        return self.actor(features), self.critic(features).squeeze(-1), (h, c)


class OneHotLstmAgent(LstmAgent):
    """:class:`LstmAgent` on :class:`OneHotEncoder`."""

    encoder_cls = OneHotEncoder


class MlpLstmAgent(LstmAgent):
    """:class:`LstmAgent` on :class:`MlpEncoder` (the feed-forward loop's layers, then the LSTM)."""

    encoder_cls = MlpEncoder


class SkipLstmAgent(LstmAgent):
    """:class:`LstmAgent` whose heads read the encoder's features beside the LSTM's output
    (``[x ‖ h]``), so what the encoder learns reaches the policy without passing the LSTM."""

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__(num_actions)
        self.actor, self.critic = _heads(self.encoder.out_features + MULTIROOM_HIDDEN, num_actions)

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        x = self.encoder(image, direction)
        h, c = state
        outputs = []
        for t in range(x.shape[1]):
            keep = (~starts[:, t]).float().view(1, -1, 1)
            y, (h, c) = self.lstm(x[:, t : t + 1], (h * keep, c * keep))
            outputs.append(y)
        features = torch.cat([x, torch.cat(outputs, 1)], -1)
        return self.actor(features), self.critic(features).squeeze(-1), (h, c)


class MlpSkipLstmAgent(SkipLstmAgent):
    """:class:`SkipLstmAgent` on :class:`MlpEncoder`."""

    encoder_cls = MlpEncoder


class SeparateLstmAgent(nn.Module):
    """Actor and critic each with their own encoder and LSTM(256) (the reference shares them, as DCD)."""

    recurrent = True

    def __init__(self, num_actions: int = 7) -> None:
        super().__init__()
        self.actor_net, self.critic_net = LstmAgent(num_actions), LstmAgent(num_actions)

    def initial_state(self, batch: int) -> tuple[torch.Tensor, torch.Tensor]:
        h, c = self.actor_net.initial_state(batch)
        return torch.cat([h, h], -1), torch.cat([c, c], -1)

    def forward(self, image: torch.Tensor, direction: torch.Tensor, starts: torch.Tensor, state: Any):
        h, c = state
        actor_state = (h[..., :MULTIROOM_HIDDEN], c[..., :MULTIROOM_HIDDEN])
        critic_state = (h[..., MULTIROOM_HIDDEN:], c[..., MULTIROOM_HIDDEN:])
        logits, _, (ha, ca) = self.actor_net(image, direction, starts, actor_state)
        _, value, (hc, cc) = self.critic_net(image, direction, starts, critic_state)
        return logits, value, (torch.cat([ha, hc], -1), torch.cat([ca, cc], -1))


def _fixed_task_envs(rooms: int, envs: int, seed: int) -> gym.vector.VectorEnv:
    def make() -> gym.Env:
        return FixedTask(gym.make(ENV_ID), [float(rooms)])

    vec = gym.vector.SyncVectorEnv([make] * envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    vec.reset(seed=seed)
    return vec


def minimal_ppo(
    agent_cls: type[nn.Module], rooms: int, seed: int, max_frames: int, s: Settings, stop_at: float
) -> Curve:
    """Train a minimal PPO loop on a fixed task until the training return reaches ``stop_at``."""
    torch.manual_seed(seed)
    vec = _fixed_task_envs(rooms, s.envs, seed)
    agent = agent_cls()
    optimizer = torch.optim.Adam(agent.parameters(), lr=s.lr, eps=1e-5)
    obs, _ = vec.reset(seed=seed)
    start = np.ones(s.envs, dtype=bool)
    state = agent.initial_state(s.envs)
    episode_return, episode_length = np.zeros(s.envs), np.zeros(s.envs, dtype=int)
    curve, frames, began = Curve(label=f"{agent_cls.__name__} seed {seed}", report_every=5), 0, time.perf_counter()
    while frames < max_frames:
        buf: dict[str, list[torch.Tensor]] = {
            k: [] for k in ("image", "direction", "start", "action", "logp", "value", "reward", "done", "bootstrap")
        }
        state0 = state
        finished_returns, finished_lengths = [], []
        with torch.no_grad():
            for _ in range(s.rollout):
                image, direction = torch.as_tensor(obs["image"]), torch.as_tensor(obs["direction"])
                starts = torch.as_tensor(start)
                logits, value, state = agent(image[:, None], direction[:, None], starts[:, None], state)
                dist = torch.distributions.Categorical(logits=logits[:, 0])
                action = dist.sample()
                obs, reward, term, trunc, info = vec.step(action.numpy())
                done = np.logical_or(term, trunc)
                # a truncated episode bootstraps from the value of its last observation
                bootstrap = torch.zeros(s.envs)
                if trunc.any():
                    final = info["final_obs"]
                    idx = np.flatnonzero(trunc)
                    fimg = torch.as_tensor(np.stack([final[i]["image"] for i in idx]))[:, None]
                    fdir = torch.as_tensor(np.stack([final[i]["direction"] for i in idx]))[:, None]
                    fstate = None if state is None else tuple(x[:, idx] for x in state)
                    _, fval, _ = agent(fimg, fdir, torch.zeros(len(idx), 1, dtype=torch.bool), fstate)
                    bootstrap[idx] = fval[:, 0]
                for key, val in (
                    ("image", image),
                    ("direction", direction),
                    ("start", starts),
                    ("action", action),
                    ("logp", dist.log_prob(action)),
                    ("value", value[:, 0]),
                    ("reward", torch.as_tensor(reward, dtype=torch.float32)),
                    ("done", torch.as_tensor(done)),
                    ("bootstrap", bootstrap * torch.as_tensor(trunc, dtype=torch.float32)),
                ):
                    buf[key].append(val)
                episode_return += reward
                episode_length += 1
                for i in np.flatnonzero(done):
                    finished_returns.append(episode_return[i])
                    finished_lengths.append(episode_length[i])
                episode_return[done], episode_length[done] = 0.0, 0
                start = done
            _, last_value, _ = agent(
                torch.as_tensor(obs["image"])[:, None],
                torch.as_tensor(obs["direction"])[:, None],
                torch.as_tensor(start)[:, None],
                state,
            )
        data = {k: torch.stack(v, 1) for k, v in buf.items()}  # [envs, rollout]
        advantages = torch.zeros(s.envs, s.rollout)
        gae, next_value = torch.zeros(s.envs), last_value[:, 0]
        for t in reversed(range(s.rollout)):
            live = 1.0 - data["done"][:, t].float()
            delta = data["reward"][:, t] + s.gamma * (next_value * live + data["bootstrap"][:, t]) - data["value"][:, t]
            gae = delta + s.gamma * s.lam * live * gae
            advantages[:, t], next_value = gae, data["value"][:, t]
        returns = advantages + data["value"]
        # training items: sequences of `bptt` steps (recurrent) or single transitions
        length = s.bptt if agent.recurrent else 1
        seq_states = None
        if agent.recurrent:
            with torch.no_grad():
                hs, cs, st = [], [], state0
                for begin in range(0, s.rollout, length):
                    hs.append(st[0]), cs.append(st[1])
                    _, _, st = agent(
                        data["image"][:, begin : begin + length],
                        data["direction"][:, begin : begin + length],
                        data["start"][:, begin : begin + length],
                        st,
                    )
            width = hs[0].shape[-1]
            seq_states = (torch.stack(hs, 2).reshape(1, -1, width), torch.stack(cs, 2).reshape(1, -1, width))

        def items(x: torch.Tensor) -> torch.Tensor:
            return x.reshape(s.envs, s.rollout // length, length, *x.shape[2:]).reshape(-1, length, *x.shape[2:])

        flat = {k: items(v) for k, v in data.items()}
        flat_adv, flat_ret = items(advantages), items(returns)
        count = flat_adv.shape[0]
        for _ in range(s.epochs):
            order = torch.randperm(count)
            for chunk in order.chunk(s.minibatches):
                st = None if seq_states is None else (seq_states[0][:, chunk], seq_states[1][:, chunk])
                logits, value, _ = agent(flat["image"][chunk], flat["direction"][chunk], flat["start"][chunk], st)
                dist = torch.distributions.Categorical(logits=logits)
                ratio = (dist.log_prob(flat["action"][chunk]) - flat["logp"][chunk]).exp()
                adv = flat_adv[chunk]
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
                policy_loss = -torch.min(ratio * adv, ratio.clamp(1 - s.clip, 1 + s.clip) * adv).mean()
                old = flat["value"][chunk]
                clipped = old + (value - old).clamp(-s.clip, s.clip)
                value_loss = torch.max((value - flat_ret[chunk]) ** 2, (clipped - flat_ret[chunk]) ** 2).mean()
                loss = policy_loss + s.value_coef * value_loss - s.entropy * dist.entropy().mean()
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), s.max_grad_norm)
                optimizer.step()
        with torch.no_grad():  # how far the update moved the policy on its own batch
            st = None if seq_states is None else seq_states
            logits, _, _ = agent(flat["image"], flat["direction"], flat["start"], st)
            log_ratio = torch.distributions.Categorical(logits=logits).log_prob(flat["action"]) - flat["logp"]
            curve.kls.append(float((log_ratio.exp() - 1 - log_ratio).mean()))
        frames += s.envs * s.rollout
        curve.add(
            frames,
            float(np.mean(finished_returns)) if finished_returns else 0.0,
            float(np.mean(finished_lengths)) if finished_lengths else float(s.rollout),
        )
        if curve.returns[-1] >= stop_at:
            break
    vec.close()
    curve.seconds = time.perf_counter() - began
    return curve


# ------------------------------------------------------------------------------ reference
class _StoppingTrainer(Trainer):
    """The reference Trainer, stopped once an update's training return reaches ``stop_at``."""

    stop_at = 0.9

    def _record(self, row: dict[str, Any], tasks: np.ndarray, described: dict[str, Any]) -> None:
        super()._record(row, tasks, described)
        # mean episode length ≈ frames of the rollout / episodes that ended in it
        episodes = max(1, int(row["train_episodes"]))
        self.curve.add(
            int(row["frames"]), float(np.nan_to_num(row["train_return"])), self.ppo.frames_per_batch / episodes
        )

    def _done(self) -> bool:
        return super()._done() or (bool(self.curve.returns) and self.curve.returns[-1] >= self.stop_at)


def reference(
    rooms: int, seed: int, max_frames: int, s: Settings, stop_at: float, overrides: Sequence[str] = ()
) -> Curve:
    """Train agents_torchrl's Trainer on the fixed task (target evaluation off)."""
    with tempfile.TemporaryDirectory() as out:
        data: dict[str, Any] = {
            "env": "CurriculumMultiRoom-v0",
            "seed": seed,
            "frames": max_frames,
            "out": out,
            "fixed_task": [float(rooms)],
            "eval_every": 10**9,
            "checkpoint_every": 10**9,
            "progress": False,
            "logger": "none",
            "ppo": {
                "num_envs": s.envs,
                "rollout_length": s.rollout,
                "lr": s.lr,
                "epochs": s.epochs,
                "minibatches": s.minibatches,
                "gamma": s.gamma,
                "gae_lambda": s.lam,
                "clip_epsilon": s.clip,
                "entropy_coef": s.entropy,
                "sequence_length": s.bptt,
            },
        }
        for override in overrides:
            data = merge(data, parse_override(override))
        trainer = _StoppingTrainer(TrainConfig.from_dict(data))
        trainer.curve, trainer.stop_at = Curve(label=f"reference seed {seed}", report_every=5), stop_at
        began = time.perf_counter()
        try:
            trainer.run()
        finally:
            trainer.close()
        trainer.curve.seconds = time.perf_counter() - began
        return trainer.curve


MINIMAL_AGENTS: dict[str, type[nn.Module]] = {
    "minimal-mlp": MlpAgent,
    "minimal-mlp-shared": SharedMlpAgent,
    "minimal-conv": ConvAgent,
    "minimal-conv-separate": SeparateConvAgent,
    "minimal-conv-onehot": OneHotConvAgent,
    "minimal-lstm": LstmAgent,
    "minimal-lstm-separate": SeparateLstmAgent,
    "minimal-lstm-onehot": OneHotLstmAgent,
    "minimal-lstm-mlp": MlpLstmAgent,
    "minimal-lstm-skip": SkipLstmAgent,
    "minimal-lstm-mlp-skip": MlpSkipLstmAgent,
}
"""The minimal loop's networks by learner name."""


def _minimal(agent_cls: type[nn.Module]) -> Callable[..., Curve]:
    def learner(
        rooms: int, seed: int, max_frames: int, s: Settings, stop_at: float, overrides: Sequence[str] = ()
    ) -> Curve:
        return minimal_ppo(agent_cls, rooms, seed, max_frames, s, stop_at)

    return learner


LEARNERS: dict[str, Callable[..., Curve]] = {
    "reference": reference,
    **{name: _minimal(cls) for name, cls in MINIMAL_AGENTS.items()},
}


def _fmt_frames(values: list[int | None], seeds: int) -> str:
    got = [v for v in values if v is not None]
    if not got:
        return f"— (0/{seeds})"
    return f"{statistics.median(got) / 1e6:.2f} M ({len(got)}/{seeds})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learners", nargs="+", default=["reference", "minimal-mlp"], choices=sorted(LEARNERS))
    parser.add_argument("--rooms", nargs="+", type=int, default=[1])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--max-frames", type=float, default=1e6)
    parser.add_argument("--stop-at", type=float, default=0.9, help="stop a run once its training return reaches this")
    parser.add_argument("--bptt", type=int, default=32, help="truncated-BPTT length of the LSTM learners")
    parser.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="LEARNER:KEY=VALUE",
        help="a setting of one learner: minimal:lr=3e-4 (a Settings field) or "
        "reference:ppo.lr=3e-4 (a TrainConfig override)",
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--csv", default=None, help="write every update's training return here")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    base = Settings(bptt=args.bptt)
    rows: list[dict[str, Any]] = []
    summary: dict[tuple[str, int], list[Curve]] = {}
    for rooms in args.rooms:
        for learner in args.learners:
            settings, overrides = Settings(**vars(base)), []
            for item in args.set:
                who, _, setting = item.partition(":")
                if not learner.startswith(who):
                    continue
                if who == "reference":
                    overrides.append(setting)
                else:
                    key, _, value = setting.partition("=")
                    setattr(settings, key, type(getattr(settings, key))(float(value)))
            for seed in args.seeds:
                curve = LEARNERS[learner](rooms, seed, int(args.max_frames), settings, args.stop_at, overrides)
                summary.setdefault((learner, rooms), []).append(curve)
                reach = {level: curve.frames_to(level) for level in LEVELS}
                print(
                    f"{learner:13s} rooms={rooms} seed={seed}: "
                    + ", ".join(f"→{level}: {'—' if f is None else f'{f / 1e6:.2f} M'}" for level, f in reach.items())
                    + f"; last return {curve.returns[-1]:.3f}; {len(curve.frames)} updates in {curve.seconds:.0f} s",
                    flush=True,
                )
                rows += [
                    {"learner": learner, "rooms": rooms, "seed": seed, "frames": f, "train_return": r}
                    for f, r in zip(curve.frames, curve.returns)
                ]
    print()
    print("| learner | rooms | frames to 0.7 (median, seeds there) | frames to 0.9 | s per update |")
    print("|---|---|---|---|---|")
    for (learner, rooms), curves in summary.items():
        per_update = sum(c.seconds for c in curves) / max(1, sum(len(c.frames) for c in curves))
        cells = [_fmt_frames([c.frames_to(level) for c in curves], len(curves)) for level in LEVELS]
        print(f"| {learner} | {rooms} | {cells[0]} | {cells[1]} | {per_update:.1f} |")
    if args.csv:
        with open(args.csv, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=["learner", "rooms", "seed", "frames", "train_return"])
            writer.writeheader()
            writer.writerows(rows)


if __name__ == "__main__":
    main()
