"""The pick-place family's third-person camera (robosuite bins scene), in world coordinates.

The table holds two bins: bin 1 (objects, centre (0.1, -0.25, 0.8)) and bin 2 (four
target sections, centre (0.1, 0.28, 0.8)); the robot base sits at (-0.5, -0.1, 0.91).
The camera stands beyond bin 1 and looks along the bins (+y, turned 10 degrees towards
the robot), so bin 1, where the objects are, is near and large, and bin 2, which only has
to show where a release goes, is far and small.
"""

from __future__ import annotations

from awda.sim.camera import LookAtCamera

# Framing: the closest eye for this direction and fovy that keeps bin 1's object area and
# bin 2's four sections, from their floors to 35 cm above them, inside |u|, |v| < 0.93.
# Measured over 20 variations at 96 px (segmentation renders, each object's smaller
# bounding-box side, median): milk 6, bread 6, cereal 12, can 6 px, against 4, 3, 3, 4 px
# for the square view from the far side of the table used before (both bins across the
# frame). Objects of >= 10 px at 96 px would need a frame ~0.6 m wide at the can, which
# cannot hold both bins; docs/BENCHMARKS.md, "Pick-and-place".
THIRD_PERSON = LookAtCamera(
    lookat=(0.1, -0.05, 0.9), azimuth=100.0, elevation=-40.0, distance=1.198, fovy=45.0
)
