"""Tests for coilpath.studies.agility and coilpath.studies.limits: every agent's peaks against finite differences
of positions and headings, the refined peaks against a dense exact scan, the limits' verdicts, the path check,
the cost and the errors."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.errors import InputError
from coilpath.formation import Body, Formation, bench_dragon
from coilpath.kinematics import LeadSchedule, place_chain, simulate, speed_ratios
from coilpath.paths import CompositePath, LineSegment
from coilpath.studies.agility import agility, agility_cost, agility_of_motion
from coilpath.studies.limits import cap_speed, check_limits, min_path_radius, unit_quantities
from coilpath.studies.turn import turn_motion, turnaround_geometry
from coilpath.turn.traversal import turn_paths

HEAD = Formation(bench_dragon().bodies[:4])


def _turn_path():
    return turn_paths(turnaround_geometry(1.7, 4.5, 2.0), 40.0, 20.0).path


def _headings(xy):
    d = xy[:, :-1] - xy[:, 1:]
    return np.arctan2(d[..., 1], d[..., 0])


def _fd(path, f, t, v, h):
    """Speeds, |tangential|, |lateral| accelerations and body |yaw rates| by central differences of the
    positions at t - h, t, t + h (constant lead speed v)."""
    pm, p0, pp = (simulate(path, f, t + d, lead_speed=v).xy for d in (-h, 0.0, h))
    vel = (pp - pm) / (2 * h)
    acc = (pp - 2 * p0 + pm) / (h * h)
    speed = np.linalg.norm(vel, axis=-1)
    tang = (acc * vel).sum(-1) / speed
    lat = (vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]) / speed
    yaw = np.angle(np.exp(1j * (_headings(pp) - _headings(pm)))) / (2 * h)
    return {"speed": speed, "accel": np.abs(tang), "lateral_accel": np.abs(lat), "yaw_rate": np.abs(yaw)}


def _away(path, f, s_lead, gap):
    s_h = place_chain(path, f, s_lead).s
    return (np.abs(s_h[:, :, None] - path.joints[None, None, :]) > gap).all(axis=(1, 2))


def test_every_agents_peaks_equal_finite_differences_of_positions():
    """At the instants of the motion, each agent's peak of each quantity equals the peak of central differences
    of positions (speed, tangential and lateral acceleration) and of the bodies' headings (yaw rate)."""
    path, v = _turn_path(), 1.3
    t = np.arange(-3.0, 25.0, 0.37)
    t = t[_away(path, HEAD, v * t, 0.02)]  # a difference across a joint mixes the curvatures of both sides
    res = agility_of_motion(path, simulate(path, HEAD, t, lead_speed=v))
    fd = _fd(path, HEAD, t, v, 2e-3)
    for name, p in res.peaks.items():
        want = fd[name].max(axis=0)
        np.testing.assert_allclose(p.value, want, rtol=1e-5, atol=1e-6 * want.max(), err_msg=name)
        k = p.agent
        assert p.time_s[k] == t[np.argmax(fd[name][:, k])] and not p.refined
        assert p.lead_s_m[k] == pytest.approx(v * p.time_s[k], rel=1e-12)
    assert res.lead_speed_mps == pytest.approx(v, rel=1e-15)


@settings(max_examples=20, deadline=None)
@given(
    links=st.lists(st.floats(0.6, 1.6), min_size=1, max_size=6),
    v0=st.floats(0.2, 2.0),
    v1=st.floats(0.2, 2.0),
    frac=st.lists(st.floats(0.05, 0.95), min_size=1, max_size=4),
)
def test_body_yaw_rates_under_a_schedule_equal_finite_differences_of_headings(links, v0, v1, frac):
    """Every body's yaw rate ((dφ/ds) v) equals d(heading)/dt of its hinge-to-hinge chord, to 1e-5 relative."""
    path = _turn_path()
    f = Formation([Body(L + 0.4, 0.3, 0.2) for L in links])
    sch = LeadSchedule.from_speeds([-2.0, 12.0], [v0, v1])
    t = np.asarray(frac) * sch.duration
    t = t[_away(path, f, sch.at(t)[0], 5e-2)]
    if not t.size:
        return
    h = 1e-4
    st0, stp, stm = (simulate(path, f, t + d, schedule=sch) for d in (0.0, h, -h))
    yaw = speed_ratios(path, st0).yaw_rate(st0.speed[:, 0])
    fd = np.angle(np.exp(1j * (_headings(stp.xy) - _headings(stm.xy)))) / (2 * h)
    scale = np.abs(yaw).max() + 1e-3
    assert np.all(np.abs(yaw - fd) < 1e-5 * scale)
    # agility_of_motion reads the schedule's exact accelerations and these yaw rates.
    res = agility_of_motion(path, st0)
    np.testing.assert_allclose(res.peaks["yaw_rate"].value, np.abs(yaw).max(axis=0), rtol=1e-12)
    np.testing.assert_allclose(res.peaks["accel"].value, np.abs(st0.accel_tangential).max(axis=0), rtol=1e-12)
    assert res.lead_speed_mps is None


