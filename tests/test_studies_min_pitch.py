"""Tests of coilpath.studies.min_pitch: the reference pitch, the "way in" window, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coilpath.errors import CoilpathError, InputError
from coilpath.formation import bench_dragon
from coilpath.studies.first_contact import first_contact
from coilpath.studies.min_pitch import min_pitch, time_to_radius
from coilpath.studies.trajectory import default_spiral_path

THETA0 = 32 * math.pi


@pytest.fixture(scope="module")
def mp():
    return min_pitch()


def test_min_pitch_reference(mp):
    assert mp.pitch_m == pytest.approx(0.450337, abs=2e-6)
    assert mp.turn_radius_m == 4.5
    assert 0 < mp.pitch_m - mp.infeasible_pitch_m <= 1e-6
    assert mp.summary() == {"pitch_m": mp.pitch_m, "turn_radius_m": 4.5}
    assert mp.scan_pitch_m.shape == mp.scan_margin_m.shape == mp.scan_feasible.shape
    assert not mp.scan_feasible[0] and mp.scan_feasible[-1]


def test_min_pitch_way_in_definition(mp):
    """ "On the way in" = from the start (θ = 32π) until the lead's radius is R, both ends included."""
    p_ok, p_bad = mp.pitch_m + 1e-6, mp.pitch_m - 1e-6
    t_ok = time_to_radius(p_ok, THETA0, 4.5)
    t_bad = time_to_radius(p_bad, THETA0, 4.5)
    # The lead is exactly on the circle at the end of the window.
    path = default_spiral_path(bench_dragon(), p_ok)
    assert np.hypot(*path.point(t_ok)) == pytest.approx(4.5, abs=1e-9)
    ok = first_contact(pitch=p_ok, t_max=t_ok)
    assert not ok.found
    bad = first_contact(pitch=p_bad, t_max=t_bad)
    assert bad.found and bad.time_s < t_bad
    # The binding contact is a short window well before the lead reaches the circle:
    # checking only the final position would give a smaller pitch.
    assert t_bad - bad.time_s > 1.0
    assert mp.contact_bodies == bad.bodies


def test_min_pitch_bad_inputs():
    with pytest.raises(InputError, match="turn_radius"):
        min_pitch(turn_radius=0.0)
    with pytest.raises(InputError, match="turn_radius"):
        min_pitch(turn_radius=-1.0)
    with pytest.raises(InputError, match="turn_radius"):
        min_pitch(turn_radius=9.0)  # beyond the start radius 16·0.55 = 8.8 m
    with pytest.raises(InputError, match="pitch_lo"):
        min_pitch(turn_radius=6.0)  # inside the start at pitch_hi but not at pitch_lo = 0.35
    with pytest.raises(InputError, match="pitch range is empty"):
        min_pitch(pitch_lo=0.5, pitch_hi=0.5)
    with pytest.raises(InputError, match="pitch_hi"):
        min_pitch(pitch_lo=0.5, pitch_hi=0.4)
    with pytest.raises(InputError, match="tol"):
        min_pitch(tol=0.0)


def test_min_pitch_never_feasible_range():
    with pytest.raises(CoilpathError, match="no pitch"):
        min_pitch(pitch_lo=0.30, pitch_hi=0.40, n_scan=3)


def _echelon(n_followers: int):
    from coilpath.formation import Formation

    return Formation.from_runs([(1, 3.41, 0.30, 0.275), (n_followers, 2.20, 0.30, 0.275)])


def test_split_scans_decide_as_the_full_scan(monkeypatch):
    """A long chain of equal followers scanned split (the lead's front + a short end window of the chain
    lengthened) finds the full scan's minimum pitch, first contact and feasibility at every probe."""
    import importlib

    mp_mod = importlib.import_module("coilpath.studies.min_pitch")  # the module (the package exports the function)
    f = _echelon(1199)  # long enough that the lead's front (~500 bodies) is under half the chain
    kw = {"pitch_lo": 0.38, "pitch_hi": 0.5, "n_scan": 3, "tol": 2e-3, "theta_lead": 24 * math.pi}  # 12 turns in
    monkeypatch.setattr(mp_mod, "SPLIT_BODIES", 10**9)
    full = min_pitch(f, **kw)
    monkeypatch.setattr(mp_mod, "SPLIT_BODIES", 1000)
    calls = []
    real = mp_mod._split_scans
    monkeypatch.setattr(mp_mod, "_split_scans", lambda *a, **k: calls.append(real(*a, **k)) or calls[-1])
    split = min_pitch(f, **kw)
    assert calls and all(c is not None for c in calls)  # the split was used at every probe
    assert split.pitch_m == pytest.approx(full.pitch_m, abs=1e-9)
    assert split.infeasible_pitch_m == pytest.approx(full.infeasible_pitch_m, abs=1e-9)
    assert split.contact_bodies == full.contact_bodies
    assert split.contact_time_s == pytest.approx(full.contact_time_s, abs=1e-6)
    np.testing.assert_array_equal(split.scan_feasible, full.scan_feasible)
    np.testing.assert_allclose(split.probe_pitch_m, full.probe_pitch_m, rtol=0, atol=1e-9)
    ok = split.probe_margin_m > 0
    np.testing.assert_array_equal(ok, full.probe_margin_m > 0)
    # Feasible margins: the split samples the followers' states elsewhere, never above the horizon
    # and within a few zoom budgets of the full scan's.
    assert np.all(np.abs(split.probe_margin_m[ok] - full.probe_margin_m[ok]) <= 0.01)


def test_the_study_imports_no_scipy_optimize():
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from coilpath.formation import Formation\n"
        "from coilpath.studies.min_pitch import min_pitch\n"
        "front = Formation.from_runs([(1, 3.41, 0.30, 0.275), (40, 2.20, 0.30, 0.275)])\n"
        "mp = min_pitch(front, pitch_lo=0.44, pitch_hi=0.46, n_scan=3, tol=1e-3)\n"
        "print(round(mp.pitch_m, 6) >= 0.450337, 'scipy.optimize' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.split() == ["True", "False"]  # its root and its dips' minima found without it
