"""The shipped models' golden outputs through onnxruntime, and the golden writer's refusal
to change them silently. Tract, replay and the primitive trace: runtime/cli/tests/shipped.rs."""

import json

import numpy as np
import pytest

from awda.eval.evaluate import manifest_path
from awda.eval.golden import GOLDEN_ROOT, install, run_onnx
from awda.eval.runtime_process import REPO
from awda.link.manifest import read_manifest

GOLDENS = sorted(p.parent for p in GOLDEN_ROOT.glob("*/golden.json"))


def test_a_shipped_model_has_goldens():
    assert GOLDENS, f"no golden outputs under {GOLDEN_ROOT}"


@pytest.mark.parametrize("golden", GOLDENS, ids=[g.name for g in GOLDENS])
def test_onnxruntime_reproduces_the_stored_waypoints(golden):
    model = REPO / json.loads((golden / "golden.json").read_text())["model"]
    man = read_manifest(manifest_path(model))
    demo_shape, obs_shape = (tuple(t.shape) for t in man.inputs)
    demo = np.fromfile(golden / "demo.u8", np.uint8).reshape(demo_shape)
    obs = np.fromfile(golden / "obs.u8", np.uint8).reshape(obs_shape)
    want = np.fromfile(golden / "waypoints.f32", "<f4").reshape(man.outputs[0].shape)
    got = run_onnx(model, demo, obs)
    assert np.abs(got - want).max() <= 1e-5
    assert model.stat().st_size < 8 << 20, "a shipped model must stay small"


def test_install_refuses_to_change_goldens_silently(tmp_path):
    assert install({"a": b"1", "b": b"2"}, tmp_path, overwrite=False) == ["a", "b"]
    assert install({"a": b"1", "b": b"2"}, tmp_path, overwrite=False) == []
    with pytest.raises(FileExistsError, match="would change b"):
        install({"a": b"1", "b": b"3"}, tmp_path, overwrite=False)
    assert (tmp_path / "b").read_bytes() == b"2"
    assert install({"a": b"1", "b": b"3"}, tmp_path, overwrite=True) == ["b"]
    assert (tmp_path / "b").read_bytes() == b"3"
