"""The viewer's data (corners, speeds, exact clearance, nearest bodies per frame), its page and `coilpath view`.

What the page draws and prints is checked here against independent computations: the corners
against :func:`coilpath.geometry.body_corners`, the clearance against the all-pairs reference
:func:`coilpath.collision.clearance_all_pairs`, the nearest bodies against every pair's SAT
separation, the approach frames against a fresh trajectory at the same instant, the first-contact
frame against the first-contact study. tests/test_viewer_browser.py checks the page in Chromium.
"""

import base64
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath import viewer
from coilpath.budget import BudgetError, limit, require
from coilpath.cli import main
from coilpath.collision import PairSeparations, clearance_all_pairs
from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.geometry import body_corners, separation
from coilpath.output import MANIFEST, OutputError, read_manifest, staged_output
from coilpath.runner import preflight, run_study
from coilpath.scenario import Scenario, load_scenario
from coilpath.studies import trajectory
from coilpath.viewer import data as vdata

#: A 30-body echelon whose lead touches body 19 at 22.747488 s, after the 10 s trajectory window.
SMALL_CONTACT = """\
name = "small-contact"
[formation]
bodies = [{ count = 1, length = 1.2, width = 0.25, hole = 0.1 }, { count = 29, length = 0.9, width = 0.25, hole = 0.1 }]
[path]
pitch = 0.3
start_turns = 8.0
[turn]
pitch = 1.0
radius = 2.5
[studies.trajectory]
t_end = 10.0
dt = 0.5
[studies.min_pitch]
enabled = false
[studies.max_speed]
enabled = false
[studies.turnaround]
t_start = -10.0
t_end = 10.0
[outputs]
csv = false
workbooks = "never"
figure_formats = ["png"]
"""


def decode(text: str, dtype: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype=np.dtype(dtype).newbyteorder("<"))


