# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: where the third-party recordings are, and a private DDS domain."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import tempfile

import pytest

REPO = Path(__file__).resolve().parents[1]
REALDATA = REPO.parent / 'shared' / 'realdata'


_CLAIMED: dict[int, object] = {}


def claim_domains(n: int = 1) -> int:
    """
    Claim ``n`` consecutive free ROS_DOMAIN_IDs for this test process; return the first.

    A lock file per domain (held until the process ends) keeps parallel test runs on one
    machine -- two checkouts, two sessions, CI beside a developer -- off each other's domains.
    """
    lockdir = Path(tempfile.gettempdir()) / 'wbv_ros_dds_domains'
    lockdir.mkdir(exist_ok=True)
    start = 1 + os.getpid() % 200
    for k in range(230):
        first = 1 + (start + k) % (231 - n)
        held = []
        for d in range(first, first + n):
            if d in _CLAIMED:
                break
            f = open(lockdir / f'{d}.lock', 'w')
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.close()
                break
            held.append((d, f))
        if len(held) == n:
            _CLAIMED.update(held)
            return first
        for _, f in held:
            f.close()
    raise RuntimeError('no free ROS_DOMAIN_ID for this test process')


@pytest.fixture(autouse=True)
def _own_ros_home(tmp_path_factory: pytest.TempPathFactory,
                  monkeypatch: pytest.MonkeyPatch) -> None:
    """
    Each test gets its own ROS_HOME: nodes keep state there (the comfort node's exposure
    record), which must neither leak between tests nor land in the user's ~/.ros.
    """
    monkeypatch.setenv('ROS_HOME', str(tmp_path_factory.mktemp('ros_home')))


@pytest.fixture
def realdata() -> Path:
    """../shared/realdata beside the checkout (the test is skipped when it is absent)."""
    if not REALDATA.is_dir():
        pytest.skip('../shared/realdata is not beside this checkout')
    return REALDATA


@pytest.fixture
def ros(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch):
    """An rclpy context on the test module's own ``DOMAIN``, discovery on this machine only."""
    import rclpy
    monkeypatch.setenv('ROS_DOMAIN_ID', str(request.module.DOMAIN))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


def spin_until(executor, cond, timeout: float) -> bool:  # type: ignore[no-untyped-def]
    """Spin ``executor`` until ``cond()`` holds or ``timeout`` [s] passes; return cond()."""
    import time
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
        if cond():
            return True
    return False


def dds_env(domain: int) -> dict[str, str]:
    """Environment for a subprocess on its own DDS domain, discovery on this machine only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


# -- real-browser tests (Debian's chromium driven by Playwright) ---------------------------------
CHROMIUM = os.environ.get('WBV_CHROMIUM', '/usr/bin/chromium')
CHROMIUM_FLAGS = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
                  '--disable-background-networking', '--disable-component-update',
                  '--disable-sync']


def _browser_missing() -> str | None:
    """Why the browser tests cannot run here (None when they can)."""
    if not os.access(CHROMIUM, os.X_OK):
        return f'{CHROMIUM} not found (apt-get install chromium; .ci/run installs it)'
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return 'playwright is not installed (pip install .[test])'
    return None


def pytest_report_header(config: pytest.Config) -> str:
    missing = _browser_missing()
    return 'browser tests: ' + (f'SKIPPED -- {missing}' if missing else f'chromium {CHROMIUM}')


@pytest.fixture(scope='session')
def browser():
    """
    A headless Chromium (Playwright) for page tests; skipped, visibly, without Chromium.

    With ``WBV_REQUIRE_BROWSER=1`` (set by .ci/run) a missing browser is a failure instead.
    """
    missing = _browser_missing()
    if missing:
        if os.environ.get('WBV_REQUIRE_BROWSER') == '1':
            pytest.fail(f'browser test required but {missing}')
        pytest.skip(f'browser test skipped: {missing}')
    from playwright.sync_api import sync_playwright
    with tempfile.TemporaryDirectory() as profile:
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_FLAGS)
            yield ctx
            ctx.close()


@pytest.fixture
def page(browser):
    """A fresh page that records console errors and failed requests in ``page.errors``."""
    pg = browser.new_page()
    errors: list[str] = []
    pg.on('console', lambda m: errors.append(f'console {m.type}: {m.text}')
          if m.type == 'error' else None)
    pg.on('pageerror', lambda e: errors.append(f'page error: {e}'))
    pg.on('requestfailed', lambda r: errors.append(f'request failed: {r.url}'))
    pg.errors = errors  # type: ignore[attr-defined]
    yield pg
    pg.close()


def pytest_terminal_summary(terminalreporter) -> None:  # type: ignore[no-untyped-def]
    """One visible line at the end (also under -q) when the browser tests could not run."""
    missing = _browser_missing()
    if missing:
        terminalreporter.write_line(f'browser tests: SKIPPED -- {missing}')
