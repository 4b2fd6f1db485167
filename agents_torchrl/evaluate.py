"""``curate-eval``: how well a trained checkpoint does across the task space Θ.

Training only ever reports returns on the curriculum's tasks and on θ_t; the paper's Q3 (is
the agent broadly capable?) and Fig. 12 (transfer to nearby, harder tasks) need returns on
many tasks. ``curate-eval runs/NAME --tasks grid`` plays the checkpoint's stochastic policy on
a grid over Θ (or on tasks given as ``"1;2;4"`` / ``"0,0;3,3"``), prints a table, writes it as
CSV and draws it: a bar chart over a 1-D space, a heat map over a 2-D one (a table alone for
more axes, where no single picture is honest).

The module is split so that everything but the playing is pure and testable without a model:

* :func:`task_grid`, :func:`parse_tasks`, :func:`resolve_tasks` — which tasks to play;
* :class:`TaskResult`, :func:`format_table`, :func:`write_table` — the table;
* :func:`plot_results` — the figure;
* :func:`evaluate_run` — loads the checkpoint and plays episodes. It imports the trainer's
  modules (``agents_torchrl.checkpoint``, ``.models``, ``.envs``) lazily, so the rest of this
  module, and ``curate-eval --help``, work without torch installed.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from curriculum_envs.errors import CheckpointError, CurriculumEnvsError, InvalidTaskError
from curriculum_envs.spaces import TaskSpace

from agents_torchrl.run_dir import RunDir, RunDirectoryError, RunFormatError, RunWriteError, check_writable

__all__ = [
    "TaskResult",
    "task_grid",
    "parse_tasks",
    "resolve_tasks",
    "check_device",
    "format_table",
    "write_table",
    "plot_results",
    "evaluate_run",
    "EvaluationError",
    "main",
    "DEFAULT_POINTS_PER_AXIS",
    "MAX_GRID_TASKS",
]

DEFAULT_POINTS_PER_AXIS = 5
"""Grid points on each continuous axis for ``--tasks grid`` (integer axes use every value)."""

MAX_GRID_TASKS = 10_000
"""A grid larger than this is refused: at ``episodes`` each it would run for hours unnoticed."""


# ------------------------------------------------------------------------------ task choice
def task_grid(space: TaskSpace, points_per_axis: int = DEFAULT_POINTS_PER_AXIS) -> np.ndarray:
    """Every combination of per-axis grid values, shape (n, dim), first axis varying slowest.

    Integer axes contribute every value from low to high (their tasks are discrete, so a
    linspace would repeat or skip some); continuous axes contribute ``points_per_axis`` evenly
    spaced values including both ends; a fixed axis (low == high) contributes its one value.
    """
    if isinstance(points_per_axis, bool) or not isinstance(points_per_axis, (int, np.integer)):
        raise ValueError(f"points_per_axis must be an integer, got {points_per_axis!r}")
    values = []
    for axis in space.axes:
        if axis.extent == 0:
            values.append(np.array([axis.low]))
        elif axis.is_integer:
            values.append(np.arange(axis.low, axis.high + 1.0))
        else:
            if points_per_axis < 2:
                raise ValueError(
                    f"points_per_axis must be at least 2 to span continuous axis {axis.name!r} "
                    f"[{axis.low:g}, {axis.high:g}], got {points_per_axis}"
                )
            values.append(np.linspace(axis.low, axis.high, int(points_per_axis)))
    size = math.prod(len(v) for v in values)
    if size > MAX_GRID_TASKS:
        raise ValueError(
            f"the grid over {list(space.names)} has {size} tasks (> {MAX_GRID_TASKS}); "
            "lower points_per_axis or list the tasks to evaluate"
        )
    return np.array(list(itertools.product(*values)), dtype=np.float64).reshape(size, space.dim)


def parse_tasks(text: str, space: TaskSpace) -> np.ndarray:
    """Parse ``"1;2;4"`` or ``"0,0;3,3"`` into validated tasks of shape (n, dim).

    Tasks are separated by ``;`` and their axis values by ``,``; ``target`` and ``easiest``
    stand for θ_t and θ_e. Every error is an :class:`InvalidTaskError` that quotes the item
    (bad number, wrong count of values, out of bounds, fractional value on an integer axis).
    """
    if not isinstance(text, str):
        raise InvalidTaskError(f"tasks must be given as text like '1;2;4', got {text!r}")
    body = text.strip()
    if body.endswith(";"):
        body = body[:-1]
    if not body.strip():
        raise InvalidTaskError(
            f"no tasks in {text!r}; separate tasks with ';' and axis values with ',' (e.g. "
            f"{_example(space)!r}), or use 'grid'"
        )
    tasks = []
    for number, item in enumerate(body.split(";"), start=1):
        item = item.strip()
        where = f"task {number} ({item!r}) in {text!r}"
        if not item:
            raise InvalidTaskError(f"task {number} in {text!r} is empty")
        if item.lower() in ("target", "easiest"):
            tasks.append(space.target_task if item.lower() == "target" else space.easiest)
            continue
        values = []
        for cell in item.split(","):
            try:
                value = float(cell)
            except ValueError:
                raise InvalidTaskError(f"{where}: {cell.strip()!r} is not a number") from None
            values.append(value)
        if len(values) != space.dim:
            hint = " (separate tasks with ';', e.g. '1;2;4')" if space.dim == 1 else ""
            raise InvalidTaskError(
                f"{where} has {len(values)} value(s); this space has {space.dim} axes {list(space.names)}{hint}"
            )
        try:
            tasks.append(space.validate(values))
        except InvalidTaskError as exc:
            raise InvalidTaskError(f"{where}: {exc}") from None
    return np.array(tasks, dtype=np.float64).reshape(len(tasks), space.dim)


def resolve_tasks(text: str, space: TaskSpace, points_per_axis: int = DEFAULT_POINTS_PER_AXIS) -> np.ndarray:
    """``--tasks``: ``grid`` → :func:`task_grid`, anything else → :func:`parse_tasks`."""
    if isinstance(text, str) and text.strip().lower() == "grid":
        return task_grid(space, points_per_axis)
    return parse_tasks(text, space)


def _example(space: TaskSpace) -> str:
    return ";".join(",".join(f"{v:g}" for v in task) for task in (space.easiest, space.target_task))


# ------------------------------------------------------------------------------------ table
@dataclass(frozen=True)
class TaskResult:
    """The returns of the episodes played on one task.

    ``task`` maps axis names to values (ints on integer axes), so a table needs no space to be
    written; ``solved_threshold`` (R_S) decides the ``solved`` column when known.
    """

    task: Mapping[str, float | int]
    returns: tuple[float, ...]
    solved_threshold: float | None = None

    @property
    def episodes(self) -> int:
        """Number of episodes played on this task."""
        return len(self.returns)

    @property
    def mean(self) -> float:
        """Mean return (NaN without episodes)."""
        return float(np.mean(self.returns)) if self.returns else math.nan

    @property
    def std(self) -> float:
        """Standard deviation of the returns (NaN without episodes)."""
        return float(np.std(self.returns)) if self.returns else math.nan

    @property
    def min(self) -> float:
        """Lowest return (NaN without episodes)."""
        return float(np.min(self.returns)) if self.returns else math.nan

    @property
    def max(self) -> float:
        """Highest return (NaN without episodes)."""
        return float(np.max(self.returns)) if self.returns else math.nan

    @property
    def solved(self) -> bool | None:
        """Mean return ≥ R_S, as the trainer decides whether θ_t is solved; None without R_S."""
        if self.solved_threshold is None or not self.returns:
            return None
        return self.mean >= self.solved_threshold

    def row(self) -> dict[str, Any]:
        """The CSV row: one column per axis, then the return statistics."""
        row: dict[str, Any] = dict(self.task)
        row.update(
            episodes=self.episodes,
            mean_return=self.mean,
            std_return=self.std,
            min_return=self.min,
            max_return=self.max,
        )
        if self.solved_threshold is not None:
            row["solved"] = self.solved
        return row


def _columns(results: Sequence[TaskResult]) -> list[str]:
    if not results:
        raise ValueError("no results to tabulate")
    columns: list[str] = []
    for result in results:
        for key in result.row():
            if key not in columns:
                columns.append(key)
    return columns


def _cell(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value).lower()
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return "nan" if math.isnan(value) else f"{float(value):.6g}"
    return str(value)


def format_table(results: Sequence[TaskResult]) -> str:
    """The results as an aligned text table for the terminal (numbers to 4 significant digits)."""
    columns = _columns(results)
    rows = []
    for result in results:
        row = result.row()
        cells = []
        for column in columns:
            value = row.get(column)
            if isinstance(value, float) and not math.isnan(value):
                cells.append(f"{value:.4g}")
            else:
                cells.append(_cell(value))
        rows.append(cells)
    widths = [max(len(c), *(len(r[i]) for r in rows)) for i, c in enumerate(columns)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(columns, widths))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(cell.rjust(w) for cell, w in zip(row, widths)) for row in rows]
    return "\n".join(lines)


def write_table(results: Sequence[TaskResult], path: str | Path) -> Path:
    """Write the results as CSV (axis columns, episodes, mean/std/min/max return, solved)."""
    columns = _columns(results)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for result in results:
            row = result.row()
            writer.writerow([_cell(row.get(column)) for column in columns])
    return path


# ------------------------------------------------------------------------------------- plot
def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges halfway between sorted values (±0.5 or ±half the spacing at the ends)."""
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    middle = (values[:-1] + values[1:]) / 2.0
    return np.concatenate([[values[0] - (middle[0] - values[0])], middle, [values[-1] + (values[-1] - middle[-1])]])


