"""Tests of the genetic turnaround designer (coilpath.design)."""

import itertools
import math
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilpath.design import (
    GENE_LOWER,
    GENE_NAMES,
    GENE_UPPER,
    RouletteWheelSelection,
    decode,
    design_turnaround,
    evaluate_chunk,
    fast_evaluate,
    initial_population,
    make_context,
    s_curve_design,
    s_curve_genes,
    verify_design,
)
from coilpath.errors import InputError
from coilpath.formation import bench_dragon

PITCH, R = 1.7, 4.5
REF_LENGTH = 13.621245
REF_SPEED = 1.246266
REF_PEAK = 1.604793
REF_CLEARANCE = 0.279043


@pytest.fixture(scope="module")
def ctx():
    return make_context()


@pytest.fixture(scope="module")
def s_exact():
    return verify_design(s_curve_design())


def _angle(a, b):
    return abs(math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]))


genes_strategy = st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10).map(
    lambda u: GENE_LOWER + np.array(u) * (GENE_UPPER - GENE_LOWER)
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(genes_strategy)
def test_decode_always_tangent_to_both_spirals(genes):
    d = decode(genes, pitch=PITCH, turn_radius=R)
    P, T = np.array(d.entry), np.array(d.tangent)
    # Ends: P and -P, tangent T at both (the travel tangent of both spirals there).
    assert np.allclose(d.turn.point(0.0), P, atol=1e-9)
    assert np.allclose(d.turn.point(d.length), -P, atol=1e-9)
    assert _angle(d.turn.tangent(0.0), T) < 1e-9
    assert _angle(d.turn.tangent(d.length), T) < 1e-9
    # The whole path (spirals + curve) is G1: CompositePath checks every joint at 1e-9.
    path = d.path(5.0, 5.0)
    sp_in, sp_out = path.segments[0], path.segments[-1]
    assert np.allclose(sp_in.end, P, atol=1e-9) and np.allclose(sp_out.start, -P, atol=1e-9)
    assert _angle(sp_in.end_tangent(), T) < 1e-9 and _angle(sp_out.start_tangent(), T) < 1e-9
    segs = path.segments
    for a, b in itertools.pairwise(segs):  # G1 at every joint
        assert np.allclose(a.end, b.start, atol=1e-9)
        assert _angle(a.end_tangent(), b.start_tangent()) < 1e-9
    # Entry radius and length are consistent.
    assert math.isclose(d.entry_radius, genes[0] * R, rel_tol=1e-12)
    assert d.length > 2 * d.entry_radius * 0.999  # no shorter than the chord P -> -P


def test_s_curve_is_representable():
    d = s_curve_design()
    assert d.length == pytest.approx(REF_LENGTH, abs=1e-6)
    assert d.max_radius == pytest.approx(R, abs=1e-9)
    g = s_curve_genes()
    assert np.all(g >= GENE_LOWER) and np.all(g <= GENE_UPPER)
    # Arc radii are r1 (three arcs) and r2 (three arcs).
    radii = sorted(round(s.radius, 6) for s in d.segments)
    assert radii == [1.502709] * 3 + [3.005418] * 3


def test_gene_bounds_named_in_error():
    g = s_curve_genes()
    for i in (0, 3, 9):
        bad = g.copy()
        bad[i] = GENE_UPPER[i] + 0.1
        with pytest.raises(InputError, match=GENE_NAMES[i]):
            decode(bad)
    with pytest.raises(InputError, match="genes"):
        decode(g[:9])
    bad = g.copy()
    bad[1] = np.nan
    with pytest.raises(InputError, match="via1_radius_fraction"):
        decode(bad)


def test_baseline_exact_equals_references(s_exact):
    assert s_exact.length == pytest.approx(REF_LENGTH, abs=1e-6)
    assert s_exact.admissible_speed == pytest.approx(REF_SPEED, abs=1e-6)
    assert s_exact.peak_ratio == pytest.approx(REF_PEAK, abs=1e-6)
    assert s_exact.peak_handle == 3
    assert s_exact.min_clearance == pytest.approx(REF_CLEARANCE, abs=1e-6)
    assert s_exact.clearance_pair == (0, 16)
    assert s_exact.feasible


def test_fast_agrees_with_exact_on_s_curve(ctx, s_exact):
    fe = fast_evaluate(s_curve_design(), ctx)
    # Documented error of the fast evaluation (docs/validation_design.md).
    assert fe.peak_ratio == pytest.approx(s_exact.peak_ratio, rel=2e-3)
    assert fe.min_clearance == pytest.approx(s_exact.min_clearance, abs=5e-3)
    assert 3 <= fe.peak_handle <= 7  # handles 3..7 share the peak exactly (all on arc 1)


def test_fast_agrees_with_exact_on_other_designs(ctx):
    # An S-curve of another ratio and entry radius, and a 6-arc curve from a GA run.
    designs = [
        decode(s_curve_genes(ratio=3.0, entry_radius=4.4)),
        decode(
            [0.87, 0.3, -0.2, 2.9, 0.9, -0.2, -0.8, -1.2, 1.8, 0.5],
        ),
    ]
    for d in designs:
        fe = fast_evaluate(d, ctx)
        if not fe.simulated:
            continue
        ex = verify_design(d, scan_step=0.2)
        assert fe.peak_ratio == pytest.approx(ex.peak_ratio, rel=5e-3)
        assert fe.min_clearance == pytest.approx(min(ex.min_clearance, ctx.horizon), abs=1e-2)


def test_feasible_and_infeasible_judged(ctx, s_exact):
    res = evaluate_chunk(np.vstack([s_curve_genes()]), ctx)
    assert np.all(res.G <= 0)  # the S-curve is feasible (fast)
    assert s_exact.feasible  # and exactly
    # A curve leaving the circle: via point on the circle with a heading outward.
    g = s_curve_genes().copy()
    g[1], g[3] = 1.0, 0.0
    d = decode(g)
    assert d.max_radius > R
    r = evaluate_chunk(g[None], ctx)
    assert r.G[0, 0] > 0
    ex = verify_design(d, scan_step=0.5)
    assert not ex.inside and not ex.feasible
    # A tight curve causing contact (entry radius 0.6 R, tight S): exact check says overlap.
    g2 = s_curve_genes(ratio=1.0, entry_radius=0.6 * R)
    d2 = decode(g2)
    assert d2.inside
    r2 = evaluate_chunk(g2[None], ctx)
    assert np.any(r2.G[0, 1:] > 0)
    ex2 = verify_design(d2, scan_step=0.5)
    assert not ex2.feasible
    assert ex2.min_clearance < 0 or ex2.min_speed_ratio <= 0 or ex2.peak_ratio > 2.0


def test_chunk_function_is_pure_and_picklable(ctx):
    X = initial_population(6, seed=3)
    a = evaluate_chunk(X, ctx)
    ctx2 = pickle.loads(pickle.dumps(ctx))
    b = evaluate_chunk(X, ctx2)
    assert np.array_equal(a.F, b.F) and np.array_equal(a.G, b.G)
    # Chunks give the same rows as the whole.
    c = evaluate_chunk(X[3:], ctx)
    assert np.array_equal(a.G[3:], c.G)


def test_roulette_selection_prefers_fit():
    from pymoo.core.population import Population

    F = np.array([[1.0], [2.0], [3.0], [10.0]])
    G = np.array([[-1.0], [-1.0], [-1.0], [5.0]])
    pop = Population.new(X=np.zeros((4, 10)), F=F, G=G)
    from pymoo.core.evaluator import Evaluator  # noqa: F401 - CV is set below

    pop.set("CV", np.maximum(G, 0.0))
    sel = RouletteWheelSelection()
    idx = sel.do(None, pop, 4000, 1, to_pop=False, random_state=np.random.default_rng(0)).ravel()
    counts = np.bincount(idx, minlength=4)
    assert counts[0] > counts[1] > counts[2] > counts[3] >= 0
    assert counts[3] < 0.05 * counts.sum()


def test_bad_inputs():
    with pytest.raises(InputError, match="population"):
        design_turnaround(population=1, generations=1)
    with pytest.raises(InputError, match="generations"):
        design_turnaround(population=4, generations=0)
    with pytest.raises(InputError, match="objective"):
        design_turnaround(population=4, generations=1, objective="beauty")
    with pytest.raises(InputError, match="algorithm"):
        design_turnaround(population=4, generations=1, algorithm="magic")


@pytest.mark.parametrize("algorithm", ["paper", "default"])
def test_tiny_run_end_to_end_and_reproducible(algorithm):
    seen = []
    kw = dict(population=8, generations=2, seed=5, n_verify=1, scan_step=0.5, algorithm=algorithm)
    a = design_turnaround(callback=seen.append, **kw)
    assert [p.generation for p in seen] == [1, 2]
    assert len(a.history_best) == 2 and len(a.history_mean) == 2
    assert a.best.design.n_via <= 2 and len(a.best.design.genes) == 10
    assert a.baseline.length == pytest.approx(REF_LENGTH, abs=1e-6)
    s = a.summary()
    assert s["settings"]["population"] == 8 and "best" in s and "baseline_s_curve" in s
    assert a.snapshots[0][0] == 1 and a.snapshots[-1][0] == 2
    b = design_turnaround(**kw)
    assert a.best.design.genes == b.best.design.genes  # bit for bit
    assert a.history_best == b.history_best or all(
        (math.isnan(x) and math.isnan(y)) or x == y for x, y in zip(a.history_best, b.history_best, strict=True)
    )


def test_pareto_tiny_run():
    r = design_turnaround(population=8, generations=2, seed=1, objective="pareto", n_verify=1, scan_step=0.5)
    assert r.settings["objective"] == "pareto"
    assert r.front is None or r.front.shape[1] == 2


def test_formation_must_have_identical_followers():
    from coilpath.formation import Body, Formation

    f = Formation([Body(3.41, 0.3, 0.275), Body(2.2, 0.3, 0.275), Body(2.0, 0.3, 0.275)])
    with pytest.raises(InputError, match="formation"):
        make_context(f)
    assert bench_dragon().n_bodies == 223


def test_dask_evaluation_equals_single_process():
    """Population chunks evaluated on a Dask LocalCluster give the same run, bit for bit."""
    from coilpath.sweep import dask_pool

    kw = dict(population=12, generations=2, seed=7, n_verify=1, scan_step=0.5, algorithm="default")
    a = design_turnaround(**kw)
    with dask_pool(n_workers=2) as pool:
        b = design_turnaround(map_fn=pool.map, **kw)
    assert a.best.design.genes == b.best.design.genes
    assert a.generation_best == b.generation_best
    np.testing.assert_array_equal(np.array(a.history_best), np.array(b.history_best))
