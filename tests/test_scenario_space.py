"""The [space] table (coilpath.scenario.space): parsed into the kernel's Space, problems located at the vertex."""

import numpy as np
import pytest

from coilpath.collision import Space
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
