"""Run logs: one CSV per stream (train, val, eval) plus TensorBoard scalars."""

from __future__ import annotations

import csv
from pathlib import Path


class RunLogger:
    """Append rows to <run>/<stream>.csv and the same scalars to <run>/tb."""

    def __init__(self, run_dir: Path, tensorboard: bool = True) -> None:
        self.run_dir = run_dir
        self.tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(run_dir / "tb"))

    def log(self, stream: str, step: int, values: dict[str, float]) -> None:
        """One row of `stream` at `step`."""
        path = self.run_dir / f"{stream}.csv"
        row = {"step": step, **{k: round(float(v), 6) for k, v in values.items()}}
        new = not path.exists()
        with path.open("a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)
        if self.tb is not None:
            for k, v in values.items():
                self.tb.add_scalar(f"{stream}/{k}", float(v), step)

    def close(self) -> None:  # noqa: D102
        if self.tb is not None:
            self.tb.close()
