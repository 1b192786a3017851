"""The report of a real run, opened in a real headless browser (Debian's Chromium through Selenium)."""
from __future__ import annotations

import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest
from PIL import Image
from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service

from post.report import write_report

#: Installed by scripts/setup.sh --browser (the test script's set-up): Debian's chromium and chromium-driver.
CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")


@pytest.fixture(scope="module")
def browser():
    assert CHROMIUM and CHROMEDRIVER, "chromium and chromium-driver: run ./scripts/setup.sh --browser"
    options = Options()
    options.binary_location = CHROMIUM
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1280,900"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    yield driver
    driver.quit()


@pytest.fixture(scope="module")
def opened(smoke_run, browser):
    page = write_report(smoke_run)
    browser.get(page.as_uri())
    return page, browser


@pytest.mark.liggghts
def test_the_report_renders_and_every_image_loads(opened):
    page, browser = opened
    assert browser.execute_script("return document.readyState") == "complete"
    images = browser.execute_script(
        "return Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])")
    # every figure decoded by the browser itself, at the size it was drawn
    assert images and all(done and width > 300 and height > 200 for done, width, height in images)
    heading = browser.execute_script("return document.querySelector('h1').innerText")
    assert "srmgen run" in heading
    errors = [entry for entry in browser.get_log("browser") if entry["level"] == "SEVERE"]
    assert errors == []


@pytest.mark.liggghts
def test_every_link_of_the_report_leads_to_a_file_of_the_run(opened):
    page, browser = opened
    links = browser.execute_script("return Array.from(document.links).map(a => a.href)")
    assert links
    targets = [urlparse(link) for link in links]
    assert {t.scheme for t in targets} == {"file"}, "a link leaves the run folder"
    missing = [t.path for t in targets if not Path(unquote(t.path)).is_file()]
    assert missing == []
    assert all(Path(unquote(t.path)).resolve().is_relative_to(page.parent.parent.resolve()) for t in targets)


@pytest.mark.liggghts
def test_the_first_screen_shows_the_status_and_the_trust_warnings(opened, tmp_path):
    page, browser = opened
    bottom = browser.execute_script(
        "return [document.querySelector('.status').getBoundingClientRect().bottom, "
        "document.querySelector('.trust').getBoundingClientRect().bottom, window.innerHeight]")
    assert bottom[0] < bottom[2] and bottom[1] < bottom[2], bottom
    shot = tmp_path / "report.png"
    assert browser.save_screenshot(str(shot)) and browser.title.startswith(("srmgen run", "FAILED: srmgen run"))
    with Image.open(shot) as image:
        assert image.size[0] >= 1000