@pytest.fixture(scope="module")
def head_turn():
    return agility(HEAD, t_start=-5.0, t_end=30.0, dt=0.5, max_accel=2.0, max_lateral_accel=1.0, max_yaw_rate=1.5)


def test_refined_peaks_bound_a_dense_exact_scan(head_turn):
    """The refined overall peak is the supremum: no lead position of a 2 mm scan of the window, then a 1 µm scan
    ±2 mm around its best, beats it, and they come within 1e-4 of it (the accelerations jump at joints: the
    scan approaches the peak from one side)."""
    path = _turn_path()

    def scan(s, name):
        return unit_quantities(speed_ratios(path, place_chain(path, HEAD, s)))[name].max(axis=1)

    s = np.arange(-5.0, 30.0, 2e-3)
    for name, p in head_turn.peaks.items():
        q = scan(s, name)
        best = s[int(np.argmax(q))]
        top = max(float(q.max()), float(scan(np.linspace(best - 2e-3, best + 2e-3, 4001), name).max()))
        assert p.peak >= top * (1 - 1e-12), name
        assert p.peak <= top * (1 + 1e-4), name
        assert p.peak >= float(p.value.max()) * (1 - 1e-12)
    acc = head_turn.peaks["accel"]
    assert acc.refined and acc.peak > 1.5 * acc.value.max()  # r' spikes before a joint; the 0.5 s grid misses it
    assert acc.overall[2] == pytest.approx(acc.overall[3], rel=1e-12)  # at 1 m/s, time = lead arc position


def test_limits_verdicts_and_summary(head_turn):
    s = head_turn.summary()
    peaks = s["peaks"]
    assert [peaks[k]["holds"] for k in ("speed", "accel", "lateral_accel", "yaw_rate")] == [True, False, False, True]
    assert peaks["lateral_accel"]["limit"] == 1.0 and peaks["accel"]["peak"] > 2.0
    assert s["all_hold"] is False and s["path_holds"] is None and s["window_s"] == [-5.0, 30.0]
    assert s["times"] == 71 and s["lead_speed_mps"] == 1.0
    rows = head_turn.rows()
    assert len(rows) == HEAD.n_handles and rows[-1]["yaw_rate_radps"] is None
    assert [r["lateral_accel_mps2"] for r in rows] == head_turn.peaks["lateral_accel"].value.tolist()


def test_path_check_and_the_smallest_radius():
    """The S-curve's tighter arc is its smallest radius (turnaround_geometry's radii), checked against the limit."""
    turn = turnaround_geometry(1.7, 4.5, 2.0)
    small = turn.radii[1]
    ok = agility(HEAD, t_start=0.0, t_end=20.0, dt=1.0, min_turn_radius=small * 0.999)
    bad = agility(HEAD, t_start=0.0, t_end=20.0, dt=1.0, min_turn_radius=small * 1.001)
    assert ok.min_radius_m == pytest.approx(small, rel=1e-9)
    assert ok.path_holds and ok.all_hold and not bad.path_holds and not bad.all_hold
    # Coil-in only (the lead before the entry): the smallest radius is the in-spiral's, at its inner end.
    before = agility(HEAD, t_start=-30.0, t_end=-12.0, dt=1.0)
    assert before.min_radius_m == pytest.approx(1.0 / abs(float(_turn_path().curvature(-12.0))), rel=1e-9)
    assert before.min_radius_at_s_m == pytest.approx(-12.0, abs=1e-9)
    # A line has no curvature: an infinite radius.
    line = CompositePath([LineSegment((0.0, 0.0), (30.0, 0.0))])
    assert min_path_radius(line, 0.0, 30.0)[0] == math.inf


