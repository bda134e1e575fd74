"""What the experts' grasps look like to the miner and to the oracle's plan. Prints, per
Meta-World task, over expert rollouts of the first variations of eval seed 0:

- `labels`: whether "object in gripper" is found from the opening alone, and with the
  object's path (`awda.data.mining`), and on how many states the two differ;
- `grasp`: the distance in the plane (cm, median) from where the expert's hold began to
  the oracle plan's grasp waypoint, and to the middle of the segment into it (where the
  runtime now expects the object, `plan::grasp_point` in awda-core).

    MUJOCO_GL=egl python bench/expert_grasps.py labels --tasks train --variations 3
    MUJOCO_GL=egl python bench/expert_grasps.py grasp --tasks hammer,push --variations 5
"""

from __future__ import annotations

import argparse

import numpy as np


def _rollout(scene, task: str, k: int) -> dict[str, np.ndarray]:
    from awda.data import rollout
    from awda.eval.episodes import variation_seed
    from awda.families.metaworld.expert import make_expert

    rec = rollout.run_expert(
        scene, variation_seed(0, k), make_expert(task, "sawyer"), 5
    )
    return rec.arrays()


def labels(scene, task: str, n: int) -> str:
    from awda.data.mining import mine_object_in_gripper

    out = []
    for k in range(n):
        a = _rollout(scene, task, k)
        old = mine_object_in_gripper(a["gripper"], a["action"])
        new = mine_object_in_gripper(
            a["gripper"], a["action"], obj=a["object"], tcp=a["tcp"]
        )
        out.append((int(old.any()), int(new.any()), int((old != new).sum())))
    changed = "CHANGED" if any(o[2] for o in out) else "same"
    return f"{task:28s} {changed:7s} (opening, with path, states differing): {out}"


def grasp(scene, task: str, n: int) -> str:
    from awda.eval.episodes import variation_seed
    from awda.eval.expert import expert_reference
    from awda.eval.oracle import fit_oracle

    rows = []
    for k in range(n):
        ref = expert_reference(scene, task, variation_seed(0, k))
        if not ref.grasps:
            continue
        plan = fit_oracle(ref, scene.camera_matrix)
        on = np.flatnonzero(plan.bits & 1)
        if not len(on):
            continue
        i = int(on[0])
        before = plan.xyz[i - 1] if i > 0 else ref.tcp[0]
        hold = ref.interaction_point()[:2]
        at = np.linalg.norm(plan.xyz[i, :2] - hold) * 100
        mid = np.linalg.norm((before[:2] + plan.xyz[i, :2]) / 2 - hold) * 100
        rows.append((at, mid))
    if not rows:
        return f"{task:28s} no grasp"
    r = np.asarray(rows)
    return f"{task:28s} n={len(r)} waypoint {np.median(r[:, 0]):5.1f} cm  middle {np.median(r[:, 1]):5.1f} cm"


def main() -> None:
    from awda.eval.episodes import resolve_tasks
    from awda.families.metaworld import make_scene

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("labels", "grasp"))
    ap.add_argument("--tasks", default="train")
    ap.add_argument("--variations", type=int, default=3)
    args = ap.parse_args()
    for task in resolve_tasks(args.tasks):
        scene = make_scene("sawyer", task, 112, 0)
        try:
            print(
                (labels if args.what == "labels" else grasp)(
                    scene, task, args.variations
                ),
                flush=True,
            )
        finally:
            scene.close()


if __name__ == "__main__":
    main()
