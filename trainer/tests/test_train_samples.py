"""Samples: bracket sampling, task pairs from different trajectories, TS routing, ADM."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from awda.data import scene_points, storage
from awda.data.splits import HELDOUT_TASKS
from awda.data.storage import TrajectoryStore, save_trajectory
from awda.train.adm import asymmetric_demo_mixup
from awda.train.config import load_config
from awda.train.samples import TS_HEAD, FixedPairs, TrainPairs, bracket_indices
from awda.train.synthetic import make_trajectory, write_dataset


@pytest.fixture(scope="module")
def store(tmp_path_factory) -> TrajectoryStore:
    return TrajectoryStore(write_dataset(tmp_path_factory.mktemp("data"), train=3, synth=3))


@pytest.mark.parametrize("n,t", [(41, 10), (11, 10), (10, 10), (5, 10), (100, 4)])
def test_bracket_sampling(n: int, t: int) -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        idx = bracket_indices(n, t, rng)
        assert len(idx) == t and idx[0] == 0 and idx[-1] == n - 1
        assert np.all(np.diff(idx) >= 0) and idx.max() < n
        if n >= t:  # one frame per bracket
            edges = np.linspace(0, n, t + 1)
            assert np.all((idx[1:-1] >= np.floor(edges[1:-2])) & (idx[1:-1] < np.ceil(edges[2:-1])))


def test_pairs_and_ts_routing(store: TrajectoryStore) -> None:
    cfg = load_config("quick", ["model.image_size=48"]).resolved()
    ds = TrainPairs(store, cfg)
    heads = []
    for i in range(90):
        s = ds[i]
        heads.append(int(s["head"]))
        assert s["demo"].shape == (cfg.model.frames, 48, 48, 3) and s["demo"].dtype == torch.uint8
        assert s["target"].shape == (cfg.data.gt_points, 4)
    share = np.mean(np.array(heads) == TS_HEAD)
    assert 0.15 < share < 0.5  # ~1/3 of draws are TS self-pairs
    again = ds[7]
    torch.testing.assert_close(again["demo"], ds[7]["demo"])  # seeded by index: reproducible
    no_ts = TrainPairs(store, load_config("quick", ["ablation=no_ts"]).resolved())
    assert all(int(no_ts[i]["head"]) == 0 for i in range(30))


def _drawn_pairs(ds: TrainPairs, monkeypatch, count: int = 20) -> list:
    """The (demo, target) entries that `count` training draws loaded."""
    seen, pairs = [], []
    real = ds.cache.get
    monkeypatch.setattr(ds.cache, "get", lambda e: seen.append(e) or real(e))
    for i in range(count):
        seen.clear()
        ds[i]
        pairs.append(tuple(seen))
    return pairs


def test_task_pairs_use_different_trajectories(store: TrajectoryStore, monkeypatch) -> None:
    cfg = load_config("quick", ["data.ts_fraction=0.0"]).resolved()
    for demo, target in _drawn_pairs(TrainPairs(store, cfg), monkeypatch):
        assert demo.task == target.task and demo.seed != target.seed


def test_validation_pairs_are_fixed_and_unaugmented(store: TrajectoryStore) -> None:
    cfg = load_config("quick").resolved()
    a, b = FixedPairs(store, cfg, "val", 8), FixedPairs(store, cfg, "val", 8)
    assert len(a) == 8
    torch.testing.assert_close(a[3]["obs"], b[3]["obs"])
    assert int(a[0]["head"]) == 0


def test_adm_blends_with_partner_first_frame() -> None:
    demo = torch.stack([torch.full((3, 2, 2, 3), float(i)) for i in range(4)])
    demo[:, 1:] += 10  # later frames differ from frame 0
    obs = torch.arange(4.0).view(4, 1, 1, 1).expand(4, 2, 2, 3)
    d, o = asymmetric_demo_mixup(demo, obs, 1.0, torch.Generator().manual_seed(0))
    alpha = (o[:, 0, 0, 0] - obs.roll(1, 0)[:, 0, 0, 0]) / (obs - obs.roll(1, 0))[:, 0, 0, 0]
    assert ((alpha >= 0.3) & (alpha <= 1.0)).all()
    want = (
        alpha.view(4, 1, 1, 1, 1) * demo + (1 - alpha.view(4, 1, 1, 1, 1)) * demo.roll(1, 0)[:, :1]
    )
    torch.testing.assert_close(d, want)
    d0, o0 = asymmetric_demo_mixup(demo, obs, 0.0, torch.Generator().manual_seed(0))
    assert torch.equal(d0, demo) and torch.equal(o0, obs)


def test_ablation_switches() -> None:
    base = load_config("quick").resolved()
    assert base.adm and base.data.use_ts and base.model.heads == 2
    assert not load_config("quick", ["ablation=no_adm"]).resolved().adm
    assert not load_config("quick", ["ablation=no_ts"]).resolved().data.use_ts
    assert load_config("quick", ["ablation=single_head"]).resolved().model.heads == 1
    only = load_config("quick", ["ablation=only_waypoints"]).resolved()
    assert not only.adm and not only.data.use_ts
    with pytest.raises(ValueError):
        load_config("quick", ["ablation=nope"]).resolved()
    with pytest.raises(KeyError):
        load_config("quick", ["model.nope=1"])


def test_presets_exist_with_paper_settings() -> None:
    paper = load_config("paper")
    assert paper.model.trunk == "resnet18" and paper.model.image_size == 224
    assert paper.model.frames == 10 and paper.batch_size == 30 and paper.lr == 5e-4
    cpu = load_config("cpu")
    assert cpu.model.trunk == "conv" and 96 <= cpu.model.image_size <= 112
    assert load_config("quick").loss.attr_weight == 0.2


def test_unreadable_file_is_redrawn_with_a_warning(tmp_path) -> None:
    root = write_dataset(tmp_path, tasks=1, train=3, val=0, synth=0)
    ds = TrainPairs(TrajectoryStore(root), load_config("quick").resolved())
    next(iter(ds.tasks.values()))[0].path.write_bytes(b"not a zip")
    with pytest.warns(UserWarning, match="skipping a sample"):
        for i in range(10):
            assert ds[i]["demo"].shape[0] == 4


def test_demos_from_another_root_pair_other_variations(tmp_path, monkeypatch) -> None:
    """data.demo_root (another robot's demos): every demo is from it and never the
    target's own slot seed, in training and validation pairs alike."""
    targets = TrajectoryStore(write_dataset(tmp_path / "panda", tasks=2, train=3, synth=0))
    demos = TrajectoryStore(write_dataset(tmp_path / "sawyer", tasks=2, train=3, synth=0))
    cfg = load_config("quick", [f"data.demo_root={demos.root}"]).resolved()
    for demo, target in _drawn_pairs(TrainPairs(targets, cfg, demos), monkeypatch):
        assert demos.root in demo.path.parents and targets.root in target.path.parents
        assert demo.task == target.task and demo.seed != target.seed
    val = FixedPairs(targets, cfg, "val", 6, demo_store=demos)
    assert len(val) == 6
    for demo, target in val.pairs:
        assert demos.root in demo.path.parents and demo.seed != target.seed
    assert val[0]["demo"].shape[0] == cfg.model.frames
    # the scene labels of a demo come from its own root (a family that records them does
    # so in the base frame its robots share): the displacement is supervised
    then = scene_points.read(demos.root)
    for i, (demo, _) in enumerate(val.pairs):
        assert scene_points.key(demo.task, demo.seed) in then
        assert val[i]["delta_known"].item() == 1.0


@pytest.mark.parametrize("where", ["targets", "demos", "ts"])
def test_heldout_task_in_training_data_is_refused(tmp_path, monkeypatch, where) -> None:
    """TrainPairs refuses a held-out task among its targets, its demos or its TS
    trajectories by itself: the store's own refusal (tested in test_data_storage) is
    switched off here, so it cannot be what raises."""
    monkeypatch.setattr(storage, "ALL_HELDOUT_TASKS", ())
    targets = write_dataset(tmp_path / "a", tasks=1, train=2, val=0, synth=1)
    demos = write_dataset(tmp_path / "b", tasks=1, train=2, val=0, synth=0)
    leak = make_trajectory(0, 99, "train", origin="synth" if where == "ts" else "expert")
    leak.task = HELDOUT_TASKS[0]
    leaked = save_trajectory(leak, demos if where == "demos" else targets)
    cfg = load_config("quick").resolved()
    assert cfg.data.use_ts
    with pytest.raises(ValueError, match="held-out tasks in the training data"):
        TrainPairs(TrajectoryStore(targets), cfg, TrajectoryStore(demos))
    # the control: the same stores without the leaked file are accepted
    leaked.unlink()
    TrainPairs(TrajectoryStore(targets), cfg, TrajectoryStore(demos))


def test_a_two_attribute_model_gets_both_columns_and_old_files_are_named(tmp_path) -> None:
    """model.attributes = 2 trains on (object in gripper, hand closed); a file from before
    the second attribute is refused with the command that upgrades it, and `awda data
    remine` does upgrade it."""
    from awda.data.mining import MiningParams, mine_hand_closed
    from awda.data.remine import remine

    root = write_dataset(tmp_path, tasks=1, train=3, val=0, synth=0)
    store = TrajectoryStore(root)
    cfg = load_config("quick", ["model.attributes=2"]).resolved()
    s = TrainPairs(store, cfg)[0]
    assert s["target"].shape == (cfg.data.gt_points, 5) and s["demo_attr"].shape[-1] == 2
    for e in store.entries():  # as written before the second attribute
        t = store.load(e)
        t.attributes, t.attribute_names = t.attributes[:, :1], ["object_in_gripper"]
        save_trajectory(t, root)
    with pytest.raises(ValueError, match="awda data remine"):
        TrainPairs(store, cfg)[0]
    assert TrainPairs(store, load_config("quick").resolved())[0]["target"].shape[-1] == 4
    n = len(store)
    assert remine(root, MiningParams()) == (n, n)
    for e in store.entries():
        t = store.load(e)
        assert t.attribute_names == ["object_in_gripper", "hand_closed"]
        np.testing.assert_array_equal(t.attributes[:, 1], mine_hand_closed(t.action))
    assert TrainPairs(store, cfg)[0]["target"].shape[-1] == 5
    assert remine(root, MiningParams()) == (n, 0)  # nothing left to change


@pytest.mark.parametrize("shared", [True, False])
def test_shared_colour_gives_demo_and_target_one_colour_jitter(shared: bool) -> None:
    """With `augment.shared_colour` (and shared geometry) a demo whose first frame is the
    target's first frame comes out with that frame equal to o1; drawn apart, it differs."""
    from awda.train.samples import _sample

    over = [
        "model.image_size=48",
        "augment.shared_geometry=true",
        f"augment.shared_colour={str(shared).lower()}",
        "augment.hue=0.4",
    ]
    cfg = load_config("quick", over).resolved()
    traj = make_trajectory(0, 1, "train")
    s = _sample(traj, traj, 0, cfg, np.random.default_rng(3))
    same = torch.equal(s["demo"][0], s["obs"])
    assert same == shared