def test_a_lead_at_varying_speed_needs_its_accelerations():
    path = _turn_path()
    st_ = simulate(path, HEAD, [0.0, 1.0], lead_speed=1.0)
    import dataclasses

    varying = dataclasses.replace(st_, speed=st_.speed * np.array([[1.0], [2.0]]))
    with pytest.raises(InputError) as e:
        agility_of_motion(path, varying)
    assert e.value.field == "state"
    with pytest.raises(InputError) as e:
        agility_of_motion(path, st_, formation=Formation(bench_dragon().bodies[:3]))
    assert e.value.field == "formation"


def test_caps_are_closed_form():
    assert cap_speed("speed", 2.0, 1.6) == pytest.approx(1.25, rel=1e-15)
    assert cap_speed("lateral_accel", 1.0, 4.0) == pytest.approx(0.5, rel=1e-15)
    assert cap_speed("yaw_rate", 0.5, 0.25) == pytest.approx(2.0, rel=1e-15)
    assert cap_speed("accel", 1.0, 0.0) == math.inf


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"max_accel": 0.0}, "max_accel"),
        ({"max_lateral_accel": -1.0}, "max_lateral_accel"),
        ({"max_yaw_rate": float("nan")}, "max_yaw_rate"),
        ({"min_turn_radius": float("inf")}, "min_turn_radius"),
        ({"dt": 0.0}, "dt"),
        ({"lead_speed": -1.0}, "lead_speed"),
        ({"turn": turnaround_geometry(turn_radius=4.0)}, "turn_radius"),
    ],
)
def test_bad_inputs_name_the_field(kwargs, field):
    for fn in (agility, agility_cost):
        with pytest.raises(InputError) as e:
            fn(HEAD, **kwargs)
        assert e.value.field == field
    if "max" in field or "min" in field:
        with pytest.raises(InputError) as e:
            check_limits(**{field: kwargs[field]})
        assert e.value.field == field


def test_cost_grows_with_the_window_and_refuses_what_will_not_fit():
    from coilpath.budget import BudgetError, limit

    small, big = agility_cost(HEAD, dt=1.0), agility_cost(HEAD, dt=0.01)
    assert big.seconds > small.seconds and big.field == "dt"
    with limit(max_seconds=1.0), pytest.raises(BudgetError) as e:
        agility(bench_dragon(), dt=1e-4)
    assert e.value.field == "dt"


def test_the_default_turn_measured():
    """The numbers docs/validation.md reports: the default turn at 1 m/s over −100 … 100 s at 0.1 s."""
    res = agility()
    p = res.peaks
    assert round(p["speed"].peak, 6) == 1.604793 and p["speed"].agent == 3
    assert round(p["accel"].peak, 6) == 3.091181 and p["accel"].agent == 1
    assert round(p["lateral_accel"].peak, 6) == 1.614951 and p["lateral_accel"].agent == 1
    assert round(p["yaw_rate"].peak, 6) == 1.036674 and p["yaw_rate"].agent == 1
    assert round(p["accel"].value.max(), 6) == 1.804707  # what the 0.1 s grid alone sees
    path = _turn_path()
    for name, q in p.items():  # each is the top of an exact 0.5 µm scan ±0.5 mm around it, on the chain ahead
        ahead = Formation(bench_dragon().bodies[: q.agent + 2])
        s = np.linspace(q.overall[3] - 5e-4, q.overall[3] + 5e-4, 2001)
        top = float(unit_quantities(speed_ratios(path, place_chain(path, ahead, s)))[name].max())
        assert top * (1 - 1e-12) <= q.peak <= top * (1 + 1e-4), name
    tm = turn_motion(t_start=14.4, t_end=14.4)  # the lateral peak: handle 1 on the tighter arc
    assert tm.state.segment[0, 1] == 2


def test_a_million_bodies_are_refused_before_anything_is_placed():
    import time

    from coilpath.budget import BudgetError
    from coilpath.studies.turn_speed import max_lead_speed

    huge = Formation.from_runs([(1, 3.41, 0.30, 0.275), (999_999, 2.20, 0.30, 0.275)])
    for fn in (lambda: agility(huge), lambda: max_lead_speed(huge, max_lateral_accel=1.0)):
        t0 = time.perf_counter()
        with pytest.raises(BudgetError) as e:
            fn()
        assert e.value.field == "formation" and time.perf_counter() - t0 < 1.0
