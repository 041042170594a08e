"""Tests for coilpath.formation."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Body, Formation, bench_dragon, handle_labels


def test_bench_dragon_preset():
    f = bench_dragon()
    assert f.n_bodies == 223
    assert f.n_handles == 224
    np.testing.assert_allclose(f.links[:3], [2.86, 1.65, 1.65])
    assert np.all(f.links[1:] == f.links[1])
    np.testing.assert_allclose(f.widths, 0.30)
    np.testing.assert_allclose(f.holes, 0.275)
    assert f.lengths[0] == 3.41
    assert f.total_link_length == pytest.approx(2.86 + 222 * 1.65)


def test_contest_labels():
    labels = bench_dragon().labels()
    assert len(labels) == 224
    assert labels[:3] == ["龙头", "第1节龙身", "第2节龙身"]
    assert labels[221] == "第221节龙身"
    assert labels[-2:] == ["龙尾", "龙尾（后）"]
    assert handle_labels(3, "en") == ["head", "body 1", "tail", "tail (rear)"]
    assert handle_labels(1) == ["龙头", "龙尾（后）"]


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((0.0, 0.3, 0.0), "body.length"),
        ((-2.0, 0.3, 0.0), "body.length"),
        ((2.0, 0.0, 0.1), "body.width"),
        ((2.0, 0.3, 1.0), "body.hole"),
        ((2.0, 0.3, 1.5), "body.hole"),
        ((2.0, 0.3, -0.1), "body.hole"),
        ((float("nan"), 0.3, 0.1), "body.length"),
    ],
)
def test_bad_bodies_name_the_field(args, field):
    with pytest.raises(InputError) as e:
        Body(*args)
    assert e.value.field == field


def test_empty_formation_is_an_error():
    with pytest.raises(InputError, match="at least 1 body"):
        Formation([])
    with pytest.raises(InputError, match="n_bodies"):
        Formation.uniform(0, 1.0, 0.2, 0.1)


def test_uniform_formation():
    f = Formation.uniform(5, 1.0, 0.2, 0.1)
    np.testing.assert_allclose(f.links, 0.8)
    assert f.n_handles == 6
