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
* :class:`RunLock` — one process at a time writes a run directory (``.lock`` names it); a lock
  left by a process that no longer runs is taken over.
* :func:`check_writable` — a run directory that cannot be written fails before any work.
* :func:`atomic_write_bytes`, :func:`atomic_write_json`, :func:`atomic_write_text` — a file
  replaced whole (temporary file in the same folder, fsync, ``os.replace``), so a reader or a
  kill never sees half of it.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from curriculum_envs.errors import CurriculumEnvsError

__all__ = [
    "RunDir",
    "RunDirectoryError",
    "RunFormatError",
    "RunLock",
    "RunLockedError",
    "RunWriteError",
    "check_writable",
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
    CHECKPOINT_NEW, CHECKPOINT_PREVIOUS = ".checkpoint.new", ".checkpoint.previous"  # during a save
    LOCK = ".lock"
    LOGS = "torchrl_logs"
    EVAL = "eval"

    def __init__(self, root: str | Path) -> None:
        object.__setattr__(self, "root", Path(root))

    @property
    def config(self) -> Path:
        """``config.json``: the resolved config and the task space, what ``--resume`` and the readers rebuild the run from."""
        return self.root / self.CONFIG

    @property
    def metrics(self) -> Path:
        """``metrics.csv``: one row per PPO update, the table ``curate-plot`` and the experiment read."""
        return self.root / self.METRICS

    @property
    def curriculum(self) -> Path:
        """``curriculum.jsonl``: one object per update with the tasks the teacher started and its state."""
        return self.root / self.CURRICULUM

    @property
    def result(self) -> Path:
        """``result.json``: whether and when θ_t was solved, written when the run ends."""
        return self.root / self.RESULT

    @property
    def checkpoint(self) -> Path:
        """``checkpoint/``: the last complete checkpoint (weights, teacher state, ``trainer.json``)."""
        return self.root / self.CHECKPOINT

    @property
    def lock(self) -> Path:
        """``.lock``: names the one process writing this run (:class:`RunLock`)."""
        return self.root / self.LOCK

    @property
    def eval(self) -> Path:
        """``eval/``: where ``curate-eval`` writes its table and figure unless told otherwise."""
        return self.root / self.EVAL

    @property
    def checkpoint_new(self) -> Path:
        """``.checkpoint.new/``: the checkpoint being written, renamed to ``checkpoint/`` once complete."""
        return self.root / self.CHECKPOINT_NEW

    @property
    def checkpoint_previous(self) -> Path:
        """``.checkpoint.previous/``: the checkpoint being replaced, kept until the new one is in place."""
        return self.root / self.CHECKPOINT_PREVIOUS

    def checkpoint_folder(self) -> Path | None:
        """The folder holding the run's complete checkpoint: ``checkpoint/``, or the previous one
        while a save is between its two renames (or was killed there); None before the first."""
        for folder in (self.checkpoint, self.checkpoint_previous):
            if (folder / self.TRAINER).is_file():
                return folder
        return None

    def has_checkpoint(self) -> bool:
        """Whether a checkpoint has been written."""
        return self.checkpoint_folder() is not None

    def saved_update(self) -> int | None:
        """The PPO update of the checkpoint on disk (its ``trainer.json``, unverified), or None."""
        folder = self.checkpoint_folder()
        record = None if folder is None else read_json_or_none(folder / self.TRAINER)
        updates = None if record is None else record.get("updates")
        return updates if isinstance(updates, int) and not isinstance(updates, bool) else None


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


class RunLockedError(CurriculumEnvsError, OSError):
    """Another live process writes this run directory; the message names it."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class RunWriteError(CurriculumEnvsError, OSError):
    """A run's files cannot be written (read-only folder, no permission, full disk)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, under another user
        return True
    except OSError:
        return False
    return True


class RunLock:
    """Exclusive ownership of a run directory by this process, recorded in its ``.lock`` file.

    Acquire with :meth:`acquire`; :meth:`release` (or a ``with`` block) gives it back. The file is
    JSON naming the owner (pid, host, command, start time) so the refusal can say who runs there.
    It is created whole (written aside, then hard-linked into place, which fails if it exists),
    so a second process never reads half of it. A lock whose process is gone (killed, crashed)
    is taken over with a note in :attr:`notes`; one held on another host cannot be checked and
    is refused (delete the file if that run is over).
    """

    def __init__(self, path: Path, owner: dict[str, Any], notes: list[str]) -> None:
        self.path = path  #: the ``.lock`` file
        self.owner = owner  #: what the file records about this process: pid, host, command, start time
        self.notes = notes  #: one line per lock taken over from a dead process (for the run's log)

    @classmethod
    def acquire(cls, run_dir: str | Path) -> RunLock:
        """Take the lock of ``run_dir`` (created if missing) for this process.

        Raises :class:`RunLockedError` naming the holder when a live process on this host, or any
        process on another host, holds it; a lock left by a dead process is taken over.
        """
        paths = RunDir(run_dir)
        paths.root.mkdir(parents=True, exist_ok=True)
        owner = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "command": " ".join([os.path.basename(sys.argv[0] or "python"), *sys.argv[1:]]),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        notes: list[str] = []
        for _ in range(3):
            if _create_whole(paths.lock, json.dumps(owner).encode()):
                return cls(paths.lock, owner, notes)
            holder = read_json_or_none(paths.lock)
            if holder is None:  # unreadable: edited by hand, or a file system without hard links mid-write
                age = time.time() - _mtime(paths.lock)
                if age < 5:
                    time.sleep(0.1)
                    continue
                notes.append(f"took over {paths.lock}: it was unreadable")
            else:
                pid, host = holder.get("pid"), holder.get("host")
                if host != owner["host"]:
                    raise RunLockedError(
                        f"{paths.root} is in use by process {pid} on host {host!r} ({holder.get('command')!r}, "
                        f"since {holder.get('started')}); if that run is over, delete {paths.lock}"
                    )
                if isinstance(pid, int) and _process_alive(pid):
                    raise RunLockedError(
                        f"{paths.root} is in use by process {pid} ({holder.get('command')!r}, since "
                        f"{holder.get('started')}): wait for it to end or stop it (kill {pid}); two processes "
                        "writing one run directory would interleave its logs and checkpoints"
                    )
                notes.append(f"took over {paths.lock} from process {pid}, which is no longer running")
            try:
                paths.lock.unlink()
            except FileNotFoundError:
                pass
        raise RunLockedError(f"{paths.root}: could not take {paths.lock} (another process keeps recreating it)")

    def release(self) -> None:
        """Remove the lock file if it is still this process's."""
        holder = read_json_or_none(self.path)
        if holder is not None and holder.get("pid") == self.owner["pid"] and holder.get("host") == self.owner["host"]:
            try:
                self.path.unlink()
            except FileNotFoundError:
                pass

    def __enter__(self) -> RunLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _mtime(path: Path) -> float:
    try:
        return path.stat().st_mtime
    except OSError:
        return 0.0


def _create_whole(path: Path, data: bytes) -> bool:
    """Create ``path`` holding ``data``, complete from its first moment; False if it exists."""
    fd, tmp = tempfile.mkstemp(prefix=f"{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        try:
            os.link(tmp, path)
        except FileExistsError:
            return False
        except OSError:  # a file system without hard links: exclusive create, then write
            try:
                with open(path, "xb") as handle:
                    handle.write(data)
            except FileExistsError:
                return False
        return True
    finally:
        os.unlink(tmp)


def check_writable(folder: str | Path, what: str) -> None:
    """Raise :class:`RunWriteError` naming ``folder`` and ``what`` would be written there when a file cannot
    be created in it (read-only, no permission, full disk); creates ``folder`` if needed."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-check.", suffix=".tmp", dir=folder)
        try:
            os.write(fd, b"0" * 4096)
            os.fsync(fd)
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        raise RunWriteError(f"cannot write {what} in {folder}: {exc.strerror or exc}") from None
