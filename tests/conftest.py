"""Shared fixtures: scenarios used across the test files."""

from __future__ import annotations

import pytest

from sheetmj import load_scenario


@pytest.fixture(scope="session")
def report_scenario():
    """The report preset."""
    return load_scenario("report")
