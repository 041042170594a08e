"""Tests for coilpath.plot.studies: every study figure, drawn from plain arrays (no kinematics here)."""

import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from PIL import Image

from coilpath import plot
from coilpath.errors import CoilpathError, InputError
from coilpath.plot.studies import axis_label
from coilpath.sweep import SweepResult

# Handle speeds of 6 handles over 21 s: a bump travelling down the chain.
T = np.arange(0.0, 21.0, 1.0)
SPEED = 1.0 + 0.3 * np.exp(-(((T[:, None] - 8.0 - 1.5 * np.arange(6)) / 2.0) ** 2))


def _renders(fig, stem) -> None:
    """The figure renders into a PNG of a sensible size (save_figure's formats are tested in test_plot_base)."""
    (png,) = plot.save_figure(fig, stem, ("png",))
    with Image.open(png) as im:
        assert im.format == "PNG" and min(im.size) > 300


def _s_curve_geometry():
    """The paper's S-curve for pitch 1.7 m, R = 4.5 m, k = 2, built from its formulas."""
    R, k, b = 4.5, 2.0, 1.7 / (2 * np.pi)
    th = R / b
    P = b * th * np.array([np.cos(th), np.sin(th)])
    d = -b * np.array([np.cos(th) - th * np.sin(th), np.sin(th) + th * np.cos(th)])  # travel: θ decreasing
    T_ = d / np.hypot(*d)
    N = np.array([-T_[1], T_[0]])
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


def test_turnaround_figure(tmp_path):
    geo = _s_curve_geometry()
    # The published reference geometry (guards the fixture itself).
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
    _renders(fig, tmp_path / "turn")


def test_turnaround_figure_reports_missing_keys():
    geo = _s_curve_geometry()
    del geo["join"]
    with pytest.raises(InputError, match="join"):
        plot.turnaround_figure(geo)


def test_clearance_figure_with_inset(tmp_path):
    t = np.linspace(0.0, 20.0, 81)
    c = 0.2 - 0.25 * (t / 20.0) ** 3
    rect_a = np.array([[1.0, 0.15], [-1.0, 0.15], [-1.0, -0.15], [1.0, -0.15]])
    inset = {"rect_a": rect_a, "rect_b": rect_a + np.array([0.5, 0.25]), "labels": ("body 0", "body 8")}
    fig = plot.clearance_figure(t, c, 18.6, inset)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time (s)" and ax.get_ylabel() == "clearance (m)"
    assert any("first contact t = 18.600 s" in s.get_text() for s in ax.get_legend().get_texts())
    (inset_ax,) = ax.child_axes
    assert len(inset_ax.patches) == 2
    assert [s.get_text() for s in inset_ax.get_legend().get_texts()] == ["body 0", "body 8"]
    assert inset_ax.get_xlabel() == "x (m)"
    _renders(fig, tmp_path / "clearance")
    # Without contact or inset it still draws.
    fig = plot.clearance_figure(t, c + 1.0, None, None)
    assert not fig.axes[0].child_axes


def test_clearance_figure_says_where_the_curve_is_capped():
    t = np.linspace(0.0, 20.0, 81)
    c = np.minimum(0.1, 0.3 - 0.35 * (t / 20.0) ** 2)  # flat at the horizon until t = 15.1 s
    legend = [s.get_text() for s in plot.clearance_figure(t, c, horizon=0.1).axes[0].get_legend().get_texts()]
    n_capped = int(np.sum(c >= 0.1))
    assert f"clearance capped at 0.1 m ({n_capped} samples): at least this" in legend and n_capped == 61
    # Nothing reaches the horizon: nothing is said.
    legend = [s.get_text() for s in plot.clearance_figure(t, c - 0.2, horizon=0.1).axes[0].get_legend().get_texts()]
    assert not any("capped" in s for s in legend)


def test_speed_heatmap_extent_and_units(tmp_path):
    fig = plot.speed_heatmap(T, SPEED)
    ax = fig.axes[0]
    (im,) = [a for a in ax.get_children() if isinstance(a, AxesImage)]
    assert im.get_extent() == pytest.approx([-0.5, 20.5, -0.5, 5.5])
    np.testing.assert_array_equal(im.get_array(), SPEED.T)
    assert ax.get_xlabel() == "time (s)"
    assert fig.axes[1].get_ylabel() == "speed (m/s)"
    _renders(fig, tmp_path / "heat")


def test_speed_heatmap_non_uniform_times():
    fig = plot.speed_heatmap(T**1.5, SPEED)
    assert any(isinstance(c, QuadMesh) for c in fig.axes[0].collections)


