"""Run logs: one CSV per stream (train, val, eval) plus TensorBoard scalars.

Append-safe across kills: a run resumed from the checkpoint at step N first drops every
row logged after N (the steps it will log again) and any torn last line, so each step
appears once; TensorBoard events after N are purged the same way.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path


def truncate_rows(path: Path, last_step: int) -> int:
    """Keep the header and the rows of `path` up to `last_step` (none when it is
    negative); rows that do not parse (a torn last line) go too. Returns rows dropped."""
    text = path.read_text(errors="replace")
    lines = text.splitlines(keepends=True)
    if not lines:
        return 0
    keep = [lines[0]]
    width = len(next(csv.reader([lines[0]])))
    for line in lines[1:]:
        row = next(csv.reader([line]), [])
        try:
            ok = line.endswith("\n") and len(row) == width and int(row[0]) <= last_step
        except ValueError:
            ok = False
        if ok:
            keep.append(line)
    dropped = len(lines) - len(keep)
    if dropped:
        tmp = path.with_name(f".{path.name}.tmp")
        with tmp.open("w", newline="") as f:
            f.write("".join(keep))
        os.replace(tmp, path)
    return dropped


class RunLogger:
    """Append rows to <run>/<stream>.csv and the same scalars to <run>/tb.

    `resume_step`: the step of the checkpoint the run resumes from (0: a fresh start,
    which logs step 0 again, so every earlier row goes)."""

    def __init__(self, run_dir: Path, tensorboard: bool = True, resume_step: int = 0) -> None:
        self.run_dir = run_dir
        last = resume_step if resume_step > 0 else -1
        for path in sorted(run_dir.glob("*.csv")):
            if dropped := truncate_rows(path, last):
                print(f"{path}: dropped {dropped} rows logged after step {max(last, 0)}")
        self.tb = None
        if tensorboard:
            from torch.utils.tensorboard import SummaryWriter

            self.tb = SummaryWriter(str(run_dir / "tb"), purge_step=last + 1)

    def log(self, stream: str, step: int, values: dict[str, float]) -> None:
        """One row of `stream` at `step`."""
        path = self.run_dir / f"{stream}.csv"
        row = {"step": step, **{k: round(float(v), 6) for k, v in values.items()}}
        new = not path.exists() or path.stat().st_size == 0
        # A stream keeps its first row's columns (a phase may log fewer keys: left empty;
        # a key the header lacks goes to TensorBoard only), so no value lands under
        # another column's name.
        fields = list(row) if new else _header(path)
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerow(row)
        with path.open("a", newline="") as f:
            f.write(buf.getvalue())  # one write: a kill leaves at most one torn line
        if self.tb is not None:
            for k, v in values.items():
                self.tb.add_scalar(f"{stream}/{k}", float(v), step)

    def close(self) -> None:  # noqa: D102
        if self.tb is not None:
            self.tb.close()


def _header(path: Path) -> list[str]:
    with path.open(newline="") as f:
        return next(csv.reader(f), [])
