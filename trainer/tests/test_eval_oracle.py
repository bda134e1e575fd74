"""The oracle plan: the training loss itself, fitted to an expert trajectory."""

from __future__ import annotations

import numpy as np
import torch

from awda.eval.expert import Reference
from awda.eval.oracle import GT_POINTS, _init, fit_oracle, five_set_loss
from awda.sim.camera import THIRD_PERSON, camera_matrix
from awda.train.config import LossConfig
from awda.train.loss import waypoint_loss
from awda.train.samples import ground_truth

CAM = camera_matrix(THIRD_PERSON.position(), THIRD_PERSON.rotation(), THIRD_PERSON.fovy, 112, 112)


def _ref() -> Reference:
    """Down to an object, grasp, lift and carry: a pick-place-like path."""
    a = np.linspace([0, 0.6, 0.2], [0.05, 0.65, 0.02], 30)
    b = np.linspace([0.05, 0.65, 0.02], [0.05, 0.65, 0.2], 20)
    c = np.linspace([0.05, 0.65, 0.2], [-0.1, 0.8, 0.2], 30)
    tcp = np.concatenate((a, b, c))
    attr = np.zeros((len(tcp), 1), np.uint8)
    attr[30:] = 1
    return Reference(tcp=tcp, attributes=attr, success=True, object_start=tcp[30])


def test_five_set_loss_is_the_training_loss():
    ref = _ref()
    cam = torch.tensor(CAM, dtype=torch.float32)[None]
    gt = torch.tensor(ground_truth(ref, GT_POINTS), dtype=torch.float32)[None]
    start = torch.tensor(ref.tcp[0], dtype=torch.float32)[None]
    five = _init(ref, cam, 5, along_path=False) + 0.01 * torch.randn(1, 5, 4)
    full = torch.cat((torch.zeros(1, 10, 4), five), 1)
    full[..., 2] = 1.0
    full[:, 10:] = five
    _, per_set = waypoint_loss(full, cam, start, gt, LossConfig())
    ours = five_set_loss(five, cam, start, gt, LossConfig())
    assert torch.allclose(ours.double(), per_set[-1].double(), rtol=1e-5, atol=1e-7)


def test_fit_finds_the_grasp_and_improves_the_loss():
    torch.manual_seed(0)
    ref = _ref()
    start_loss = fit_oracle(ref, CAM, iters=1).loss
    plan = fit_oracle(ref, CAM, iters=150)
    assert plan.loss <= start_loss
    on = np.flatnonzero(plan.bits & 1)
    assert on.size and plan.bits[-1] == 1 and plan.bits[0] == 0
    # Interpolated points carry their segment's END attribute, so the loss puts the
    # descent's end (off) at the object and the first "on" waypoint up the lift.
    assert on[0] >= 1
    assert np.linalg.norm(plan.xyz[on[0] - 1] - ref.interaction_point()) < 0.02
    assert np.linalg.norm(plan.xyz[-1] - ref.tcp[-1]) < 0.02


def test_path_error_measures_what_the_segments_miss():
    from awda.eval.oracle import path_error

    start = np.zeros(3)
    xyz = np.array([[1.0, 0, 0], [1.0, 1.0, 0]])
    on_path = np.array([[0.5, 0, 0], [1.0, 0.5, 0], [1.0, 1.0, 0]])
    assert path_error(on_path, start, xyz) < 1e-9
    # a point 3 cm off the first segment, the rest on it: the 100th percentile is 3 cm
    off = np.concatenate((on_path, [[0.25, 0.03, 0]]))
    assert abs(path_error(off, start, xyz, q=100) - 3.0) < 1e-9
    # the fitted pick-place path follows its expert within a few centimetres
    assert fit_oracle(_ref(), CAM, iters=100).fit_cm < 3.0


def test_the_second_start_spreads_its_points_along_the_path():
    # an expert that waits at its first point for most of the episode: evenly spaced in
    # time, four of five starting points sit on the wait; along the path, none does
    wait = np.repeat([[0.0, 0.6, 0.2]], 80, axis=0)
    go = np.linspace([0.0, 0.6, 0.2], [0.1, 0.7, 0.05], 21)[1:]
    tcp = np.concatenate((wait, go))
    ref = Reference(
        tcp=tcp, attributes=np.zeros((len(tcp), 1), np.uint8), success=True, object_start=tcp[-1]
    )
    cam = torch.tensor(CAM, dtype=torch.float32)[None]
    in_time = _init(ref, cam, 5, along_path=False)[0, :, :2]
    along = _init(ref, cam, 5, along_path=True)[0, :, :2]
    assert (in_time[:4] - in_time[0]).abs().max() < 1e-6
    assert (along[1:] - along[:-1]).norm(dim=-1).min() > 1e-3
