"""Fixtures of the hub tests (marker ``hub``): a hub of the tests' own, see hubharness."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hubharness  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "hub: needs root, useradd, PAM and npm: starts a JupyterHub with its own system users",
    )


@pytest.fixture(scope="session")
def hub():
    yield from hubharness.hub_for_tests()
