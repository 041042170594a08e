"""Tests of coilpath.plot.speed_profile: the figure draws exactly the result's arrays and refuses bad ones."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.plot.base import save_figure
from coilpath.plot.speed_profile import speed_profile_figure
from coilpath.studies.speed_profile import speed_profile


def test_the_figure_draws_the_schedule_the_limits_and_the_constant_speed(tmp_path):
    r = speed_profile(Formation(bench_dragon().bodies[:6]), s_start=-2.0, s_end=25.0, ds=0.5, dt=None)
    fig = speed_profile_figure(
        r.schedule.s, r.schedule.v, r.constant_speed_mps, limit_speed=r.limit_speed, limit_agents=r.limit_agents
    )
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    np.testing.assert_array_equal(lines["time-optimal lead speed"].get_xydata(), np.c_[r.schedule.s, r.schedule.v])
    const = lines[next(k for k in lines if k.startswith("constant speed"))]
    assert set(const.get_ydata()) == {r.constant_speed_mps}
    for j, k in enumerate(r.limit_agents):
        y = lines[f"allowed by handle {k}"].get_ydata()
        top = ax.get_ylim()[1]
        np.testing.assert_array_equal(y, np.minimum(r.limit_speed[:, j], 2 * top))
    # Nothing drawn is over what the binding agents allow.
    assert np.all(r.schedule.v[:, None] <= r.limit_speed * (1 + 1e-12))
    save_figure(fig, tmp_path / "speed_profile", ("png", "svg"))
    assert (tmp_path / "speed_profile.png").stat().st_size > 1000
    assert (tmp_path / "speed_profile.svg").read_text(encoding="utf-8").startswith("<?xml")


def test_bad_arrays_are_refused():
    s = np.linspace(0.0, 1.0, 5)
    with pytest.raises(InputError, match="lead_speed"):
        speed_profile_figure(s, np.ones(4), 1.0)
    with pytest.raises(InputError, match="limit_speed"):
        speed_profile_figure(s, np.ones(5), 1.0, limit_speed=np.ones((5, 2)), limit_agents=[1])
    with pytest.raises(InputError, match="constant_speed"):
        speed_profile_figure(s, np.ones(5), 0.0)
