"""Model shapes, heads, causal attention, trunks and waypoint geometry."""

from __future__ import annotations

import pytest
import torch

from awda.model.attention import NonLocalBlock, attend, einsum_attention, frame_causal_mask
from awda.model.config import ModelConfig
from awda.model.net import WaypointNet, count_parameters, select_head
from awda.model.trunks import ResNet18Trunk
from awda.model.waypoints import SETS, back_project, interpolate_set, project

torch.set_num_threads(1)
TINY = ModelConfig(image_size=32, frames=3, trunk_channels=[8, 16, 16], attn_dim=16, hidden=32)


def test_output_shape_and_heads() -> None:
    net = WaypointNet(TINY).eval()
    demo, obs = torch.rand(2, 3, 32, 32, 3), torch.rand(2, 32, 32, 3)
    out = net(demo, obs)
    assert out.shape == (2, 2, 15, 4)
    picked = select_head(out, torch.tensor([0, 1]))
    assert torch.equal(picked[0], out[0, 0]) and torch.equal(picked[1], out[1, 1])
    single = WaypointNet(ModelConfig(**{**TINY.__dict__, "heads": 1})).eval()
    assert select_head(single(demo, obs), torch.tensor([1, 1])).shape == (2, 15, 4)


def test_output_depends_on_demo_and_observation() -> None:
    net = WaypointNet(TINY).eval()
    demo, obs = torch.rand(1, 3, 32, 32, 3), torch.rand(1, 32, 32, 3)
    base = net(demo, obs)
    assert not torch.allclose(base, net(torch.rand_like(demo), obs))
    assert not torch.allclose(base, net(demo, torch.rand_like(obs)))


def test_frame_causal_mask_blocks_later_frames() -> None:
    block = NonLocalBlock(8, 16, 4, 0.0, "channels").eval()
    mask = frame_causal_mask(3, 4)
    x = torch.randn(1, 12, 8)
    y = x.clone()
    y[:, 8:] += 1.0  # change only the last frame
    a, b = block(x, mask), block(y, mask)
    torch.testing.assert_close(a[:, :8], b[:, :8])
    assert not torch.allclose(a[:, 8:], b[:, 8:])


def test_last_tokens_only_is_exact_outside_training() -> None:
    # the network's last layer computes only o1's tokens in eval mode (export, inference)
    torch.manual_seed(0)
    block = NonLocalBlock(8, 16, 4, 0.2, "channels")
    block.norm.running_mean.uniform_(-1, 1)
    block.norm.running_var.uniform_(0.5, 2)
    block.eval()
    mask, x = frame_causal_mask(3, 4), torch.randn(2, 12, 8)
    for last in (4, 8):
        torch.testing.assert_close(block(x, mask, last), block(x, mask)[:, -last:])
    net = WaypointNet(
        ModelConfig(image_size=32, frames=3, attributes=2, readout="demo_path")
    ).eval()
    demo, obs = torch.rand(2, 3, 32, 32, 3), torch.rand(2, 32, 32, 3)
    with torch.no_grad():
        fast = net(demo, obs)
        net.attn[-1].forward = lambda t, m, last=None, b=net.attn[-1]: type(b).forward(b, t, m)
        torch.testing.assert_close(fast, net(demo, obs))


def test_fused_attention_matches_the_exported_einsums() -> None:
    # training runs the fused kernel, the ONNX graph the einsums: same values and gradients
    torch.manual_seed(0)
    q, k, v = (
        torch.randn(2, 4, 3 * 5, 8, dtype=torch.float64, requires_grad=True) for _ in range(3)
    )
    mask = frame_causal_mask(3, 5).double()
    grads = []
    for fn in (attend, einsum_attention):
        y = fn(q, k, v, mask, 0.3)
        grads.append((y, *torch.autograd.grad((y * y).sum(), (q, k, v))))
    for a, b in zip(*grads, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-9, atol=1e-9)
    # the mask is applied: the first frame's tokens see nothing of the later values
    v2 = v.detach().clone()
    v2[:, :, 5:] += 1.0
    torch.testing.assert_close(attend(q, k, v2, mask, 0.3)[:, :, :5], grads[0][0][:, :, :5])


