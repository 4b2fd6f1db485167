"""PPO epochs of the MultiRoom agent: TorchRL's packed LSTM replay against the grouped one, side by side.

One batch is collected at Table 2's size (32 envs × 256 steps, domain randomization, the
initial policy), then the same PPO update (5 epochs, one minibatch, ``--sequence-length``-step
sequences) runs from the same weights with the agent's LSTM replayed two ways:

* ``packed`` — TorchRL's ``LSTMModule`` (trajectories cut at episode starts, padded, packed);
* ``grouped`` — :class:`agents_torchrl.recurrent.GroupedLSTMModule` (the same trajectories,
  one unpacked ``nn.LSTM`` call per distinct length);
* ``floor`` — plain ``nn.LSTM`` over the same number of sequences ignoring episode starts
  (forward and backward of the LSTM alone, 5 times): no replay can be cheaper.

Usage::

    python benchmarks/lstm_replay.py                      # 32-step sequences (the preset)
    python benchmarks/lstm_replay.py --sequence-length 256

Prints CPU seconds per update (``time.process_time``, the stable figure on a shared machine),
the best of ``--repeats`` alternating rounds, and the ratios.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import torch
from torchrl.collectors import Collector
from torchrl.modules import LSTMModule

import curriculum_envs  # noqa: F401
from agents_torchrl.config import TrainConfig
from agents_torchrl.models import MULTIROOM_HIDDEN
from agents_torchrl.recurrent import GroupedLSTMModule
from agents_torchrl.trainer import Trainer


def _collect(sequence_length: int, seed: int):
    config = TrainConfig(
        env="CurriculumMultiRoom-v0",
        teacher="dr",
        seed=seed,
        frames=10**9,
        out=tempfile.mkdtemp(),
        max_updates=1,
        ppo={"sequence_length": sequence_length},
        eval_every=10**9,
        checkpoint_every=10**9,
        progress=False,
        logger="none",
    )
    trainer = Trainer(config)
    collector = Collector(
        trainer.env,
        trainer.agent.acting_policy(),
        frames_per_batch=trainer.ppo.frames_per_batch,
        total_frames=-1,
        track_traj_ids=False,
    )
    batch = trainer.updater.prepare(next(iter(collector)))
    collector.shutdown()
    return trainer, batch


def _timed_update(trainer: Trainer, batch, state: dict, lstm_class: type) -> float:
    """CPU seconds of one PPO update from ``state`` with the agent's LSTM of class ``lstm_class``."""
    trainer.agent.modules.load_state_dict(state)
    lstm = trainer.agent.modules["lstm"]
    lstm.__class__ = lstm_class  # same parameters and keys; only the replay differs
    started = time.process_time()
    trainer.updater.update(batch.clone())
    return time.process_time() - started


def _floor(sequences: int, length: int, epochs: int) -> float:
    lstm = torch.nn.LSTM(16 * 25 + 5, MULTIROOM_HIDDEN, batch_first=True)
    inputs = torch.randn(sequences, length, lstm.input_size)
    started = time.process_time()
    for _ in range(epochs):
        out, _ = lstm(inputs)
        out.sum().backward()
    return time.process_time() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sequence-length", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    trainer, batch = _collect(args.sequence_length, args.seed)
    try:
        state = {k: v.clone() for k, v in trainer.agent.modules.state_dict().items()}
        starts = int(batch.get("is_init").sum())
        ppo = trainer.ppo
        print(
            f"batch {ppo.num_envs} × {ppo.rollout_length}, {starts} episode starts, {ppo.epochs} epochs, "
            f"{ppo.sequence_length}-step sequences, one torch thread"
        )
        rounds: dict[str, list[float]] = {"packed": [], "grouped": [], "floor": []}
        for _ in range(args.repeats):
            rounds["packed"].append(_timed_update(trainer, batch, state, LSTMModule))
            rounds["grouped"].append(_timed_update(trainer, batch, state, GroupedLSTMModule))
            rounds["floor"].append(_floor(ppo.num_sequences, ppo.sequence_length, ppo.epochs))
        best = {name: min(values) for name, values in rounds.items()}
        for name, seconds in best.items():
            print(f"  {name:8s} {seconds:6.2f} CPU-s per update")
        print(
            f"  grouped / packed = {best['grouped'] / best['packed']:.2f}; "
            f"grouped / floor = {best['grouped'] / best['floor']:.2f}"
        )
    finally:
        trainer.close()


if __name__ == "__main__":
    main()
