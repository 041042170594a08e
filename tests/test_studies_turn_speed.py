"""Tests for coilpath.studies.turn_speed: the maximum lead speed through the turn and its speed-ratio profile."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain
from coilpath.studies.turn import turnaround_geometry
from coilpath.studies.turn_speed import max_lead_speed, max_lead_speed_cost
from coilpath.turn.traversal import speed_profile, traversal, turn_paths

# The reference values (docs/validation.md).
MAX_SPEED, PEAK_RATIO, PEAK_TIME, PEAK_HANDLE = 1.246266, 1.604793, 14.48, 3


@pytest.fixture(scope="module")
def fastest():
    return max_lead_speed()


def test_max_lead_speed_reference(fastest):
    assert abs(fastest.speed_mps - MAX_SPEED) <= 1e-6
    assert abs(fastest.peak_ratio - PEAK_RATIO) <= 1e-6
    assert abs(fastest.at_time_s - PEAK_TIME) <= 0.01
    assert fastest.handle == PEAK_HANDLE
    assert fastest.speed_mps == pytest.approx(2.0 / fastest.peak_ratio, rel=1e-15)
    assert set(fastest.summary()) == {"speed_mps", "peak_ratio", "at_time_s", "handle"}


def test_max_lead_speed_is_the_peak(fastest):
    # No handle exceeds the limit at the maximum speed on a fine grid around the peak,
    # and the peak handle reaches it.
    paths = turn_paths(fastest.turn, 400.0, 40.0)
    s = fastest.at_lead_s_m + np.linspace(-0.3, 0.3, 61)
    r = place_chain(paths.path, Formation(bench_dragon().bodies[:12]), s).speed
    assert r.max() <= fastest.peak_ratio * (1 + 1e-12)
    v = place_chain(paths.path, bench_dragon(), [fastest.at_lead_s_m], lead_speed=fastest.speed_mps).speed
    assert v.max() == pytest.approx(2.0, rel=1e-12)
    assert int(np.argmax(v[0] >= 2.0 * (1 - 1e-9))) == PEAK_HANDLE
    lo, hi = fastest.window_m
    assert lo < 0.0 and hi > fastest.turn.length + bench_dragon().total_link_length


def test_max_lead_speed_scales_with_limit():
    slow = max_lead_speed(Formation(bench_dragon().bodies[:8]), speed_limit=1.0)
    assert abs(slow.speed_mps - MAX_SPEED / 2) <= 1e-6  # the peak is in the first links


def test_profile_is_the_speed_ratio_of_every_handle(fastest):
    s, r = fastest.profile_s, fastest.profile_ratio
    L = fastest.turn.length
    assert s.shape == (1200,) and r.shape == (1200, bench_dragon().n_handles)
    lo, hi = fastest.window_m
    assert s[0] == max(-0.25 * L, lo) and s[-1] == pytest.approx(min(3.0 * L, hi), rel=1e-15)
    np.testing.assert_allclose(np.diff(s), (s[-1] - s[0]) / 1199, rtol=1e-9)
    paths, _, _ = traversal(fastest.turn, bench_dragon(), 5.0)
    pick = [0, 317, 600, 1199]
    np.testing.assert_allclose(r[pick], speed_profile(paths, bench_dragon(), s[pick]), rtol=0, atol=1e-12)
    assert np.all(r[:, 0] == 1.0)  # the lead's own ratio
    # The profile never beats the refined peak, and its grid comes within 1e-3 of it.
    assert r.max() <= fastest.peak_ratio * (1 + 1e-12)
    assert r.max() >= fastest.peak_ratio * (1 - 1e-3)


def test_no_profile_on_request():
    r = max_lead_speed(Formation(bench_dragon().bodies[:8]), n_profile=0)
    assert r.profile_s.shape == (0,) and r.profile_ratio.shape == (0, 9)
    full = max_lead_speed(Formation(bench_dragon().bodies[:8]), n_profile=7)
    assert full.profile_ratio.shape == (7, 9)
    assert (r.speed_mps, r.peak_ratio, r.handle) == (full.speed_mps, full.peak_ratio, full.handle)


def test_profile_is_in_the_cost():
    small, big = max_lead_speed_cost(n_profile=0), max_lead_speed_cost(n_profile=100_000)
    assert big.seconds > small.seconds + 1.0  # 10⁵ positions × 224 handles at ~6e-7 s each
    assert big.bytes >= 8.0 * 100_000 * 224  # the (M, H) table it keeps
    assert big.field == small.field


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"speed_limit": 0.0}, "speed_limit"),
        ({"speed_limit": -2.0}, "speed_limit"),
        ({"turn": turnaround_geometry(turn_radius=4.0)}, "turn_radius"),  # the link does not fit
        ({"turn": "S-curve"}, "turn"),
        ({"n_profile": -1}, "n_profile"),
        ({"n_profile": 1.5}, "n_profile"),
    ],
)
def test_bad_inputs(kwargs, field):
    for fn in (max_lead_speed, max_lead_speed_cost):
        with pytest.raises(InputError) as err:
            fn(**kwargs)
        assert err.value.field == field
