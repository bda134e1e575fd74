"""Data-generation settings: a dataclass with defaults, overridden by a YAML preset file."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from awda.data.mining import MiningParams
from awda.data.synth import SynthParams

DEFAULT_CONFIG = Path(__file__).resolve().parents[3] / "configs" / "data" / "metaworld.yaml"


@dataclass(frozen=True)
class GenerationConfig:
    image_size: int = 112  # square third-person frames (224 for the paper preset)
    max_frames: int = 31  # frames stored per trajectory: 3 per demo bracket + the first
    steps_after_success: int = 5  # expert rollouts stop this many steps after first success
    max_retries: int = 10  # fresh variations tried per slot before giving up on it
    chunk: int = 10  # trajectories per worker job (one task each: one env per job)
    per_task: dict[str, int] = field(
        default_factory=lambda: {"train": 100, "val": 10, "eval": 100, "synth": 100}
    )
    mining: MiningParams = MiningParams()
    synth: SynthParams = SynthParams()

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


def load_config(path: str | Path | None = None, preset: str = "cpu") -> GenerationConfig:
    """Defaults overridden by `preset` of the YAML file (`presets: {name: {key: value}}`)."""
    import yaml

    path = Path(path) if path is not None else DEFAULT_CONFIG
    if not path.exists():
        if path == DEFAULT_CONFIG:
            return GenerationConfig()
        raise FileNotFoundError(f"data config {path} not found")
    presets = (yaml.safe_load(path.read_text()) or {}).get("presets", {})
    if preset not in presets:
        raise KeyError(f"{path}: no preset {preset!r} (have {sorted(presets)})")
    values = dict(presets[preset] or {})
    base = GenerationConfig()
    mining = dataclasses.replace(base.mining, **values.pop("mining", {}))
    synth = dataclasses.replace(base.synth, **values.pop("synth", {}))
    per_task = {**base.per_task, **values.pop("per_task", {})}
    return dataclasses.replace(base, mining=mining, synth=synth, per_task=per_task, **values)
