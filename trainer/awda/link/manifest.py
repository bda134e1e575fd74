"""The model manifest (`awda_schema::manifest`), read and written as JSON beside each
model and in its ONNX metadata. Field caps are those of the Rust type, checked on load."""

from __future__ import annotations

import enum
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

from awda.link.limits import MAX_ATTRIBUTES, MAX_ID_LEN, MAX_NAME_LEN
from awda.link.wire import F32, F64, U8, U16, U32, Seq, Str, Struct

SCHEMA_VERSION = 1
ONNX_METADATA_KEY = "awda_manifest"
MAX_HELDOUT_TASKS = 8


class DType(enum.Enum):
    """Tensor element type."""

    U8 = "u8"
    F32 = "f32"


class AttributeTiming(enum.Enum):
    """Which waypoint's attributes the training polyline's segments carry (`loss.attr_from`):
    where a grasp expects its object."""

    END = "end"  # the paper's: half way along the segment into the first "on" waypoint
    START = "start"  # at the first "on" waypoint itself


@dataclass(frozen=True)
class TensorSpec:
    """A graph input or output with its static shape."""

    name: Annotated[str, Str(MAX_NAME_LEN)]
    dtype: DType
    shape: Annotated[tuple[int, ...], Seq(U32, cap=6)]


@dataclass(frozen=True)
class Normalisation:
    """Per-channel normalisation of pixel / 255 inside the graph."""

    mean: Annotated[tuple[float, ...], Seq(F32, length=3)]
    std: Annotated[tuple[float, ...], Seq(F32, length=3)]


@dataclass(frozen=True)
class DataSummary:
    """Where the training data came from."""

    tasks: Annotated[int, U16]
    trajectories: Annotated[int, U32]
    synthesized: Annotated[int, U32]
    heldout_tasks: Annotated[tuple[str, ...], Seq(Str(MAX_NAME_LEN), cap=MAX_HELDOUT_TASKS)]


@dataclass(frozen=True)
class Manifest:
    """Everything the runtime must know about a model file."""

    schema_version: Annotated[int, U16]
    model_id: Annotated[str, Str(MAX_ID_LEN)]
    preset: Annotated[str, Str(16)]
    inputs: Annotated[tuple[TensorSpec, ...], Seq(Struct(TensorSpec), cap=4)]
    outputs: Annotated[tuple[TensorSpec, ...], Seq(Struct(TensorSpec), cap=2)]
    normalisation: Normalisation
    frames: Annotated[int, U16]
    height: Annotated[int, U16]
    width: Annotated[int, U16]
    waypoint_sets: Annotated[tuple[int, ...], Seq(U8, cap=8)]
    exported_set: Annotated[int, U8]
    attributes: Annotated[tuple[str, ...], Seq(Str(MAX_NAME_LEN), cap=MAX_ATTRIBUTES)]
    attribute_threshold: Annotated[float, F32]
    camera: Annotated[tuple[tuple[float, ...], ...], Seq(Seq(F64, length=4), length=4)]
    config_hash: Annotated[str, Str(MAX_ID_LEN)]
    data: DataSummary
    attributes_from: AttributeTiming = AttributeTiming.END  # absent in older files

    def to_dict(self) -> dict[str, Any]:
        """The JSON object, as Rust's serde writes it."""
        return _WIRE.to_json(self)

    @classmethod
    def from_dict(cls, obj: dict[str, Any]) -> Manifest:
        """Parses and checks a JSON object (unknown or missing keys are errors)."""
        manifest = _WIRE.from_json(obj)
        if manifest.schema_version != SCHEMA_VERSION:
            raise ValueError(
                f"manifest schema version {manifest.schema_version}, expected {SCHEMA_VERSION}"
            )
        return manifest

    def to_json(self) -> str:
        """Pretty JSON text."""
        return json.dumps(self.to_dict(), indent=2) + "\n"


_WIRE = Struct(Manifest)


def read_manifest(path: str | Path) -> Manifest:
    """Reads a manifest JSON file; errors name the file."""
    try:
        return Manifest.from_dict(json.loads(Path(path).read_text()))
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{path}: not a valid AWDA manifest: {e}") from e


def write_manifest(path: str | Path, manifest: Manifest) -> None:
    """Writes a manifest atomically (temporary file, then rename)."""
    write_atomic(Path(path), manifest.to_json().encode())


def write_atomic(path: Path, data: bytes) -> None:
    """Writes `data` to `path` so that readers see the old file or the new, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)  # mkstemp's 0600 would hide shipped files from other users
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise
