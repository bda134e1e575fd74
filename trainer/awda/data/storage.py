"""On-disk trajectories: one compressed `.npz` per trajectory, written atomically, checked on load.

Layout (docs/DATA.md): ROOT/<split>/<origin>/<task>/<seed:09d>.npz. Each file holds the
arrays of `Trajectory` plus `meta` (JSON: scalars, attribute names, provenance and a
SHA-256 over every array), so a truncated or altered file is caught on load and named.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from awda.data.mining import EXECUTOR_ATTRIBUTES
from awda.data.splits import ALL_HELDOUT_TASKS, SplitViolation

FORMAT_VERSION = 1
TMP_PREFIX = ".tmp-"
# What new files store: the executor's attributes (older files may hold only the first).
ATTRIBUTE_NAMES = list(EXECUTOR_ATTRIBUTES)

# name -> (dtype, trailing shape; None = the step count S or frame count N decided per file)
ARRAY_SPECS: dict[str, tuple[str, tuple]] = {
    "frames": ("uint8", ("N", "H", "W", 3)),
    "frame_steps": ("int32", ("N",)),
    "tcp": ("float32", ("S", 3)),
    "hand": ("float32", ("S", 3)),
    "gripper": ("float32", ("S",)),
    "action": ("float32", ("S", 4)),
    "attributes": ("uint8", ("S", "K")),
    "success": ("bool", ("S",)),
    "camera": ("float64", (4, 4)),
}
# Arrays that files from before them lack; loaded as None there.
OPTIONAL_SPECS: dict[str, tuple[str, tuple]] = {
    "object": ("float32", ("S", 3)),  # the task's object per step (mining's carry signal)
}


class CorruptTrajectoryError(ValueError):
    """A trajectory file that cannot be read or fails its integrity check."""


@dataclass
class Trajectory:
    """One rollout. Per-step arrays have S rows; row 0 is the initial state.

    `action[t]` is the command sent in state t (the last row repeats the one before:
    nothing follows the final state). `frames[i]` shows state `frame_steps[i]`.
    """

    task: str
    seed: int
    origin: str  # "expert" | "synth"
    split: str  # "train" | "val" | "eval"
    frames: np.ndarray
    frame_steps: np.ndarray
    tcp: np.ndarray
    hand: np.ndarray
    gripper: np.ndarray
    action: np.ndarray
    attributes: np.ndarray
    success: np.ndarray
    camera: np.ndarray
    attribute_names: list[str] = field(default_factory=lambda: list(ATTRIBUTE_NAMES))
    provenance: dict[str, Any] = field(default_factory=dict)
    object: np.ndarray | None = None

    @property
    def num_steps(self) -> int:
        return int(self.tcp.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array the trajectory holds: the required ones and the optional it has."""
        out = {name: getattr(self, name) for name in ARRAY_SPECS}
        return out | {n: getattr(self, n) for n in OPTIONAL_SPECS if getattr(self, n) is not None}

    def validate(self) -> None:
        """Raise ValueError unless dtypes, shapes and cross-array sizes agree."""
        arrs = self.arrays()
        dims: dict[str, int] = {"K": len(self.attribute_names)}
        for name, (dtype, shape) in (ARRAY_SPECS | OPTIONAL_SPECS).items():
            if name not in arrs:
                continue
            a = arrs[name]
            if a.dtype != np.dtype(dtype):
                raise ValueError(f"{name}: dtype {a.dtype}, expected {dtype}")
            if a.ndim != len(shape):
                raise ValueError(f"{name}: shape {a.shape}, expected {shape}")
            for got, want in zip(a.shape, shape, strict=True):
                if isinstance(want, str):
                    if dims.setdefault(want, got) != got:
                        raise ValueError(f"{name}: size {got} for {want}, expected {dims[want]}")
                elif got != want:
                    raise ValueError(f"{name}: shape {a.shape}, expected {shape}")
        if dims["S"] < 2 or dims["N"] < 1:
            raise ValueError("a trajectory needs >= 2 steps and >= 1 frame")
        fs = self.frame_steps
        if fs[0] != 0 or np.any(np.diff(fs) <= 0) or fs[-1] >= dims["S"]:
            raise ValueError("frame_steps must start at 0, increase, and stay below S")


def _digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _write_npz(f: BinaryIO, arrays: dict[str, np.ndarray]) -> None:
    """An `np.load`-compatible .npz at zlib level 1: ~3x faster than savez_compressed's
    default for ~10% larger files (frames dominate and compress poorly either way)."""
    with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for name, a in arrays.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as out:
                np.lib.format.write_array(out, np.asanyarray(a), allow_pickle=False)


def relative_path(split: str, origin: str, task: str, seed: int) -> Path:
    return Path(split) / origin / task / f"{seed:09d}.npz"


