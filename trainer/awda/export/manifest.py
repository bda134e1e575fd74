"""The model manifest written beside each exported model and into its ONNX metadata."""

from __future__ import annotations

from typing import Any

from awda.link.manifest import SCHEMA_VERSION, Manifest
from awda.model.config import ModelConfig
from awda.model.waypoints import ATTRIBUTE_ON as ATTRIBUTE_THRESHOLD
from awda.model.waypoints import EXPORTED_SET, SETS


def build_manifest(
    cfg: ModelConfig,
    *,
    model_id: str,
    preset: str,
    camera: list[list[float]],
    config_hash: str,
    attributes: list[str],
    data: dict[str, Any],
    attributes_from: str = "end",
) -> dict[str, Any]:
    """The manifest as a plain JSON-able dict, keys exactly as the Rust type has them."""
    t, s, k = cfg.frames, cfg.image_size, cfg.attributes
    if len(attributes) != k or k > 8:
        raise ValueError(f"{len(attributes)} attribute names for k = {k} (at most 8)")
    return {
        "schema_version": SCHEMA_VERSION,
        "model_id": model_id,
        "preset": preset,
        "inputs": [
            {"name": "demo", "dtype": "u8", "shape": [1, t, s, s, 3]},
            {"name": "obs", "dtype": "u8", "shape": [1, s, s, 3]},
        ],
        "outputs": [{"name": "waypoints", "dtype": "f32", "shape": [1, EXPORTED_SET, 3 + k]}],
        "normalisation": {"mean": [float(x) for x in cfg.mean], "std": [float(x) for x in cfg.std]},
        "frames": t,
        "height": s,
        "width": s,
        "waypoint_sets": [b - a for a, b in SETS],
        "exported_set": EXPORTED_SET,
        "attributes": list(attributes),
        "attribute_threshold": ATTRIBUTE_THRESHOLD,
        "camera": [[float(x) for x in row] for row in camera],
        "config_hash": config_hash[:64],
        "data": {
            "tasks": int(data.get("tasks", 0)),
            "trajectories": int(data.get("trajectories", 0)),
            "synthesized": int(data.get("synthesized", 0)),
            "heldout_tasks": list(data.get("heldout_tasks", [])),
        },
        "attributes_from": attributes_from,  # the loss's `attr_from`
    }


def manifest_json(manifest: dict[str, Any]) -> str:
    """Canonical JSON text, checked against the schema's types and caps on the way."""
    return Manifest.from_dict(manifest).to_json()
