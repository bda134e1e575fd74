"""Simulation layer shared by every family's scenes: cameras, renderers, physics snapshots.

MuJoCo picks its GL backend when first imported, so headless EGL is chosen here, before
any sub-module imports mujoco (an explicit MUJOCO_GL in the environment wins).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

# torch._dynamo (which torch.optim imports) segfaults when it is first imported after an
# EGL context exists in the process (measured here: MuJoCo's EGL renderer on Mesa
# llvmpipe, torch 2.15). Importing it before any renderer is made avoids that.
import torch._dynamo  # noqa: E402, F401