@pytest.fixture(scope="module")
def small_scenario(tmp_path_factory):
    p = tmp_path_factory.mktemp("scenario") / "small_contact.toml"
    p.write_text(SMALL_CONTACT, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def small(small_scenario):
    """The small scenario's studies and its viewer data."""
    sc = load_scenario(small_scenario)
    f = sc.build_formation()
    res = {n: run_study(sc, f, n) for n in ("trajectory", "first_contact", "turn_motion")}
    d = viewer.viewer_data(
        f,
        f.labels(),
        trajectory=res["trajectory"],
        first_contact=res["first_contact"],
        turn=res["turn_motion"],
        turn_radius=sc.turn.radius,
        title=sc.name,
    )
    return sc, f, res, d


@pytest.fixture(scope="module")
def small_run(small_scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "results"
    assert main(["run", str(small_scenario), "--out", str(out), "--quiet"]) == 0
    return out


def test_coil_in_holds_the_trajectory_the_approach_and_the_first_contact(small):
    _, f, res, d = small
    traj, fc = res["trajectory"], res["first_contact"]
    assert [s.name for s in d.scenes] == ["coil-in", "turn"]
    coil = d.scenes[0]
    assert round(fc.time_s, 6) == 22.747488 and fc.bodies == (0, 19)
    # Every trajectory time, then the approach, ending exactly at the contact instant.
    assert coil.t[: traj.t.size].tolist() == traj.t.tolist()
    assert np.all(np.diff(coil.t) > 0) and coil.t[-1] == fc.time_s
    assert coil.contact == {"time_s": fc.time_s, "bodies": [0, 19], "frame": coil.n_frames - 1}
    # An approach frame is where a fresh trajectory study puts the formation at that instant.
    k = traj.t.size + 5
    again = trajectory(f, pitch=0.3, theta_lead=16 * math.pi, t_start=float(coil.t[k]), t_end=float(coil.t[k]) + 1)
    np.testing.assert_allclose(coil.corners[k], body_corners(again.state.xy[0], f), atol=2e-6)  # float32 of ~5 m
    # At the contact instant the exact clearance is zero (to the 1e-6 s refinement) between the contact's bodies.
    assert abs(coil.clearance.value[-1]) < 1e-5 and coil.clearance.pair[-1].tolist() == [0, 19]
    assert coil.clearance.value[-2] > 0


def test_every_frame_matches_the_independent_geometry_and_the_all_pairs_clearance(small):
    _, f, res, d = small
    tm = res["turn_motion"]
    turn = d.scenes[1]
    assert turn.t.tolist() == tm.t.tolist() and turn.n_bodies == f.n_bodies == 30
    np.testing.assert_array_equal(turn.corners, body_corners(tm.state.xy, f).astype(np.float32))
    np.testing.assert_allclose(turn.speed, 0.5 * (tm.state.speed[:, :-1] + tm.state.speed[:, 1:]), rtol=1e-6)
    np.testing.assert_array_equal(turn.max_speed, tm.state.speed.max(axis=1))
    ref = clearance_all_pairs(tm.state, f, horizon=viewer.VIEWER_HORIZON)
    np.testing.assert_allclose(turn.clearance.value, ref.value, rtol=0, atol=1e-12)
    assert turn.clearance.pair.tolist() == ref.pair.tolist()
    assert set(turn.phase) == {"coil-in", "arc 1", "arc 2", "coil-out"}
    assert turn.phase[list(tm.t).index(0.0)] == "arc 1"  # t = 0: the lead at the entry point


def test_nearest_bodies_are_the_closest_non_adjacent_ones_by_sat(small):
    _, f, _, d = small
    coil, horizon = d.scenes[0], d.horizon
    for k in (0, coil.n_frames // 2, coil.n_frames - 1):
        corners = coil.corners[k].astype(float)
        for i in range(f.n_bodies):
            others = [j for j in range(f.n_bodies) if abs(i - j) >= 2]
            seps = separation(corners[i][None], corners[others])
            best = int(np.argmin(seps))
            if seps[best] < horizon - 1e-5:
                assert coil.nearest[k, i] == others[best], (k, i)
                assert abs(coil.nearest_sep[k, i] - seps[best]) < 1e-5  # float32 corners
            elif seps[best] > horizon + 1e-5:
                assert coil.nearest[k, i] == -1 or coil.nearest_sep[k, i] == np.float32(horizon)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.integers(0, 7), st.integers(0, 7), st.floats(-1, 1)), max_size=30))
def test_nearest_bodies_take_the_smallest_separation_of_each_body(rows):
    rows = [(t, i, j, s) for t, i, j, s in rows if j - i >= 2]
    ps = PairSeparations(*(np.array([r[c] for r in rows], dtype=float if c == 3 else np.intp) for c in range(4)))
    near, sep = viewer.nearest_bodies(ps, 3, 8)
    for t in range(3):
        for b in range(8):
            mine = [(s, j if i == b else i) for tt, i, j, s in rows if tt == t and b in (i, j)]
            if not mine:
                assert near[t, b] == -1 and sep[t, b] == math.inf
            else:
                best = min(mine)
                assert (sep[t, b], near[t, b]) == best


@settings(max_examples=100, deadline=None)
@given(st.integers(1, 500), st.integers(2, 60), st.lists(st.integers(-5, 600), max_size=4))
def test_sampled_frames_are_sorted_keep_the_ends_and_the_kept(n, most, keep):
    idx = viewer.sample_frames(n, most, tuple(keep))
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == n - 1
    assert set(k for k in keep if 0 <= k < n) <= set(idx.tolist())
    assert idx.size <= min(n, most) + len(keep)


