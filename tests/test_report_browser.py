"""``report.html`` of a quick run, opened in a real (headless) browser.

Builds ``vpfea validate --quick`` (renders included where pyvista can render off screen) and
opens the report in headless Chromium through selenium: every image loads (natural width
above zero), every internal link (``href="#..."``) resolves to an element id, the browser logs
no error (level SEVERE), and the section headings are the studies run, in order, with their
titles (``summary.json``).  Skipped with the reason when selenium, chromium or chromedriver is
missing (Debian: ``apt-get install chromium chromium-driver``; ``pip install selenium``).

Run it with ``python -m pytest -m slow tests/test_report_browser.py``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

#: where Debian's chromium and chromium-driver put their programs (overridable for other systems)
CHROMIUM = os.environ.get("VPFEA_CHROMIUM", shutil.which("chromium") or "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("VPFEA_CHROMEDRIVER", shutil.which("chromedriver") or "/usr/bin/chromedriver")


def _require_browser() -> None:
    """pytest.skip with the reason when selenium, chromium or chromedriver is missing."""
    try:
        import selenium  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"selenium not installed ({exc}); pip install selenium")
    for prog, pkg in ((CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")):
        if not (Path(prog).is_file() and os.access(prog, os.X_OK)):
            pytest.skip(f"{prog} not found; apt-get install {pkg} (or set VPFEA_CHROMIUM / VPFEA_CHROMEDRIVER)")


def _driver(profile: Path):
    """A headless Chromium driven by selenium, or pytest.skip with the reason."""
    _require_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for arg in (
        "--headless",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1400,1000",
        f"--user-data-dir={profile}",
    ):
        opts.add_argument(arg)
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        opts.add_argument("--no-sandbox")  # Chromium refuses to run as root with its sandbox
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    # an explicit driver path: selenium-manager is not asked to download anything
    try:
        return webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER), options=opts)
    except Exception as exc:  # a browser that cannot start here is an environment fact, not a report bug
        pytest.skip(f"headless chromium did not start: {type(exc).__name__}: {str(exc).splitlines()[0]}")


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    _require_browser()  # before the run: a machine without a browser skips in a second
    out = tmp_path_factory.mktemp("report")
    cache = tmp_path_factory.mktemp("cache")
    cmd = [sys.executable, "-m", "validation.cli", "validate", "--quick", "--out", str(out), "--cache", str(cache)]
    proc = subprocess.run(cmd + ["--json"], capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, json.loads(proc.stdout)


def test_report_html_in_headless_chromium(quick_report, tmp_path):
    out, summary = quick_report
    driver = _driver(tmp_path / "chromium-profile")
    try:
        driver.set_page_load_timeout(120)
        driver.get((out / "report.html").resolve().as_uri())
        driver.execute_async_script(  # wait until every image has loaded or failed
            "const done = arguments[arguments.length - 1];"
            "Promise.all(Array.from(document.images).map(i => i.complete ? null :"
            " new Promise(r => { i.onload = r; i.onerror = r; }))).then(() => done(true));"
        )
        images = driver.execute_script(
            "return Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth, i.naturalHeight]);"
        )
        links = driver.execute_script(
            "return Array.from(document.querySelectorAll('a[href^=\"#\"]')).map(a => a.getAttribute('href'));"
        )
        dangling = driver.execute_script(
            "return Array.from(document.querySelectorAll('a[href^=\"#\"]')).map(a => a.getAttribute('href'))"
            ".filter(h => !document.getElementById(decodeURIComponent(h.slice(1))));"
        )
        headings = driver.execute_script(
            "return Array.from(document.querySelectorAll('h2')).map(h => [h.dataset.study || '', h.textContent]);"
        )
        log = driver.get_log("browser")
    finally:
        driver.quit()

    assert len(images) == len(summary["figures"]) > 0, (len(images), len(summary["figures"]))
    broken = [alt for alt, complete, w, h in images if not (complete and w > 0 and h > 0)]
    assert not broken, f"images that did not load: {broken}"

    assert links, "the report has no internal links (contents)"
    assert not dangling, f"internal links without a target id: {dangling}"
    figure_ids = {f"#{fi['id']}" for fi in summary["figure_info"]}
    assert figure_ids <= set(links), f"figures missing from the contents: {sorted(figure_ids - set(links))}"

    severe = [e for e in log if e.get("level") == "SEVERE"]
    assert not severe, f"browser console errors: {severe}"

    studies = summary["studies"]
    assert [s for s, _ in headings] == list(studies), "section headings are not the studies run, in order"
    assert [t.strip() for _, t in headings] == [v["title"] for v in studies.values()]
