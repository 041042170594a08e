"""The [space] table (coilpath.scenario.space): parsed into the kernel's Space, problems located at the vertex."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.collision import Space, body_space_clearance
from coilpath.scenario import Scenario, ScenarioError, parse_scenario
from coilpath.scenario.space import SpaceSpec


def _scenario(space: str):
    return parse_scenario("[space]\n" + space, "s.toml")


def test_no_space_by_default():
    assert Scenario().space is None


def test_the_table_builds_the_kernels_space():
    sc = _scenario("boundary = [[0, 0], [0, 4], [4, 4], [4, 0], [0, 0]]\nobstacles = [[[1, 1], [2, 1], [1, 2]]]")
    sp = sc.space.build()
    assert isinstance(sp, Space) and sp.circle is None and sc.space.motion == "auto"
    np.testing.assert_array_equal(sp.boundary, [[4, 0], [4, 4], [0, 4], [0, 0]])  # counter-clockwise, open
    assert len(sp.obstacles) == 1
    assert SpaceSpec(circle=4.5).build().has_boundary


@pytest.mark.parametrize(
    ("space", "where"),
    [
        ("obstacles = [[[0, 0], [1, 0], [1, 0], [0, 1]]]", "space.obstacles[0][2]"),
        ("obstacles = [[[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 1], [1, 0], [0, 1]]]", "space.obstacles[1][0]"),
        ('boundary = [[0, 0], [1, "a"], [1, 1]]', "space.boundary[1][1]"),
        ("boundary = [[0, 0], [1, 0], [1, 1]]\ncircle = 3", "space.circle"),
        ("circle = -1", "space.circle"),
        ("boundary = [[0, 0], [1, 0]]", "space.boundary"),
        ('motion = "spiral"', "space.motion"),
        ("obstacles = [" + ", ".join(["[[0, 0], [1, 0], [0, 1]]"] * 1001) + "]", "space.obstacles"),
    ],
)
def test_problems_name_the_vertex(space, where):
    with pytest.raises(ScenarioError) as e:
        _scenario(space)
    assert len(e.value.problems) == 1
    assert e.value.problems[0].startswith(f"s.toml: {where}: ")


COORD = st.one_of(st.floats(-20, 20), st.sampled_from([0.0, -1e7, 1e7, 2e7, -1e308, 1e308, float("nan"), float("inf")]))
POLYGON = st.lists(st.lists(COORD, min_size=1, max_size=3), min_size=0, max_size=8)


def _toml(v) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return {float("inf"): "inf", float("-inf"): "-inf"}.get(v, "nan" if v != v else repr(float(v)))


@settings(max_examples=60, deadline=None)
@given(st.one_of(st.none(), POLYGON), st.lists(POLYGON, max_size=3), st.one_of(st.none(), COORD))
def test_any_space_table_is_a_space_or_one_line_problems(boundary, obstacles, circle):
    """Random tables: every problem is one line naming a space field; what validates gives finite clearances."""
    lines = [f"obstacles = {_toml(obstacles)}"]
    lines += [] if boundary is None else [f"boundary = {_toml(boundary)}"]
    lines += [] if circle is None else [f"circle = {_toml(circle)}"]
    try:
        sc = _scenario("\n".join(lines))
    except ScenarioError as e:
        assert e.problems and all(p.startswith("s.toml: space.") and "\n" not in p for p in e.problems)
        return
    sp = sc.space.build()
    rect = np.array([[1.0, 0.5], [-1.0, 0.5], [-1.0, -0.5], [1.0, -0.5]])
    b, o = body_space_clearance(rect, sp)
    assert (b is None or np.isfinite(b)) and np.isfinite(o).all()
