"""Time soft-DTW forward + backward: ours (torch and numba backends) vs tslearn's
SoftDTWLossPyTorch, same batch, 1 and 2 threads, and check that all give the same numbers.

Usage: .venv/bin/python bench/softdtw_bench.py [--batch 150] [--n 60] [--m 50] [--gamma 0.001]
       [--repeats 7] [--threads 1 2] [--compile]
The default batch is one training step's loss: batch 30 x 5 waypoint sets, 60 interpolated
points against 50 ground-truth points, 4 dims, float32 inputs (as in training), timed both
as one call of 150 pairs and as training makes it, 5 calls of 30. Times are the median of
--repeats runs after one warm-up run (numba compiles, or loads its cache, on the first call).
"threads" sets torch's intra-op threads and numba's (tslearn's kernel is a prange over the
batch); ours-numba's kernel is serial, and the "prange" line times the same kernel run as a
prange over the batch, to show what a second thread would give it.
--compile: numba's compile time, in two fresh processes sharing an empty cache directory
(the first compiles and writes the cache, the second should only load it).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
import torch

_FIRST_CALL = """
import time
t0 = time.perf_counter()
import torch
from awda.model.softdtw import soft_dtw
t1 = time.perf_counter()
x = torch.rand(2, 6, 4, requires_grad=True)
soft_dtw(x, torch.rand(2, 5, 4)).sum().backward()
print(f"{t1 - t0:.3f} {time.perf_counter() - t1:.3f}")
"""


def _median(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (numba compiles or loads its cache on the first call)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _step(loss: Callable, x: torch.Tensor, y: torch.Tensor, calls: int) -> Callable:
    """forward + backward of `loss` over the batch split into `calls` equal calls."""

    def step() -> torch.Tensor:
        xx = x.clone().requires_grad_(True)
        total = sum(
            loss(u, v).sum()
            for u, v in zip(xx.chunk(calls), y.chunk(calls), strict=True)
        )
        total.backward()
        return xx.grad

    return step


def _prange_kernels() -> Callable[[np.ndarray, float, int], None] | None:
    """The module's per-pair kernels as one prange over the batch (not what training runs)."""
    from awda.model import softdtw as sdtw

    if not sdtw.HAVE_NUMBA:
        return None
    from numba import njit, prange

    fwd, bwd = sdtw._forward_pair, sdtw._backward_pair

    @njit(parallel=True, cache=True)
    def both(
        cost: np.ndarray, gamma: float, value: np.ndarray, w: np.ndarray, e: np.ndarray
    ) -> None:
        for b in prange(cost.shape[0]):
            value[b] = fwd(cost[b], gamma, w[b])
            bwd(w[b], 1.0, e[b])

    def run(cost: np.ndarray, gamma: float) -> None:
        b, n, m = cost.shape
        both(cost, gamma, np.empty(b), np.empty((b, n, m, 3)), np.empty((b, n, m)))

    return run


def _serial_kernels(cost: np.ndarray, gamma: float) -> None:
    from awda.model import softdtw as sdtw

    b, n, m = cost.shape
    value, w, e = np.empty(b), np.empty((b, n, m, 3)), np.empty((b, n, m))
    sdtw._forward_kernel(cost, gamma, value, w)
    sdtw._backward_kernel(w, np.ones(b), e)


def _compile_times() -> None:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold (compiles, writes the cache)", "warm (loads the cache)"):
            cmd = [sys.executable, "-c", _FIRST_CALL]
            out = subprocess.run(
                cmd, check=True, env=env, capture_output=True, text=True
            )
            imp, first = out.stdout.split()
            print(
                f"fresh process, {label}: import {imp} s, first fwd+bwd call {first} s"
            )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--batch", type=int, default=150)
    p.add_argument("--n", type=int, default=60)
    p.add_argument("--m", type=int, default=50)
    p.add_argument("--dim", type=int, default=4)
    p.add_argument("--gamma", type=float, default=0.001)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--sets", type=int, default=5, help="training's calls per step")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument(
        "--compile", action="store_true", help="also time numba's first call"
    )
    a = p.parse_args()
    import numba
    from awda.model import softdtw as sdtw
    from awda.model.softdtw import soft_dtw
    from tslearn.metrics import SoftDTWLossPyTorch

    if a.compile:
        _compile_times()
    g = torch.Generator().manual_seed(0)
    x = torch.rand(a.batch, a.n, a.dim, generator=g)
    y = torch.rand(a.batch, a.m, a.dim, generator=g)
    theirs = SoftDTWLossPyTorch(gamma=a.gamma)
    losses: dict[str, Callable] = {
        "ours-torch": lambda u, v: soft_dtw(u, v, a.gamma, backend="torch"),
        "ours-numba": lambda u, v: soft_dtw(u, v, a.gamma, backend="numba"),
        "tslearn": theirs,
    }
    if not sdtw.HAVE_NUMBA:
        del losses["ours-numba"]
    print(
        f"{a.batch} pairs x ({a.n} vs {a.m}) x {a.dim} dims, gamma {a.gamma}, float32 inputs, "
        f"median of {a.repeats}; torch {torch.__version__}, numba {numba.__version__}, "
        f"{os.cpu_count()} cpus, load average {os.getloadavg()[0]:.1f}"
    )

    # Same numbers first, in float64 (tslearn accumulates in the input dtype).
    x64, y64 = x.double(), y.double()
    vals, grads = {}, {}
    for name, loss in losses.items():
        xx = x64.clone().requires_grad_(True)
        v = loss(xx, y64)
        (grads[name],) = torch.autograd.grad(v.sum(), xx)
        vals[name] = v.detach()
    ref_v, ref_g = vals["ours-torch"], grads["ours-torch"]
    for name in losses:
        if name != "ours-torch":
            dv = ((vals[name] - ref_v).abs() / ref_v.abs()).max().item()
            dg = ((grads[name] - ref_g).abs().max() / ref_g.abs().max()).item()
            print(
                f"float64 {name} vs ours-torch: value max rel diff {dv:.2g}, "
                f"gradient max |diff| / max |grad| {dg:.2g}"
            )

    prange = _prange_kernels()
    for threads in a.threads:
        torch.set_num_threads(threads)
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
        print(
            f"--- {threads} thread(s), fwd+bwd ms: 1 call of {a.batch} | {a.sets} calls"
        )
        base = None
        for name, loss in losses.items():
            one = _median(_step(loss, x, y, 1), a.repeats)
            split = _median(_step(loss, x, y, a.sets), a.repeats)
            base = base or (one, split)
            print(
                f"{name:11s} {one * 1e3:7.1f} | {split * 1e3:7.1f}   "
                f"speed-up vs ours-torch {base[0] / one:5.1f}x | {base[1] / split:5.1f}x"
            )
        if prange is not None:
            cost = sdtw.squared_euclidean(x64, y64).numpy()
            serial = _median(lambda c=cost: _serial_kernels(c, a.gamma), a.repeats)
            par = _median(lambda c=cost, f=prange: f(c, a.gamma), a.repeats)
            print(
                f"recursion only (R + E, no torch): serial kernel {serial * 1e3:.1f}, "
                f"same kernel as prange on {numba.get_num_threads()} numba thread(s) "
                f"{par * 1e3:.1f}"
            )


if __name__ == "__main__":
    main()
