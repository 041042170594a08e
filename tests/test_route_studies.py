"""The path-general studies on a route: agility, the time-optimal speed profile and the collision probability,
each against an independent computation, and all of them through ``coilpath run`` on the shipped square site."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.cli import main
from coilpath.errors import InputError
from coilpath.formation import Formation
from coilpath.kinematics import place_chain, simulate
from coilpath.paths import route_path, with_leads
from coilpath.runner.stages import STUDY_STAGES, Run, RunReport
from coilpath.scenario import load_scenario
from coilpath.studies import agility, collision_probability_peak, speed_profile, speed_profile_cost, trajectory
from coilpath.studies.route import lead_in, route_with_lead_in
from coilpath.viewer import read_viewer_document

SQUARE = Path(__file__).resolve().parents[1] / "scenarios" / "square_route.toml"
FORMATION = Formation.uniform(4, 2.0, 0.3, 0.25)


def _route(legs) -> dict:
    """Waypoints of a zigzag — each leg ``(turn (rad), sense ±1, length (m))`` — smoothed by clothoid fillets
    (G2: every quantity continuous)."""
    pts, heading, p = [[0.0, 0.0]], 0.0, np.zeros(2)
    for turn, sense, length in legs:
        heading += turn * sense
        p = p + length * np.array([np.cos(heading), np.sin(heading)])
        pts.append(p.tolist())
    return {"waypoints": pts, "method": "clothoid", "min_turn_radius": 4.0, "transition_length": 3.0}


def _random_route(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    return _route([(rng.uniform(0.4, 1.2), rng.choice([-1.0, 1.0]), rng.uniform(18.0, 26.0)) for _ in range(4)])


#: Random zigzags of 2-4 legs (hypothesis).
LEGS = st.lists(
    st.tuples(st.floats(0.4, 1.2), st.sampled_from([-1.0, 1.0]), st.floats(18.0, 26.0)), min_size=2, max_size=4
)


def _fd_quantities(path, formation, t, v, h=1e-3):
    """Speed, |tangential| and |lateral| accelerations (handles) and |yaw rate| (bodies) at times ``t`` by central
    finite differences of positions placed at ``s = v t ± h v`` (place_chain only: no speed ratios)."""
    t = np.asarray(t, dtype=float)
    xy = [place_chain(path, formation, v * (t + d)).xy for d in (-h, 0.0, h)]
    vel = (xy[2] - xy[0]) / (2 * h)
    acc = (xy[2] - 2 * xy[1] + xy[0]) / h**2
    speed = np.hypot(vel[..., 0], vel[..., 1])
    tangential = np.abs((vel * acc).sum(-1)) / speed
    lateral = np.abs(vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]) / speed
    ang = [np.arctan2(*(q[:, :-1] - q[:, 1:]).transpose(2, 0, 1)[::-1]) for q in (xy[0], xy[2])]
    yaw = np.abs(np.angle(np.exp(1j * (ang[1] - ang[0])))) / (2 * h)
    return {"speed": speed, "accel": tangential, "lateral_accel": lateral, "yaw_rate": yaw}


@settings(max_examples=6, deadline=None)
@given(legs=LEGS)
def test_agility_on_a_random_route_matches_finite_differences_of_positions(legs):
    path = route_with_lead_in(_route(legs), FORMATION)
    v, dt = 1.3, 0.25
    t_end = float(np.floor(0.8 * path.s_max / v))
    res = agility(FORMATION, path=path, lead_speed=v, t_start=0.0, t_end=t_end, dt=dt, max_lateral_accel=0.3)
    t = np.arange(0.0, t_end + 1e-9, dt)
    fd = _fd_quantities(path, FORMATION, t, v)
    dense_t = np.arange(0.0, t_end + 1e-9, 0.01)
    dense = _fd_quantities(path, FORMATION, dense_t, v)
    for name, p in res.peaks.items():
        # Each agent's peak at the instants: the finite differences' largest there (h² ~ 1e-6; positions to ~1e-14 m).
        np.testing.assert_allclose(p.value, fd[name].max(axis=0), rtol=1e-5, atol=1e-6, err_msg=name)
        # The overall peak, refined between instants: never below a dense grid's (0 … 8e-4 above the 0.01 s grid
        # on 40 random routes), and the finite differences' value at its time for its agent (to 1.5e-4 measured:
        # at a peak on a clothoid's end, where dκ/ds jumps, the differences average over ±h).
        assert p.peak >= dense[name].max() * (1 - 1e-9), (name, p.peak, dense[name].max())
        at = _fd_quantities(path, FORMATION, [p.overall[2]], v)[name][0, p.agent]
        assert p.peak == pytest.approx(at, rel=1e-3, abs=1e-6), name
    lat = res.peaks["lateral_accel"]
    assert lat.holds == (lat.peak <= 0.3)
    assert res.min_radius_m >= 4.0 - 1e-9  # the smoothing's minimum turn radius, honoured


def test_agility_on_a_path_refuses_a_turn_and_a_window_off_the_route():
    path = route_with_lead_in({"segments": [{"kind": "line", "length": 10.0}]}, FORMATION)
    from coilpath.turn.geometry import s_curve

    with pytest.raises(InputError, match=r"^turn = "):
        agility(FORMATION, path=path, turn=s_curve(1.7), t_start=0.0, t_end=5.0)
    with pytest.raises(InputError, match=r"^t_end = 50\.0 is out of range: allowed a time at which the lead"):
        agility(FORMATION, path=path, t_start=0.0, t_end=50.0, dt=1.0)


def test_the_speed_profile_on_a_route_beats_constant_speed_and_meets_its_limits_between_knots():
    route = _random_route(5)
    path = route_with_lead_in(route, FORMATION)
    limits = {"speed_limit": 2.0, "max_accel": 0.4, "max_lateral_accel": 0.5}
    s_b = 0.9 * path.s_max
    res = speed_profile(FORMATION, path=path, **limits, s_start=0.0, s_end=s_b, ds=0.5, dt=None)
    assert res.window_m == (0.0, s_b)
    assert res.time_s <= res.constant_speed_time_s * (1 + 1e-9)
    # The constant-speed reference: the finite differences' peaks over a dense grid at unit lead speed.
    dense = _fd_quantities(path, FORMATION, np.linspace(0.0, s_b, 4001), 1.0)
    vc = min(
        2.0 / dense["speed"].max(), np.sqrt(0.4 / dense["accel"].max()), np.sqrt(0.5 / dense["lateral_accel"].max())
    )
    assert vc * (1 - 1e-3) <= res.constant_speed_mps <= vc * (1 + 1e-6)  # its peaks refined between samples
    # Along the schedule, densely in time: every handle's speed and accelerations from positions alone.
    sch = res.schedule
    h, full = 1e-3, with_leads(path, 20.0, 10.0)
    t = np.linspace(h, sch.duration - h, 6001)
    # The lead's s(t) from the schedule, then positions alone (place_chain) and their finite differences.
    xy = [place_chain(full, FORMATION, simulate(full, FORMATION, t + d, schedule=sch).s[:, 0]).xy for d in (-h, 0, h)]
    vel = (xy[2] - xy[0]) / (2 * h)
    acc = (xy[2] - 2 * xy[1] + xy[0]) / h**2
    speed = np.hypot(vel[..., 0], vel[..., 1])
    lateral = np.abs(vel[..., 0] * acc[..., 1] - vel[..., 1] * acc[..., 0]) / speed
    tangential = np.abs((vel * acc).sum(-1)) / speed
    assert speed.max() <= 2.0 * (1 + 1e-9)  # 3e-12 measured
    assert lateral.max() <= 0.5 * (1 + 1e-6)
    assert tangential.max() <= 0.4 * (1 + 1e-6)  # 7e-8 measured: the differences' truncation at h = 1 ms
    assert res.speed_excess_mps <= 1e-9 and res.accel_excess_mps2 <= 1e-9


@settings(max_examples=4, deadline=None)
@given(legs=LEGS, v_max=st.floats(1.0, 3.0), a_lat=st.floats(0.2, 1.0))
def test_the_speed_profile_on_random_routes_is_no_slower_than_constant_speed_and_keeps_its_limits(legs, v_max, a_lat):
    path = route_with_lead_in(_route(legs), FORMATION)
    res = speed_profile(
        FORMATION, path=path, speed_limit=v_max, max_lateral_accel=a_lat, s_start=0.0, s_end=path.s_max, ds=1.0, dt=None
    )
    assert res.time_s <= res.constant_speed_time_s * (1 + 1e-9)
    assert res.max_agent_speed_mps <= v_max * (1 + 1e-9) and res.max_agent_lateral_accel_mps2 <= a_lat * (1 + 1e-9)
    assert res.speed_excess_mps <= 1e-9 and res.accel_excess_mps2 <= 1e-9


def test_the_speed_profile_on_a_straight_route_is_the_speed_limit():
    path = route_with_lead_in({"segments": [{"kind": "line", "length": 30.0}]}, FORMATION)
    res = speed_profile(FORMATION, path=path, s_start=0.0, s_end=30.0, ds=1.0, dt=None)
    assert res.time_s == pytest.approx(15.0, rel=1e-12) and res.constant_speed_mps == pytest.approx(2.0, rel=1e-12)
    assert speed_profile_cost(FORMATION, path=path, s_start=0.0, s_end=30.0, ds=1.0).seconds < 1.0


def test_the_probability_bound_on_a_route_is_at_least_its_monte_carlo():
    # Wide bodies round a hairpin of radius 2.6 m: the chain's inner corners pass within 0.13 m (tighter,
    # the bound saturates at 1; the hairpin of 1.5 m is the route_contact example's contact).
    f = Formation.uniform(10, 2.0, 1.9, 0.2)
    hairpin = {"segments": [{"kind": "line", "length": 5}, {"kind": "arc", "radius": 2.6, "angle": 180},
               {"kind": "line", "length": 30}]}  # fmt: skip
    path = route_path(hairpin, lead_in=17.0)
    st = trajectory(f, path=path, t_start=6.0, t_end=16.0, dt=0.1).state
    peak = collision_probability_peak(st, f, 0.05, n_samples=4000, seed=1)
    _, hi = peak.mc_ci95  # the bound holds for the true probability: above the estimate's whole 95 % interval
    assert 0.0 < peak.mc_probability and hi <= peak.peak_bound < 1.0  # 0.005 (CI 0.003-0.008) <= 0.593 measured
    assert 6.0 <= peak.at_time_s <= 16.0 and peak.bodies[1] - peak.bodies[0] >= 2  # non-neighbours, in the window


def _small_square(tmp_path: Path) -> Path:
    """The shipped site as shipped (agility, speed profile and probability enabled) over shorter windows."""
    text = re.sub(r"(?m)^t_end = .*$", "t_end = 12.0", SQUARE.read_text(encoding="utf-8"))
    text = text.replace("s_end = 180.0", "s_end = 20.0").replace("sigma = 0.05", "sigma = 0.05\nsamples = 500")
    f = tmp_path / "square.toml"
    f.write_text(text + "\n[outputs]\nfigures = false\nviewer = false\n", encoding="utf-8")
    return f


def test_the_square_site_runs_agility_speed_profile_and_probability(tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(_small_square(tmp_path)), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert set(summary["route"]["skipped"]) == {"min_pitch", "turnaround"}
    sc = load_scenario(SQUARE)
    formation = sc.build_formation()
    path = route_path(sc.route, lead_in=lead_in(formation))
    limits = {"speed_limit": 2.0, "max_accel": 0.3, "max_lateral_accel": 0.5}
    ag = agility(formation, path=path, lead_speed=1.5, t_start=0.0, t_end=12.0, dt=0.5, **limits)
    assert summary["agility"]["window_s"] == [0.0, 12.0]
    for name, p in ag.peaks.items():
        assert summary["agility"]["peaks"][name]["peak"] == pytest.approx(p.peak, rel=1e-12)
    sp = speed_profile(formation, path=path, **limits, s_start=0.0, s_end=20.0, ds=0.5, dt=1.0)
    assert summary["speed_profile"]["time_s"] == pytest.approx(sp.time_s, rel=1e-12)
    st = trajectory(formation, path=path, lead_speed=1.5, t_start=0.0, t_end=12.0, dt=0.5).state
    cp = collision_probability_peak(st, formation, 0.05, n_samples=500)
    assert summary["collision_probability"]["peak_bound"] == pytest.approx(cp.peak_bound, rel=1e-12)
    for name in ("agility.csv", "speed_profile.csv", "collision_probability.csv"):
        assert (out / name).is_file()


@pytest.mark.parametrize(("command", "key"), [("agility", "agility"), ("speed-profile", "speed_profile")])
def test_the_study_commands_run_on_the_route(tmp_path, command, key):
    out = tmp_path / "out"
    assert main([command, str(_small_square(tmp_path)), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    # The study alone on the route: [space] (motion auto) is not checked, the command computes no motion.
    assert {"route", key} <= set(summary) and "trajectory" not in summary and "space_clearance" not in summary


def test_the_viewer_of_a_route_is_labelled_the_route_and_draws_its_site_not_the_turning_circle(tmp_path):
    sc = load_scenario(SQUARE)
    formation = sc.build_formation()
    path = route_path(sc.route, lead_in=lead_in(formation))
    results = {"trajectory": trajectory(formation, path=path, lead_speed=1.5, t_start=0.0, t_end=6.0, dt=0.5)}
    stage = dict((name, fn) for name, _, fn in STUDY_STAGES)["viewer"]  # the run's viewer stage, without figures
    stage(Run(sc, formation, tmp_path, RunReport(), results))
    (scene,) = read_viewer_document(tmp_path / "viewer.html")["scenes"]
    assert scene["name"] == "route" and "coil" not in scene["title"] and scene["turn_radius"] is None
    boundary, obstacle = scene["outlines"]
    assert len(boundary) == len(sc.space.boundary) and len(obstacle) == len(sc.space.obstacles[0])
    assert scene["extent"] == [-42.0, 56.0, -6.0, 56.0]  # the site, no 4.5 m circle about the origin
    # With a circular [space] the circle is drawn, as the turning area is on the paper's manoeuvre.
    stage(Run(sc.with_overrides({"space": {"circle": 80.0}}), formation, tmp_path, RunReport(), results))
    (scene,) = read_viewer_document(tmp_path / "viewer.html")["scenes"]
    assert scene["turn_radius"] == 80.0 and scene["outlines"] == [] and scene["extent"][0] == -80.0
