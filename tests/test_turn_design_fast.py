"""Tests for coilpath.turn.design.fast: the tabulated evaluation against the exact one, chunks, contexts."""

import math
import pickle

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import bench_dragon
from coilpath.turn.design.constraints import DesignConstraints
from coilpath.turn.design.fast import N_CONSTRAINTS, FastModel, evaluate_chunk, fast_evaluate, make_context
from coilpath.turn.design.genes import decode, s_curve_design, s_curve_genes
from coilpath.turn.design.operators import initial_population
from coilpath.turn.design.verify import verify_design
from coilpath.turn.geometry import s_curve

R = 4.5
# The exact evaluation of the S-curve (tests/test_turn_design_verify.py checks verify_design gives these).
REF_PEAK, REF_CLEARANCE = 1.604793, 0.279043


@pytest.fixture(scope="module")
def ctx():
    return make_context()


def test_fast_agrees_with_exact_on_s_curve(ctx):
    fe = fast_evaluate(s_curve_design(), ctx)
    # Documented error of the fast evaluation (docs/validation.md, "The genetic turnaround designer").
    assert fe.peak_ratio == pytest.approx(REF_PEAK, rel=2e-3)
    assert fe.min_clearance == pytest.approx(REF_CLEARANCE, abs=5e-3)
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


def test_fast_judges_feasibility(ctx):
    res = evaluate_chunk(np.vstack([s_curve_genes()]), ctx)
    assert res.G.shape == (1, N_CONSTRAINTS) and np.all(res.G <= 0)  # the S-curve is feasible
    assert res.F[0, 0] == pytest.approx(13.621245, abs=1e-6)
    # A curve leaving the circle (via point on the circle, heading outward) is screened: only g0 > 0.
    g = s_curve_genes().copy()
    g[1], g[3] = 1.0, 0.0
    r = evaluate_chunk(g[None], ctx)
    assert r.G[0, 0] > 0 and np.all(r.G[0, 1:] == 0.0)
    assert r.G[0, 0] == pytest.approx(decode(g).max_radius - R * (1 + 1e-12), rel=1e-15)
    # A tight S (entry radius 0.6 R, k = 1) the chain cannot follow: the follower maps fail, so the
    # other three constraints are violated and the smallest link ratio is unknown (-inf).
    r2 = evaluate_chunk(s_curve_genes(ratio=1.0, entry_radius=0.6 * R)[None], ctx)
    assert r2.G[0, 0] < 0  # inside the circle
    assert np.all(r2.G[0, 1:4] >= 1e3) and np.all(r2.G[0, 4:] == 0.0)  # no limits: g4-g6 off
    assert r2.info[0, 4] == -math.inf and r2.info[0, 1] == 0.0  # no admissible speed
    fe = fast_evaluate(decode(s_curve_genes(ratio=1.0, entry_radius=0.6 * R)), ctx)
    assert not fe.simulated and fe.admissible_speed(2.0) == 0.0


def test_chunk_function_is_pure_and_picklable(ctx):
    X = initial_population(6, seed=3)
    a = evaluate_chunk(X, ctx)
    ctx2 = pickle.loads(pickle.dumps(ctx))
    b = evaluate_chunk(X, ctx2)
    assert np.array_equal(a.F, b.F) and np.array_equal(a.G, b.G)
    # Chunks give the same rows as the whole.
    c = evaluate_chunk(X[3:], ctx)
    assert np.array_equal(a.G[3:], c.G)


def test_formation_must_have_identical_followers():
    from coilpath.formation import Body, Formation

    f = Formation([Body(3.41, 0.3, 0.275), Body(2.2, 0.3, 0.275), Body(2.0, 0.3, 0.275)])
    with pytest.raises(InputError) as err:
        make_context(f)
    assert err.value.field == "formation"
    assert make_context(bench_dragon()).n_bodies == 223


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"objective": "beauty"}, "objective"),
        ({"turn": 1.7}, "turn"),
        ({"constraints": (2.0, 1.0)}, "constraints"),
        ({"model": {"n_steady": 3}}, "model"),
    ],
)
def test_bad_context(kwargs, field):
    with pytest.raises(InputError) as err:
        make_context(**kwargs)
    assert err.value.field == field


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: FastModel(n_steady=3), "n_steady"),
        (lambda: FastModel(n_steady=True), "n_steady"),
        (lambda: FastModel(table_step=0.0), "table_step"),
        (lambda: DesignConstraints(speed_limit=-1.0), "speed_limit"),
        (lambda: DesignConstraints(clearance_margin=float("nan")), "clearance_margin"),
    ],
)
def test_bad_settings_name_their_field(make, field):
    with pytest.raises(InputError) as err:
        make()
    assert err.value.field == field


def test_the_context_takes_the_space_and_constraints_of_its_arguments():
    ctx = make_context(
        turn=s_curve(1.5, 4.2, 2.0), constraints=DesignConstraints(1.8, 1.1, 0.05), model=FastModel(n_steady=8)
    )
    assert (ctx.pitch, ctx.turn_radius, ctx.speed_limit, ctx.lead_speed, ctx.clearance_margin) == (
        1.5,
        4.2,
        1.8,
        1.1,
        0.05,
    )
    assert ctx.prefactor.shape == (224, 8) and ctx.region_radius == 5.2
