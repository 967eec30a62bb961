"""Shared fixtures: the bundled vehicles and the paper's speed."""

import pytest

from auvtui.simulate import speed_m_s
from auvtui.files import load_vehicle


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
