"""Make docs/panel.png: the panel mid-run on the MuJoCo arm (so tracking error shows).

    python tests/panel/panel_screenshot.py [OUT.png]
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from panel_harness import ROOT, ControllerProcess, PanelProcess, launch_browser  # noqa: E402


def main() -> int:
    from playwright.sync_api import sync_playwright

    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "docs", "panel.png")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as playwright:
        controller = ControllerProcess(os.path.join(tmp, "shot.db"), time_scale=1.0)
        controller.args[controller.args.index("ideal")] = "sim"
        controller.start()
        panel = PanelProcess(controller.address)
        browser = launch_browser(playwright)
        try:
            page = browser.new_page(viewport={"width": 1500, "height": 1300})
            page.goto(panel.url)
            page.wait_for_function("document.getElementById('link').classList.contains('up')")
            with open(os.path.join(ROOT, "examples", "pick_and_place.robot")) as handle:
                page.fill("#script", handle.read())
            page.fill("#filename", "pick_and_place.robot")
            page.click("#btn-send")
            page.wait_for_function("document.getElementById('line').textContent === '19'",
                                   timeout=120000)
            time.sleep(0.6)
            page.screenshot(path=out, full_page=True)
        finally:
            browser.close()
            panel.stop()
            controller.stop()
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
