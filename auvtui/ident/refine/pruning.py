"""Which coefficients the refinement puts back at their held values: backward elimination on
the first fit's intervals.

A coefficient whose 95 % interval includes zero or is wider than its value is not determined
by the data and goes back to the value it is held at (the prior's, or the best-predicting
candidate's). Judged all at once, a well-determined coefficient can fail only because it is
nearly collinear with terms the data say are absent: on rich-training at 10 Hz Y_vv (8 % of
the sway force) has a 24 % standard error beside the zero-reference Y_rr and Y_vr, and 2.8 %
once they are held; pruned with them it kept the first fit's value, 20-28 % off. So the
coefficients go one at a time, the least determined first (the smallest |value| / interval
half-width), and the intervals of the rest are recomputed with it held, until every one left
is informative. The intervals of a subset cost no new fit: the sandwich covariance of the
coefficients left is that of the submatrices of its summed parts (the fit linearised at the
first fit's point), and the jackknife's leave-one-record-out steps come from per-record parts
of ``J^T J`` and ``J^T r``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..uncertainty import (
    Z95,
    Uncertainty,
    at_least_white,
    covariance_of,
    interval_verdict,
    summed_information,
)
from .jackknife import FoldParts, jackknife_covariance
from .problem import Problem


@dataclass(frozen=True)
class SandwichParts:
    """The summed parts of a fit's sandwich covariance (:func:`covariance_of`)."""

    A: np.ndarray
    B: np.ndarray
    ss: float
    n: int
    lag: int

    @classmethod
    def of(cls, problem: Problem, theta: np.ndarray, J: np.ndarray, lag: int) -> SandwichParts:
        """The parts of ``problem``'s fit at ``theta`` (Jacobian ``J``), summed block by block."""
        return cls(*summed_information(problem.iter_blocks(theta, J), lag))

    def uncertainty(self) -> Uncertainty:
        """The sandwich covariance of every coefficient."""
        return covariance_of(self.A, self.B, self.ss, self.n, self.lag)


@dataclass(frozen=True)
class JackknifeParts:
    """The leave-one-record-out parts of the first fit and the t quantile of its folds."""

    folds: FoldParts
    quantile: float

    def stderr(self, theta: np.ndarray, keep: Sequence[int]) -> np.ndarray:
        """The jackknife standard errors of the coefficients ``keep``, the others held."""
        cov = jackknife_covariance(self.folds.folds(theta, keep))
        return np.sqrt(np.maximum(np.diag(cov), 0.0))


def subset_intervals(
    theta: np.ndarray,
    keep: Sequence[int],
    sandwich: SandwichParts,
    jackknife: JackknifeParts | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(standard errors, quantiles) of the coefficients ``keep`` with the others held, as the
    first fit reports them: the sandwich's, never below the white ones, the jackknife's
    (with its t quantile) where that is wider."""
    ix = np.ix_(keep, keep)
    unc = covariance_of(sandwich.A[ix], sandwich.B[ix], sandwich.ss, sandwich.n, sandwich.lag)
    se = at_least_white(unc)
    quant = np.full(len(keep), Z95)
    if jackknife is not None:
        se_j = jackknife.stderr(theta, keep)
        wider = jackknife.quantile * se_j > Z95 * se
        se = np.where(wider, se_j, se)
        quant = np.where(wider, jackknife.quantile, quant)
    return se, quant


#: the intervals of a subset of the coefficients (their indices), the others held:
#: (standard errors, quantiles)
Intervals = Callable[[Sequence[int]], tuple[np.ndarray, np.ndarray]]


def backward_prune(theta: np.ndarray, names: Sequence[str], intervals: Intervals) -> tuple[str, ...]:
    """The coefficients to hold, in the order they went: one at a time the least determined of
    those whose interval (with the ones before it held) is not informative."""
    theta = np.asarray(theta, float)
    keep = list(range(len(names)))
    out: list[str] = []
    while keep:
        se, quant = intervals(keep)
        bad = [
            (abs(theta[j]) / (q * s) if np.isfinite(s) and s > 0 else 0.0, i)
            for i, (j, s, q) in enumerate(zip(keep, se, quant))
            if interval_verdict(float(theta[j]), float(s), float(q))
        ]
        if not bad:
            break
        _, i = min(bad)
        out.append(names[keep.pop(i)])
    return tuple(out)


def fit_intervals(
    theta: np.ndarray, sandwich: SandwichParts, jackknife: JackknifeParts | None = None
) -> Intervals:
    """The intervals of a subset as the fit reports them (:func:`subset_intervals`)."""
    return lambda keep: subset_intervals(theta, keep, sandwich, jackknife)
