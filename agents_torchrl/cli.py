"""``curate-train``: train the reference learner from the command line.

Precedence, lowest first: :class:`~agents_torchrl.config.TrainConfig` defaults → the preset
picked from the env → ``--config FILE`` (TOML / YAML / JSON) → named flags → ``--set k=v``.

Examples::

    curate-train --env CurriculumMultiRoom-v0 --teacher curate --seed 0 --frames 1e8 --out runs/mr-curate-0
    curate-train --config runs.toml --set ppo.lr=3e-4 --set eval_episodes=256
    curate-train --resume runs/mr-curate-0            # same curriculum state, same counters
    curate-train --resume runs/mr-curate-0 --frames 2e8   # continue for longer
    curate-train --env CurriculumMultiRoom-v0 --set ppo.num_envs=8 --workers 8   # 8 env worker processes

Exit status: 0 when the run ends (solved or not), 2 for a usage or checkpoint error, 1 when the
run directory cannot be written during training, 130 when interrupted (each printed as one line,
no traceback). The first Ctrl-C (or SIGTERM) finishes the current PPO update and writes its
checkpoint; a second stops at once, keeping the newest checkpoint.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from curriculum_envs.errors import CurriculumEnvsError

from agents_torchrl.config import TrainConfig, load_config_file, merge, parse_override
from agents_torchrl.run_dir import RunDir, read_json_object

__all__ = ["main", "build_parser", "config_from_args"]


def json_object(text: str) -> dict[str, Any]:
    """``--teacher-kwargs`` values: a JSON object, else an argparse error saying so."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise argparse.ArgumentTypeError(
            f"expected a JSON object such as '{{\"rounds\": 5}}', got {text!r} ({exc})"
        ) from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object such as '{{\"rounds\": 5}}', got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``curate-train``."""
    parser = argparse.ArgumentParser(
        prog="curate-train",
        description="Train a PPO agent (TorchRL) on a curriculum env, following Algorithm 1 of the CURATE paper.",
    )
    parser.add_argument("--env", help="gym id, e.g. CurriculumMultiRoom-v0 (the preset is picked from it)")
    parser.add_argument("--teacher", help="curriculum: curate, incremental, dr, target, ...")
    parser.add_argument("--teacher-kwargs", type=json_object, help="JSON object of teacher arguments")
    parser.add_argument("--seed", type=int)
    parser.add_argument("--frames", type=float, help="f_max, the frame budget (e.g. 1e8)")
    parser.add_argument("--out", help="run directory (default runs/<env>-<teacher>-<seed>)")
    parser.add_argument("--preset", help="multiroom, procgen or bipedal (default: from --env)")
    parser.add_argument("--config", type=Path, help="TOML / YAML / JSON file of TrainConfig entries")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override any entry, e.g. ppo.lr=3e-4 or eval_episodes=256 (repeatable)",
    )
    parser.add_argument("--eval-episodes", type=int, help="target-task episodes per evaluation (≥128 in the paper)")
    parser.add_argument("--checkpoint-every", type=int, help="PPO updates between checkpoints")
    parser.add_argument("--device", help="torch device, e.g. cuda or cpu")
    parser.add_argument(
        "--workers",
        type=int,
        help="step the sub-envs in this many worker processes (one per env, so it must equal "
        "ppo.num_envs; the teacher stays in the main process); 0 = none (default)",
    )
    parser.add_argument(
        "--threads", type=int, help="torch intra-op threads (default: torch's; 1 is best on a busy CPU)"
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        metavar="SECONDS",
        help="stop after this much training time (resume later with --resume)",
    )
    parser.add_argument("--logger", choices=["csv", "tensorboard", "none"])
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--max-updates", type=int, help="stop after this many PPO updates")
    parser.add_argument("--resume", type=Path, metavar="RUN_DIR", help="continue the run in RUN_DIR")
    return parser


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """Merge the run's config.json (when resuming), --config, flags and --set into a TrainConfig."""
    data: dict[str, Any] = {}
    if args.resume is not None:
        config_path = RunDir(args.resume).config
        if not config_path.is_file():
            raise ValueError(f"--resume {args.resume}: no {RunDir.CONFIG} there (is it a run directory?)")
        data = read_json_object(config_path, error=ValueError)
        data["out"] = str(args.resume)
    if args.config is not None:
        data = merge(data, load_config_file(args.config))
    flags = {
        "env": args.env,
        "teacher": args.teacher,
        "teacher_kwargs": args.teacher_kwargs,
        "seed": args.seed,
        "frames": frames_flag(args.frames) if args.frames is not None else None,
        "out": args.out,
        "preset": args.preset,
        "eval_episodes": args.eval_episodes,
        "checkpoint_every": args.checkpoint_every,
        "device": args.device,
        "workers": args.workers,
        "threads": args.threads,
        "time_limit": args.time_limit,
        "logger": args.logger,
        "max_updates": args.max_updates,
    }
    data = merge(data, {k: v for k, v in flags.items() if v is not None})
    if args.no_progress:
        data["progress"] = False
    for item in args.set:
        data = merge(data, parse_override(item))
    if "out" not in data:
        env = str(data.get("env", TrainConfig.env)).replace("/", "_")
        data["out"] = f"runs/{env}-{data.get('teacher', TrainConfig.teacher)}-{data.get('seed', TrainConfig.seed)}"
    return TrainConfig.from_dict(data)


def frames_flag(value: float) -> int:
    """``--frames`` (of curate-train and curate-experiment) as a whole number of frames:
    ``int(nan)`` or ``int(inf)`` would otherwise fail with Python's own words (``cannot convert
    float NaN to integer``), naming no option."""
    if not math.isfinite(value) or value < 1 or not value.is_integer():
        raise ValueError(f"--frames must be a positive whole number of frames (f_max, e.g. 1e8), got {value!r}")
    return int(value)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``curate-train`` (``agents_torchrl.cli:main``)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from agents_torchrl.checkpoint import check_resume_config
    from agents_torchrl.trainer import Trainer  # heavy imports after argument errors

    try:
        config = config_from_args(args)
        if str(config.device).startswith("cuda"):
            import torch

            if not torch.cuda.is_available():
                raise ValueError(
                    f"device {config.device!r}: no CUDA device is available here (torch.cuda.is_available() is False)"
                )
        if args.resume is not None:
            # Before any env is built: names the entries that differ from the checkpoint's config.
            check_resume_config(args.resume, config.resolve())
        trainer = Trainer(config, resume=args.resume is not None)
    except (CurriculumEnvsError, ValueError, LookupError, OSError) as exc:
        print(f"curate-train: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ncurate-train: interrupted before training started; nothing was trained", file=sys.stderr)
        return 130
    try:
        result = trainer.run()
    except KeyboardInterrupt:
        saved = RunDir(config.out).saved_update()
        kept = (
            "no checkpoint yet (nothing to resume)"
            if saved is None
            else (f"checkpoint of update {saved} kept, continue with --resume {config.out}")
        )
        print(f"\ncurate-train: interrupted; {kept}", file=sys.stderr)
        return 130
    except (CurriculumEnvsError, OSError) as exc:
        print(f"curate-train: error: {exc}", file=sys.stderr)
        return 1
    finally:
        trainer.close()
    solved = "solved" if result["solved"] else "not solved"
    print(
        f"{config.out}: {solved} after {result['updates']} updates / {result['frames']} frames; "
        f"target return {result['target_return']:.3f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
