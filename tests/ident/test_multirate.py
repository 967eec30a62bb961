"""A multi-rate log on its fastest channels' grid: a channel logged more slowly (a 10 Hz DVL on
a 50 Hz IMU's grid) counts in the output-error fit, the equation error's smoothing and the
validation fit % at its own samples only, never at the values interpolated between them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from auvtui.data.record import SAMPLED_AT, Record, sampled_at
from auvtui.evaluate.validate import channel_fit_percent, log_fit_table
from auvtui.ident.equation import channel_windows
from auvtui.ident.refine import RefineOptions, refine
from auvtui.model.maneuvers import Zigzag
from auvtui.sim.measurement import MeasurementModel, measure
from auvtui.sim.simulate import simulate


def _dvl_at_10_hz(record: Record, channels: tuple[str, ...] = ("v", "w")) -> Record:
    """``record`` (50 Hz) as a multi-rate log's reader gives it: ``channels`` kept at every 5th
    sample, linearly interpolated between, and those instants in ``meta[SAMPLED_AT]``."""
    mask = np.zeros(record.n, dtype=bool)
    mask[::5] = True
    states = np.array(record.states, dtype=float)
    for ch in channels:
        j = ("v", "w").index(ch)  # the first two state columns
        states[:, j] = np.interp(record.t, record.t[mask], states[mask, j])
    meta = {**record.meta, SAMPLED_AT: dict.fromkeys(channels, mask), "log_dt": dict.fromkeys(channels, 0.1)}
    return dataclasses.replace(record, states=states, meta=meta)


@pytest.fixture(scope="module")
def zigzag_50hz(nps, U6):
    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=40), U6, 0.02)
    model = MeasurementModel(preset="low", rate_hz=50.0)
    return Record.from_sim(measure(run, model, seed=11)), model


def test_output_error_counts_a_slower_channel_at_its_own_samples(nps, zigzag_50hz):
    # The 10 Hz v interpolated onto 50 Hz: a residual row is the mean over 0.1 s (5 grid
    # samples) times sqrt(5) / sigma. With v counted at every grid sample, a row between two
    # DVL samples e_j, e_j+1 is sqrt(5) (0.6 e_j + 0.4 e_j+1) / sigma: variance 5 x 0.52 = 2.6,
    # so v's normalized cost would be about 2.6; at its own samples a row is e_j / sigma and the
    # cost is about 1 (a chi-square mean over 401 rows: 1 +- 0.07).
    record, model = zigzag_50hz
    multirate = _dvl_at_10_hz(record)
    free = ("N_r", "N_dr")
    start = {k: 1.2 * nps.coefficients[k] for k in free}
    opts = RefineOptions(channels=("psi", "r", "v"), window_s=40.0, prune=False, start_at_prior=False)
    res = refine([multirate], nps, start, free, sigmas=model.sigmas, options=opts)
    assert res.adequacy is not None
    cost = res.adequacy.channels["v"].cost
    assert 0.8 < cost < 1.2, cost
    for k in free:
        lo, hi = res.ci95[k]
        assert lo < nps.coefficients[k] < hi, (k, lo, hi)


def test_validation_fit_is_taken_at_a_slower_channels_own_samples(zigzag_50hz):
    record, _ = zigzag_50hz
    multirate = _dvl_at_10_hz(record)
    mask = sampled_at(multirate, "v")
    assert mask is not None and mask.sum() == (record.n + 4) // 5
    # a model equal to the measurement at the DVL's samples and 1 m/s off between them fits
    # 100 %: the values between are the reader's interpolation, not measurements
    model = np.array(multirate["v"], dtype=float)
    model[~mask] += 1.0
    assert channel_fit_percent(multirate, "v", model) == 100.0
    # against every grid sample (a record without the instants) the same model fits far worse
    assert channel_fit_percent(record, "v", model) < 0.0
    # the fit % by hand on the own samples: 100 (1 - ||e|| / ||y - mean y||)
    y = multirate["v"][mask]
    off = model.copy()
    off[mask] += 0.001
    want = 100.0 * (1.0 - np.linalg.norm(0.001 * np.ones(y.size)) / np.linalg.norm(y - y.mean()))
    assert channel_fit_percent(multirate, "v", off) == pytest.approx(want, rel=1e-12)
    flown = dataclasses.replace(multirate, states=np.column_stack([off, multirate.states[:, 1:]]))
    assert log_fit_table(multirate, flown)["v"] == pytest.approx(want, rel=1e-12)


def test_the_equation_error_smooths_a_slower_channel_over_its_own_samples(zigzag_50hz):
    # the automatic window is 0.5 s but at least 2 order + 3 = 9 samples: 25 grid samples at
    # 50 Hz; a 10 Hz channel needs 0.9 s for 9 of its own, 45 grid samples (v, w; u is 50 Hz)
    record, _ = zigzag_50hz
    assert channel_windows(_dvl_at_10_hz(record), order=3, win=25) == {0: 45, 1: 45}
    assert channel_windows(record, order=3, win=25) == {}


def test_the_residual_bootstrap_redraws_a_slower_channels_own_samples():
    from auvtui.ident.refine.solver import block_bootstrap_index, bootstrap_residuals

    rng = np.random.default_rng(3)
    n = 5000
    e = rng.normal(0.0, 0.01, n)
    pick = block_bootstrap_index(n, 50, rng)
    np.testing.assert_array_equal(bootstrap_residuals(e, pick, 0.02, rng), e[pick])  # single rate
    # a 10 Hz channel on the 50 Hz grid: its 1000 residuals redrawn at its own samples, with
    # their spread (0.01); zeros between, which the refit does not count
    slow = np.full(n, np.nan)
    slow[::5] = e[::5]
    drawn = bootstrap_residuals(slow, pick, 0.02, rng)
    assert np.all(drawn[1::5] == 0.0) and set(drawn[::5]) <= set(e[::5])
    assert np.std(drawn[::5]) == pytest.approx(0.01, rel=0.1)
