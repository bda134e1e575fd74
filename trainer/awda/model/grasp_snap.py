"""The grasp where the object is: a readout rule for the demo-path network.

With `attr_from: start` the runtime grasps at the first waypoint of a set where "object
in gripper" turns on, and expects the object there. The plan's waypoints are a mixture of
the demo's tool points plus the object's move, and that sum lands ~6 cm from the object on
held-out pick-place pairs, while MovedHead's own "object now" (the chosen kind's map in o1)
is within ~2.5 cm (docs/BENCHMARKS.md, session 33). `model.grasp_at_object` puts that
waypoint on "object now" outside training; the losses still train the unsnapped plan.
"""

from __future__ import annotations

import torch

from awda.model.waypoints import ATTRIBUTE_ON, SETS


def prefix_counts() -> torch.Tensor:
    """[15, 15]: column j sums the waypoints up to and including j of j's own set."""
    n = SETS[-1][1]
    m = torch.zeros(n, n)
    for a, b in SETS:
        m[a:b, a:b] = torch.triu(torch.ones(b - a, b - a))
    return m


def snap_grasp(plan: torch.Tensor, point: torch.Tensor, counts: torch.Tensor) -> torch.Tensor:
    """plan [B, H, 15, 3 + k] (u, v, w, attributes), point [B, 3] (u, v, w), counts from
    `prefix_counts` -> the plan with each set's first "on" waypoint moved to `point`.
    Made of a comparison, a product and a clamp, so the rule exports as plain ONNX."""
    on = (plan[..., 3] > ATTRIBUTE_ON).to(plan.dtype)  # [B, H, 15]
    first = on * (2 - on @ counts.to(plan.dtype)).clamp(0, 1)  # 1 only where the count is 1
    first = first.unsqueeze(-1)  # a blend with weights 0 and 1: either value exactly
    uvw = (1 - first) * plan[..., :3] + first * point[:, None, None, :].to(plan.dtype)
    return torch.cat((uvw, plan[..., 3:]), -1)