def save_trajectory(traj: Trajectory, root: str | Path) -> Path:
    """Write `traj` under `root` atomically (temp file + rename); returns the final path."""
    traj.validate()
    path = Path(root) / relative_path(traj.split, traj.origin, traj.task, traj.seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = traj.arrays()
    meta = {
        "format_version": FORMAT_VERSION,
        "task": traj.task,
        "seed": int(traj.seed),
        "origin": traj.origin,
        "split": traj.split,
        "attribute_names": list(traj.attribute_names),
        "provenance": traj.provenance,
        "sha256": _digest(arrays),
    }
    # the writer's pid in the name: a later run can tell an abandoned temporary
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f"{TMP_PREFIX}{os.getpid()}-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as f:
            _write_npz(f, {"meta": np.array(json.dumps(meta)), **arrays})
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    return True


def clean_stale_temporaries(root: str | Path) -> list[Path]:
    """Remove the temporaries of writes a kill interrupted (their writer is gone, or
    they predate pid-named temporaries); returns what was removed."""
    removed = []
    for tmp in Path(root).glob(f"*/*/*/{TMP_PREFIX}*.npz"):
        pid = tmp.name[len(TMP_PREFIX) :].split("-", 1)[0]
        if pid.isdigit() and (int(pid) == os.getpid() or _pid_alive(int(pid))):
            continue  # a live writer's file
        tmp.unlink(missing_ok=True)
        removed.append(tmp)
    return removed


def is_intact(path: str | Path) -> bool:
    """A cheap check that a trajectory file is whole: the zip's directory (at its end,
    so a truncated file has none) opens and lists every array. `load_trajectory`
    verifies the contents too."""
    try:
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
            size = Path(path).stat().st_size
            if any(i.header_offset + i.compress_size > size for i in z.infolist()):
                return False
    except (OSError, zipfile.BadZipFile, ValueError):
        return False
    return {f"{n}.npy" for n in ("meta", *ARRAY_SPECS)} <= names


def load_trajectory(path: str | Path) -> Trajectory:
    """Read and verify one trajectory file; `CorruptTrajectoryError` names a bad file."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {name: z[name] for name in ARRAY_SPECS}
            arrays |= {name: z[name] for name in OPTIONAL_SPECS if name in z.files}
    except Exception as e:  # zlib, zipfile, json, numpy: any of them means a bad file
        raise CorruptTrajectoryError(f"{path}: unreadable trajectory file ({e})") from e
    if meta.get("format_version") != FORMAT_VERSION:
        raise CorruptTrajectoryError(f"{path}: format version {meta.get('format_version')}")
    if _digest(arrays) != meta.get("sha256"):
        raise CorruptTrajectoryError(f"{path}: checksum mismatch")
    traj = Trajectory(
        task=meta["task"],
        seed=meta["seed"],
        origin=meta["origin"],
        split=meta["split"],
        attribute_names=meta["attribute_names"],
        provenance=meta["provenance"],
        **arrays,
    )
    try:
        traj.validate()
    except ValueError as e:
        raise CorruptTrajectoryError(f"{path}: {e}") from e
    return traj


@dataclass(frozen=True)
class Entry:
    """Where one trajectory lives; cheap to list, loaded on demand."""

    split: str
    origin: str
    task: str
    seed: int
    path: Path


class TrajectoryStore:
    """Index of a data root: lists trajectories by split/task/origin, loads them lazily."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise FileNotFoundError(
                f"no data set at {self.root}: make one with `awda data metaworld --split all "
                f"--preset cpu --out {self.root}` (`make train` makes data/metaworld)"
            )
        self._entries = sorted(self._scan(), key=lambda e: (e.split, e.origin, e.task, e.seed))
        # A held-out task anywhere but the eval pool's expert demos is a leak: refuse the
        # whole root rather than let a trainer read it (files copied in by hand included).
        leaks = [
            e
            for e in self._entries
            if e.task in ALL_HELDOUT_TASKS and (e.split, e.origin) != ("eval", "expert")
        ]
        if leaks:
            raise SplitViolation(
                f"{self.root}: held-out task outside the eval pool: "
                f"{', '.join(str(e.path) for e in leaks[:5])}"
            )

    def _scan(self) -> Iterator[Entry]:
        for path in self.root.glob("*/*/*/*.npz"):
            if path.name.startswith("."):
                continue  # an unfinished atomic write
            split, origin, task = path.parts[-4:-1]
            yield Entry(split, origin, task, int(path.stem), path)

    def entries(
        self,
        split: str | None = None,
        origin: str | None = None,
        task: str | None = None,
        tasks: list[str] | tuple[str, ...] | None = None,
    ) -> list[Entry]:
        """Entries matching every filter given (None = any)."""
        return [
            e
            for e in self._entries
            if (split is None or e.split == split)
            and (origin is None or e.origin == origin)
            and (task is None or e.task == task)
            and (tasks is None or e.task in tasks)
        ]

    def tasks(self, split: str | None = None, origin: str | None = None) -> list[str]:
        return sorted({e.task for e in self.entries(split=split, origin=origin)})

    def load(self, entry: Entry) -> Trajectory:
        return load_trajectory(entry.path)

    def __len__(self) -> int:
        return len(self._entries)
