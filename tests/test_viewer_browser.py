"""viewer.html in a real browser: headless Chromium (Debian's package) driven by Playwright, from disk, network blocked.

Every request that is not a ``file:`` URL is routed to a handler that counts and aborts it (there
must be none); console errors fail the test. The default scenario's page is checked for that and
for the first-contact instant against summary.json; a 30-body scenario for the slider, the drawn
bodies, hover and click, play and pause, and the printed numbers against independent computations.

Skipped, with the reason shown, only where /usr/bin/chromium or the playwright package is missing
(``.ci/run`` installs Chromium, so CI runs it).
"""

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest

from coilpath.collision import clearance_all_pairs
from coilpath.geometry import separation
from coilpath.runner import run_scenario, run_study
from coilpath.scenario import Scenario, load_scenario
from coilpath.viewer import VIEWER_HORIZON, VIEWER_ONLY
from test_viewer import SMALL_CONTACT

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - the test extra installs it
    sync_playwright = None

CHROMIUM = Path("/usr/bin/chromium")
#: As root Chromium needs --no-sandbox; the rest keep it from reaching out to the (closed) network.
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

pytestmark = [
    pytest.mark.skipif(
        sync_playwright is None, reason="the playwright package is not installed (pip install '.[test]')"
    ),
    pytest.mark.skipif(
        not CHROMIUM.exists(), reason="no /usr/bin/chromium (Debian: apt-get install chromium; .ci/run installs it)"
    ),
]


@pytest.fixture(scope="module")
def browser():
    """A Chromium with a fresh user-data folder, for the whole module."""
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path=str(CHROMIUM), args=ARGS, headless=True, viewport={"width": 1280, "height": 860}
        )
        try:
            yield ctx
        finally:
            ctx.close()


class Page:
    """A page opened from disk with every non-file request counted and aborted, and its console errors."""

    def __init__(self, ctx, path: Path) -> None:
        self.blocked: list[str] = []
        self.requests: list[str] = []
        self.errors: list[str] = []
        self.page = page = ctx.new_page()
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))
        page.on("request", lambda r: self.requests.append(r.url))
        page.route("**/*", self._route)
        page.goto(path.resolve().as_uri())
        page.wait_for_function("window.coilpathViewer !== undefined")

    def _route(self, route) -> None:
        url = route.request.url
        if url.startswith("file:"):
            route.continue_()
        else:
            self.blocked.append(url)
            route.abort()

    def state(self) -> dict:
        return self.page.evaluate("window.coilpathViewer.state()")

    def drawn(self) -> int:
        return int(self.page.get_attribute("#view", "data-bodies-drawn"))

    def check_clean(self) -> None:
        assert self.errors == [] and self.blocked == []
        assert all(u.startswith("file:") for u in self.requests), self.requests

    def close(self) -> None:
        self.check_clean()
        self.page.close()


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """The default scenario through the one pipeline (the studies the page shows), once."""
    out = tmp_path_factory.mktemp("default") / "results"
    run_scenario(Scenario().with_overrides(VIEWER_ONLY), out)
    return out


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    path = tmp_path_factory.mktemp("small") / "small.toml"
    path.write_text(SMALL_CONTACT, encoding="utf-8")
    sc = load_scenario(path)
    out = path.parent / "results"
    run_scenario(sc, out)
    f = sc.build_formation()
    return out, sc, f, run_study(sc, f, "trajectory")


def test_the_default_page_opens_from_disk_with_the_network_blocked_and_makes_no_requests(browser, default_run):
    page = Page(browser, default_run / "viewer.html")
    s = page.state()
    assert s["scene"] == "coil-in" and s["nBodies"] == 223 == s["bodiesDrawn"] == page.drawn()
    assert page.requests == [(default_run / "viewer.html").resolve().as_uri()]
    page.close()


def test_at_the_first_contact_the_page_reports_the_bodies_and_time_of_summary_json(browser, default_run):
    fc = json.loads((default_run / "summary.json").read_text(encoding="utf-8"))["first_contact"]
    page = Page(browser, default_run / "viewer.html")
    page.page.click("#goto-contact")
    s = page.state()
    assert s["time"] == fc["time_s"] and s["pair"] == fc["bodies"] == [0, 8]
    assert s["text"]["time"] == f"{fc['time_s']:.6f} s" == "412.473838 s"
    assert s["text"]["contact"] == "412.473838 s, bodies 0–8"
    assert s["text"]["clearance"] == "0.0000 m, bodies 0–8 (contact)"
    assert page.page.input_value("#slider") == str(s["frame"]) and page.page.is_visible("#contact-mark")
    page.close()


def _canvas(page) -> bytes:
    return page.page.locator("#view").screenshot()


