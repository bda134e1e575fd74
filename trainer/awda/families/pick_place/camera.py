"""The pick-place family's third-person camera (robosuite bins scene), in world coordinates.

The table holds two bins: bin 1 (objects, centre (0.1, -0.25, 0.8)) and bin 2 (four
target sections, centre (0.1, 0.28, 0.8)); the robot base sits at (-0.5, -0.1, 0.91).
The camera looks from the far side of the table (+x) back at the robot, slightly from
above, so that both bins and the arm above them stay in view and the objects are not
hidden by the arm that reaches in from behind them.
"""

from __future__ import annotations

from awda.sim.camera import LookAtCamera

# Framing: aimed at the middle of the two bins; the bins span y -0.50..0.53 (1 m), so
# with fovy 45 the camera stands 1.75 m back. Checked by a test: the bins' corners
# from the floor to 35 cm above it (the carried objects) project inside |u|, |v| < 0.92.
THIRD_PERSON = LookAtCamera(
    lookat=(0.1, 0.015, 0.85), azimuth=180.0, elevation=-55.0, distance=1.75, fovy=45.0
)
