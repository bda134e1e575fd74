"""Atomic, resumable checkpoints: write a temp file, fsync, rename; keep the last few."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch


def save_checkpoint(folder: Path, step: int, state: dict[str, Any], keep: int) -> Path:
    """Write folder/step_<step>.pt atomically (a kill leaves either nothing or a whole file)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"step_{step:08d}.pt"
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".pt")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(state, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    for old in list_checkpoints(folder)[:-keep]:
        old.unlink(missing_ok=True)
    return path


def list_checkpoints(folder: Path) -> list[Path]:
    """Finished checkpoints, oldest first (temp files of an interrupted write are skipped)."""
    return sorted(folder.glob("step_*.pt")) if folder.is_dir() else []


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """One checkpoint, tensors and plain values only: `weights_only=True` refuses any
    pickled code (a checkpoint from elsewhere cannot run anything on load)."""
    return torch.load(path, map_location="cpu", weights_only=True)


def load_latest(folder: Path) -> dict[str, Any] | None:
    """The newest checkpoint that loads, or None."""
    for path in reversed(list_checkpoints(folder)):
        try:
            return load_checkpoint(path)
        except Exception as e:  # noqa: BLE001 - a damaged file: fall back to the one before
            print(f"warning: skipping unreadable checkpoint {path}: {e}")
    return None
