"""The studies of a route: the trajectory with path=, first contact and clearance along it, the maximum lead speed.

Each number is checked against an independent computation: contact times against a dense scan of the
exact clearance refined by bisection, the peak speed ratio against a dense scan of the placed chain's
exact speeds."""

import math

import numpy as np
import pytest

from coilpath.collision import clearance
from coilpath.errors import InputError
from coilpath.formation import Formation
from coilpath.kinematics import place_chain, simulate
from coilpath.paths import CircularArc, CompositePath, LineSegment, route_path, with_leads
from coilpath.studies import route_contact, route_contact_cost, route_max_speed, route_max_speed_cost, trajectory

HAIRPIN = {
    "segments": [
        {"kind": "line", "length": 5},
        {"kind": "arc", "radius": 1.5, "angle": 180},
        {"kind": "line", "length": 30},
    ]
}
S_BEND = {
    "start": {"x": 0.0, "y": 0.0, "heading": 0.0},
    "segments": [
        {"kind": "line", "length": 10.0},
        {"kind": "arc", "radius": 4.0, "angle": 70.0},
        {"kind": "clothoid", "length": 6.0, "curvature_rate": -0.5 / 6.0},
        {"kind": "arc", "radius": 4.0, "angle": -80.0},
        {"kind": "line", "length": 10.0},
    ],
}


def _min_clearance(path, f, t, v):
    return float(clearance(place_chain(path, f, [v * t], lead_speed=v), f).value[0])


def test_trajectory_follows_a_given_path():
    f = Formation.uniform(6, 2.0, 0.3, 0.2)
    path = route_path(S_BEND, lead_in=f.total_link_length + 2.0)
    tr = trajectory(f, path=path, lead_speed=2.0, t_start=0.0, t_end=10.0, dt=0.5)
    ref = simulate(path, f, np.arange(0.0, 10.01, 0.5), lead_speed=2.0)
    assert tr.path is path
    np.testing.assert_array_equal(tr.state.xy, ref.xy)
    np.testing.assert_array_equal(tr.state.speed, ref.speed)
    end = (26.0 + 4.0 * math.radians(150.0)) / 2.0  # the route's length over the speed
    with pytest.raises(InputError, match=rf"^t_end = 30.*on the path: \[-5\.8, {end:.6g}\] s"):
        trajectory(f, path=path, lead_speed=2.0, t_end=30.0)
    with pytest.raises(InputError, match=r"^path"):
        trajectory(f, path="spiral")


def test_first_contact_on_a_route_is_the_root_of_the_exact_clearance():
    f = Formation.uniform(10, 2.0, 1.9, 0.2)
    path = route_path(HAIRPIN, lead_in=17.0)
    res = route_contact(f, path=path)
    assert res.found and res.verified and res.bodies == (0, 2)
    # Independently: the exact clearance of the whole formation on a 0.05 s grid, the first sign
    # change bisected to 1e-10 s.
    t = np.arange(0.0, 12.0, 0.05)
    value = clearance(place_chain(path, f, t), f).value
    k = int(np.argmax(value <= 0))
    lo, hi = t[k - 1], t[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _min_clearance(path, f, mid, 1.0) > 0 else (lo, mid)
    assert res.time_s == pytest.approx(lo, abs=1e-8)
    assert res.lead_s_m == pytest.approx(res.time_s, abs=1e-9)
    assert np.abs(np.array(res.lead_xy_m) - path.point([res.time_s])[0]).max() <= 1e-9
    # The profile is the exact clearance at the scan's times (saturated at the horizon).
    prof = clearance(place_chain(path, f, res.scan_t), f, horizon=res.clearance_horizon_m)
    np.testing.assert_array_equal(res.clearance_m, prof.value)
    assert res.summary()["min_clearance_m"] == pytest.approx(float(prof.value.min()))


def test_a_margin_brings_the_contact_forward_and_a_clear_route_has_none():
    f = Formation.uniform(10, 2.0, 1.9, 0.2)
    path = route_path(HAIRPIN, lead_in=17.0)
    t0 = route_contact(f, path=path).time_s
    res = route_contact(f, path=path, margin=0.1)
    assert res.time_s < t0
    assert _min_clearance(path, f, res.time_s - 1e-6, 1.0) > 0.1 - 1e-9
    narrow = Formation.uniform(10, 2.0, 0.4, 0.2)
    clear = route_contact(narrow, path=path)
    assert not clear.found and clear.summary()["time_s"] is None
    assert clear.t_window_s == (0.0, pytest.approx(path.s_max))


def test_route_max_speed_is_the_limit_over_the_densely_scanned_peak():
    f = Formation.uniform(5, 2.0, 0.3, 0.2)
    path = route_path(S_BEND)
    res = route_max_speed(f, path=path, speed_limit=1.5)
    full = with_leads(path, f.total_link_length + 5.0, f.total_link_length + 5.0)
    s = np.arange(res.window_m[0], res.window_m[1], 0.01)
    dense = place_chain(full, f, s).speed.max()
    assert dense <= res.peak_ratio + 1e-12
    assert res.peak_ratio - dense <= 1e-4  # the grid misses the top by O(step²)
    at = place_chain(full, f, [res.at_lead_s_m]).speed[0]
    assert at[res.handle] == pytest.approx(res.peak_ratio, abs=1e-12)
    assert res.speed_mps == pytest.approx(1.5 / res.peak_ratio, rel=1e-15)
    assert res.window_m == (0.0, pytest.approx(path.s_max + f.total_link_length + 2.5))


def test_route_studies_refuse_what_is_not_a_route_and_costs_validate_alike():
    f = Formation.uniform(3, 2.0, 0.3, 0.2)
    curved_lead_in = CompositePath(
        [CircularArc((0.0, 5.0), 5.0, -math.pi / 2, 1.0), LineSegment((5 * math.sin(1.0), 5 - 5 * math.cos(1.0)),
         (5 * math.sin(1.0) + 10 * math.cos(1.0), 5 - 5 * math.cos(1.0) + 10 * math.sin(1.0)))],
        s_start=-5.0,
    )  # fmt: skip
    for fn in (route_contact, route_contact_cost, route_max_speed, route_max_speed_cost):
        with pytest.raises(InputError, match="straight before s = 0"):
            fn(f, path=curved_lead_in)
        with pytest.raises(InputError, match=r"^path"):
            fn(f, path=None)
    path = route_path(S_BEND, lead_in=10.0)
    with pytest.raises(InputError, match=r"^margin"):
        route_contact_cost(f, path=path, margin=-1.0)
    with pytest.raises(InputError, match=r"^speed_limit"):
        route_max_speed_cost(f, path=path, speed_limit=0.0)
