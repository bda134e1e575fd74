"""The demo-path readout: per-frame tool points, the pointer prior, loss and export."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from awda.model.config import ModelConfig
from awda.model.demo_path import LABEL_SCALE, cell_centres, pointer_prior
from awda.model.net import WaypointNet
from awda.model.waypoints import SETS, back_project, project
from awda.train.config import LossConfig
from awda.train.loss import point_loss

torch.set_num_threads(1)
CFG = ModelConfig(
    image_size=32,
    frames=4,
    trunk_channels=[8, 16, 16],
    attn_dim=16,
    hidden=32,
    readout="demo_path",
    dropout=0.0,
)


def _manifest(cfg: ModelConfig, model_id: str, attributes: tuple = ("object_in_gripper",)) -> dict:
    from awda.export.manifest import build_manifest

    return build_manifest(
        cfg,
        model_id=model_id,
        preset="quick",
        camera=np.eye(4).tolist(),
        config_hash="cd" * 8,
        attributes=list(attributes),
        data={"tasks": 1, "trajectories": 2, "synthesized": 0, "heldout_tasks": []},
    )


def test_cell_centres_follow_the_image_convention() -> None:
    g = cell_centres(2, 4)
    # row 0 is the top (v > 0), column 0 the left (u < 0); centres, not edges
    torch.testing.assert_close(g[0], torch.tensor([-0.75, 0.5]))
    torch.testing.assert_close(g[-1], torch.tensor([0.75, -0.5]))


def test_pointer_prior_puts_each_waypoint_on_its_share_of_the_demo() -> None:
    prior = pointer_prior(11)
    picked = prior.argmax(1)
    assert picked[0] == 10  # the 1-set: the demo's end
    a, b = SETS[-1]
    assert picked[a:b].tolist() == [2, 4, 6, 8, 10]  # 5-set at 1/5 .. 5/5 of 11 frames


def test_outputs_and_points_shapes() -> None:
    net = WaypointNet(CFG).eval()
    demo, obs = torch.rand(2, 4, 32, 32, 3), torch.rand(2, 32, 32, 3)
    out = net(demo, obs, everything=True)
    assert out["plan"].shape == (2, 2, 15, 4)
    assert out["points"].shape == (2, 5, 4)
    torch.testing.assert_close(net(demo, obs), out["plan"])


def test_untrained_plan_is_the_pointer_mix_of_the_demo_points() -> None:
    """At initialisation the correction is ~0: the plan copies the demo's read path."""
    net = WaypointNet(CFG).eval()
    net.init_depth(1.5)
    demo, obs = torch.rand(1, 4, 32, 32, 3), torch.rand(1, 32, 32, 3)
    with torch.no_grad():
        out = net(demo, obs, everything=True)
        pts = out["points"][0, :4]
        alpha = torch.softmax(pointer_prior(4), -1)
        want = alpha @ pts[:, :3]
    assert (out["points"][..., 2] - 1.5).abs().max() < 0.5  # depth starts near depth0
    assert (out["plan"][0, 0, :, :3] - want).abs().max() < 0.05
    attr = out["plan"][0, 0, :, 3]
    assert ((attr > -0.05) & (attr < LABEL_SCALE + 0.05)).all()


def test_point_loss_is_zero_for_exact_points_and_trains_the_frame_head() -> None:
    cam = torch.tensor(
        [[1.5, 0.2, 0.0, 0.1], [0.0, -0.5, 1.4, -0.2], [-0.4, 0.9, 0.3, 0.8], [0, 0, 0, 1.0]],
        dtype=torch.float64,
    ).unsqueeze(0)
    tcp = torch.tensor([[[0.0, 0.6, 0.2], [0.1, 0.7, 0.1]]])
    start = torch.tensor([[0.05, 0.65, 0.15]])
    uvw = project(torch.cat((tcp, start[:, None]), 1).double(), cam).float()
    attr = torch.tensor([[[0.0], [1.0]]])
    logits = torch.tensor([[[-30.0], [30.0], [0.0]]])
    points = torch.cat((uvw, logits), -1)
    cfg = LossConfig()
    loss, dist = point_loss(points, cam, tcp, start, attr, cfg)
    assert dist.max() < 1e-5 and loss < 1e-4
    moved = points.clone()
    moved[0, 0, 0] += 0.1
    worse, dist2 = point_loss(moved, cam, tcp, start, attr, cfg)
    assert worse > loss and dist2[0, 0] > 0.01
    torch.testing.assert_close(
        back_project(uvw[:, :2].double(), cam).float(), tcp, atol=1e-5, rtol=0
    )
    # the loss reaches the frame head's parameters
    net = WaypointNet(CFG)
    out = net(torch.rand(1, 4, 32, 32, 3), torch.rand(1, 32, 32, 3), everything=True)
    tcp4 = torch.rand(1, 4, 3)
    loss, _ = point_loss(out["points"], cam, tcp4, start, torch.zeros(1, 4, 1), cfg)
    loss.backward()
    assert net.points.net[0].weight.grad.abs().sum() > 0


