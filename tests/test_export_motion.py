"""coilpath.export.motion: the exported kinematics are the library's exact values, and the agents' follow from them.

Oracles: the kinematics' own exact quantities (ChainState speeds and tangents, SpeedRatios,
the path's curvature, the schedule's accelerations), central finite differences of positions
placed at t ± h (the export never differentiates; the test does, as an independent check),
and the closed form of a chain on a circle.
"""

import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.errors import CoilpathError
from coilpath.export import MotionTable, agent_motion, handle_motion, read_motion_store, write_motion_store
from coilpath.formation import Formation
from coilpath.kinematics import LeadSchedule, simulate, speed_ratios
from coilpath.paths import CircularArc, CompositePath, LineSegment
from coilpath.studies import turn_motion, turnaround_geometry

F = Formation.uniform(5, 0.9, 0.25, 0.1)  # 5 bodies, links of 0.7 m


@pytest.fixture(scope="module")
def turn():
    """Five bodies through the S-curve of a 2.5 m turning circle, 1 m/s, every 0.25 s from -3.9 s (no sample
    on a joint of the path, where a central difference straddles a jump of curvature)."""
    geo = turnaround_geometry(pitch=1.0, turn_radius=2.5)
    return turn_motion(F, turn=geo, lead_speed=1.0, t_start=-3.9, t_end=4.0, dt=0.25)


def test_handle_table_is_the_kinematics_exact_values(turn):
    h = handle_motion("turnaround", turn.path, turn.state, F.labels("en"))
    st_ = turn.state
    np.testing.assert_array_equal(h.t, st_.t)
    np.testing.assert_array_equal(h.x, st_.xy[..., 0])
    np.testing.assert_array_equal(h.speed, st_.speed)
    np.testing.assert_allclose(np.cos(h.heading), st_.tangent[..., 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.sin(h.heading), st_.tangent[..., 1], rtol=0, atol=1e-15)
    r = speed_ratios(turn.path, st_)  # constant lead speed 1: a_t = r' v²
    np.testing.assert_array_equal(h.accel, r.slope * 1.0)
    # The path's own curvature at each handle's arc position (the exporter reads it from SpeedRatios).
    np.testing.assert_allclose(h.curvature, turn.path.curvature(st_.s), rtol=0, atol=1e-12)
    assert np.abs(h.curvature).max() > 0.3 and np.abs(h.accel).max() > 0.01  # the turn is not trivial


def _fd(fn, t, h=1e-4):
    return (fn(t + h) - fn(t - h)) / (2 * h)


def test_agent_table_matches_central_differences_of_placed_positions(turn):
    """Speed, heading rate, acceleration and curvature of each agent's centre against finite differences."""
    t = turn.state.t[2:-2]
    a = agent_motion(handle_motion("turnaround", turn.path, turn.state, F.labels("en")))

    def centre(tt):
        xy = simulate(turn.path, F, tt, 1.0).xy
        return 0.5 * (xy[:, :-1] + xy[:, 1:])

    def axis_angle(tt):
        xy = simulate(turn.path, F, tt, 1.0).xy
        u = xy[:, :-1] - xy[:, 1:]
        return np.unwrap(np.arctan2(u[..., 1], u[..., 0]), axis=0)

    vel = _fd(centre, t)
    acc = (centre(t + 1e-3) - 2 * centre(t) + centre(t - 1e-3)) / 1e-6
    speed = np.hypot(vel[..., 0], vel[..., 1])
    tang = (vel * acc).sum(-1) / speed
    curv = (vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]) / speed**3
    k = slice(2, -2)
    np.testing.assert_allclose(a.speed[k], speed, rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.yaw_rate[k], _fd(axis_angle, t), rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.accel[k], tang, rtol=0, atol=2e-5)
    np.testing.assert_allclose(a.curvature[k], curv, rtol=0, atol=2e-5)
    u = np.stack((np.cos(a.heading), np.sin(a.heading)), -1)  # along the body, rear to front
    xy = turn.state.xy
    np.testing.assert_allclose(u * 0.7, xy[:, :-1] - xy[:, 1:], rtol=0, atol=1e-12)


def test_agent_yaw_rate_is_the_library_body_turn_rate(turn):
    a = agent_motion(handle_motion("turnaround", turn.path, turn.state, F.labels("en")))
    r = speed_ratios(turn.path, turn.state)
    np.testing.assert_allclose(a.yaw_rate, r.yaw_rate(1.0), rtol=0, atol=1e-12)


