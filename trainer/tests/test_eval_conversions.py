"""Simulator arrays to wire messages: depth goes as u16 millimetres."""

from __future__ import annotations

import numpy as np

from awda.eval import conversions
from awda.link import messages as m
from awda.sim.types import DepthView


def test_depth_is_sent_as_millimetres_with_zero_for_no_reading() -> None:
    metres = np.array([[0.5234, np.nan, np.inf], [0.0, 70.0, 0.0014]], np.float32)
    view = DepthView(metres, np.zeros(3), np.eye(3), (1.0, 1.0, 1.0, 1.0))
    obs = conversions.depth(view)
    d = obs.depth
    assert (d.width, d.height, d.unit) == (3, 2, m.DepthUnit.MILLIMETRES)
    got = np.frombuffer(d.data, "<u2").reshape(2, 3)
    # 70 m is beyond u16 millimetres: no reading, like NaN, inf and 0
    np.testing.assert_array_equal(got, [[523, 0, 0], [0, 0, 1]])
