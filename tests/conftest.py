"""Shared fixtures: the bundled vehicles and the paper's speed."""

from pathlib import Path

import pytest

from auvtui.files import load_vehicle
from auvtui.simulate import speed_m_s


@pytest.fixture(scope="session")
def nps():
    return load_vehicle("npsauv2")


@pytest.fixture(scope="session")
def remus():
    return load_vehicle("remus100")


@pytest.fixture(scope="session")
def U6():
    """The seed paper's 6 knots in m/s."""
    return speed_m_s(6.0)


def pytest_collection_modifyitems(config, items):
    """Every test of the TUI files carries the ``tui`` marker (``-m "not tui"``: the core)."""
    for item in items:
        if Path(str(item.fspath)).name.startswith("test_tui"):
            item.add_marker(pytest.mark.tui)
