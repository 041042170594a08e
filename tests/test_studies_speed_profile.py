"""Tests of coilpath.studies.speed_profile: the time-optimal lead speed through the turn.

The acceptance checks of issue 13: an independent dense check of the schedule (the chain placed at
each instant from the lead's position alone, speeds and accelerations by finite differences of
positions), never slower than the constant speed and equal to it on a straight line, the contest
window strictly faster, toppra and the classic passes alike."""

import functools

import numpy as np
import pytest

from coilpath.budget import BudgetError
from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain
from coilpath.paths import CircularArc, CompositePath, LineSegment
from coilpath.studies.speed_profile import speed_profile, speed_profile_cost, time_optimal_profile
from coilpath.topp import InfeasibleProfileError
from coilpath.turn.geometry import s_curve
from coilpath.turn.traversal import chain_extent, turn_paths

HEAD = Formation(bench_dragon().bodies[:12])  # the echelon's front: the turn's peaks are there


@functools.lru_cache(maxsize=4)
def _head_profile(**kw):
    return speed_profile(HEAD, s_start=-5.0, s_end=40.0, **kw)


def _dense_check(result, formation, path, per_interval=6, h=1e-3):
    """The largest speed and |tangential|, |lateral| acceleration of any agent along the schedule.

    Independent of the profile's own formulas: the lead's position at each instant comes from the
    schedule, the chain is placed there, speeds are central differences of arc positions and of
    points, accelerations second differences (tangential: of arc positions; lateral: of points, on
    the path normal). Instants within 2h of a knot are left out (the lead's acceleration changes
    there, and a difference across it mixes both sides).
    """
    sch = result.schedule
    frac = (np.arange(per_interval) + 0.5) / per_interval
    t = (sch.t[:-1, None] + np.diff(sch.t)[:, None] * frac[None, :]).ravel()
    gap = np.minimum(np.abs(t[:, None] - sch.t[None, :]).min(axis=1), sch.duration - t)
    t = t[(gap > 2 * h) & (t > 2 * h)]
    s0, sp, sm = (sch.at(t + d)[0] for d in (0.0, h, -h))
    st0, stp, stm = (place_chain(path, formation, s) for s in (s0, sp, sm))
    speed_arc = (stp.s - stm.s) / (2 * h)
    speed_xy = np.linalg.norm(stp.xy - stm.xy, axis=-1) / (2 * h)
    tangential = (stp.s - 2 * st0.s + stm.s) / h**2
    acc = (stp.xy - 2 * st0.xy + stm.xy) / h**2
    normal = np.stack((-st0.tangent[..., 1], st0.tangent[..., 0]), axis=-1)
    lateral = (acc * normal).sum(axis=-1)
    return max(speed_arc.max(), speed_xy.max()), np.abs(tangential).max(), np.abs(lateral).max(), t.size


def _head_path():
    turn = s_curve(1.7)
    return turn_paths(turn, 5.0 + chain_extent(HEAD), 40.0 - turn.length + 5.0).path


@pytest.mark.parametrize(
    "limits",
    [{}, {"max_accel": 0.5}, {"max_accel": 0.5, "max_lateral_accel": 1.0}, {"max_lateral_accel": 0.8}],
    ids=["speed", "accel", "accel+lateral", "lateral"],
)
def test_no_agent_over_its_limits_between_the_knots(limits):
    r = _head_profile(**limits)
    vmax, tang, lat, n = _dense_check(r, HEAD, _head_path())
    assert n > 5 * r.schedule.s.size  # every interval sampled
    assert vmax <= 2.0 + 1e-6
    if "max_accel" in limits:
        assert tang <= limits["max_accel"] + 1e-4
    if "max_lateral_accel" in limits:
        assert lat <= limits["max_lateral_accel"] + 1e-4
    # The profile's own check at knots and midpoints agrees: nothing over.
    assert r.speed_excess_mps <= 1e-9 and r.accel_excess_mps2 <= 1e-9
    # And the limits bind: the fastest motion is on them somewhere.
    assert vmax > 2.0 - 1e-3 or tang > limits.get("max_accel", np.inf) - 1e-2 or lat > 0.7


