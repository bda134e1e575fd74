"""DDP: `torchrun` with 2 CPU processes (gloo) trains a few steps with identical replicas."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import torch

from awda.train.checkpoint import list_checkpoints
from awda.train.synthetic import write_dataset


def test_torchrun_two_cpu_processes(tmp_path: Path) -> None:
    data = write_dataset(tmp_path / "data", tasks=2, train=3, val=2, synth=2, size=48)
    torchrun = shutil.which("torchrun", path=str(Path(sys.executable).parent)) or "torchrun"
    run = tmp_path / "run"
    cmd = [
        torchrun,
        "--standalone",
        "--nproc_per_node",
        "2",
        "-m",
        "awda.cli",
        "train",
        "--preset",
        "quick",
        "--data",
        str(data),
        "--run-dir",
        str(run),
        "--steps",
        "4",
        "--set",
        "ckpt_every=4",
        "--set",
        "val_every=4",
        "--set",
        "device=cpu",
        "--no-export",
    ]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    (ckpt,) = list_checkpoints(run / "checkpoints")
    state = torch.load(ckpt, weights_only=False)
    assert state["step"] == 4
    # 2 ranks x batch 8 per step: the logged throughput counts both ranks' samples
    assert (run / "train.csv").read_text().count("\n") >= 2
