"""Bad arguments to the library: every one is a CoilpathError naming the argument, never a raw
numpy/scipy/numba error, a NaN result or a RuntimeWarning; and the runaway inputs of issue 10
are refused fast, before anything big is allocated."""

from __future__ import annotations

import importlib
import math
import time
import tracemalloc
import warnings

import numpy as np
import pytest

from coilpath import collision as col
from coilpath import kinematics as kin
from coilpath import paths as pth
from coilpath import studies as S
from coilpath.budget import BudgetError, Cost, limit
from coilpath.errors import CoilpathError, InputError, PlacementError
from coilpath.formation import Body, Formation, bench_dragon, handle_labels
from coilpath.studies.min_pitch import time_to_radius
from coilpath.turn import geometry as ta

# The module, not the function of the same name that coilpath.turn exports.
trv = importlib.import_module("coilpath.turn.traversal")

NAN, INF = math.nan, math.inf
F = Formation([Body(2.0, 0.3, 0.2)] * 6)  # links of 1.6 m
PATH = pth.inward_spiral(0.55, 40.0, 20.0)
LINE = pth.CompositePath([pth.LineSegment((0.0, 0.0), (30.0, 0.0))])
ST = kin.place_chain(PATH, F, [0.0, 1.0, 2.0])
XY = ST.xy
TURN = ta.s_curve(1.7)
TP = trv.turn_paths(TURN, 20.0, 20.0)
RECT = col.body_corners(ST, F)[0, :2]  # two rectangles, shape (2, 4, 2)


