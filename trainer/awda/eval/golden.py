"""Golden outputs of a shipped model, regenerated only on purpose (`awda golden`).

`models/golden/<model>/` holds:
- `demo.u8`, `obs.u8`: the model's inputs, real frames (an eval-pool demo, bracket-sampled
  at the middle of each bracket, and another variation's scene), raw u8 in tensor order;
- `waypoints.f32`: onnxruntime's output on them, raw little-endian f32;
- `episode.awdarec`: an `awda-run --record` session of one held-out episode with the model;
- `oracle.awdarec`: a session of one oracle-plan (`SetPlan`) episode that grasps;
- `trace.json`: that episode's primitive trace, [primitive, waypoint, status, first, n];
- `golden.json`: what made them.

`trainer/tests/test_shipped_models.py` checks the outputs through onnxruntime and
`runtime/cli/tests/shipped.rs` through tract, replays both sessions bit for bit and
checks the trace. An existing file that would change is refused unless `overwrite`.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
from pathlib import Path

import numpy as np

from awda.eval.runtime_process import REPO

GOLDEN_ROOT = REPO / "models" / "golden"


def model_inputs(model: Path, pool: Path, task: str) -> tuple[np.ndarray, np.ndarray]:
    """Real inputs at the model's size: demo [1, T, H, W, 3] and obs [1, H, W, 3]."""
    from awda.data.storage import TrajectoryStore
    from awda.eval.conversions import fit_images
    from awda.eval.demo import ensure_pool
    from awda.eval.evaluate import manifest_path
    from awda.link.manifest import read_manifest
    from awda.train.samples import bracket_indices

    man = read_manifest(manifest_path(model))
    store = TrajectoryStore(ensure_pool(pool, task))
    first, second = (store.load(e).frames for e in store.entries(split="eval", task=task)[:2])
    clip = first[bracket_indices(len(first), man.frames, None)]
    return fit_images(clip, man.height)[None], fit_images(second[:1], man.height)


def run_onnx(model: Path, demo: np.ndarray, obs: np.ndarray) -> np.ndarray:
    """The model's output through onnxruntime, one thread."""
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sess = ort.InferenceSession(str(model), opts, providers=["CPUExecutionProvider"])
    return sess.run(["waypoints"], {"demo": demo, "obs": obs})[0]


def make_golden(model: Path, task: str, oracle_task: str, work: Path) -> dict[str, bytes]:
    """Every golden file's bytes, made in `work`."""
    from awda.eval.demo import run_demo
    from awda.eval.evaluate import evaluate
    from awda.eval.runtime_process import find_runtime
    from awda.families import registry

    demo, obs = model_inputs(model, work / "pool", task)
    waypoints = run_onnx(model, demo, obs).astype("<f4")
    row = run_demo(model, task, work / "demo", record=work / "episode.awdarec")
    evaluate(
        models=[],
        oracle=True,
        tasks=[oracle_task],
        episodes=1,
        seed=0,
        workers=1,
        out=work / "oracle",
        data_root=None,
        runtime=str(find_runtime()),
        profile=str(registry.of_task(oracle_task).profile),
        pictures=False,
        record=work / "oracle.awdarec",
        log=lambda _: None,
    )
    (oracle,) = [json.loads(line) for line in (work / "oracle" / "episodes.jsonl").open()]
    from awda.eval.demo import REPO

    # relative to the repository: the runtime's tests find the model from any clone
    name = model.resolve().relative_to(REPO) if model.resolve().is_relative_to(REPO) else model
    about = {
        "model": str(name),
        "model_sha256": hashlib.sha256(model.read_bytes()).hexdigest(),
        "inputs": f"eval-pool demos of {task}, bracket middles; scene = another variation",
        "episode": {k: row[k] for k in ("task", "variation", "demo_seed", "success", "steps")},
        "oracle": {k: oracle[k] for k in ("task", "variation", "success", "steps")},
        "regenerate": f"awda golden --model {name} --task {task} --oracle-task {oracle_task}",
    }
    trace = "[\n" + ",\n".join(json.dumps(r) for r in oracle["trace"]) + "\n]\n"
    return {
        "demo.u8": demo.tobytes(),
        "obs.u8": obs.tobytes(),
        "waypoints.f32": waypoints.tobytes(),
        "episode.awdarec": (work / "episode.awdarec").read_bytes(),
        "oracle.awdarec": (work / "oracle.awdarec").read_bytes(),
        "trace.json": trace.encode(),
        "golden.json": (json.dumps(about, indent=1) + "\n").encode(),
    }


def install(files: dict[str, bytes], dest: Path, overwrite: bool) -> list[str]:
    """Writes the files; returns the names that changed. Refuses changes unless `overwrite`."""
    from awda.link.manifest import write_atomic

    changed = [
        n for n, b in files.items() if not (dest / n).is_file() or (dest / n).read_bytes() != b
    ]
    existing = [n for n in changed if (dest / n).exists()]
    if existing and not overwrite:
        raise FileExistsError(
            f"{dest}: would change {', '.join(existing)}; pass --overwrite to replace them"
        )
    for name in changed:
        write_atomic(dest / name, files[name])
    return changed


def regenerate(model: Path, task: str, oracle_task: str, overwrite: bool) -> list[str]:
    """Makes the golden files of `model` and installs them under models/golden/."""
    if not model.is_file():
        raise FileNotFoundError(f"no model at {model}: goldens are made for a shipped model")
    with tempfile.TemporaryDirectory(prefix="awda-golden-") as tmp:
        files = make_golden(model, task, oracle_task, Path(tmp))
    return install(files, GOLDEN_ROOT / model.stem, overwrite)
