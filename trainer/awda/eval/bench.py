"""Offline oracle check (no runtime): per held-out task, fit the oracle plan to the
expert of N episode variations and report the fit's loss, time and how close the plan
comes to the expert's interaction point. `python -m awda.eval.bench --episodes 4`."""

from __future__ import annotations

import argparse
import time

import numpy as np


def plan_interaction_point(xyz: np.ndarray, bits: np.ndarray) -> np.ndarray:
    """The waypoint ending the descent to the first grasp (the one before the first "on"
    waypoint: interpolated points carry their segment's end attribute), else the last."""
    on = np.flatnonzero(bits & 1)
    return xyz[max(on[0] - 1, 0)] if on.size else xyz[-1]


def main(argv: list[str] | None = None) -> int:
    import torch

    from awda.data.splits import HELDOUT_TASKS
    from awda.eval.episodes import variation_seed
    from awda.eval.expert import expert_reference
    from awda.eval.oracle import fit_oracle
    from awda.families.metaworld.scene import Scene

    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--iters", type=int, default=200)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    print(
        "| task | expert success | expert grasps | expert steps | fit loss | fit s "
        "| plan-to-interaction-point cm (mean / max) |"
    )
    print("|---|---|---|---|---|---|---|")
    for task in HELDOUT_TASKS:
        with Scene(task, image_size=112, depth_size=0) as scene:
            rows = []
            for k in range(args.episodes):
                ref = expert_reference(scene, task, variation_seed(args.seed, k))
                t0 = time.perf_counter()
                plan = fit_oracle(ref, scene.camera_matrix, iters=args.iters)
                dt = time.perf_counter() - t0
                ip = plan_interaction_point(plan.xyz, plan.bits)
                err = 100 * np.linalg.norm(ip - ref.interaction_point())
                rows.append((ref.success, ref.grasps, ref.num_steps, plan.loss, dt, err))
            a = np.array(rows, float)
            print(
                f"| {task} | {a[:, 0].mean():.2f} | {a[:, 1].mean():.2f} | "
                f"{a[:, 2].mean():.0f} | {a[:, 3].mean():.4f} | {a[:, 4].mean():.1f} | "
                f"{a[:, 5].mean():.1f} / {a[:, 5].max():.1f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