def test_accelerating_lead_takes_the_schedule_accelerations():
    path = CompositePath([LineSegment((-10.0, 0.0), (0.0, 0.0)), CircularArc((0.0, 2.0), 2.0, -np.pi / 2, np.pi)])
    sch = LeadSchedule.from_speeds([5.0, 9.0], [0.5, 1.5])  # from the line into the arc, speeding up
    t = np.linspace(0.0, sch.duration, 9)
    state = simulate(path, F, t, schedule=sch)
    h = handle_motion("s", path, state, F.labels("en"))
    np.testing.assert_array_equal(h.accel, state.accel_tangential)
    # The lead's own: the schedule's constant acceleration (v1² − v0²) / (2 Δs) = 0.25 m/s².
    np.testing.assert_allclose(h.accel[:, 0], 0.25, rtol=0, atol=1e-12)
    # Lateral acceleration κ v² agrees with the state's exact one.
    np.testing.assert_allclose(h.curvature * h.speed**2, state.accel_lateral, rtol=0, atol=1e-12)
    a = agent_motion(h)

    def centre(tt):
        xy = simulate(path, F, tt, schedule=sch).xy
        return 0.5 * (xy[:, :-1] + xy[:, 1:])

    tt = t[1:-1]
    vel = _fd(centre, tt)
    acc = (centre(tt + 1e-3) - 2 * centre(tt) + centre(tt - 1e-3)) / 1e-6
    speed = np.hypot(vel[..., 0], vel[..., 1])
    np.testing.assert_allclose(a.speed[1:-1], speed, rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.accel[1:-1], (vel * acc).sum(-1) / speed, rtol=0, atol=1e-4)


@settings(max_examples=25, deadline=None)
@given(
    radius=st.floats(1.0, 20.0),
    link=st.floats(0.2, 1.5),
    speed=st.floats(0.1, 5.0),
    n=st.integers(1, 4),
)
def test_on_a_circle_every_agent_centre_circles_at_the_closed_form(radius, link, speed, n):
    """A chain on a circle of radius R: each centre circles at ρ = √(R² − L²/4), speed v ρ/R, no acceleration."""
    f = Formation.uniform(n, link + 0.2, 0.25, 0.1)
    path = CompositePath([CircularArc((0.0, 0.0), radius, 0.0, 6 * np.pi)])
    s0 = 2 * np.pi * radius * 2  # two turns in: every handle on the arc
    state = simulate(path, f, [0.0, 0.5], speed, s0=s0)
    a = agent_motion(handle_motion("c", path, state, f.labels("en")))
    rho = math.sqrt(radius**2 - link**2 / 4)
    np.testing.assert_allclose(np.hypot(a.x, a.y), rho, rtol=1e-12)
    np.testing.assert_allclose(a.speed, speed * rho / radius, rtol=1e-9)
    np.testing.assert_allclose(a.accel, 0.0, atol=1e-9 * speed**2)
    np.testing.assert_allclose(a.curvature, 1 / rho, rtol=1e-9)
    np.testing.assert_allclose(a.yaw_rate, speed / radius, rtol=1e-9)


def test_store_round_trip_is_bit_for_bit(tmp_path, turn):
    h = handle_motion("turnaround", turn.path, turn.state, F.labels("en"))
    p = tmp_path / "motion.npz"
    write_motion_store(p, [h], {"geodetic": {"lat_deg": 1.0}})
    (back,), meta = read_motion_store(p)
    assert meta == {"geodetic": {"lat_deg": 1.0}} and back.labels == h.labels and back.kind == "handle"
    for k in ("t", "x", "y", "heading", "speed", "accel", "curvature", "yaw_rate"):
        np.testing.assert_array_equal(getattr(back, k), getattr(h, k))


def _npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.zeros(3))
    return buf.getvalue()


@pytest.mark.parametrize("content", [b"not a zip", b"", _npy()], ids=["text", "empty", "npy"])
def test_store_that_is_not_ours_is_refused(tmp_path, content):
    p = tmp_path / "motion.npz"
    p.write_bytes(content)
    with pytest.raises(CoilpathError, match="not a motion store coilpath wrote"):
        read_motion_store(p)


def test_store_with_a_pickled_object_is_refused_not_loaded(tmp_path):
    p = tmp_path / "motion.npz"
    np.savez(p, meta=np.array([{"format": "coilpath-motion-1"}], dtype=object))
    with pytest.raises(CoilpathError, match="not a motion store"):
        read_motion_store(p)


def test_agents_only_from_handles():
    one = np.zeros((1, 1))
    tab = MotionTable("m", "agent", ("a",), np.zeros(1), *(one,) * 7)
    with pytest.raises(CoilpathError, match="table of handles"):
        agent_motion(tab)
