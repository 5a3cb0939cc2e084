"""Headless Chromium for the browser tests: Debian's chromium, driven by Playwright.

Playwright's own browser downloads are never used. Without chromium (or Playwright) the
browser tests skip on a laptop; with RNA_REQUIRE_BROWSER=1 (CI) they fail instead.
"""

import os
import shutil

import pytest

try:
    from playwright.sync_api import expect
except ImportError:  # a laptop without Playwright: start_chromium skips (or fails in CI)
    expect = None

CHROMIUM = os.environ.get("RNA_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    # The camera and microphone: granted without a prompt, and fed by Chromium's test
    # pattern and beep, so the page streams real JPEG frames and real sound levels.
    "--use-fake-ui-for-media-stream",
    "--use-fake-device-for-media-stream",
]


def _unavailable(reason: str):
    if os.environ.get("RNA_REQUIRE_BROWSER") == "1":
        pytest.fail(f"{reason} (RNA_REQUIRE_BROWSER=1: CI needs the browser tests)")
    pytest.skip(reason)


def start_chromium():
    """(playwright, browser), started; stop both with ``stop_chromium``."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _unavailable("Playwright is not installed (pip install playwright)")
    if not (os.path.isfile(CHROMIUM) or shutil.which(CHROMIUM)):
        _unavailable(f"no chromium at {CHROMIUM} (apt-get install chromium)")
    playwright = sync_playwright().start()
    try:
        browser = playwright.chromium.launch(
            executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True
        )
    except Exception:
        playwright.stop()
        raise
    return playwright, browser


def stop_chromium(playwright, browser) -> None:
    try:
        browser.close()
    finally:
        playwright.stop()
