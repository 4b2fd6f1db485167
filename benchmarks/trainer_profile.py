"""Where one update of the TorchRL reference learner spends its time, phase by phase.

A cProfile of the trainer inflates everything made of many small Python calls (tensordict
bookkeeping, info parsing, teacher calls) several-fold, so this script times the phases of real
updates with plain ``perf_counter`` timers wrapped around them instead: collection (sub-env
steps, the curriculum vector env around them, the policy forward, TorchRL's info reader,
transforms), GAE, the PPO epochs, the learner-score feedback, target evaluation (its env steps
and policy calls), the teacher's methods and the run-file writing. ``--cprofile FILE`` also
dumps a cProfile of the same updates (read it with ``python -m pstats FILE``).

Usage::

    python benchmarks/trainer_profile.py                                  # robust_plr, 16 x 128, 3 updates
    python benchmarks/trainer_profile.py --teacher curate --envs 32 --rollout 256 --eval-episodes 128 --eval-envs 64

The timers replace methods on this run's objects (and on TorchRL's transform classes) only
inside this process; the trainer itself is unchanged.
"""

from __future__ import annotations

import argparse
import cProfile
import collections
import functools
import tempfile
import time
from collections.abc import Callable
from typing import Any

from torchrl.envs import transforms

from agents_torchrl import envs as agent_envs
from agents_torchrl.config import TrainConfig
from agents_torchrl.trainer import Trainer

SECONDS: collections.defaultdict[str, float] = collections.defaultdict(float)


def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` with its wall time added to ``SECONDS[name]``."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            SECONDS[name] += time.perf_counter() - started

    return wrapper


def instrument_classes() -> None:
    """Timers on the TorchRL transforms of the training env and on the curriculum info reader."""
    reader = agent_envs.CurriculumInfoReader
    reader.__call__ = timed("collect: info reader (task, episode_id, replay)", reader.__call__)
    for cls in (transforms.InitTracker, transforms.RewardSum, transforms.TensorDictPrimer):
        for method in ("_call", "_step", "_reset"):
            if method in cls.__dict__:
                setattr(cls, method, timed(f"collect: {cls.__name__}.{method}", cls.__dict__[method]))


def instrument(trainer: Trainer) -> None:
    """Timers on this trainer's envs, policy, teacher, evaluator, updater and run-file writers."""
    vec = trainer.vec
    inner = getattr(vec, "env", None)
    if inner is not None:
        inner.step = timed("collect: sub-env steps (vector env inside the curriculum)", inner.step)
    vec.step = timed("collect: curriculum vector env step (incl. sub-envs)", vec.step)
    vec.reset = timed("collect: curriculum vector env reset (incl. task draws)", vec.reset)
    for name in ("sample_level", "observe", "observe_score", "abandon", "describe"):
        if trainer.teacher is not None and hasattr(trainer.teacher, name):
            setattr(trainer.teacher, name, timed(f"teacher.{name}", getattr(trainer.teacher, name)))
    evaluator = trainer.evaluator
    for env in evaluator.envs:
        env.step = timed("evaluate: env steps", env.step)
        env.reset = timed("evaluate: env resets", env.reset)
    evaluating = [False]
    policy_forward = trainer.agent.policy.forward

    def forward(*args: Any, **kwargs: Any) -> Any:
        started = time.perf_counter()
        try:
            return policy_forward(*args, **kwargs)
        finally:
            SECONDS["evaluate: policy" if evaluating[0] else "collect: policy forward"] += time.perf_counter() - started

    trainer.agent.policy.forward = forward
    evaluate_target = evaluator.evaluate_target

    def evaluate(*args: Any, **kwargs: Any) -> Any:
        evaluating[0] = True
        try:
            return evaluate_target(*args, **kwargs)
        finally:
            evaluating[0] = False

    evaluator.evaluate_target = timed("EVALUATE target (total)", evaluate)
    trainer.updater.prepare = timed("GAE (updater.prepare)", trainer.updater.prepare)
    trainer.updater.update = timed("PPO epochs (updater.update)", trainer.updater.update)
    trainer._feed_back = timed("feed back: scores + gradient mask", trainer._feed_back)
    trainer._record = timed("run files: metrics.csv, curriculum.jsonl", trainer._record)
    trainer._curriculum_summary = timed("run files: curriculum summary", trainer._curriculum_summary)
    trainer.save = timed("checkpoint (save)", trainer.save)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default="robust_plr")
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--rollout", type=int, default=128)
    parser.add_argument("--updates", type=int, default=3)
    parser.add_argument("--eval-episodes", type=int, default=32)
    parser.add_argument("--eval-envs", type=int, default=32)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--cprofile", default=None, help="also dump a cProfile of the timed updates here")
    args = parser.parse_args()
    instrument_classes()
    with tempfile.TemporaryDirectory() as out:
        config = TrainConfig(
            env="CurriculumMultiRoom-v0",
            teacher=args.teacher,
            seed=0,
            frames=10**12,
            out=out,
            max_updates=1,
            ppo={"num_envs": args.envs, "rollout_length": args.rollout},
            eval_episodes=args.eval_episodes,
            eval_envs=args.eval_envs,
            eval_every=1,
            checkpoint_every=10**9,
            progress=False,
            logger="none",
            threads=args.threads,
        )
        trainer = Trainer(config)
        try:
            trainer.run()  # warm-up update, not timed
            SECONDS.clear()
            instrument(trainer)
            trainer.config.max_updates = 1 + args.updates
            profile = cProfile.Profile() if args.cprofile else None
            started, cpu_started = time.perf_counter(), time.process_time()
            if profile is not None:
                profile.enable()
            trainer.run()
            if profile is not None:
                profile.disable()
                profile.dump_stats(args.cprofile)
            wall, cpu = time.perf_counter() - started, time.process_time() - cpu_started
        finally:
            trainer.close()
    n = args.updates
    print(
        f"teacher={args.teacher}, {args.envs} envs x {args.rollout} steps, target evaluation {args.eval_episodes} "
        f"episodes in {args.eval_envs} envs, {n} updates: {wall / n:.3f} s wall, {cpu / n:.3f} s CPU per update"
    )
    for name, seconds in sorted(SECONDS.items(), key=lambda item: -item[1]):
        print(f"  {name:60s} {seconds / n * 1e3:8.1f} ms/update  {100 * seconds / wall:5.1f} %")
    print(
        "(entries nest: the curriculum vector env step contains the sub-env steps, EVALUATE its env steps and policy)"
    )


if __name__ == "__main__":
    main()
