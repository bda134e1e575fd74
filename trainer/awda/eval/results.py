"""Results file: one JSON line per finished episode, appended atomically; resumable."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

# An episode that ended in a fault (not a failed task): the runtime crashed, hung, sent
# garbage or an error, or refused the model (runtime_*), or the bridge itself broke.
BRIDGE_ERROR = "bridge_error"


def is_fault(reason: str | None) -> bool:
    """True for a fault reason (`runtime_*`, `bridge_error`), False for a task outcome
    (None: a success, or one of `awda.eval.outcome.REASONS`)."""
    return bool(reason) and (reason.startswith("runtime_") or reason == BRIDGE_ERROR)


def episode_key(row: dict[str, Any]) -> tuple[str, str, str, int]:
    """What identifies an episode across runs of the same evaluation."""
    return (row["model"], row["mode"], row["task"], int(row["episode"]))


def append_row(path: Path, row: dict[str, Any]) -> None:
    """Append one line with a single write on an O_APPEND descriptor, then fsync."""
    path.parent.mkdir(parents=True, exist_ok=True)
    data = (json.dumps(row, separators=(",", ":")) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)


def read_rows(path: Path) -> list[dict[str, Any]]:
    """Every complete line; a torn last line (killed mid-write) is ignored."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def unique_rows(path: Path) -> list[dict[str, Any]]:
    """Rows with the first of any repeated episode key kept."""
    seen, rows = set(), []
    for r in read_rows(path):
        if episode_key(r) not in seen:
            seen.add(episode_key(r))
            rows.append(r)
    return rows


def done_keys(path: Path) -> set[tuple[str, str, str, int]]:
    return {episode_key(r) for r in read_rows(path)}


def repair_tail(path: Path) -> list[str]:
    """Drop what a kill left unparsable: a torn last line (and any torn line an older
    version ended with a newline), so those episodes run again and the next append
    starts on a fresh line. Rewritten atomically; returns the dropped lines."""
    if not path.exists() or not path.stat().st_size:
        return []
    data = path.read_bytes()
    keep, dropped = [], []
    for line in data.splitlines(keepends=True):
        try:
            if not line.endswith(b"\n"):
                raise ValueError("torn")
            json.loads(line)
            keep.append(line)
        except ValueError:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
            dropped.append(line.decode(errors="replace").rstrip("\n"))
    if dropped:
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_bytes(b"".join(keep))
        os.replace(tmp, path)
    return dropped
