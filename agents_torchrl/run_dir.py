"""The layout of a run directory, and the one way its files are read and written.

The trainer writes a run directory; ``curate-eval``, ``curate-plot`` and ``curate-experiment``
read it. They name its files through :class:`RunDir` so that a file is spelt once::

    config.json       resolved config, plus the env's task space (``task_space.to_dict()``)
    metrics.csv       one row per PPO update (update, frames, train_return, target_return, fps,
                      curriculum_mean, curriculum_std as JSON lists, losses, ...)
    curriculum.jsonl  one object per update: update, frames, tasks started, mean, std, teacher
    result.json       solved, updates_to_solve, frames_to_solve, updates, frames, target_return, ...
    checkpoint/       model.pt, teacher.json, trainer.json (see agents_torchrl.checkpoint)
    torchrl_logs/     TorchRL CSVLogger output (or TensorBoard events with logger="tensorboard")
    eval/             curate-eval's table and figure

* :func:`read_text`, :func:`read_json_object` (and :func:`decode_text`, :func:`decode_json_object`
  of bytes already read) — UTF-8 text and JSON objects, every failure a :class:`RunFormatError`
  (or the error type a caller asks for) naming the file;
  :func:`read_json_or_none` — the same, with an unreadable file counted as absent.
* :func:`atomic_write_bytes`, :func:`atomic_write_json`, :func:`atomic_write_text` — a file
  replaced whole (temporary file in the same folder, fsync, ``os.replace``), so a reader or a
  kill never sees half of it.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from curriculum_envs.errors import CurriculumEnvsError

__all__ = [
    "RunDir",
    "RunDirectoryError",
    "RunFormatError",
    "decode_text",
    "decode_json_object",
    "read_text",
    "read_json_object",
    "read_json_or_none",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
]


class RunDirectoryError(CurriculumEnvsError, FileNotFoundError):
    """A run directory, or a file it must contain, does not exist. The message names both."""


class RunFormatError(CurriculumEnvsError, ValueError):
    """A run file exists but cannot be used (bad JSON, missing column, no rows)."""


@dataclass(frozen=True)
class RunDir:
    """The paths of one run directory (nothing is read or created by building one)."""

    root: Path

    CONFIG = "config.json"
    METRICS = "metrics.csv"
    CURRICULUM = "curriculum.jsonl"
    RESULT = "result.json"
    CHECKPOINT = "checkpoint"
    MODEL, TEACHER, TRAINER = "model.pt", "teacher.json", "trainer.json"  # inside checkpoint/
    LOGS = "torchrl_logs"
    EVAL = "eval"

    def __init__(self, root: str | Path) -> None:
        object.__setattr__(self, "root", Path(root))

    @property
    def config(self) -> Path:
        return self.root / self.CONFIG

    @property
    def metrics(self) -> Path:
        return self.root / self.METRICS

    @property
    def curriculum(self) -> Path:
        return self.root / self.CURRICULUM

    @property
    def result(self) -> Path:
        return self.root / self.RESULT

    @property
    def checkpoint(self) -> Path:
        return self.root / self.CHECKPOINT

    @property
    def eval(self) -> Path:
        return self.root / self.EVAL

    def has_checkpoint(self) -> bool:
        """Whether a checkpoint has been written (its ``trainer.json`` exists)."""
        return (self.checkpoint / self.TRAINER).is_file()


def decode_text(path: Path, data: bytes, *, error: type[Exception] = RunFormatError) -> str:
    """``data`` (read from ``path``) as UTF-8 text, what the trainer writes.

    A binary file is an ``error`` naming it: ``json.loads(bytes)`` would guess UTF-16/32 from the
    first bytes and report a codec error that names neither the file nor the problem.
    """
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{path}: not valid UTF-8 text (byte offset {exc.start}); is it a file the trainer wrote?"
        ) from None


def decode_json_object(path: Path, data: bytes, *, error: type[Exception] = RunFormatError) -> dict[str, Any]:
    """``data`` (read from ``path``) as a JSON object; not UTF-8, not JSON or not an object is an
    ``error`` naming the file."""
    try:
        value = json.loads(decode_text(path, data, error=error))
    except json.JSONDecodeError as exc:
        raise error(f"{path}: not valid JSON: {exc}") from None
    if not isinstance(value, dict):
        raise error(f"{path}: expected a JSON object, got {type(value).__name__}")
    return value


def read_text(path: Path, *, error: type[Exception] = RunFormatError) -> str:
    """:func:`decode_text` of the file at ``path`` (a missing one is ``FileNotFoundError``)."""
    return decode_text(path, Path(path).read_bytes(), error=error)


def read_json_object(path: Path, *, error: type[Exception] = RunFormatError) -> dict[str, Any]:
    """:func:`decode_json_object` of the file at ``path`` (a missing one is ``FileNotFoundError``:
    callers say what was expected there)."""
    return decode_json_object(path, Path(path).read_bytes(), error=error)


def read_json_or_none(path: Path) -> dict[str, Any] | None:
    """:func:`read_json_object`, with a missing or unreadable file counted as absent (None)."""
    try:
        return read_json_object(path)
    except (OSError, RunFormatError):
        return None


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_json(path: Path, obj: Any) -> bytes:
    """:func:`atomic_write_bytes` of ``obj`` as indented, key-sorted JSON; returns the bytes."""
    data = json.dumps(obj, indent=1, sort_keys=True).encode()
    atomic_write_bytes(path, data)
    return data


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write_bytes` of UTF-8 ``text``."""
    atomic_write_bytes(path, text.encode("utf-8"))
