"""Run episodes: one scene (of the task's family) and one runtime process per worker process."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from awda.eval.episodes import EpisodeSpec


@dataclass(frozen=True)
class RunSettings:
    """What every worker needs (picklable)."""

    runtime: str  # the awda-run binary
    profile: str  # robot profile TOML
    model: str | None  # ONNX file; None = oracle mode (runtime without a model)
    model_id: str
    mode: str  # "model" | "oracle" | "copy-demo" | "shift-demo"
    image_size: int  # what the model takes (manifest H = W)
    out: str
    render_size: int = 112  # what the scene renders: the eval pool's frame size
    pictures: bool = True
    max_steps: int = 500
    oracle_iters: int = 200
    video_every: int = 0  # > 0: a GIF of every k-th step beside each picture
    timeouts: dict[str, float] = field(default_factory=dict)
    record: str | None = None  # awda-run --record FILE (one worker: a golden episode)

    @classmethod
    def oracle(cls, runtime: str, profile: str, out: str) -> RunSettings:
        """One in-process oracle worker without pictures (the bench scripts' tracer)."""
        return cls(
            runtime=runtime,
            profile=profile,
            model=None,
            model_id="oracle",
            mode="oracle",
            image_size=112,
            out=out,
            pictures=False,
        )

    def argv(self) -> list[str]:
        argv = [self.runtime, "--profile", self.profile]
        argv += ["--record", self.record] if self.record else []
        return argv + (["--model", self.model] if self.model else [])


class EpisodeRunner:
    """Per-process state: the runtime bridge and the current task's scene."""

    def __init__(self, s: RunSettings) -> None:
        import torch

        from awda.eval.bridge import Bridge, Timeouts
        from awda.link.profile import read_profile

        torch.set_num_threads(1)  # one core per worker; the soft-DTW fit is tiny
        self.s = s
        self.profile = read_profile(s.profile)
        logs = Path(s.out) / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        import os

        self.bridge = Bridge(
            s.argv(),
            self.profile,
            Timeouts(**s.timeouts),
            stderr_path=logs / f"runtime-{os.getpid()}.log",
        )
        self.scene = None

    def _scene(self, task: str):
        from awda.families import registry

        depth = self.profile.eye_in_hand.intrinsics.width
        fam = registry.of_task(task)  # its executing robot; one scene per process
        self.scene = fam.scene_for(self.scene, fam.executor, task, self.s.render_size, depth)
        return self.scene

    def close_scene(self) -> None:
        if self.scene is not None:
            self.scene.close()
            self.scene = None

    def close(self) -> None:
        self.bridge.drop()
        self.close_scene()

    def run(self, spec: EpisodeSpec) -> dict[str, Any]:
        """One episode -> its results row (pictures written as a side effect)."""
        from awda.eval import conversions as wire
        from awda.eval.expert import expert_reference
        from awda.eval.outcome import failure_reason

        t0 = time.perf_counter()
        scene = self._scene(spec.task)
        ref = expert_reference(scene, spec.task, spec.variation)
        demo, plan, oracle = None, None, None
        if self.s.mode in ("oracle", "copy-demo", "shift-demo"):
            from awda.eval.oracle import fit_oracle

            # oracle: the episode's own expert; copy-demo: the demo's recorded path, as
            # if the new scene were the demo's (the trivial policy every model must beat);
            # shift-demo: that path moved with the object and the goal (privileged: the
            # simulator's positions; the bound of the displacement head's correction)
            source = ref if self.s.mode == "oracle" else demo_reference(spec.demo_path)
            if self.s.mode == "shift-demo":
                read = registry_objects(spec.task)
                source = shifted_reference(source, scene, read, spec.demo_path, spec.variation)
            oracle = fit_oracle(source, scene.camera_matrix, iters=self.s.oracle_iters)
            plan = wire.waypoints(oracle.xyz, oracle.bits)
        else:
            from awda.data.storage import load_trajectory

            demo = load_trajectory(spec.demo_path).frames
        roll = self.bridge.run(
            scene,
            spec.episode,
            spec.variation,
            demo=demo,
            plan=plan,
            max_steps=self.s.max_steps,
            model_size=self.s.image_size,
            frame_every=self.s.video_every,
        )
        fault = roll.fault.reason if roll.fault else None
        row: dict[str, Any] = {
            "model": self.s.model_id,
            "mode": self.s.mode,
            **asdict(spec),
            "success": roll.success,
            "steps": roll.steps,
            "failure": failure_reason(roll.success, roll.tcp, roll.obj, ref, fault),
            "fault_detail": roll.fault.detail if roll.fault else None,
            "plan": roll.plan,
            "trace": roll.trace,
            "summary": roll.summary,
            "depth_requests": roll.depth_requests,
            "expert": {
                "steps": ref.num_steps,
                "success": ref.success,
                "grasps": ref.grasps,
                "interaction_point": [round(float(x), 4) for x in ref.interaction_point()],
            },
            "oracle_loss": oracle.loss if oracle else None,
            "oracle_fit_cm": round(oracle.fit_cm, 2) if oracle else None,
            "seconds": round(time.perf_counter() - t0, 3),
        }
        if self.s.pictures:
            from awda.eval.pictures import episode_picture, picture_name

            path = Path(self.s.out) / "pictures" / picture_name(row)
            episode_picture(
                path, demo, roll.o1, scene.rgb(), roll.plan, scene.camera_matrix, title=_title(row)
            )
            row["picture"] = str(path.relative_to(self.s.out))
            if roll.frames:
                from awda.eval.pictures import write_gif

                gif = path.with_suffix(".gif")
                write_gif(gif, [roll.o1, *roll.frames])
                row["video"] = str(gif.relative_to(self.s.out))
        return row


def demo_reference(path: str | None):  # noqa: ANN201 - awda.eval.expert.Reference
    """The recorded path of an eval-pool demo as an expert reference, its attributes
    mined as the oracle's are (the stored column 0 kept)."""
    import numpy as np

    from awda.data.mining import mine_hand_closed
    from awda.data.storage import load_trajectory
    from awda.eval.expert import Reference

    if path is None:
        raise ValueError("copy-demo needs a demo (an eval-pool trajectory)")
    traj = load_trajectory(path)
    return Reference(
        tcp=traj.tcp.astype(np.float64),
        attributes=np.stack((traj.attributes[:, 0], mine_hand_closed(traj.action)), 1).astype(
            np.uint8
        ),
        success=bool(traj.success.any()),
        object_start=np.full(3, np.nan),
    )


def registry_objects(task: str):  # noqa: ANN201 - Callable[[Scene], np.ndarray]
    """The task family's reader of a scene's (object, goal); refused where it has none."""
    from awda.families import registry

    family = registry.of_task(task)
    if family.scene_objects is None:
        raise ValueError(f"shift-demo: the {family.name} family does not say where objects are")
    return family.scene_objects


def shifted_reference(demo, scene, read, path: str, variation: int):  # noqa: ANN001, ANN201
    """The demo's path moved by how far the object (until the demo grasps) and the goal
    (from then on) moved from the demo's scene to variation `variation`'s; `read` gives
    a scene's current (object, goal)."""
    from dataclasses import replace

    import numpy as np

    from awda.data.storage import load_trajectory

    scene.reset(variation)
    now = read(scene)
    scene.reset(load_trajectory(path).seed)  # the episode resets its own variation after
    moved = now - read(scene)
    on = np.flatnonzero(demo.attributes[:, 0])
    grasp = on[0] if len(on) else demo.num_steps
    tcp = demo.tcp.copy()
    tcp[:grasp] += moved[0]
    tcp[grasp:] += moved[1]
    return replace(demo, tcp=tcp)


def _title(row: dict[str, Any]) -> str:
    verdict = "SUCCESS" if row["success"] else f"FAIL ({row['failure']})"
    return f"{row['task']} #{row['episode']} [{row['mode']}] {verdict} in {row['steps']} steps"


_RUNNER: EpisodeRunner | None = None


def _init_worker(s: RunSettings) -> None:
    global _RUNNER
    import atexit

    _RUNNER = EpisodeRunner(s)
    atexit.register(_RUNNER.close)


def _run_in_worker(spec: EpisodeSpec) -> dict[str, Any]:
    return _guarded(_RUNNER, spec)


def _guarded(runner: EpisodeRunner, spec: EpisodeSpec) -> dict[str, Any]:
    """Any error of the bridge or the scene becomes a recorded failure, not a crash."""
    try:
        return runner.run(spec)
    except Exception as e:  # noqa: BLE001 - an evaluation must go on
        runner.bridge.drop()
        runner.close_scene()
        return {
            "model": runner.s.model_id,
            "mode": runner.s.mode,
            **asdict(spec),
            "success": False,
            "steps": 0,
            "failure": "bridge_error",
            "fault_detail": f"{type(e).__name__}: {e}",
            "plan": [],
            "trace": [],
        }


def run_episodes(
    specs: list[EpisodeSpec], s: RunSettings, workers: int, on_row: Callable[[dict[str, Any]], None]
) -> None:
    """Run `specs` (sorted by task so workers keep their scene), calling on_row per result."""
    specs = sorted(specs, key=lambda e: (e.task, e.episode))
    if workers <= 1:
        runner = EpisodeRunner(s)
        try:
            for spec in specs:
                on_row(_guarded(runner, spec))
        finally:
            runner.close()
        return
    import multiprocessing as mp

    from awda.link.profile import read_profile

    # A worker whose initializer raises is replaced by the pool forever (a hang, not an
    # error): what a worker would reject is checked here first.
    read_profile(s.profile)
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers, initializer=_init_worker, initargs=(s,), maxtasksperchild=None) as pool:
        for row in pool.imap_unordered(_run_in_worker, specs, chunksize=1):
            on_row(row)


def episodes_per_second(rows: list[dict[str, Any]], wall: float) -> float:
    return len(rows) / wall if wall > 0 else float("nan")
