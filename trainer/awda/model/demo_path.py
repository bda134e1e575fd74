"""The demo-path readout: read the tool's path out of the demo's frames, then correct it.

Copying the demo's own recorded path into the new scene already succeeds far more often
than a plan regressed from scratch (docs/BENCHMARKS.md, "copy-demo"). This readout starts
from that: a head shared by every frame finds the tool centre point (u, v by soft-argmax
over a stride-8 map, its depth w, and "object in gripper"), a pointer picks for each of
the 15 waypoints a soft mixture of the demo frames' points, and the paper's readout of
o1's attended tokens adds a correction (zero at the start). The per-frame head is
supervised by the recorded states (training only), so it learns a task-agnostic skill
from every frame of every trajectory. Everything stays inside one graph: the exported
tensor contract is unchanged.
"""

from __future__ import annotations

import torch
from torch import nn

from awda.model.readout import WaypointReadout
from awda.model.waypoints import LABEL_SCALE, SETS


def cell_centres(height: int, width: int) -> torch.Tensor:
    """[h*w, 2] (u, v) of each cell's centre: u -1..1 left to right, v +1..-1 top down."""
    v = 1 - (2 * torch.arange(height, dtype=torch.float32) + 1) / height
    u = (2 * torch.arange(width, dtype=torch.float32) + 1) / width - 1
    vv, uu = torch.meshgrid(v, u, indexing="ij")
    return torch.stack((uu.flatten(), vv.flatten()), 1)


