"""Tests for coilpath.plot.formation: the drawn body rectangles, body speeds and the formation figure."""

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from PIL import Image

from coilpath import plot
from coilpath.errors import InputError
from coilpath.formation import Body, Formation
from coilpath.geometry import body_corners
from coilpath.kinematics import simulate
from coilpath.paths import inward_spiral

N_BODIES = 10


@pytest.fixture(scope="module")
def formation():
    # A longer lead like the bench dragon's, so body dimensions differ along the chain.
    return Formation([Body(3.41, 0.30, 0.275)] + [Body(2.20, 0.30, 0.275)] * (N_BODIES - 1))


@pytest.fixture(scope="module")
def run(formation):
    path = inward_spiral(0.55, 8 * np.pi, formation.total_link_length)
    t = np.arange(0.0, 21.0, 1.0)
    return path, simulate(path, formation, t)


def _panels(fig):
    """Axes holding a body collection (not the colour bar)."""
    return [ax for ax in fig.axes if ax.get_visible() and any(isinstance(c, PolyCollection) for c in ax.collections)]


def _renders(fig, stem) -> None:
    """The figure renders into a PNG of a sensible size (save_figure's formats are tested in test_plot_base)."""
    (png,) = plot.save_figure(fig, stem, ("png",))
    with Image.open(png) as im:
        assert im.format == "PNG" and min(im.size) > 300


def _labels(fig):
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel()]
    return [s for s in out if s]


# --------------------------------------------------------------------------- geometry


def _rectangle_by_hand(front, rear, length, width, hole):
    """Corners from the definition: handle ± hole along the axis, ± width/2 across it, counter-clockwise."""
    axis = (front - rear) / np.hypot(*(front - rear))
    normal = np.array([-axis[1], axis[0]])  # left of the axis
    f, r = front + hole * axis, rear - hole * axis
    return np.array([f + width / 2 * normal, r + width / 2 * normal, r - width / 2 * normal, f - width / 2 * normal])


def test_body_polygons_match_independent_construction(run, formation):
    _, state = run
    xy = state.xy[7]
    polys = plot.body_polygons(xy, formation)
    assert polys.shape == (N_BODIES, 4, 2)
    for k, body in enumerate(formation.bodies):
        expected = _rectangle_by_hand(xy[k], xy[k + 1], body.length, body.width, body.hole)
        np.testing.assert_allclose(polys[k], expected, atol=1e-12)


def test_body_polygons_are_the_geometry_kernels_corners(run, formation):
    """One body-rectangle function and one corner order in the package: the figures draw geometry.body_corners."""
    _, state = run
    np.testing.assert_array_equal(plot.body_polygons(state.xy, formation), body_corners(state.xy, formation))
    polys = plot.body_polygons(state.xy[3], formation)
    # Counter-clockwise: the shoelace area is positive.
    x, y = polys[..., 0], polys[..., 1]
    area = 0.5 * np.sum(x * np.roll(y, -1, axis=-1) - np.roll(x, -1, axis=-1) * y, axis=-1)
    np.testing.assert_allclose(area, formation.lengths * formation.widths, rtol=1e-9)


def test_body_polygons_are_rectangles_of_the_body_size(run, formation):
    _, state = run
    polys = plot.body_polygons(state.xy, formation)  # all times at once
    assert polys.shape == (state.n_times, N_BODIES, 4, 2)
    side_long = np.linalg.norm(polys[..., 0, :] - polys[..., 1, :], axis=-1)
    side_short = np.linalg.norm(polys[..., 0, :] - polys[..., 3, :], axis=-1)
    diag_a = np.linalg.norm(polys[..., 0, :] - polys[..., 2, :], axis=-1)
    diag_b = np.linalg.norm(polys[..., 1, :] - polys[..., 3, :], axis=-1)
    np.testing.assert_allclose(side_long, np.broadcast_to(formation.lengths, side_long.shape), atol=1e-9)
    np.testing.assert_allclose(side_short, np.broadcast_to(formation.widths, side_short.shape), atol=1e-12)
    np.testing.assert_allclose(diag_a, diag_b, atol=1e-9)  # equal diagonals: a rectangle
    # Both handles lie on the body's centre line, ``hole`` in from each end.
    centre_front = polys[..., [0, 3], :].mean(axis=-2)
    np.testing.assert_allclose(
        np.linalg.norm(centre_front - state.xy[:, :-1], axis=-1), np.broadcast_to(formation.holes, side_long.shape)
    )
    # The batch agrees with one time at a time.
    np.testing.assert_allclose(polys[5], plot.body_polygons(state.xy[5], formation))


