"""End to end in a real browser: Debian's chromium, driven by playwright.

Loads the viewer, waits for the GUI (it arrives over the websocket) and the
canvas, presses "pick", and checks the canvas is not blank and changes.
"""

import io
import shutil

import numpy as np
import pytest
from PIL import Image

from grasping.live import LiveApp, LiveConfig

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]

pytestmark = pytest.mark.skipif(shutil.which("chromium") is None,
                                reason="Debian's chromium is not installed (.ci/run installs it)")


def _canvas(page) -> np.ndarray:
    # Software WebGL draws slowly on a loaded machine (one with most of its CPU stolen by
    # the host timed out at playwright's default 30 s), and a screenshot waits for the
    # canvas to hold still across two frames.
    png = page.locator("canvas").first.screenshot(timeout=120_000)
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.float32)


def test_viewer_shows_the_scene_and_picks_from_the_button(tmp_path):
    from playwright.sync_api import sync_playwright

    app = LiveApp(LiveConfig(port=0, objects=2, seed=1))
    app.estimator_in.value = "oracle"
    app.speed = 8.0
    app.wait_idle()
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch_persistent_context(
                str(tmp_path / "profile"), executable_path=CHROMIUM, args=FLAGS,
                headless=True, viewport={"width": 1000, "height": 700})
            page = browser.new_page()
            page.goto(app.url(), timeout=60_000)
            page.get_by_text("Connected").wait_for(timeout=60_000)
            page.get_by_role("button", name="pick", exact=True).wait_for(timeout=60_000)
            page.locator("canvas").first.wait_for(timeout=60_000)
            page.wait_for_timeout(4000)  # meshes stream in and the first frames draw
            before = _canvas(page)
            page.screenshot(path=str(tmp_path / "before.png"))
            page.get_by_role("button", name="pick", exact=True).click()
            page.wait_for_timeout(500)
            app.wait_idle()
            page.wait_for_timeout(2000)
            after = _canvas(page)
            page.screenshot(path=str(tmp_path / "after.png"))
            browser.close()
        # The client is gone: the server keeps working.
        app.actions.put("perceive")
        app.wait_idle()
        assert "perceived" in app.status.content
    finally:
        app.stop()
    assert before.std() > 10, "blank canvas"
    assert app.counters["attempted"] == 1
    assert np.abs(after - before).mean() > 1.0, "the canvas did not change after the pick"