def test_never_slower_than_the_constant_speed():
    for limits in ({}, {"max_accel": 0.5}, {"max_lateral_accel": 1.0}):
        r = _head_profile(**limits)
        assert r.time_s < r.constant_speed_time_s
        # The constant speed meets the same limits (a brute-force check on a fine grid of lead positions).
        path = _head_path()
        from coilpath.kinematics import speed_ratios

        s = np.linspace(-5.0, 40.0, 9001)
        rr = speed_ratios(path, place_chain(path, HEAD, s))
        v = r.constant_speed_mps
        assert np.abs(rr.ratio).max() * v <= 2.0 + 1e-9
        if "max_accel" in limits:
            assert np.abs(rr.slope).max() * v * v <= 0.5 + 1e-9
        if "max_lateral_accel" in limits:
            assert np.abs(rr.lateral(v)).max() <= 1.0 + 1e-9


@pytest.mark.parametrize("method", ["passes", "toppra"])
def test_a_straight_line_is_run_at_the_constant_speed(method):
    line = CompositePath([LineSegment((0.0, 0.0), (60.0, 0.0))])
    f = Formation.uniform(6, 2.0, 0.3, 0.2)
    r = time_optimal_profile(line, f, 20.0, 60.0, speed_limit=1.5, max_accel=0.3, ds=0.5, method=method)
    assert r.constant_speed_mps == pytest.approx(1.5, rel=1e-12)
    assert r.time_s == pytest.approx(40.0 / 1.5, rel=1e-8)  # toppra's LP tolerances: ~1e-9
    np.testing.assert_allclose(r.schedule.v, 1.5, rtol=1e-8)


def test_on_a_circle_every_agent_is_as_fast_as_the_lead():
    # On one arc every ratio is 1 and the lateral limit gives v = sqrt(a_lat R) exactly.
    arc = CompositePath([CircularArc((0.0, 0.0), 4.0, 0.0, 3 * np.pi)])
    f = Formation.uniform(3, 2.0, 0.3, 0.2)
    r = time_optimal_profile(arc, f, 10.0, 30.0, max_lateral_accel=0.25, ds=0.5)
    assert r.constant_speed_mps == pytest.approx(1.0, rel=1e-12)
    assert r.time_s == pytest.approx(20.0, rel=1e-12)
    assert set(r.binding) == {"lateral_accel"}


def test_toppra_and_the_passes_agree_on_the_turn():
    a = _head_profile(max_accel=0.5)
    b = _head_profile(max_accel=0.5, method="toppra")
    assert b.time_s == pytest.approx(a.time_s, rel=1e-7)
    np.testing.assert_allclose(b.schedule.v, a.schedule.v, rtol=1e-6, atol=1e-9)


def test_the_contest_window_is_strictly_faster_than_the_constant_speed():
    r = speed_profile(dt=None)  # the 223-agent echelon, −100…100 m, speed limit 2 m/s
    assert round(r.constant_speed_mps, 6) == 1.246266  # the max-lead-speed study's answer
    assert r.constant_speed_time_s == pytest.approx(200.0 / r.constant_speed_mps, rel=1e-12)
    assert r.time_s < r.constant_speed_time_s
    s = r.summary()
    assert s["saving_pct"] == pytest.approx(100 * (1 - r.time_s / r.constant_speed_time_s), rel=1e-12)
    assert s["max_agent_speed_mps"] <= 2.0 + 1e-9
    assert s["binding"][0]["constraint"] == "speed"
    assert sum(b["length_m"] for b in r.binding_lengths()) == pytest.approx(200.0, rel=1e-12)
    assert s["binding"] == r.binding_lengths()[:10]  # summary.json: the ten longest
    # The time is the schedule's: the sum of 2 Δs / (v_j + v_{j+1}).
    v, ds = r.schedule.v, np.diff(r.schedule.s)
    assert r.time_s == pytest.approx(float(np.sum(2 * ds / (v[:-1] + v[1:]))), rel=1e-12)


