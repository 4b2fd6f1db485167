"""``curate-plot``: the paper's figure kinds, drawn from one or more run directories.

A run directory (written by the trainer) holds ``config.json``, ``metrics.csv`` (one row per PPO
update), ``curriculum.jsonl`` (the tasks sampled during each update and the teacher's mean/std),
``result.json`` and ``checkpoint/``. From those this module draws:

* **Learning curves** (Fig. 4 / 6 / 11 top): train and target return versus PPO updates and versus
  frames. Several runs are overlaid, grouped by method (the ``teacher`` field of ``result.json``,
  else ``config.json``); each group is drawn as its mean with a min/max (or ±std) band over seeds.
  Curves are aligned on the update index — the unit the paper reports sample efficiency in — and,
  for frames, interpolated onto a common grid, because runs with different batch sizes or early
  stops do not share frame counts.
* **Curriculum time history, 1-D** (Fig. 3a / 11 bottom): the fraction of episodes per θ value per
  update, averaged over blocks of 10 updates ("time average discretization") so long-term trends
  are visible through the sampling noise.
* **Curriculum in a 2-D task space** (Fig. 3b / 14): a heat map of where in Θ tasks were sampled,
  the teacher's mean path over time, and the straight θ_i → θ_t line (θ_i: the curriculum mean
  after the first update; θ_t: the target) — the paper's evidence that CURATE stays target-directed.
* **Per-axis time histories** (any dimension ≥ 2): one heat map of θ over updates per axis.

Everything is computed by pure functions (:func:`load_run`, :func:`aggregate_curves`,
:func:`series_by_method`, :func:`curriculum_history`, :func:`mean_path`) that tests can check
against hand-computed numbers; the drawing functions only lay those results out. Figures are
drawn on :class:`matplotlib.figure.Figure` with the Agg canvas and never through ``pyplot``, so
importing this module changes no global matplotlib state and works without a display.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from curriculum_envs.errors import TaskSpaceError
from curriculum_envs.spaces import TaskSpace

from agents_torchrl.run_dir import RunDir, RunDirectoryError, RunFormatError, read_json_object, read_text

__all__ = [
    "RUN_FILES",
    "RunDirectoryError",
    "RunFormatError",
    "Run",
    "CurveStats",
    "CurriculumHistory",
    "MeanPath",
    "load_run",
    "read_config",
    "read_metrics",
    "read_curriculum",
    "space_from_config",
    "run_label",
    "group_runs",
    "group_by_choices",
    "aggregate_curves",
    "series_by_method",
    "curriculum_history",
    "mean_path",
    "plot_learning_curves",
    "plot_curriculum_1d",
    "plot_curriculum_2d",
    "plot_axis_histories",
    "make_plots",
    "main",
]

RUN_FILES: dict[str, str] = {
    "config": RunDir.CONFIG,
    "metrics": RunDir.METRICS,
    "curriculum": RunDir.CURRICULUM,
    "result": RunDir.RESULT,
}
"""The files of a run directory this module reads (``checkpoint/`` is :mod:`evaluate`'s)."""

REQUIRED_METRICS = ("update", "frames", "train_return", "target_return")
"""Columns of ``metrics.csv`` without which no learning curve can be drawn."""

XAxis = Literal["updates", "frames"]
Spread = Literal["minmax", "std"]

DEFAULT_WINDOW = 10
"""Updates per block of the curriculum's time-average discretization (Figs. 11, 13, 14)."""

MAX_STACKED_VALUES = 12
"""An integer axis with at most this many values is drawn as a stacked area, else a heat map."""

CONTINUOUS_BINS = 20
"""Histogram bins per continuous axis in curriculum heat maps."""


# ---------------------------------------------------------------------------------- reading
@dataclass(eq=False)
class Run:
    """Everything this module reads from one run directory.

    ``metrics`` maps each numeric ``metrics.csv`` column to a float64 array (NaN where a cell is
    empty); ``curriculum_mean`` / ``curriculum_std`` become (n_updates, dim) arrays.
    ``curriculum`` is the list of ``curriculum.jsonl`` records sorted by update (empty when the
    file is absent). ``space`` is None only when neither config.json nor the env declares one.
    """

    path: Path
    config: dict[str, Any]
    metrics: dict[str, np.ndarray]
    curriculum: list[dict[str, Any]] = field(default_factory=list)
    result: dict[str, Any] | None = None
    space: TaskSpace | None = None

    @property
    def name(self) -> str:
        """The run directory's name (the label of its curves)."""
        return self.path.name

    def lookup(self, key: str, default: Any = None) -> Any:
        """A run attribute, preferring result.json (the final word) over config.json."""
        if self.result is not None and key in self.result and self.result[key] is not None:
            return self.result[key]
        return self.config.get(key, default)

    @property
    def teacher(self) -> str:
        """The teacher the run trained with (``"unknown"`` if its config does not say)."""
        return str(self.lookup("teacher", "unknown"))


def _require_file(run_dir: Path, key: str) -> Path:
    path = run_dir / RUN_FILES[key]
    if not path.is_file():
        present = sorted(p.name for p in run_dir.iterdir()) if run_dir.is_dir() else []
        raise RunDirectoryError(
            f"{run_dir}: expected {RUN_FILES[key]} in the run directory but it is missing "
            f"(found: {present or 'nothing'}); is this a run directory written by the trainer?"
        )
    return path


def read_config(run_dir: str | Path) -> dict[str, Any]:
    """``config.json`` of a run, or :class:`RunDirectoryError` naming the path and the file."""
    run_dir = _check_run_dir(run_dir)
    return read_json_object(_require_file(run_dir, "config"))


def _check_run_dir(run_dir: str | Path) -> Path:
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise RunDirectoryError(
            f"{run_dir}: run directory does not exist (expected a directory with "
            f"{RUN_FILES['config']} and {RUN_FILES['metrics']})"
        )
    if not run_dir.is_dir():
        raise RunDirectoryError(f"{run_dir}: expected a run directory, found a file")
    return run_dir


def space_from_config(config: Mapping[str, Any]) -> TaskSpace | None:
    """The run's task space: config["task_space"], else the env's declared one, else None.

    The fallback to ``gymnasium.make(env)`` exists for configs written before the trainer
    recorded the space; it is tried only when needed because building an env is slow.
    """
    raw = config.get("task_space")
    if isinstance(raw, Mapping):
        try:
            return TaskSpace.from_dict(raw)
        except TaskSpaceError as exc:
            raise RunFormatError(f"config.json: 'task_space' is not a valid task space: {exc}") from None
    env_id = config.get("env")
    if not env_id:
        return None
    try:
        import gymnasium

        import curriculum_envs  # noqa: F401  (registers the environments)

        # a curriculum id wraps a parametric one (spec kwarg base_id); building that is cheaper
        # and needs no teacher
        spec_kwargs = gymnasium.spec(env_id).kwargs or {}
        env = gymnasium.make(str(spec_kwargs.get("base_id", env_id)))
        try:
            space = env.unwrapped.metadata.get("task_space")
        finally:
            env.close()
    except Exception:  # any failure means "unknown"; plots that need the space are skipped
        return None
    if isinstance(space, TaskSpace):
        return space
    if isinstance(space, Mapping):
        return TaskSpace.from_dict(space)
    return None


def _parse_cell(value: str | None) -> Any:
    if value is None:
        return math.nan
    value = value.strip()
    if value == "" or value.lower() in ("nan", "none", "null"):
        return math.nan
    if value[0] == "[":
        try:
            return [math.nan if v is None else float(v) for v in json.loads(value)]
        except (json.JSONDecodeError, TypeError, ValueError):
            return math.nan
    try:
        return float(value)
    except ValueError:
        return value


def _check_numeric(path: Path, column: str, cells: Sequence[Any]) -> None:
    """Raise :class:`RunFormatError` naming the row, column and value of a text cell in a
    numeric column (one that holds a number elsewhere, or a column plots need).

    Dropping such a column as a "text column" would report the run as having ``no column
    'train_return'`` although the header has it, so the bad cell is named instead.
    """
    text = [(i, c) for i, c in enumerate(cells) if isinstance(c, str)]
    if not text or (len(text) == len(cells) and column not in REQUIRED_METRICS):
        return  # all numbers, or a genuine text column (none are expected; nothing plots them)
    i, value = text[0]
    more = f" (and {len(text) - 1} more row(s))" if len(text) > 1 else ""
    raise RunFormatError(f"{path}: row {i + 1} (line {i + 2}), column {column!r}: {value!r} is not a number{more}")


def read_metrics(path: str | Path) -> dict[str, np.ndarray]:
    """Read ``metrics.csv`` into float64 columns (list-valued columns become 2-D arrays).

    Rows are sorted by ``update``. Raises :class:`RunFormatError` naming the file when a column in
    :data:`REQUIRED_METRICS` is absent or the file has no rows (the run has not finished an update),
    and naming the row, column and value when a numeric column holds text.
    """
    path = Path(path)
    with io.StringIO(read_text(path), newline="") as handle:
        reader = csv.DictReader(handle)
        columns = list(reader.fieldnames or [])
        rows = [{k: _parse_cell(v) for k, v in row.items() if k is not None} for row in reader]
    missing = [c for c in REQUIRED_METRICS if c not in columns]
    if missing:
        raise RunFormatError(f"{path}: missing column(s) {missing}; found {columns}")
    if not rows:
        raise RunFormatError(f"{path}: has a header but no rows (no PPO update has finished yet?)")
    metrics: dict[str, np.ndarray] = {}
    for column in columns:
        cells = [row.get(column, math.nan) for row in rows]
        _check_numeric(path, column, cells)
        if any(isinstance(c, list) for c in cells):
            width = max(len(c) for c in cells if isinstance(c, list))
            metrics[column] = np.array(
                [c if isinstance(c, list) and len(c) == width else [math.nan] * width for c in cells],
                dtype=np.float64,
            )
        elif all(isinstance(c, float) for c in cells):
            metrics[column] = np.array(cells, dtype=np.float64)
        # text columns (none are expected) are dropped: nothing here plots them
    order = np.argsort(metrics["update"], kind="stable")
    return {k: v[order] for k, v in metrics.items()}


def read_curriculum(path: str | Path) -> list[dict[str, Any]]:
    """Read ``curriculum.jsonl``: one record per update, sorted by update; blank lines skipped."""
    path = Path(path)
    records = []
    for number, line in enumerate(read_text(path).splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise RunFormatError(f"{path}:{number}: not valid JSON: {exc}") from None
        if not isinstance(record, dict) or "update" not in record:
            raise RunFormatError(f"{path}:{number}: expected an object with an 'update' key")
        records.append(record)
    records.sort(key=lambda r: r["update"])
    return records


def load_run(run_dir: str | Path, *, need_curriculum: bool = False) -> Run:
    """Read a run directory.

    ``config.json`` and ``metrics.csv`` are required; ``result.json`` is optional (a run still in
    progress has none) and so is ``curriculum.jsonl`` unless ``need_curriculum``. Every error
    names the directory and the file it expected.
    """
    run_dir = _check_run_dir(run_dir)
    config = read_json_object(_require_file(run_dir, "config"))
    metrics = read_metrics(_require_file(run_dir, "metrics"))
    result_path = run_dir / RUN_FILES["result"]
    result = read_json_object(result_path) if result_path.is_file() else None
    curriculum_path = run_dir / RUN_FILES["curriculum"]
    if need_curriculum:
        _require_file(run_dir, "curriculum")
    curriculum = read_curriculum(curriculum_path) if curriculum_path.is_file() else []
    return Run(
        path=run_dir,
        config=config,
        metrics=metrics,
        curriculum=curriculum,
        result=result,
        space=space_from_config(config),
    )


# ------------------------------------------------------------------------------ aggregation
def run_label(run: Run, keys: Sequence[str] = ("teacher",)) -> str:
    """The method a run belongs to: the values of ``keys`` (result.json, else config.json)."""
    parts = []
    for key in keys:
        value = run.lookup(key, None)
        parts.append("unknown" if value is None else str(value))
    if len(keys) == 1:
        return parts[0]
    return ", ".join(f"{k}={v}" for k, v in zip(keys, parts))


def group_runs(runs: Iterable[Run], keys: Sequence[str] = ("teacher",)) -> dict[str, list[Run]]:
    """Runs grouped by :func:`run_label`, groups in sorted order so colours are stable."""
    groups: dict[str, list[Run]] = {}
    for run in runs:
        groups.setdefault(run_label(run, keys), []).append(run)
    return dict(sorted(groups.items()))


@dataclass(frozen=True, eq=False)
class CurveStats:
    """One method's learning curve over seeds.

    ``mean``/``low``/``high`` are over the runs that have a value at each x (``count`` of them),
    so a run that stopped early (solved) leaves the statistics of the later points to the others.
    ``low``/``high`` are the min/max or mean ∓ std (population, ddof=0) per :attr:`spread`.
    """

    label: str
    x: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    count: np.ndarray
    runs: tuple[str, ...]
    spread: str


def _finite_xy(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = np.isfinite(x) & np.isfinite(y)
    return x[keep], y[keep]


def aggregate_curves(
    runs: Sequence[Run],
    y: str = "target_return",
    x: XAxis = "updates",
    *,
    spread: Spread = "minmax",
    grid: np.ndarray | None = None,
    num_points: int = 200,
    label: str = "",
) -> CurveStats:
    """Mean and spread of metric ``y`` across ``runs``.

    ``x="updates"``: runs are aligned on the ``update`` column (the union of all updates is the
    x axis). ``x="frames"``: each run is linearly interpolated onto ``grid`` (default:
    ``num_points`` points from the smallest first to the largest last frame count); a run
    contributes nothing outside its own frame range, so there is no extrapolation.
    Non-finite values (an update without a target evaluation) are skipped.
    """
    if not runs:
        raise ValueError("aggregate_curves needs at least one run")
    if spread not in ("minmax", "std"):
        raise ValueError(f"spread must be 'minmax' or 'std', got {spread!r}")
    for run in runs:
        if y not in run.metrics:
            raise RunFormatError(f"{run.path / RUN_FILES['metrics']}: no column {y!r}")
    pairs = []
    key = {"updates": "update", "frames": "frames"}.get(x)
    if key is None:
        raise ValueError(f"x must be 'updates' or 'frames', got {x!r}")
    for run in runs:
        pairs.append(_finite_xy(run.metrics[key], run.metrics[y]))
    if x == "updates":
        xs = np.unique(np.concatenate([p[0] for p in pairs]))
        table = np.full((len(runs), xs.size), np.nan)
        for row, (ux, uy) in enumerate(pairs):
            table[row, np.searchsorted(xs, ux)] = uy
    else:
        if grid is None:
            starts = [p[0].min() for p in pairs if p[0].size]
            ends = [p[0].max() for p in pairs if p[0].size]
            grid = np.linspace(min(starts), max(ends), num_points) if starts else np.array([])
        xs = np.asarray(grid, dtype=np.float64)
        table = np.full((len(runs), xs.size), np.nan)
        for row, (fx, fy) in enumerate(pairs):
            if fx.size == 0:
                continue
            order = np.argsort(fx, kind="stable")
            fx, fy = fx[order], fy[order]
            inside = (xs >= fx[0]) & (xs <= fx[-1])
            table[row, inside] = np.interp(xs[inside], fx, fy)
    present = np.isfinite(table)
    count = present.sum(axis=0)
    safe = np.where(present, table, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, safe.sum(axis=0) / np.maximum(count, 1), np.nan)
        if spread == "minmax":
            low = np.where(count > 0, np.where(present, table, np.inf).min(axis=0), np.nan)
            high = np.where(count > 0, np.where(present, table, -np.inf).max(axis=0), np.nan)
        else:
            var = np.where(present, (table - mean) ** 2, 0.0).sum(axis=0) / np.maximum(count, 1)
            std = np.where(count > 0, np.sqrt(var), np.nan)
            low, high = mean - std, mean + std
    return CurveStats(
        label=label,
        x=xs,
        mean=mean,
        low=low,
        high=high,
        count=count,
        runs=tuple(run.name for run in runs),
        spread=spread,
    )


def series_by_method(
    runs: Sequence[Run],
    y: str = "target_return",
    x: XAxis = "updates",
    *,
    spread: Spread = "minmax",
    keys: Sequence[str] = ("teacher",),
    grid: np.ndarray | None = None,
    num_points: int = 200,
) -> dict[str, CurveStats]:
    """``{method: CurveStats}``: the series the learning-curve figures draw, one per method."""
    return {
        label: aggregate_curves(group, y, x, spread=spread, grid=grid, num_points=num_points, label=label)
        for label, group in group_runs(runs, keys).items()
    }


# ------------------------------------------------------------------------------- curriculum
def _record_tasks(record: Mapping[str, Any], dim: int) -> np.ndarray:
    tasks = record.get("tasks") or []
    array = np.asarray(tasks, dtype=np.float64)
    return array.reshape(-1, dim) if array.size else np.empty((0, dim))


def _record_mean(record: Mapping[str, Any], dim: int) -> np.ndarray:
    """The teacher's curriculum mean for an update, else the mean of the tasks it sampled."""
    mean = record.get("mean")
    if mean is not None:
        array = np.asarray([math.nan if m is None else m for m in np.ravel(mean)], dtype=np.float64)
        if array.size == dim and np.isfinite(array).all():
            return array
    tasks = _record_tasks(record, dim)
    return tasks.mean(axis=0) if len(tasks) else np.full(dim, np.nan)


def _blocks(n: int, window: int) -> list[slice]:
    if window < 1:
        raise ValueError(f"window must be a positive number of updates, got {window}")
    return [slice(start, min(start + window, n)) for start in range(0, n, window)]


def _axis_bins(space: TaskSpace, axis: int, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """(value centres, bin edges) for one axis: one bin per integer value, else ``bins`` bins."""
    low, high = space.low[axis], space.high[axis]
    if space.integer_mask[axis]:
        values = np.arange(low, high + 1.0)
        return values, np.append(values - 0.5, values[-1] + 0.5)
    if high == low:
        return np.array([low]), np.array([low - 0.5, low + 0.5])
    edges = np.linspace(low, high, bins + 1)
    return (edges[:-1] + edges[1:]) / 2.0, edges


@dataclass(frozen=True, eq=False)
class CurriculumHistory:
    """Fraction of episodes per θ bin of one axis, per block of ``window`` updates.

    ``fractions[b, j]`` is the average, over the updates of block ``b`` that sampled any task, of
    the fraction of that update's episodes whose θ fell in bin ``j``; rows sum to 1 (or are NaN
    for a block with no episodes). ``update_edges`` bound each block in update numbers for heat
    maps; ``updates`` is each block's mean update number for line/area plots.
    """

    axis: str
    values: np.ndarray
    value_edges: np.ndarray
    updates: np.ndarray
    update_edges: np.ndarray
    fractions: np.ndarray
    mean: np.ndarray
    window: int


def curriculum_history(
    run: Run, axis: int = 0, *, window: int = DEFAULT_WINDOW, bins: int = CONTINUOUS_BINS
) -> CurriculumHistory:
    """The time history of the curriculum on one axis (the paper's Fig. 3a / 11 bottom)."""
    space = _need_space(run)
    if not run.curriculum:
        raise RunDirectoryError(
            f"{run.path}: expected {RUN_FILES['curriculum']} with one record per update to draw the curriculum"
        )
    values, edges = _axis_bins(space, axis, bins)
    per_update = []
    means = []
    updates = []
    for record in run.curriculum:
        tasks = _record_tasks(record, space.dim)[:, axis]
        counts, _ = np.histogram(np.clip(tasks, edges[0], edges[-1]), bins=edges)
        per_update.append(counts / counts.sum() if counts.sum() else np.full(values.size, np.nan))
        means.append(_record_mean(record, space.dim)[axis])
        updates.append(float(record["update"]))
    per_update_arr = np.array(per_update)
    means_arr = np.array(means)
    updates_arr = np.array(updates)
    block_slices = _blocks(len(updates_arr), window)
    fractions = np.full((len(block_slices), values.size), np.nan)
    block_mean = np.full(len(block_slices), np.nan)
    for b, block in enumerate(block_slices):
        rows = per_update_arr[block]
        filled = rows[np.isfinite(rows).all(axis=1)]
        if len(filled):
            fractions[b] = filled.mean(axis=0)
        finite = means_arr[block][np.isfinite(means_arr[block])]
        if finite.size:
            block_mean[b] = finite.mean()
    starts = np.array([updates_arr[s][0] for s in block_slices])
    ends = np.array([updates_arr[s][-1] for s in block_slices])
    update_edges = np.append(starts - 0.5, ends[-1] + 0.5)
    return CurriculumHistory(
        axis=space.names[axis],
        values=values,
        value_edges=edges,
        updates=np.array([updates_arr[s].mean() for s in block_slices]),
        update_edges=update_edges,
        fractions=fractions,
        mean=block_mean,
        window=window,
    )


@dataclass(frozen=True, eq=False)
class MeanPath:
    """The curriculum's mean task over time, block-averaged, with its start θ_i and target θ_t.

    ``theta_i`` is the curriculum mean after the first update (the first record), not the
    block-averaged first point, matching the paper's θ_i → θ_t reference line.
    """

    updates: np.ndarray
    path: np.ndarray
    theta_i: np.ndarray
    theta_t: np.ndarray
    window: int


def mean_path(run: Run, *, window: int = DEFAULT_WINDOW) -> MeanPath:
    """The mean task of the curriculum per block of ``window`` updates (Fig. 3b / 14)."""
    space = _need_space(run)
    if not run.curriculum:
        raise RunDirectoryError(
            f"{run.path}: expected {RUN_FILES['curriculum']} with one record per update to draw the curriculum"
        )
    means = np.array([_record_mean(r, space.dim) for r in run.curriculum])
    updates = np.array([float(r["update"]) for r in run.curriculum])
    block_slices = _blocks(len(updates), window)
    path = np.full((len(block_slices), space.dim), np.nan)
    for b, block in enumerate(block_slices):
        rows = means[block]
        rows = rows[np.isfinite(rows).all(axis=1)]
        if len(rows):
            path[b] = rows.mean(axis=0)
    return MeanPath(
        updates=np.array([updates[s].mean() for s in block_slices]),
        path=path,
        theta_i=means[0],
        theta_t=space.target_task,
        window=window,
    )


def _need_space(run: Run) -> TaskSpace:
    if run.space is None:
        raise RunFormatError(
            f"{run.path / RUN_FILES['config']}: no 'task_space' recorded and the env "
            f"{run.config.get('env')!r} could not be built to read its space"
        )
    return run.space


def _all_tasks(run: Run, dim: int) -> np.ndarray:
    chunks = [_record_tasks(r, dim) for r in run.curriculum]
    return np.concatenate(chunks) if chunks else np.empty((0, dim))


# ---------------------------------------------------------------------------------- drawing
def _figure(width: float, height: float) -> Figure:
    figure = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    return path


def _colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def _threshold(runs: Sequence[Run]) -> float | None:
    for run in runs:
        if run.space is not None and run.space.solved_threshold is not None:
            return run.space.solved_threshold
    return None


def plot_learning_curves(
    runs: Sequence[Run],
    path: str | Path,
    x: XAxis = "updates",
    *,
    spread: Spread = "minmax",
    keys: Sequence[str] = ("teacher",),
) -> Path:
    """Train (left) and target (right) return versus ``x``, one mean ± spread band per method."""
    figure = _figure(11, 4)
    axes = figure.subplots(1, 2, sharex=True)
    threshold = _threshold(runs)
    for ax, metric, title in zip(axes, ("train_return", "target_return"), ("Training tasks", "Target task θ_t")):
        series = series_by_method(runs, metric, x, spread=spread, keys=keys)
        for (label, stats), color in zip(series.items(), _colors(len(series))):
            n = len(stats.runs)
            ax.plot(stats.x, stats.mean, color=color, label=f"{label} (n={n})")
            if n > 1:
                ax.fill_between(stats.x, stats.low, stats.high, color=color, alpha=0.2, linewidth=0)
        if threshold is not None and metric == "target_return":
            ax.axhline(threshold, color="0.4", linestyle="--", linewidth=1, label=f"R_S = {threshold:g}")
        ax.set_title(title)
        ax.set_xlabel("PPO updates" if x == "updates" else "frames")
        ax.set_ylabel("return")
        ax.grid(alpha=0.3)
    band = "min/max" if spread == "minmax" else "±1 std"
    axes[1].legend(loc="best", fontsize="small", title=f"mean, band = {band} over seeds", title_fontsize="small")
    return _save(figure, Path(path))


def _draw_return_history(ax: Any, run: Run) -> None:
    metrics = run.metrics
    ax.plot(*_finite_xy(metrics["update"], metrics["train_return"]), label="train")
    ax.plot(*_finite_xy(metrics["update"], metrics["target_return"]), label="target θ_t")
    threshold = _threshold([run])
    if threshold is not None:
        ax.axhline(threshold, color="0.4", linestyle="--", linewidth=1, label=f"R_S = {threshold:g}")
    ax.set_ylabel("return")
    ax.set_title(f"{run.name}: {run.teacher}")
    ax.legend(loc="best", fontsize="small")
    ax.grid(alpha=0.3)


def _draw_history(ax: Any, figure: Figure, history: CurriculumHistory, integer: bool) -> None:
    if integer and history.values.size <= MAX_STACKED_VALUES:
        # piecewise-constant stacked areas over each block's update range: the blocks are a
        # discretization, so interpolating between block centres would invent transitions
        cumulative = np.cumsum(np.nan_to_num(history.fractions), axis=1)
        cumulative = np.vstack([cumulative, cumulative[-1:]])  # step="post" needs the last edge
        lower = np.zeros(len(history.update_edges))
        for j, (value, color) in enumerate(zip(history.values, _colors(history.values.size))):
            upper = cumulative[:, j]
            ax.fill_between(
                history.update_edges,
                lower,
                upper,
                step="post",
                color=color,
                alpha=0.85,
                linewidth=0,
                label=f"{history.axis} = {value:g}",
            )
            lower = upper
        ax.set_xlim(history.update_edges[0], history.update_edges[-1])
        ax.set_ylim(0, 1)
        ax.set_ylabel("fraction of episodes")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    else:
        mesh = ax.pcolormesh(
            history.update_edges,
            history.value_edges,
            np.ma.masked_invalid(history.fractions.T),
            cmap="viridis",
            shading="flat",
        )
        ax.plot(history.updates, history.mean, color="white", linewidth=1.5, label="curriculum mean")
        figure.colorbar(mesh, ax=ax, label="fraction of episodes")
        ax.set_ylabel(history.axis)
        ax.legend(loc="upper left", fontsize="small")


def _blocks_label(window: int) -> str:
    return f"PPO updates (curriculum averaged over blocks of {window})"


def plot_curriculum_1d(run: Run, path: str | Path, *, window: int = DEFAULT_WINDOW) -> Path:
    """Fig. 11 for one run: return history (top) and the curriculum time history (bottom)."""
    space = _need_space(run)
    history = curriculum_history(run, 0, window=window)
    figure = _figure(9, 6.5)
    top, bottom = figure.subplots(2, 1, sharex=True, height_ratios=[1, 1.3])
    _draw_return_history(top, run)
    _draw_history(bottom, figure, history, bool(space.integer_mask[0]))
    bottom.set_xlabel(_blocks_label(window))
    return _save(figure, Path(path))


def plot_curriculum_2d(
    run: Run, path: str | Path, *, window: int = DEFAULT_WINDOW, axes: tuple[int, int] = (0, 1)
) -> Path:
    """Fig. 3b / 14 for one run: where in Θ tasks were sampled, the mean path and θ_i → θ_t."""
    space = _need_space(run)
    i, j = axes
    tasks = _all_tasks(run, space.dim)
    _, x_edges = _axis_bins(space, i, CONTINUOUS_BINS)
    _, y_edges = _axis_bins(space, j, CONTINUOUS_BINS)
    counts, _, _ = np.histogram2d(
        np.clip(tasks[:, i], x_edges[0], x_edges[-1]),
        np.clip(tasks[:, j], y_edges[0], y_edges[-1]),
        bins=[x_edges, y_edges],
    )
    density = counts / counts.sum() if counts.sum() else counts
    track = mean_path(run, window=window)
    figure = _figure(7.5, 6)
    ax = figure.subplots()
    mesh = ax.pcolormesh(x_edges, y_edges, density.T, cmap="Greys", shading="flat")
    figure.colorbar(mesh, ax=ax, label="fraction of sampled tasks")
    ax.plot(track.path[:, i], track.path[:, j], color="tab:blue", linewidth=1, alpha=0.7)
    points = ax.scatter(track.path[:, i], track.path[:, j], c=track.updates, cmap="viridis", s=18, zorder=3)
    figure.colorbar(points, ax=ax, label=f"PPO update (mean over blocks of {window})")
    ax.plot(
        [track.theta_i[i], track.theta_t[i]],
        [track.theta_i[j], track.theta_t[j]],
        color="tab:red",
        linestyle="--",
        linewidth=1.2,
        label="θ_i → θ_t",
    )
    ax.scatter([track.theta_i[i]], [track.theta_i[j]], marker="o", color="tab:red", s=50, zorder=4, label="θ_i")
    ax.scatter([track.theta_t[i]], [track.theta_t[j]], marker="*", color="tab:red", s=140, zorder=4, label="θ_t")
    ax.set_xlim(x_edges[0], x_edges[-1])
    ax.set_ylim(y_edges[0], y_edges[-1])
    ax.set_xlabel(space.names[i])
    ax.set_ylabel(space.names[j])
    ax.set_title(f"{run.name}: {run.teacher} curriculum")
    ax.legend(loc="best", fontsize="small")
    return _save(figure, Path(path))


def plot_axis_histories(run: Run, path: str | Path, *, window: int = DEFAULT_WINDOW) -> Path:
    """Return history plus one θ-over-updates heat map per axis (any dimension)."""
    space = _need_space(run)
    figure = _figure(9, 2.4 * (space.dim + 1))
    axes = np.atleast_1d(figure.subplots(space.dim + 1, 1, sharex=True))
    _draw_return_history(axes[0], run)
    for axis in range(space.dim):
        history = curriculum_history(run, axis, window=window)
        # always a heat map here: stacked areas do not compare well across stacked panels
        _draw_history(axes[axis + 1], figure, history, integer=False)
    axes[-1].set_xlabel(_blocks_label(window))
    return _save(figure, Path(path))


# ------------------------------------------------------------------------------ entry point
def _unique_names(runs: Sequence[Run]) -> list[str]:
    names = [run.name for run in runs]
    if len(set(names)) == len(names):
        return names
    # same leaf name in different parents (runs/a/seed0, runs/b/seed0): add the parent
    return [f"{run.path.parent.name}_{run.name}" if names.count(run.name) > 1 else run.name for run in runs]


def make_plots(
    runs: Sequence[Run],
    out_dir: str | Path,
    *,
    window: int = DEFAULT_WINDOW,
    spread: Spread = "minmax",
    keys: Sequence[str] = ("teacher",),
    warn: Any = None,
) -> list[Path]:
    """Write every figure kind the runs support into ``out_dir``; return the paths written.

    Learning curves overlay all runs. Curriculum figures are per run (file names prefixed with
    the run name when there are several); a run without ``curriculum.jsonl`` or task space gets
    a message through ``warn`` (a callable taking a string) instead of those figures.
    """
    out = Path(out_dir)
    written = [
        plot_learning_curves(runs, out / "returns_vs_updates.png", "updates", spread=spread, keys=keys),
        plot_learning_curves(runs, out / "returns_vs_frames.png", "frames", spread=spread, keys=keys),
    ]
    prefixes = [""] if len(runs) == 1 else [f"{name}_" for name in _unique_names(runs)]
    for run, prefix in zip(runs, prefixes):
        if not run.curriculum or run.space is None:
            if warn is not None:
                reason = (
                    f"{RUN_FILES['curriculum']} is missing or empty"
                    if not run.curriculum
                    else f"no task space in {RUN_FILES['config']}"
                )
                warn(f"{run.path}: {reason}; skipping its curriculum plots")
            continue
        if run.space.dim == 1:
            written.append(plot_curriculum_1d(run, out / f"{prefix}curriculum.png", window=window))
        else:
            if run.space.dim == 2:
                written.append(plot_curriculum_2d(run, out / f"{prefix}curriculum.png", window=window))
            written.append(plot_axis_histories(run, out / f"{prefix}curriculum_axes.png", window=window))
    return written


def group_by_choices(runs: Sequence[Run]) -> list[str]:
    """The keys ``--group-by`` accepts for these runs: config.json / result.json entries with a
    plain value (text, number, bool), sorted. A key no run has would label every run
    "unknown" and draw one meaningless group, so ``curate-plot`` refuses it with this list."""
    keys = set()
    for run in runs:
        for source in (run.config, run.result or {}):
            keys.update(k for k, v in source.items() if v is None or isinstance(v, (str, int, float, bool)))
    return sorted(keys)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="curate-plot",
        description="Draw learning curves and curriculum histories (the CURATE paper's figure kinds) "
        "from one or more run directories.",
    )
    parser.add_argument("runs", nargs="+", type=Path, help="run directories (runs/NAME)")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: RUN/plots for one run, ./plots for several)",
    )
    parser.add_argument(
        "--window", type=int, default=DEFAULT_WINDOW, help="updates per block of the curriculum's time average"
    )
    parser.add_argument(
        "--spread", choices=("minmax", "std"), default="minmax", help="band drawn around each method's mean"
    )
    parser.add_argument(
        "--group-by",
        default="teacher",
        help="comma-separated result/config keys that define a method (default: teacher)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``curate-plot``; prints each PNG written, returns the exit status
    (0; 1 for a run directory that cannot be read; 2 for a usage error such as an unknown --group-by key)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.window < 1:
        parser.error(f"--window must be at least 1, got {args.window}")
    keys = tuple(k.strip() for k in args.group_by.split(",") if k.strip()) or ("teacher",)
    try:
        runs = [load_run(path) for path in args.runs]
        unknown = [key for key in keys if not any(key in run.config or key in (run.result or {}) for run in runs)]
        if unknown:
            print(
                f"curate-plot: error: --group-by {', '.join(map(repr, unknown))}: no run's config.json or "
                f"result.json has {'that key' if len(unknown) == 1 else 'these keys'}; choices: "
                f"{', '.join(group_by_choices(runs))}",
                file=sys.stderr,
            )
            return 2
        out = args.out if args.out is not None else (runs[0].path / "plots" if len(runs) == 1 else Path("plots"))
        written = make_plots(
            runs,
            out,
            window=args.window,
            spread=args.spread,
            keys=keys,
            warn=lambda message: print(f"curate-plot: warning: {message}", file=sys.stderr),
        )
    except (RunDirectoryError, RunFormatError) as exc:
        print(f"curate-plot: error: {exc}", file=sys.stderr)
        return 1
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
