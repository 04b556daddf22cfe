"""Screenshot of the committed report's HTML at a typeset proof, for the README and docs.

Opens docs/assignment/run/report.html in a headless Chromium (Debian's ``chromium``,
driven by Playwright), 1280 px wide, scrolls to the answer of item 3(i) (the proof that
shaping keeps the optimal policies) and saves the screen as
docs/assignment/report-proof.png. Run it after regenerating the committed report:

    orl report docs/assignment/run --format html --out /tmp/orl-html
    python docs/assignment/screenshot.py /tmp/orl-html/report.html
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ARGS = ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking"]


def main(argv: list[str]) -> int:
    from playwright.sync_api import sync_playwright

    page_file = Path(argv[0]) if argv else HERE / "run" / "report.html"
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        print("no chromium on PATH (apt-get install chromium)", file=sys.stderr)
        return 2
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 860})
            page.goto(page_file.resolve().as_uri(), wait_until="load")
            page.locator('section[data-item="3(i)"]').scroll_into_view_if_needed()
            page.evaluate(
                "document.querySelector('section[data-item=\"3(i)\"]').scrollIntoView(true)"
            )
            page.screenshot(path=str(HERE / "report-proof.png"))
        finally:
            browser.close()
    print(HERE / "report-proof.png")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