def _cases():
    """``(id, call, field)``: a bad call and the argument its error must name (None: any coilpath error)."""
    c = []

    def add(name, fn, field=None):
        c.append(pytest.param(fn, field, id=name))

    # -- paths: spiral arc length ------------------------------------------------------------
    for v, tag in ((NAN, "nan"), (INF, "inf"), (-1.0, "negative"), (True, "bool"), ("1", "string")):
        add(f"spiral_arc_length-phi-{tag}", lambda v=v: pth.spiral_arc_length(v, 0.1), "phi")
        add(f"spiral_arc_length-b-{tag}", lambda v=v: pth.spiral_arc_length(1.0, v), "b")
        add(f"spiral_arc_length_inverse-s-{tag}", lambda v=v: pth.spiral_arc_length_inverse(v, 0.1), "s")
    add("spiral_arc_length-b-zero", lambda: pth.spiral_arc_length(1.0, 0.0), "b")
    add("spiral_arc_length-phi-huge", lambda: pth.spiral_arc_length(1e200, 0.1), "phi")
    add("spiral_arc_length-phi-ragged", lambda: pth.spiral_arc_length([[1.0], [1.0, 2.0]], 0.1), "phi")
    add("spiral_arc_length_inverse-s-huge", lambda: pth.spiral_arc_length_inverse(1e308, 1e-300), "s")
    add("spiral_resolution-pitch-zero", lambda: pth.spiral_resolution(0.0, 1.0), "pitch")
    add("spiral_resolution-theta-nan", lambda: pth.spiral_resolution(0.5, NAN), "theta")
    # -- paths: segments ---------------------------------------------------------------------
    for v, tag in ((NAN, "nan"), (0.0, "zero"), (-1.0, "negative"), (True, "bool"), ("0.55", "string")):
        add(f"ArchimedeanSpiral-pitch-{tag}", lambda v=v: pth.ArchimedeanSpiral(v, 10.0, 0.0), "pitch")
        add(f"CircularArc-radius-{tag}", lambda v=v: pth.CircularArc((0.0, 0.0), v, 0.0, 1.0), "radius")
    add("ArchimedeanSpiral-theta-inf", lambda: pth.ArchimedeanSpiral(0.5, INF, 0.0), "theta_start")
    add("ArchimedeanSpiral-theta-huge", lambda: pth.ArchimedeanSpiral(1e300, 1e300, 0.0), "theta_start")
    add("ArchimedeanSpiral-zero-length", lambda: pth.ArchimedeanSpiral(0.5, 3.0, 3.0), "theta_end")
    add(
        "ArchimedeanSpiral-clockwise-string", lambda: pth.ArchimedeanSpiral(0.5, 3.0, 0.0, clockwise="yes"), "clockwise"
    )
    add("ArchimedeanSpiral-inside-centre", lambda: pth.ArchimedeanSpiral(0.5, 3.0, -1.0), "theta_end")
    add("CircularArc-centre-short", lambda: pth.CircularArc((0.0,), 1.0, 0.0, 1.0), "center")
    add("CircularArc-centre-nan", lambda: pth.CircularArc((NAN, 0.0), 1.0, 0.0, 1.0), "center.x")
    add("CircularArc-centre-string", lambda: pth.CircularArc("ab", 1.0, 0.0, 1.0), "center")
    add("CircularArc-sweep-zero", lambda: pth.CircularArc((0.0, 0.0), 1.0, 0.0, 0.0), "sweep")
    add("CircularArc-length-inf", lambda: pth.CircularArc((0.0, 0.0), 1e308, 0.0, 10.0), "sweep")
    add("LineSegment-same-points", lambda: pth.LineSegment((1.0, 1.0), (1.0, 1.0)), "end_point")
    add("LineSegment-inf", lambda: pth.LineSegment((0.0, 0.0), (INF, 0.0)), "end_point.x")
    add("LineSegment-overflow", lambda: pth.LineSegment((-1e308, 0.0), (1e308, 0.0)), "end_point")
    add("LineSegment-bool", lambda: pth.LineSegment((True, 0.0), (1.0, 0.0)), "start_point.x")
    # -- paths: composite paths --------------------------------------------------------------
    add("CompositePath-empty", lambda: pth.CompositePath([]), "segments")
    add("CompositePath-not-segments", lambda: pth.CompositePath([1.0, 2.0]), "segments[0]")
    add("CompositePath-one-segment-not-a-list", lambda: pth.CompositePath(LINE.segments[0]), "segments")
    add("CompositePath-s_start-nan", lambda: pth.CompositePath(LINE.segments, s_start=NAN), "s_start")
    add("CompositePath-s_start-bool", lambda: pth.CompositePath(LINE.segments, s_start=True), "s_start")
    add(
        "CompositePath-gap",
        lambda: pth.CompositePath([pth.LineSegment((0, 0), (1, 0)), pth.LineSegment((2, 0), (3, 0))]),
        "segments[1]",
    )
    add("point-nan", lambda: LINE.point(NAN))
    add("point-off-path", lambda: LINE.point(31.0))
    add("point-string", lambda: LINE.point("a"), "s")
    add("point-bool-array", lambda: LINE.point(np.array([True, False])), "s")
    add("tangent-inf", lambda: LINE.tangent([0.0, INF]))
    add("curvature-huge", lambda: PATH.curvature(1e300))
    add("locate-object", lambda: LINE.locate([object()]), "s")
    add("sample-one", lambda: LINE.sample(1), "n")
    add("sample-float", lambda: LINE.sample(2.5), "n")
    add("sample-huge", lambda: LINE.sample(10**15), "n")
    add("segment-point-off", lambda: LINE.segments[0].point(-1.0))
    add("segment-point-nan", lambda: LINE.segments[0].point(NAN), "u")
    for kw, field in (
        ({"pitch": -0.5}, "pitch"),
        ({"theta_lead": NAN}, "theta_lead"),
        ({"theta_lead": 1e200}, "theta_lead"),
        ({"trail": -1.0}, "trail"),
        ({"trail": 1e308}, "trail"),
        ({"r0": INF}, "r0"),
        ({"clockwise": 1}, "clockwise"),
        ({"theta_end": 50.0}, "theta_end"),
    ):
        args = {"pitch": 0.55, "theta_lead": 40.0, "trail": 10.0} | kw
        add(f"inward_spiral-{field}-{next(iter(kw.values()))}", lambda a=args: pth.inward_spiral(**a), field)
    # -- formation ---------------------------------------------------------------------------
    for v, tag in ((NAN, "nan"), (-1.0, "negative"), (True, "bool"), ("2", "string"), (INF, "inf")):
        add(f"Body-length-{tag}", lambda v=v: Body(v, 0.3, 0.1), "body.length")
        add(f"Body-width-{tag}", lambda v=v: Body(2.0, v, 0.1), "body.width")
    add("Body-hole-half", lambda: Body(2.0, 0.3, 1.0), "body.hole")
    add("Formation-empty", lambda: Formation([]), "formation.bodies")
    add("Formation-not-bodies", lambda: Formation([1.0]), "formation.bodies[0]")
    add("Formation-not-a-sequence", lambda: Formation(3), "formation.bodies")
    add("from_runs-empty", lambda: Formation.from_runs([]), "formation.bodies")
    add("from_runs-count-bool", lambda: Formation.from_runs([(True, 2.0, 0.3, 0.2)]), "formation.bodies[0].count")
    add("from_runs-count-zero", lambda: Formation.from_runs([(0, 2.0, 0.3, 0.2)]), "formation.bodies[0].count")
    add("from_runs-count-fraction", lambda: Formation.from_runs([(2.5, 2.0, 0.3, 0.2)]), "formation.bodies[0].count")
    add("from_runs-count-huge", lambda: Formation.from_runs([(10**13, 2.0, 0.3, 0.2)]), "formation.bodies[0].count")
    add(
        "from_runs-total-huge",
        lambda: Formation.from_runs([(10**12, 2.0, 0.3, 0.2)] * 2),
        "formation.bodies",
    )
    add("from_runs-length-string", lambda: Formation.from_runs([(3, "2", 0.3, 0.2)]), "formation.bodies[0].length")
    add("from_runs-short-run", lambda: Formation.from_runs([(3, 2.0, 0.3)]), "formation.bodies[0]")
    add("from_runs-hole-nan", lambda: Formation.from_runs([(1, 2.0, 0.3, 0.1), (3, 2.0, 0.3, NAN)]), None)
    add("uniform-zero", lambda: Formation.uniform(0, 1.0, 0.2, 0.1), "formation.n_bodies")
    add("uniform-bool", lambda: Formation.uniform(True, 1.0, 0.2, 0.1), "formation.n_bodies")
    add("sub-out-of-range", lambda: F.sub(7), "start")
    add("sub-empty", lambda: F.sub(2, 2), "stop")
    add("labels-lang", lambda: F.labels("fr"), "lang")
    add("handle_labels-zero", lambda: handle_labels(0), "n_bodies")
    add("handle_labels-float", lambda: handle_labels(2.5), "n_bodies")
    add("links-over-budget", lambda: _with_budget(lambda: Formation.from_runs([(10**9, 2.0, 0.3, 0.2)]).links))
    # -- kinematics --------------------------------------------------------------------------
    for kw, field in (
        ((NAN, 1.0, 0.1), "t_start"),
        ((0.0, INF, 0.1), "t_end"),
        ((0.0, 1.0, 0.0), "dt"),
        ((0.0, 1.0, -1.0), "dt"),
        ((0.0, 1.0, True), "dt"),
        ((0.0, 1.0, "0.1"), "dt"),
        ((2.0, 1.0, 0.1), "t_end"),
        ((0.0, 300.0, 1e-9), "dt"),
        ((0.0, 1.0, 1e-300), "dt"),
        ((-1e308, 1e308, 1.0), "dt"),
    ):
        add(f"time_grid-{field}-{kw}", lambda a=kw: kin.time_grid(*a), field)
    add("place_chain-path-type", lambda: kin.place_chain("path", F, [0.0]), "path")
    add("place_chain-formation-type", lambda: kin.place_chain(PATH, [Body(2.0, 0.3, 0.2)], [0.0]), "formation")
    add("place_chain-s_lead-nan", lambda: kin.place_chain(PATH, F, [0.0, NAN]), "s_lead")
    add("place_chain-s_lead-2d", lambda: kin.place_chain(PATH, F, np.zeros((2, 2))), "s_lead")
    add("place_chain-s_lead-string", lambda: kin.place_chain(PATH, F, ["a"]), "s_lead")
    add("place_chain-s_lead-bool", lambda: kin.place_chain(PATH, F, [True]), "s_lead")
    add("place_chain-s_lead-off-path", lambda: kin.place_chain(PATH, F, [1e9]))
    add("place_chain-lead_speed-nan", lambda: kin.place_chain(PATH, F, [0.0], lead_speed=NAN), "lead_speed")
    add("place_chain-lead_speed-negative", lambda: kin.place_chain(PATH, F, [0.0], lead_speed=-1.0), "lead_speed")
    add("place_chain-lead_speed-zero", lambda: kin.place_chain(PATH, F, [0.0], lead_speed=0.0), "lead_speed")
    add("place_chain-lead_speed-bool", lambda: kin.place_chain(PATH, F, [0.0], lead_speed=True), "lead_speed")
    add("place_chain-lead_speed-shape", lambda: kin.place_chain(PATH, F, [0.0, 1.0], lead_speed=[1.0]), "lead_speed")
    add(
        "place_chain-lead_speed-array-negative",
        lambda: kin.place_chain(PATH, F, [0.0, 1.0], lead_speed=[1.0, -1.0]),
        "lead_speed",
    )
    add("place_chain-t-shape", lambda: kin.place_chain(PATH, F, [0.0, 1.0], t=[0.0]), "t")
    add("place_chain-t-inf", lambda: kin.place_chain(PATH, F, [0.0], t=[INF]), "t")
    add("place_chain-path-ends", lambda: kin.place_chain(LINE, F, [3.0]), None)
    add("place_chain-over-budget", lambda: _with_budget(lambda: kin.place_chain(PATH, F, np.zeros(10**5))), "s_lead")
    add("simulate-t-2d", lambda: kin.simulate(PATH, F, np.zeros((2, 3))), "t")
    add("simulate-t-nan", lambda: kin.simulate(PATH, F, [NAN]), "t")
    add("simulate-t-overflow", lambda: kin.simulate(PATH, F, [1e308], lead_speed=10.0), "t")
    add("simulate-s0-nan", lambda: kin.simulate(PATH, F, [0.0], s0=NAN), "s0")
    add("simulate-lead_speed-string", lambda: kin.simulate(PATH, F, [0.0], lead_speed="1"), "lead_speed")
    far = pth.inward_spiral(0.55, 2 * math.pi * 2e8, 10.0)
    add("place_chain-unresolvable-path", lambda: kin.place_chain(far, F, [0.0]))
    # -- collision (the rectangle functions are coilpath.geometry's, re-exported) -------------
    add("body_frames-xy-nan", lambda: col.body_frames(np.full((1, 7, 2), NAN), F), "xy")
    add("body_frames-xy-shape", lambda: col.body_frames(np.zeros((1, 7, 3)), F), "xy")
    add("body_frames-handles", lambda: col.body_frames(np.zeros((1, 5, 2)), F), "xy")
    add("body_frames-formation", lambda: col.body_frames(XY, "F"), "formation")
    add("check_state-formation", lambda: col.check_state(XY, "F"), "formation")
    add("check_state-handles", lambda: col.check_state(np.zeros((1, 5, 2)), F), "state.xy")
    add("check_state-4d", lambda: col.check_state(np.zeros((1, 1, 7, 2)), F), "state")
    add("pair_separations-horizon", lambda: col.pair_separations(XY, F, 0.0), "horizon")
    add("pair_separations-state-nan", lambda: col.pair_separations(np.full((1, 7, 2), NAN), F), "state")
    add("body_corners-coincident", lambda: col.body_corners(np.zeros((1, 7, 2)), F))
    add("rectangle_params-shape", lambda: col.rectangle_params(np.zeros((3, 2))), "corners")
    add("rectangle_params-degenerate", lambda: col.rectangle_params(np.zeros((4, 2))), "corners")
    add("rectangle_params-nan", lambda: col.rectangle_params(np.full((4, 2), NAN)), "corners")
    add("separation-broadcast", lambda: col.separation(RECT, np.stack([RECT[0]] * 3)), "B")
    add("separation-string", lambda: col.separation("A", RECT), "corners")
    add("candidate_pairs-centre-shape", lambda: col.candidate_pairs(np.zeros((3, 2)), np.ones(3)), "centre")
    add("candidate_pairs-radius-shape", lambda: col.candidate_pairs(np.zeros((2, 3, 2)), np.ones(4)), "radius")
    add("candidate_pairs-radius-negative", lambda: col.candidate_pairs(np.zeros((2, 3, 2)), -np.ones(3)), "radius")
    add("candidate_pairs-reach-nan", lambda: col.candidate_pairs(np.zeros((2, 3, 2)), np.ones(3), NAN), "reach")
    add("candidate_pairs-centre-nan", lambda: col.candidate_pairs(np.full((2, 3, 2), NAN), np.ones(3)), "centre")
    add("pair_separation-index-range", lambda: col.pair_separation(ST, F, [0], [9]), "j")
    add("pair_separation-index-negative", lambda: col.pair_separation(ST, F, [-1], [3]), "i")
    add("pair_separation-index-fraction", lambda: col.pair_separation(ST, F, [0.5], [3]), "i")
    add("pair_separation-index-bool", lambda: col.pair_separation(ST, F, [True], [3]), "i")
    add("pair_separation-shapes", lambda: col.pair_separation(ST, F, [0, 1], [3]), "j")
    add("pair_separation-t_index", lambda: col.pair_separation(ST, F, [0], [3], [5]), "t_index")
    for v, tag in ((NAN, "nan"), (-1.0, "negative"), (0.0, "zero"), (True, "bool"), ("1", "string")):
        add(f"clearance-horizon-{tag}", lambda v=v: col.clearance(ST, F, horizon=v), "horizon")
    add("clearance-chunk-zero", lambda: col.clearance(ST, F, chunk=0), "chunk")
    add("clearance-chunk-bool", lambda: col.clearance(ST, F, chunk=True), "chunk")
    add("clearance-state-nan", lambda: col.clearance(np.full((2, 7, 2), NAN), F), "state")
    add("clearance-state-4d", lambda: col.clearance(np.zeros((1, 2, 7, 2)), F), "state")
    add("clearance-state-string", lambda: col.clearance("xy", F), "state")
    many = np.broadcast_to(XY[:1], (10**7, 7, 2))  # ten million times, no memory (a view)
    add("clearance-over-budget", lambda: _with_budget(lambda: col.clearance(many, F)), "state")
    add("clearance_all_pairs-handles", lambda: col.clearance_all_pairs(np.zeros((1, 3, 2)), F), "state.xy")
    add("clearance_chunked-t-nan", lambda: col.clearance_chunked(PATH, F, [NAN]), "t")
    add("clearance_chunked-chunk", lambda: col.clearance_chunked(PATH, F, [0.0], chunk=-1), "chunk")
    add("clearance_chunked-formation", lambda: col.clearance_chunked(PATH, None, [0.0]), "formation")
    add("clearance_chunked-over-budget", lambda: _with_budget(lambda: col.clearance_chunked(PATH, F, np.zeros(10**6))))
    add("quaternion_z_rotation-nan", lambda: col.quaternion_z_rotation([NAN]), "phi")
    add("quaternion_z_rotation-string", lambda: col.quaternion_z_rotation("a"), "phi")
    add("pointset_grid-density-zero", lambda: col.pointset_grid(F, 0.0), "density")
    add("pointset_grid-density-nan", lambda: col.pointset_grid(F, NAN), "density")
    add("pointset_grid-density-none", lambda: col.pointset_grid(F, None), "density")
    add("pointset_grid-density-huge", lambda: col.pointset_grid(F, 1e9), "density")
    add("pointset_grid-nx-one", lambda: col.pointset_grid(F, nx=1, ny=3), "nx")
    add("pointset_grid-nx-bool", lambda: col.pointset_grid(F, nx=True, ny=3), "nx")
    add("pointset_grid-layout", lambda: col.pointset_grid(F, layout="grid"), "layout")
    add("pointset_grid-formation", lambda: col.pointset_grid([Body(1, 1, 0)]), "formation")
    add("pointset_overlap-shapes", lambda: col.pointset_overlap(*_overlap_args(cB=np.zeros((3, 2)))), "cB")
    add("pointset_overlap-nan", lambda: col.pointset_overlap(*_overlap_args(aA=np.full(2, NAN))), "aA")
    add("pointset_overlap-points", lambda: col.pointset_overlap(*_overlap_args(ptsB=np.zeros((2, 4)))), "ptsB")
    add("pointset_overlap-precheck", lambda: col.pointset_overlap(*_overlap_args(), precheck=[1.0, 2.0, 3.0]), None)
    add("pointset_contact-precheck", lambda: col.pointset_contact(ST, F, precheck="none"), "precheck")
    add("pointset_contact-handles", lambda: col.pointset_contact(np.zeros((1, 4, 2)), F), "state.xy")
    for fn in (col.collision_probability, col.collision_probability_mc):
        name = fn.__name__
        add(f"{name}-sigma-nan", lambda fn=fn: fn(ST, F, NAN), "sigma")
        add(f"{name}-sigma-negative", lambda fn=fn: fn(ST, F, -0.1), "sigma")
        add(f"{name}-sigma-bool", lambda fn=fn: fn(ST, F, True), "sigma")
        add(f"{name}-pairs-neighbours", lambda fn=fn: fn(ST, F, 0.01, pairs=[(0, 1)]), "pairs")
        add(f"{name}-pairs-range", lambda fn=fn: fn(ST, F, 0.01, pairs=[(0, 9)]), "pairs")
        add(f"{name}-pairs-shape", lambda fn=fn: fn(ST, F, 0.01, pairs=[(0, 2, 4)]), "pairs")
        add(f"{name}-pairs-float", lambda fn=fn: fn(ST, F, 0.01, pairs=[(0.5, 3.0)]), "pairs")
        add(f"{name}-z_max-zero", lambda fn=fn: fn(ST, F, 0.01, z_max=0.0), "z_max")
        add(f"{name}-state-nan", lambda fn=fn: fn(np.full((1, 7, 2), NAN), F, 0.01), "state")
    add("mc-n_samples-zero", lambda: col.collision_probability_mc(ST, F, 0.01, n_samples=0), "n_samples")
    add("mc-n_samples-bool", lambda: col.collision_probability_mc(ST, F, 0.01, n_samples=True), "n_samples")
    add("mc-seed-negative", lambda: col.collision_probability_mc(ST, F, 0.01, seed=-1), "seed")
    add("mc-method", lambda: col.collision_probability_mc(ST, F, 0.01, method="fast"), "method")
    add("mc-density", lambda: col.collision_probability_mc(ST, F, 0.01, method="pointset", density=-1.0), "density")
    add(
        "mc-n_samples-huge",
        lambda: col.collision_probability_mc(ST, F, 0.5, n_samples=10**12, pairs=[(0, 3)]),
        "n_samples",
    )
    # -- turnaround --------------------------------------------------------------------------
    for v, tag in ((NAN, "nan"), (0.0, "zero"), (-1.0, "negative"), (True, "bool"), (INF, "inf")):
        add(f"s_curve-pitch-{tag}", lambda v=v: ta.s_curve(v), "pitch")
        add(f"s_curve-turn_radius-{tag}", lambda v=v: ta.s_curve(1.7, v), "turn_radius")
        add(f"s_curve-ratio-{tag}", lambda v=v: ta.s_curve(1.7, 4.5, v), "ratio")
        add(f"minimum_turn_radius-link-{tag}", lambda v=v: ta.minimum_turn_radius(1.7, 2.0, v), "link")
    add("s_curve-pitch-huge", lambda: ta.s_curve(1e300, 0.01), "pitch")
    add("s_curve-ratio-huge", lambda: ta.s_curve(1.7, 4.5, 1e300), "ratio")
    add("first_contact-pitch-tiny", lambda: S.first_contact(pitch=1e-300), "pitch")
    add("Body-length-huge", lambda: Body(1e300, 0.3, 0.1), "body.length")
    add("s_curve-entry_radius-outside", lambda: ta.s_curve(1.7, 4.5, 2.0, 5.0), "entry_radius")
    add("s_curve-entry_radius-string", lambda: ta.s_curve(1.7, 4.5, 2.0, "4"), "entry_radius")
    add("s_curve-link-too-long", lambda: ta.s_curve(1.7, 4.5, 2.0, link=10.0), "turn_radius")
    add("turnaround_path-before", lambda: ta.turnaround_path(TURN, 0.0, 10.0), "before")
    add("turnaround_path-after-nan", lambda: ta.turnaround_path(TURN, 10.0, NAN), "after")
    add("turnaround_path-turn", lambda: ta.turnaround_path("turn", 10.0, 10.0), "turn")
    add("turnaround_path-huge", lambda: ta.turnaround_path(TURN, 1e308, 10.0), "before")
    # -- studies -----------------------------------------------------------------------------
    for fn in (S.trajectory, S.trajectory_cost):
        n = fn.__name__
        add(f"{n}-formation-type", lambda fn=fn: fn("bench"), "formation")
        add(f"{n}-pitch-bool", lambda fn=fn: fn(pitch=True), "pitch")
        add(f"{n}-pitch-string", lambda fn=fn: fn(pitch="0.55"), "pitch")
        add(f"{n}-clockwise-string", lambda fn=fn: fn(clockwise="yes"), "clockwise")
        add(f"{n}-lead_speed-nan", lambda fn=fn: fn(lead_speed=NAN), "lead_speed")
        add(f"{n}-theta_lead-huge", lambda fn=fn: fn(theta_lead=2 * math.pi * 2e8), "theta_lead")
        add(f"{n}-pitch-huge", lambda fn=fn: fn(pitch=1e12), "pitch")
        add(f"{n}-t_end-past-centre", lambda fn=fn: fn(t_end=1000.0), "t_end")
        add(f"{n}-t_start-before-path", lambda fn=fn: fn(t_start=-1e7), "t_start")
        add(f"{n}-dt-zero", lambda fn=fn: fn(dt=0.0), "dt")
    add("default_spiral_path-formation", lambda: S.default_spiral_path(None, theta_lead=-1.0), "theta_lead")
    add("default_spiral_path-clockwise", lambda: S.default_spiral_path(F, clockwise=None), "clockwise")
    for fn in (S.first_contact, S.first_contact_cost):
        n = fn.__name__
        add(f"{n}-t_max-zero", lambda fn=fn: fn(t_max=0.0), "t_max")
        add(f"{n}-dt_scan-nan", lambda fn=fn: fn(dt_scan=NAN), "dt_scan")
        add(f"{n}-rate-huge", lambda fn=fn: fn(rate=1e9), "rate")
        add(f"{n}-rate-bool", lambda fn=fn: fn(rate=True), "rate")
        add(f"{n}-theta_lead-zero", lambda fn=fn: fn(theta_lead=0.0), "theta_lead")
        add(f"{n}-formation-list", lambda fn=fn: fn([Body(2.0, 0.3, 0.2)]), "formation")
    for fn in (S.min_pitch, S.min_pitch_cost):
        n = fn.__name__
        add(f"{n}-n_scan-bool", lambda fn=fn: fn(n_scan=True), "n_scan")
        add(f"{n}-n_scan-fraction", lambda fn=fn: fn(n_scan=2.5), "n_scan")
        add(f"{n}-tol-tiny", lambda fn=fn: fn(tol=1e-300), "tol")
        add(f"{n}-tol-nan", lambda fn=fn: fn(tol=NAN), "tol")
        add(f"{n}-range-empty", lambda fn=fn: fn(pitch_lo=0.5, pitch_hi=0.4), "pitch_hi")
        add(f"{n}-turn_radius-outside", lambda fn=fn: fn(turn_radius=100.0), "turn_radius")
    for kw, field in (
        ({"radius": 100.0}, "radius"),
        ({"radius": -1.0}, "radius"),
        ({"pitch": 0.0}, "pitch"),
        ({"lead_speed": INF}, "lead_speed"),
        ({"theta_lead": NAN}, "theta_lead"),
    ):
        args = {"pitch": 0.55, "theta_lead": 32 * math.pi, "radius": 4.5} | kw
        add(f"time_to_radius-{field}", lambda a=args: time_to_radius(**a), field)
    for fn in (S.collision_probability_peak, S.collision_probability_peak_cost):
        n = fn.__name__
        add(f"{n}-sigma-nan", lambda fn=fn: fn(ST, F, NAN), "sigma")
        add(f"{n}-n_samples-zero", lambda fn=fn: fn(ST, F, 0.01, n_samples=0), "n_samples")
        add(f"{n}-seed-string", lambda fn=fn: fn(ST, F, 0.01, seed="0"), "seed")
        add(f"{n}-formation-mismatch", lambda fn=fn: fn(ST, bench_dragon(), 0.01), "state")
    add("collision_probability_peak-state-type", lambda: S.collision_probability_peak(XY, F, 0.01), "state")
    add("collision_probability_peak_cost-times-zero", lambda: S.collision_probability_peak_cost(0, F, 0.01), "state")
    add("turnaround_geometry-pitch-string", lambda: S.turnaround_geometry(pitch="1.7"), "pitch")
    for fn in (S.turn_motion, S.turn_motion_cost):
        n = fn.__name__
        add(f"{n}-dt-nan", lambda fn=fn: fn(dt=NAN), "dt")
        add(f"{n}-lead_speed-negative", lambda fn=fn: fn(lead_speed=-1.0), "lead_speed")
        add(f"{n}-turn_radius-too-small", lambda fn=fn: fn(turn=S.turnaround_geometry(turn_radius=1.0)), "turn_radius")
        add(f"{n}-turn-tuple", lambda fn=fn: fn(turn=(1.7, 4.5)), "turn")
        add(f"{n}-t_end-before-start", lambda fn=fn: fn(t_start=10.0, t_end=0.0), "t_end")
    for fn in (S.max_lead_speed, S.max_lead_speed_cost):
        n = fn.__name__
        add(f"{n}-speed_limit-zero", lambda fn=fn: fn(speed_limit=0.0), "speed_limit")
        add(f"{n}-search-tuple", lambda fn=fn: fn(search=(0.25, 4, 1e-9)), "search")
        add(f"{n}-margin-huge", lambda fn=fn: fn(margin=1e300), "margin")
    for fn in (S.turn_clearance, S.turn_clearance_cost):
        n = fn.__name__
        add(f"{n}-n_refine-zero", lambda fn=fn: fn(n_refine=0), "n_refine")
        add(f"{n}-clearance_fn", lambda fn=fn: fn(clearance_fn=3), "clearance_fn")
    for fn in (S.entry_radius_study, S.entry_radius_study_cost):
        n = fn.__name__
        add(f"{n}-radii-empty", lambda fn=fn: fn(entry_radii=[]), "entry_radii")
        add(f"{n}-radii-string", lambda fn=fn: fn(entry_radii="4.5"), "entry_radii")
        add(f"{n}-radii-nan", lambda fn=fn: fn(entry_radii=[4.5, NAN]), "entry_radii[1]")
        add(f"{n}-radii-bool", lambda fn=fn: fn(entry_radii=[True]), "entry_radii[0]")
        add(f"{n}-radii-outside", lambda fn=fn: fn(entry_radii=[5.0]), "entry_radius")
        add(f"{n}-rtol-zero", lambda fn=fn: fn(rtol=0.0), "rtol")
        add(f"{n}-refine-string", lambda fn=fn: fn(refine="no"), "refine")
    add("turn_clearance-scan_step-tiny", lambda: S.turn_clearance(scan_step=1e-12), "scan_step")
    add("place_on_turn-paths", lambda: trv.place_on_turn(PATH, F, [0.0]), "paths")
    add("place_on_turn-s_lead-empty", lambda: trv.place_on_turn(TP, F, []), "s_lead")
    add("place_on_turn-s_lead-nan", lambda: trv.place_on_turn(TP, F, [NAN]), "s_lead")
    add("peak_speed_ratio-window", lambda: trv.peak_speed_ratio(TP, F, 1.0, 0.0), "s_b")
    add("peak_speed_ratio-search", lambda: trv.peak_speed_ratio(TP, F, 0.0, 1.0, {"xtol": 1e-9}), "search")
    add("PeakSearch-xtol", lambda: trv.PeakSearch(xtol=-1.0), "xtol")
    add("PeakSearch-xtol-zero", lambda: trv.PeakSearch(xtol=0.0), "xtol")
    add("PeakSearch-n_candidates-zero", lambda: trv.PeakSearch(n_candidates=0), "n_candidates")
    add("PeakSearch-n_candidates-bool", lambda: trv.PeakSearch(n_candidates=True), "n_candidates")
    add("PeakSearch-step-inf", lambda: trv.PeakSearch(step=INF), "step")
    add("turn_paths-turn", lambda: trv.turn_paths(None, 10.0, 10.0), "turn")
    # -- cost helpers ------------------------------------------------------------------------
    add("placement_cost-nan", lambda: kin.placement_cost(NAN, 3), "n_times")
    add("placement_cost-negative", lambda: kin.placement_cost(3, -1), "n_handles")
    add("clearance_cost-nan", lambda: col.clearance_cost(3, NAN), "n_bodies")
    return c


