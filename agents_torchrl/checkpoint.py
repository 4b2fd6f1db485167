"""Checkpoints of a run: ``runs/NAME/checkpoint/{model.pt, teacher.json, trainer.json}``.

* :func:`save_checkpoint` — write the three files as one folder renamed into place, the previous
  checkpoint kept until the new one is complete; ``trainer.json`` records the SHA-256 of the
  other two and of itself, so a file torn, swapped or edited is detected on load instead of
  mixing two updates or believing a changed counter.
* :func:`tidy_checkpoint` — put back or delete what a killed save left behind.
* :func:`load_checkpoint` — read and verify a run's checkpoint; ``curate-eval`` uses it::

      state = load_checkpoint("runs/NAME")
      state["config"]            # the resolved config (config.json)
      state["model"]["agent"]    # the agent's state_dict → build_policy(...).modules
      state["teacher"]           # the teacher's JSON state (None for a run without teacher)
      state["trainer"]           # counters, RNG states, config hash

* :func:`config_hash` — the fingerprint a resumed run must match.
* :func:`check_resume_config`, :func:`config_differences` — which entries of a new config differ
  from the checkpoint's (named with both values), checked by ``curate-train --resume`` before any
  env is built; :data:`RESUMABLE_SETTINGS` are the ones that may change.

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
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from curriculum_envs.errors import CheckpointError

from agents_torchrl.run_dir import RunDir, RunFormatError, decode_json_object

__all__ = [
    "CHECKPOINT_DIR",
    "FORMAT_VERSION",
    "RESUMABLE_SETTINGS",
    "check_resume_config",
    "checkpoint_exists",
    "config_differences",
    "config_hash",
    "load_checkpoint",
    "save_checkpoint",
    "tidy_checkpoint",
]

CHECKPOINT_DIR = RunDir.CHECKPOINT
FORMAT_VERSION = 2
MODEL_FILE, TEACHER_FILE, TRAINER_FILE = RunDir.MODEL, RunDir.TEACHER, RunDir.TRAINER

# Config entries that may differ when a run is resumed (where it runs, how long, how it logs).
RESUMABLE_SETTINGS = (
    "frames",
    "max_updates",
    "time_limit",
    "device",
    "workers",
    "threads",
    "logger",
    "progress",
    "checkpoint_every",
)
"""The settings a user may change on ``--resume``, in the order error messages list them."""
# ... plus the run directory itself (``out``: resuming elsewhere is resuming a copy) and the
# task space the trainer records (a fact about the env, not a setting).
_RESUMABLE_KEYS = frozenset({*RESUMABLE_SETTINGS, "out", "task_space"})
_RESUMABLE_TEXT = f"{', '.join(RESUMABLE_SETTINGS[:-1])} and {RESUMABLE_SETTINGS[-1]}"


def config_hash(config: Mapping[str, Any]) -> str:
    """SHA-256 of the resolved config, without the entries a resumed run may change."""
    relevant = {k: v for k, v in config.items() if k not in _RESUMABLE_KEYS}
    return hashlib.sha256(json.dumps(relevant, sort_keys=True, default=str).encode()).hexdigest()


def _flatten(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"ppo": {"lr": 1e-4}}`` → ``{"ppo.lr": 1e-4}``, values normalised as the hash sees them."""
    out: dict[str, Any] = {}
    for key, value in config.items():
        if not prefix and key in _RESUMABLE_KEYS:
            continue
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):  # an empty mapping adds no entries
            out.update(_flatten(value, f"{name}."))
        else:
            out[name] = json.loads(json.dumps(value, default=str))
    return out


