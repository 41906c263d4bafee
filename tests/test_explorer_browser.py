"""The explorer in a real browser: the real server (``skicarve explore``) on a free
loopback port, headless Chromium driven by Playwright.

The expected numbers come from the library itself (``sc.carved_turn``, ``sc.load_ski``,
``sc.equilibrium``) called here with the inputs the page shows, and are compared to
the page's to its display precision. Every request the page makes is recorded;
anything not addressed to the server's loopback address is aborted and fails the test.

These tests form the ``browser`` marker group. They skip where Panel, Playwright or a
Chromium binary is missing, unless ``SKICARVE_REQUIRE_BROWSER=1`` (CI), which makes a
missing browser an error. Chromium: ``$SKICARVE_CHROMIUM``, else /usr/bin/chromium or
``chromium`` on the PATH (Playwright's own browser download is not used).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from urllib.parse import urlsplit

import pytest
from helpers import CHROMIUM_ARGS

import skicarve as sc

pytestmark = pytest.mark.browser

REQUIRE = os.environ.get("SKICARVE_REQUIRE_BROWSER") == "1"
#: The page's default inputs (skicarve.explorer.app defaults).
DEFAULTS = dict(ski="A", snow="medium", mass=80.0, slope=20.0, speed=9.0, traverse=90.0)


def _unavailable(reason: str):
    if REQUIRE:
        pytest.fail(f"SKICARVE_REQUIRE_BROWSER=1 but {reason}")
    pytest.skip(reason)


def chromium_path() -> str | None:
    for cand in (
        os.environ.get("SKICARVE_CHROMIUM"),
        "/usr/bin/chromium",
        shutil.which("chromium"),
        shutil.which("chromium-browser"),
    ):
        if cand and os.path.exists(cand):
            return cand
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server():
    """The real ``skicarve explore`` on a free loopback port; yields its base URL."""
    for mod in ("panel", "playwright"):
        try:
            __import__(mod)
        except ImportError:
            _unavailable(f"{mod} is not installed (pip install -e '.[test,explorer]')")
    if chromium_path() is None:
        _unavailable("no Chromium binary (apt-get install chromium, or set SKICARVE_CHROMIUM)")
    port = _free_port()
    cmd = [sys.executable, "-m", "skicarve", "explore", "--port", str(port), "--no-browser"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    ready = threading.Event()

    def reader():
        for line in proc.stdout:
            lines.append(line)
            if "skicarve explorer: http://127.0.0.1:" in line:
                ready.set()

    threading.Thread(target=reader, daemon=True).start()
    if not ready.wait(180) or proc.poll() is not None:
        proc.kill()
        pytest.fail("the explorer did not start:\n" + "".join(lines))
    try:
        yield f"http://127.0.0.1:{port}/"
    finally:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture(scope="module")
def browser(server):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium_path(), headless=True, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Page:
    """A page of the explorer, with every request recorded and foreign ones aborted."""

    def __init__(self, browser, url):
        self.url = url
        self.ctx = browser.new_context(viewport={"width": 1400, "height": 1300}, user_agent="skicarve-test")
        self.requests: list[str] = []
        self.foreign: list[str] = []
        host = urlsplit(url).netloc

        def route(r):
            u = r.request.url
            self.requests.append(u)
            parts = urlsplit(u)
            if parts.scheme in ("http", "https", "ws", "wss") and parts.netloc != host:
                self.foreign.append(u)
                return r.abort()
            return r.continue_()

        self.ctx.route("**/*", route)
        self.page = self.ctx.new_page()
        self.page.on("websocket", lambda ws: self.requests.append(ws.url))
        self.page.goto(url)
        self.page.wait_for_selector("[data-q=radius]", timeout=60_000)

    def value(self, q: str) -> str:
        return self.page.locator(f"[data-q={q}]").first.inner_text()

    def number(self, q: str) -> float:
        m = re.match(r"\s*([-+]?\d+(?:\.\d+)?)", self.value(q))
        assert m, f"{q}: no number in {self.value(q)!r}"
        return float(m.group(1))

    def slider_input(self, key: str):
        """The text box of the editable slider ``key`` (speed, traverse, ...)."""
        return self.page.locator(f".sc-{key} input").first

    def slider_handle(self, key: str):
        return self.page.locator(f".sc-{key} .noUi-handle")

    def wait_case(self, *parts: str, timeout: float = 30.0) -> str:
        """Wait until the line above the numbers (the case they belong to) names ``parts``."""
        t_end = time.monotonic() + timeout
        while True:
            case = self.value("case")
            if all(p in case for p in parts):
                return case
            if time.monotonic() > t_end:
                raise AssertionError(f"the page shows the case {case!r}, expected {parts}")
            time.sleep(0.05)

    def close(self):
        hosts = {urlsplit(u).netloc for u in self.requests}
        self.ctx.close()
        assert not self.foreign, f"requests left the machine: {self.foreign}"
        assert hosts <= {urlsplit(self.url).netloc}, hosts


@pytest.fixture
def page(browser, server):
    pg = Page(browser, server)
    yield pg
    pg.close()


def assert_shows_turn(pg: Page, turn):
    """Radius, edging angle and max pressure equal the library's to display precision."""
    assert pg.number("radius") == pytest.approx(turn.radius, abs=0.005 + 1e-9)
    assert pg.number("edging") == pytest.approx(turn.edging_angle_deg, abs=0.05 + 1e-9)
    assert pg.number("pmax") == pytest.approx(turn.max_pressure / 1e3, abs=0.05 + 1e-9)
    assert pg.value("radius") == f"{turn.radius:.2f} m"
    assert pg.value("edging") == f"{turn.edging_angle_deg:.1f} °"
    assert pg.value("pmax") == f"{turn.max_pressure / 1e3:.1f} kPa"


