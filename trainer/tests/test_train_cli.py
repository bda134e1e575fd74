"""`awda train`'s end-to-end plumbing: registered sub-commands, data generation if missing."""

from __future__ import annotations

import pytest

import awda.cli
from awda.cli import build_parser
from awda.train import cli as train_cli
from awda.train.config import load_config


def test_subcommands_are_registered() -> None:
    args = build_parser().parse_args(["train", "--preset", "quick", "--make"])
    assert args.func is train_cli.cmd_train and args.make
    args = build_parser().parse_args(["export", "--run", "runs/x"])
    assert args.run == ["runs/x"]
    args = build_parser().parse_args(["export", "--run", "a", "--run", "b", "--out", "e.onnx"])
    assert args.run == ["a", "b"] and not args.half_weights
    args = build_parser().parse_args(["export", "--run", "a", "--half-weights"])
    assert args.half_weights


def test_missing_data_is_generated_with_the_presets_data_preset(tmp_path, monkeypatch) -> None:
    calls = []
    monkeypatch.setattr(awda.cli, "main", lambda argv: calls.append(argv) or 0)
    cfg = load_config("cpu", [f"data.root={tmp_path / 'none'}"]).resolved()
    args = build_parser().parse_args(["train", "--preset", "cpu"])
    with pytest.raises(SystemExit, match="generation failed"):
        train_cli._ensure_data(cfg, args)  # the stub wrote nothing
    (argv,) = calls
    want = cfg.data.generate_preset  # the `hour` set: data + 60 minutes fit a session
    assert argv[:2] == ["data", "metaworld"] and argv[argv.index("--preset") + 1] == want == "hour"
    assert argv[argv.index("--split") + 1] == "all"
    assert argv[argv.index("--out") + 1] == str(tmp_path / "none")


def test_no_generate_refuses_without_data(tmp_path) -> None:
    cfg = load_config("quick", [f"data.root={tmp_path}"]).resolved()
    args = build_parser().parse_args(["train", "--preset", "quick", "--no-generate"])
    with pytest.raises(SystemExit, match="no training data"):
        train_cli._ensure_data(cfg, args)


def test_synthetic_flag_writes_a_data_set(tmp_path) -> None:
    cfg = load_config("quick", [f"data.root={tmp_path / 'syn'}"]).resolved()
    args = build_parser().parse_args(["train", "--preset", "quick", "--synthetic"])
    train_cli._ensure_data(cfg, args)
    assert train_cli._has_training_data(tmp_path / "syn")


def test_a_preset_that_extends_another_changes_only_what_it_states(tmp_path) -> None:
    base, long = load_config("cpu"), load_config("cpu-long")
    assert (long.preset, long.minutes) == ("cpu-long", 480)
    assert long.model == base.model and long.loss == base.loss and long.data == base.data
    nested = tmp_path / "nested.yaml"
    nested.write_text("extends: cpu\nmodel:\n  displacement_gate: true\n")
    cfg = load_config(str(nested))
    assert cfg.model.displacement_gate and cfg.model.trunk_channels == base.model.trunk_channels
    loop = tmp_path / "loop.yaml"
    loop.write_text(f"extends: {loop}\n")
    with pytest.raises(ValueError, match="extends itself"):
        load_config(str(loop))


def test_bf16_auto_follows_the_cpu_and_other_words_are_refused(monkeypatch) -> None:
    from awda.train import config

    for native in (True, False):
        monkeypatch.setattr(config, "bf16_pays", lambda native=native: native)
        assert load_config("cpu").bf16 == "auto"
        assert load_config("cpu").resolved().bf16 is native
    assert load_config("cpu", ["bf16=false"]).resolved().bf16 is False
    with pytest.raises(ValueError, match="true, false or auto"):
        load_config("cpu", ["bf16=fast"]).resolved()
    # a machine's choice: a run resumes on a box that decides otherwise
    a, b = load_config("cpu", ["bf16=true"]), load_config("cpu", ["bf16=false"])
    assert a.resume_key() == b.resume_key()


def test_settings_added_later_keep_older_runs_resumable() -> None:
    """A run from before `ema`, `ema_slow`, `lr_decay`, `augment.zoom_out`, `model.moved_cue`,
    `loss.heatmap_weight`, `loss.attr_from`, `augment.shared_colour`, `model.object_maps`,
    `model.object_select`, `loss.objects_weight`, `model.grasp_at_object` and
    `model.grasp_timing` existed has
    the same key while they are off; turning one on is another run."""
    import hashlib
    import json

    from awda.train.config import RUN_LENGTH_KEYS

    cfg = load_config("quick")
    d = cfg.to_dict()
    for key in (*RUN_LENGTH_KEYS, "ema", "ema_slow", "lr_decay", "lr_floor"):
        d.pop(key)
    d["data"].pop("num_workers")
    d["augment"].pop("zoom_out")
    d["augment"].pop("shared_colour")
    d["model"].pop("moved_cue")
    d["model"].pop("object_maps")
    d["model"].pop("object_select")
    d["model"].pop("grasp_at_object")
    d["model"].pop("grasp_timing")
    d["loss"].pop("heatmap_weight")
    d["loss"].pop("attr_from")
    d["loss"].pop("objects_weight")
    older = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()
    assert cfg.resume_key() == older
    assert load_config("quick", ["ema=0.99"]).resume_key() != older
    assert load_config("quick", ["lr_decay=0.2"]).resume_key() != older
    assert load_config("quick", ["augment.zoom_out=true"]).resume_key() != older
    assert load_config("quick", ["loss.attr_from=start"]).resume_key() != older
    assert load_config("quick", ["augment.shared_colour=true"]).resume_key() != older
    assert load_config("quick", ["model.object_maps=4"]).resume_key() != older
    assert load_config("quick", ["model.grasp_at_object=true"]).resume_key() != older
