"""Frames/s of the TorchRL reference learner against a minimal single-file PPO loop, side by side.

Both train the same network (agents_torchrl.models' MultiRoom agent: conv + direction
embedding + LSTM(256)) with the same env count, rollout length, epochs, minibatches and
32-step BPTT sequences, on the same env (``CurriculumMultiRoom-v0`` with domain randomization,
so the curriculum layer's cost is in both). What differs is only the machinery:

* ``trainer`` — agents_torchrl.trainer.Trainer: TorchRL's GymWrapper (autoreset DISABLED),
  Collector, GAE, ClipPPOLoss, replay buffer; target evaluation switched off (``eval_every``
  beyond the run) so only training frames are timed.
* ``minimal`` — this file: the Gymnasium vector env stepped directly (autoreset SAME_STEP),
  GAE and the clipped PPO loss written out in ~80 lines of torch.

Usage::

    python benchmarks/trainer_throughput.py                       # 16 envs × 128 steps, 3 updates
    python benchmarks/trainer_throughput.py --envs 32 --rollout 256 --updates 3   # Table 2 batch

It prints frames/s of each and the ratio trainer / minimal, twice: per wall-clock second and per
CPU second of this process (``time.process_time``; both sides step their envs in-process, so
this counts all their work). On a shared machine the CPU-time ratio is the stable one: other
processes slow the wall clock of whichever side happens to run while they are busy. Each side
runs a warm-up update that is not timed; ``--repeats`` alternates the two sides (trainer,
minimal, trainer, minimal, ...) and keeps each side's best round. Last, the trainer's whole
update (collection included) as a multiple of a bare-torch floor of its PPO epochs
(:func:`floor_seconds`), timed in the same run.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import curriculum_envs  # noqa: F401
from agents_torchrl.config import TrainConfig
from agents_torchrl.models import MULTIROOM_HIDDEN, MultiRoomEncoder
from agents_torchrl.trainer import Trainer

ENV_ID = "CurriculumMultiRoom-v0"


# ----------------------------------------------------------------------------- minimal PPO
class MinimalAgent(nn.Module):
    """The same layers as agents_torchrl's MultiRoom agent, in one module."""

    def __init__(self) -> None:
        super().__init__()
        self.encoder = MultiRoomEncoder()
        self.lstm = nn.LSTM(self.encoder.out_features, MULTIROOM_HIDDEN, batch_first=True)
        self.actor = nn.Sequential(nn.Linear(MULTIROOM_HIDDEN, 32), nn.Tanh(), nn.Linear(32, 7))
        self.critic = nn.Sequential(nn.Linear(MULTIROOM_HIDDEN, 32), nn.Tanh(), nn.Linear(32, 1))

    def forward(self, image, direction, starts, h, c):
        """image [B, T, 7, 7, 3], starts [B, T] (episode starts reset the state); h, c [1, B, H]."""
        x = self.encoder(image, direction)
        outputs = []
        for t in range(x.shape[1]):
            keep = (~starts[:, t]).float().view(1, -1, 1)
            y, (h, c) = self.lstm(x[:, t : t + 1], (h * keep, c * keep))
            outputs.append(y)
        features = torch.cat(outputs, 1)
        return self.actor(features), self.critic(features).squeeze(-1), h, c