def test_frames_are_sampled_to_the_body_frame_budget(small, monkeypatch):
    _, f, res, _ = small
    monkeypatch.setattr(vdata, "MAX_BODY_FRAMES", 30 * 40)
    monkeypatch.setattr(vdata, "APPROACH_FRAMES", 5)
    d = viewer.viewer_data(
        f, f.labels(), trajectory=res["trajectory"], first_contact=res["first_contact"], turn=res["turn_motion"],
        turn_radius=2.5,
    )  # fmt: skip
    coil, turn = d.scenes
    assert turn.n_frames <= 15 and coil.n_frames <= 15 + 5 + 1
    assert coil.t[-1] == res["first_contact"].time_s and coil.contact["frame"] == coil.n_frames - 1


def test_the_page_is_self_contained_and_carries_the_data_exactly(small, tmp_path):
    _, f, _, d = small
    path = tmp_path / "viewer.html"
    size = viewer.write_viewer(path, d)
    html = path.read_text(encoding="utf-8")
    assert size == path.stat().st_size
    assert "http://" not in html and "https://" not in html and " src=" not in html
    assert html.count("<script") == 2  # the data and the inline script
    doc = viewer.read_viewer_document(path)
    assert doc["labels"] == f.labels()[:30] and doc["horizon"] == 1.0
    for s, ds in zip(d.scenes, doc["scenes"], strict=True):
        assert ds["t"] == s.t.tolist() and ds["n_bodies"] == 30
        np.testing.assert_array_equal(decode(ds["corners"], "f4").reshape(s.corners.shape), s.corners)
        np.testing.assert_array_equal(decode(ds["nearest"], "i4").reshape(s.nearest.shape), s.nearest)
        np.testing.assert_array_equal(decode(ds["speed"], "f4").reshape(s.speed.shape), s.speed)
        assert ds["pair"] == s.clearance.pair.tolist()
        np.testing.assert_allclose(ds["clearance"], s.clearance.value, atol=5e-8)
        np.testing.assert_allclose(ds["max_speed"], s.max_speed, atol=5e-7)
    assert doc["scenes"][0]["contact"]["bodies"] == [0, 19]


def test_reading_a_page_that_is_not_a_viewer_is_refused(tmp_path, monkeypatch):
    p = tmp_path / "viewer.html"
    p.write_text("<html>not ours</html>", encoding="utf-8")
    with pytest.raises(InputError, match="without coilpath's viewer data"):
        viewer.read_viewer_document(p)
    with pytest.raises(InputError, match=r"viewer\.html written by coilpath"):
        viewer.read_viewer_document(tmp_path / "missing.html")
    viewer.write_viewer(p, viewer.ViewerData("t", ("lead",), ()))
    monkeypatch.setattr(viewer.page, "MAX_PAGE_BYTES", 100)
    with pytest.raises(InputError, match="at most"):
        viewer.read_viewer_document(p)


def test_run_writes_the_viewer_and_view_rebuilds_it_leaving_every_other_file(small_run, tmp_path, capsys):
    out = tmp_path / "copy"
    with staged_output(out, command="run") as stage:  # a copy of the run, to rebuild in place
        for f in read_manifest(small_run)["files"]:
            (stage / f["path"]).parent.mkdir(parents=True, exist_ok=True)
            (stage / f["path"]).write_bytes((small_run / f["path"]).read_bytes())
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != MANIFEST}
    assert Path("viewer.html") in before and Path("figures/turnaround.png") in before
    assert main(["view", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out / 'viewer.html'}"
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file() and p.name != MANIFEST}
    assert after == before  # the same page from the same data, every other file unchanged
    assert read_manifest(out)["command"] == "run"


def test_view_re_runs_the_studies_of_a_scenario_and_opens_the_page(small_run, tmp_path, monkeypatch, capsys):
    out = tmp_path / "r"
    with staged_output(out, command="trajectory") as stage:
        (stage / "summary.json").write_text("{}")
    opened = []
    monkeypatch.setattr("webbrowser.open", lambda url: opened.append(url))
    uav40 = Path(__file__).resolve().parents[1] / "scenarios" / "uav40.toml"
    assert main(["view", str(out), str(uav40), "--open"]) == 0
    doc = viewer.read_viewer_document(out / "viewer.html")
    assert [s["name"] for s in doc["scenes"]] == ["coil-in", "turn"]
    assert {s["n_bodies"] for s in doc["scenes"]} == {40} and doc["title"] == "uav40"
    assert opened == [(out / "viewer.html").resolve().as_uri()]
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "summary.json", "viewer.html"]


