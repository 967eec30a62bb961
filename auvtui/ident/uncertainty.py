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
from collections.abc import Iterable, Sequence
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


def block_information(
    blocks: Sequence[tuple[np.ndarray, np.ndarray]],
    max_lag: int | None = None,
    lag_cap: int = 400,
    dof_correction: bool = True,
) -> tuple[list[np.ndarray], list[np.ndarray], list[float], list[int], int]:
    """The parts of :func:`sandwich` per block: (A_b = G^T G, B_b = G^T R_b G, e^T e, rows per
    block, the lag used), blocks without two finite rows giving zero parts. Sums of the parts
    over any subset of the blocks give that subset's sandwich covariance
    (:func:`covariance_of`), so a fit's covariance without one record, or of one record alone,
    costs no new convolution."""
    clean = []
    for e, G in blocks:
        e = np.asarray(e, float)
        G = np.asarray(G, float)
        ok = np.isfinite(e) & np.all(np.isfinite(G), axis=1)
        clean.append((e[ok], G[ok]) if ok.sum() >= 2 else None)
    good = [c for c in clean if c is not None]
    if not good:
        raise ValueError("no residuals")
    p = good[0][1].shape[1]
    n = sum(len(e) for e, _ in good)
    if max_lag is None:
        max_lag = correlation_length([e for e, _ in good], lag_cap)
    dof = n / max(n - p, 1) if dof_correction else 1.0
    As, Bs, ss, ns = [], [], [], []
    for c in clean:
        if c is None:
            As.append(np.zeros((p, p)))
            Bs.append(np.zeros((p, p)))
            ss.append(0.0)
            ns.append(0)
            continue
        e, G = c
        A_b, B_b = _block_parts(e, G, max_lag, dof)
        As.append(A_b)
        Bs.append(B_b)
        ss.append(float(e @ e))
        ns.append(len(e))
    return As, Bs, ss, ns, int(max_lag)


def _block_parts(e: np.ndarray, G: np.ndarray, max_lag: int, dof: float) -> tuple[np.ndarray, np.ndarray]:
    """(G^T G, G^T R G) of one block of finite rows, R its residuals' tapered autocovariance."""
    m = len(e)
    L = min(max_lag, m - 1)
    r = autocovariance(e, L) * dof
    taper = 1.0 - np.arange(L + 1) / (L + 1.0)
    k = r * taper
    kernel = np.concatenate([k[:0:-1], k])  # lags -L..L
    # the "same" part of the full convolution: lags -L..L centred on each sample
    RG = _convolve_full(G, kernel[:, None])[L : L + m] if m > 1 else G * k[0]
    return G.T @ G, G.T @ RG


def summed_information(
    blocks: Iterable[tuple[np.ndarray, np.ndarray]], max_lag: int, dof_correction: bool = True
) -> tuple[np.ndarray, np.ndarray, float, int, int]:
    """The sums over ``blocks`` of :func:`block_information`'s parts (A, B, e^T e, rows, lag),
    taken one block at a time: a Jacobian's per-block copies are never all held at once (at
    four times rich-training's duration they were two copies of the Jacobian beside it). The
    degrees-of-freedom factor scales B once at the end."""
    A = B = None
    ss, n, p = 0.0, 0, 0
    for e, G in blocks:
        e = np.asarray(e, float)
        G = np.asarray(G, float)
        ok = np.isfinite(e) & np.all(np.isfinite(G), axis=1)
        p = G.shape[1]
        if ok.sum() < 2:
            continue
        e, G = e[ok], G[ok]
        A_b, B_b = _block_parts(e, G, max_lag, 1.0)
        A = A_b if A is None else A + A_b
        B = B_b if B is None else B + B_b
        ss += float(e @ e)
        n += len(e)
    if A is None or B is None:
        raise ValueError("no residuals")
    dof = n / max(n - p, 1) if dof_correction else 1.0
    return A, B * dof, ss, n, int(max_lag)


def covariance_of(A: np.ndarray, B: np.ndarray, ss: float, n: int, max_lag: int) -> Uncertainty:
    """The sandwich covariance (A^-1 B A^-1) from summed :func:`block_information` parts."""
    p = A.shape[0]
    Ainv = pinv_sym(A)
    cov = Ainv @ B @ Ainv
    cov = 0.5 * (cov + cov.T)
    s2 = ss / max(n - p, 1)
    white = np.sqrt(np.maximum(np.diag(Ainv) * s2, 0.0))
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return Uncertainty(se, white, cov, int(max_lag))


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
    As, Bs, ss, ns, lag = block_information(blocks, max_lag, lag_cap, dof_correction)
    return covariance_of(np.sum(As, axis=0), np.sum(Bs, axis=0), sum(ss), sum(ns), lag)


def at_least_white(unc: Uncertainty) -> np.ndarray:
    """The standard errors an output-error fit reports: the coloured-residual (sandwich) ones, but never below
    the white-noise ones. The sandwich's middle factor is built from the fit's own residuals,
    which the coefficients and each window's start states have been fitted to: their sample
    autocovariances at the lags the correction sums are biased low, and on white residuals
    the sandwich came out 0.78-0.85 x the white standard error (one 40 s zigzag at 10 to 50
    Hz, 20 seeds), while the estimates scattered by 1.0-1.2 x it."""
    se = np.asarray(unc.stderr, float)
    white = np.asarray(unc.stderr_white, float)
    return np.where(np.isfinite(white) & (white > se), white, se).astype(float)


def pinv_sym(A: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive semi-definite matrix, scaled to unit
    diagonal first (columns of very different size), pseudo-inverse when singular."""
    d = np.sqrt(np.maximum(np.diag(A), 0.0))
    d[d == 0] = 1.0
    S = A / np.outer(d, d)
    return np.linalg.pinv(S, rcond=1e-13, hermitian=True) / np.outer(d, d)


def ci95(value: float, stderr: float, quantile: float = Z95) -> tuple[float, float]:
    """The 95 % interval value +- ``quantile`` x stderr (the normal 1.96 unless a jackknife's
    t quantile is given)."""
    return (value - quantile * stderr, value + quantile * stderr)


def t95(dof: int) -> float:
    """The two-sided 95 % quantile of Student's t with ``dof`` degrees of freedom (1.96 for
    infinitely many): the interval of a jackknife over K groups has K - 1."""
    if dof <= 0:
        return math.inf
    from scipy.stats import t as t_dist

    return float(t_dist.ppf(0.975, dof))


def precision_verdict(value: float, stderr: float, max_pct: float, quantile: float = Z95) -> str:
    """'' when the 95 % interval lies within +- ``max_pct`` % of the value (the
    ``identification.interval_pct`` a coefficient must meet to be flagged
    identifiable), else the reason."""
    half = quantile * stderr
    if not math.isfinite(half):
        return "no interval"
    pct = 100.0 * half / abs(value) if value else math.inf
    if pct > max_pct:
        return f"95 % interval +-{pct:.3g} % of the value, wider than +-{max_pct:g} %"
    return ""


def interval_verdict(value: float | None, stderr: float | None, quantile: float = Z95) -> str:
    """'' when the 95 % interval is informative, else the reason it is not: it
    includes zero, or it is wider than the coefficient itself."""
    if value is None or stderr is None or not math.isfinite(stderr):
        return "no interval"
    lo, hi = ci95(value, stderr, quantile)
    if lo <= 0.0 <= hi:
        return f"95 % interval [{lo:.3g}, {hi:.3g}] includes zero"
    if hi - lo > abs(value):
        return f"95 % interval {hi - lo:.3g} wider than the value"
    return ""
