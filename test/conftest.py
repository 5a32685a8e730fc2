# Copyright 2026 wbv_ros contributors
# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: where the third-party recordings are, and a private DDS domain."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
REALDATA = REPO.parent / 'shared' / 'realdata'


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
