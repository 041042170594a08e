"""Tests of coilpath.plot.agility: one panel per quantity drawing exactly the result's per-agent peaks, the limit
lines, the refined peak when it is above the grid's; bad input refused."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.plot.agility import agility_figure
from coilpath.plot.base import save_figure
from coilpath.studies.agility import agility


def test_the_figure_draws_every_agents_peak_and_the_limits(tmp_path):
    r = agility(Formation(bench_dragon().bodies[:4]), t_start=0.0, t_end=25.0, dt=0.5, max_lateral_accel=1.0)
    p = r.peaks
    fig = agility_figure(
        {k: q.value for k, q in p.items()},
        units={k: q.unit for k, q in p.items()},
        limits={k: q.limit for k, q in p.items()},
        overall={k: (q.peak, q.agent) for k, q in p.items()},
    )
    assert len(fig.axes) == 4
    for ax, (name, q) in zip(fig.axes, p.items(), strict=True):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        xy = lines["peak at the instants"].get_xydata()
        np.testing.assert_array_equal(xy, np.c_[np.arange(q.value.size), q.value])
        limit = [k for k in lines if k.startswith("limit")]
        assert (len(limit) == 1) == (q.limit is not None), name
        if limit:
            assert set(lines[limit[0]].get_ydata()) == {q.limit}
        star = lines.get("refined peak")
        assert (star is not None) == (q.peak > q.value[q.agent]), name
        if star is not None:
            assert star.get_xydata().tolist() == [[q.agent, q.peak]]
    assert fig.axes[3].get_xlabel() == "body (front first)" and fig.axes[0].get_xlabel() == "handle (front first)"
    save_figure(fig, tmp_path / "agility", ("png",))
    assert (tmp_path / "agility.png").stat().st_size > 1000


def test_bad_input_is_refused():
    with pytest.raises(InputError) as e:
        agility_figure({}, units={}, limits={})
    assert e.value.field == "values"
    with pytest.raises(InputError) as e:
        agility_figure({"speed": [1.0, 2.0]}, units={}, limits={})
    assert e.value.field == "units"
    with pytest.raises(InputError) as e:
        agility_figure({"speed": [[1.0, 2.0]]}, units={"speed": "m/s"}, limits={})
    assert e.value.field == "speed"
