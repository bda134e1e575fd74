"""Batched soft-DTW (Cuturi & Blondel 2017) with a hand-written backward pass.

At gamma = 0.001 the soft-min is almost a hard min and exp((R' - R - D)/gamma) over- or
under-flows in float32, so the recursion always runs in float64 whatever the input dtype.
Both passes walk anti-diagonals: every cell of one anti-diagonal depends only on the two
before it, so a diagonal is one vectorised step over the whole batch. Cells are stored
"skewed" (row = anti-diagonal d = i + j, column = i), which turns the three neighbours
into plain shifted slices instead of gathers.
"""

from __future__ import annotations

from typing import Any

import torch

_INF = float("inf")


def squared_euclidean(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Pairwise squared distances [B, N, M] between x [B, N, D] and y [B, M, D]."""
    # The difference form is exact at zero distance, unlike |x|^2 + |y|^2 - 2xy.
    return (x.unsqueeze(2) - y.unsqueeze(1)).pow(2).sum(-1)


def _skew(cost: torch.Tensor, fill: float) -> torch.Tensor:
    """[B, N, M] -> [N + M + 3, B, N + 2] with cell (i, j) (1-based) at [i + j, :, i].

    The anti-diagonal comes first so that each step of the recursion touches one
    contiguous block.
    """
    b, n, m = cost.shape
    out = cost.new_full((n + m + 3, b, n + 2), fill)
    i, j = _grid(n, m, cost.device)
    out[i + j, :, i] = cost.permute(1, 2, 0)
    return out


def _grid(n: int, m: int, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    i = torch.arange(1, n + 1, device=device).view(n, 1).expand(n, m)
    j = torch.arange(1, m + 1, device=device).view(1, m).expand(n, m)
    return i, j


def _valid_mask(n: int, m: int, device: torch.device) -> torch.Tensor:
    """[N + M + 3, 1, N + 2] bool: which skewed cells are real cells of the N x M grid."""
    d = torch.arange(n + m + 3, device=device).view(-1, 1, 1)
    i = torch.arange(n + 2, device=device).view(1, 1, -1)
    j = d - i
    return (i >= 1) & (i <= n) & (j >= 1) & (j <= m)


class _single_thread:
    """The recursion is ~100 tiny ops per pass: intra-op threads only add synchronisation
    (measured 3.5x slower with 2 threads on a busy 2-core machine), so run it on one."""

    def __enter__(self) -> None:
        self.threads = torch.get_num_threads()
        torch.set_num_threads(1)

    def __exit__(self, *exc: object) -> None:
        torch.set_num_threads(self.threads)


class _SoftDTW(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, cost: torch.Tensor, gamma: float) -> torch.Tensor:
        with _single_thread():
            return _SoftDTW._forward(ctx, cost, gamma)

    @staticmethod
    def _forward(ctx: Any, cost: torch.Tensor, gamma: float) -> torch.Tensor:
        b, n, m = cost.shape
        d64 = cost.detach().to(torch.float64)
        dsk = _skew(d64, _INF)  # +inf outside the grid keeps those cells at +inf
        r = d64.new_full((n + m + 3, b, n + 2), _INF)
        r[0, :, 0] = 0.0
        for d in range(2, n + m + 1):
            # neighbours of (i, j): (i-1, j-1) on diagonal d-2 at column i-1,
            # (i-1, j) on d-1 at i-1 and (i, j-1) on d-1 at i
            stack = torch.stack((r[d - 2, :, 0:n], r[d - 1, :, 0:n], r[d - 1, :, 1 : n + 1]))
            r[d, :, 1 : n + 1] = dsk[d, :, 1 : n + 1] - gamma * torch.logsumexp(
                stack.div_(-gamma), 0
            )
        ctx.gamma = gamma
        ctx.save_for_backward(dsk, r)
        ctx.in_dtype = cost.dtype
        return r[n + m, :, n].to(cost.dtype)

    @staticmethod
    def backward(ctx: Any, grad_out: torch.Tensor) -> tuple[torch.Tensor, None]:
        with _single_thread():
            return _SoftDTW._backward(ctx, grad_out)

    @staticmethod
    def _backward(ctx: Any, grad_out: torch.Tensor) -> tuple[torch.Tensor, None]:
        dsk, r = ctx.saved_tensors
        gamma = ctx.gamma
        rows, b, cols = r.shape
        n = cols - 2
        m = rows - 3 - n
        valid = _valid_mask(n, m, r.device)
        # Boundary of Cuturi & Blondel's Algorithm 2: R = -inf and D = 0 outside the grid,
        # except the corner (n+1, m+1) which copies R[n, m] and seeds E = 1.
        rb = torch.where(valid, r, -_INF)
        dz = torch.where(valid, dsk, 0.0)
        rb[n + m + 2, :, n + 1] = r[n + m, :, n]
        # The three transition weights depend on R and D only, so they are computed for all
        # cells at once; the loop below is then five cheap ops per anti-diagonal.
        here = rb[: rows - 2, :, 1 : n + 1]
        w_down = torch.exp(
            (rb[1 : rows - 1, :, 2 : n + 2] - here - dz[1 : rows - 1, :, 2 : n + 2]) / gamma
        )
        w_right = torch.exp(
            (rb[1 : rows - 1, :, 1 : n + 1] - here - dz[1 : rows - 1, :, 1 : n + 1]) / gamma
        )
        w_diag = torch.exp((rb[2:rows, :, 2 : n + 2] - here - dz[2:rows, :, 2 : n + 2]) / gamma)
        # Cells off the grid see -inf - -inf = nan; their weights must be exactly 0.
        keep = valid[: rows - 2, :, 1 : n + 1]
        w_down = torch.where(keep, w_down, 0.0)
        w_right = torch.where(keep, w_right, 0.0)
        w_diag = torch.where(keep, w_diag, 0.0)
        e = torch.zeros_like(r)
        e[n + m + 2, :, n + 1] = 1.0
        for d in range(n + m, 1, -1):
            e[d, :, 1 : n + 1] = (
                e[d + 1, :, 2 : n + 2] * w_down[d]
                + e[d + 1, :, 1 : n + 1] * w_right[d]
                + e[d + 2, :, 2 : n + 2] * w_diag[d]
            )
        i, j = _grid(n, m, r.device)
        grad = e[i + j, :, i].permute(2, 0, 1) * grad_out.to(torch.float64).view(b, 1, 1)
        return grad.to(ctx.in_dtype), None


def soft_dtw_from_cost(cost: torch.Tensor, gamma: float = 0.001) -> torch.Tensor:
    """Soft-DTW value [B] of a batch of cost matrices [B, N, M]."""
    if cost.dim() != 3:
        raise ValueError(f"cost must be [B, N, M], got {tuple(cost.shape)}")
    if gamma <= 0:
        raise ValueError("gamma must be > 0")
    return _SoftDTW.apply(cost, float(gamma))


def soft_dtw(x: torch.Tensor, y: torch.Tensor, gamma: float = 0.001) -> torch.Tensor:
    """Soft-DTW [B] between sequences x [B, N, D] and y [B, M, D], squared Euclidean cost."""
    return soft_dtw_from_cost(squared_euclidean(x, y), gamma)
