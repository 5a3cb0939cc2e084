"""Headless Chromium for the browser tests: Debian's chromium, driven by Playwright.

Playwright's own browser downloads are never used. Without chromium (or Playwright) the
browser tests skip on a laptop; with RNA_REQUIRE_BROWSER=1 (CI) they fail instead.
"""

import os
import shutil
from pathlib import Path

import pytest

try:
    from playwright.sync_api import expect
except ImportError:  # a laptop without Playwright: start_chromium skips (or fails in CI)
    expect = None
else:
    # Two cores shared by a live server, a worker and Chromium: a page may take a while.
    expect.set_options(timeout=15_000)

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


# axe-core, pinned in package.json and installed by `make install` / `make test` (npm ci).
AXE = Path(__file__).resolve().parent.parent / "node_modules" / "axe-core" / "axe.min.js"
# The impacts an accessibility check refuses.
AXE_REFUSED = ("serious", "critical")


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


def axe_violations(page) -> list[dict]:
    """axe-core's serious and critical violations on the page as it is now."""
    if not AXE.is_file():
        _unavailable(f"no axe-core at {AXE} (make install, or npm ci)")
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        page.add_script_tag(path=str(AXE))
    results = page.evaluate("async () => await axe.run(document, {resultTypes: ['violations']})")
    return [
        {
            "rule": v["id"],
            "impact": v["impact"],
            "help": v["help"],
            "where": [node["target"] for node in v["nodes"]][:5],
        }
        for v in results["violations"]
        if v["impact"] in AXE_REFUSED
    ]


# Layout facts, measured in the page: every element matching ``inner`` lies within the box of
# its nearest ``outer`` ancestor (a pixel of rounding allowed).
_OUTSIDE = """([inner, outer]) => {
  const out = [];
  const at = (r) => [r.left, r.top, r.right, r.bottom].map(Math.round).join(",");
  for (const el of document.querySelectorAll(inner)) {
    const box = el.closest(outer);
    if (!box || el.offsetParent === null) continue;
    const a = el.getBoundingClientRect(), b = box.getBoundingClientRect();
    const spills = a.left < b.left - 1 || a.right > b.right + 1
      || a.top < b.top - 1 || a.bottom > b.bottom + 1;
    const name = `${el.tagName.toLowerCase()}#${el.id}.${el.className.baseVal ?? el.className}`;
    if (spills) out.push(`${name} ${at(a)} outside ${at(b)}`);
  }
  return out;
}"""


def overflowing(page, inner: str, outer: str) -> list[str]:
    """The ``inner`` elements that spill out of their ``outer`` box, described; [] when none."""
    return page.evaluate(_OUTSIDE, [inner, outer])


def page_overflows_sideways(page) -> bool:
    return page.evaluate("document.documentElement.scrollWidth > window.innerWidth + 1")
