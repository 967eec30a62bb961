"""Standard errors and 95 % intervals of estimated coefficients, honest for coloured residuals.

Least squares gives the covariance ``s^2 (J^T J)^-1`` (``s^2`` the residual
variance). That formula assumes white residuals; output-error and equation-error
residuals are coloured (neighbouring samples are correlated: start-state errors,
smoothing, model mismatch, drift), and the formula is then too small. The
correction used here is the residual-spectrum (sandwich) covariance of Morelli and
Klein (*Aircraft System Identification*, the output-error chapter's corrected
Cramer-Rao bounds)::

    Cov = (J^T J)^-1  [ sum_blocks  J_b^T  R_b  J_b ]  (J^T J)^-1

with ``R_b`` the Toeplitz matrix of the residual autocovariance of block ``b``
(one channel of one window, or one record of an equation), estimated from the
residuals up to a maximum lag and tapered with a Bartlett window (so the middle
factor stays positive semi-definite). For white residuals it reduces to
``s^2 (J^T J)^-1``. The products ``R_b J_b`` are convolutions, done with FFTs.

:func:`interval_verdict` is the identifiability rule of the intervals: a
coefficient is not identifiable when its 95 % interval includes zero or is wider
than the coefficient itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Z95 = 1.959963984540054  # two-sided 95 % normal quantile


@dataclass(frozen=True)
class Uncertainty:
    """Standard errors of p parameters: ``stderr`` (corrected for coloured residuals),
    ``stderr_white`` (the white-residual formula), the covariance, and the lag
    used for the correction."""

    stderr: np.ndarray
    stderr_white: np.ndarray
    covariance: np.ndarray
    max_lag: int

    @property
    def inflation(self) -> np.ndarray:
        """stderr / stderr_white per parameter (1 for white residuals)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.stderr / self.stderr_white


def _convolve_full(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Full linear convolution along axis 0 by FFT (what ``scipy.signal.fftconvolve``
    computes with ``mode="full", axes=0``; numpy's FFT, so scipy.signal is not imported)."""
    n = a.shape[0] + b.shape[0] - 1
    size = 1 << max(n - 1, 1).bit_length()
    out = np.fft.irfft(np.fft.rfft(a, size, axis=0) * np.fft.rfft(b, size, axis=0), size, axis=0)
    return out[:n]


def autocovariance(e: np.ndarray, max_lag: int) -> np.ndarray:
    """Biased autocovariance (1/m) sum e_k e_{k+tau}, tau = 0..max_lag."""
    m = len(e)
    max_lag = min(max_lag, m - 1)
    full = _convolve_full(e, e[::-1])[m - 1 : m + max_lag]
    return full / m


def correlation_length(blocks: Sequence[np.ndarray], cap: int) -> int:
    """A maximum lag for the correction: ten times the first lag at which the pooled
    residual autocorrelation falls below 1/e (the Bartlett taper then keeps about 90 %
    of an exponential correlation's sum), at least 2, at most ``cap``."""
    cap = max(2, int(cap))
    acc = np.zeros(cap + 1)
    count = 0.0
    for e in blocks:
        if len(e) < 4:
            continue
        a = autocovariance(np.asarray(e, float), cap)
        acc[: len(a)] += a * len(e)
        count += len(e)
    if count == 0 or acc[0] <= 0:
        return 2
    rho = acc / acc[0]
    below = np.nonzero(rho < math.exp(-1.0))[0]
    first = int(below[0]) if len(below) else cap
    return int(min(cap, max(2, 10 * first)))


def sandwich(
    blocks: Sequence[tuple[np.ndarray, np.ndarray]],
    max_lag: int | None = None,
    lag_cap: int = 400,
    dof_correction: bool = True,
) -> Uncertainty:
    """Covariance of least-squares parameters from per-block (residuals (m,), Jacobian
    rows (m, p)) of the weighted problem. Blocks are independent of each other
    (different channels / windows / records); inside a block the residual
    autocovariance up to ``max_lag`` (default: from :func:`correlation_length`)
    colours the middle factor. Non-finite rows are left out."""
    clean = []
    for e, G in blocks:
        e = np.asarray(e, float)
        G = np.asarray(G, float)
        ok = np.isfinite(e) & np.all(np.isfinite(G), axis=1)
        if ok.sum() >= 2:
            clean.append((e[ok], G[ok]))
    if not clean:
        raise ValueError("no residuals")
    p = clean[0][1].shape[1]
    A = np.zeros((p, p))
    ss = 0.0
    n = 0
    for e, G in clean:
        A += G.T @ G
        ss += float(e @ e)
        n += len(e)
    if max_lag is None:
        max_lag = correlation_length([e for e, _ in clean], lag_cap)
    dof = n / max(n - p, 1) if dof_correction else 1.0
    B = np.zeros((p, p))
    for e, G in clean:
        m = len(e)
        L = min(max_lag, m - 1)
        r = autocovariance(e, L) * dof
        taper = 1.0 - np.arange(L + 1) / (L + 1.0)
        k = r * taper
        kernel = np.concatenate([k[:0:-1], k])  # lags -L..L
        # the "same" part of the full convolution: lags -L..L centred on each sample
        RG = _convolve_full(G, kernel[:, None])[L : L + m] if m > 1 else G * k[0]
        B += G.T @ RG
    Ainv = _pinv_sym(A)
    cov = Ainv @ B @ Ainv
    cov = 0.5 * (cov + cov.T)
    s2 = ss / max(n - p, 1)
    white = np.sqrt(np.maximum(np.diag(Ainv) * s2, 0.0))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return Uncertainty(se, white, cov, int(max_lag))


def _pinv_sym(A: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive semi-definite matrix, scaled to unit
    diagonal first (columns of very different size), pseudo-inverse when singular."""
    d = np.sqrt(np.maximum(np.diag(A), 0.0))
    d[d == 0] = 1.0
    S = A / np.outer(d, d)
    return np.linalg.pinv(S, rcond=1e-13, hermitian=True) / np.outer(d, d)


def ci95(value: float, stderr: float) -> tuple[float, float]:
    return (value - Z95 * stderr, value + Z95 * stderr)


def precision_verdict(value: float, stderr: float, max_pct: float) -> str:
    """'' when the 95 % interval lies within +- ``max_pct`` % of the value (the
    ``identification.interval_pct`` a coefficient must meet to be flagged
    identifiable), else the reason."""
    half = Z95 * stderr
    if not math.isfinite(half):
        return "no interval"
    pct = 100.0 * half / abs(value) if value else math.inf
    if pct > max_pct:
        return f"95 % interval +-{pct:.3g} % of the value, wider than +-{max_pct:g} %"
    return ""


def interval_verdict(value: float | None, stderr: float | None) -> str:
    """'' when the 95 % interval is informative, else the reason it is not: it
    includes zero, or it is wider than the coefficient itself."""
    if value is None or stderr is None or not math.isfinite(stderr):
        return "no interval"
    lo, hi = ci95(value, stderr)
    if lo <= 0.0 <= hi:
        return f"95 % interval [{lo:.3g}, {hi:.3g}] includes zero"
    if hi - lo > abs(value):
        return f"95 % interval {hi - lo:.3g} wider than the value"
    return ""
