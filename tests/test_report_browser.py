"""The report in a real browser: headless Chromium (Debian's) driven by Playwright. It loads from
disk with no network, without console errors; the map and traces render; the replay slider and
the play button move the car and the traces' cursor.

Locally the test is skipped when Playwright or /usr/bin/chromium is missing; under CI (CI set),
where .ci/run installs both, it fails instead. RACINGLINE_SCREENSHOT=PATH also saves the
screenshot there (the README's docs/report.png).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from racingline.cli import main

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _browser_or_skip():
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        if os.environ.get("CI"):
            raise
        pytest.skip("playwright is not installed (pip install -e '.[test]')")
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail(f"{CHROMIUM} is missing (apt-get install chromium)")
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    return sync_playwright


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("browser")
    assert main(["optimize", "club", "--out", str(tmp / "mintime"), "--no-progress"]) == 0
    assert main(["optimize", "club", "--method", "mincurv", "--out", str(tmp / "mincurv"),
                 "--no-progress"]) == 0
    assert main(["drive", "club", "--laps", "2", "--out", str(tmp / "drive"),
                 "--no-progress"]) == 0
    out = tmp / "report.html"
    assert main(["report", str(tmp / "mintime"), str(tmp / "mincurv"), str(tmp / "drive"),
                 "-o", str(out)]) == 0
    return out


def test_report_in_chromium(report, tmp_path):
    sync_playwright = _browser_or_skip()
    errors: list[str] = []
    requests: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1300})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))

            def route(r):
                if r.request.url.startswith("file://"):
                    r.continue_()
                else:
                    requests.append(r.request.url)
                    r.abort()

            page.route("**/*", route)
            page.goto(report.as_uri())
            page.wait_for_function("window.racingline !== undefined", timeout=30000)
            n_laps = page.evaluate("window.racingline.data.laps.length")
            assert n_laps == 5  # mintime, mincurv, drive, its planned line, centre line
            # the map: edges, centre, every lap, corner labels, the car
            assert page.evaluate("document.querySelectorAll('#map .scatterlayer .trace')"
                                 ".length") == n_laps + 5
            path_d = page.evaluate("Array.from(document.querySelectorAll("
                                   "'#map .scatterlayer .trace path.js-line'))"
                                   ".map(p => (p.getAttribute('d') || '').length)")
            assert sum(d > 200 for d in path_d) >= n_laps + 3  # drawn, not empty
            # the traces: speed, a_x, a_y and delta t for each lap
            assert page.evaluate("document.querySelectorAll('#traces .scatterlayer .trace')"
                                 ".length") == 4 * n_laps
            assert page.evaluate("document.querySelectorAll('#laps-table tr').length") \
                == n_laps + 1
            rows = page.evaluate("document.querySelectorAll('#sector-table tr').length")
            assert rows == len(page.evaluate("window.racingline.data.corners")) + 2

            def car():
                return page.evaluate("(() => { const d = document.getElementById('map')"
                                     ".data[window.racingline.carTrace]; "
                                     "return [d.x[0], d.y[0]]; })()")

            def cursor():
                return page.evaluate("document.getElementById('traces').layout"
                                     ".shapes[0].x0")

            start = car()
            replay = page.evaluate("window.racingline.data.laps"
                                   ".find(l => l.replay).replay")
            k = len(replay["t_s"]) // 2
            page.evaluate(f"(() => {{ const s = document.getElementById('replay-slider'); "
                          f"s.value = {k}; s.dispatchEvent(new Event('input')); }})()")
            moved = car()
            assert moved != start
            assert moved == pytest.approx([replay["x_m"][k], replay["y_m"][k]])
            assert cursor() == pytest.approx(replay["s_m"][k])
            # play for a moment: the car drives on
            page.click("#replay-play")
            page.wait_for_timeout(800)
            page.click("#replay-play")
            assert page.evaluate("window.racingline.state.frame") > k
            assert car() != moved
            shot = tmp_path / "report.png"
            page.screenshot(path=str(shot), full_page=True)
            assert shot.stat().st_size > 50_000
            target = os.environ.get("RACINGLINE_SCREENSHOT")
            if target:
                shutil.copy(shot, target)
        finally:
            browser.close()
    assert errors == []
    assert requests == []  # works offline: nothing fetched from the network