def test_sliders_and_snow_match_carved_turn(page, tmp_path):
    pg = page
    ski = sc.builtin_ski(DEFAULTS["ski"])
    kw = dict(mass=DEFAULTS["mass"], slope_deg=DEFAULTS["slope"])
    assert_shows_turn(
        pg,
        sc.carved_turn(
            ski,
            sc.snow_preset(DEFAULTS["snow"]),
            speed=DEFAULTS["speed"],
            traverse_deg=DEFAULTS["traverse"],
            **kw,
        ),
    )
    speed_h, trav_h = pg.slider_handle("speed"), pg.slider_handle("traverse")
    assert speed_h.count() == 1 and trav_h.count() == 1
    speed_h.focus()
    for _ in range(6):  # step 0.1 m/s
        speed_h.press("ArrowRight")
    trav_h.focus()
    for _ in range(15):  # step 1 deg
        trav_h.press("ArrowLeft")
    pg.page.locator(".sc-snow select").select_option("soft")
    soft = sc.snow_preset("soft")
    pg.wait_case(f"k = {soft.k:.3g} N/m³", "9.6 m/s", "β 75°")
    speed = float(pg.slider_input("speed").input_value())
    traverse = float(pg.slider_input("traverse").input_value())
    assert speed == pytest.approx(9.6) and traverse == pytest.approx(75.0)
    turn = sc.carved_turn(ski, sc.snow_preset("soft"), speed=speed, traverse_deg=traverse, **kw)
    assert_shows_turn(pg, turn)
    assert pg.value("verdict") == turn.verdict()
    # the background jobs finish and report
    pg.page.wait_for_selector("[data-q=sweep-done]", timeout=60_000)
    pg.page.wait_for_selector("[data-q=diagram-done]", timeout=120_000)
    pg.page.screenshot(path=tmp_path / "explorer.png", full_page=True)
    docs = os.environ.get("SKICARVE_SCREENSHOT")
    if docs:  # the docs' picture: SKICARVE_SCREENSHOT=docs/explorer.png
        shutil.copy(tmp_path / "explorer.png", docs)
    assert (tmp_path / "explorer.png").stat().st_size > 10_000


def test_too_fast_shows_the_librarys_message(page):
    pg = page
    box = pg.slider_input("speed")
    box.fill("30")
    box.press("Enter")
    with pytest.raises(sc.NoCarvedTurnError) as exc:
        sc.carved_turn(
            sc.builtin_ski("A"), sc.snow_preset("medium"), mass=80, speed=30, slope_deg=20, traverse_deg=90
        )
    pg.page.wait_for_selector("[data-q=message]", timeout=10_000)
    assert pg.value("message") == str(exc.value)
    assert "Traceback" not in pg.page.content()


def test_malformed_ski_file_shows_the_one_line_error(page, tmp_path):
    pg = page
    bad = tmp_path / "ski_in_mm.toml"
    bad.write_text(
        'name = "bad"\n[stations]\nx = [-0.8, -0.4, 0, 0.4, 0.8]\n'
        "half_width = [50, 40, 33, 40, 50]\ncamber = [0.01, 0.005, 0.005, 0.005, 0.01]\n"
        "EI = [100, 300, 400, 300, 100]\nGJ = [50, 80, 90, 80, 50]\n"
        "line_density = [1, 1, 1, 1, 1]\n"
    )
    with pytest.raises(sc.InputError) as exc:
        sc.load_ski(bad)
    pg.page.locator("input[type=file]").set_input_files(str(bad))
    pg.page.wait_for_selector("[data-q=message]", timeout=20_000)
    shown = pg.value("message")
    assert shown == str(exc.value) and "\n" not in shown


def test_static_tab_matches_equilibrium(page):
    pg = page
    pg.page.get_by_text("Static load", exact=True).click()
    pg.wait_case("static: Fz = 1200 N, φ₀ = 50.0°")
    eq = sc.equilibrium(sc.builtin_ski("A"), sc.snow_preset("medium"), Fz=1200, edging_angle_deg=50)
    assert pg.value("radius") == f"{eq.turn_radius:.2f} m"
    assert pg.value("edging") == f"{eq.edging_angle_deg:.1f} °"
    assert pg.value("pmax") == f"{eq.max_pressure / 1e3:.1f} kPa"
    assert pg.value("Mx") == f"{eq.Mx:.1f} N m"
