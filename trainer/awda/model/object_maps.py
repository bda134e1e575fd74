"""Per-kind object heatmaps: where each of the scene's K objects stands in a frame.

A training-only auxiliary of the demo-path readout (`model.object_maps`): one logit map
per object kind over the stride-8 map of demo frame 0 and of o1, supervised by where
every object starts (`loss.objects_weight`). Pick-place's demo and target scenes hold
the same four objects in new places; the plan needs the one the demo handled, found in
o1 by appearance. A single "object now" label per sample teaches that slowly; four
labels per image, the same in every task, teach the trunk what each object looks like.
Without `model.object_select` nothing reads these maps at run time, so the exported graph
leaves them out. With it, the kind that moved between the demo's first and last frames
(`moved_kind`) is the demo's object, and its maps in demo frame 0 and o1 replace
MovedHead's own "object then" and "object now" heatmaps.
"""

from __future__ import annotations

import torch
from torch import nn

from awda.model.demo_path import cell_centres


class ObjectMapsHead(nn.Module):
    """Fine [N, Cf, h, w] and coarse [N, Cc, h', w'] trunk maps -> [N, K, h*w] logits."""

    HIDDEN = 64

    def __init__(self, fine: int, coarse: int, height: int, width: int, kinds: int) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(fine + coarse, self.HIDDEN, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(self.HIDDEN, kinds, 3, 1, 1),
        )
        self.up = nn.Upsample(size=(height, width), mode="nearest")
        self.register_buffer("grid", cell_centres(height, width), persistent=False)

    def forward(self, fine: torch.Tensor, coarse: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat((fine, self.up(coarse)), 1)).float().flatten(2)


KIND_TEMPERATURE = 0.005  # (u, v) units (the image spans 2): a near-hard choice of kind


def moved_kind(first: torch.Tensor, last: torch.Tensor, grid: torch.Tensor) -> torch.Tensor:
    """Object logits [N, K, h*w] of the demo's first and last frames, over the cell centres
    grid [h*w, 2] -> [N, K] weights of the kind that moved most during the demo: the demo
    handles one object and leaves the others where they stood, so no grasp has to be read
    from the tool. A choice, not a learnt quantity: no gradient flows through it."""
    with torch.no_grad():
        uv = [torch.softmax(m.float(), -1) @ grid for m in (first, last)]
        moved = (uv[0] - uv[1]).norm(dim=-1)  # [N, K]
        return torch.softmax(moved / KIND_TEMPERATURE, -1)


def chosen_maps(maps: torch.Tensor, kind: torch.Tensor) -> torch.Tensor:
    """Object logits [N, F, K, h*w] of F frames and kind weights [N, K] -> [N, F, h*w]:
    each frame's position distribution of the chosen kind."""
    where = torch.softmax(maps.float(), -1)
    return (kind.view(kind.shape[0], 1, -1, 1) * where).sum(2)
