"""Checkpoints load with `weights_only=True`: pickled code in a checkpoint is refused,
never run, and the real checkpoints' contents still load."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import torch

from awda.train.checkpoint import load_latest, save_checkpoint

REPO = Path(__file__).resolve().parents[2]


class _Payload:
    """Unpickling this runs `os.mkdir(marker)`."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (os.mkdir, (str(self.marker),))


def test_a_checkpoint_with_pickled_code_is_refused_not_run(tmp_path: Path) -> None:
    marker = tmp_path / "code-ran"
    folder = tmp_path / "checkpoints"
    save_checkpoint(folder, 1, {"step": 1, "model": {}, "x": _Payload(marker)}, keep=2)
    assert load_latest(folder) is None  # skipped as unreadable
    assert not marker.exists(), "loading the checkpoint ran its code"


def test_the_training_loops_checkpoint_contents_load(tmp_path: Path) -> None:
    from awda.train.checkpoint import load_checkpoint

    net = torch.nn.Linear(3, 2)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    net(torch.rand(4, 3)).sum().backward()
    opt.step()
    state = {
        "step": 7,
        "model": net.state_dict(),
        "optim": opt.state_dict(),
        "rng": torch.get_rng_state(),
        "config": {"preset": "quick", "lr": 1e-3, "sets": [1, 2], "model": {"t": 10}},
        "config_hash": "abc",
        "resume_key": "k",
        "data": {"tasks": 2, "heldout_tasks": ["a"]},
        "metrics": {"train": {"loss": 0.5}, "val": {"soft_dtw": 1.25}},
    }
    path = save_checkpoint(tmp_path, 7, state, keep=1)
    back = load_checkpoint(path)
    assert back["step"] == 7 and back["metrics"] == state["metrics"]
    assert torch.equal(back["model"]["weight"], net.state_dict()["weight"])
    assert load_latest(tmp_path)["config"] == state["config"]


def _torch_loads(path: Path) -> list[tuple[int, bool]]:
    """(line, passes weights_only=True) of each torch.load call in a file."""
    calls = []
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "load"
            and isinstance(node.func.value, ast.Name)
            and node.func.value.id == "torch"
        ):
            safe = any(
                k.arg == "weights_only" and isinstance(k.value, ast.Constant) and k.value.value
                for k in node.keywords
            )
            calls.append((node.lineno, safe))
    return calls


def test_every_torch_load_is_weights_only() -> None:
    files = [*(REPO / "trainer" / "awda").rglob("*.py"), *(REPO / "bench").rglob("*.py")]
    unsafe = [
        f"{f.relative_to(REPO)}:{line}" for f in files for line, ok in _torch_loads(f) if not ok
    ]
    assert not unsafe, f"torch.load without weights_only=True: {unsafe}"
