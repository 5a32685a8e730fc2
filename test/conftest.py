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


def dds_env(domain: int) -> dict[str, str]:
    """Environment for a subprocess on its own DDS domain, discovery on this machine only."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env
