"""Tests for coilpath.plot: geometry of the drawn bodies, every figure, saving, animation."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib.collections import PolyCollection, QuadMesh
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from PIL import Image

from coilpath import plot
from coilpath.errors import InputError
from coilpath.formation import Body, Formation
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


@pytest.fixture(scope="module")
def path_xy(run):
    return run[0].sample(400)


def _panels(fig):
    """Axes holding a body collection (not the colour bar)."""
    return [ax for ax in fig.axes if ax.get_visible() and any(isinstance(c, PolyCollection) for c in ax.collections)]


def _labels(fig):
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel()]
    return [s for s in out if s]


def _check_saved(paths):
    assert [p.suffix for p in paths] == [".png", ".svg"]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 0
    with Image.open(paths[0]) as im:
        im.verify()
    with Image.open(paths[0]) as im:
        assert im.format == "PNG" and min(im.size) > 300
    root = ET.parse(paths[1]).getroot()
    assert root.tag.endswith("svg")


# --------------------------------------------------------------------------- geometry


def _rectangle_by_hand(front, rear, length, width, hole):
    """Corners from the definition: handle ± hole along the axis, ± width/2 across it."""
    axis = (front - rear) / np.hypot(*(front - rear))
    normal = np.array([-axis[1], axis[0]])
    f, r = front + hole * axis, rear - hole * axis
    return np.array([f + width / 2 * normal, f - width / 2 * normal, r - width / 2 * normal, r + width / 2 * normal])


def test_body_polygons_match_independent_construction(run, formation):
    _, state = run
    xy = state.xy[7]
    polys = plot.body_polygons(xy, formation)
    assert polys.shape == (N_BODIES, 4, 2)
    for k, body in enumerate(formation.bodies):
        expected = _rectangle_by_hand(xy[k], xy[k + 1], body.length, body.width, body.hole)
        np.testing.assert_allclose(polys[k], expected, atol=1e-12)


def test_body_polygons_are_rectangles_of_the_body_size(run, formation):
    _, state = run
    polys = plot.body_polygons(state.xy, formation)  # all times at once
    assert polys.shape == (state.n_times, N_BODIES, 4, 2)
    side_long = np.linalg.norm(polys[..., 0, :] - polys[..., 3, :], axis=-1)
    side_short = np.linalg.norm(polys[..., 0, :] - polys[..., 1, :], axis=-1)
    diag_a = np.linalg.norm(polys[..., 0, :] - polys[..., 2, :], axis=-1)
    diag_b = np.linalg.norm(polys[..., 1, :] - polys[..., 3, :], axis=-1)
    np.testing.assert_allclose(side_long, np.broadcast_to(formation.lengths, side_long.shape), atol=1e-9)
    np.testing.assert_allclose(side_short, np.broadcast_to(formation.widths, side_short.shape), atol=1e-12)
    np.testing.assert_allclose(diag_a, diag_b, atol=1e-9)  # equal diagonals: a rectangle
    # Both handles lie on the body's centre line, ``hole`` in from each end.
    centre_front = polys[..., :2, :].mean(axis=-2)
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
        assert shape.is_valid
        assert shape.area == pytest.approx(formation.lengths[k] * formation.widths[k], rel=1e-9)


def test_body_polygons_reject_wrong_handle_count(formation):
    with pytest.raises(InputError, match="xy"):
        plot.body_polygons(np.zeros((N_BODIES, 2)), formation)


def test_body_speeds_average_handles():
    v = np.array([1.0, 2.0, 4.0])
    np.testing.assert_allclose(plot.body_speeds(v, 2), [1.5, 3.0])
    np.testing.assert_allclose(plot.body_speeds(v[:2], 2), [1.0, 2.0])
    with pytest.raises(InputError):
        plot.body_speeds(np.ones(5), 2)


# --------------------------------------------------------------------------- figures


def _s_curve_geometry():
    """The DESIGN.md S-curve for pitch 1.7 m, R = 4.5 m, k = 2, built from its formulas."""
    R, k, b = 4.5, 2.0, 1.7 / (2 * np.pi)
    th = R / b
    P = b * th * np.array([np.cos(th), np.sin(th)])
    d = -b * np.array([np.cos(th) - th * np.sin(th), np.sin(th) + th * np.cos(th)])  # travel: θ decreasing
    T = d / np.hypot(*d)
    N = np.array([-T[1], T[0]])
    N = N if N @ P < 0 else -N
    r2 = -(P @ P) / ((k + 1) * (P @ N))
    r1 = k * r2
    c1, c2 = P + r1 * N, -P - r2 * N
    join = (r2 * c1 + r1 * c2) / (r1 + r2)

    def arc(c, a, z, n=60):
        a0, a1 = np.arctan2(*(a - c)[::-1]), np.arctan2(*(z - c)[::-1])
        ang = np.linspace(a0, a1, n)
        r = np.hypot(*(a - c))
        return c + r * np.stack([np.cos(ang), np.sin(ang)], axis=1)

    theta = np.linspace(th, th + 4 * np.pi, 200)
    spiral = b * theta[:, None] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return {
        "turn_radius": R,
        "entry": P,
        "exit": -P,
        "centres": np.array([c1, c2]),
        "radii": np.array([r1, r2]),
        "join": join,
        "arc1_xy": arc(c1, P, join),
        "arc2_xy": arc(c2, join, -P),
        "in_spiral_xy": spiral,
        "out_spiral_xy": -spiral,
        "length": 13.621245,
    }


def test_formation_figure_several_times(run, formation, path_xy, tmp_path):
    _, state = run
    idx = [0, 10, 20]
    fig = plot.formation_figure(state.xy[idx], state.speed[idx], formation, path_xy, [0.0, 10.0, "end"])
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
    _check_saved(plot.save_figure(fig, tmp_path / "formation"))


def test_formation_figure_single_time_and_colours(run, formation):
    _, state = run
    fig = plot.formation_figure(state.xy[4], state.speed[4], formation, turn_radius=4.5)
    (ax,) = _panels(fig)
    (pc,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    np.testing.assert_allclose(pc.get_array(), plot.body_speeds(state.speed[4], N_BODIES))
    assert ax.get_xlim()[1] >= 4.5  # the turning circle is in view
    with pytest.raises(InputError, match="speed"):
        plot.formation_figure(state.xy[:2], state.speed[:3], formation)


def test_turnaround_figure(tmp_path):
    geo = _s_curve_geometry()
    # The hand-built reference geometry of DESIGN.md §1 (guards the fixture itself).
    np.testing.assert_allclose(geo["radii"], [3.005418, 1.502709], atol=1e-6)
    np.testing.assert_allclose(geo["entry"], [-2.711856, -3.591078], atol=1e-6)
    fig = plot.turnaround_figure(geo)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_aspect() == 1.0
    text = " ".join(t.get_text() for t in ax.texts) + ax.get_title()
    for word in ("entry", "exit", "join", "C1", "C2", "13.6212"):
        assert word in text
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("r1 = 3.0054 m" in s for s in legend) and any("R = 4.5 m" in s for s in legend)
    _check_saved(plot.save_figure(fig, tmp_path / "turn"))


def test_turnaround_figure_reports_missing_keys():
    geo = _s_curve_geometry()
    del geo["join"]
    with pytest.raises(InputError, match="join"):
        plot.turnaround_figure(geo)


def test_clearance_figure_with_inset(run, formation, tmp_path):
    t = np.linspace(0.0, 20.0, 81)
    c = 0.2 - 0.25 * (t / 20.0) ** 3
    polys = plot.body_polygons(run[1].xy[5], formation)
    inset = {"rect_a": polys[0], "rect_b": polys[8], "labels": ("body 0", "body 8")}
    fig = plot.clearance_figure(t, c, 18.6, inset)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time (s)" and ax.get_ylabel() == "clearance (m)"
    assert any("first contact t = 18.600 s" in s.get_text() for s in ax.get_legend().get_texts())
    (inset_ax,) = ax.child_axes
    assert len(inset_ax.patches) == 2
    assert [s.get_text() for s in inset_ax.get_legend().get_texts()] == ["body 0", "body 8"]
    assert inset_ax.get_xlabel() == "x (m)"
    _check_saved(plot.save_figure(fig, tmp_path / "clearance"))
    # Without contact or inset it still draws.
    fig = plot.clearance_figure(t, c + 1.0, None, None)
    assert not fig.axes[0].child_axes


def test_speed_heatmap_extent_and_units(run, tmp_path):
    _, state = run
    fig = plot.speed_heatmap(state.t, state.speed)
    ax = fig.axes[0]
    (im,) = [a for a in ax.get_children() if isinstance(a, AxesImage)]
    H = state.n_handles
    assert im.get_extent() == pytest.approx([-0.5, 20.5, -0.5, H - 0.5])
    np.testing.assert_array_equal(im.get_array(), state.speed.T)
    assert ax.get_xlabel() == "time (s)"
    assert "speed (m/s)" in _labels(fig)
    _check_saved(plot.save_figure(fig, tmp_path / "heat"))


def test_speed_heatmap_non_uniform_times(run):
    _, state = run
    t = state.t**1.5
    fig = plot.speed_heatmap(t, state.speed)
    assert any(isinstance(c, QuadMesh) for c in fig.axes[0].collections)


def test_speed_ratio_figure(run, tmp_path):
    _, state = run
    ratio = state.speed / state.speed[:, :1]
    i, k = np.unravel_index(np.argmax(ratio), ratio.shape)
    fig = plot.speed_ratio_figure(state.t, ratio, state.t[i], ratio[i, k], int(k), phases={"arc 1": 5.0, "arc 2": 9.0})
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time (s)" and "(–)" in ax.get_ylabel()
    texts = " ".join(t.get_text() for t in ax.texts)
    assert f"handle {k}" in texts and "arc 2" in texts
    _check_saved(plot.save_figure(fig, tmp_path / "ratio"))
    # The maximum over handles may be given directly.
    fig = plot.speed_ratio_figure(state.t, ratio.max(axis=1), state.t[i], ratio[i, k], int(k))
    assert len(fig.axes[0].lines) >= 2


def test_pitch_margin_figure(tmp_path):
    pitch = np.linspace(0.55, 0.40, 16)  # any order
    margin = 4.0 * (pitch - 0.450337)
    fig = plot.pitch_margin_figure(pitch, margin, 0.450337)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "pitch (m)" and ax.get_ylabel() == "clearance margin (m)"
    assert any("0.450337 m" in s.get_text() for s in ax.get_legend().get_texts())
    _check_saved(plot.save_figure(fig, tmp_path / "pitch"))


def test_ga_figures(tmp_path):
    g = np.arange(30)
    fig = plot.ga_history_figure(14.0 + 4.0 * np.exp(-g / 6), 16.0 + 4.0 * np.exp(-g / 9))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "generation" and "(m)" in ax.get_ylabel()
    _check_saved(plot.save_figure(fig, tmp_path / "ga_history"))

    geo = _s_curve_geometry()
    base = np.concatenate([geo["arc1_xy"], geo["arc2_xy"]])
    bump = np.sin(np.linspace(0.0, np.pi, len(base)))[:, None] * np.array([0.3, 0.0])
    curves = [base + (3 - j) * bump for j in range(4)]
    fig = plot.ga_curves_figure(curves, [1, 5, 10, 30], 4.5, in_spiral_xy=geo["in_spiral_xy"])
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x (m)"
    legend = [s.get_text() for s in ax.get_legend().get_texts()]
    assert legend[-4:] == ["generation 1", "generation 5", "generation 10", "generation 30"]
    _check_saved(plot.save_figure(fig, tmp_path / "ga_curves"))
    with pytest.raises(InputError, match="generations"):
        plot.ga_curves_figure(curves, [1, 2], 4.5)


def test_figures_draw_into_given_axes(run):
    _, state = run
    fig = Figure()
    ax1, ax2 = fig.subplots(1, 2)
    assert plot.pitch_margin_figure([0.4, 0.5], [-1.0, 1.0], 0.45, ax=ax1) is fig
    assert plot.speed_heatmap(state.t, state.speed, ax=ax2) is fig
    assert ax1.get_xlabel() == "pitch (m)"


def test_save_figure_formats_and_names(tmp_path):
    fig = plot.ga_history_figure([3.0, 2.0], [4.0, 3.0])
    out = plot.save_figure(fig, tmp_path / "sub" / "fig.v2", formats=("svg",))
    assert out == [tmp_path / "sub" / "fig.v2.svg"]
    with pytest.raises(InputError, match="formats"):
        plot.save_figure(fig, tmp_path / "x", formats=("bmp",))
    # Reproducible SVG: no date, fixed ids.
    again = plot.save_figure(fig, tmp_path / "again", formats=("svg",))
    assert out[0].read_bytes() == again[0].read_bytes()


def test_png_resolution(tmp_path):
    fig = plot.pitch_margin_figure([0.4, 0.5], [-1.0, 1.0], 0.45)
    (png,) = plot.save_figure(fig, tmp_path / "p", formats=("png",))
    with Image.open(png) as im:
        w, h = im.size
    fw, fh = fig.get_size_inches()
    assert (w, h) == (round(fw * plot.FIGURE_DPI), round(fh * plot.FIGURE_DPI))


def test_import_leaves_pyplot_alone():
    code = "import sys, coilpath.plot; assert 'matplotlib.pyplot' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


# --------------------------------------------------------------------------- animation


def test_animation_gif_frames_and_size(run, formation, path_xy, tmp_path):
    _, state = run
    calls = []
    out = plot.write_animation(
        tmp_path / "anim",
        state.xy[:6],
        state.speed[:6],
        state.t[:6],
        formation,
        path_xy=path_xy,
        turn_radius=2.0,
        formats=("gif",),
        progress=lambda i, n: calls.append((i, n)),
    )
    assert out == [tmp_path / "anim.gif"]
    size = out[0].stat().st_size
    assert 0 < size < 500_000
    with Image.open(out[0]) as im:
        assert im.format == "GIF"
        assert im.n_frames == 6
        assert im.size == (400, 400)
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(5)
        last = np.asarray(im.convert("RGB"))
    assert not np.array_equal(first, last)  # the bodies moved
    assert len(calls) == 6


def test_animation_subsamples_and_skips_mp4_without_ffmpeg(run, formation, tmp_path, monkeypatch):
    _, state = run
    monkeypatch.setattr(plot.writers, "is_available", lambda name: False)
    out = plot.write_animation(
        tmp_path / "a", state.xy, state.speed, state.t, formation, max_frames=4, size=3.0, dpi=50
    )
    assert out == [tmp_path / "a.gif"]  # mp4 silently skipped
    with Image.open(out[0]) as im:
        assert im.n_frames == 4 and im.size == (150, 150)
    assert plot.write_animation(tmp_path / "b", state.xy, state.speed, state.t, formation, formats=("mp4",)) == []
    assert not (tmp_path / "b.mp4").exists()


def test_animation_rejects_bad_input(run, formation, tmp_path):
    _, state = run
    with pytest.raises(InputError, match="formats"):
        plot.write_animation(tmp_path / "a", state.xy, state.speed, state.t, formation, formats=("avi",))
    with pytest.raises(InputError, match="frames_speed"):
        plot.write_animation(tmp_path / "a", state.xy, state.speed[:3], state.t, formation)
    assert not list(tmp_path.iterdir())
