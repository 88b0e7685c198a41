"""Fixtures for the panel tests: Debian's Chromium under Playwright, controllers, panels.

Browsers cannot be downloaded here, so Playwright is pointed at /usr/bin/chromium. Without it
the browser tests are skipped with the reason on a developer's machine and FAIL in CI
(CI=true): a browser test must never be skipped silently there.
"""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from panel_harness import CHROMIUM, ControllerProcess, PanelProcess, launch_browser  # noqa: E402


def _need_browser() -> None:
    reason = None
    if not os.access(CHROMIUM, os.X_OK):
        reason = f"{CHROMIUM} is missing (apt-get install chromium)"
    else:
        try:
            import playwright.sync_api  # noqa: F401
        except ImportError:
            reason = "the playwright package is missing (pip install -e '.[test]')"
    if reason is None:
        return
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"browser tests cannot run in CI: {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser():
    _need_browser()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = launch_browser(playwright)
        yield chromium
        chromium.close()


@pytest.fixture
def controllers(tmp_path):
    started = []

    def make(**options) -> ControllerProcess:
        controller = ControllerProcess(str(tmp_path / f"log{len(started)}.db"), **options)
        started.append(controller.start())
        return controller

    yield make
    for controller in started:
        controller.stop()


@pytest.fixture
def panels():
    started = []

    def make(controller: str, *args: str, env: dict | None = None) -> PanelProcess:
        panel = PanelProcess(controller, *args, env=env)
        started.append(panel)
        return panel

    yield make
    for panel in started:
        panel.stop()


@pytest.fixture
def shots(request):
    """Screenshots into tests/panel/shots/ (looked at by hand; ignored by git)."""
    folder = os.path.join(os.path.dirname(__file__), "shots")
    os.makedirs(folder, exist_ok=True)

    def take(page, name: str) -> str:
        from playwright.sync_api import TimeoutError as PlaywrightTimeout

        try:  # let the drawing (decimated, behind the numbers) catch up with the numbers
            page.wait_for_function("window.panelStats.armDrawnSeq === "
                                   "Number(document.getElementById('seq').textContent)",
                                   timeout=2000)
        except PlaywrightTimeout:
            pass  # mid-run it may never be level: take it as it is
        path = os.path.join(folder, f"{request.node.name}-{name}.png")
        page.screenshot(path=path, full_page=True)
        return path

    return take
