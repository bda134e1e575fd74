"""DDP: `torchrun` with 2 CPU processes (gloo) trains a few steps with identical replicas,
and the logged throughput counts both ranks' samples."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

import torch
import yaml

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
        str(Path(__file__).with_name("ddp_ranks.py")),  # awda train, + each replica saved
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
    tests = str(Path(__file__).parent)
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [tests, env.get("PYTHONPATH")]))
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr[-3000:]
    (ckpt,) = list_checkpoints(run / "checkpoints")
    state = torch.load(ckpt, weights_only=False)
    assert state["step"] == 4
    # identical replicas: rank 1 ends with rank 0's parameters, which are the
    # checkpoint's (each rank seeds its own initialisation: only DDP's broadcast and
    # gradient averaging make them agree). BatchNorm's running statistics are not
    # compared: DDP broadcasts rank 0's at each forward, so each rank's last local
    # update differs, and only rank 0's are saved.
    replicas = [torch.load(run / f"replica-{r}.pt") for r in (0, 1)]
    assert replicas[0].keys() == replicas[1].keys() and replicas[0]
    for name, w in replicas[0].items():
        assert torch.equal(w, replicas[1][name]), f"replicas differ in {name}"
        assert torch.equal(w, state["model"][name]), f"checkpoint differs in {name}"
    # the logged throughput counts both ranks' samples: 2 x batch per step
    batch = yaml.safe_load((run / "config.yaml").read_text())["batch_size"]
    with (run / "train.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert rows and int(rows[-1]["step"]) == 4
    for row in rows:
        seconds_per_step = float(row["data_s"]) + float(row["compute_s"])
        per_step = float(row["samples_per_s"]) * seconds_per_step
        assert abs(per_step - 2 * batch) < 1e-3 * 2 * batch, (row, batch)