@pytest.mark.parametrize("kind", ["missing", "not-coilpath", "no-viewer"])
def test_view_of_a_folder_without_a_viewer_is_one_line_and_exit_2(tmp_path, capsys, kind):
    out = tmp_path / "r"
    if kind == "not-coilpath":
        out.mkdir()
        (out / "mine.txt").write_text("my notes")
    elif kind == "no-viewer":
        with staged_output(out, command="run") as stage:
            (stage / "summary.json").write_text("{}")
    assert main(["view", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("coilpath: error:"), err
    if kind == "not-coilpath":
        assert (out / "mine.txt").read_text() == "my notes"
    with pytest.raises((InputError, OutputError)):
        viewer.rebuild_viewer(out)


def test_preflight_plans_the_viewer_with_the_figures_only(small_scenario):
    sc = load_scenario(small_scenario)
    plan = dict(preflight(sc))
    assert "viewer" in plan and plan["viewer"].seconds > 0
    assert "viewer" not in dict(preflight(sc.with_overrides({"outputs.viewer": False})))
    assert "viewer" not in dict(preflight(sc.with_overrides({"outputs.figures": False})))
    assert Scenario().outputs.viewer is True


def test_the_viewer_cost_grows_with_the_formation_and_is_refused_by_the_budget():
    small, big = (
        viewer.viewer_cost(bench_dragon(), 502, approach=True),
        viewer.viewer_cost(Formation.uniform(100_000, 1.0, 0.2, 0.1), 502, approach=True),
    )
    assert big.seconds > 50 * small.seconds and small.field == big.field == "formation"
    with limit(max_seconds=10.0), pytest.raises(BudgetError) as e:
        require(big)
    assert e.value.field == "formation"
    with pytest.raises(InputError, match="n_frames"):
        viewer.viewer_cost(bench_dragon(), -1)


def test_the_default_page_is_under_15_mb(tmp_path):
    sc = Scenario()
    f = sc.build_formation()
    res = {n: run_study(sc, f, n) for n in ("trajectory", "first_contact", "turn_motion")}
    d = viewer.viewer_data(
        f, f.labels(), trajectory=res["trajectory"], first_contact=res["first_contact"], turn=res["turn_motion"],
        turn_radius=sc.turn.radius,
    )  # fmt: skip
    assert [s.n_frames for s in d.scenes] == [301 + 112 + 1, 201]  # 1 s steps to 300 s, to 412.47 s, the contact
    size = viewer.write_viewer(tmp_path / "viewer.html", d)
    assert 4e6 < size < 15e6
    assert json.loads(json.dumps(viewer.page_document(d)["scenes"][0]["contact"])) == {
        "time_s": res["first_contact"].time_s,
        "bodies": [0, 8],
        "frame": 413,
    }


def test_the_pages_speed_colours_are_the_figures_colour_map_and_writing_it_loads_no_matplotlib(tmp_path):
    import subprocess
    import sys

    import matplotlib

    from coilpath.plot import SPEED_CMAP
    from coilpath.viewer.page import SPEED_COLOURS

    rgb = matplotlib.colormaps[SPEED_CMAP](np.linspace(0.0, 1.0, len(SPEED_COLOURS)))[:, :3]
    assert list(SPEED_COLOURS) == ["#" + "".join(f"{round(255 * c):02x}" for c in row) for row in rgb]
    code = (
        "import sys; from coilpath import viewer\n"
        f"viewer.write_viewer(__import__('pathlib').Path({str(tmp_path / 'v.html')!r}), "
        "viewer.ViewerData('demo', ('lead',), ()))\n"
        "print('matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False"] and (tmp_path / "v.html").stat().st_size > 0
