"""torchrun entry for test_train_ddp ONLY: `awda train ...` as usual, then each rank saves
its own replica's final parameters as <run-dir>/replica-<rank>.pt, so the test can compare
the replicas (only rank 0 writes checkpoints)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import torch

import awda.train.loop as loop
from awda.cli import main

MODELS: list[torch.nn.Module] = []


class _Recorded(loop.WaypointNet):
    def __init__(self, *args, **kwargs) -> None:  # noqa: ANN002, ANN003
        super().__init__(*args, **kwargs)
        MODELS.append(self)


if __name__ == "__main__":
    loop.WaypointNet = _Recorded
    status = main(sys.argv[1:])
    (model,) = MODELS
    run = Path(sys.argv[sys.argv.index("--run-dir") + 1])
    run.mkdir(parents=True, exist_ok=True)
    params = {k: v.detach() for k, v in model.named_parameters()}
    torch.save(params, run / f"replica-{os.environ['RANK']}.pt")
    sys.exit(status)
