"""Export a training run's checkpoint: model, manifest and the self-check on real inputs."""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from awda.data.storage import ATTRIBUTE_NAMES
from awda.export.manifest import build_manifest
from awda.export.onnx_export import export_onnx
from awda.model.net import WaypointNet
from awda.train.averaging import run_weights
from awda.train.checkpoint import list_checkpoints, load_checkpoint
from awda.train.config import load_config
from awda.train.select import resolve_weights


def _real_inputs(cfg: Any, count: int) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """(demo, obs) pairs from validation data (no augmentation) and the data's camera."""
    from awda.train.samples import FixedPairs, open_stores

    store, demos = open_stores(cfg)
    pairs = FixedPairs(store, cfg, "val", count, demo_store=demos)
    if not len(pairs):
        pairs = FixedPairs(store, cfg, "train", count, demo_store=demos)
    inputs, camera = [], None
    for i in range(len(pairs)):
        s = pairs[i]
        inputs.append((s["demo"].numpy()[None], s["obs"].numpy()[None]))
        camera = s["camera"].numpy() if camera is None else camera
    if camera is None:
        raise ValueError(f"{cfg.data.root}: no data to take real inputs and the camera from")
    return inputs, camera


def load_run(
    run_dir: str | Path, checkpoint: str | Path | None, weights: str
) -> tuple[Any, dict, WaypointNet, str]:
    """(resolved config, checkpoint state, net in eval mode, the weights it holds)."""
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").is_file():
        raise FileNotFoundError(
            f"no training run at {run_dir} (no config.yaml): train one with "
            f"`awda train --preset cpu --run-dir {run_dir}`"
        )
    cfg = load_config(str(run_dir / "config.yaml")).resolved()
    ckpts = [Path(checkpoint)] if checkpoint else list_checkpoints(run_dir / "checkpoints")
    if not ckpts:
        raise FileNotFoundError(f"{run_dir}: no checkpoint to export (train with `awda train`)")
    state = load_checkpoint(ckpts[-1])
    state["path"] = str(ckpts[-1])
    net = WaypointNet(cfg.model)
    weights = resolve_weights(run_dir, state, weights)
    net.load_state_dict(run_weights(state, weights))
    return cfg, state, net.eval(), weights


def _manifest(cfg: Any, state: dict, model_id: str, camera: np.ndarray) -> dict[str, Any]:
    return build_manifest(
        cfg.model,
        model_id=model_id,
        preset=cfg.preset,
        camera=camera.tolist(),
        config_hash=state["config_hash"],
        attributes=ATTRIBUTE_NAMES[: cfg.model.attributes],
        data=state.get("data", {}),
        attributes_from=cfg.loss.attr_from,
    )


def export_run(
    run_dir: str | Path,
    out: str | Path | None = None,
    checkpoint: str | Path | None = None,
    weights: str = "auto",
    half: bool = False,
) -> dict[str, Any]:
    """Export head 0 of the run's newest (or the given) checkpoint; `weights` "auto" is
    what the run chose for it (train/select.py), else its average where kept; `half`:
    float16 weights (`export_onnx`); returns the report."""
    cfg, state, net, weights = load_run(run_dir, checkpoint, weights)
    real, camera = _real_inputs(cfg, 2)
    which = {"raw": "-raw" if "ema" in state else "", "ema_slow": "-slow"}.get(weights, "")
    f16 = "-f16" if half else ""
    # the rule is on the outputs, so a run trained without it can be exported with it
    grasp = "-grasp" if cfg.model.grasp_at_object else ""
    model_id = f"awda-{cfg.preset}-{state['config_hash'][:8]}-s{state['step']}{grasp}{which}{f16}"
    out = Path(out) if out else Path(run_dir) / "export" / f"{model_id}.onnx"
    report = export_onnx(net, out, _manifest(cfg, state, model_id, camera), real, half)
    report["checkpoint"] = state["path"]
    return report


def export_ensemble(
    run_dirs: Sequence[str | Path], out: str | Path, weights: str = "auto", half: bool = False
) -> dict[str, Any]:
    """Export the mean of several runs' plans (their newest checkpoints, each with the
    weights `weights` resolves to) as one model. The runs must share the model config
    (`export_onnx` checks) and the data's camera; the first run's data and real inputs
    fill the manifest. `half`: float16 weights (`export_onnx`)."""
    loaded = [load_run(r, None, weights) for r in run_dirs]
    cfg, state = loaded[0][0], loaded[0][1]
    real, camera = _real_inputs(cfg, 2)
    for run, (c, *_) in zip(run_dirs[1:], loaded[1:], strict=True):
        if not np.allclose(_real_inputs(c, 1)[1], camera):
            raise ValueError(f"{run}: its data's camera differs from {run_dirs[0]}'s")
    parts = [f"{s['config_hash']}-s{s['step']}-{w}" for _, s, _, w in loaded]
    digest = hashlib.sha256("+".join(parts).encode()).hexdigest()
    model_id = f"awda-{cfg.preset}-ens{len(loaded)}-{digest[:8]}" + ("-f16" if half else "")
    manifest = _manifest(cfg, {**state, "config_hash": digest}, model_id, camera)
    report = export_onnx([n for _, _, n, _ in loaded], out, manifest, real, half)
    report["checkpoint"] = " + ".join(s["path"] for _, s, _, _ in loaded)
    return report
