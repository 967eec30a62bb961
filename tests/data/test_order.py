"""Order statistics of long channels: the same bits as numpy's, whatever the values."""

from __future__ import annotations

import numpy as np
import pytest

from auvtui.data.order import exceeds_quantile, median


def _cases() -> list[np.ndarray]:
    rng = np.random.default_rng(11)
    out = []
    for n in (1, 2, 3, 4095, 4096, 4097, 20000, 20001, 1 << 18):
        out += [
            rng.standard_normal(n),
            rng.integers(-3, 3, n).astype(float),  # five values, ties everywhere
            np.round(rng.standard_normal(n), 2) * 1e300,  # 0 and -0.0 among them; sums overflow
            np.where(rng.random(n) < 0.9, 0.0, rng.standard_normal(n)),  # a quantized channel's d2
            np.sort(rng.standard_normal(n)),
            0.01 * np.diff(np.arange(n + 1.0)),
            rng.standard_normal(n) * 10.0 ** rng.integers(-300, 300, n),
            np.round(rng.standard_normal(n), 1),  # median 0, as 0 or -0.0 (about 4 % of each)
        ]
    with_nan = rng.standard_normal(30000)
    with_nan[123] = np.nan
    with_inf = rng.standard_normal(30000)
    with_inf[7] = np.inf
    both_inf = rng.standard_normal(30000)
    both_inf[[5, 9]] = (np.inf, -np.inf)
    return [*out, with_nan, with_inf, both_inf, np.zeros(0)]


@pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:invalid value")
def test_median_gives_numpys_bits():
    for a in _cases():
        want = np.float64(np.median(a)).tobytes()
        got = np.float64(median(a)).tobytes()
        assert got == want, (a.size, np.median(a), median(a))


def test_median_of_other_types_is_numpys():
    a = np.arange(10001, dtype=np.float32) / 3
    assert median(a) == float(np.median(a))
    assert median(np.arange(10000)) == 4999.5
    assert median(np.arange(12.0).reshape(3, 4)) == 5.5


def test_a_long_noise_like_channel_takes_one_partition(monkeypatch):
    """The fast path is taken (numpy.median not called) where it is the faster one."""
    rng = np.random.default_rng(3)
    calls = []
    real = np.median
    monkeypatch.setattr(np, "median", lambda *a, **k: calls.append(1) or real(*a, **k))
    median(rng.standard_normal(1 << 18))
    assert calls == []
    median(np.where(rng.random(1 << 18) < 0.9, 0.0, 1.0))  # one value dominates
    assert calls == [1]


def test_exceeds_quantile_never_hides_a_quantile_above_the_bound():
    rng = np.random.default_rng(5)
    for trial in range(400):
        n = int(rng.integers(1, 3000))
        x = np.abs(rng.standard_normal(n)) * rng.choice([0.1, 1.0, 3.0])
        bound = float(rng.choice([0.5, 1.0, 3.14159]))
        q = float(np.percentile(x, 90))
        if not exceeds_quantile(x, 0.9, bound):
            assert q <= bound, (trial, q, bound)
        elif q > bound:
            continue
    assert not exceeds_quantile(np.full(1000, 0.5), 0.9, 1.0)  # all below: decided by counting
    assert exceeds_quantile(np.full(1000, 2.0), 0.9, 1.0)
    x = np.r_[np.zeros(890), np.full(110, 5.0)]  # the 90th percentile itself is 5
    assert exceeds_quantile(x, 0.9, 1.0) and np.percentile(x, 90) > 1.0
    x = np.r_[np.zeros(10), np.full(2, 5.0)]  # between a 0 and a 5: 0.9 of the way, 4.5
    assert exceeds_quantile(x, 0.9, 1.0) and np.percentile(x, 90) == pytest.approx(4.5)
