"""One channel's samples onto a uniform grid (auvtui.data.resample), against values by hand."""

import numpy as np
import pytest

from auvtui.data.resample import averages, resample


def test_a_straight_line_on_jittered_stamps_is_resampled_exactly():
    # 100 Hz stamps jittered by up to +-3 ms, averaged onto a 10 Hz grid: each window's
    # least-squares line, taken at the grid time, is the line itself (a plain mean of the
    # window would be off by the slope times the window's mean time offset)
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 20.0, 0.01) + rng.uniform(-0.003, 0.003, 2000)
    t.sort()
    values = 0.5 + 2.0 * t
    grid = np.arange(1.0, 19.0, 0.1)
    out = resample(t, values, grid, 0.1, 0.01)
    np.testing.assert_allclose(out, 0.5 + 2.0 * grid, rtol=0, atol=1e-9)


def test_even_samples_are_averaged_as_a_centred_boxcar():
    # 5 samples per 0.05 s window centred on the grid time: the plain mean of the window
    # (the samples on both edges count half: 0.5 (x0 + x4) + x1 + x2 + x3 over 4)
    t = np.arange(0.0, 2.0001, 0.0125)
    values = np.cos(3.0 * t)
    grid = 0.5 + 0.05 * np.arange(21)
    out = resample(t, values, grid, 0.05, 0.0125)
    for g, o in zip(grid, out):
        w = np.cos(3.0 * (g + np.array([-0.025, -0.0125, 0.0, 0.0125, 0.025])))
        assert o == pytest.approx((0.5 * (w[0] + w[4]) + w[1] + w[2] + w[3]) / 4.0, abs=1e-12)


def test_a_slower_channel_is_interpolated():
    assert averages(0.01, 0.1) and not averages(0.1, 0.1)
    t = np.array([0.0, 1.0, 2.0])
    out = resample(t, np.array([0.0, 10.0, 0.0]), np.array([0.25, 1.5]), 0.5, 1.0)
    np.testing.assert_allclose(out, [2.5, 5.0])