def minimal_ppo(envs: int, rollout: int, updates: int, epochs: int, seq: int, seed: int) -> tuple[float, float]:
    """(frames per wall second, frames per CPU second) of the minimal loop."""
    torch.manual_seed(seed)
    vec = gym.make_vec(
        ENV_ID, num_envs=envs, teacher="dr", autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, seed=seed
    )
    agent = MinimalAgent()
    optimizer = torch.optim.Adam(agent.parameters(), lr=1e-4, eps=1e-5)
    gamma, lam, clip = 0.995, 0.95, 0.2
    obs, _ = vec.reset(seed=seed)
    start = np.ones(envs, dtype=bool)
    h = c = torch.zeros(1, envs, MULTIROOM_HIDDEN)
    frames, started, cpu_started = 0, 0.0, 0.0
    for update in range(updates + 1):  # update 0 is the warm-up
        if update == 1:
            started, cpu_started, frames = time.perf_counter(), time.process_time(), 0
        buf = {k: [] for k in ("image", "direction", "start", "action", "logp", "value", "reward", "done")}
        h0, c0 = h, c
        with torch.no_grad():
            for _ in range(rollout):
                image, direction = torch.as_tensor(obs["image"]), torch.as_tensor(obs["direction"])
                starts = torch.as_tensor(start)
                logits, value, h, c = agent(image[:, None], direction[:, None], starts[:, None], h, c)
                dist = torch.distributions.Categorical(logits=logits[:, 0])
                action = dist.sample()
                obs, reward, term, trunc, _ = vec.step(action.numpy())
                done = np.logical_or(term, trunc)
                for k, v in (
                    ("image", image),
                    ("direction", direction),
                    ("start", starts),
                    ("action", action),
                    ("logp", dist.log_prob(action)),
                    ("value", value[:, 0]),
                    ("reward", torch.as_tensor(reward, dtype=torch.float32)),
                    ("done", torch.as_tensor(done)),
                ):
                    buf[k].append(v)
                start = done
            _, last_value, _, _ = agent(
                torch.as_tensor(obs["image"])[:, None],
                torch.as_tensor(obs["direction"])[:, None],
                torch.as_tensor(start)[:, None],
                h,
                c,
            )
        data = {k: torch.stack(v, 1) for k, v in buf.items()}  # [envs, rollout, ...]
        # GAE
        adv = torch.zeros(envs, rollout)
        gae, next_value = torch.zeros(envs), last_value[:, 0]
        for t in reversed(range(rollout)):
            nonterminal = 1.0 - data["done"][:, t].float()
            delta = data["reward"][:, t] + gamma * next_value * nonterminal - data["value"][:, t]
            gae = delta + gamma * lam * nonterminal * gae
            adv[:, t], next_value = gae, data["value"][:, t]
        returns = adv + data["value"]
        # Sequences of `seq` steps; their initial states are recomputed from the rollout start
        # (a minimal loop keeps only h0; chunk states come from one no-grad replay).
        with torch.no_grad():
            states_h, states_c, hh, cc = [], [], h0, c0
            for s in range(0, rollout, seq):
                states_h.append(hh), states_c.append(cc)
                _, _, hh, cc = agent(
                    data["image"][:, s : s + seq],
                    data["direction"][:, s : s + seq],
                    data["start"][:, s : s + seq],
                    hh,
                    cc,
                )
        chunk = lambda x: x.reshape(envs, rollout // seq, seq, *x.shape[2:]).reshape(-1, seq, *x.shape[2:])  # noqa: E731
        flat = {k: chunk(v) for k, v in data.items()}
        flat_adv, flat_ret = chunk(adv), chunk(returns)
        hs = torch.stack(states_h, 2).reshape(1, -1, MULTIROOM_HIDDEN)
        cs = torch.stack(states_c, 2).reshape(1, -1, MULTIROOM_HIDDEN)
        for _ in range(epochs):
            logits, value, _, _ = agent(flat["image"], flat["direction"], flat["start"], hs, cs)
            dist = torch.distributions.Categorical(logits=logits)
            ratio = (dist.log_prob(flat["action"]) - flat["logp"]).exp()
            a = (flat_adv - flat_adv.mean()) / (flat_adv.std() + 1e-8)
            policy_loss = -torch.min(ratio * a, ratio.clamp(1 - clip, 1 + clip) * a).mean()
            clipped = flat["value"] + (value - flat["value"]).clamp(-clip, clip)
            value_loss = torch.max((value - flat_ret) ** 2, (clipped - flat_ret) ** 2).mean()
            optimizer.zero_grad()
            (policy_loss + 0.5 * value_loss).backward()
            nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
            optimizer.step()
        frames += envs * rollout
    elapsed, cpu = time.perf_counter() - started, time.process_time() - cpu_started
    vec.close()
    return frames / elapsed, frames / cpu


# ---------------------------------------------------------------------------- the trainer
def trainer_fps(envs: int, rollout: int, updates: int, epochs: int, seq: int, seed: int) -> tuple[float, float]:
    """(frames per wall second, frames per CPU second) of agents_torchrl's Trainer."""
    with tempfile.TemporaryDirectory() as out:
        config = TrainConfig(
            env=ENV_ID,
            teacher="dr",
            seed=seed,
            frames=10**12,
            out=out,
            max_updates=1,
            ppo={"num_envs": envs, "rollout_length": rollout, "epochs": epochs, "sequence_length": seq},
            eval_every=10**9,
            checkpoint_every=10**9,
            progress=False,
            logger="none",
        )
        trainer = Trainer(config)
        try:
            trainer.run()  # warm-up update
            trainer.config.max_updates = 1 + updates
            started, cpu_started, frames = time.perf_counter(), time.process_time(), trainer.frames
            trainer.run()
            done = trainer.frames - frames
            return done / (time.perf_counter() - started), done / (time.process_time() - cpu_started)
        finally:
            trainer.close()


def floor_seconds(envs: int, rollout: int, epochs: int, seq: int, seed: int) -> float:
    """CPU seconds of the bare-torch floor of one update's PPO epochs: the same network, ``epochs``
    forward and backward passes over ``envs × rollout`` frames in ``seq``-step sequences with one
    ``nn.LSTM`` call per pass (no episode starts, no loss beyond a sum) and an Adam step each."""
    torch.manual_seed(seed)
    agent = MinimalAgent()
    optimizer = torch.optim.Adam(agent.parameters(), lr=1e-4, eps=1e-5)
    count = envs * rollout // seq
    image = torch.randint(0, 11, (count, seq, 7, 7, 3), dtype=torch.uint8)
    direction = torch.randint(0, 4, (count, seq))
    h = c = torch.zeros(1, count, MULTIROOM_HIDDEN)

    def one_pass() -> None:
        x = agent.encoder(image, direction)
        features, _ = agent.lstm(x, (h, c))
        loss = agent.actor(features).logsumexp(-1).mean() + agent.critic(features).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    one_pass()  # warm-up
    began = time.process_time()
    for _ in range(epochs):
        one_pass()
    return time.process_time() - began


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--rollout", type=int, default=128)
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--epochs", type=int, default=5)
    parser.add_argument("--sequence-length", type=int, default=32)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=None, help="torch.set_num_threads (default: torch's)")
    parser.add_argument("--repeats", type=int, default=1, help="alternating rounds per side; the best is kept")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    common = (args.envs, args.rollout, args.updates, args.epochs, args.sequence_length, args.seed)
    print(
        f"MultiRoom, {args.envs} envs × {args.rollout} steps, {args.epochs} epochs, {args.updates} timed updates, "
        f"torch threads {torch.get_num_threads()}"
    )
    rounds_t, rounds_m = [], []
    for _ in range(args.repeats):
        rounds_t.append(trainer_fps(*common))
        rounds_m.append(minimal_ppo(*common))
    t_wall, t_cpu = max(r[0] for r in rounds_t), max(r[1] for r in rounds_t)
    m_wall, m_cpu = max(r[0] for r in rounds_m), max(r[1] for r in rounds_m)
    print(f"  trainer (TorchRL): {t_wall:8.0f} frames/s wall, {t_cpu:8.0f} frames/CPU-s")
    print(f"  minimal PPO loop : {m_wall:8.0f} frames/s wall, {m_cpu:8.0f} frames/CPU-s")
    print(f"  ratio trainer / minimal = {t_wall / m_wall:.2f} (wall), {t_cpu / m_cpu:.2f} (CPU time)")
    floor = min(
        floor_seconds(args.envs, args.rollout, args.epochs, args.sequence_length, args.seed)
        for _ in range(args.repeats)
    )
    update = args.envs * args.rollout / t_cpu
    print(
        f"  bare-torch floor of the PPO epochs: {floor:.2f} CPU-s; trainer's whole update {update:.2f} CPU-s "
        f"= {update / floor:.2f}× the floor"
    )


if __name__ == "__main__":
    main()
