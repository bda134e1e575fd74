"""Soft-DTW: exact DTW as gamma -> 0, float64 reference in value and gradient, no NaN, on
both backends; the compiled (numba) one agrees with the torch one to 1e-9 and is the
default, also inside spawned DataLoader workers."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from awda.model import softdtw as sdtw
from awda.model.softdtw import soft_dtw, soft_dtw_from_cost, squared_euclidean

torch.set_num_threads(1)

needs_numba = pytest.mark.skipif(not sdtw.HAVE_NUMBA, reason="numba did not import")
# every backend that can run here; "numba" is skipped (not failed) without numba
BACKENDS = ["torch", pytest.param("numba", marks=needs_numba)]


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


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gamma", [1e-2, 1e-3, 1e-4])
def test_tends_to_exact_dtw(gamma: float, backend: str) -> None:
    g = torch.Generator().manual_seed(0)
    x, y = torch.rand(4, 12, 4, generator=g), torch.rand(4, 9, 4, generator=g)
    cost = squared_euclidean(x.double(), y.double())
    got = soft_dtw(x, y, gamma, backend=backend)
    for b in range(4):
        exact = _exact_dtw(cost[b].numpy())
        # soft-min lies within gamma*log(3) below the min at each of <= n+m cells
        assert exact - gamma * math.log(3) * (12 + 9) - 1e-5 <= got[b].item() <= exact + 1e-5


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gamma", [1.0, 0.1, 0.001])
def test_matches_float64_reference_value_and_gradient(gamma: float, backend: str) -> None:
    g = torch.Generator().manual_seed(1)
    cost = torch.rand(3, 6, 5, generator=g, dtype=torch.float64, requires_grad=True)
    got = soft_dtw_from_cost(cost, gamma, backend=backend)
    (grad,) = torch.autograd.grad(got.sum(), cost)
    for b in range(3):
        c = cost[b].detach().clone().requires_grad_(True)
        ref = _reference(c, gamma)
        (ref_grad,) = torch.autograd.grad(ref, c)
        assert got[b].item() == pytest.approx(ref.item(), abs=1e-10)
        torch.testing.assert_close(grad[b], ref_grad, atol=1e-9, rtol=1e-7)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gamma", [0.1, 0.001])
def test_gradcheck(gamma: float, backend: str) -> None:
    g = torch.Generator().manual_seed(2)
    x = torch.rand(2, 7, 4, generator=g, dtype=torch.float64, requires_grad=True)
    y = torch.rand(2, 5, 4, generator=g, dtype=torch.float64, requires_grad=True)
    # both inputs, float64, against finite differences (raises with the mismatch)
    assert torch.autograd.gradcheck(
        lambda a, b: soft_dtw(a, b, gamma, backend=backend), (x, y), atol=1e-6
    )
    # Second order is not provided: the hand-written backward works on saved, detached
    # tensors, and training never differentiates it twice, so gradgradcheck is not run.


@pytest.mark.parametrize("backend", BACKENDS)
def test_float32_input_matches_float64(backend: str) -> None:
    g = torch.Generator().manual_seed(3)
    x = torch.rand(5, 60, 4, generator=g, requires_grad=True)
    y = torch.rand(5, 50, 4, generator=g)
    v32 = soft_dtw(x, y, 0.001, backend=backend)
    (g32,) = torch.autograd.grad(v32.sum(), x)
    x64 = x.detach().double().requires_grad_(True)
    v64 = soft_dtw(x64, y.double(), 0.001, backend=backend)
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
@pytest.mark.parametrize("backend", BACKENDS)
def test_no_nan_on_long_or_degenerate(x: torch.Tensor, y: torch.Tensor, backend: str) -> None:
    x = x.clone().requires_grad_(True)
    value = soft_dtw(x, y, 0.001, backend=backend)
    (grad,) = torch.autograd.grad(value.sum(), x)
    assert torch.isfinite(value).all() and torch.isfinite(grad).all()


@pytest.mark.parametrize("backend", BACKENDS)
def test_identical_sequences_are_near_zero(backend: str) -> None:
    x = torch.rand(3, 20, 4)
    assert soft_dtw(x, x, 0.001, backend=backend).abs().max().item() < 0.001 * math.log(3) * 40


# --- the compiled backend against the torch one ---------------------------------------------


def _value_and_grad(
    x: torch.Tensor, y: torch.Tensor, gamma: float, backend: str
) -> tuple[torch.Tensor, torch.Tensor]:
    x = x.detach().clone().requires_grad_(True)
    value = soft_dtw(x, y, gamma, backend=backend)
    # distinct weights per pair, so that a pair mixed up with another would show
    (grad,) = torch.autograd.grad((value * torch.linspace(0.5, 2.0, len(value))).sum(), x)
    return value.detach(), grad


def _assert_same(a: torch.Tensor, b: torch.Tensor, rtol: float = 1e-9) -> None:
    """Elementwise relative agreement, with an absolute floor at rtol x the largest entry
    (entries far below it are rounding of terms that cancel)."""
    torch.testing.assert_close(a, b, rtol=rtol, atol=rtol * b.abs().max().item())


@needs_numba
@pytest.mark.parametrize(
    "b,n,m,dim,gamma",
    [
        (150, 60, 50, 4, 0.001),  # one training step's loss in one call
        (30, 60, 50, 4, 0.001),  # one of the 5 sets, as waypoint_loss calls it
        (30, 60, 50, 4, 0.01),
        (7, 13, 21, 3, 0.1),
        (5, 33, 8, 2, 1.0),
    ],
)
def test_numba_matches_torch_value_and_gradient(
    b: int, n: int, m: int, dim: int, gamma: float
) -> None:
    g = torch.Generator().manual_seed(10 + n)
    x = torch.rand(b, n, dim, generator=g, dtype=torch.float64)
    y = torch.rand(b, m, dim, generator=g, dtype=torch.float64)
    v_torch, g_torch = _value_and_grad(x, y, gamma, "torch")
    v_numba, g_numba = _value_and_grad(x, y, gamma, "numba")
    _assert_same(v_numba, v_torch)
    _assert_same(g_numba, g_torch)


@needs_numba
def test_numba_matches_torch_on_cost_gradient_and_float32() -> None:
    """Gradient w.r.t. the cost matrix itself (E), and float32 in / float32 out."""
    g = torch.Generator().manual_seed(11)
    cost = torch.rand(20, 60, 50, generator=g, dtype=torch.float64) * 2
    out = {}
    for backend in ("torch", "numba"):
        c = cost.clone().requires_grad_(True)
        value = soft_dtw_from_cost(c, 0.001, backend=backend)
        (grad,) = torch.autograd.grad(value.sum(), c)
        c32 = cost.float().requires_grad_(True)
        v32 = soft_dtw_from_cost(c32, 0.001, backend=backend)
        (g32,) = torch.autograd.grad(v32.sum(), c32)
        assert v32.dtype == g32.dtype == torch.float32
        out[backend] = (value.detach(), grad, v32.detach(), g32)
    for got, ref in zip(out["numba"], out["torch"], strict=True):
        _assert_same(got.double(), ref.double())


@needs_numba
@pytest.mark.parametrize(
    "x,y",
    [
        (torch.ones(3, 1, 4), torch.rand(3, 17, 4)),  # N = 1
        (torch.rand(3, 17, 4), torch.ones(3, 1, 4)),  # M = 1
        (torch.ones(3, 1, 4), torch.zeros(3, 1, 4)),  # N = M = 1
        (torch.zeros(3, 40, 4), torch.zeros(3, 30, 4)),  # all ties
    ],
)
def test_numba_matches_torch_on_degenerate_shapes(x: torch.Tensor, y: torch.Tensor) -> None:
    v_torch, g_torch = _value_and_grad(x.double(), y.double(), 0.001, "torch")
    v_numba, g_numba = _value_and_grad(x.double(), y.double(), 0.001, "numba")
    _assert_same(v_numba, v_torch)
    _assert_same(g_numba, g_torch)


@needs_numba
def test_numba_identical_sequences_match_torch() -> None:
    x = torch.rand(4, 25, 4, generator=torch.Generator().manual_seed(12), dtype=torch.float64)
    v_torch, g_torch = _value_and_grad(x, x.clone(), 0.001, "torch")
    v_numba, g_numba = _value_and_grad(x, x.clone(), 0.001, "numba")
    _assert_same(v_numba, v_torch)
    _assert_same(g_numba, g_torch)


@needs_numba
@pytest.mark.parametrize("gamma", [1.0, 0.1, 0.001])
@pytest.mark.parametrize("n,m", [(1, 1), (1, 4), (4, 1), (5, 6)])
def test_numba_gradcheck_from_cost(gamma: float, n: int, m: int) -> None:
    g = torch.Generator().manual_seed(13)
    cost = torch.rand(2, n, m, generator=g, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(
        lambda c: soft_dtw_from_cost(c, gamma, backend="numba"), (cost,)
    )


@needs_numba
def test_numba_is_the_cpu_default() -> None:
    x = torch.rand(2, 5, 4, requires_grad=True)
    assert soft_dtw(x, torch.rand(2, 4, 4)).grad_fn.name() == "_SoftDTWNumbaBackward"


def test_falls_back_to_torch_without_numba(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sdtw, "HAVE_NUMBA", False)
    x = torch.rand(2, 5, 4, requires_grad=True)
    assert soft_dtw(x, torch.rand(2, 4, 4)).grad_fn.name() == "_SoftDTWTorchBackward"
    with pytest.raises(RuntimeError, match="numba"):
        soft_dtw(x, torch.rand(2, 4, 4), backend="numba")
    with pytest.raises(ValueError, match="backend"):
        soft_dtw(x, torch.rand(2, 4, 4), backend="cuda")


class _PairLoss(torch.utils.data.Dataset):
    """Each item: soft-DTW value and gradient of one pair, computed in the worker."""

    def __len__(self) -> int:
        return 4

    def __getitem__(self, k: int) -> tuple[torch.Tensor, torch.Tensor, str]:
        g = torch.Generator().manual_seed(k)
        x = torch.rand(3, 60, 4, generator=g, dtype=torch.float64, requires_grad=True)
        y = torch.rand(3, 50, 4, generator=g, dtype=torch.float64)
        value = soft_dtw(x, y, 0.001)
        (grad,) = torch.autograd.grad(value.sum(), x)
        return value.detach(), grad, value.grad_fn.name()


@needs_numba
def test_numba_in_spawned_dataloader_workers_with_two_threads() -> None:
    """Spawned workers import the module afresh (loading numba's cache) and run the compiled
    kernel while the parent runs it too, with 2 intra-op torch threads."""
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        loader = torch.utils.data.DataLoader(
            _PairLoss(), batch_size=None, num_workers=1, multiprocessing_context="spawn"
        )
        for k, (value, grad, fn) in enumerate(loader):
            here_value, here_grad, here_fn = _PairLoss()[k]
            assert fn == here_fn == "_SoftDTWNumbaBackward"
            torch.testing.assert_close(value, here_value, rtol=0, atol=0)
            torch.testing.assert_close(grad, here_grad, rtol=0, atol=0)
    finally:
        torch.set_num_threads(threads)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("need", [(True, False), (False, True), (True, True)])
def test_one_thread_cost_gives_autograds_gradient(backend: str, need: tuple[bool, bool]) -> None:
    """soft_dtw runs the cost on one thread (its own Function): same gradients, to the bit,
    as plain autograd through squared_euclidean, with 2 threads set outside."""
    g = torch.Generator().manual_seed(14)
    x = torch.rand(6, 60, 4, generator=g, requires_grad=need[0])
    y = torch.rand(6, 50, 4, generator=g, requires_grad=need[1])
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        inputs = [t for t in (x, y) if t.requires_grad]
        got = torch.autograd.grad(soft_dtw(x, y, 0.001, backend=backend).sum(), inputs)
        plain = soft_dtw_from_cost(squared_euclidean(x, y), 0.001, backend=backend)
        ref = torch.autograd.grad(plain.sum(), inputs)
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(threads)
    for a, b in zip(got, ref, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