def test_body_polygons_area_with_shapely(run, formation):
    shapely = pytest.importorskip("shapely")
    polys = plot.body_polygons(run[1].xy[3], formation)
    for k, poly in enumerate(polys):
        shape = shapely.Polygon(poly)
        assert shape.is_valid and shape.exterior.is_ccw
        assert shape.area == pytest.approx(formation.lengths[k] * formation.widths[k], rel=1e-9)


def test_body_polygons_reject_wrong_handle_count(formation):
    with pytest.raises(InputError, match="xy"):
        plot.body_polygons(np.zeros((N_BODIES, 2)), formation)
    with pytest.raises(InputError, match="xy"):
        plot.body_polygons(np.zeros((2, 3, N_BODIES + 1, 2)), formation)


def test_body_speeds_average_handles():
    v = np.array([1.0, 2.0, 4.0])
    np.testing.assert_allclose(plot.body_speeds(v, 2), [1.5, 3.0])
    np.testing.assert_allclose(plot.body_speeds(v[:2], 2), [1.0, 2.0])
    with pytest.raises(InputError):
        plot.body_speeds(np.ones(5), 2)


# --------------------------------------------------------------------------- the figure


def test_formation_figure_several_times(run, formation, tmp_path):
    path, state = run
    idx = [0, 10, 20]
    fig = plot.formation_figure(state.xy[idx], state.speed[idx], formation, path.sample(400), [0.0, 10.0, "end"])
    assert isinstance(fig, Figure)
    panels = _panels(fig)
    assert len(panels) == 3
    for ax in panels:
        (pc,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
        assert len(pc.get_paths()) == N_BODIES
        assert ax.get_aspect() == 1.0
        assert len(ax.lines) >= 2  # path + lead marker
    assert [ax.get_title() for ax in panels] == ["t = 0 s", "t = 10 s", "end"]
    labels = _labels(fig)
    assert "speed (m/s)" in labels
    assert "x (m)" in labels and "y (m)" in labels
    _renders(fig, tmp_path / "formation")


def test_formation_figure_single_time_and_colours(run, formation):
    _, state = run
    fig = plot.formation_figure(state.xy[4], state.speed[4], formation, turn_radius=4.5)
    (ax,) = _panels(fig)
    (pc,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    np.testing.assert_allclose(pc.get_array(), plot.body_speeds(state.speed[4], N_BODIES))
    assert ax.get_xlim()[1] >= 4.5  # the turning circle is in view
    with pytest.raises(InputError, match="speed"):
        plot.formation_figure(state.xy[:2], state.speed[:3], formation)
    with pytest.raises(InputError, match="times"):
        plot.formation_figure(state.xy[:2], state.speed[:2], formation, times=[1.0])


def test_formation_figure_velocity_arrows_focus_window_and_highlight(run, formation, tmp_path):
    """Fig. 2's arrows are the given velocities at the front's handles; a view draws only the bodies in it."""
    from matplotlib.patches import Polygon
    from matplotlib.quiver import Quiver

    _, st = run
    idx = [0, 20]
    vel = st.tangent[idx] * st.speed[idx, :, None]
    fig = plot.formation_figure(st.xy[idx], st.speed[idx], formation, velocity=vel, focus=4, highlight=(2,))
    panels = _panels(fig)
    assert len(panels) == 2
    for ax, i in zip(panels, idx, strict=True):
        (q,) = [c for c in ax.collections if isinstance(c, Quiver)]
        np.testing.assert_allclose(np.column_stack([q.U, q.V]), vel[idx.index(i), :5])  # handles 0-4: 4 bodies
        np.testing.assert_allclose(q.get_offsets(), st.xy[i, :5])
        # Each panel frames the first 4 bodies (its own limits), and draws exactly the bodies overlapping it.
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        corners = body_corners(st.xy[i], formation)
        assert np.all(corners[:4, :, 0] >= x0) and np.all(corners[:4, :, 0] <= x1)
        lo, hi = corners.min(axis=1), corners.max(axis=1)
        in_view = (hi[:, 0] >= x0) & (lo[:, 0] <= x1) & (hi[:, 1] >= y0) & (lo[:, 1] <= y1)
        (pc,) = [c for c in ax.collections if isinstance(c, PolyCollection) and not isinstance(c, Quiver)]
        assert len(pc.get_paths()) == int(in_view.sum()) < N_BODIES
        (outline,) = [p for p in ax.patches if isinstance(p, Polygon)]
        np.testing.assert_allclose(outline.get_xy()[:4], corners[2])
    _renders(fig, tmp_path / "velocities")
    # A fixed window for every panel.
    fig = plot.formation_figure(st.xy[idx], st.speed[idx], formation, window=(-2.0, 2.0, -3.0, 3.0))
    assert all(ax.get_xlim() == (-2.0, 2.0) and ax.get_ylim() == (-3.0, 3.0) for ax in _panels(fig))
