"""A test double of `awda-run` for the bridge's tests ONLY (never an evaluation path).

It speaks the wire protocol over stdio and follows a SetPlan plan in a straight line,
gripper open; FAKE_FAULT=kill:N | hang:N | garbage:N | error:N misbehaves at step N.
"""

from __future__ import annotations

import os
import signal
import sys
import time

import numpy as np

from awda.link import messages as m
from awda.link.framing import FrameStream, encode_frame
from awda.link.limits import PROTOCOL_VERSION


def main() -> None:
    fault, _, at = os.environ.get("FAKE_FAULT", "").partition(":")
    at = int(at) if at else -1
    size = int(os.environ.get("FAKE_SIZE", "64"))
    inp, out = FrameStream(sys.stdin.buffer), sys.stdout.buffer

    def send(msg: m.Message) -> None:
        out.write(encode_frame(msg))
        out.flush()

    plan: list[np.ndarray] = []
    target = 0
    while (msg := inp.read_message()) is not None:
        if isinstance(msg, m.Hello):
            send(m.HelloAck(PROTOCOL_VERSION, "fake", 4, size, size, 64))
        elif isinstance(msg, m.EpisodeStart):
            plan, target = [], 0
        elif isinstance(msg, m.DemoFrame | m.Observation) and msg.rgb.width != size:
            send(m.Error(m.ErrorCode.BAD_INPUT, f"image width {msg.rgb.width}, not {size}"))
        elif isinstance(msg, m.Observation):
            plan = [np.array([0.0, 0.6, 0.2])]
            send(m.PlanReport(m.Plan((m.Waypoint((0.0, 0.6, 0.2), m.AttributeMask(0)),)), 0))
        elif isinstance(msg, m.SetPlan):
            plan = [np.array(w.position) for w in msg.waypoints]
            send(m.PlanReport(m.Plan(msg.waypoints), 0))
        elif isinstance(msg, m.State):
            if msg.step == at:
                if fault == "kill":
                    os.kill(os.getpid(), signal.SIGKILL)
                if fault == "hang":
                    time.sleep(3600)
                if fault == "garbage":
                    out.write(b"\x05garbage\x00")
                    out.flush()
                    continue
                if fault == "error":
                    send(m.Error(m.ErrorCode.INTERNAL, "fake failure"))
                    continue
            tcp = np.array(msg.tcp)
            while target < len(plan) and np.linalg.norm(plan[target] - tcp) < 0.01:
                target += 1
            delta = np.zeros(3) if target >= len(plan) else 10 * (plan[target] - tcp)
            delta /= max(1.0, float(np.abs(delta).max()))
            status = m.PlanComplete() if target >= len(plan) else m.Running()
            send(
                m.Command(
                    m.Action(tuple(float(x) for x in delta), -1.0),
                    m.Primitive.MOVE,
                    min(target, 255),
                    msg.step % 7 == 3,
                    status,
                )
            )
        elif isinstance(msg, m.EpisodeEnd):
            send(m.EpisodeSummary(0, 0, msg.success, target, 0, 0, 0))


if __name__ == "__main__":
    main()
