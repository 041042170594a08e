"""Tests of coilpath.collision.pointset: the quaternion rotation, the point grids, the paper's point-set test
converging to the exact one."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from coilpath import collision as C
from coilpath.errors import InputError
from coilpath.formation import Body, Formation
from conftest import u_turn


def test_quaternion_rotation_is_the_rotation_matrix():
    phi = np.linspace(-4, 4, 17)
    R = C.quaternion_z_rotation(phi)
    np.testing.assert_allclose(R[:, 0, 0], np.cos(phi), atol=1e-15)
    np.testing.assert_allclose(R[:, 1, 0], np.sin(phi), atol=1e-15)
    np.testing.assert_allclose(R[:, 0, 1], -np.sin(phi), atol=1e-15)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(2), R.shape), atol=1e-15)


def test_pointset_converges_to_exact_contact():
    """Slide body 2 towards body 0: the point-set model's first detection converges to the exact one."""
    f = Formation([Body(2.2, 0.3, 0.275)] * 3)
    base = np.array([[1.65, 0.0], [0.0, 0.0], [0.3, 3.0], [1.1, 1.56]])  # body 2 tilted above body 0
    # Family: body 2 moved down by x; exact contact at the root of the separation.
    xs = np.linspace(0.0, 1.6, 1601)
    xy = np.repeat(base[None], xs.size, 0)
    xy[:, 2:, 1] -= xs[:, None]
    sep = C.pair_separation(xy, f, [0], [2])[:, 0]
    assert sep[0] > 0 and sep[-1] < 0
    x_exact = xs[np.argmax(sep <= 0)]
    errors = []
    for density in (5.0, 10.0, 20.0, 40.0):
        pc = C.pointset_contact(xy, f, density, precheck="safe")
        x_ps = xs[np.argmax(pc.flag)]
        # With corners in the grid a vertex-face contact is caught exactly.
        pb = C.pointset_contact(xy, f, density, precheck="safe", layout="boundary")
        assert xs[np.argmax(pb.flag)] == x_exact
        assert pc.flag.any() and x_ps >= x_exact - 1e-12  # points never detect before the exact test
        errors.append(x_ps - x_exact)
        assert not pc.flag[sep > 0].any()  # no false positives
    assert errors[-1] <= 1.0 / 40.0 + 1e-3
    assert errors[-1] < errors[0]
    assert all(b <= a + 1e-3 for a, b in itertools.pairwise(errors))


def test_pointset_grid_options_and_bad_density():
    f = Formation([Body(2.2, 0.3, 0.275)])
    g = C.pointset_grid(f, 10.0, layout="boundary")
    assert g.points.shape == (1, 23 * 4, 2) and g.counts[0] == 23 * 4
    g = C.pointset_grid(f, 10.0)
    assert g.points.shape == (1, 22 * 3, 2)
    assert np.abs(g.points[0]).max(axis=0) == pytest.approx([1.1 - 0.05, 0.15 - 0.05])
    g2 = C.pointset_grid(f, nx=5, ny=3)
    assert g2.points.shape == (1, 15, 2)
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(InputError, match="density"):
            C.pointset_grid(f, bad)
    with pytest.raises(InputError, match="nx"):
        C.pointset_grid(f, nx=1, ny=3)
    with pytest.raises(InputError, match="precheck"):
        C.pointset_contact(np.array([[[0.0, 0.0], [1.65, 0.0]]]), f, precheck="nope")


def test_pointset_overlap_nested_and_apart():
    f = Formation([Body(2.2, 0.3, 0.275)] * 3)
    _, xy = u_turn(0.25)  # overlapping by 0.05
    assert C.pointset_contact(xy, f, 40.0).flag[0]
    _, xy = u_turn(0.40)
    assert not C.pointset_contact(xy, f, 40.0).flag[0]
