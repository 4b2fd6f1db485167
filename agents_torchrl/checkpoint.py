"""Checkpoints of a run: ``runs/NAME/checkpoint/{model.pt, teacher.json, trainer.json}``.

* :func:`save_checkpoint` — write the three files atomically (tmp file + ``os.replace``);
  ``trainer.json`` is written last and records the SHA-256 of the other two, so a set torn by
  a crash between files is detected on load instead of mixing two updates.
* :func:`load_checkpoint` — read and verify a run's checkpoint; ``curate-eval`` uses it::

      state = load_checkpoint("runs/NAME")
      state["config"]            # the resolved config (config.json)
      state["model"]["agent"]    # the agent's state_dict → build_policy(...).modules
      state["teacher"]           # the teacher's JSON state (None for a run without teacher)
      state["trainer"]           # counters, RNG states, config hash

* :func:`config_hash` — the fingerprint a resumed run must match.

``model.pt`` holds tensors and plain containers only (``state_dict``s), loaded with
``torch.load(weights_only=True)``; everything else is JSON. Every failure — missing file,
truncated or corrupt file, hash mismatch, wrong format version, different config — raises
:class:`curriculum_envs.errors.CheckpointError` with a message naming the file and the fix.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from curriculum_envs.errors import CheckpointError

__all__ = [
    "CHECKPOINT_DIR",
    "FORMAT_VERSION",
    "atomic_write_bytes",
    "atomic_write_json",
    "checkpoint_exists",
    "config_hash",
    "load_checkpoint",
    "save_checkpoint",
]

CHECKPOINT_DIR = "checkpoint"
FORMAT_VERSION = 1
MODEL_FILE, TEACHER_FILE, TRAINER_FILE = "model.pt", "teacher.json", "trainer.json"

# Config entries that may differ when a run is resumed (where it runs, how long, how it logs).
_RESUMABLE_KEYS = frozenset(
    {"out", "frames", "max_updates", "device", "progress", "logger", "checkpoint_every", "workers", "task_space", "threads",
     "time_limit"}
)


def config_hash(config: Mapping[str, Any]) -> str:
    """SHA-256 of the resolved config, without the entries a resumed run may change."""
    relevant = {k: v for k, v in config.items() if k not in _RESUMABLE_KEYS}
    return hashlib.sha256(json.dumps(relevant, sort_keys=True, default=str).encode()).hexdigest()


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``."""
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
    data = json.dumps(obj, indent=1, sort_keys=True).encode()
    atomic_write_bytes(path, data)
    return data


def checkpoint_exists(run_dir: str | Path) -> bool:
    return (Path(run_dir) / CHECKPOINT_DIR / TRAINER_FILE).is_file()


def save_checkpoint(
    run_dir: str | Path,
    *,
    model: Mapping[str, Any],
    teacher: Mapping[str, Any] | None,
    trainer: Mapping[str, Any],
) -> Path:
    """Write a checkpoint into ``run_dir/checkpoint``; returns that folder.

    ``model`` maps names to ``state_dict``s (tensors and plain values only); ``teacher`` is the
    teacher's JSON-safe ``state_dict()`` (or None); ``trainer`` holds JSON-safe counters.
    """
    folder = Path(run_dir) / CHECKPOINT_DIR
    buffer = io.BytesIO()
    torch.save(dict(model), buffer)
    model_bytes = buffer.getvalue()
    atomic_write_bytes(folder / MODEL_FILE, model_bytes)
    teacher_bytes = atomic_write_json(folder / TEACHER_FILE, {"teacher": teacher})
    record = {
        **trainer,
        "format_version": FORMAT_VERSION,
        "sha256": {
            MODEL_FILE: hashlib.sha256(model_bytes).hexdigest(),
            TEACHER_FILE: hashlib.sha256(teacher_bytes).hexdigest(),
        },
    }
    atomic_write_json(folder / TRAINER_FILE, record)
    return folder


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint file {path} is missing: the run has no complete checkpoint") from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint file {path}: {exc}") from None


def _parse_json(path: Path, data: bytes) -> Any:
    try:
        return json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"checkpoint file {path} is corrupt (not valid JSON: {exc})") from None


def load_checkpoint(run_dir: str | Path, *, expected_config_hash: str | None = None) -> dict[str, Any]:
    """Read and verify ``run_dir``'s checkpoint; see the module docstring for the returned keys.

    Raises :class:`CheckpointError` for a missing, corrupt, torn or mismatched checkpoint
    (``expected_config_hash`` given and different from the one the checkpoint was written with).
    """
    run_dir = Path(run_dir)
    folder = run_dir / CHECKPOINT_DIR
    if not folder.is_dir():
        raise CheckpointError(f"{run_dir} has no checkpoint folder ({folder}); nothing to resume or evaluate")
    trainer_path = folder / TRAINER_FILE
    trainer = _parse_json(trainer_path, _read(trainer_path))
    if not isinstance(trainer, dict) or "sha256" not in trainer:
        raise CheckpointError(f"checkpoint file {trainer_path} is corrupt (no file hashes)")
    if trainer.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"checkpoint {folder} has format version {trainer.get('format_version')!r}; this learner reads "
            f"version {FORMAT_VERSION}"
        )
    blobs = {}
    for name in (MODEL_FILE, TEACHER_FILE):
        blobs[name] = _read(folder / name)
        digest = hashlib.sha256(blobs[name]).hexdigest()
        if digest != trainer["sha256"].get(name):
            raise CheckpointError(
                f"checkpoint file {folder / name} does not match trainer.json (corrupt, or torn by an interrupted "
                "save): delete the checkpoint folder to restart, or restore it from a backup"
            )
    try:
        model = torch.load(io.BytesIO(blobs[MODEL_FILE]), map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, TypeError) as exc:
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CheckpointError(f"checkpoint file {folder / MODEL_FILE} cannot be loaded as weights: {first_line}") from None
    if not isinstance(model, dict) or "agent" not in model:
        raise CheckpointError(f"checkpoint file {folder / MODEL_FILE} holds no agent state_dict")
    teacher = _parse_json(folder / TEACHER_FILE, blobs[TEACHER_FILE])
    if not isinstance(teacher, dict) or "teacher" not in teacher:
        raise CheckpointError(f"checkpoint file {folder / TEACHER_FILE} is corrupt (no 'teacher' entry)")
    config_path = run_dir / "config.json"
    config = _parse_json(config_path, _read(config_path)) if config_path.is_file() else trainer.get("config")
    if expected_config_hash is not None and trainer.get("config_hash") != expected_config_hash:
        raise CheckpointError(
            f"checkpoint {folder} was written by a run with a different configuration (config hash "
            f"{str(trainer.get('config_hash'))[:12]}… vs {expected_config_hash[:12]}…): resume with the run's own "
            "config (only frames, device, logging and checkpoint frequency may change)"
        )
    return {"config": config, "model": model, "teacher": teacher["teacher"], "trainer": trainer}
