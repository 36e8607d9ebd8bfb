"""The book built from the smoke-executed notebooks, and what a browser shows of it.

The book is built once per session into ``build/site/smoke/_build/html`` (notebooks that
``test_notebooks.py`` already executed are reused).  The browser test drives headless Chromium
through Playwright; it skips, saying why, where either is missing.  ``.ci/run`` installs
Chromium, so CI always runs it.
"""

import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from lfdbook.book import harness

SCREENSHOTS = harness.BUILD_DIR / "screenshots"


@pytest.fixture(scope="session")
def smoke_book(request) -> Path:
    from .conftest import NOTEBOOK_FILE, wait_for_notebooks

    # under pytest-xdist the other worker may still be executing the last notebooks of this run
    wait_for_notebooks([item.callspec.params["source"].stem for item in request.session.items
                        if item.path.name == NOTEBOOK_FILE and hasattr(item, "callspec")])
    index = harness.build_book("smoke")
    return index.parent


def test_book_has_index_tour_and_report(smoke_book):
    assert (smoke_book / "index.html").exists()
    tour = (smoke_book / "executed" / "00_tour.html").read_text()
    # executed outputs are on the page: printed text, figures and the 3-D scene
    assert "tracking error: rms" in tour
    assert len(re.findall(r'<img[^>]+src="[^"]*\.png"', tour)) >= 4
    assert tour.count('class="lfdbook-meshcat"') == 1
    report = (smoke_book / "report.html").read_text()
    assert "targets have a result so far" in report
    assert "Table 4.1" in report and "Figures 4.11-4.12" in report and "Figures 4.13-4.16" in report


@pytest.mark.parametrize("page,scenes", [("03c_local_controller", 1), ("03e_pipeline", 1),
                                         ("04c_baxter_obstacle", 2),
                                         ("04d_baxter_pick_place", 1),
                                         ("05b_adroit_hammer", 3), ("05c_ur10_bottle", 3)])
def test_robot_chapters_show_their_3d_scenes(smoke_book, page, scenes):
    html = (smoke_book / "executed" / f"{page}.html").read_text()
    assert html.count('class="lfdbook-meshcat"') == scenes


def test_pages_load_nothing_from_the_network(smoke_book):
    for page in ("intro.html", "executed/00_tour.html", "report.html"):
        text = (smoke_book / page).read_text()
        remote = re.findall(r'<(?:script|link|img|iframe)[^>]+(?:src|href)="(https?:)?//[^"]+"',
                            text)
        assert remote == [], f"{page} loads {remote}"
    # pages with math load the local MathJax copy (Sphinx adds it only where there is math)
    tour = (smoke_book / "executed" / "00_tour.html").read_text()
    assert 'src="../_static/mathjax/tex-chtml.js' in tour
    assert (smoke_book / "_static" / "mathjax" / "tex-chtml.js").exists()


CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
                 "--enable-unsafe-swiftshader", "--disable-background-networking",
                 "--disable-component-update", "--no-first-run"]


def _chromium() -> str | None:
    return os.environ.get("LFDBOOK_CHROMIUM") or shutil.which("chromium") or shutil.which(
        "chromium-browser")


def _browser():
    """Chromium's path and Playwright's sync API; skips (or fails under
    ``LFDBOOK_REQUIRE_BROWSER=1``) where either is missing."""
    chromium = _chromium()
    if chromium is None:
        if os.environ.get("LFDBOOK_REQUIRE_BROWSER") == "1":
            pytest.fail("LFDBOOK_REQUIRE_BROWSER=1 but Chromium is not installed")
        pytest.skip("Chromium not found (apt-get install chromium; .ci/run does this)")
    return chromium, pytest.importorskip("playwright.sync_api", reason="playwright not installed")


