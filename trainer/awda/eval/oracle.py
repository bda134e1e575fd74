"""Oracle plans: 5 attributed waypoints fitted to the expert trajectory of the episode's
own variation by minimising the training loss itself (soft-DTW on interpolated sets).

The free variables are a 5-waypoint set in the model's output space (u, v, w, a) for the
episode's camera, scored as `awda.train.loss.waypoint_loss` scores the 5-set in training
(a test checks they agree): the best plan the model's output can express. The sets of
the training loss are independent, so fitting the 5-set alone is the same optimum.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import torch

from awda.eval.expert import Reference
from awda.model.waypoints import ATTRIBUTE_ON as THRESHOLD
from awda.model.waypoints import LABEL_SCALE, SETS, back_project, project
from awda.train.config import LossConfig
from awda.train.loss import set_loss, to_robot_frame
from awda.train.samples import ground_truth

GT_POINTS = 50  # as training (Config.gt_points)


@dataclass(frozen=True)
class OraclePlan:
    xyz: np.ndarray  # [5, 3] robot frame
    attributes: np.ndarray  # [5, k] raw outputs
    bits: np.ndarray  # [5] attribute bit masks
    loss: float  # the 5-set's soft-DTW
    fit_cm: float  # how far the expert's path strays from the plan's polyline (path_error)


def path_error(tcp: np.ndarray, start: np.ndarray, xyz: np.ndarray, q: float = 95.0) -> float:
    """The q-th percentile over the expert's points [S, 3] of their distance (cm) to the
    polyline start -> waypoints [K, 3]: what five straight segments cannot follow."""
    a = np.concatenate((np.asarray(start, float)[None], xyz[:-1]))  # segment starts [K, 3]
    d = xyz - a  # [K, 3]
    rel = tcp[:, None, :] - a[None]  # [S, K, 3]
    t = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-12), 0.0, 1.0)
    gap = np.linalg.norm(rel - t[..., None] * d, axis=-1).min(1)  # [S]
    return float(np.percentile(gap, q) * 100.0)


def five_set_loss(
    pred: torch.Tensor,
    camera: torch.Tensor,
    start: torch.Tensor,
    target: torch.Tensor,
    cfg: LossConfig,
) -> torch.Tensor:
    """Training soft-DTW [B] of a 5-set pred [B, 5, 3 + k] (u, v, w, a raw)."""
    return set_loss(to_robot_frame(pred, camera), start, target, cfg)


def _init(ref: Reference, camera: torch.Tensor, k: int, along_path: bool) -> torch.Tensor:
    """k waypoints at trajectory points (segment ends), in (u, v, w, a): evenly spaced in
    time, or along the path's length (where the expert lingers, time-spaced points
    bunch up)."""
    if along_path:
        arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(ref.tcp, axis=0), axis=1))))
        marks = np.linspace(0.0, arc[-1], k + 1)[1:]
        idx = np.minimum(np.searchsorted(arc, marks), ref.num_steps - 1)
    else:
        idx = np.round(np.linspace(0, ref.num_steps - 1, k + 1)[1:]).astype(int)
    pts = np.concatenate((ref.tcp[idx], LABEL_SCALE * ref.attributes[idx]), 1)
    pts = torch.tensor(pts, dtype=torch.float32)[None]
    return torch.cat((project(pts[..., :3], camera), pts[..., 3:]), -1)


class _Adam:
    """Plain Adam on one tensor. torch.optim imports torch._dynamo, which crashes in a
    process that has already loaded MuJoCo's EGL renderer (measured here)."""

    def __init__(self, x: torch.Tensor, lr: float, b1: float = 0.9, b2: float = 0.999) -> None:
        self.x, self.lr, self.b1, self.b2, self.t = x, lr, b1, b2, 0
        self.m = torch.zeros_like(x)
        self.v = torch.zeros_like(x)

    @torch.no_grad()
    def step(self, grad: torch.Tensor) -> None:
        self.t += 1
        self.m.mul_(self.b1).add_(grad, alpha=1 - self.b1)
        self.v.mul_(self.b2).addcmul_(grad, grad, value=1 - self.b2)
        m_hat = self.m / (1 - self.b1**self.t)
        v_hat = self.v / (1 - self.b2**self.t)
        self.x.sub_(self.lr * m_hat / (v_hat.sqrt() + 1e-8))


def fit_oracle(
    ref: Reference,
    camera: np.ndarray,
    iters: int = 200,
    lr: float = 0.01,
    cfg: LossConfig | None = None,
) -> OraclePlan:
    """Optimise the waypoints directly against the training loss (Adam)."""
    cfg = cfg or LossConfig()
    cam = torch.tensor(np.asarray(camera), dtype=torch.float32)[None]
    gt = ground_truth(
        SimpleNamespace(
            num_steps=ref.num_steps, tcp=ref.tcp.astype(np.float32), attributes=ref.attributes
        ),
        GT_POINTS,
        ref.attributes.shape[1],
    )
    target = torch.tensor(gt, dtype=torch.float32)[None]
    start = torch.tensor(ref.tcp[0], dtype=torch.float32)[None]
    a, b = SETS[-1]
    best, five = float("inf"), _init(ref, cam, b - a, False)  # kept if iters is 0
    for along_path in (False, True):  # two starts, the lower loss kept
        pred = _init(ref, cam, b - a, along_path).requires_grad_(True)
        adam = _Adam(pred, lr)
        for _ in range(iters):
            loss = five_set_loss(pred, cam, start, target, cfg).sum()
            if float(loss.detach()) < best:
                best, five = float(loss.detach()), pred.detach().clone()
            (grad,) = torch.autograd.grad(loss, pred)
            adam.step(grad)
    xyz = back_project(five[..., :3], cam)[0].numpy().astype(np.float64)
    attr = five[0, :, 3:].numpy().astype(np.float64)
    bits = ((attr > THRESHOLD) * (1 << np.arange(attr.shape[1]))).sum(1).astype(int)
    fit_cm = path_error(ref.tcp, ref.tcp[0], xyz)
    return OraclePlan(xyz=xyz, attributes=attr, bits=bits, loss=best, fit_cm=fit_cm)
