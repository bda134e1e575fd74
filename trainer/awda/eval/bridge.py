"""The robot side of the link: any family's `Scene` driven by `awda-run`.

Per episode: EpisodeStart, then demo frames + o1 (or SetPlan), the runtime's plan, then
State -> Command every step (depth attached when the last Command asked for it), then
EpisodeEnd -> EpisodeSummary. The bridge only moves data and applies actions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from awda.eval import conversions as wire
from awda.eval.runtime_process import RuntimeFault, RuntimeLink
from awda.families.scene import Scene
from awda.link import messages as m
from awda.link.limits import PROTOCOL_VERSION
from awda.link.profile import RobotProfile

MAX_STEPS = 500


@dataclass(frozen=True)
class Timeouts:
    """Seconds to wait for each answer (a longer one for the model's plan)."""

    hello: float = 30.0
    plan: float = 120.0
    step: float = 10.0


@dataclass
class Rollout:
    """What one episode did, as the robot saw it."""

    success: bool = False
    steps: int = 0
    plan: list[dict] = field(default_factory=list)
    trace: list[list] = field(default_factory=list)  # [primitive, waypoint, status, first, n]
    tcp: list[list[float]] = field(default_factory=list)
    obj: list[list[float]] = field(default_factory=list)
    grip: list[float] = field(default_factory=list)  # gripper opening, as sent
    depth_requests: int = 0
    summary: dict | None = None
    fault: RuntimeFault | None = None
    o1: np.ndarray | None = None
    frames: list[np.ndarray] = field(default_factory=list)  # every k-th step, for a video

    def add_command(self, step: int, cmd: m.Command) -> None:
        status = type(cmd.status).__name__
        if isinstance(cmd.status, m.Holding):
            status += f":{cmd.status.reason.value}"
        key = [cmd.primitive.value, int(cmd.waypoint), status]
        if self.trace and self.trace[-1][:3] == key:
            self.trace[-1][4] += 1
        else:
            self.trace.append([*key, step, 1])


class Bridge:
    """Owns one runtime process (restarted after a fault) and runs episodes through it."""

    def __init__(
        self,
        argv: list[str],
        profile: RobotProfile,
        timeouts: Timeouts = Timeouts(),
        stderr_path: Path | None = None,
        on_step: Callable[[int], None] | None = None,
    ) -> None:
        self.argv = argv
        self.on_step = on_step  # called before each State is sent (tests inject faults)
        self.profile = profile
        self.timeouts = timeouts
        self.stderr_path = stderr_path
        self.link: RuntimeLink | None = None
        self.ack: m.HelloAck | None = None

    def connect(self) -> m.HelloAck:
        """Start the runtime if needed and say hello."""
        if self.link is None or not self.link.alive:
            self.drop()
            self.link = RuntimeLink(self.argv, self.stderr_path)
            self.link.send(m.Hello(protocol=PROTOCOL_VERSION, robot=self.profile.name))
            self.ack = self.link.expect(m.HelloAck, self.timeouts.hello)
        return self.ack

    def drop(self) -> None:
        """Kill the runtime (after a fault, or at the end)."""
        if self.link is not None:
            self.link.close()
        self.link, self.ack = None, None

    def run(
        self,
        scene: Scene,
        episode: int,
        seed: int,
        demo: np.ndarray | None = None,
        plan: tuple[m.Waypoint, ...] | None = None,
        max_steps: int = MAX_STEPS,
        model_size: int | None = None,
        frame_every: int = 0,
    ) -> Rollout:
        """One episode in variation `seed`, from a demo [N, H, W, 3] or a given plan.

        A misbehaving runtime ends the episode as a failure with `fault` set; the runtime
        is then dropped so the next episode starts a fresh one. Images go to the runtime
        at `model_size` (the manifest's), resized as in training.
        """
        out = Rollout()
        obs = scene.reset(seed)
        out.o1 = scene.rgb()
        self.frame_every = frame_every
        try:
            self._episode(scene, obs, episode, seed, demo, plan, max_steps, model_size, out)
        except RuntimeFault as e:
            out.fault = e
            self.drop()
        return out

    def _episode(
        self,
        scene: Scene,
        obs: np.ndarray,
        episode: int,
        seed: int,
        demo: np.ndarray | None,
        plan: tuple[m.Waypoint, ...] | None,
        max_steps: int,
        model_size: int | None,
        out: Rollout,
    ) -> None:
        ack = self.connect()
        link = self.link
        frames = np.arange(0)
        if plan is None:
            if demo is None:
                raise ValueError("an episode needs a demo or a plan")
            frames = wire.pick_frames(len(demo), max(ack.max_demo_frames, 2))
        view = scene.depth()
        link.send(
            m.EpisodeStart(
                episode=episode,
                seed=seed,
                camera=wire.camera_matrix(scene.camera_matrix),
                eye_in_hand=wire.intrinsics(view),
                demo_frames=len(frames),
            )
        )
        if plan is None:
            size = model_size or out.o1.shape[0]
            clip = wire.fit_images(demo[frames], size)
            for i, img in enumerate(clip):
                link.send(m.DemoFrame(index=i, rgb=wire.rgb(img)))
            link.send(m.Observation(rgb=wire.rgb(wire.fit_images(out.o1[None], size)[0])))
        else:
            link.send(m.SetPlan(waypoints=plan))
        report = link.expect(m.PlanReport, self.timeouts.plan)
        out.plan = wire.plan_to_json(report)
        scale = self.profile.action.metres_per_unit / float(scene.action_scale)
        want_depth = False
        out.tcp.append(_r(scene.tcp()))
        out.obj.append(_r(scene.observed(obs).object))
        out.grip.append(round(float(scene.observed(obs).gripper), 3))
        for t in range(max_steps):
            if self.on_step is not None:
                self.on_step(t)
            depth = wire.depth(scene.depth()) if want_depth else None
            out.depth_requests += int(want_depth)
            link.send(
                m.State(
                    step=t,
                    tcp=tuple(float(x) for x in scene.tcp()),
                    gripper=scene.observed(obs).gripper,
                    depth=depth,
                )
            )
            cmd = link.expect(m.Command, self.timeouts.step)
            action = np.array([*cmd.action.delta, cmd.action.gripper], np.float64)
            if not np.all(np.isfinite(action)):
                raise RuntimeFault("runtime_garbage", f"non-finite action {action.tolist()}")
            action[:3] *= scale
            out.add_command(t, cmd)
            obs, success, truncated = scene.step(np.clip(action, -1.0, 1.0))
            out.steps = t + 1
            out.tcp.append(_r(scene.tcp()))
            out.obj.append(_r(scene.observed(obs).object))
            out.grip.append(round(float(scene.observed(obs).gripper), 3))
            want_depth = bool(cmd.want_depth)
            if self.frame_every and out.steps % self.frame_every == 0:
                out.frames.append(scene.rgb())
            if success:
                out.success = True
                break
            if truncated:
                break
        link.send(m.EpisodeEnd(success=out.success))
        s = link.expect(m.EpisodeSummary, self.timeouts.step)
        out.summary = {
            "steps": s.steps,
            "success": s.success,
            "waypoints_reached": s.waypoints_reached,
            "aborts": s.aborts,
            "holds": s.holds,
            "retries": s.retries,
        }


def _r(v: np.ndarray) -> list[float]:
    return [round(float(x), 5) for x in v]
