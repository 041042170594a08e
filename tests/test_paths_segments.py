"""Tests of coilpath.paths.segments: the closed forms of arcs and lines."""

import numpy as np

from coilpath.paths import (
    CircularArc,
    CompositePath,
    LineSegment,
)


def test_arc_and_line_closed_forms():
    arc = CircularArc((1.0, 2.0), 3.0, 0.0, np.pi / 2)
    path = CompositePath([arc])
    np.testing.assert_allclose(path.point([0.0, 1.5 * np.pi]), [[4.0, 2.0], [1.0, 5.0]], atol=1e-14)
    np.testing.assert_allclose(path.curvature([0.1, 1.0]), 1 / 3)
    cw = CompositePath([CircularArc((0.0, 0.0), 2.0, 0.0, -np.pi)])
    np.testing.assert_allclose(cw.tangent(0.0), [0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(cw.curvature(1.0), -0.5)
    line = CompositePath([LineSegment((0.0, 0.0), (3.0, 4.0))])
    assert line.length == 5.0
    np.testing.assert_allclose(line.point(2.5), [1.5, 2.0])
    np.testing.assert_allclose(line.curvature([0.0, 5.0]), 0.0)