def test_the_slider_moves_the_formation_and_every_body_is_drawn(browser, small):
    out, _, f, traj = small
    page = Page(browser, out / "viewer.html")
    first, legend = _canvas(page), page.page.locator("#legend").screenshot()
    page.page.locator("#slider").fill("12")  # the range input, as a user drags it
    s = page.state()
    assert s["frame"] == 12 and s["time"] == traj.t[12] == 6.0 and s["text"]["time"] == "6 s"
    assert _canvas(page) != first  # the formation moved
    assert page.page.locator("#legend").screenshot() == legend  # the speed scale of the scene did not
    for scene, frames in ((0, (0, 12, -1)), (1, (0, 20, -1))):
        page.page.select_option("#scene", str(scene))
        n = page.page.evaluate(f"window.coilpathViewer.scenes[{scene}].nFrames")
        for k in frames:
            page.page.locator("#slider").fill(str(k % n))
            assert page.drawn() == f.n_bodies == 30 == page.state()["nBodies"]
    assert page.state()["text"]["time"] == "10 s"  # the turn scene's last time
    page.close()


def test_the_printed_speed_and_clearance_are_the_independent_ones(browser, small):
    out, _, f, traj = small
    page = Page(browser, out / "viewer.html")
    for k in (0, 7, 20):
        page.page.locator("#slider").fill(str(k))
        text = page.state()["text"]
        v = traj.state.speed[k]
        assert text["maxSpeed"] == f"{v.max():.6f} m/s (handle {int(np.argmax(v))})"
        ref = clearance_all_pairs(traj.state.at(k), f, horizon=VIEWER_HORIZON)
        i, j = ref.pair[0]
        assert text["clearance"] == f"{ref.value[0]:.4f} m, bodies {i}–{j}"
    page.close()


def test_hover_and_click_name_the_body_its_speed_and_nearest_body(browser, small):
    out, _, f, traj = small
    page = Page(browser, out / "viewer.html")
    k, b = 10, 12
    page.page.locator("#slider").fill(str(k))
    from coilpath.geometry import body_corners

    corners = body_corners(traj.state.xy[k], f)
    centre = corners[b].mean(axis=0)
    xy = page.page.evaluate(f"window.coilpathViewer.toScreen({centre[0]}, {centre[1]})")
    page.page.mouse.move(xy["x"], xy["y"])
    tip = page.page.locator("#tip")
    assert tip.is_visible()
    others = [j for j in range(f.n_bodies) if abs(j - b) >= 2]
    seps = separation(corners[b][None], corners[others])
    j = others[int(np.argmin(seps))]
    assert seps.min() < VIEWER_HORIZON
    labels = f.labels("en")  # the page names bodies in English
    speed = 0.5 * (traj.state.speed[k, b] + traj.state.speed[k, b + 1])
    head = f"#{b} {labels[b]} · speed "
    text = tip.text_content()
    assert text.startswith(head) and f" m/s · nearest #{j} {labels[j]} at " in text
    shown_speed = float(text[len(head) :].split(" ")[0])
    shown_sep = float(text.rsplit(" at ", 1)[1].split(" ")[0])
    assert math.isclose(shown_speed, speed, abs_tol=5e-5 + 1e-6) and math.isclose(shown_sep, seps.min(), abs_tol=6e-5)
    page.page.mouse.click(xy["x"], xy["y"])
    assert page.page.text_content("#selected") == text  # kept after a click
    page.page.mouse.move(5, 5)
    assert not tip.is_visible()
    page.close()


def test_play_advances_the_time_and_pause_stops_it(browser, small):
    out, *_ = small
    page = Page(browser, out / "viewer.html")
    page.page.select_option("#rate", "5")
    page.page.click("#play")
    page.page.wait_for_function("window.coilpathViewer.state().frame >= 3", timeout=10_000)
    page.page.click("#play")  # pause
    frame = page.state()["frame"]
    page.page.wait_for_timeout(300)
    assert page.state()["frame"] == frame and page.page.text_content("#play") == "▶ play"
    page.close()


def test_a_page_with_one_frame_or_nothing_to_show_loads_without_errors(browser, tmp_path):
    from coilpath.formation import bench_dragon
    from coilpath.studies import first_contact
    from coilpath.viewer import ViewerData, viewer_data, write_viewer

    f = bench_dragon()
    only_contact = viewer_data(f, f.labels("en"), first_contact=first_contact(f), turn_radius=4.5)
    for name, data in (("one", only_contact), ("none", ViewerData("nothing", tuple(f.labels("en")), ()))):
        write_viewer(tmp_path / f"{name}.html", data)
        page = Page(browser, tmp_path / f"{name}.html")
        s = page.page.evaluate("window.coilpathViewer.scenes")
        assert [x["nFrames"] for x in s] == ([1] if name == "one" else [])
        if name == "one":
            assert page.state()["pair"] == [0, 8] and page.drawn() == 223
        page.close()
