"""The grasp where the object is: a readout rule for the demo-path network.

The plan's waypoints are a mixture of the demo's tool points plus the object's move, and
on held-out pick-place pairs the grasp that sum gives lands ~6 cm from the object, while
MovedHead's own "object now" (the chosen kind's map in o1) is within ~2.5 cm
(docs/BENCHMARKS.md, session 33). `model.grasp_at_object` moves the plan so that the
runtime's expected object is "object now", outside training; the losses still train the
unsnapped plan. Where the runtime expects a grasp's object depends on the model's
attribute timing (`loss.attr_from`, the manifest's `attributes_from`):

- "start": at each set's first waypoint where "object in gripper" is on; that waypoint
  is put on "object now".
- "end" (the paper's): half way (in x, y) from the waypoint before it to it, at the lower
  of the two. The rule takes the one before as the lower (a plan that lifts after its
  grasp) and shifts both by one offset, so the lift's shape stays; a set's first
  waypoint that is already "on" is put on the point.
"""

from __future__ import annotations

import torch

from awda.model.waypoints import ATTRIBUTE_ON, SETS

TIMINGS = ("start", "end")


def prefix_counts() -> torch.Tensor:
    """[15, 15]: column j sums the waypoints up to and including j of j's own set."""
    n = SETS[-1][1]
    m = torch.zeros(n, n)
    for a, b in SETS:
        m[a:b, a:b] = torch.triu(torch.ones(b - a, b - a))
    return m


def set_matrices() -> torch.Tensor:
    """[3, 15, 15]: `prefix_counts`; "back one" (x @ it moves each set's entries one
    waypoint earlier, dropping the set's first); "same set" (sums within a set)."""
    n = SETS[-1][1]
    back, same = torch.zeros(n, n), torch.zeros(n, n)
    for a, b in SETS:
        same[a:b, a:b] = 1
        for i in range(a + 1, b):
            back[i, i - 1] = 1
    return torch.stack((prefix_counts(), back, same))


def snap_grasp(
    plan: torch.Tensor, point: torch.Tensor, mats: torch.Tensor, timing: str = "start"
) -> torch.Tensor:
    """plan [B, H, 15, 3 + k] (u, v, w, attributes), point [B, 3] (u, v, w), mats from
    `set_matrices` -> the plan moved so that each set's grasp expects its object at
    `point` under `timing`. Comparisons, products and clamps: plain ONNX."""
    if timing not in TIMINGS:
        raise ValueError(f"timing {timing!r} not in {TIMINGS}")
    counts, back, same = mats.to(plan.dtype).unbind(0)
    on = (plan[..., 3] > ATTRIBUTE_ON).to(plan.dtype)  # [B, H, 15]
    first = on * (2 - on @ counts).clamp(0, 1)  # 1 only where the count is 1
    uvw, p = plan[..., :3], point[:, None, None, :].to(plan.dtype)
    if timing == "start":  # a blend with weights 0 and 1: either value exactly
        f = first.unsqueeze(-1)
        return torch.cat(((1 - f) * uvw + f * p, plan[..., 3:]), -1)
    prev = first @ back  # the waypoint before each set's first "on" one
    has_prev = (prev @ same).unsqueeze(-1)  # per waypoint: its set has one
    lone = first.unsqueeze(-1) * (1 - has_prev)  # a first "on" that opens its set
    prev, first = prev.unsqueeze(-1), first.unsqueeze(-1)
    w_uv = 0.5 * (prev + first) * has_prev + lone  # x, y half way; alone, itself
    w_w = prev + lone  # depth: the one before, taken as the lower (or itself alone)
    weights = torch.cat((w_uv.expand(*w_uv.shape[:-1], 2), w_w), -1)
    expected = same @ (weights * uvw)  # [B, H, 15, 3]: every waypoint its set's value
    moved = uvw + (prev + first) * (p - expected)
    return torch.cat((moved, plan[..., 3:]), -1)