def test_demo_path_model_exports_and_matches_onnxruntime(tmp_path) -> None:
    from awda.export.onnx_export import export_onnx

    net = WaypointNet(CFG).eval()
    manifest = _manifest(CFG, "demo-path-test")
    report = export_onnx(net, tmp_path / "m.onnx", manifest)
    assert report["max_abs_error"] < 1e-4
    moved = WaypointNet(replace(CFG, displacement="moved")).eval()
    assert export_onnx(moved, tmp_path / "moved.onnx", manifest)["max_abs_error"] < 1e-4


def test_waypoints_move_with_the_object_before_the_grasp_and_with_the_goal_after() -> None:
    net = WaypointNet(CFG).eval()
    readout = net.readout
    with torch.no_grad():
        for layer in (readout.delta.mlp[-1], readout.correction.mlp[-1]):
            layer.weight.zero_()
            layer.bias.zero_()
        readout.delta.mlp[-1].bias.view(2, 2, 3)[:, 0] = torch.tensor([0.1, 0.0, 0.0])
        readout.delta.mlp[-1].bias.view(2, 2, 3)[:, 1] = torch.tensor([0.0, 0.2, 0.0])
    tokens = torch.rand(1, 16, 16)  # [B, h*w, C]: a 4x4 map of 16 channels
    for logit, shift in ((-30.0, [0.1, 0.0, 0.0]), (30.0, [0.0, 0.2, 0.0])):
        points = torch.rand(1, 4, 4)
        points[..., 3] = logit
        with torch.no_grad():
            plan, delta = readout(points, tokens)
            base = torch.softmax(readout.pointer(tokens), -1) @ points[..., :3]
        torch.testing.assert_close(plan[..., :3] - base, torch.tensor(shift).expand_as(base))
        held = 1.0 if logit > 0 else 0.0
        torch.testing.assert_close(plan[..., 3], torch.full_like(plan[..., 3], LABEL_SCALE * held))
        assert delta.shape == (1, 2, 2, 3)


def test_moved_head_finds_what_moved_and_the_plan_follows_it() -> None:
    """displacement "moved": four dense points (object then/now, goal then/now); the
    exported plan shifts by their difference, and the graph still exports."""
    from awda.model.demo_path import displacement

    cfg = replace(CFG, displacement="moved")
    net = WaypointNet(cfg).eval()
    net.init_depth(1.5)
    demo, obs = torch.rand(2, 4, 32, 32, 3), torch.rand(2, 32, 32, 3)
    out = net(demo, obs, everything=True)
    assert out["scene"].shape == (2, 4, 3) and out["delta"].shape == (2, 2, 2, 3)
    torch.testing.assert_close(out["delta"][:, 0], displacement(out["scene"]))
    assert (out["scene"][..., :2].abs() <= 1).all()  # soft-argmax stays in the image
    heads = net.frame_heads(torch.cat((demo, obs[:, None]), 1))
    torch.testing.assert_close(heads["scene"], out["scene"])
    assert net.readout.delta is None
    scene = torch.tensor([[[0.0, 0.0, 1.0], [0.2, 0.1, 1.1], [0.5, 0.5, 2.0], [0.5, 0.4, 2.0]]])
    torch.testing.assert_close(
        displacement(scene), torch.tensor([[[0.2, 0.1, 0.1], [0.0, -0.1, 0.0]]])
    )


def test_the_readout_is_chosen_by_config_through_the_factory() -> None:
    from awda.model.heads import READOUTS, build_heads

    assert set(READOUTS) == {"paper", "demo_path"}
    heads = build_heads(replace(CFG, displacement="moved"), 16, 4, 16)
    assert heads.points is not None and heads.moved is not None
    assert build_heads(replace(CFG, readout="paper"), 16, 4, 16).points is None
    with pytest.raises(ValueError, match="unknown readout"):
        WaypointNet(replace(CFG, readout="dense"))
    with pytest.raises(ValueError, match="unknown displacement"):
        WaypointNet(replace(CFG, displacement="flow"))


