"""The unit conversions, against values typed from their definitions."""

import math

import pytest

from auvtui.errors import InputError
from auvtui.units import DEG, DEG_PER_RAD, KNOT, knots, speed_m_s


def test_a_knot_is_a_nautical_mile_per_hour():
    knot = KNOT  # m/s
    assert knot * 3600.0 == pytest.approx(1852.0, rel=1e-15)
    assert speed_m_s(6.0) == pytest.approx(3.086666667, rel=1e-9)
    assert speed_m_s(6.0, "knots") == speed_m_s(6.0, "kt") == speed_m_s(6.0, "kn")
    assert speed_m_s(2.5, "m/s") == 2.5
    assert knots(speed_m_s(6.0)) == pytest.approx(6.0, rel=1e-15)
    assert knots(1.0) == pytest.approx(1.943844492, rel=1e-9)


def test_degrees():
    deg, per_rad = DEG, DEG_PER_RAD
    assert deg * 180.0 == pytest.approx(math.pi, rel=1e-15)
    assert per_rad * math.pi == pytest.approx(180.0, rel=1e-15)


def test_an_unknown_speed_unit_is_refused():
    with pytest.raises(InputError, match="speed.unit: unknown speed unit 'mph'"):
        speed_m_s(3.0, "mph")
