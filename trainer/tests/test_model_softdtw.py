"""Soft-DTW: exact DTW as gamma -> 0, float64 reference in value and gradient, no NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from awda.model.softdtw import soft_dtw, soft_dtw_from_cost, squared_euclidean

torch.set_num_threads(1)


def _exact_dtw(cost: np.ndarray) -> float:
    n, m = cost.shape
    r = np.full((n + 1, m + 1), np.inf)
    r[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            r[i, j] = cost[i - 1, j - 1] + min(r[i - 1, j - 1], r[i - 1, j], r[i, j - 1])
    return float(r[n, m])


def _reference(cost: torch.Tensor, gamma: float) -> torch.Tensor:
    """Cell-by-cell float64 recursion; autograd differentiates it for the reference gradient."""
    n, m = cost.shape
    inf = torch.tensor(math.inf, dtype=torch.float64)
    r = [[inf] * (m + 1) for _ in range(n + 1)]
    r[0][0] = torch.tensor(0.0, dtype=torch.float64)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            prev = torch.stack((r[i - 1][j - 1], r[i - 1][j], r[i][j - 1]))
            r[i][j] = cost[i - 1, j - 1] - gamma * torch.logsumexp(-prev / gamma, 0)
    return r[n][m]


@pytest.mark.parametrize("gamma", [1e-2, 1e-3, 1e-4])
def test_tends_to_exact_dtw(gamma: float) -> None:
    g = torch.Generator().manual_seed(0)
    x, y = torch.rand(4, 12, 4, generator=g), torch.rand(4, 9, 4, generator=g)
    cost = squared_euclidean(x.double(), y.double())
    got = soft_dtw(x, y, gamma)
    for b in range(4):
        exact = _exact_dtw(cost[b].numpy())
        # soft-min lies within gamma*log(3) below the min at each of <= n+m cells
        assert exact - gamma * math.log(3) * (12 + 9) - 1e-5 <= got[b].item() <= exact + 1e-5


@pytest.mark.parametrize("gamma", [1.0, 0.1, 0.001])
def test_matches_float64_reference_value_and_gradient(gamma: float) -> None:
    g = torch.Generator().manual_seed(1)
    cost = torch.rand(3, 6, 5, generator=g, dtype=torch.float64, requires_grad=True)
    got = soft_dtw_from_cost(cost, gamma)
    (grad,) = torch.autograd.grad(got.sum(), cost)
    for b in range(3):
        c = cost[b].detach().clone().requires_grad_(True)
        ref = _reference(c, gamma)
        (ref_grad,) = torch.autograd.grad(ref, c)
        assert got[b].item() == pytest.approx(ref.item(), abs=1e-10)
        torch.testing.assert_close(grad[b], ref_grad, atol=1e-9, rtol=1e-7)


@pytest.mark.parametrize("gamma", [0.1, 0.001])
def test_gradcheck(gamma: float) -> None:
    g = torch.Generator().manual_seed(2)
    x = torch.rand(2, 7, 4, generator=g, dtype=torch.float64, requires_grad=True)
    y = torch.rand(2, 5, 4, generator=g, dtype=torch.float64, requires_grad=True)
    # both inputs, float64, against finite differences (raises with the mismatch)
    assert torch.autograd.gradcheck(lambda a, b: soft_dtw(a, b, gamma), (x, y), atol=1e-6)
    # Second order is not provided: the hand-written backward works on saved, detached
    # tensors, and training never differentiates it twice, so gradgradcheck is not run.


def test_float32_input_matches_float64() -> None:
    g = torch.Generator().manual_seed(3)
    x = torch.rand(5, 60, 4, generator=g, requires_grad=True)
    y = torch.rand(5, 50, 4, generator=g)
    v32 = soft_dtw(x, y, 0.001)
    (g32,) = torch.autograd.grad(v32.sum(), x)
    x64 = x.detach().double().requires_grad_(True)
    v64 = soft_dtw(x64, y.double(), 0.001)
    (g64,) = torch.autograd.grad(v64.sum(), x64)
    assert v32.dtype == torch.float32
    torch.testing.assert_close(v32.double(), v64, atol=1e-5, rtol=1e-6)
    torch.testing.assert_close(g32.double(), g64, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize(
    "x,y",
    [
        (torch.zeros(2, 300, 4), torch.zeros(2, 250, 4)),  # long and all ties
        (torch.ones(2, 1, 4), torch.rand(2, 200, 4)),  # a single point against many
        (torch.rand(2, 200, 4), torch.ones(2, 1, 4)),
        (torch.ones(2, 1, 4), torch.zeros(2, 1, 4)),
        (torch.rand(2, 100, 4) * 1e3, torch.rand(2, 90, 4) * 1e3),  # huge costs
        (torch.rand(2, 100, 4) * 1e-4, torch.rand(2, 90, 4) * 1e-4),  # tiny costs
    ],
)
def test_no_nan_on_long_or_degenerate(x: torch.Tensor, y: torch.Tensor) -> None:
    x = x.clone().requires_grad_(True)
    value = soft_dtw(x, y, 0.001)
    (grad,) = torch.autograd.grad(value.sum(), x)
    assert torch.isfinite(value).all() and torch.isfinite(grad).all()


def test_identical_sequences_are_near_zero() -> None:
    x = torch.rand(3, 20, 4)
    assert soft_dtw(x, x, 0.001).abs().max().item() < 0.001 * math.log(3) * 40
