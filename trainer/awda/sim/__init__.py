"""Simulation layer: Meta-World env factory, the project's cameras, fast renderers.

MuJoCo picks its GL backend when first imported, so headless EGL is chosen here, before
any sub-module imports mujoco (an explicit MUJOCO_GL in the environment wins).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
