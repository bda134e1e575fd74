"""Per-kind object heatmaps: where each of the scene's K objects stands in a frame.

A training-only auxiliary of the demo-path readout (`model.object_maps`): one logit map
per object kind over the stride-8 map of demo frame 0 and of o1, supervised by where
every object starts (`loss.objects_weight`). Pick-place's demo and target scenes hold
the same four objects in new places; the plan needs the one the demo handled, found in
o1 by appearance. A single "object now" label per sample teaches that slowly; four
labels per image, the same in every task, teach the trunk what each object looks like.
Without `model.object_select` nothing reads these maps at run time, so the exported graph
leaves them out; with it, MovedHead also gets o1's map of the kind the demo held
(`demo_object_map`).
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


def demo_object_map(maps: torch.Tensor, cue: torch.Tensor) -> torch.Tensor:
    """Object logits [N, 2K, h*w] (demo frame 0's K, then o1's) and the demo's grasp blob
    over demo frame 0 [N, h*w] -> [N, h*w]: o1's maps mixed by how much of each kind lies
    under the blob, so the held object's kind is looked up, not regressed. Scaled to mean
    1 per cell (a conv input); nothing is detached, so the plan's loss also shapes the maps."""
    k = maps.shape[1] // 2
    where = torch.softmax(maps.float(), -1)  # each kind's position, per frame
    held = (where[:, :k] * cue.unsqueeze(1)).sum(-1)  # [N, K]: each kind's overlap
    kind = held / held.sum(-1, keepdim=True).clamp(min=1e-9)
    return (kind.unsqueeze(-1) * where[:, k:]).sum(1) * maps.shape[-1]