def test_the_result_carries_the_agents_motion_and_the_limit_curves():
    r = _head_profile(max_accel=0.5)
    st = r.state
    assert st.t[0] == 0.0 and st.t[-1] <= r.time_s
    np.testing.assert_allclose(st.speed[:, 0], r.schedule.at(st.t)[1], rtol=1e-12)
    assert np.abs(st.accel_tangential).max() <= 0.5 + 1e-6
    assert r.limit_speed.shape == (r.schedule.s.size, r.limit_agents.size) and r.limit_agents.size >= 1
    # The schedule never exceeds what a binding agent allows at a knot.
    assert np.all(r.schedule.v[:, None] <= r.limit_speed * (1 + 1e-9))
    rows = r.rows()
    assert len(rows) == r.schedule.s.size and rows[0]["binding"] in ("speed", "lateral_accel", "accel")


def test_start_and_end_speeds():
    r = _head_profile(max_accel=0.5, start_speed=0.0, end_speed=0.5)
    assert r.schedule.v[0] == 0.0 and r.schedule.v[-1] == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(InfeasibleProfileError):
        speed_profile(HEAD, s_start=-5.0, s_end=0.0, max_accel=0.1, start_speed=2.0, end_speed=0.0)


def test_bad_input_names_the_field():
    for kw, field in [
        ({"speed_limit": 0.0}, "speed_limit"),
        ({"max_accel": -1.0}, "max_accel"),
        ({"max_lateral_accel": float("nan")}, "max_lateral_accel"),
        ({"s_start": 10.0, "s_end": 10.0}, "s_end"),
        ({"ds": 0.0}, "ds"),
        ({"start_speed": -1.0}, "start_speed"),
        ({"method": "bobrow"}, "method"),
    ]:
        with pytest.raises(InputError, match=field):
            speed_profile_cost(**kw)
        with pytest.raises(InputError, match=field):
            speed_profile(HEAD, **kw)
    with pytest.raises(InputError, match="ds"):
        speed_profile_cost(ds=1e-6)  # ~2e8 knots
    with pytest.raises(BudgetError, match="ds"):
        speed_profile(ds=2e-4)  # a million knots × 224 handles: over the budget, refused first


def test_the_command_writes_the_schedule_the_motion_and_the_summary(tmp_path, capsys):
    import csv
    import json

    from coilpath.cli import main
    from coilpath.kinematics import LeadSchedule

    sc = tmp_path / "head.toml"
    sc.write_text('[formation]\nbodies = [{ count = 1, length = 3.41, width = 0.3, hole = 0.275 },'
                  ' { count = 11, length = 2.2, width = 0.3, hole = 0.275 }]\n', encoding="utf-8")  # fmt: skip
    out = tmp_path / "out"
    args = ["speed-profile", str(sc), "--max-accel", "0.5", "--start", "-5", "--end", "40", "--out", str(out)]
    assert main([*args, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["speed_profile"]
    r = _head_profile(max_accel=0.5)  # the same study through the library
    assert summary["time_s"] == pytest.approx(r.time_s, rel=1e-12)
    assert summary["constant_speed_time_s"] == pytest.approx(r.constant_speed_time_s, rel=1e-12)
    assert summary["max_agent_accel_mps2"] <= 0.5 + 1e-9
    with open(out / "speed_profile.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t_s", "s_m", "lead_speed_mps", "lead_accel_mps2", "binding", "agent", "slack"]
    # The CSV (6 decimals) is the schedule: rebuilt from its speeds, it has the summary's time.
    sch = LeadSchedule.from_speeds([float(x["s_m"]) for x in rows], [float(x["lead_speed_mps"]) for x in rows])
    assert sch.duration == pytest.approx(summary["time_s"], rel=1e-5)
    assert float(rows[-1]["t_s"]) == pytest.approx(summary["time_s"], abs=1e-6)
    with open(out / "speed_profile_motion.csv", encoding="utf-8") as fh:
        motion = list(csv.DictReader(fh))
    assert len(motion) == r.state.n_times * HEAD.n_handles
    assert max(float(m["speed_mps"]) for m in motion) <= 2.0 + 1e-6
    # Bad input: one line, exit 2, naming the flag.
    assert main([*args[:2], "--max-lateral-accel", "0", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coilpath: error: --max-lateral-accel")
