"""Adding a family is one folder plus one registry line: a toy family of the project's own
(`toy_family.py`), registered only here, generates data through `awda data toy`, trains
two steps, and runs one oracle episode of its held-out task through `awda-run`."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import toy_family

from awda.data.cli_testing import main as data_main
from awda.families import registry

PRESETS = """presets:
  quick: {image_size: 64, max_frames: 31, per_task: {train: 3, val: 2, eval: 2, synth: 2}}
  cpu: {image_size: 64, max_frames: 31}
"""


@pytest.fixture(scope="module")
def family(tmp_path_factory) -> Iterator[str]:
    presets = tmp_path_factory.mktemp("toy-config") / "toy.yaml"
    presets.write_text(PRESETS)
    registry.register(toy_family.family(presets))
    yield "toy"
    registry.unregister("toy")


@pytest.fixture(scope="module")
def root(family: str, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("toy-data")
    argv = ["data", "toy", "--split", "all", "--preset", "quick", "--workers", "1"]
    assert data_main([*argv, "--out", str(out)]) == 0
    return out


def test_the_registry_knows_the_toy_family(family: str) -> None:
    from awda.data import splits
    from awda.eval.episodes import resolve_tasks

    assert registry.of_task("toy-reach-high").name == "toy"
    assert resolve_tasks("toy") == ["toy-reach-high"]
    with pytest.raises(splits.SplitViolation):  # its held-out task stays out of training
        splits.check_allowed("toy-reach-high", "train", "expert")


def test_data_generation_and_check(root: Path) -> None:
    from awda.data.storage import TrajectoryStore

    store = TrajectoryStore(root)
    assert store.tasks(split="train") == ["toy-reach-left", "toy-reach-right"]
    assert store.tasks(split="eval") == ["toy-reach-high"]
    expert = store.load(store.entries(split="train", origin="expert")[0])
    assert expert.success[-1] and expert.frames.shape[1:] == (64, 64, 3)
    assert expert.provenance["rollout"]["controller"] == "toy-line"
    assert store.entries(split="train", origin="synth")
    assert data_main(["data", "check", str(root)]) == 0


def test_two_training_steps(root: Path, tmp_path: Path) -> None:
    from awda.train.config import load_config
    from awda.train.loop import train

    overrides = [f"data.root={root}", "steps=2", "val_every=2", "ckpt_every=2", "log_every=1"]
    train(load_config("quick", overrides).resolved(), tmp_path / "run")
    assert (tmp_path / "run" / "val.csv").exists()


def test_one_oracle_episode_through_the_runtime(family: str, tmp_path: Path) -> None:
    from awda.eval.episodes import EpisodeSpec, variation_seed
    from awda.eval.runner import EpisodeRunner, RunSettings
    from awda.eval.runtime_process import find_runtime

    try:
        runtime = str(find_runtime())
    except FileNotFoundError:
        pytest.skip("awda-run is not built")
    fam = registry.get(family)
    settings = RunSettings(
        runtime=runtime,
        profile=str(fam.profile),
        model=None,
        model_id="oracle",
        mode="oracle",
        image_size=64,
        out=str(tmp_path),
        render_size=64,
        pictures=False,
    )
    runner = EpisodeRunner(settings)
    try:
        spec = EpisodeSpec("toy-reach-high", 0, variation_seed(0, 0), None, None)
        row = runner.run(spec)
    finally:
        runner.close()
    assert row["failure"] is None and row["success"], row["trace"]
    assert row["summary"]["success"] and row["expert"]["success"]
