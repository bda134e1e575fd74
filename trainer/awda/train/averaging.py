"""What the end of a time-budgeted run keeps: an exponential moving average of the weights,
and the learning rate's linear decay over the budget's last part.

At a constant learning rate the weights keep moving after the loss has flattened: a
resumed k = 2 run lost 0.22 of its validation "within 10 cm" between steps 1250 and 1349
with no loss spike (docs/BENCHMARKS.md, "averaged weights"). Both tools take the noise out of the
weights that are exported, without knowing in advance which step will be the last.
"""

from __future__ import annotations

import copy

import torch


class WeightAverage:
    """An EMA copy of a model (parameters averaged, buffers copied): `decay` per step, less
    in the first steps ((1 + n) / (10 + n) while that is smaller), so the initial weights
    do not linger in it (at 0.995 they would still be 29 % of it at step 250)."""

    def __init__(self, model: torch.nn.Module, decay: float) -> None:
        if not 0.0 < decay < 1.0:
            raise ValueError(f"ema decay must be in (0, 1), not {decay}")
        self.decay = decay
        self.module = copy.deepcopy(model).eval()
        for p in self.module.parameters():
            p.requires_grad_(False)

    @torch.no_grad()
    def update(self, model: torch.nn.Module, step: int) -> None:
        """After optimiser step `step` (0-based): average ← d · average + (1 − d) · weights."""
        d = min(self.decay, (1 + step) / (10 + step))
        mine = list(self.module.parameters())
        torch._foreach_lerp_(mine, [p.detach() for p in model.parameters()], 1.0 - d)
        for b, src in zip(self.module.buffers(), model.buffers(), strict=True):
            b.copy_(src)

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The averaged model's weights, loadable into a fresh model of the same config."""
        return self.module.state_dict()

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.module.load_state_dict(state)


def lr_factor(progress: float, decay: float, floor: float) -> float:
    """The learning rate's multiplier at `progress` (0..1 of the budget): 1 until the last
    `decay` of it, then linear down to `floor` at the end (0 `decay`: constant)."""
    if decay <= 0.0:
        return 1.0
    start = 1.0 - decay
    if progress <= start:
        return 1.0
    return 1.0 - (1.0 - floor) * min(1.0, (progress - start) / decay)


# the choices of `--weights` (export, report); "ema_slow" is the run's second, slower
# average (`ema_slow`), kept for comparison and never chosen by "auto"
WEIGHTS = ("auto", "ema", "raw", "ema_slow")


def run_weights(state: dict, which: str = "auto") -> dict[str, torch.Tensor]:
    """A checkpoint's weights: "ema" (the average), "raw" (the optimiser's), "ema_slow"
    (the second average), or "auto" (the average where the run kept one)."""
    if which not in WEIGHTS:
        raise ValueError(f"weights are one of {', '.join(WEIGHTS)}, not {which!r}")
    if which == "ema" and "ema" not in state:
        raise ValueError("this checkpoint has no averaged weights (the run had ema: 0)")
    if which == "ema_slow":
        if "ema_slow" not in state:
            raise ValueError("this checkpoint has no slow average (the run had ema_slow: 0)")
        return state["ema_slow"]
    return state["ema"] if which != "raw" and "ema" in state else state["model"]