class FramePointHead(nn.Module):
    """Fine and coarse trunk maps of one frame -> (u, v, w, k attribute logits) of the tool
    (attribute 0 is "object in gripper")."""

    def __init__(self, fine: int, coarse: int, height: int, width: int, attributes: int = 1):
        super().__init__()
        self.net = nn.Sequential(
            nn.Conv2d(fine + coarse, 64, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(64, 32, 3, 1, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(32, 2 + attributes, 1),  # heatmap logit, depth, attribute logits
        )
        self.up = nn.Upsample(size=(height, width), mode="nearest")
        self.register_buffer("grid", cell_centres(height, width), persistent=False)
        self.register_buffer("depth0", torch.zeros(()), persistent=True)

    def forward(self, fine: torch.Tensor, coarse: torch.Tensor) -> torch.Tensor:
        """fine [N, Cf, h, w], coarse [N, Cc, h', w'] -> [N, 3 + k]."""
        return self.forward_maps(fine, coarse)[0]

    def forward_maps(
        self, fine: torch.Tensor, coarse: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """As `forward`, and the heatmap's logits [N, h*w] (for `heatmap_loss`)."""
        out = self.net(torch.cat((fine, self.up(coarse)), 1)).float().flatten(2)  # [N, 2+k, hw]
        p = torch.softmax(out[:, 0], dim=1)
        uv = p @ self.grid
        w = (p * out[:, 1]).sum(1, keepdim=True) + self.depth0
        attr = (p.unsqueeze(1) * out[:, 2:]).sum(2)  # read under the same distribution
        return torch.cat((uv, w, attr), 1), out[:, 0]


class MovedHead(nn.Module):
    """Demo frame 0 and o1 (fine and coarse maps of each, and their difference) -> where the
    object and the goal were and are: [N, 4, 3] (u, v, w) of object then, object now, goal
    then, goal now. Dense and translation-equivariant: each point is a soft-argmax over the
    stride-8 map, so "what moved between the two scenes" is a local cue, not a regression.

    With `gated`, also [N, 2]: how far to trust each of the two moves (0..1), read from the
    pooled hidden map. Meta-World's goal is an invisible site in most tasks: its heatmap has
    nothing to find there, and the plan does better keeping the demo's goal.

    With `cue`, also told which object the demo handled: a blob [N, h*w] over demo frame 0
    where the demo's tool first holds something (`grasp_cue`), and the fine features under
    it as a descriptor multiplied into o1's fine map, so the same object can be found in o1
    wherever it now stands."""

    POINTS = 4
    HIDDEN = 64  # channels of the hidden maps (the gate reads their pooled mean)
    GATE_START = 2.0  # logit: the gate opens at 0.88, so training starts near the ungated

    def __init__(
        self,
        fine: int,
        coarse: int,
        height: int,
        width: int,
        gated: bool = False,
        cue: bool = False,
        select: bool = False,
    ) -> None:
        super().__init__()
        self.cue, self.select = cue, select
        extra = 1 + fine if cue else 0  # the blob, and o1's fine map times the descriptor
        self.net = nn.Sequential(
            nn.Conv2d(3 * fine + 2 * coarse + extra, self.HIDDEN, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(self.HIDDEN, self.HIDDEN, 3, 1, 1),
            nn.ReLU(inplace=True),
            nn.Conv2d(self.HIDDEN, 2 * self.POINTS, 3, 1, 1),  # heatmap logits, depths
        )
        self.up = nn.Upsample(size=(height, width), mode="nearest")
        self.register_buffer("grid", cell_centres(height, width), persistent=False)
        self.register_buffer("depth0", torch.zeros(()), persistent=True)
        self.gate: nn.Linear | None = None
        if gated:  # the seed's stream is restored: every other module starts as before
            with torch.random.fork_rng(), torch.no_grad():
                self.gate = nn.Linear(self.HIDDEN, 2)
                self.gate.weight.zero_()
                self.gate.bias.fill_(self.GATE_START)

    def forward(
        self,
        fine0: torch.Tensor,
        coarse0: torch.Tensor,
        fine1: torch.Tensor,
        coarse1: torch.Tensor,
        cue: torch.Tensor | None = None,
        chosen: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        """Maps of demo frame 0 (fine0 [N, Cf, h, w], coarse0 [N, Cc, h', w']) and of o1,
        with `cue` the grasp blob [N, h*w] and with `select` the chosen object's position
        distributions [N, 2, h*w] (then, now: `object_maps.chosen_maps`), used in place of
        this head's own -> (points [N, 4, 3], gate [N, 2] or None, the four heatmaps'
        logits [N, 4, h*w])."""
        x = torch.cat((fine0, self.up(coarse0), fine1, self.up(coarse1), fine1 - fine0), 1)
        if self.cue:
            if cue is None:
                raise ValueError("this MovedHead needs the demo's grasp cue")
            blob = cue.view(-1, 1, *fine0.shape[2:]).to(fine0.dtype)
            desc = (blob * fine0).sum((2, 3), keepdim=True)  # [N, Cf, 1, 1]
            # (the descriptor itself broadcast as channels trips tract's declutter pass)
            x = torch.cat((x, blob, fine1 * desc), 1)
        hidden = self.net[:-1](x)
        out = self.net[-1](hidden).float().flatten(2)  # [N, 8, hw]
        p = torch.softmax(out[:, : self.POINTS], dim=2)
        if self.select:
            if chosen is None:
                raise ValueError("this MovedHead needs the chosen object's maps")
            p = torch.cat((chosen.float(), p[:, 2:]), 1)
        uv = p @ self.grid  # [N, 4, 2]
        w = (p * out[:, self.POINTS :]).sum(2, keepdim=True) + self.depth0  # [N, 4, 1]
        logits = out[:, : self.POINTS]
        if self.gate is None:
            return torch.cat((uv, w), 2), None, logits
        gate = torch.sigmoid(self.gate(hidden.float().mean((2, 3))))
        return torch.cat((uv, w), 2), gate, logits


def gaussian_blob(
    uv: torch.Tensor, grid: torch.Tensor, cells: int, sigma_cells: float
) -> torch.Tensor:
    """(u, v) [..., 2] -> [..., h*w] weights over the cell centres grid [h*w, 2] of a
    cells x cells map: a Gaussian of `sigma_cells` cells around each point, normalised.
    (`cells` is passed, not derived from the grid: an exported graph traces shapes.)"""
    sigma = 2.0 * sigma_cells / cells  # one cell is 2 / cells in u and v
    d2 = (grid - uv.unsqueeze(-2)).pow(2).sum(-1)
    return torch.softmax(-d2 / (2 * sigma**2), dim=-1)


CUE_SIGMA_CELLS = 1.0  # the grasp blob's width, in cells of the stride-8 map


def grasp_cue(points: torch.Tensor, grid: torch.Tensor, cells: int) -> torch.Tensor:
    """Demo frames' tool readings [N, T, 3 + k] -> [N, h*w] weights: a blob around where
    the tool first holds something. Frame t's weight is held(t) * (1 - held(t - 1)), the
    onset of "object in gripper" (attribute 0); the blob is centred on the weighted mean of
    those frames' (u, v). No gradient: it is a cue read from the frame head, which has its
    own supervision."""
    with torch.no_grad():
        held = torch.sigmoid(points[..., 3].float())  # [N, T]
        before = torch.cat((torch.zeros_like(held[:, :1]), held[:, :-1]), 1)
        onset = held * (1 - before) + 1e-6
        uv = (onset.unsqueeze(-1) * points[..., :2].float()).sum(1) / onset.sum(1, keepdim=True)
        return gaussian_blob(uv, grid, cells, CUE_SIGMA_CELLS)


def displacement(scene: torch.Tensor, gate: torch.Tensor | None = None) -> torch.Tensor:
    """[N, 4, 3] (object then, now, goal then, now) -> [N, 2, 3] (object, goal) moves,
    each scaled by its gate [N, 2] if one is given."""
    moves = scene[:, 1::2] - scene[:, 0::2]
    return moves if gate is None else moves * gate.unsqueeze(-1)


def pointer_prior(frames: int, sharpness: float = 0.08) -> torch.Tensor:
    """[15, T] logits: waypoint i of an n-set starts on the frame at fraction i / n."""
    targets = torch.cat([torch.arange(1, b - a + 1) / (b - a) for a, b in SETS])
    frac = torch.linspace(0, 1, frames)
    return -((frac.view(1, -1) - targets.view(-1, 1)) ** 2) / (2 * sharpness**2)


class DemoPathReadout(nn.Module):
    """(per-frame points, o1's attended tokens) -> [B, heads, 15, 3 + k] raw (u, v, w, a)."""

    def __init__(
        self,
        channels: int,
        side: int,
        hidden: int,
        dropout: float,
        heads: int,
        frames: int,
        attributes: int,
        moved: bool = False,
    ) -> None:
        """`moved`: the displacement comes from `MovedHead` (passed to forward); otherwise
        an MLP on o1's tokens predicts it."""
        super().__init__()
        self.heads, self.frames, self.attributes = heads, frames, attributes
        waypoints = SETS[-1][1]
        self.correction = WaypointReadout(
            channels, side, side, hidden, dropout, heads, waypoints, attributes
        )
        self.pointer = WaypointReadout(channels, side, side, hidden, dropout, heads, waypoints, 0)
        # (object, goal) displacement, each (du, dv, dw): a 2-"waypoint" readout
        self.delta = (
            None if moved else WaypointReadout(channels, side, side, hidden, dropout, heads, 2, 0)
        )
        self.pointer.mlp[-1] = nn.Linear(hidden, heads * waypoints * frames)
        self.pointer.shape = (heads, waypoints, frames)
        last = [self.correction.mlp[-1], self.pointer.mlp[-1]]
        last += [self.delta.mlp[-1]] if self.delta is not None else []
        with torch.no_grad():  # start as "copy the demo's path": no correction, prior pointer
            for layer in last:
                layer.weight.mul_(0.01)
                layer.bias.zero_()
            self.pointer.mlp[-1].bias.copy_(pointer_prior(frames).repeat(heads, 1).flatten())

    def forward(
        self, points: torch.Tensor, tokens: torch.Tensor, moved: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """points [B, T, 3 + k] (u, v, w, attribute logits) of the demo frames, tokens
        [B, h*w, C], moved [B, 2, 3] (with `MovedHead`) -> (plan [B, heads, 15, 3 + k],
        displacement [B, heads, 2, 3] of object and goal)."""
        alpha = torch.softmax(self.pointer(tokens).float(), dim=-1)  # [B, heads, 15, T]
        on = torch.sigmoid(points[..., 3:])
        path = torch.cat((points[..., :3], on), -1)  # [B, T, 3 + k]
        copied = torch.einsum("bhwt,btd->bhwd", alpha, path)  # [B, heads, 15, 3 + k]
        if self.delta is not None:
            delta = self.delta(tokens).float()  # [B, heads, 2, 3]
        elif moved is not None:
            delta = moved.float().unsqueeze(1).expand(-1, self.heads, -1, -1)
        else:
            raise ValueError("this readout takes the displacement from MovedHead")
        gate = copied[..., 3:4]  # held: follow the goal; not yet: follow the object
        moved = copied[..., :3] + (1 - gate) * delta[:, :, :1] + gate * delta[:, :, 1:]
        attr = LABEL_SCALE * copied[..., 3:]  # the frame head has the plan's k attributes
        return torch.cat((moved, attr), -1) + self.correction(tokens).float(), delta

    def init_depth(self, depth: float) -> None:
        """No-op: depth starts in the frame head (`FramePointHead.depth0`)."""
