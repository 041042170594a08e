"""Tests of coilpath.studies.trajectory: the published reference positions and speeds, the default grid,
the window on the spiral, bad input, the mirror image, the spiral path with room for the formation."""

import numpy as np
import pytest

from coilpath.errors import CoilpathError, InputError, PlacementError
from coilpath.formation import bench_dragon
from coilpath.kinematics import place_chain, simulate
from coilpath.paths import inward_spiral
from coilpath.studies import trajectory
from coilpath.studies.trajectory import default_spiral_path

# The published answers of the contest problem this scenario shares (docs/validation.md, "Reference numbers").
LEAD_REF = {
    0: (8.800000, 0.000000),
    60: (5.799209, -5.771092),
    120: (-4.084887, -6.304479),
    180: (-2.963609, 6.094780),
    240: (2.594494, -5.356743),
    300: (4.420274, 2.320429),
}


@pytest.fixture(scope="module")
def default_run():
    return trajectory()


def test_head_positions_match_reference(default_run):
    xy = default_run.state.xy
    for t, ref in LEAD_REF.items():
        np.testing.assert_array_equal(np.round(xy[t, 0], 6) + 0.0, ref)


def test_handle1_speeds_match_reference(default_run):
    v = default_run.state.speed
    assert round(v[0, 1], 6) == 0.999971
    assert round(v[300, 1], 6) == 0.999709
    assert v.shape == (301, 224)
    np.testing.assert_allclose(v[:, 0], 1.0)


def test_default_grid_and_shapes(default_run):
    st_ = default_run.state
    np.testing.assert_array_equal(st_.t, np.arange(301.0))
    assert st_.xy.shape == (301, 224, 2)
    assert default_run.summary() == {"t_start_s": 0.0, "t_end_s": 300.0, "dt_s": 1.0, "handles": 224}


def test_lead_past_the_centre_names_the_time():
    with pytest.raises(CoilpathError, match="t_end"):
        trajectory(t_end=1000.0)
    f = bench_dragon()
    path = inward_spiral(0.55, 32 * np.pi, f.total_link_length)
    with pytest.raises(PlacementError, match=r"t = 1000 s"):
        simulate(path, f, [0.0, 1000.0])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"pitch": 0.0}, "pitch"),
        ({"pitch": -0.5}, "pitch"),
        ({"pitch": float("inf")}, "pitch"),
        ({"lead_speed": 0.0}, "lead_speed"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -1.0}, "dt"),
        ({"theta_lead": 0.0}, "theta_lead"),
        ({"theta_lead": float("nan")}, "theta_lead"),
    ],
)
def test_trajectory_bad_input(kwargs, field):
    with pytest.raises(InputError) as e:
        trajectory(**kwargs)
    assert e.value.field == field
    assert "allowed" in str(e.value)


def test_counter_clockwise_is_the_mirror_image():
    a = trajectory(t_end=20.0).state
    b = trajectory(t_end=20.0, clockwise=False).state
    np.testing.assert_array_equal(b.xy[..., 0], a.xy[..., 0])
    np.testing.assert_array_equal(b.xy[..., 1], -a.xy[..., 1])
    np.testing.assert_array_equal(b.speed, a.speed)


@pytest.mark.parametrize(("pitch", "theta_lead"), [(0.55, 32 * np.pi), (0.3, 4.0), (2.0, 60.0)])
def test_default_spiral_path_has_room_for_the_formation_behind_the_lead(pitch, theta_lead):
    f = bench_dragon()
    path = default_spiral_path(f, pitch, theta_lead)
    b = pitch / (2 * np.pi)
    r = b * theta_lead  # the lead starts at spiral angle theta_lead: the point bθ(cos θ, sin θ)
    np.testing.assert_allclose(path.point([0.0])[0], [r * np.cos(theta_lead), r * np.sin(theta_lead)], atol=1e-9)
    st = place_chain(path, f, [0.0])  # the whole chain fits behind the lead at its start
    assert path.s_min < st.s[0, -1] < st.s[0, 0] == 0.0
    # ... and no more than the bound of its construction: no link needs more than πL/2 of arc (plus 1 m of slack).
    assert -path.s_min <= np.pi / 2 * f.total_link_length + 1.0 + 1e-9