def _distinct_colours(img: np.ndarray) -> int:
    q = (img[..., :3] // 8).astype(np.int32)  # 32 levels per channel
    return len(np.unique(q[..., 0] * 1024 + q[..., 1] * 32 + q[..., 2]))


@pytest.mark.browser
def test_tour_page_and_its_3d_scene_render_in_chromium(smoke_book):
    chromium, playwright = _browser()
    from PIL import Image

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    url = (smoke_book / "executed" / "00_tour.html").as_uri()
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(url)
        page.wait_for_load_state("load")
        # MathJax (local copy) typesets the page's equations
        page.wait_for_selector("mjx-container", timeout=20_000)
        page.screenshot(path=str(SCREENSHOTS / "tour_top.png"))
        frame_el = page.locator("iframe.lfdbook-meshcat")
        frame_el.scroll_into_view_if_needed()
        frame = frame_el.element_handle().content_frame()
        frame.wait_for_function("window.lfdbookSceneReady === true", timeout=20_000)
        page.wait_for_timeout(1500)  # let WebGL draw a few animation frames
        frame_el.screenshot(path=str(SCREENSHOTS / "tour_scene.png"))
        browser.close()

    top = np.asarray(Image.open(SCREENSHOTS / "tour_top.png").convert("RGB"))
    assert _distinct_colours(top) > 20, "the tour page looks blank"
    scene = np.asarray(Image.open(SCREENSHOTS / "tour_scene.png").convert("RGB")).astype(int)
    assert _distinct_colours(scene) > 150, "the 3-D scene looks blank"
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    orange = (r > 180) & (g > 60) & (g < 170) & (b < 90)  # the fingertip sphere
    green = (g > 110) & (r < 120) & (b < 120) & (g - r > 50)  # the mesh marker
    assert orange.sum() > 30, f"fingertip not drawn ({orange.sum()} orange pixels)"
    assert green.sum() > 5, f"mesh marker not drawn ({green.sum()} green pixels)"


def test_report_opens_with_the_claims_and_links_existing_sections(smoke_book):
    from lfdbook.book.claims import CLAIMS, FIGURE_DIR

    report = (smoke_book / "report.html").read_text()
    assert report.index("Claims at a glance") < report.index("targets have a result so far")
    assert re.search(r'<img[^>]+src="[^"]*(_images|' + FIGURE_DIR + r')/table_4_1[^"]*\.png"',
                     report), "the report's figures are missing"
    for claim in CLAIMS:
        assert f'href="{claim.link}"' in report, claim.id
        page = smoke_book / claim.link.split("#")[0]
        assert page.exists(), (claim.id, page)
        assert f'id="{claim.section[1]}"' in page.read_text(), (claim.id, claim.section)


@pytest.mark.browser
def test_report_claims_table_shows_its_status_column_at_1280_px(smoke_book):
    """The claims table fits a 1280-px window: no horizontal scroll, the status column visible.

    Screenshots: ``build/screenshots/report_claims.png`` (the window) and
    ``build/screenshots/report_claims_table.png`` (the table).
    """
    chromium, playwright = _browser()

    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto((smoke_book / "report.html").as_uri())
        page.wait_for_load_state("load")
        table = page.locator(".lfdbook-claims table").first
        table.scroll_into_view_if_needed()
        page.screenshot(path=str(SCREENSHOTS / "report_claims.png"))
        page.evaluate("window.scrollTo(0, 0)")  # a full-page shot taken from the top
        box = page.evaluate("""() => {
            const r = document.querySelector('.lfdbook-claims table').getBoundingClientRect();
            return {x: r.x + window.scrollX, y: r.y + window.scrollY, width: r.width,
                    height: r.height};
        }""")
        page.screenshot(path=str(SCREENSHOTS / "report_claims_table.png"), full_page=True,
                        clip=box)
        m = table.evaluate("""t => {
            const box = t.parentElement;  // the theme's scroll container (or the wrapper)
            const head = [...t.querySelectorAll('thead th')];
            const col = head.findIndex(th => th.textContent.trim().startsWith('holds'));
            const cells = [...t.querySelectorAll('tbody tr')].map(r => r.children[col]);
            const de = document.documentElement;
            return {col, n: cells.length, status: head[col].textContent.trim(),
                    right: Math.max(...[head[col], ...cells].map(
                        c => c.getBoundingClientRect().right)),
                    boxRight: box.getBoundingClientRect().right,
                    boxScroll: box.scrollWidth, boxClient: box.clientWidth,
                    pageScroll: de.scrollWidth, pageClient: de.clientWidth,
                    window: window.innerWidth};
        }""")
        # and every number table of the report fits too
        wide = page.evaluate("""() => [...document.querySelectorAll('table')].map(t => ({
            head: (t.closest('section')?.querySelector('h2, h3')?.textContent || '').trim(),
            scroll: t.parentElement.scrollWidth, client: t.parentElement.clientWidth}))
            .filter(r => r.scroll > r.client + 1)""")
        browser.close()
    assert wide == [], f"report tables that scroll sideways at 1280 px: {wide}"
    assert m["col"] >= 0 and m["n"] >= 10, m
    assert m["boxScroll"] <= m["boxClient"] + 1, f"the claims table scrolls sideways: {m}"
    assert m["pageScroll"] <= m["pageClient"] + 1, f"the page scrolls sideways: {m}"
    assert m["right"] <= min(m["window"], m["boxRight"]) + 1, f"status column cut off: {m}"
