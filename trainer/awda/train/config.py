"""Typed training config (LeRobot-style nested dataclasses) loaded from preset files.

A preset is configs/train/<name>.yaml; `--set section.key=value` overrides any field. The
resolved config is written into the run folder and hashed into the exported manifest.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from awda.model.config import ModelConfig

# Settings a resumed run may change (extend it, log more often) without being a new run.
RUN_LENGTH_KEYS = (
    "steps",
    "minutes",
    "log_every",
    "val_every",
    "ckpt_every",
    "keep_checkpoints",
    "threads",
    "bf16",  # a machine's choice (see `bf16_pays`): the same model either way
    "select_episodes",  # after training (train/select.py)
    "select_seed",
)
# Settings added after runs existed: left out of the resume key while at these defaults, so
# a run from before them still resumes. A dotted key names a nested setting.
LATER_KEYS = {
    "ema": 0.0,
    "ema_slow": 0.0,
    "lr_decay": 0.0,
    "lr_floor": 0.1,
    "augment.zoom_out": False,
    "model.moved_cue": False,
    "loss.heatmap_weight": 0.0,
    "loss.attr_from": "end",
    "augment.shared_colour": False,
    "model.object_maps": 0,
    "model.object_select": False,
    "loss.objects_weight": 1.0,
    "model.grasp_at_object": False,
    "model.grasp_timing": "start",
}
ABLATIONS = ("full", "no_adm", "no_ts", "single_head", "only_waypoints")


def presets_dir() -> Path:
    """configs/train at the repository root (two levels above the package)."""
    return Path(__file__).resolve().parents[3] / "configs" / "train"


@dataclass
class DataConfig:
    root: str = "data/metaworld"
    # Demonstrations from another root (another robot's, same tasks and slot seeds);
    # None: demo and target both come from `root`.
    demo_root: str | None = None
    # Data-helper preset that `awda train` generates when `root` is missing (None: never).
    generate_preset: str | None = "hour"
    use_ts: bool = True  # trajectory synthesis; off = the "no additional data" ablation
    ts_fraction: float = 1 / 3  # share of training draws that are TS self-pairs
    gt_points: int = 50  # ground-truth points sampled evenly over the target trajectory
    num_workers: int = 1
    cache_mb: int = 1500  # per loader process: decoded trajectories kept in memory
    val_samples: int = 60  # fixed pairs per validation pool


@dataclass
class AugmentConfig:
    enabled: bool = True
    hue: float = 0.4  # max hue rotation, fraction of a turn
    saturation: float = 0.4
    value: float = 0.4
    # Crop/translate limits as fractions of the image side: the authors' 12 px (rows) and
    # 16 px (columns), at their 224 px.
    crop: tuple[float, float] = (12 / 224, 16 / 224)
    # True: each side's crop is drawn from [-crop, crop], a negative one padding that side
    # (black), so the image is as often shrunk as magnified (mean scale ~1): the scale
    # augmentation without the magnification's bias on the tool's depth.
    zoom_out: bool = False
    translate: tuple[float, float] = (12 / 224, 16 / 224)
    flip_h: float = 0.5
    flip_v: float = 0.5
    # One crop/translate for the demo and o1 (colour stays separate): the demo-path
    # readout reads the demo's points in o1's image, so both must share one camera M.
    shared_geometry: bool = False
    # One colour matrix for the demo and o1: a jitter drawn apart for each can turn the
    # demo's red can green in o1, and the object must then be found by shape alone.
    shared_colour: bool = False


@dataclass
class LossConfig:
    gamma: float = 0.001
    attr_weight: float = 0.2  # weight of the attribute dimension (labels stay 0.2 * attr)
    points: int = 60  # interpolated points per predicted set
    # Which waypoint's attribute the polyline's segments carry: "end" (the paper's) or
    # "start" (the waypoint each segment leaves; model/waypoints.py `interpolate_set`).
    attr_from: str = "end"
    # Demo-path readout only: weight of the per-frame tool-point loss (metres, L1) and of
    # its "object in gripper" cross-entropy (privileged labels from the recorded states).
    point_weight: float = 5.0
    grip_weight: float = 0.2
    grip_pos_weight: float = 1.0  # > 1: "held" frames count more (they are the minority)
    # Demo-path readout only: weight of the object's and goal's displacement (L1 in
    # (u, v, w); privileged labels: data/scene_points.py). 0: learnt from soft-DTW alone.
    delta_weight: float = 0.0
    # model.displacement "moved" only: weight of its four points' L1 (metres) against the
    # recorded object and goal positions in demo frame 0 and o1.
    scene_weight: float = 0.0
    # Demo-path readout only: weight of the heatmaps' KL to a one-cell blob at the label
    # (the tool in every frame; with "moved", its four points too): dense supervision of
    # where, beside the soft-argmax's L1. 0: off.
    heatmap_weight: float = 0.0
    # model.object_maps only: weight of the object heatmaps' KL to a blob at each object's
    # recorded position, in demo frame 0 and o1.
    objects_weight: float = 1.0


@dataclass
class Config:
    preset: str = "cpu"
    ablation: str = "full"
    seed: int = 0
    steps: int = 2000
    minutes: float | None = None  # wall-clock budget of training (None: `steps` alone)
    # bf16 autocast of the forward pass (the loss stays fp32/fp64). "auto": on where the CPU
    # has native bf16 (AVX-512 bf16 or AMX), where it is ~1.9x faster; without them it is
    # emulated and ~6x slower than fp32 (docs/BENCHMARKS.md, "Training throughput").
    bf16: bool | str = False
    # Demo-path readout only: the first minutes train the trunk and frame head alone on
    # clean frames (no attention, no soft-DTW): ~3x the frames per second, so the tool is
    # found in every frame before the plan is learnt from it.
    frames_first_minutes: float = 0.0
    batch_size: int = 30
    lr: float = 5e-4
    # The budget's last `lr_decay` (fraction of `minutes`, else of `steps`) takes the
    # learning rate linearly down to `lr_floor` x lr; 0: constant (train/averaging.py).
    lr_decay: float = 0.0
    lr_floor: float = 0.1
    # Per-step decay of the weights' moving average, which validation, reports and export
    # use; 0: no average, the optimiser's weights are the model.
    ema: float = 0.0
    # A second, slower average kept beside `ema` for comparison: checkpointed and
    # exportable (`--weights ema_slow`), never validated, selected or exported by itself;
    # it does not change training. 0: none.
    ema_slow: float = 0.0
    # After training, with `ema`: the exported weights (the average or the optimiser's) are
    # the ones with more closed-loop successes on `select_episodes` new variations of each
    # probe training task through `awda-run` (train/select.py); 0: the average. The seed is
    # not the reported probe's (0), so that figure stays unbiased by the choice.
    select_episodes: int = 0
    select_seed: int = 1
    weight_decay: float = 0.0  # the authors' AdamW with no decay
    adm: bool = True
    adm_prob: float = 1.0  # the authors' code mixes every sample; the paper keeps some clean
    threads: int = 2
    device: str = "auto"
    log_every: int = 10
    val_every: int = 250
    ckpt_every: int = 250
    keep_checkpoints: int = 5
    model: ModelConfig = field(default_factory=ModelConfig)
    data: DataConfig = field(default_factory=DataConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    loss: LossConfig = field(default_factory=LossConfig)

    def resolved(self) -> Config:
        """Apply the ablation switch; a copy, so the file's values stay visible in it."""
        if self.ablation not in ABLATIONS:
            raise ValueError(f"ablation {self.ablation!r} not in {ABLATIONS}")
        cfg = dataclasses.replace(
            self, model=dataclasses.replace(self.model), data=dataclasses.replace(self.data)
        )
        if self.ablation in ("no_adm", "only_waypoints"):
            cfg.adm = False
        if self.ablation in ("no_ts", "only_waypoints"):
            cfg.data.use_ts = False
        if self.ablation == "single_head":
            cfg.model.heads = 1
        if cfg.model.grasp_at_object:
            cfg.model.grasp_timing = cfg.loss.attr_from
        if self.bf16 == "auto":
            cfg.bf16 = bf16_pays()
        elif not isinstance(self.bf16, bool):
            raise ValueError(f"bf16 is true, false or auto, not {self.bf16!r}")
        return cfg

    def to_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def hash(self) -> str:
        """SHA-256 of the canonical JSON of the whole config."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()

    def resume_key(self) -> str:
        """Hash of what must match to continue a run: all but length, cadence and threads."""
        d = self.to_dict()
        for key in RUN_LENGTH_KEYS:
            d.pop(key)
        for key, default in LATER_KEYS.items():
            *outer, last = key.split(".")
            section = d
            for name in outer:
                section = section[name]
            if section[last] == default:
                section.pop(last)
        d["data"].pop("num_workers")
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def bf16_pays() -> bool:
    """True where this CPU runs bf16 natively (AVX-512 bf16 or AMX tiles)."""
    import torch

    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(getattr(torch.cpu, name, lambda: False)() for name in probes)


def _coerce(f: dataclasses.Field, val: Any) -> Any:
    """YAML reads `2e-3` as a string and `1` as an int; float fields take both."""
    if f.type in ("float", float) and isinstance(val, (int, str)) and not isinstance(val, bool):
        return float(val)
    return val


def _build(cls: type, values: dict[str, Any], where: str) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {}
    for key, val in values.items():
        if key not in fields:
            raise KeyError(f"unknown setting {where}{key} (known: {', '.join(fields)})")
        sub = (
            {
                "model": ModelConfig,
                "data": DataConfig,
                "augment": AugmentConfig,
                "loss": LossConfig,
            }.get(key)
            if cls is Config
            else None
        )
        kwargs[key] = _build(sub, val or {}, f"{key}.") if sub else _coerce(fields[key], val)
    obj = cls(**kwargs)
    for name in ("crop", "translate"):
        if isinstance(getattr(obj, name, None), list):
            setattr(obj, name, tuple(getattr(obj, name)))
    return obj


def _set(tree: dict[str, Any], dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    for k in keys[:-1]:
        tree = tree.setdefault(k, {})
    tree[keys[-1]] = value


def _merged(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """`top` over `base`, nested sections merged key by key."""
    out = dict(base)
    for key, value in top.items():
        old = out.get(key)
        out[key] = (
            _merged(old, value) if isinstance(old, dict) and isinstance(value, dict) else value
        )
    return out


def _preset_tree(preset: str, seen: tuple[str, ...] = ()) -> dict[str, Any]:
    """A preset's YAML; `extends: <preset>` starts from that one (so a variant states only
    what it changes, and its base stays the one source of the rest)."""
    path = Path(preset)
    if not path.suffix:
        path = presets_dir() / f"{preset}.yaml"
    if not path.exists():
        raise FileNotFoundError(f"no training preset {preset!r} ({path})")
    if str(path) in seen:
        raise ValueError(f"preset {preset!r} extends itself ({' -> '.join(seen)})")
    tree = yaml.safe_load(path.read_text()) or {}
    base = tree.pop("extends", None)
    return _merged(_preset_tree(str(base), (*seen, str(path))), tree) if base else tree


def load_config(preset: str, overrides: list[str] | None = None) -> Config:
    """Config from a preset name (configs/train/<name>.yaml) or a YAML path, plus overrides."""
    tree = _preset_tree(preset)
    for item in overrides or []:
        key, sep, text = item.partition("=")
        if not sep:
            raise ValueError(f"override {item!r} is not key=value")
        _set(tree, key.strip(), yaml.safe_load(text))
    return _build(Config, tree, "")


def save_config(cfg: Config, path: str | Path) -> None:
    """Write the resolved config as YAML."""
    Path(path).write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
