"""Tests of coilpath.paths.composite: mixed segments in one call, G1 joints, domain errors, the segment table."""

import dataclasses

import numpy as np
import pytest

from coilpath.errors import InputError, PathDomainError
from coilpath.formation import Formation
from coilpath.kinematics import place_chain
from coilpath.paths import (
    CircularArc,
    CompositePath,
    LineSegment,
    Segment,
)


def test_composite_mixed_segments_in_one_call():
    line = LineSegment((-2.0, -1.0), (0.0, -1.0))
    arc = CircularArc((0.0, 0.0), 1.0, -np.pi / 2, np.pi)  # from (0, -1) through (1, 0) to (0, 1)
    back = LineSegment((0.0, 1.0), (-2.0, 1.0))
    path = CompositePath([line, arc, back], s_start=-2.0)
    assert path.s_min == -2.0
    np.testing.assert_allclose(path.joints, [0.0, np.pi])
    s = np.array([-1.0, np.pi / 2, np.pi + 1.0, -2.0, np.pi + 2.0])
    np.testing.assert_allclose(path.point(s), [[-1, -1], [1, 0], [-1, 1], [-2, -1], [-2, 1]], atol=1e-14)
    np.testing.assert_allclose(path.tangent(s), [[1, 0], [0, 1], [-1, 0], [1, 0], [-1, 0]], atol=1e-14)
    np.testing.assert_allclose(path.curvature(s), [0, 1, 0, 0, 0], atol=1e-14)
    # 2-D arrays of s keep their shape.
    assert path.point(s.reshape(1, 5)).shape == (1, 5, 2)


def test_composite_rejects_gaps_and_kinks():
    a = LineSegment((0.0, 0.0), (1.0, 0.0))
    with pytest.raises(InputError, match="start where"):
        CompositePath([a, LineSegment((1.0, 0.1), (2.0, 0.1))])
    with pytest.raises(InputError, match="tangent"):
        CompositePath([a, LineSegment((1.0, 0.0), (2.0, 1.0))])
    with pytest.raises(InputError, match="at least one segment"):
        CompositePath([])


def test_out_of_domain_is_an_error_not_a_clamp():
    path = CompositePath([LineSegment((0.0, 0.0), (1.0, 0.0))], s_start=5.0)
    with pytest.raises(PathDomainError, match="off the path"):
        path.point([5.5, 6.5])
    with pytest.raises(PathDomainError):
        path.point(4.9)
    with pytest.raises(PathDomainError):
        path.tangent(np.nan)


class _ScaledLine(Segment):
    """A straight segment that is not of the polar family, with native parameter q in [0, 1] (not arc length)."""

    def __init__(self, p0, p1):
        self.p0 = np.asarray(p0, dtype=float)
        self.d = np.asarray(p1, dtype=float) - self.p0
        self.length = float(np.hypot(*self.d))
        self.q_start, self.q_end = 0.0, 1.0

    def point_q(self, q):
        return self.p0 + np.asarray(q, dtype=float)[..., None] * self.d

    def deriv_q(self, q):
        return np.broadcast_to(self.d, (*np.shape(q), 2)).copy()

    def curvature_q(self, q):
        return np.zeros(np.shape(q))

    def u_of_q(self, q):
        return np.asarray(q, dtype=float) * self.length

    def q_of_u(self, u):
        return np.asarray(u, dtype=float) / self.length


def test_segment_table_is_the_frozen_view_of_the_segments():
    segs = [LineSegment((0.0, 0.0), (3.0, 0.0)), CircularArc((3.0, 1.0), 1.0, -np.pi / 2, np.pi)]
    path = CompositePath(segs)
    t = path.table
    assert t.polar and t.q_start.tolist() == [s.q_start for s in segs] and t.q_end.tolist() == [s.q_end for s in segs]
    assert t.q_scale == path.q_scale == 1.0 + max(abs(s.q_end) for s in segs)
    np.testing.assert_array_equal(t.coef, np.array([s.coef for s in segs]))
    for a in (t.q_start, t.q_end, t.coef):
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.q_scale = 2.0
    # coef_at: one segment's tuple, or one array per coefficient for an array of segments.
    assert path.coef_at(np.array([1]))[2].tolist() == [1.0]
    np.testing.assert_array_equal(np.stack(path.coef_at(np.array([0, 1, 1])), -1), t.coef[[0, 1, 1]])


def test_a_path_of_other_segments_has_no_polar_table_and_places_a_chain_the_same():
    f = Formation.uniform(2, 2.0, 0.3, 0.2)
    plain = CompositePath([_ScaledLine((0.0, 0.0), (10.0, 0.0))])
    assert not plain.table.polar and plain.table.coef is None and plain.table.q_end.tolist() == [1.0]
    with pytest.raises(InputError, match="polar segments"):
        plain.coef_at(0)
    st = place_chain(plain, f, [5.0, 9.0])  # the vectorised solver (no compiled kernel off the polar family)
    ref = place_chain(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]), f, [5.0, 9.0])
    np.testing.assert_allclose(st.xy, ref.xy, atol=1e-12)
    np.testing.assert_allclose(st.xy[0, :, 0], [5.0, 3.4, 1.8], atol=1e-12)
    np.testing.assert_allclose(st.speed, 1.0, atol=1e-12)
