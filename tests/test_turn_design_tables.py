"""Tests for coilpath.turn.design.tables: curve tables and follower maps against the exact kinematics."""

import numpy as np
import pytest

from coilpath.formation import Body, Formation
from coilpath.kinematics import place_chain
from coilpath.turn.design.genes import decode, s_curve_design
from coilpath.turn.design.tables import CubicHermite, CurveTable, follower_map


def test_cubic_hermite_is_exact_on_cubics():
    x = np.array([0.0, 0.7, 1.5, 3.0])
    f = lambda t: 2.0 - t + 0.5 * t**2 - 0.25 * t**3  # noqa: E731
    df = lambda t: -1.0 + t - 0.75 * t**2  # noqa: E731
    c = CubicHermite(x, f(x), df(x))
    t = np.linspace(-0.2, 3.0, 41)  # below the first knot: the first cubic extended
    val, der = c(t, deriv=True)
    np.testing.assert_allclose(val, f(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(der, df(t), rtol=0, atol=1e-12)
    # Columns: two curves at once.
    c2 = CubicHermite(x, np.stack((f(x), 2 * f(x)), -1), np.stack((df(x), 2 * df(x)), -1))
    np.testing.assert_allclose(c2(t), np.stack((f(t), 2 * f(t)), -1), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "design",
    [s_curve_design(), decode([0.87, 0.3, -0.2, 2.9, 0.9, -0.2, -0.8, -1.2, 1.8, 0.5])],
    ids=["s-curve", "six-arc"],
)
def test_curve_table_and_follower_map_match_the_exact_chain(design):
    path = design.path(20.0, 20.0)
    ct = CurveTable.build(path, -15.0, design.length + 15.0, 0.1)
    s = np.linspace(-14.0, design.length + 14.0, 301)
    np.testing.assert_allclose(ct.point(s), path.point(s), rtol=0, atol=1e-6)  # Hermite between 0.1 m knots
    link = 1.65
    f = follower_map(ct, -5.0, design.length + 5.0, link)
    assert f.ok and f.min_rho > 0.0
    one_link = Formation([Body(link + 0.6, 0.3, 0.3)])  # one link of 1.65 m
    # At the knots the rear is solved on the Hermite curve, whose error between 0.1 m knots is
    # ~1e-6 m on the tightest arc (r = 0.67 m): rear positions to 1e-5 m, ratios well inside
    # the fast evaluation's documented 2e-3 on the peak.
    exact = place_chain(path, one_link, f.sf)
    np.testing.assert_allclose(f.sr, exact.s[:, 1], rtol=0, atol=1e-5)
    np.testing.assert_allclose(f.rho, exact.speed[:, 1], rtol=0, atol=1e-3)
    # Between knots the map is interpolated: a link far from the rear tangent amplifies the
    # position error along the path, so 1e-4 m there.
    fronts = np.linspace(-4.0, design.length + 4.0, 57)
    exact = place_chain(path, one_link, fronts)
    np.testing.assert_allclose(f(fronts), exact.s[:, 1], rtol=0, atol=1e-4)
    np.testing.assert_allclose(f.inverse(f(fronts)), fronts, rtol=0, atol=1e-4)
