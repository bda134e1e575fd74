"""Split rules: held-out tasks can reach only the eval pool; seed ranges are disjoint."""

from __future__ import annotations

import pytest

from awda.data import generate, splits
from awda.data.cli_testing import data_parser
from awda.data.config import GenerationConfig


def test_task_lists() -> None:
    assert len(splits.ALL_TASKS) == 50 == len(set(splits.ALL_TASKS))
    assert len(splits.TRAIN_TASKS) == 45
    assert set(splits.HELDOUT_TASKS) == {
        "button-press-v3",
        "pick-place-wall-v3",
        "window-open-v3",
        "door-unlock-v3",
        "sweep-into-v3",
    }
    assert not set(splits.TRAIN_TASKS) & set(splits.HELDOUT_TASKS)


def test_eval_task_sets_name_the_whole_benchmark() -> None:
    from awda.eval.episodes import resolve_tasks

    assert resolve_tasks("train") == list(splits.TRAIN_TASKS)
    assert resolve_tasks("all") == list(splits.ALL_TASKS)
    assert resolve_tasks("heldout") == list(splits.HELDOUT_TASKS)


def test_metaworld_knows_every_task() -> None:
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS

    assert set(ALL_V3_ENVIRONMENTS) == set(splits.ALL_TASKS)


@pytest.mark.parametrize("task", splits.HELDOUT_TASKS)
@pytest.mark.parametrize(
    "split,origin", [("train", "expert"), ("train", "synth"), ("val", "expert"), ("val", "synth")]
)
def test_heldout_never_reaches_training_data(task: str, split: str, origin: str) -> None:
    with pytest.raises(splits.SplitViolation):
        splits.check_allowed(task, split, origin)
    with pytest.raises(splits.SplitViolation):
        generate.plan_jobs(split, origin, ["reach-v3", task], 3, 0, 10)
    # A worker handed such a job directly refuses it too, before touching the simulator.
    worker = generate.Worker("/nonexistent", GenerationConfig())
    with pytest.raises(splits.SplitViolation):
        worker.run_job(generate.Job(split, origin, task, (0,)))


def test_eval_pool_only_heldout_and_no_ts() -> None:
    for task in splits.HELDOUT_TASKS:
        splits.check_allowed(task, "eval", "expert")
        with pytest.raises(splits.SplitViolation):
            splits.check_allowed(task, "eval", "synth")
    with pytest.raises(splits.SplitViolation):
        splits.check_allowed("reach-v3", "eval", "expert")


def test_default_task_lists_obey_rules() -> None:
    for split in splits.SPLITS:
        for task in splits.tasks_for_split(split):
            splits.check_allowed(task, split, "expert")


def test_seed_ranges_disjoint() -> None:
    seen: dict[int, tuple] = {}
    for split, origin in splits.SEED_BASE:
        for slot in (0, 1, 999, splits.RETRY_STRIDE - 1):
            for retry in range(splits.MAX_RETRIES):
                s = splits.variation_seed(split, origin, slot, retry)
                assert s not in seen, (s, seen.get(s), (split, origin, slot, retry))
                assert 0 <= s < 2**32
                seen[s] = (split, origin, slot, retry)
    with pytest.raises(ValueError):
        splits.variation_seed("train", "expert", splits.RETRY_STRIDE, 0)


def test_cli_refuses_heldout(tmp_path) -> None:
    args = data_parser().parse_args(
        [
            "data",
            "metaworld",
            "--split",
            "train",
            "--tasks",
            "button-press-v3",
            "--per-task",
            "1",
            "--out",
            str(tmp_path),
        ]
    )
    assert args.func(args) == 2
    assert not any(tmp_path.rglob("*.npz"))


def test_shards_partition_jobs() -> None:
    jobs = generate.plan_jobs("train", "expert", list(splits.TRAIN_TASKS[:3]), 25, 0, 10)
    parts = [generate.shard_jobs(jobs, i, 4) for i in range(4)]
    assert sorted((j for p in parts for j in p), key=jobs.index) == jobs
    with pytest.raises(ValueError):
        generate.shard_jobs(jobs, 4, 4)


def test_registered_in_the_awda_command() -> None:
    import re
    from pathlib import Path

    import awda

    text = (Path(awda.__file__).parent / "cli.py").read_text()
    mods = re.findall(r'"(awda\.[a-z_.]+)"', text)
    assert "awda.data.cli" in mods and "awda.viz.cli" in mods


def test_split_all_sends_each_task_where_it_belongs(tmp_path, monkeypatch) -> None:
    seen = []
    monkeypatch.setattr(generate, "generate", lambda jobs, *a, **k: seen.extend(jobs) or [])
    args = data_parser().parse_args(
        [
            "data",
            "metaworld",
            "--split",
            "all",
            "--tasks",
            "reach-v3,button-press-v3",
            "--per-task",
            "1",
            "--out",
            str(tmp_path),
        ]
    )
    assert args.func(args) == 0
    where = {(j.split, j.origin, j.task) for j in seen}
    assert where == {
        ("train", "expert", "reach-v3"),
        ("train", "synth", "reach-v3"),
        ("val", "expert", "reach-v3"),
        ("eval", "expert", "button-press-v3"),
    }
    bad = data_parser().parse_args(
        ["data", "metaworld", "--split", "all", "--tasks", "no-such-v3", "--out", str(tmp_path)]
    )
    assert bad.func(bad) == 2