def _with_budget(fn):
    with limit(max_bytes=64 * 2**20, max_seconds=1.0):
        return fn()


def _overlap_args(**kw):
    g = col.pointset_grid(F, nx=3, ny=2).points[:2]
    c, u, a, h = col.body_frames(ST, F)
    args = {
        "cA": c[0, :2],
        "uA": u[0, :2],
        "ptsA": g,
        "aA": a[0, :2],
        "hA": np.broadcast_to(h[:2], (2,)),
        "cB": c[0, 3:5],
        "uB": u[0, 3:5],
        "ptsB": g,
        "aB": a[0, 3:5],
        "hB": np.broadcast_to(h[3:5], (2,)),
    } | kw
    return tuple(args.values())


CASES = _cases()


@pytest.mark.parametrize(("call", "field"), CASES)
def test_bad_call_is_one_coilpath_error(call, field):
    """Each bad call raises a CoilpathError (naming the argument), never warns, never returns."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would be a leak to the terminal
        with pytest.raises(CoilpathError) as e:
            call()
    assert type(e.value).__module__.startswith("coilpath")
    if field is not None:
        err = e.value
        assert isinstance(err, InputError | BudgetError), repr(err)
        assert err.field == field, str(err)
    assert "\n" not in str(e.value)


def test_the_table_is_large():
    # Report the count (docs/validation.md): about 150 bad calls were asked for.
    assert len(CASES) >= 300


# --------------------------------------------------------------------------------------------
# Valid but extreme calls: results are finite, never NaN
# --------------------------------------------------------------------------------------------


def test_place_chain_per_time_speeds_are_finite_and_positive():
    st = kin.place_chain(PATH, F, [0.0, 5.0], lead_speed=[1.0, 2.5])
    assert np.isfinite(st.speed).all() and (st.speed > 0).all()
    np.testing.assert_allclose(st.speed[:, 0], [1.0, 2.5])
    np.testing.assert_allclose(st.speed[1] / 2.5, kin.place_chain(PATH, F, [5.0]).speed[0], rtol=1e-14)


def test_time_to_radius_is_never_negative():
    r0 = 0.55 * 16  # the lead's start radius (m) at pitch 0.55 on turn 16
    assert time_to_radius(0.55, 32 * math.pi, r0) == 0.0
    assert time_to_radius(0.55, 32 * math.pi, 0.0) > time_to_radius(0.55, 32 * math.pi, 4.5) > 0.0


def test_empty_inputs_give_empty_results():
    assert col.clearance(np.zeros((0, 7, 2)), F).value.shape == (0,)
    assert pth.spiral_arc_length([], 0.1).shape == (0,)
    assert col.pair_separation(ST, F, [], []).shape == (3, 0)


# --------------------------------------------------------------------------------------------
# The runaway inputs of issue 10: one coilpath error within 5 s, under 1 GiB
# --------------------------------------------------------------------------------------------

HUGE = Formation.from_runs([(1, 3.41, 0.30, 0.275), (999_999, 2.20, 0.30, 0.275)])

RUNAWAYS = [
    pytest.param(lambda: S.trajectory(dt=1e-6), "dt", id="trajectory-dt-1e-6"),
    pytest.param(lambda: S.trajectory(dt=1e-300), "dt", id="trajectory-dt-1e-300"),
    pytest.param(lambda: S.trajectory(dt=1e-9), "dt", id="trajectory-step-1e-9"),
    pytest.param(lambda: S.turn_motion(t_start=-1e7), "t_start", id="turn_motion-t_start-1e7"),
    pytest.param(lambda: S.turn_motion(t_start=-1e308), "t_start", id="turn_motion-t_start-1e308"),
    pytest.param(lambda: S.trajectory(theta_lead=2 * math.pi * 2e8), "theta_lead", id="start_turns-2e8"),
    pytest.param(lambda: S.first_contact(theta_lead=2 * math.pi * 2e8), "theta_lead", id="contact-start_turns-2e8"),
    pytest.param(lambda: S.first_contact(pitch=1e6), "t_max", id="first_contact-pitch-1e6"),
    pytest.param(lambda: S.min_pitch(pitch_hi=1e6), None, id="min_pitch-pitch_hi-1e6"),
    pytest.param(lambda: S.trajectory(HUGE), "formation", id="trajectory-1e6-bodies"),
    pytest.param(lambda: S.first_contact(HUGE), "formation", id="first_contact-1e6-bodies"),
    pytest.param(lambda: S.min_pitch(HUGE), "formation", id="min_pitch-1e6-bodies"),
    pytest.param(lambda: S.turn_motion(HUGE), "formation", id="turn_motion-1e6-bodies"),
    pytest.param(lambda: S.max_lead_speed(HUGE), "formation", id="max_lead_speed-1e6-bodies"),
    pytest.param(lambda: S.max_lead_speed(margin=1e9), "margin", id="max_lead_speed-margin-1e9"),
    pytest.param(lambda: S.turn_clearance(scan_step=1e-7), "scan_step", id="turn_clearance-scan_step-1e-7"),
    pytest.param(lambda: S.entry_radius_study(entry_radii=np.linspace(4.0, 4.5, 5000)), "entry_radii", id="ers-radii"),
    pytest.param(lambda: S.collision_probability_peak(ST, F, 0.01, n_samples=10**9), "n_samples", id="mc-samples"),
    pytest.param(lambda: kin.time_grid(0.0, 1e6, 1e-9), "dt", id="time_grid-2TiB"),
    pytest.param(lambda: col.pointset_grid(F, 1e7), "density", id="pointset_grid-density"),
    pytest.param(lambda: Formation.from_runs([(10**9, 2.2, 0.3, 0.275)]).bodies, "formation", id="bodies-1e9"),
]


@pytest.mark.parametrize(("call", "field"), RUNAWAYS)
def test_runaway_input_is_refused_fast_and_small(call, field):
    # The budget of a 16 GiB machine (the default is half of this one's memory): the test then
    # does the same on any machine, and a larger one would not start a run of tens of GiB.
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(), limit(max_bytes=8 * 2**30, max_seconds=300.0):
            warnings.simplefilter("error")
            with pytest.raises(CoilpathError) as e:
                call()
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert elapsed < 5.0, f"{elapsed:.1f} s"
    assert peak < 2**30, f"{peak / 2**30:.2f} GiB"
    if field is not None:
        assert e.value.field == field, str(e.value)


def test_ten_million_bodies_are_cheap_to_build_and_to_cost():
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        f = Formation.from_runs([(1, 3.41, 0.30, 0.275), (9_999_999, 2.20, 0.30, 0.275)])
        costs = [
            S.trajectory_cost(f),
            S.first_contact_cost(f),
            S.turn_motion_cost(f),
            S.max_lead_speed_cost(f),
        ]
        elapsed = time.perf_counter() - t0
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert f.n_bodies == 10_000_000 and f.n_handles == 10_000_001
    assert elapsed < 5.0 and peak < 2**30, (elapsed, peak)
    assert all(c.field == "formation" for c in costs)
    assert all(c.bytes > 1e10 for c in costs)  # every study of it is far over a normal budget


def test_formation_of_runs_equals_the_bodies_formation():
    runs = Formation.from_runs([(1, 3.41, 0.30, 0.275), (222, 2.20, 0.30, 0.275)])
    assert runs == bench_dragon() == Formation(list(bench_dragon().bodies))
    assert hash(runs) == hash(bench_dragon())
    assert runs.sub(0, 3) == Formation(bench_dragon().bodies[:3])
    assert runs.sub(5) == Formation(bench_dragon().bodies[5:])
    assert runs.sub(0, 1) == Formation([Body(3.41, 0.30, 0.275)])
    assert runs != Formation(bench_dragon().bodies[:-1])
    np.testing.assert_array_equal(runs.links, [b.link for b in bench_dragon().bodies])


# --------------------------------------------------------------------------------------------
# Numerical guards of the follower solve
# --------------------------------------------------------------------------------------------


def test_float_resolution_is_checked_before_placing():
    # 2·10⁸ turns out, one ulp of the angle is tens of metres of arc: refused with the reason.
    far = pth.inward_spiral(0.55, 2 * math.pi * 2e8, 10.0)
    assert far.resolution > 1.0
    with pytest.raises(PlacementError, match="resolved only to"):
        kin.place_chain(far, F, [0.0])
    assert PATH.resolution < 1e-12  # the usual spirals are resolved to ~1e-13 m


def test_stalled_step_back_is_an_error_not_a_loop(monkeypatch):
    # Skip the up-front resolution check: the compiled and the vectorised loops must stop on their own.
    # 10 km of path behind the lead, but a 1.6 m step back (1.5e-8 rad) is below one ulp of the
    # angle there (2.4e-7 rad): the step cannot move, which used to spin forever.
    far = pth.inward_spiral(0.55, 2 * math.pi * 2e8, 1e4)
    monkeypatch.setattr(kin, "check_resolution", lambda path, formation: None)
    for force in (False, True):
        monkeypatch.setattr(kin, "_FORCE_NUMPY", force)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            with pytest.raises(PlacementError, match="below the float resolution"):
                kin.place_chain(far, F, [0.0])
        assert time.perf_counter() - t0 < 5.0


def _ring(loops: int) -> pth.CompositePath:
    """A 0.1 m-radius circle wound ``loops`` times, then a line out: no chord on the ring reaches 1 m."""
    arc = pth.CircularArc((0.0, 0.0), 0.1, 0.0, 2 * math.pi * loops)
    return pth.CompositePath([arc, pth.LineSegment((0.1, 0.0), (0.1, 5.0))])


def test_bracket_step_cap_is_an_error_compiled():
    # 400,000 loops are 250,000 m of arc: over a million L/4 steps back from a lead on the ring.
    ring = _ring(400_000)
    f = Formation([Body(1.4, 0.1, 0.2)])  # a 1 m link
    t0 = time.perf_counter()
    with pytest.raises(PlacementError, match="steps back"):
        kin.place_chain(ring, f, [ring.joints[0] - 0.01])
    assert time.perf_counter() - t0 < 5.0


def test_bracket_step_cap_is_an_error_vectorised(monkeypatch):
    from coilpath import _chain_kernel

    ring = _ring(50)
    f = Formation([Body(1.4, 0.1, 0.2)])
    monkeypatch.setattr(_chain_kernel, "MAX_BRACKET_STEPS", 10)
    monkeypatch.setattr(kin, "_FORCE_NUMPY", True)
    with pytest.raises(PlacementError, match="steps back"):
        kin.place_chain(ring, f, [ring.joints[0] - 0.01])
    monkeypatch.setattr(_chain_kernel, "MAX_BRACKET_STEPS", 10**6)  # with room, the path's end is reached
    with pytest.raises(PlacementError, match="path ends"):
        kin.place_chain(ring, f, [ring.joints[0] - 0.01])


def test_budget_error_names_the_study_parameter():
    with pytest.raises(BudgetError) as e:
        S.trajectory(dt=1e-6)
    assert e.value.field == "dt" and "times × 224 handles" in str(e.value)
    c = S.trajectory_cost(dt=1e-6)
    assert c.field == "dt" and c.bytes > 1e12
    with limit(max_seconds=1e-6):
        with pytest.raises(BudgetError, match=r"^t_max: "):
            S.first_contact()
    assert isinstance(S.trajectory_cost(), Cost)
