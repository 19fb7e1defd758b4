"""Headless Chromium for the tests (Debian's `chromium` and
`chromium-driver`, driven by selenium; `.ci/run` installs them): WebGL in
software, a page's uncaught errors collected from its start."""

import contextlib
import shutil
import tempfile
from pathlib import Path

import pytest

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    # WebGL in software (SwiftShader) without a GPU: Chromium 150 falls
    # back to it by itself but warns that the fallback is deprecated.
    "--enable-unsafe-swiftshader",
]
# Every uncaught error and unhandled rejection of the page, from its start.
CATCH_ERRORS = """
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message)));
window.addEventListener('unhandledrejection',
    e => window.__errors.push('unhandled rejection: ' + String(e.reason)));
"""


def _executable(name):
    found = shutil.which(name) or f"/usr/bin/{name}"
    return found if Path(found).is_file() else None


@contextlib.contextmanager
def chromium(width, height):
    """A selenium driver of headless Chromium with a `width` x `height`
    viewport; skips the test where Chromium or its driver is missing."""
    browser, driver_path = _executable("chromium"), _executable("chromedriver")
    if browser is None or driver_path is None:
        pytest.skip(
            "no chromium/chromedriver installed (Debian: apt-get install "
            "chromium chromium-driver); not tested in a browser"
        )
    webdriver = pytest.importorskip("selenium.webdriver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = browser
    for flag in [*FLAGS, f"--window-size={width},{height}"]:
        options.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="chromium-profile-")
    options.add_argument(f"--user-data-dir={profile}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(options=options, service=Service(driver_path))
    try:
        driver.execute_cdp_cmd(
            "Emulation.setDeviceMetricsOverride",
            {
                "width": width,
                "height": height,
                "deviceScaleFactor": 1,
                "mobile": False,
            },
        )
        driver.execute_cdp_cmd(
            "Page.addScriptToEvaluateOnNewDocument", {"source": CATCH_ERRORS}
        )
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


def page_errors(driver):
    """The page's uncaught errors and the browser's SEVERE log lines."""
    logged = [
        e["message"]
        for e in driver.get_log("browser")
        if e["level"] == "SEVERE"
    ]
    return driver.execute_script("return window.__errors || []") + logged
