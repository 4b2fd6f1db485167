"""CURATE's initial update on the real trainer path, against App. F.1, per EVALUATEAGENT size.

App. F.1 reports where the initial update (Alg. 1's first UPDATECURRICULUM, ν = R_comp − L_diff)
leaves the curriculum of an untrained agent: on MultiRoom θ_i = 1.056 ± 0.073 (median 1.000) over
10 trials; on Leaper (easy) 5 of 6 trials start mostly on one road lane and no water lane
(R1, W0), the sixth blends (R1, W0) with (R0, W1), none on the trivial (R0, W0).

For every seed this script builds the :class:`~agents_torchrl.trainer.Trainer` of a CURATE run
(untrained policy, its :class:`~agents_torchrl.envs.PolicyEvaluator` on the evaluation envs)
and runs the initial update through the training env's first reset, exactly as training would.
It varies what App. F.1 leaves open:

* ``--episodes``: EVALUATEAGENT's episodes per sampled θ_j (``evaluator_episodes_per_task``),
  each on a fresh level, batched on the evaluation envs;
* ``--readings``: App. B.1's λ_θ as ``bounded`` (0.1 / ‖θ_t − θ_e‖) or ``printed``
  (0.1 · ‖θ_t − θ_e‖); see :func:`~curriculum_envs.teachers.curate_maths.automatic_hyperparameters`.

Two ways to get the returns R_j, both played by that trainer's evaluator with its untrained policy:

* ``--mode direct`` — the training env's first reset runs the initial update, exactly as
  training would (every candidate and reading costs its own episodes);
* ``--mode pool`` (default) — the evaluator first plays ``--pool`` episodes on fresh levels of
  every task of Θ (4 on MultiRoom, 16 on Leaper); then, for each candidate and reading, a fresh
  CURATE teacher (the one the env would build: the space's settings, the run's seed) runs its
  initial update with an EVALUATEAGENT that averages ``episodes`` returns drawn from that
  task's pool. One pool serves every candidate and reading, so 20 seeds fit on a small machine;
  the cost columns then estimate the direct path's frames from the pool's episode lengths.

Per (domain, episodes, reading) it prints θ_i's mean ± std and median over seeds (MultiRoom) or
how many trials' π_c puts most of its mass on (R1, W0), on (R0, W0), and elsewhere (Leaper; from
2000 draws of the final DISCRETIZEGAUSSIAN), with the initial update's cost: evaluation frames
and CPU seconds (torch on one thread; the wall clock of a shared machine says little). Results go to a JSON-lines file as they come, so an
interrupted run continues where it stopped (``--results``).

Usage::

    python benchmarks/initial_update.py --domains multiroom --pool 32 --seeds 20
    python benchmarks/initial_update.py --domains leaper --pool 16 --seeds 20
    python benchmarks/initial_update.py --mode direct --domains multiroom --episodes 1,4 --seeds 3
    python benchmarks/initial_update.py --table-only     # the table of the results so far
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np

DOMAINS = {"multiroom": "CurriculumMultiRoom-v0", "leaper": "CurriculumLeaper-v0"}
PAPER = {
    "multiroom": "θ_i 1.056 ± 0.073, median 1.000 (10 trials)",
    "leaper": "5 of 6 trials mostly (R1, W0), 1 blends (R1, W0) with (R0, W1); none (R0, W0)",
}
DEFAULT_RESULTS = Path(tempfile.gettempdir()) / "initial_update.jsonl"


def machine() -> str:
    import torch

    return (
        f"{platform.node()} · {platform.processor() or platform.machine()} · {os.cpu_count()} CPUs · "
        f"load {os.getloadavg()[0]:.1f} · Python {platform.python_version()} · torch {torch.__version__}"
    )


def run_one(domain: str, episodes: int, reading: str, seed: int) -> dict:
    """One initial update: build the trainer, reset its training env (which runs the update)."""
    import torch

    from agents_torchrl.config import TrainConfig
    from agents_torchrl.trainer import Trainer

    with tempfile.TemporaryDirectory() as out:
        config = TrainConfig(
            env=DOMAINS[domain],
            teacher="curate",
            teacher_kwargs={"lambda_theta_reading": reading},
            seed=seed,
            frames=1,
            out=str(Path(out) / "run"),
            logger="none",
            progress=False,
            evaluator_episodes_per_task=episodes,
            threads=1,
        )
        trainer = Trainer(config)
        try:
            teacher, evaluator = trainer.teacher, trainer.evaluator
            spent = [0.0]

            def timed(tasks: np.ndarray) -> np.ndarray:
                started = time.process_time()
                try:
                    return evaluator(tasks)
                finally:
                    spent[0] += time.process_time() - started

            teacher.set_evaluator(timed)
            trainer.env.reset()  # the collector's first reset: CURATE's initial update runs here
            assert teacher.updates == 1, "the first reset did not run the initial update"
            assert torch.get_num_threads() == 1
            return summary(
                domain,
                episodes,
                reading,
                seed,
                teacher,
                evaluator.frames_played,
                spent[0],
                evaluator.episodes_played,
                mode="direct",
            )
        finally:
            trainer.close()


def run_pooled(domain: str, episode_counts: list[int], readings: list[str], seed: int, pool: int) -> list[dict]:
    """Every (episodes, reading) of one seed from one pool of returns per task (see ``--mode pool``)."""
    from agents_torchrl.config import TrainConfig
    from agents_torchrl.evaluate import task_grid
    from agents_torchrl.trainer import Trainer
    from curriculum_envs.teachers import make_teacher

    with tempfile.TemporaryDirectory() as out:
        config = TrainConfig(
            env=DOMAINS[domain],
            teacher="curate",
            seed=seed,
            frames=1,
            out=str(Path(out) / "run"),
            logger="none",
            progress=False,
            threads=1,
        )
        trainer = Trainer(config)  # the untrained policy and its evaluator; no reset, so no update yet
        try:
            space, evaluator = trainer.task_space, trainer.evaluator
            returns, lengths = {}, {}
            started = time.process_time()
            for task in task_grid(space):
                frames = evaluator.frames_played
                returns[tuple(task)] = evaluator.play(np.repeat(task[None, :], pool, axis=0))
                lengths[tuple(task)] = (evaluator.frames_played - frames) / pool
            pool_seconds = time.process_time() - started
            pool_frames = evaluator.frames_played
        finally:
            trainer.close()
    cpu_per_frame = pool_seconds / max(pool_frames, 1)  # CPU time: the wall clock of a shared machine says little
    records = []
    for k in episode_counts:
        for reading in readings:
            draw = np.random.default_rng([seed, k, LAMBDA_INDEX[reading]])
            played = {"episodes": 0, "frames": 0.0}

            def evaluate(tasks: np.ndarray) -> np.ndarray:
                means = []
                for task in np.atleast_2d(tasks):
                    key = tuple(task)
                    means.append(float(draw.choice(returns[key], size=k, replace=True).mean()))
                    played["episodes"] += k
                    played["frames"] += k * lengths[key]
                return np.array(means)

            teacher = make_teacher("curate", space, seed=seed, lambda_theta_reading=reading)
            teacher.set_evaluator(evaluate)
            teacher.sample()  # runs the initial update
            records.append(
                summary(
                    domain,
                    k,
                    reading,
                    seed,
                    teacher,
                    played["frames"],
                    played["frames"] * cpu_per_frame,
                    played["episodes"],
                    mode="pool",
                )
            )
    return records


LAMBDA_INDEX = {"bounded": 0, "printed": 1}


def summary(
    domain: str, k: int, reading: str, seed: int, teacher, frames: float, seconds: float, episodes: int, mode: str
) -> dict:
    mean, cov = teacher.mean, teacher.cov
    draws = teacher.space.discretize(np.random.default_rng(seed).multivariate_normal(mean, cov, 2000))
    common = Counter(tuple(int(v) for v in row) for row in draws).most_common(3)
    return {
        "domain": domain,
        "episodes": k,
        "reading": reading,
        "seed": seed,
        "mode": mode,
        "theta_i": teacher.theta_i.tolist(),
        "cov": cov.tolist(),
        "most_common": [[list(task), count / len(draws)] for task, count in common],
        "eval_seconds": seconds,
        "eval_frames": frames,
        "eval_episodes": episodes,
    }


def load(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def table(records: list[dict]) -> str:
    lines = []
    for domain in DOMAINS:
        rows = [r for r in records if r["domain"] == domain]
        if not rows:
            continue
        lines += [f"\n{domain} — paper (App. F.1): {PAPER[domain]}", ""]
        if domain == "multiroom":
            lines.append(
                "| episodes per θ_j | λ reading | seeds | θ_i mean ± std | θ_i median | eval frames | eval CPU s |"
            )
            lines.append("|---|---|---|---|---|---|---|")
        else:
            lines.append(
                "| episodes per θ_j | λ reading | seeds | mostly (R1, W0) | mostly (R0, W0) | other | "
                "θ_i mean | eval frames | eval CPU s |"
            )
            lines.append("|---|---|---|---|---|---|---|---|---|")
        keys = sorted({(r.get("mode", "direct"), r["episodes"], r["reading"]) for r in rows})
        for mode, episodes, reading in keys:
            group = [
                r for r in rows if (r.get("mode", "direct"), r["episodes"], r["reading"]) == (mode, episodes, reading)
            ]
            theta = np.array([r["theta_i"] for r in group])
            frames = np.mean([r["eval_frames"] for r in group])
            seconds = np.mean([r["eval_seconds"] for r in group])
            head = f"| {episodes} ({mode}) | {reading} | {len(group)} |"
            if domain == "multiroom":
                lines.append(
                    f"{head} {theta[:, 0].mean():.3f} ± {theta[:, 0].std():.3f} | "
                    f"{np.median(theta[:, 0]):.3f} | {frames:.0f} | {seconds:.1f} |"
                )
            else:
                modes = [tuple(r["most_common"][0][0]) for r in group]
                r1w0, r0w0 = modes.count((1, 0)), modes.count((0, 0))
                mean = ", ".join(f"{v:.2f}" for v in theta.mean(axis=0))
                lines.append(
                    f"{head} {r1w0} | {r0w0} | {len(group) - r1w0 - r0w0} | ({mean}) | {frames:.0f} | {seconds:.1f} |"
                )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--domains", default="multiroom,leaper", help=f"comma-separated, of {sorted(DOMAINS)}")
    parser.add_argument("--episodes", default="1,4,8,16", help="EVALUATEAGENT episodes per θ_j to try")
    parser.add_argument("--readings", default="bounded,printed", help="App. B.1 λ readings to try")
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0 .. n-1")
    parser.add_argument("--shard", default="0/1", help="i/n: run only the seeds s with s % n == i (parallel runs)")
    parser.add_argument("--mode", choices=("pool", "direct"), default="pool", help="see the module docstring")
    parser.add_argument("--pool", type=int, default=32, help="--mode pool: episodes per task in the pool")
    parser.add_argument("--results", type=Path, default=DEFAULT_RESULTS, help="JSON-lines file, appended to")
    parser.add_argument("--table-only", action="store_true", help="print the table of --results and stop")
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if not args.table_only:
        print(machine(), flush=True)
        domains = [d.strip() for d in args.domains.split(",") if d.strip()]
        unknown = sorted(set(domains) - set(DOMAINS))
        if unknown:
            parser.error(f"unknown domains {unknown}; known: {sorted(DOMAINS)}")
        episodes = [int(e) for e in args.episodes.split(",")]
        readings = [r.strip() for r in args.readings.split(",") if r.strip()]
        done = {
            (r["domain"], r["episodes"], r["reading"], r["seed"])
            for r in load(args.results)
            if r.get("mode", "direct") == args.mode
        }
        shard, shards = (int(x) for x in args.shard.split("/"))
        for seed in range(shard, args.seeds, shards):  # seeds outermost: a partial run covers every candidate
            for domain in domains:
                if args.mode == "pool":
                    if all((domain, k, r, seed) in done for k in episodes for r in readings):
                        continue
                    for record in run_pooled(domain, episodes, readings, seed, args.pool):
                        with args.results.open("a") as handle:
                            handle.write(json.dumps(record) + "\n")
                        print(
                            f"{domain} k={record['episodes']} {record['reading']} seed={seed}: "
                            f"θ_i={np.round(record['theta_i'], 3).tolist()} mode={record['most_common'][0]}",
                            flush=True,
                        )
                    continue
                for k in episodes:
                    for reading in readings:
                        if (domain, k, reading, seed) in done:
                            continue
                        record = run_one(domain, k, reading, seed)
                        with args.results.open("a") as handle:
                            handle.write(json.dumps(record) + "\n")
                        print(
                            f"{domain} k={k} {reading} seed={seed}: θ_i={np.round(record['theta_i'], 3).tolist()} "
                            f"mode={record['most_common'][0]} {record['eval_frames']} frames "
                            f"{record['eval_seconds']:.1f} s",
                            flush=True,
                        )
    print(table(load(args.results)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