def test_speed_ratio_figure(tmp_path):
    ratio = SPEED / SPEED[:, :1]
    i, k = np.unravel_index(np.argmax(ratio), ratio.shape)
    fig = plot.speed_ratio_figure(T, ratio, T[i], ratio[i, k], int(k), phases={"arc 1": 5.0, "arc 2": 9.0})
    ax = fig.axes[0]
    assert ax.get_xlabel() == "time (s)" and "(–)" in ax.get_ylabel()
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"peak {ratio[i, k]:.6f} at t = {T[i]:.2f} s, handle {k}" in legend and f"handle {k}" in legend
    # Phase names above the axes, the legend beside them: no label on the data.
    assert [t.get_text() for t in ax.texts] == ["arc 1", "arc 2"] and all(t.get_position()[1] > 1 for t in ax.texts)
    _renders(fig, tmp_path / "ratio")
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    # No curve clipped: the handle curve dips below the maximum's range, and stays inside the axes.
    dip = ratio.copy()
    dip[3, k] = 0.8
    lo, hi = plot.speed_ratio_figure(T, dip, T[i], ratio[i, k], int(k)).axes[0].get_ylim()
    assert lo < 0.8 and hi > ratio[i, k]
    # The maximum over handles may be given directly.
    fig = plot.speed_ratio_figure(T, ratio.max(axis=1), T[i], ratio[i, k], int(k))
    assert len(fig.axes[0].lines) >= 2


def test_pitch_margin_figure(tmp_path):
    pitch = np.linspace(0.55, 0.40, 16)  # any order
    margin = 4.0 * (pitch - 0.450337)
    fig = plot.pitch_margin_figure(pitch, margin, 0.450337)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "pitch (m)" and ax.get_ylabel() == "clearance margin (m)"
    assert any("0.450337 m" in s.get_text() for s in ax.get_legend().get_texts())
    _renders(fig, tmp_path / "pitch")
    # Capped margins and the search's steps are said.
    capped = np.minimum(margin, 0.05)
    fig = plot.pitch_margin_figure(pitch, capped, 0.450337, horizon=0.05, probes=([0.45, 0.4503], [-1e-4, 1e-5]))
    legend = [s.get_text() for s in fig.axes[0].get_legend().get_texts()]
    assert "margin capped at 0.05 m (9 samples): at least this" in legend and "search steps (2)" in legend  # 0.47–0.55
    assert fig.axes[0].get_title() == "Minimum-pitch search: 16 scan pitches"


def test_ga_figures(tmp_path):
    g = np.arange(30)
    fig = plot.ga_history_figure(14.0 + 4.0 * np.exp(-g / 6), 16.0 + 4.0 * np.exp(-g / 9))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "generation" and "(m)" in ax.get_ylabel()
    _renders(fig, tmp_path / "ga_history")
    for n in (3, 7, 30):  # whole generations only, however few
        ticks = plot.ga_history_figure(np.ones(n), np.ones(n)).axes[0].get_xticks()
        assert len(ticks) >= 2 and np.array_equal(ticks, np.round(ticks)), n

    geo = _s_curve_geometry()
    base = np.concatenate([geo["arc1_xy"], geo["arc2_xy"]])
    bump = np.sin(np.linspace(0.0, np.pi, len(base)))[:, None] * np.array([0.3, 0.0])
    curves = [base + (3 - j) * bump for j in range(4)]
    fig = plot.ga_curves_figure(curves, [1, 5, 10, 30], 4.5, in_spiral_xy=geo["in_spiral_xy"])
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x (m)"
    legend = [s.get_text() for s in ax.get_legend().get_texts()]
    assert legend[-4:] == ["generation 1", "generation 5", "generation 10", "generation 30"]
    _renders(fig, tmp_path / "ga_curves")
    with pytest.raises(InputError, match="generations"):
        plot.ga_curves_figure(curves, [1, 2], 4.5)


def test_figures_draw_into_given_axes():
    fig = Figure()
    ax1, ax2 = fig.subplots(1, 2)
    assert plot.pitch_margin_figure([0.4, 0.5], [-1.0, 1.0], 0.45, ax=ax1) is fig
    assert plot.speed_heatmap(T, SPEED, ax=ax2) is fig
    assert ax1.get_xlabel() == "pitch (m)"


# --------------------------------------------------------------------------- sweep heat map


