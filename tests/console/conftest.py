"""The browser for the console tests: Debian's chromium (``.ci/setup-debian.sh`` installs it),
driven by Playwright for Python. Playwright's own browser download is never used."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path("/usr/bin/chromium")
#: Flags that keep a headless chromium quiet and working on a CI machine: no sandbox (a
#: container), no GPU, shared memory in /tmp (a container's /dev/shm is often 64 MB), no
#: network of its own (updates, sync, QUIC probes).
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-dev-shm-usage",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1400, "height": 860}


@pytest.fixture(scope="package")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A persistent chromium context with a fresh user-data folder, for the console's tests.

    Not for the whole session: while Playwright's sync API is open, the main thread counts as
    running an asyncio loop, and every later ``asyncio.run()`` (MAVSDK's tests) would fail."""
    from playwright.sync_api import sync_playwright

    if not os.access(CHROMIUM, os.X_OK):
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (bash .ci/setup-debian.sh)")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path_factory.mktemp("chromium-profile")),
            executable_path=str(CHROMIUM),
            headless=True,
            args=CHROMIUM_FLAGS,
            viewport=VIEWPORT,
        )
        try:
            yield context
        finally:
            context.close()


@pytest.fixture
def page(browser: Any) -> Iterator[Any]:
    """A new tab whose script errors fail the test."""
    tab = browser.new_page()
    errors: list[str] = []
    tab.on("pageerror", lambda exc: errors.append(str(exc)))
    # A refused request is logged by the browser itself ("Failed to load resource: ... 422"):
    # refusals are part of the tests; script errors are not.
    tab.on(
        "console",
        lambda m: (
            errors.append(m.text)
            if m.type == "error" and not m.text.startswith("Failed to load resource")
            else None
        ),
    )
    tab.errors = errors
    try:
        yield tab
    finally:
        tab.close()
    assert not errors, f"the page logged errors: {errors}"
