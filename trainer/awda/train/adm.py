"""Asymmetric demo mixup (ADM): blend each sample's demo and o1 with a batch partner's."""

from __future__ import annotations

import torch


def asymmetric_demo_mixup(
    demo: torch.Tensor,
    obs: torch.Tensor,
    prob: float,
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """demo [B, T, H, W, 3], obs [B, H, W, 3] floats -> mixed copies; labels stay the sample's.

    Partner = the next sample (roll by one); alpha ~ U(0.3, 1) per sample. Every demo frame
    is blended with the partner's *first* demo frame (asymmetric: a still image, so the
    partner's motion cannot be mistaken for the task), o1 with the partner's o1. A sample
    is mixed with probability `prob`.
    """
    b = demo.shape[0]
    if b < 2 or prob <= 0:
        return demo, obs
    alpha = 0.3 + 0.7 * torch.rand(b, generator=generator)
    mixed = torch.rand(b, generator=generator) < prob
    # drawn on the CPU generator (reproducible on any device), then moved to the images
    alpha = torch.where(mixed, alpha, torch.ones_like(alpha)).to(demo.device, demo.dtype)
    partner_demo = demo.roll(1, 0)[:, :1]
    partner_obs = obs.roll(1, 0)
    a_d, a_o = alpha.view(b, 1, 1, 1, 1), alpha.view(b, 1, 1, 1)
    return a_d * demo + (1 - a_d) * partner_demo, a_o * obs + (1 - a_o) * partner_obs