def _table() -> SweepResult:
    """A 3 × 2 sweep table by hand: one point failed (no value), and a third parameter."""
    columns = ("turn.pitch", "turn.radius", "limits.speed_limit", "max_speed.speed_mps", "error")
    rows = []
    for p in (1.5, 1.7, 1.9):
        for r in (4.5, 5.0):
            for lim in (2.0, 3.0):
                v = float("nan") if (p, r) == (1.5, 4.5) else lim * (p + r) / 10.0
                rows.append((p, r, lim, v, "max_speed: no" if v != v else ""))
    axes = {"turn.pitch": (1.5, 1.7, 1.9), "turn.radius": (4.5, 5.0), "limits.speed_limit": (2.0, 3.0)}
    return SweepResult(
        columns, tuple(rows), tuple(axes), axes, ("max_speed",), ("turn.pitch", "turn.radius", columns[3]), "t"
    )


def test_sweep_heatmap_figure(tmp_path):
    table = _table()
    fig = plot.sweep_heatmap_figure(table)
    ax, cax = fig.axes
    assert ax.get_xlabel() == "pitch of the turnaround spirals (m)" and ax.get_ylabel() == "turning radius R (m)"
    assert cax.get_ylabel() == "maximum lead speed (m/s)"
    title = ["t: maximum lead speed", "speed limit (m/s) = 2", "grey: no value (1 point)"]
    assert ax.get_title().splitlines() == title
    (mesh,) = ax.collections
    z = mesh.get_array()
    assert z.shape == (2, 3) and int(np.ma.count_masked(z)) == 1 and np.ma.is_masked(z[0, 0])
    np.testing.assert_array_equal(z.filled(np.nan), table.value_grid().z)  # drawn: exactly the table's grid
    assert list(ax.get_xticks()) == [1.5, 1.7, 1.9] and list(ax.get_yticks()) == [4.5, 5.0]
    # Cells centred on the grid values: edges half-way between them.
    np.testing.assert_allclose(mesh.get_coordinates()[0, :, 0], [1.4, 1.6, 1.8, 2.0])
    np.testing.assert_allclose(mesh.get_coordinates()[:, 0, 1], [4.25, 4.75, 5.25])
    _renders(fig, tmp_path / "sweep_heatmap")

    other = plot.sweep_heatmap_figure(table, at={"limits.speed_limit": 3.0}, title="limit 3")
    assert other.axes[0].get_title().splitlines()[:2] == ["limit 3", "speed limit (m/s) = 3"]
    np.testing.assert_allclose(other.axes[0].collections[0].get_array()[1, 2], 3.0 * (1.9 + 5.0) / 10.0)
    with pytest.raises(InputError, match="heatmap x"):
        plot.sweep_heatmap_figure(table, x="turn.arc_ratio")
    with pytest.raises(CoilpathError, match="not a result"):
        plot.sweep_heatmap_figure(table, value="turn.pitch")


def test_sweep_heatmap_figure_of_one_value_and_no_values():
    one = SweepResult(
        ("a", "b", "r.v_m", "error"), ((1.0, 2.0, 5.0, ""),), ("a", "b"), {"a": (1.0,), "b": (2.0,)}, ("r",)
    )
    fig = plot.sweep_heatmap_figure(one, "a", "b", "r.v_m")
    mesh = fig.axes[0].collections[0]
    np.testing.assert_allclose(mesh.get_coordinates()[0, :, 0], [0.5, 1.5])  # one cell, a unit wide
    assert mesh.norm.vmin == 4.5 and mesh.norm.vmax == 5.5  # one value: a unit-wide colour scale
    none = SweepResult(
        ("a", "b", "r.v_m", "error"), ((1.0, 2.0, float("nan"), "r: failed"),), ("a", "b"), one.axes, ("r",)
    )
    fig = plot.sweep_heatmap_figure(none, "a", "b", "r.v_m")
    assert "grey: no value (1 point)" in fig.axes[0].get_title()


def test_axis_labels_are_names_with_units():
    assert axis_label("path.start_turns") == "start of the lead (turns)"
    assert axis_label("first_contact.time_s") == "first-contact time (s)"
    assert axis_label("turnaround.sweeps_rad.1") == "turnaround: sweeps 2 (rad)"
    assert axis_label("max_speed.peak_ratio") == "peak speed ratio (–)"
    assert axis_label("first_contact.bodies.0") == "first contact: bodies 1"
    assert axis_label("r.v_m") == "r: v (m)"
    # Every scenario field a sweep can vary has a name and a unit (no raw field path on an axis).
    from coilpath.plot.studies import _FIELD_NAMES, _FIELD_UNITS

    assert set(_FIELD_UNITS) <= set(_FIELD_NAMES)