def test_the_displacement_gate_scales_the_moves_and_leaves_the_rest_as_it_was(tmp_path) -> None:
    """`displacement_gate`: the plan follows gate * move; the gate starts open (0.88) for
    every input, and adding it draws nothing from the seed (every other weight as before)."""
    from awda.export.onnx_export import export_onnx
    from awda.model.demo_path import MovedHead, displacement

    cfg = replace(CFG, displacement="moved")
    torch.manual_seed(3)
    plain = WaypointNet(cfg).eval()
    torch.manual_seed(3)
    gated = WaypointNet(replace(cfg, displacement_gate=True)).eval()
    extra = {"moved.gate.weight", "moved.gate.bias"}
    plain_sd, gated_sd = plain.state_dict(), gated.state_dict()
    assert set(gated_sd) - set(plain_sd) == extra
    for key, value in plain_sd.items():
        torch.testing.assert_close(gated_sd[key], value, rtol=0, atol=0)
    demo, obs = torch.rand(2, 4, 32, 32, 3), torch.rand(2, 32, 32, 3)
    out = gated(demo, obs, everything=True)
    start = torch.sigmoid(torch.tensor(MovedHead.GATE_START))
    torch.testing.assert_close(out["gate"], start.expand(2, 2))
    torch.testing.assert_close(out["delta"][:, 0], displacement(out["scene"], out["gate"]))
    torch.testing.assert_close(out["scene"], plain(demo, obs, everything=True)["scene"])
    with torch.no_grad():  # a closed goal gate: the held waypoints keep the demo's goal
        gated.moved.gate.bias[1] = -50.0
    shut = gated(demo, obs, everything=True)
    assert shut["delta"][:, :, 1].abs().max() < 1e-12
    manifest = _manifest(cfg, "gate-test")
    assert export_onnx(gated, tmp_path / "gated.onnx", manifest)["max_abs_error"] < 1e-4
    with pytest.raises(ValueError, match="displacement_gate needs"):
        WaypointNet(replace(CFG, displacement_gate=True))


def test_a_second_attribute_is_read_per_frame_and_copied_into_the_plan(tmp_path) -> None:
    """k = 2 ("hand closed"): the frame head gives each attribute its own logit, the plan
    copies each one from the frames the pointer picks, and the graph still exports."""
    from awda.export.onnx_export import export_onnx

    cfg = replace(CFG, attributes=2)
    net = WaypointNet(cfg).eval()
    demo, obs = torch.rand(1, 4, 32, 32, 3), torch.rand(1, 32, 32, 3)
    with torch.no_grad():
        last = net.points.net[-1]
        last.weight[2:].zero_()  # attribute logits: object off (-30), hand on (+30)
        last.bias[2:] = torch.tensor([-30.0, 30.0])
        out = net(demo, obs, everything=True)
    assert out["points"].shape == (1, 5, 5) and out["plan"].shape == (1, 2, 15, 5)
    attr = out["plan"][0, 0, :, 3:]
    assert (attr[:, 0] < 0.05).all() and (attr[:, 1] > LABEL_SCALE - 0.05).all()
    manifest = _manifest(cfg, "k2", ("object_in_gripper", "hand_closed"))
    assert export_onnx(net, tmp_path / "k2.onnx", manifest)["max_abs_error"] < 1e-4


def test_point_loss_supervises_every_attribute() -> None:
    cam = torch.eye(4, dtype=torch.float64).unsqueeze(0)
    tcp, start = torch.zeros(1, 2, 3), torch.zeros(1, 3)
    points = torch.zeros(1, 3, 5)
    labels = torch.tensor([[[0.0, 1.0], [1.0, 1.0]]])
    right, wrong = points.clone(), points.clone()
    right[0, :2, 3:] = 30 * (2 * labels[0] - 1)
    wrong[0, :2, 3:4] = right[0, :2, 3:4]  # attribute 0 right, attribute 1 left at 0
    cfg = replace(LossConfig(), point_weight=0.0)
    assert point_loss(right, cam, tcp, start, labels, cfg)[0] < 1e-6
    assert point_loss(wrong, cam, tcp, start, labels, cfg)[0] > 0.05


