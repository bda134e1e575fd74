"""Pick-place data through the shared engine; Can -> bins 2 and 3 never reach training."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from optional import needs_robosuite

from awda.data import splits
from awda.data.storage import TrajectoryStore
from awda.families.pick_place import tasks as rt


def _args(**kw) -> argparse.Namespace:
    base = dict(
        split="all", origin="both", tasks="default", per_task=None, seed=0, family="pick-place"
    )
    return argparse.Namespace(**{**base, **kw})


def _cfg():
    from awda.data.config import load_config
    from awda.families.pick_place import FAMILY

    return load_config(FAMILY.data_config, "quick")


def test_heldout_pair_only_in_the_eval_pool() -> None:
    from awda.data.cli import plan

    jobs = plan(_args(), _cfg())
    where: dict[str, set] = {}
    for j in jobs:
        where.setdefault(j.task, set()).add((j.split, j.origin))
    assert set(where) == set(rt.PP_TASKS)
    for task in rt.PP_HELDOUT_TASKS:
        assert where[task] == {("eval", "expert")}
    for task in rt.PP_TRAIN_TASKS:
        assert ("eval", "expert") not in where[task]
        assert {("train", "expert"), ("train", "synth"), ("val", "expert")} <= where[task]
    assert splits.tasks_for_split("train", family="pick-place") == rt.PP_TRAIN_TASKS


@pytest.mark.parametrize(
    ("split", "origin", "parts"),
    [
        (
            "all",
            None,
            {("train", "expert"), ("train", "synth"), ("val", "expert"), ("eval", "expert")},
        ),
        ("all", "expert", {("train", "expert"), ("val", "expert"), ("eval", "expert")}),
        ("all", "synth", {("train", "synth")}),
        ("train", None, {("train", "expert")}),
        ("train", "both", {("train", "expert"), ("train", "synth")}),
    ],
)
def test_origin_narrows_the_parts(split: str, origin: str | None, parts: set) -> None:
    """`--split all` makes every part unless `--origin` narrows it (it used to ignore it)."""
    from awda.data.cli import plan

    jobs = plan(_args(split=split, origin=origin), _cfg())
    assert {(j.split, j.origin) for j in jobs} == parts


@pytest.mark.parametrize(("split", "origin"), [("train", "expert"), ("train", "synth"),
                                               ("val", "expert")])  # fmt: skip
def test_heldout_pair_refused_for_training(split: str, origin: str) -> None:
    from awda.data.cli import plan

    for task in rt.PP_HELDOUT_TASKS:
        with pytest.raises(splits.SplitViolation):
            plan(_args(split=split, origin=origin, tasks=task), _cfg())
    with pytest.raises(splits.SplitViolation):  # and a training task is no eval demo
        plan(_args(split="eval", origin="expert", tasks="pp-can-bin1"), _cfg())


def test_store_refuses_a_root_with_a_leaked_heldout_task(tmp_path) -> None:
    leak = tmp_path / "train" / "expert" / "pp-can-bin3" / "000000000.npz"
    leak.parent.mkdir(parents=True)
    leak.write_bytes(b"")  # the index refuses on the path alone, before any load
    with pytest.raises(splits.SplitViolation):
        TrajectoryStore(tmp_path)


def test_one_panda_trajectory_per_origin(tmp_path) -> None:
    needs_robosuite()
    from awda.data import generate as gen
    from awda.families.pick_place import FAMILY

    jobs = gen.plan_jobs("train", "expert", ["pp-milk-bin3"], 1, 0, 10)
    jobs += gen.plan_jobs("train", "synth", ["pp-milk-bin3"], 1, 0, 10)
    root = FAMILY.data_root(tmp_path, "panda")
    res = gen.generate(
        jobs, root, _cfg(), progress=False, worker_cls=gen.worker_factory("pick-place", "panda")
    )
    assert all(r.seed is not None for r in res)
    store = TrajectoryStore(root)
    expert = store.load(store.entries(origin="expert")[0])
    synth = store.load(store.entries(origin="synth")[0])
    assert expert.success[-1] and expert.attributes.any() and not synth.attributes.any()
    assert expert.frames.shape[1:] == (64, 64, 3) and expert.camera.shape == (4, 4)
    assert expert.provenance["robot"] == "panda" and "robosuite" in expert.provenance["packages"]
    # base frame: the tcp starts ~46 cm in front of the base, 10 cm above it
    np.testing.assert_allclose(expert.tcp[0], [0.457, 0.0, 0.099], atol=0.01)
    # the second run finds both files and skips them (resumable)
    again = gen.generate(
        jobs, root, _cfg(), progress=False, worker_cls=gen.worker_factory("pick-place", "panda")
    )
    assert all(r.skipped for r in again)
