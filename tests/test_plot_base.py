"""Tests for coilpath.plot.base and the package: saving figures, the shared helpers, no pyplot state."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image

from coilpath import plot
from coilpath.errors import InputError
from coilpath.plot import base


def _figure() -> Figure:
    fig = base.new_figure((6.0, 4.0))
    fig.add_subplot().plot([0.0, 1.0], [1.0, 0.0])
    return fig


def test_save_figure_writes_png_and_svg_by_default(tmp_path):
    paths = plot.save_figure(_figure(), tmp_path / "fig")
    assert paths == [tmp_path / "fig.png", tmp_path / "fig.svg"]
    for p in paths:
        assert p.is_file() and p.stat().st_size > 0
    with Image.open(paths[0]) as im:
        im.verify()
    with Image.open(paths[0]) as im:
        assert im.format == "PNG" and im.size == (6 * plot.FIGURE_DPI, 4 * plot.FIGURE_DPI)
    assert ET.parse(paths[1]).getroot().tag.endswith("svg")


def test_save_figure_formats_and_names(tmp_path):
    fig = _figure()
    out = plot.save_figure(fig, tmp_path / "sub" / "fig.v2", formats=("svg",))
    assert out == [tmp_path / "sub" / "fig.v2.svg"]
    with pytest.raises(InputError, match="formats"):
        plot.save_figure(fig, tmp_path / "x", formats=("bmp",))
    assert not (tmp_path / "x.bmp").exists()
    # Reproducible SVG and PDF: no date, fixed ids.
    again = plot.save_figure(fig, tmp_path / "again", formats=("svg",))
    assert out[0].read_bytes() == again[0].read_bytes()
    a, b = (plot.save_figure(fig, tmp_path / name, formats=("pdf",))[0] for name in ("p1", "p2"))
    assert a.read_bytes() == b.read_bytes()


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


def test_single_axes_draws_into_a_given_axes():
    fig = Figure()
    ax = fig.add_subplot()
    assert base.single_axes(ax, (1.0, 1.0)) == (fig, ax)
    new, new_ax = base.single_axes(None, (3.0, 2.0))
    assert new is not fig and new_ax.get_figure() is new and new.get_size_inches().tolist() == [3.0, 2.0]


def test_as_array_names_the_field_and_shape():
    np.testing.assert_array_equal(base.as_array("c", [[1, 2], [3, 4]], (2, 2)), [[1.0, 2.0], [3.0, 4.0]])
    with pytest.raises(InputError, match=r"centres.*\(2, 2\)"):
        base.as_array("centres", np.zeros((3, 2)), (2, 2))
    assert base.polyline("path_xy", None) is None
    with pytest.raises(InputError, match="path_xy"):
        base.polyline("path_xy", np.zeros((4, 3)))


def test_speed_norm_and_bounds():
    norm = base.speed_norm(np.array([2.0, 2.0]), None, None)  # all equal: widened a little, not zero width
    assert norm.vmin < 2.0 < norm.vmax and norm.vmax - norm.vmin == pytest.approx(0.02)
    norm = base.speed_norm(np.array([np.nan]), None, None)
    assert (norm.vmin, norm.vmax) == (0.0, 1.0)
    given = base.speed_norm(np.array([1.0, 3.0]), 0.5, 4.0)  # given limits win over the data's
    assert (given.vmin, given.vmax) == (0.5, 4.0)
    x0, x1, y0, y1 = base.bounds(np.array([[0.0, np.nan], [1.0, 1.0], [3.0, 2.0]]), base.circle_points(4.0), pad=0.0)
    assert (x0, x1, y0, y1) == pytest.approx((-4.0, 4.0, -4.0, 4.0))
    assert base.circle_points(None) is None
    assert base.fmt_number(13.6212449) == "13.6212" and base.fmt_number(2.0) == "2"
