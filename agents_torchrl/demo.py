"""``make demo``: a few minutes of real CURATE training on MultiRoom, on CPU, with its plots.

What it shows: the progress bar (frames/s, train return, target return, the curriculum's mean
and spread), CURATE's initial update playing the real policy through the trainer's evaluator,
and curriculum updates as training goes (the demo shortens CURATE's Δf_sync and return window
so several updates happen within the budget). It then draws the run's plots with
``agents_torchrl.plots`` (``curate-plot``) into ``<out>/plots``.

The demo is smaller than the paper's protocol so it fits a laptop's minutes: 16 envs × 128
steps per PPO update, learning rate 1e-3, 32 target episodes per evaluation (Table 2: 32 × 256,
1e-4 and ≥ 128), one torch thread (several times faster than oversubscribed threads on a small
or shared CPU), f_max = 30 updates per budget minute and a wall-clock budget (``--minutes``,
training stops after the update that crosses it, on slower machines). On 2 CPU cores: 90 updates
in about 2.5 minutes; the agent solves one room (training return past R_S = 0.7 on CURATE's
one-room tasks within about 25 updates), CURATE's mean moves 1.17 rooms → 1.0 → about 2 (two
rooms, where the return is about 0.4 at the end); the four-room target stays near 0. Run
``curate-train --env CurriculumMultiRoom-v0`` for the real thing.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agents_torchrl.config import TrainConfig

__all__ = ["main", "demo_config", "thin_trace"]


def demo_config(
    out: str | Path = "demo_output/multiroom-curate", *, seed: int = 0, minutes: float = 3.0
) -> TrainConfig:
    """The demo's run configuration (MultiRoom, CURATE, CPU, a small batch, ``minutes`` of training)."""
    frames_per_update = 16 * 128
    return TrainConfig(
        env="CurriculumMultiRoom-v0",
        teacher="curate",
        # A curriculum update every 4 PPO updates (Table 2: every 128), over the last update's episodes.
        teacher_kwargs={"sync_frames": 4 * frames_per_update, "window_frames": frames_per_update},
        seed=seed,
        # f_max: about what 2 idle cores train in 3 minutes (batched MultiRoom); on a slower machine the time budget ends it first.
        frames=max(8, round(30 * minutes)) * frames_per_update,
        time_limit=minutes * 60.0,
        out=str(out),
        ppo={"num_envs": 16, "rollout_length": 128, "lr": 1e-3},  # Table 2: 1e-4; faster for a demo
        eval_episodes=32,
        eval_envs=32,
        checkpoint_every=5,
        device="cpu",
        threads=1,
    )


def curriculum_trace(out: Path) -> list[tuple[int, list[float] | None]]:
    """(update, curriculum mean) of every update in ``out/curriculum.jsonl``."""
    from agents_torchrl.plots import read_curriculum
    from agents_torchrl.run_dir import RunDir

    path = RunDir(out).curriculum
    if not path.is_file():
        return []
    return [(e["update"], e["mean"]) for e in read_curriculum(path)]


def thin_trace(trace: Sequence[tuple[int, Any]], max_points: int = 8) -> list[tuple[int, Any]]:
    """Evenly spaced entries of ``trace`` (at most ``max_points`` plus the last one), always
    ending with its last entry, which appears once (the printed curve once ended ``13: 1.30, 13: 1.30``)."""
    if len(trace) <= max_points:
        return list(trace)
    stride = -(-len(trace) // max_points)  # ceil: every stride-th entry, at most max_points of them
    indices = list(range(0, len(trace), stride))
    if indices[-1] != len(trace) - 1:
        indices.append(len(trace) - 1)
    return [trace[i] for i in indices]


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m agents_torchrl.demo`` (``make demo``)."""
    parser = argparse.ArgumentParser(prog="python -m agents_torchrl.demo", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="demo_output/multiroom-curate")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--minutes", type=float, default=3.0, help="approximate training budget")
    args = parser.parse_args(argv)
    import shutil

    from agents_torchrl.trainer import train

    out = Path(args.out)
    if out.exists():
        shutil.rmtree(out)  # the demo always starts fresh
    config = demo_config(out, seed=args.seed, minutes=args.minutes)
    print(f"Training PPO (TorchRL) with CURATE on {config.env} for ~{args.minutes:g} min on CPU → {out}")
    started = time.perf_counter()
    result = train(config)
    print(
        f"{result['updates']} PPO updates, {result['frames']} frames in {time.perf_counter() - started:.0f} s; "
        f"target return {result['target_return']:.3f} (R_S = {result['solved_threshold']})"
    )
    trace = [(u, m) for u, m in curriculum_trace(out) if m is not None]
    if trace:
        shown = thin_trace(trace)
        print("CURATE's curriculum mean (rooms) by PPO update: " + ", ".join(f"{u}: {m[0]:.2f}" for u, m in shown))
    try:
        from agents_torchrl import plots
    except ImportError as exc:  # plots are a colleague's module; training output stands on its own
        print(f"(plots skipped: {exc})")
        return 0
    status = plots.main([str(out), "--out", str(out / "plots")])
    return int(status)


if __name__ == "__main__":
    sys.exit(main())
