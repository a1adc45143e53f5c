"""Fixtures shared by test modules: ``browser``, a headless Chromium driven by Playwright."""

from __future__ import annotations

import os

import pytest
from monitor_support import chromium_path


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium from the system's packages (browser downloads are not used). Skipped where it
    is missing, except in CI (``CI=true``), where .ci/run installs it and a missing browser fails."""
    executable = chromium_path()
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        sync_playwright = None
    if executable is None or sync_playwright is None:
        message = "Chromium (apt-get install chromium) and playwright (pip) are needed"
        if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
            pytest.fail(message + "; .ci/run installs them")
        pytest.skip(message)
    with sync_playwright() as p:
        chrome = p.chromium.launch(executable_path=executable, headless=True,
                                   args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        try:
            yield chrome
        finally:
            chrome.close()
