"""Time soft-DTW forward + backward: ours vs tslearn's SoftDTWLossPyTorch, same batch, one run.

Usage: .venv/bin/python bench/softdtw_bench.py [--batch 150] [--n 60] [--m 50] [--gamma 0.001]
The default batch is one training step's loss: batch 30 x 5 waypoint sets, 60 interpolated
points against 50 ground-truth points, 4 dims.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import torch


def _time(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (tslearn compiles with numba on the first call)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--batch", type=int, default=150)
    p.add_argument("--n", type=int, default=60)
    p.add_argument("--m", type=int, default=50)
    p.add_argument("--dim", type=int, default=4)
    p.add_argument("--gamma", type=float, default=0.001)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    from tslearn.metrics import SoftDTWLossPyTorch

    from awda.model.softdtw import soft_dtw

    g = torch.Generator().manual_seed(0)
    x = torch.rand(a.batch, a.n, a.dim, generator=g)
    y = torch.rand(a.batch, a.m, a.dim, generator=g)
    theirs = SoftDTWLossPyTorch(gamma=a.gamma)

    def run(loss_fn: Callable) -> Callable[[], torch.Tensor]:
        def step() -> torch.Tensor:
            xx = x.clone().requires_grad_(True)
            loss_fn(xx, y).sum().backward()
            return xx.grad

        return step

    ours_fn, theirs_fn = run(lambda u, v: soft_dtw(u, v, a.gamma)), run(theirs)
    # Same numbers first: tslearn accumulates in the input dtype, so compare in float64.
    x64, y64 = x.double().requires_grad_(True), y.double()
    v_ours, v_theirs = soft_dtw(x64, y64, a.gamma), theirs(x64, y64)
    t_ours, t_theirs = _time(ours_fn, a.repeats), _time(theirs_fn, a.repeats)
    g_ours, g_theirs = ours_fn(), theirs_fn()
    print(f"batch {a.batch} x ({a.n} vs {a.m}) x {a.dim}, gamma {a.gamma}, {a.threads} thread(s)")
    print(f"value max |ours - tslearn| (float64): {(v_ours - v_theirs).abs().max().item():.3g}")
    print(
        f"float32 grad: ours finite {bool(torch.isfinite(g_ours).all())}, "
        f"tslearn finite {bool(torch.isfinite(g_theirs).all())}"
    )
    print(f"ours    fwd+bwd {t_ours * 1e3:8.1f} ms")
    print(f"tslearn fwd+bwd {t_theirs * 1e3:8.1f} ms")
    print(f"ratio tslearn / ours: {t_theirs / t_ours:.2f}x")


if __name__ == "__main__":
    main()