def plot_results(
    space: TaskSpace, tasks: np.ndarray, returns: np.ndarray | Sequence[Any], path: str | Path
) -> Path | None:
    """Draw mean return per task: bars over a 1-D space, a heat map over a 2-D one.

    ``returns`` is either the mean return per task, shape (n,), or per-episode returns, shape
    (n, episodes) (then the bars get ±1 std error bars). Tasks need not form a full grid: cells
    of the heat map no task was played on stay blank. Returns the path written, or None for
    spaces of more than two axes, where the table is the result.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tasks = np.asarray(tasks, dtype=np.float64).reshape(-1, space.dim)
    if len(returns) != tasks.shape[0]:
        raise ValueError(f"{tasks.shape[0]} tasks but {len(returns)} returns")
    per_episode = any(np.ndim(r) > 0 for r in returns)
    # per-episode lists may be ragged (tasks played a different number of times)
    means = np.array([np.mean(r) if np.size(r) else np.nan for r in returns], dtype=np.float64)
    stds = np.array([np.std(r) if np.size(r) else np.nan for r in returns], dtype=np.float64)
    if space.dim > 2:
        return None
    threshold = space.solved_threshold
    target = space.target_task
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if space.dim == 1:
        figure = Figure(figsize=(max(5.0, 0.6 * len(tasks) + 2), 4), layout="constrained")
        FigureCanvasAgg(figure)
        ax = figure.subplots()
        order = np.argsort(tasks[:, 0], kind="stable")
        positions = np.arange(len(order))
        is_target = np.isclose(tasks[order, 0], target[0])
        colors = ["tab:red" if t else "tab:blue" for t in is_target]
        errors = stds[order] if per_episode else None
        ax.bar(positions, means[order], color=colors, yerr=errors, capsize=3 if per_episode else 0)
        ax.set_xticks(positions, [f"{v:g}" for v in tasks[order, 0]])
        for label, target_bar in zip(ax.get_xticklabels(), is_target):
            if target_bar:
                label.set_color("tab:red")
        ax.set_xlabel(space.names[0] + ("  (θ_t in red)" if is_target.any() else ""))
        ax.set_ylabel("mean return" + (" ± std" if per_episode else ""))
        if threshold is not None:
            ax.axhline(threshold, color="0.3", linestyle="--", linewidth=1, label=f"R_S = {threshold:g}")
            ax.legend(loc="best", fontsize="small")
        ax.grid(axis="y", alpha=0.3)
    else:
        xs, ys = np.unique(tasks[:, 0]), np.unique(tasks[:, 1])
        grid = np.full((ys.size, xs.size), np.nan)
        sums = np.zeros_like(grid)
        counts = np.zeros_like(grid)
        for (x, y), mean in zip(tasks, means):
            i, j = np.searchsorted(ys, y), np.searchsorted(xs, x)
            sums[i, j] += mean
            counts[i, j] += 1
        np.divide(sums, counts, out=grid, where=counts > 0)
        figure = Figure(figsize=(max(5.0, 0.5 * xs.size + 3), max(4.0, 0.45 * ys.size + 2)), layout="constrained")
        FigureCanvasAgg(figure)
        ax = figure.subplots()
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), cmap="viridis", shading="flat")
        figure.colorbar(mesh, ax=ax, label="mean return")
        if xs.size * ys.size <= 400:
            finite = grid[np.isfinite(grid)]
            middle = (finite.min() + finite.max()) / 2 if finite.size else 0.0
            for i, y in enumerate(ys):
                for j, x in enumerate(xs):
                    if np.isfinite(grid[i, j]):
                        color = "black" if grid[i, j] > middle else "white"
                        ax.text(x, y, f"{grid[i, j]:.2f}", ha="center", va="center", fontsize=7, color=color)
        x_edges, y_edges = _edges(xs), _edges(ys)
        tx, ty = np.isclose(xs, target[0]), np.isclose(ys, target[1])
        if tx.any() and ty.any():  # outline θ_t's cell rather than cover its number
            j, i = int(np.argmax(tx)), int(np.argmax(ty))
            from matplotlib.patches import Rectangle

            ax.add_patch(
                Rectangle(
                    (x_edges[j], y_edges[i]),
                    x_edges[j + 1] - x_edges[j],
                    y_edges[i + 1] - y_edges[i],
                    fill=False,
                    edgecolor="tab:red",
                    linewidth=2.5,
                    label="θ_t",
                )
            )
        else:
            ax.scatter([target[0]], [target[1]], marker="*", s=160, color="tab:red", edgecolor="white", label="θ_t")
        if xs.size <= 20:
            ax.set_xticks(xs, [f"{v:g}" for v in xs])
        if ys.size <= 20:
            ax.set_yticks(ys, [f"{v:g}" for v in ys])
        ax.set_xlabel(space.names[0])
        ax.set_ylabel(space.names[1])
        title = "mean return per task; θ_t in red"
        ax.set_title(title if threshold is None else f"{title}; R_S = {threshold:g}", fontsize="medium")
    figure.savefig(path, dpi=110)
    return path


# ------------------------------------------------------------------------------ evaluation
class EvaluationError(CurriculumEnvsError, RuntimeError):
    """The checkpoint cannot be evaluated (trainer modules missing, no checkpoint, ...)."""


def check_device(name: Any) -> str:
    """``name`` as a torch device string, or a ValueError naming it and torch's device types
    (torch's own RuntimeError reached the user as a traceback, after the checkpoint was read)."""
    _trainer_modules()  # the learner's stack, with its install hint when it is missing
    from agents_torchrl.trainer import torch_device

    return str(torch_device(name))


def _trainer_modules() -> tuple[Any, Any, Any]:
    """The trainer's checkpoint / models / envs modules, imported only when a model is played."""
    try:
        from agents_torchrl import checkpoint, envs, models
    except ImportError as exc:
        raise EvaluationError(
            f"curate-eval needs the reference learner (agents_torchrl.checkpoint, .models, .envs) and "
            f"torch/torchrl to play a checkpoint; importing them failed: {exc}. "
            "Install with `pip install -e .[torchrl]`."
        ) from exc
    return checkpoint, models, envs


def _preset_for(env_id: str) -> str:
    """The preset a config without one was trained with (the trainer picks it from the env id)."""
    from agents_torchrl.presets import preset_for_env

    return preset_for_env(env_id).name


def evaluate_run(
    run_dir: str | Path,
    tasks: np.ndarray,
    episodes: int = 10,
    device: str = "cpu",
    *,
    seed: int = 0,
    num_envs: int | None = None,
    progress: bool = False,
) -> list[TaskResult]:
    """Play the checkpoint's current stochastic policy for ``episodes`` episodes on each task.

    ``tasks`` has shape (n, dim) (a flat list is read as n tasks on a 1-D space); each is
    validated against the run's task space first, so a typo fails before any env is built.

    The stochastic policy (not its mode) is what training was evaluated with, so these numbers
    are comparable with ``target_return`` in ``metrics.csv``. Episodes are played in the
    parametric env behind the run's env id (no teacher), each on a fresh level seed drawn from
    ``seed``, ``num_envs`` at a time (default: the run's ``eval_envs``, at most 64).
    ``progress`` shows a bar over the episodes on stderr: a grid can take hours (BipedalWalker's
    2-point grid is 1152 tasks of up to 2000 steps each), and without it nothing was printed.
    """
    from agents_torchrl.plots import space_from_config

    checkpoint, models, envs = _trainer_modules()
    device = check_device(device)
    state = checkpoint.load_checkpoint(run_dir)
    config = state.get("config") or {}
    env_id = config.get("env")
    if not env_id:
        raise EvaluationError(f"{RunDir(run_dir).config}: no 'env' entry; cannot rebuild the environment")
    space = space_from_config(config)
    if space is None:
        raise EvaluationError(f"{RunDir(run_dir).config}: no task space recorded and none declared by {env_id!r}")
    tasks = np.asarray(tasks, dtype=np.float64)
    if tasks.ndim < 2:  # [1, 2, 4] on a 1-D space is three tasks; on a wider space, one task
        tasks = tasks.reshape(-1, 1) if space.dim == 1 else tasks.reshape(1, -1)
    validated = np.array([space.validate(task) for task in tasks]).reshape(len(tasks), space.dim)
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if num_envs is not None and (
        isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1
    ):
        raise ValueError(f"num_envs must be a positive integer or None (the run's eval_envs), got {num_envs!r}")
    env_kwargs = dict(config.get("env_kwargs") or {})
    eval_id = envs.evaluation_env_id(env_id)
    total = len(validated) * episodes
    width = max(1, min(total, num_envs or int(config.get("eval_envs") or 16), 64))

    # The specs the network was built for, from the same wrapper stack the trainer uses.
    spec_env = envs.to_torchrl(envs.make_vector_env(eval_id, 1, teacher=None, env_kwargs=env_kwargs))
    try:
        preset = config.get("preset") or _preset_for(env_id)
        agent = models.build_policy(preset, spec_env.observation_spec, spec_env.action_spec, device=device)
        observation_spec = envs.unbatched_observation_spec(spec_env)
    finally:
        spec_env.close()
    try:
        agent.modules.load_state_dict(state["model"]["agent"])
    except RuntimeError as exc:  # shape / key mismatch: a checkpoint from another network
        raise EvaluationError(
            f"{RunDir(run_dir).checkpoint}: the saved agent does not fit the {config.get('preset')!r} network: {exc}"
        ) from None
    agent.modules.eval()
    evaluator = envs.PolicyEvaluator(
        eval_id, width, observation_spec, seed=seed, device=device, env_kwargs=env_kwargs
    ).bind(agent)
    import torch
    from tqdm.auto import tqdm

    bar = tqdm(total=total, unit="episode", desc=Path(run_dir).name, disable=not progress, dynamic_ncols=True)
    try:
        # seeded actions as well as levels, so the same --seed reproduces the table; forked so
        # the caller's global torch RNG is left as it was
        with torch.random.fork_rng(devices=[] if torch.device(device).type == "cpu" else None):
            torch.manual_seed(seed)
            returns = evaluator.play(np.repeat(validated, episodes, axis=0), on_episode_end=bar.update)
            returns = returns.reshape(len(validated), episodes)
    finally:
        bar.close()
        evaluator.close()
    threshold = config.get("solved_threshold")
    threshold = space.solved_threshold if threshold is None else float(threshold)
    return [
        TaskResult(space.as_mapping(task), tuple(float(r) for r in row), solved_threshold=threshold)
        for task, row in zip(validated, returns)
    ]


# ------------------------------------------------------------------------------ entry point
def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="curate-eval",
        description="Evaluate a run's checkpoint on a grid of tasks or on given tasks; write a CSV "
        "table and a figure (bar chart for 1-D task spaces, heat map for 2-D).",
    )
    parser.add_argument("run", type=Path, help="run directory (runs/NAME) with config.json and checkpoint/")
    parser.add_argument(
        "--tasks",
        default="grid",
        help="'grid' (default), or tasks separated by ';' with axis values separated by ',', "
        "e.g. '1;2;4' or '0,0;3,3'; 'target' and 'easiest' are accepted as tasks",
    )
    parser.add_argument(
        "--points",
        type=_positive_int,
        default=DEFAULT_POINTS_PER_AXIS,
        help="grid points per continuous axis (integer axes use every value)",
    )
    parser.add_argument("--episodes", type=_positive_int, default=10, help="episodes per task")
    parser.add_argument("--device", default="cpu", help="torch device for the policy")
    parser.add_argument("--seed", type=int, default=0, help="seed of the evaluation episodes")
    parser.add_argument(
        "--envs", type=_positive_int, default=None, help="envs stepped together (default: the run's eval_envs)"
    )
    parser.add_argument("--out", type=Path, default=None, help="output folder (default: RUN/eval)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _positive_int(text: str) -> int:
    """argparse type of ``--points`` / ``--episodes`` / ``--envs``: 0 or less was accepted silently
    (``--points 0`` on an integer-only space, ``--envs 0`` replaced by a default)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer (at least 1), got {value}")
    return value


def workload_line(run: Path, config: Mapping[str, Any], tasks: int, episodes: int) -> str:
    """What ``curate-eval`` is about to play, said before it starts: ``tasks × episodes`` and
    the env's step limit, so an hours-long grid is not a silent wait."""
    import gymnasium as gym

    env_kwargs = config.get("env_kwargs") or {}
    limit = env_kwargs.get("max_episode_steps") if isinstance(env_kwargs, Mapping) else None
    if limit is None and not (isinstance(env_kwargs, Mapping) and "max_steps" in env_kwargs):
        try:
            from agents_torchrl.envs import evaluation_env_id

            limit = gym.spec(evaluation_env_id(str(config.get("env")))).max_episode_steps
        except Exception:  # noqa: BLE001 - the line is informative only; evaluate_run reports real errors
            pass
    steps = f" of up to {limit} steps each" if limit else ""
    return (
        f"curate-eval: {run}: {tasks} task{'s' if tasks != 1 else ''} × {episodes} "
        f"episode{'s' if episodes != 1 else ''} = {tasks * episodes} episodes{steps}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``curate-eval``; prints the table and the files written."""
    from agents_torchrl.plots import read_config, space_from_config

    parser = _parser()
    args = parser.parse_args(argv)
    try:
        config = read_config(args.run)
        space = space_from_config(config)
        if space is None:
            raise RunFormatError(
                f"{RunDir(args.run).config}: no 'task_space' and env {config.get('env')!r} "
                "could not be built to read it"
            )
        tasks = resolve_tasks(args.tasks, space, args.points)
        check_device(args.device)  # a misspelt --device is said now, not after the checkpoint is read
    except (RunDirectoryError, RunFormatError, InvalidTaskError, EvaluationError, ValueError) as exc:
        print(f"curate-eval: error: {exc}", file=sys.stderr)
        return 1
    out = args.out if args.out is not None else RunDir(args.run).eval
    try:  # before the evaluation, which can take hours: its results must have somewhere to go
        check_writable(out, "curate-eval's table and figure")
    except RunWriteError as exc:
        print(f"curate-eval: error: {exc}; nothing was evaluated (choose another --out)", file=sys.stderr)
        return 1
    print(workload_line(args.run, config, len(tasks), args.episodes), file=sys.stderr, flush=True)
    try:
        results = evaluate_run(
            args.run,
            tasks,
            args.episodes,
            args.device,
            seed=args.seed,
            num_envs=args.envs,
            progress=not args.no_progress,
        )
    except (EvaluationError, CheckpointError, RunDirectoryError, RunFormatError) as exc:
        print(f"curate-eval: error: {exc}", file=sys.stderr)
        return 1
    print(format_table(results))
    try:
        written = [write_table(results, out / "eval.csv")]
        figure = plot_results(space, tasks, [list(r.returns) for r in results], out / "eval.png")
    except OSError as exc:
        print(
            f"curate-eval: error: cannot write the results in {out}: {exc.strerror or exc}; the table above is "
            "all that was kept",
            file=sys.stderr,
        )
        return 1
    if figure is not None:
        written.append(figure)
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
