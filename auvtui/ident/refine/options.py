"""The output-error refinement's settings and the channels it compares."""

from __future__ import annotations

from dataclasses import dataclass

from ...progress import ProgressCallback

Progress = ProgressCallback


#: output channels compared, in this order
CHANNELS: tuple[str, ...] = ("psi", "r", "v", "p", "phi", "theta", "q", "w")


MAX_RESTARTS = 3  # refits with the window starts corrected again


DIVERGED_RESIDUAL = 1e3  # weighted residual given to samples after a divergence


@dataclass(frozen=True)
class RefineOptions:
    """Settings of the output-error fit (the defaults serve 5 Hz .. 100 Hz records)."""

    window_s: float = 30.0  # multiple-shooting window length
    smooth_s: float = 0.5  # savgol window for the window start states
    bound_factor: float = 4.0
    max_nfev: int = 15  # per fit
    ftol: float = 1e-6
    xtol: float = 1e-6
    gtol: float = 1e-8
    rel_step: float = 1e-6  # forward-difference step, relative
    block_s: float = 0.1  # residual rows are block means over about this (s)
    correlation_s: float = 10.0  # residual autocorrelation used up to this lag (s)
    prune: bool = True  # the second fit puts uninformative coefficients at the prior
    intervals: bool = True  # False: the values only, stderr NaN (the Monte Carlo refits)
    channels: tuple[str, ...] = CHANNELS


#: the states whose window-start values are estimated along (x, y, z feed no output)
START_STATES: tuple[str, ...] = ("v", "w", "p", "q", "r", "phi", "theta", "psi")
