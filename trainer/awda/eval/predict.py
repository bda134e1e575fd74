"""`awda predict`: a user's demo video (or frame folder) and scene image -> a plan.

The product path runs the model inside `awda-run` (the same messages as an episode,
stopping at the plan). `--engine onnx` is a preview through onnxruntime: middle-of-
bracket frames, no workspace clamping (the runtime's checks are not repeated here).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

FRAME_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".webp")


def load_frames(path: Path) -> np.ndarray:
    """[N, H, W, 3] uint8 from a folder of images (sorted by name) or a video/GIF file."""
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in FRAME_SUFFIXES)
        if not files:
            raise ValueError(f"{path}: no image files")
        return np.stack([np.asarray(Image.open(f).convert("RGB")) for f in files])
    import imageio.v3 as iio

    try:
        frames = iio.imread(path, index=None)
    except Exception as e:  # noqa: BLE001 - name the file and the likely fix
        raise ValueError(
            f"{path}: cannot read video ({e}); MP4 needs imageio-ffmpeg or "
            "PyAV, or pass a folder of frames"
        ) from e
    frames = np.asarray(frames)
    if frames.ndim == 3:
        frames = frames[None]
    return frames[..., :3].astype(np.uint8)


def load_camera(path: Path) -> np.ndarray:
    """4x4 M from JSON: a bare matrix, or an object with a `camera` key (e.g. a manifest)."""
    obj = json.loads(path.read_text())
    mat = np.asarray(obj["camera"] if isinstance(obj, dict) else obj, float)
    if mat.shape != (4, 4) or not np.all(np.isfinite(mat)):
        raise ValueError(f"{path}: expected a finite 4x4 camera matrix")
    return mat


def _via_runtime(
    model: Path,
    demo: np.ndarray,
    obs: np.ndarray,
    camera: np.ndarray,
    runtime: str | None,
    profile: str | None,
) -> list[dict]:
    from awda.eval import conversions as wire
    from awda.eval.runtime_process import DEFAULT_PROFILE, RuntimeLink, find_runtime
    from awda.link import messages as m
    from awda.link.limits import PROTOCOL_VERSION
    from awda.link.profile import read_profile

    prof_path = profile or str(DEFAULT_PROFILE)
    prof = read_profile(prof_path)
    link = RuntimeLink([str(find_runtime(runtime)), "--profile", prof_path, "--model", str(model)])
    try:
        link.send(m.Hello(protocol=PROTOCOL_VERSION, robot=prof.name))
        ack = link.expect(m.HelloAck, 60.0)
        idx = wire.pick_frames(len(demo), max(ack.max_demo_frames, 2))
        link.send(
            m.EpisodeStart(
                episode=0,
                seed=0,
                camera=wire.camera_matrix(camera),
                eye_in_hand=prof.eye_in_hand.intrinsics,
                demo_frames=len(idx),
            )
        )
        for i, k in enumerate(idx):
            link.send(m.DemoFrame(index=i, rgb=wire.rgb(demo[k])))
        link.send(m.Observation(rgb=wire.rgb(obs)))
        report = link.expect(m.PlanReport, 120.0)
        link.send(m.EpisodeEnd(success=False))
        link.expect(m.EpisodeSummary, 10.0)
        return wire.plan_to_json(report)
    finally:
        link.close()


def _via_onnx(
    model: Path,
    demo: np.ndarray,
    obs: np.ndarray,
    camera: np.ndarray,
    frames: int,
    threshold: float,
) -> list[dict]:
    import onnxruntime as ort

    from awda.sim.camera import unproject
    from awda.train.samples import bracket_indices

    sess = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"])
    clip = demo[bracket_indices(len(demo), frames, None)]
    (out,) = sess.run(None, {"demo": clip[None], "obs": obs[None]})
    wp = out[0]
    xyz = unproject(camera, wp[:, :3].astype(np.float64))
    bits = ((wp[:, 3:] > threshold) * (1 << np.arange(wp.shape[1] - 3))).sum(1)
    return [
        {"position": [round(float(c), 5) for c in p], "attributes": int(b), "clamped": False}
        for p, b in zip(xyz, bits, strict=True)
    ]


def predict(
    *,
    model: Path,
    demo: Path,
    image: Path,
    camera: Path,
    out: Path,
    runtime: str | None = None,
    profile: str | None = None,
    engine: str = "runtime",
) -> dict[str, Any]:
    """Writes out/plan.json and out/plan.png; returns the plan object."""
    from awda.eval.conversions import fit_images
    from awda.eval.evaluate import manifest_path, model_settings
    from awda.eval.pictures import draw_plan
    from awda.link.manifest import read_manifest

    model_settings(model)  # names a missing model or manifest
    for what, path in (("demo video or frame folder", demo), ("scene image", image)):
        if not path.exists():
            raise FileNotFoundError(f"no {what} at {path}")
    if not camera.is_file():
        raise FileNotFoundError(f"no camera file at {camera} (JSON: the scene camera's 4x4 M)")
    man = read_manifest(manifest_path(model))
    frames = load_frames(demo)
    scene = np.asarray(Image.open(image).convert("RGB"))
    mat = load_camera(camera)
    if man.height != man.width:
        raise ValueError(f"{model}: non-square model input {man.height}x{man.width}")
    # The whole-image resize of training and evaluation: normalised image coordinates,
    # and so M, are unchanged by it.
    small = fit_images(frames, man.height)
    obs = fit_images(scene[None], man.height)[0]
    if engine == "runtime":
        plan = _via_runtime(model, small, obs, mat, runtime, profile)
    else:
        plan = _via_onnx(model, small, obs, mat, man.frames, man.attribute_threshold)
    result = {
        "model_id": man.model_id,
        "engine": engine,
        "demo": str(demo),
        "demo_frames": len(frames),
        "image": str(image),
        "camera": mat.tolist(),
        "waypoints": plan,
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "plan.json").write_text(json.dumps(result, indent=1) + "\n")
    scale = max(1, 336 // scene.shape[1])
    draw_plan(scene, plan, mat, scale=scale).save(out / "plan.png")
    return result
