"""Tests for coilpath.studies.turn_speed: the maximum lead speed through the turn and its speed-ratio profile."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain, simulate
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


def _fd_peaks(paths, formation, v, s_a, s_b, ds):
    """Brute force: the formation simulated at constant lead speed ``v`` on a time grid of ``ds / v`` s; the peak
    over the grid of every handle's |tangential| and |lateral| acceleration and every body's |yaw rate|, from
    central differences of the positions (second differences: the accelerations)."""
    h = ds / v
    t = np.arange(s_a / v, s_b / v, h)
    p = simulate(paths.path, formation, t, lead_speed=v).xy
    vel = (p[2:] - p[:-2]) / (2 * h)
    acc = (p[2:] - 2 * p[1:-1] + p[:-2]) / (h * h)
    speed = np.linalg.norm(vel, axis=-1)
    d = p[:, :-1] - p[:, 1:]
    phi = np.unwrap(np.arctan2(d[..., 1], d[..., 0]), axis=0)
    return {
        "max_accel": float(np.abs((acc * vel).sum(-1) / speed).max()),
        "max_lateral_accel": float(np.abs((vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]) / speed).max()),
        "max_yaw_rate": float(np.abs((phi[2:] - phi[:-2]) / (2 * h)).max()),
    }


def test_max_speed_under_vehicle_limits_matches_a_brute_force_scan_of_lead_speeds():
    """For each limit, the largest admissible constant lead speed of a scan of lead speeds (simulated, the
    quantities by finite differences of positions) agrees with the closed-form cap to the scan's resolution
    (3 %), and the cap lies inside the scan's bracket [last admissible, first inadmissible]."""
    f = Formation(bench_dragon().bodies[:4])
    limits = {"max_accel": 1.0, "max_lateral_accel": 1.0, "max_yaw_rate": 0.5}
    paths, s_a, s_b = traversal(turnaround_geometry(1.7, 4.5, 2.0), f, 5.0)
    # A coarse scan (10 % steps, 1 cm of lead travel per time step) brackets each cap; a fine one (3 % steps,
    # 2 mm: the r' spike before a joint climbs 30 /m², so the grid sees its top to 2 %, the speed to 1 %).
    coarse = [0.2 * 1.1**k for k in range(18)]
    grid = {v: _fd_peaks(paths, f, v, s_a, s_b, 1e-2) for v in coarse}
    for name, limit in limits.items():
        exact = max_lead_speed(f, n_profile=0, **{name: limit})
        assert exact.binding == {"max_accel": "accel", "max_lateral_accel": "lateral_accel"}.get(name, "yaw_rate")
        lo = max(v for v in coarse if grid[v][name] <= limit) / 1.1  # the coarse grid underestimates the peaks
        fine = [lo * 1.03**k for k in range(8)]
        admissible = [_fd_peaks(paths, f, v, s_a, s_b, 2e-3)[name] <= limit for v in fine]
        assert admissible[0] and not admissible[-1], name
        v_ok = fine[admissible.index(False) - 1]
        v_bad = fine[admissible.index(False)]
        assert not any(admissible[admissible.index(False) :]), name  # admissible speeds are an interval
        assert v_ok <= exact.speed_mps <= v_bad, name
        assert exact.speed_mps == pytest.approx(v_ok, rel=0.03), name


def test_the_binding_limit_is_the_smallest_cap_and_the_path_check_refuses_a_tight_turn():
    f = Formation(bench_dragon().bodies[:4])
    r = max_lead_speed(f, n_profile=0, max_accel=1.0, max_lateral_accel=1.0, max_yaw_rate=5.0)
    caps = {c.name: c.speed_mps for c in r.caps}
    assert set(caps) == {"speed", "accel", "lateral_accel", "yaw_rate"}
    assert r.speed_mps == min(caps.values()) == caps["accel"] and r.binding == "accel" and r.feasible
    for c in r.caps:  # each cap is the closed form of its peak per unit speed
        power = 2 if "accel" in c.name else 1
        assert c.speed_mps == pytest.approx((c.limit / c.peak) ** (1 / power), rel=1e-15)
    s = r.summary()
    assert set(s) == {"speed_mps", "peak_ratio", "at_time_s", "handle", "binding", "feasible", "limits"}
    assert s["limits"]["max_accel"]["agent"] == 1 and s["limits"]["speed_limit"]["speed_mps"] > r.speed_mps
    tight = max_lead_speed(f, n_profile=0, min_turn_radius=1.6)  # the S-curve's tighter arc is 1.502709 m
    assert (tight.speed_mps, tight.binding, tight.feasible) == (0.0, "min_turn_radius", False)
    assert tight.min_radius_m == pytest.approx(turnaround_geometry(1.7, 4.5, 2.0).radii[1], rel=1e-9)
    loose = max_lead_speed(f, n_profile=0, min_turn_radius=1.5)
    assert loose.feasible and loose.speed_mps == pytest.approx(MAX_SPEED, abs=1e-6)
    assert loose.summary()["limits"]["min_turn_radius"]["holds"] is True


def test_the_other_limits_are_in_the_cost_and_name_their_field():
    small, big = max_lead_speed_cost(n_profile=0), max_lead_speed_cost(n_profile=0, max_lateral_accel=1.0)
    assert big.seconds > small.seconds + 0.3  # every handle at every scan position, and the brackets
    for field in ("max_accel", "max_lateral_accel", "max_yaw_rate", "min_turn_radius"):
        for fn in (max_lead_speed, max_lead_speed_cost):
            with pytest.raises(InputError) as err:
                fn(**{field: 0.0})
            assert err.value.field == field
