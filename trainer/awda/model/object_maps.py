"""Per-kind object heatmaps: where each of the scene's K objects stands in a frame.

A training-only auxiliary of the demo-path readout (`model.object_maps`): one logit map
per object kind over the stride-8 map of demo frame 0 and of o1, supervised by where
every object starts (`loss.objects_weight`). Pick-place's demo and target scenes hold
the same four objects in new places; the plan needs the one the demo handled, found in
o1 by appearance. A single "object now" label per sample teaches that slowly; four
labels per image, the same in every task, teach the trunk what each object looks like.
Nothing reads these maps at run time, so the exported graph leaves them out.
"""

from __future__ import annotations

import torch
from torch import nn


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

    def forward(self, fine: torch.Tensor, coarse: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat((fine, self.up(coarse)), 1)).float().flatten(2)
