"""Headless Chromium for the browser tests: the distribution's browser, driven by Playwright.

`make test` installs Debian's ``chromium`` when it is missing (scripts/install-chromium.sh); the tests
fail, not skip, when it is absent.  Playwright never downloads a browser here: it is given the system
executable.  The flags keep Chromium off the network (this machine's network is closed; without them
Chromium retries Google's hosts at every start).
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ARTIFACTS = Path(__file__).resolve().parent.parent / "test-artifacts"
CHROMIUM_FLAGS = [
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
]


def chromium_executable() -> str:
    """Path of the system Chromium; fails loudly when it is not installed."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        raise RuntimeError("no chromium on PATH: run `make browser` (scripts/install-chromium.sh)")
    return path


@contextmanager
def chromium() -> Iterator:
    """A headless Chromium browser (playwright ``Browser``), closed on exit."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(
            executable_path=chromium_executable(), headless=True, chromium_sandbox=False, args=CHROMIUM_FLAGS
        )
        try:
            yield browser
        finally:
            browser.close()