def test_sets_cover_fifteen_waypoints() -> None:
    assert [b - a for a, b in SETS] == [1, 2, 3, 4, 5] and SETS[-1][1] == 15


def test_resnet18_trunk_shape_and_weights_round_trip(tmp_path) -> None:
    trunk = ResNet18Trunk()
    assert count_parameters(trunk) == 11_176_512  # ResNet-18 without its classifier
    assert trunk(torch.rand(1, 3, 64, 64)).shape == (1, 512, 2, 2)
    state = {**trunk.state_dict(), "fc.weight": torch.zeros(1000, 512)}
    torch.save(state, tmp_path / "w.pt")
    other = ResNet18Trunk()
    other.load_weights(str(tmp_path / "w.pt"))
    torch.testing.assert_close(other.conv1.weight, trunk.conv1.weight)


def _camera() -> torch.Tensor:
    m = torch.tensor(
        [
            [1.2, 0.3, 0.0, -0.1],
            [0.1, -0.4, 1.5, -0.2],
            [-0.3, 0.9, 0.4, 0.6],
            [0.0, 0.0, 0.0, 1.0],
        ],
        dtype=torch.float64,
    )
    return m.unsqueeze(0)


def test_projection_round_trip() -> None:
    xyz = torch.rand(1, 7, 3, dtype=torch.float64) * 0.5 + torch.tensor([0.0, 0.5, 0.1])
    uvw = project(xyz, _camera())
    torch.testing.assert_close(back_project(uvw, _camera()), xyz)


def test_interpolation_reaches_each_waypoint() -> None:
    start = torch.zeros(1, 3)
    pts = torch.tensor([[[1.0, 0, 0, 0.0], [1.0, 1.0, 0, 0.2], [0.0, 1.0, 1.0, 0.0]]])
    line = interpolate_set(pts, start, 60)
    assert line.shape == (1, 60, 4)
    torch.testing.assert_close(line[0, 19], pts[0, 0])
    torch.testing.assert_close(line[0, 39], pts[0, 1])
    torch.testing.assert_close(line[0, 59], pts[0, 2])
    torch.testing.assert_close(line[0, 9, :3], torch.tensor([0.5, 0.0, 0.0]))
    assert (line[0, 20:40, 3] == 0.2).all()


def test_start_attributes_make_the_grasp_waypoint_the_one_that_is_on() -> None:
    """attr_from "start": each segment carries the attribute of the waypoint it leaves,
    plus a closing point; against a grasp-then-lift path (off, then on from the grasp)
    "on at the grasp" fits exactly where "off at the grasp, on at the lift" does not."""
    from awda.model.softdtw import soft_dtw

    start = torch.zeros(1, 3)
    grasp, lift = [1.0, 0.0, 0.0], [1.0, 0.0, 1.0]
    on_at_grasp = torch.tensor([[[*grasp, 1.0], [*lift, 1.0]]])
    line = interpolate_set(on_at_grasp, start, 60, "start")
    assert line.shape == (1, 61, 4)
    assert (line[0, :30, 3] == 0).all() and (line[0, 30:, 3] == 1).all()  # first: 0
    late = torch.tensor([[[*grasp, 0.0], [*lift, 1.0]]])
    torch.testing.assert_close(
        interpolate_set(late, start, 60, "start")[0, 30:60, 3], torch.zeros(30)
    )
    # the expert: approach (off) to the grasp, then the lift holding (on)
    frac = torch.linspace(0, 1, 26)[1:].unsqueeze(1)
    approach = torch.cat((frac * torch.tensor(grasp), torch.zeros(25, 1)), 1)
    lifting = torch.cat(
        (torch.tensor(grasp) + frac * torch.tensor([0.0, 0.0, 1.0]), torch.ones(25, 1)), 1
    )
    gt = torch.cat((approach, lifting)).unsqueeze(0).double()

    def cost(plan: torch.Tensor, attr_from: str) -> float:
        return soft_dtw(interpolate_set(plan, start, 60, attr_from).double(), gt, 0.001).item()

    # "start": the late plan costs more than the right one; with "end" it is the cheaper
    assert cost(late, "start") > cost(on_at_grasp, "start") + 1
    assert cost(late, "end") < cost(on_at_grasp, "end")
    with pytest.raises(ValueError, match="attr_from"):
        interpolate_set(late, start, 60, "middle")