def config_differences(saved: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """The entries (dotted keys) that make ``current`` hash differently from ``saved``, one
    ``"teacher: 'dr' in the checkpoint, 'curate' now"`` line each, sorted by key."""
    old, new = _flatten(saved), _flatten(current)
    missing = object()
    lines = []
    for key in sorted(set(old) | set(new)):
        before, after = old.get(key, missing), new.get(key, missing)
        if before != after:
            shown_before = "unset" if before is missing else repr(before)
            shown_after = "unset" if after is missing else repr(after)
            lines.append(f"{key}: {shown_before} in the checkpoint, {shown_after} now")
    return lines


def _mismatch_error(
    folder: Path, trainer: Mapping[str, Any], saved: Any, current: Mapping[str, Any] | None, expected_hash: str
) -> CheckpointError:
    differences = config_differences(saved, current) if isinstance(saved, Mapping) and current is not None else []
    what = (
        "; ".join(differences)
        if differences
        else f"config hash {str(trainer.get('config_hash'))[:12]}… vs {expected_hash[:12]}…"
    )
    return CheckpointError(
        f"checkpoint {folder} was written by a run with a different configuration ({what}): resume with the run's "
        f"own config (only {_RESUMABLE_TEXT} may change)"
    )


def checkpoint_exists(run_dir: str | Path) -> bool:
    """Whether ``run_dir`` holds a checkpoint to resume from."""
    return RunDir(run_dir).has_checkpoint()


def _record_digest(record: Mapping[str, Any]) -> str:
    """SHA-256 of ``trainer.json``'s content without its own digest (canonical JSON)."""
    body = {k: v for k, v in record.items() if k != "record_sha256"}
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _write_synced(path: Path, data: bytes) -> None:
    with path.open("wb") as handle:
        handle.write(data)
        handle.flush()
        os.fsync(handle.fileno())


def _sync_folder(folder: Path) -> None:
    """fsync a folder so the renames in it survive a power cut (a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_checkpoint(
    run_dir: str | Path,
    *,
    model: Mapping[str, Any],
    teacher: Mapping[str, Any] | None,
    trainer: Mapping[str, Any],
) -> Path:
    """Write a checkpoint into ``run_dir/checkpoint`` as a whole; returns that folder.

    ``model`` maps names to ``state_dict``s (tensors and plain values only); ``teacher`` is the
    teacher's JSON-safe ``state_dict()`` (or None); ``trainer`` holds JSON-safe counters.

    The three files are written into ``.checkpoint.new/`` and synced; only then is the old
    folder moved aside (``.checkpoint.previous/``), the new one renamed into place and the old
    one deleted. A kill at any moment leaves a complete checkpoint, the new or the previous one
    (:func:`tidy_checkpoint` puts it back in place). The caller must own the run directory
    (:class:`agents_torchrl.run_dir.RunLock`): one writer at a time.
    """
    run_dir = Path(run_dir)
    paths = RunDir(run_dir)
    folder, staging, previous = paths.checkpoint, paths.checkpoint_new, paths.checkpoint_previous
    buffer = io.BytesIO()
    torch.save(dict(model), buffer)
    model_bytes = buffer.getvalue()
    teacher_bytes = json.dumps({"teacher": teacher}, indent=1, sort_keys=True).encode()
    record = {
        **trainer,
        "format_version": FORMAT_VERSION,
        "sha256": {
            MODEL_FILE: hashlib.sha256(model_bytes).hexdigest(),
            TEACHER_FILE: hashlib.sha256(teacher_bytes).hexdigest(),
        },
    }
    record["record_sha256"] = _record_digest(record)
    run_dir.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(staging, ignore_errors=True)  # left by a save that was killed
    staging.mkdir()
    _write_synced(staging / MODEL_FILE, model_bytes)
    _write_synced(staging / TEACHER_FILE, teacher_bytes)
    _write_synced(staging / TRAINER_FILE, json.dumps(record, indent=1, sort_keys=True).encode())
    _sync_folder(staging)
    if folder.exists():
        shutil.rmtree(previous, ignore_errors=True)
        os.replace(folder, previous)
    os.replace(staging, folder)
    _sync_folder(run_dir)
    shutil.rmtree(previous, ignore_errors=True)
    return folder


def tidy_checkpoint(run_dir: str | Path) -> list[str]:
    """Finish or undo what a killed save left in ``run_dir``; returns one line per thing done.

    * no ``checkpoint/`` but a complete ``.checkpoint.previous/`` (killed between the two
      renames): the previous checkpoint is put back;
    * ``.checkpoint.new/`` (killed while writing) and ``.checkpoint.previous/`` are deleted;
    * temporary files of interrupted atomic writes (``.NAME.*.tmp``) are deleted.

    Only the run directory's owner may call it (a running save would lose its folder).
    """
    run_dir = Path(run_dir)
    paths = RunDir(run_dir)
    folder, staging, previous = paths.checkpoint, paths.checkpoint_new, paths.checkpoint_previous
    done = []
    if not folder.exists() and (previous / TRAINER_FILE).is_file():
        os.replace(previous, folder)
        done.append(f"restored {folder} from {previous.name} (a save was interrupted between its renames)")
    for leftover in (staging, previous):
        if leftover.exists():
            shutil.rmtree(leftover, ignore_errors=True)
            done.append(f"removed {leftover} (left by an interrupted save)")
    for parent in (run_dir, folder):
        for tmp in sorted(parent.glob(".*.tmp")) if parent.is_dir() else []:
            try:
                tmp.unlink()
                done.append(f"removed {tmp} (left by an interrupted write)")
            except OSError:
                pass
    return done


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise CheckpointError(f"checkpoint file {path} is missing: the run has no complete checkpoint") from None
    except OSError as exc:
        raise CheckpointError(f"cannot read checkpoint file {path}: {exc}") from None


def _parse_json(path: Path, data: bytes) -> dict[str, Any]:
    try:
        return decode_json_object(path, data)
    except RunFormatError as exc:
        raise CheckpointError(f"checkpoint file {exc} (corrupt)") from None


def _read_trainer_record(folder: Path) -> dict[str, Any]:
    trainer_path = folder / TRAINER_FILE
    trainer = _parse_json(trainer_path, _read(trainer_path))
    if trainer.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"checkpoint {folder} has format version {trainer.get('format_version')!r}; this learner reads "
            f"version {FORMAT_VERSION}"
        )
    if not isinstance(trainer.get("sha256"), dict):
        raise CheckpointError(f"checkpoint file {trainer_path} is corrupt (no file hashes)")
    if trainer.get("record_sha256") != _record_digest(trainer):
        raise CheckpointError(
            f"checkpoint file {trainer_path} does not match its own checksum (edited or corrupt): its counters "
            "cannot be trusted; restore the file, or delete the checkpoint folder to restart the run"
        )
    return trainer


def _saved_config(run_dir: Path, trainer: Mapping[str, Any]) -> Any:
    """The config the checkpoint was written with: trainer.json's copy, else the run's config.json."""
    if isinstance(trainer.get("config"), Mapping):
        return trainer["config"]
    config_path = RunDir(run_dir).config
    return _parse_json(config_path, _read(config_path)) if config_path.is_file() else None


def check_resume_config(run_dir: str | Path, config: Mapping[str, Any]) -> None:
    """Raise :class:`CheckpointError` naming every differing entry when ``run_dir``'s checkpoint
    was written with another resolved ``config`` than the one given (what
    :func:`load_checkpoint` would refuse by hash); does nothing when there is no checkpoint.

    Reads only ``trainer.json`` (and ``config.json`` for old checkpoints), not the weights, so
    ``curate-train --resume`` can check before building any env.
    """
    run_dir = Path(run_dir)
    folder = RunDir(run_dir).checkpoint_folder()
    if folder is None:
        return
    trainer = _read_trainer_record(folder)
    expected = config_hash(config)
    if trainer.get("config_hash") != expected:
        raise _mismatch_error(folder, trainer, _saved_config(run_dir, trainer), config, expected)


def load_checkpoint(
    run_dir: str | Path,
    *,
    expected_config_hash: str | None = None,
    expected_config: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Read and verify ``run_dir``'s checkpoint; see the module docstring for the returned keys.

    Raises :class:`CheckpointError` for a missing, corrupt, torn or mismatched checkpoint
    (``expected_config_hash`` given, or computed from ``expected_config``, and different from
    the one the checkpoint was written with). With ``expected_config`` the message names the
    differing entries and both values instead of two hashes.
    """
    if expected_config_hash is None and expected_config is not None:
        expected_config_hash = config_hash(expected_config)
    run_dir = Path(run_dir)
    folder = RunDir(run_dir).checkpoint_folder() or run_dir / CHECKPOINT_DIR
    if not folder.is_dir():
        raise CheckpointError(f"{run_dir} has no checkpoint folder ({folder}); nothing to resume or evaluate")
    trainer = _read_trainer_record(folder)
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
        raise CheckpointError(
            f"checkpoint file {folder / MODEL_FILE} cannot be loaded as weights: {first_line}"
        ) from None
    if not isinstance(model, dict) or "agent" not in model:
        raise CheckpointError(f"checkpoint file {folder / MODEL_FILE} holds no agent state_dict")
    teacher = _parse_json(folder / TEACHER_FILE, blobs[TEACHER_FILE])
    if not isinstance(teacher, dict) or "teacher" not in teacher:
        raise CheckpointError(f"checkpoint file {folder / TEACHER_FILE} is corrupt (no 'teacher' entry)")
    config_path = RunDir(run_dir).config
    config = _parse_json(config_path, _read(config_path)) if config_path.is_file() else trainer.get("config")
    if expected_config_hash is not None and trainer.get("config_hash") != expected_config_hash:
        raise _mismatch_error(folder, trainer, _saved_config(run_dir, trainer), expected_config, expected_config_hash)
    return {"config": config, "model": model, "teacher": teacher["teacher"], "trainer": trainer}
