"""Record the eye-in-hand depth image at the moment an oracle grasp starts centring (or a
later one of the episode, `--frame N`).

Runs oracle episodes in-process (one worker, the real `awda-run`), catches the first depth
image the runtime asks for in each episode (the grasp's first hover step) and writes it
as a localiser fixture: `<name>.depth` (u16 millimetres, little-endian, row-major; 0 =
no reading, also for readings beyond 65.535 m) and `<name>.txt` (camera, tcp, the plan's
grasp point and the object's true position, robot frame). The Rust tests in
runtime/core/tests/recorded.rs localise the object in them.

    MUJOCO_GL=egl PYTHONPATH=trainer .venv/bin/python bench/record_depth.py \
        --task sweep-into --seed 0 --episode 0 --out runtime/core/tests/fixtures
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from episode_args import episode_parser

REPO = Path(__file__).resolve().parents[1]


def _object_position(scene) -> np.ndarray:
    if hasattr(scene, "observation"):  # robosuite: [tcp, gripper, target object]
        return np.array(scene.observation()[4:7], np.float64)
    # a copy: the env returns a view of its state, which the episode then moves
    return np.array(scene.env.unwrapped._get_pos_objects()[:3], np.float64)


def record(
    task: str,
    seed: int,
    episode: int,
    profile: str,
    runtime: str | None,
    out: Path,
    name: str,
    frame: int = 0,
):
    from awda.eval import bridge
    from awda.eval.episodes import EpisodeSpec, resolve_tasks, variation_seed
    from awda.eval.runner import EpisodeRunner, RunSettings
    from awda.eval.runtime_process import find_runtime

    (task,) = resolve_tasks(task)
    variation = variation_seed(seed, episode)  # as `awda eval --seed SEED` numbers them

    captured: dict = {}
    original = bridge.wire.depth
    runner_ref: list = []

    seen = [0]

    def capture(view):
        obs = original(view)  # the wire's own u16 millimetres: the fixture's format
        seen[0] += 1
        if "depth" not in captured and seen[0] > frame:
            scene = runner_ref[0].scene
            captured.update(
                depth=bytes(obs.depth.data),
                shape=view.depth.shape,
                position=np.asarray(view.position, np.float64),
                rotation=np.asarray(view.rotation, np.float64),
                k=view.intrinsics,
                tcp=np.asarray(scene.tcp(), np.float64),
                object=_object_position(scene),
            )
        return obs

    bridge.wire.depth = capture
    with tempfile.TemporaryDirectory() as tmp:
        s = RunSettings.oracle(str(find_runtime(runtime)), profile, tmp)
        runner = EpisodeRunner(s)
        runner_ref.append(runner)
        try:
            row = runner.run(
                EpisodeSpec(task, 0, variation, demo_path=None, demo_seed=None)
            )
        finally:
            runner.close()
            bridge.wire.depth = original
    if "depth" not in captured:
        raise SystemExit(
            f"{task} variation {variation}: the runtime never asked for depth"
        )
    # where the grasp expects its object (runtime plan::grasp_point): the middle of the
    # segment into the first waypoint whose "object in gripper" is on, at its lower end
    plan = [np.asarray(w["position"], np.float64) for w in row["plan"]]
    i = next(i for i, w in enumerate(row["plan"]) if w["attributes"] & 1)
    a, b = plan[max(i - 1, 0)], plan[i]
    guess = np.array([(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, min(a[2], b[2])])
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.depth").write_bytes(captured["depth"])
    k = captured["k"]
    h, w = captured["shape"]
    vec = lambda v: " ".join(f"{float(x):.6f}" for x in np.ravel(v))
    fx, fy, cx, cy = (float(x) for x in k)
    text = [
        (
            f"# {task} variation {variation} (seed {seed}, episode {episode}), oracle episode: "
            f"success {row['success']}, steps {row['steps']}, failure {row['failure']}"
        ),
        f"# recorded by bench/record_depth.py at depth image {frame} of the episode (0: the",
        "# grasp's first hover step); guess is the",
        "# plan's grasp point (the middle of the segment into the grasp's waypoint)",
        f"width {w}",
        f"height {h}",
        f"intrinsics {fx:.6f} {fy:.6f} {cx:.6f} {cy:.6f}",
        f"camera_position {vec(captured['position'])}",
        f"camera_rotation {vec(captured['rotation'])}",
        f"tcp {vec(captured['tcp'])}",
        f"guess {vec(guess)}",
        f"object {vec(captured['object'])}",
    ]
    (out / f"{name}.txt").write_text("\n".join(text) + "\n")
    print(
        f"{name}: object {captured['object'].round(4)}, guess {np.round(guess, 4)}, "
        f"tcp {captured['tcp'].round(4)}, success {row['success']} ({row['failure']})"
    )


def main() -> None:
    ap = episode_parser(__doc__)
    ap.add_argument(
        "--out", default=str(REPO / "runtime" / "core" / "tests" / "fixtures")
    )
    ap.add_argument(
        "--name", default=None, help="fixture name (default: TASK-sSEEDeEPISODE)"
    )
    ap.add_argument(
        "--frame",
        type=int,
        default=0,
        help="record the episode's N-th depth image (0: first)",
    )
    a = ap.parse_args()
    name = a.name or f"{a.task}-s{a.seed}e{a.episode}" + (
        f"f{a.frame}" if a.frame else ""
    )
    record(a.task, a.seed, a.episode, a.profile, a.runtime, Path(a.out), name, a.frame)


if __name__ == "__main__":
    main()