def test_tool_depth_error_is_signed_and_zero_on_the_label() -> None:
    """The offline depth figure: + when the tool is read too deep, 0 on the label itself."""
    from awda.train.metrics import tool_depth_error
    from awda.train.synthetic import CAMERA

    tcp = torch.tensor([[[0.05, 0.7, 0.1], [-0.1, 0.6, 0.2]]])
    camera = torch.from_numpy(CAMERA).unsqueeze(0)
    batch = {"demo_tcp": tcp, "camera": camera}
    points = project(tcp.double(), camera.double()).float()
    o1 = torch.zeros(1, 1, 3)  # o1's point comes last and is not a demo frame
    torch.testing.assert_close(
        tool_depth_error(torch.cat((points, o1), 1), batch), torch.zeros(1, 2), atol=1e-6, rtol=0
    )
    points[..., 2] += 0.02
    torch.testing.assert_close(
        tool_depth_error(torch.cat((points, o1), 1), batch),
        torch.full((1, 2), 0.02),
        atol=1e-6,
        rtol=0,
    )


def test_the_reports_depth_mean_is_signed() -> None:
    """`point_errors`: points moved 3 cm deeper along their camera rays give a depth mean
    of +3 cm and no image error."""
    from awda.train.report import point_errors
    from awda.train.synthetic import CAMERA

    gt = torch.tensor([[0.05, 0.7, 0.1], [-0.1, 0.6, 0.2], [0.0, 0.8, 0.05]], dtype=torch.float64)
    camera = torch.from_numpy(CAMERA).expand(3, 4, 4)
    uvw = project(gt.unsqueeze(1), camera)
    uvw[..., 2] += 0.03
    deeper = back_project(uvw, camera)[:, 0]
    out = point_errors(deeper, gt, camera, 96)
    assert abs(out["depth_bias_cm"] - 3.0) < 1e-6 and out["image_px"] < 1e-6
    assert abs(point_errors(gt, gt, camera, 96)["depth_bias_cm"]) < 1e-9


def test_the_grasp_cue_is_a_blob_where_the_demo_first_holds_something() -> None:
    """`grasp_cue`: the onset of "object in gripper" over the demo frames picks the frame
    whose tool point the blob is centred on; later held frames (the carry) do not pull it."""
    from awda.model.demo_path import grasp_cue

    grid = cell_centres(8, 8)
    points = torch.zeros(1, 5, 4)
    points[0, :, :2] = torch.tensor([[0.0, 0.0], [-0.6, 0.4], [0.6, -0.6], [0.9, 0.9], [0.9, 0.9]])
    points[0, :, 3] = torch.tensor([-20.0, -20.0, 20.0, 20.0, 20.0])  # held from frame 2 on
    cue = grasp_cue(points, grid, 8)
    assert cue.shape == (1, 64) and torch.isclose(cue.sum(), torch.tensor(1.0))
    peak = grid[cue[0].argmax()]
    assert (peak - torch.tensor([0.625, -0.625])).abs().max() < 1e-6  # the cell at frame 2's
    assert cue[0, (grid - torch.tensor([0.875, 0.875])).norm(dim=1).argmin()] < 1e-3


def test_a_cued_moved_head_needs_its_cue_trains_and_exports(tmp_path) -> None:
    """`moved_cue`: the head takes the blob and o1's features times the descriptor under
    it; the model computes the cue itself from its frame head, in training and export."""
    from awda.export.onnx_export import export_onnx
    from awda.model.demo_path import MovedHead

    cfg = replace(CFG, displacement="moved", moved_cue=True)
    net = WaypointNet(cfg)
    demo, obs = torch.rand(2, 4, 32, 32, 3), torch.rand(2, 32, 32, 3)
    out = net(demo, obs, everything=True)
    assert out["scene"].shape == (2, 4, 3)
    out["scene"].sum().backward()
    assert net.moved.net[0].weight.grad[:, -17:].abs().sum() > 0  # blob + 16 matched channels
    head = MovedHead(16, 16, 8, 8, cue=True)
    f, c = torch.rand(1, 16, 8, 8), torch.rand(1, 16, 4, 4)
    with pytest.raises(ValueError, match="grasp cue"):
        head(f, c, f, c)
    manifest = _manifest(cfg, "cue-test")
    assert export_onnx(net.eval(), tmp_path / "cue.onnx", manifest)["max_abs_error"] < 1e-4
