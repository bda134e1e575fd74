"""Batched soft-DTW (Cuturi & Blondel 2017), float64, two backends with one set of numbers.

At gamma = 0.001 the soft-min is almost a hard min and exp((R' - R - D)/gamma) over- or
under-flows in float32, so the recursion always runs in float64 whatever the input dtype.
The cost (squared Euclidean) is built in torch, so torch autograd carries the gradient from
the cost matrix back to the sequences; only the R / E recursion is hand-written, and only
to first order (no double backward). Everything here runs on one intra-op thread
(`_single_thread`, `_CostOneThread`): these small ops were 3-25x slower with 2 threads on
the busy 2-core box, where training sets 2.

- ``numba`` (the default for CPU tensors when numba imports): a compiled, serial,
  cell-by-cell loop over one pair at a time (``nogil``; no numba threading layer, so
  nothing to fight torch's threads or a forked / spawned DataLoader worker). The soft-min
  is the log-sum-exp with the smallest of the three predecessors subtracted, so every
  exp is <= 1; +inf borders give exp(-inf) = 0. The forward pass keeps, for every cell,
  the three normalised soft-min weights of its predecessors; the backward pass (E of the
  paper's Algorithm 2) is then a weighted sum per cell with no exp at all and never forms
  R' - R. ``cache=True``: the first process compiles (~2 s), later ones load the cache
  from ``__pycache__`` (or ``NUMBA_CACHE_DIR``). Agrees with the torch backend to ~1e-11.
- ``torch`` (CUDA inputs, no numba, or ``backend="torch"``): walks anti-diagonals, every cell
  of one depending only on the two before it, so a diagonal is one vectorised step over the
  whole batch. Cells are stored "skewed" (row = anti-diagonal d = i + j, column = i), which
  turns the three neighbours into plain shifted slices instead of gathers.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from torch.autograd.function import once_differentiable

_INF = float("inf")
BACKENDS = ("auto", "numba", "torch")

try:
    from numba import njit

    @njit(cache=True, nogil=True)
    def _forward_pair(cost: np.ndarray, gamma: float, w: np.ndarray) -> float:
        """R[N, M] of one cost matrix [N, M]; fills w [N, M, 3] with the weights of the
        predecessors (i-1, j-1), (i-1, j), (i, j-1) in the soft-min of cell (i, j)."""
        n, m = cost.shape
        inv = 1.0 / gamma
        prev = np.empty(m + 1)  # row i - 1 of R, 1-based as in the paper: prev[0] = R[i-1, 0]
        cur = np.empty(m + 1)
        prev[0] = 0.0  # R[0, 0]; R[0, j > 0] = R[i > 0, 0] = +inf
        for j in range(1, m + 1):
            prev[j] = _INF
        for i in range(n):
            cur[0] = _INF
            for j in range(m):
                a = prev[j]  # R[i-1, j-1]
                u = prev[j + 1]  # R[i-1, j]
                c = cur[j]  # R[i, j-1]
                # soft-min = lo - gamma * log(1 + exp((lo - p) / gamma) + exp((lo - q) / gamma))
                # with lo the smallest of the three: both terms are <= 1, nothing overflows
                if a <= u and a <= c:
                    k, lo, p, q = 0, a, u, c
                elif u <= c:
                    k, lo, p, q = 1, u, a, c
                else:
                    k, lo, p, q = 2, c, a, u
                # exp underflows to exactly 0 below -745.2: skip the call (a +inf border gives
                # -inf, and nan only when lo is +inf too, i.e. with infinite costs)
                t = (lo - p) * inv
                ep = math.exp(t) if t > -746.0 else 0.0
                t = (lo - q) * inv
                eq = math.exp(t) if t > -746.0 else 0.0
                s = 1.0 + ep + eq
                if s == 1.0:  # the usual case at gamma 0.001; log(1) = 0 exactly
                    cur[j + 1] = cost[i, j] + lo
                    r = 1.0
                else:
                    cur[j + 1] = cost[i, j] + lo - gamma * math.log(s)
                    r = 1.0 / s
                if k == 0:
                    w[i, j, 0], w[i, j, 1], w[i, j, 2] = r, ep * r, eq * r
                elif k == 1:
                    w[i, j, 0], w[i, j, 1], w[i, j, 2] = ep * r, r, eq * r
                else:
                    w[i, j, 0], w[i, j, 1], w[i, j, 2] = ep * r, eq * r, r
            prev, cur = cur, prev
        return prev[m]

    @njit(cache=True, nogil=True)
    def _backward_pair(w: np.ndarray, grad_out: float, e: np.ndarray) -> None:
        """e [N, M] = grad_out * dR[N, M] / dcost (E of Algorithm 2): each cell collects
        E of the up to three cells it feeds, times its weight in their soft-min."""
        n, m = e.shape
        e[n - 1, m - 1] = 1.0
        for j in range(m - 2, -1, -1):  # last row: feeds only (i, j+1)
            e[n - 1, j] = e[n - 1, j + 1] * w[n - 1, j + 1, 2]
        for i in range(n - 2, -1, -1):
            e[i, m - 1] = e[i + 1, m - 1] * w[i + 1, m - 1, 1]  # last column: only (i+1, j)
            for j in range(m - 2, -1, -1):
                e[i, j] = (
                    e[i + 1, j + 1] * w[i + 1, j + 1, 0]
                    + e[i + 1, j] * w[i + 1, j, 1]
                    + e[i, j + 1] * w[i, j + 1, 2]
                )
        for i in range(n):
            for j in range(m):
                e[i, j] *= grad_out

    @njit(cache=True, nogil=True)
    def _forward_kernel(cost: np.ndarray, gamma: float, value: np.ndarray, w: np.ndarray) -> None:
        """cost [B, N, M] -> value [B]; w [B, N, M, 3] (see _forward_pair)."""
        for b in range(cost.shape[0]):
            value[b] = _forward_pair(cost[b], gamma, w[b])

    @njit(cache=True, nogil=True)
    def _backward_kernel(w: np.ndarray, grad_out: np.ndarray, e: np.ndarray) -> None:
        """w [B, N, M, 3], grad_out [B] -> e [B, N, M] (see _backward_pair)."""
        for b in range(e.shape[0]):
            _backward_pair(w[b], grad_out[b], e[b])

    HAVE_NUMBA = True
except Exception:  # numba missing, or no writable cache location: torch backend only
    HAVE_NUMBA = False


def squared_euclidean(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Pairwise squared distances [B, N, M] between x [B, N, D] and y [B, M, D]."""
    # The difference form is exact at zero distance, unlike |x|^2 + |y|^2 - 2xy. One
    # [B, N, M] term per dimension: summing a trailing dimension of 4 in a [B, N, M, D]
    # tensor cost 2-3x more, forward and backward, for the same bits.
    out = (x[..., 0].unsqueeze(2) - y[..., 0].unsqueeze(1)).square()
    for d in range(1, x.shape[-1]):
        out = out + (x[..., d].unsqueeze(2) - y[..., d].unsqueeze(1)).square()
    return out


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
    (measured 3.5x slower with 2 threads on a busy 2-core machine), so run it on one; so is
    the cost (_CostOneThread)."""

    def __enter__(self) -> None:
        self.threads = torch.get_num_threads()
        torch.set_num_threads(1)

    def __exit__(self, *exc: object) -> None:
        torch.set_num_threads(self.threads)


class _CostOneThread(torch.autograd.Function):
    """squared_euclidean on one intra-op thread, forward and backward.

    Its ~20 ops on [B, N, M] tensors ran 25x slower (median) with 2 threads than with 1 on
    the loaded 2-core box, where training runs with 2. The forward builds the cost's own
    autograd graph from detached leaves and the backward has torch autograd differentiate
    it, so the gradient is autograd's own, only under a thread count of our choosing.
    """

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        need = ctx.needs_input_grad[:2]
        leaves = (x.detach().requires_grad_(need[0]), y.detach().requires_grad_(need[1]))
        with torch.enable_grad(), _single_thread():
            cost = squared_euclidean(*leaves)
        ctx.graph = (cost, [t for t, n in zip(leaves, need, strict=True) if n])
        return cost.detach()

    @staticmethod
    @once_differentiable
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        cost, inputs = ctx.graph
        with _single_thread():
            # retained: a backward with retain_graph=True (gradcheck) may come again; it
            # is freed with ctx, when the outer graph is
            got = iter(torch.autograd.grad(cost, inputs, grad, retain_graph=True))
        gx, gy = (next(got) if n else None for n in ctx.needs_input_grad[:2])
        return gx, gy


class _SoftDTWTorch(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, cost: torch.Tensor, gamma: float) -> torch.Tensor:
        with _single_thread():
            return _SoftDTWTorch._forward(ctx, cost, gamma)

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
            return _SoftDTWTorch._backward(ctx, grad_out)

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


class _SoftDTWNumba(torch.autograd.Function):
    """The compiled recursion on CPU float64 copies; same values and gradients as the torch
    backend (to ~1e-12 relative: same formulas, other rounding)."""

    @staticmethod
    def forward(ctx: Any, cost: torch.Tensor, gamma: float) -> torch.Tensor:
        with _single_thread():  # the dtype copies too: 2 threads stall them on a busy box
            d64 = cost.detach().to(device="cpu", dtype=torch.float64).contiguous()
            b, n, m = d64.shape
            value = torch.empty(b, dtype=torch.float64)
            weights = torch.empty(b, n, m, 3, dtype=torch.float64)
            _forward_kernel(d64.numpy(), gamma, value.numpy(), weights.numpy())
            ctx.save_for_backward(weights)
            ctx.in_dtype, ctx.device = cost.dtype, cost.device
            return value.to(device=cost.device, dtype=cost.dtype)

    @staticmethod
    @once_differentiable
    def backward(ctx: Any, grad_out: torch.Tensor) -> tuple[torch.Tensor, None]:
        (weights,) = ctx.saved_tensors
        with _single_thread():
            g64 = grad_out.detach().to(device="cpu", dtype=torch.float64).contiguous()
            grad = torch.empty(weights.shape[:3], dtype=torch.float64)
            _backward_kernel(weights.numpy(), g64.numpy(), grad.numpy())
            return grad.to(device=ctx.device, dtype=ctx.in_dtype), None


def _pick(backend: str, cost: torch.Tensor) -> type[torch.autograd.Function]:
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "numba" and not HAVE_NUMBA:
        raise RuntimeError("backend='numba' needs numba, which did not import")
    if backend == "numba" or (backend == "auto" and HAVE_NUMBA and cost.device.type == "cpu"):
        return _SoftDTWNumba
    return _SoftDTWTorch


def soft_dtw_from_cost(
    cost: torch.Tensor, gamma: float = 0.001, backend: str = "auto"
) -> torch.Tensor:
    """Soft-DTW value [B] of a batch of cost matrices [B, N, M].

    backend: "auto" (numba for CPU tensors when it imports, else torch), "numba" or "torch".
    """
    if cost.dim() != 3:
        raise ValueError(f"cost must be [B, N, M], got {tuple(cost.shape)}")
    if gamma <= 0:
        raise ValueError("gamma must be > 0")
    return _pick(backend, cost).apply(cost, float(gamma))


def soft_dtw(
    x: torch.Tensor, y: torch.Tensor, gamma: float = 0.001, backend: str = "auto"
) -> torch.Tensor:
    """Soft-DTW [B] between sequences x [B, N, D] and y [B, M, D], squared Euclidean cost."""
    if x.requires_grad or y.requires_grad:
        cost = _CostOneThread.apply(x, y)
    else:
        with _single_thread():
            cost = squared_euclidean(x, y)
    return soft_dtw_from_cost(cost, gamma, backend)
