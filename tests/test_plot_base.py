"""Tests for coilpath.plot.base and the package: saving, the shared helpers, no pyplot, figures from results only."""

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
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


def test_a_png_is_the_picture_matplotlib_and_pillow_write_pixel_for_pixel(tmp_path):
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plot.speed_heatmap(np.linspace(0.0, 9.0, 10), np.linspace(0.5, 1.5, 40).reshape(10, 4), title="É — speeds")
    (ours,) = plot.save_figure(fig, tmp_path / "ours", formats=("png",))
    FigureCanvasAgg(fig)  # matplotlib's own canvas: the picture encoded by Pillow
    fig.savefig(theirs := tmp_path / "theirs.png", dpi=plot.FIGURE_DPI, metadata={"Author": "Ä"})
    base.new_figure((1.0, 1.0)).savefig(buf := io.BytesIO(), format="png", metadata={"Author": "Ä"})  # a file object
    with Image.open(ours) as a, Image.open(theirs) as b, Image.open(buf) as c:
        assert a.mode == b.mode == "RGBA" and a.size == b.size and a.info["dpi"] == b.info["dpi"]
        assert np.array_equal(np.asarray(a), np.asarray(b)) and a.info["Software"] == b.info["Software"]
        assert c.info["Author"] == "Ä" and c.size == (100, 100)
        assert ours.read_bytes() == base.png_bytes(np.asarray(b), plot.FIGURE_DPI)  # written by png_bytes


@settings(max_examples=40, deadline=None)
@given(
    h=st.integers(1, 9),
    w=st.integers(1, 9),
    seed=st.integers(0, 2**32 - 1),
    dpi=st.floats(1.0, 1200.0),
    level=st.integers(0, 9),
    text=st.text(max_size=12),
)
def test_png_bytes_decode_to_their_picture(h, w, seed, dpi, level, text):
    import io

    px = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    with Image.open(io.BytesIO(base.png_bytes(px, dpi, {"Comment": text, "Gone": None}, level))) as im:
        assert im.mode == "RGBA" and np.array_equal(np.asarray(im), px)
        assert im.info.get("Comment", "") == text and "Gone" not in im.info
        assert abs(im.info["dpi"][0] - dpi) <= 0.0254 / 2 + 1e-9  # dots per metre, rounded


def test_png_bytes_refuses_what_is_not_an_rgba_picture():
    for bad in (np.zeros((2, 2, 3), np.uint8), np.zeros((2, 2, 4)), np.zeros((0, 2, 4), np.uint8)):
        with pytest.raises(InputError, match="rgba"):
            base.png_bytes(bad)


def test_import_leaves_pyplot_alone_and_loads_no_physics():
    code = (
        "import sys, coilpath.plot\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "loaded = {m.split('.')[1] for m in sys.modules if m.startswith('coilpath.')}\n"
        "assert not loaded & {'kinematics', 'paths', 'turn', 'studies', 'collision', 'sweep'}, loaded\n"
    )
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


SMALL_RUN = """
name = "small-figures"
[formation]
bodies = [
    { count = 1, length = 3.41, width = 0.30, hole = 0.275 },
    { count = 40, length = 2.20, width = 0.30, hole = 0.275 },
]
[studies.trajectory]
t_end = 20.0
[studies.min_pitch]
pitch_lo = 0.44
pitch_hi = 0.46
[outputs]
workbooks = "never"
csv = false
figure_formats = ["png"]
animation = true
"""


def read_mp4(path):
    """Every frame of an MP4, ``(F, height, width, 3)`` uint8, as imageio reads it (its ffmpeg plugin)."""
    import gc

    import imageio.v3 as iio

    frames = iio.imread(path, plugin="FFMPEG", index=None)
    gc.collect()  # imageio's reader leaves a pipe to ffmpeg to the collector: close it inside this test
    return frames


VIDEOS = ("coil_in", "approach", "min_pitch_coil_in", "turn", "speeds")


# imageio's ffmpeg reader (imageio 2.38) leaves its pipes to an exited ffmpeg unclosed: not ours to fix.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_run_draws_its_figures_and_videos_from_the_results_only(tmp_path, monkeypatch):
    """Once the figures step starts nothing is placed, simulated or evaluated on a path: results carry the data.

    The five videos are MP4s (imageio-ffmpeg's own ffmpeg) that imageio reads back with the frames chosen.
    """
    from coilpath import figures, kinematics, studies, turn
    from coilpath.paths import CompositePath
    from coilpath.runner import run_scenario
    from coilpath.scenario import parse_scenario

    armed, calls = [False], []

    def guard(name, real):
        def guarded(*args, **kwargs):
            if armed[0]:
                calls.append(name)
                raise AssertionError(f"{name} called while drawing")  # also from the figure process: its error
            return real(*args, **kwargs)

        return guarded

    for owner, name in (
        (kinematics, "place_chain"),
        (kinematics, "simulate"),
        (studies, "turn_motion"),
        (turn, "turnaround_path"),
        (turn, "turn_polylines"),
        (CompositePath, "point"),
    ):
        monkeypatch.setattr(owner, name, guard(name, getattr(owner, name)))
    monkeypatch.setattr(figures, "VIDEO_FRAMES", 7)  # the drawing is tested in test_plot_video: keep it short
    real_draw = figures.FigureDrawer._draw_each

    def draw_each(self, done):  # the figures, in the figure process (armed there from its start) and here
        armed[0] = True
        return real_draw(self, done)

    monkeypatch.setattr(figures.FigureDrawer, "_draw_each", draw_each)

    def step(stage):
        if stage == "figures":  # the stages after it only draw (the videos' motions are a study stage before it)
            armed[0] = True

    try:
        report = run_scenario(parse_scenario(SMALL_RUN), tmp_path / "out", step=step)
        assert armed[0] and calls == []
    finally:  # a module first imported here keeps the guarded functions: harmless once disarmed
        armed[0] = False
    assert {f for f in report.files if f.startswith("videos/")} == {f"videos/{v}.mp4" for v in VIDEOS}
    for v in VIDEOS:
        frames = read_mp4(tmp_path / "out" / "videos" / f"{v}.mp4")
        assert frames.shape[0] == 7 and frames.shape[-1] == 3, v
        assert not np.array_equal(frames[0], frames[-1]), v  # the formation moved
    figures_written = {f for f in report.files if f.startswith("figures/")}
    studies_ = ("formation", "speed_heatmap", "clearance", "pitch_margin", "turnaround", "speed_ratio")
    paper = ("fig2_velocities", "fig4_pointsets", "fig5_turning_space", "fig7_turn_situations", "fig9_first_contact")
    assert {f"figures/{n}.png" for n in studies_} | {f"figures/paper_{n}.png" for n in paper} <= figures_written


def test_the_layout_is_computed_once_for_all_formats_and_the_figure_left_as_it_was(tmp_path, monkeypatch):
    fig = plot.base.new_figure((3.0, 2.0))
    ax = fig.add_subplot()
    ax.set_xlabel("x (m)")
    engine = fig.get_layout_engine()
    calls = []
    real = type(engine).execute
    monkeypatch.setattr(type(engine), "execute", lambda self, f: calls.append(1) or real(self, f))
    plot.save_figure(fig, tmp_path / "fig", formats=("png", "svg", "pdf"))
    assert len(calls) == 1  # on the PNG; the SVG and PDF keep its positions
    assert fig.get_layout_engine() is engine  # the caller's figure keeps its constrained layout
    plot.save_figure(fig, tmp_path / "again", formats=("png",))
    assert len(calls) == 2
