"""The site figure (coilpath.plot.space): what it draws is what the result holds."""

import numpy as np
import pytest
from matplotlib.patches import Polygon as PolygonPatch

from coilpath.collision import make_space
from coilpath.errors import InputError
from coilpath.formation import Formation
from coilpath.paths import CompositePath, LineSegment
from coilpath.plot import draw_space, space_clearance_figure
from coilpath.plot.base import new_figure
from coilpath.studies.space import space_clearance

F = Formation.uniform(4, 1.0, 0.4, 0.1)
PATH = CompositePath([LineSegment((-20.0, 0.0), (40.0, 0.0))], s_start=-20.0)


def test_draw_space_adds_the_boundary_and_each_obstacle():
    ax = new_figure((3, 3)).add_subplot()
    ring = [[0, 0], [4, 0], [4, 4], [0, 4], [0, 0]]
    tri = [[1, 1], [2, 1], [2, 2]]
    patches = draw_space(ax, ring, [tri])
    assert [p.get_fill() for p in patches] == [False, True]
    np.testing.assert_allclose(patches[0].get_xy()[:5], ring)
    np.testing.assert_allclose(patches[1].get_xy()[:3], tri)
    with pytest.raises(InputError) as e:
        draw_space(ax, None, [[1.0, 2.0]])
    assert e.value.field == "obstacles[0]"


def test_the_figure_draws_the_result():
    site = make_space(boundary=[[-10, -3], [12, -3], [12, 3], [-10, 3]], obstacles=[[[2, 1], [3, 1], [3, 2]]])
    r = space_clearance(F, site, PATH, np.arange(0.0, 20.0, 1.0))
    path_xy = PATH.point(np.linspace(-5.0, 20.0, 50))
    fig = space_clearance_figure(r, F, path_xy)
    ax, axc = fig.axes[0], fig.axes[1]  # the plan and the clearances (then the colour bar)
    polys = [p for p in ax.patches if isinstance(p, PolygonPatch)]
    np.testing.assert_allclose(polys[0].get_xy()[:4], site.boundary)
    np.testing.assert_allclose(polys[1].get_xy()[:3], site.obstacles[0])
    np.testing.assert_allclose(ax.lines[0].get_xydata(), path_xy)
    labels = [line.get_label() for line in axc.lines[:2]]
    assert labels == ["boundary", "obstacle 0"]
    np.testing.assert_allclose(axc.lines[0].get_ydata(), r.boundary)
    np.testing.assert_allclose(axc.lines[1].get_ydata(), r.obstacles[:, 0])
    assert fig.get_suptitle() == "the trajectory in its space: infeasible"
    assert f"{r.exit_time_s:.6f} s" in " ".join(t.get_text() for t in axc.texts)
