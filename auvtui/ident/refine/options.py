"""The output-error refinement's settings and the channels it compares."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...progress import ProgressCallback

Progress = ProgressCallback


#: output channels compared, in this order (the default; a fit may add the optional ones)
CHANNELS: tuple[str, ...] = ("psi", "r", "v", "p", "phi", "theta", "q", "w")
#: channels a fit can compare beyond :data:`CHANNELS`: surge u (flown in 6-DOF), depth z and
#: the accelerometer channels (the model's accelerations at the samples)
OPTIONAL_CHANNELS: tuple[str, ...] = ("u", "z", "v_dot", "w_dot", "p_dot", "q_dot", "r_dot")
ACCELERATION_CHANNELS: tuple[str, ...] = ("v_dot", "w_dot", "p_dot", "q_dot", "r_dot")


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
    block_s: float = 0.1  # residual rows are block means over at least this (s): block_samples
    correlation_s: float = 10.0  # residual autocorrelation used up to this lag (s)
    prune: bool = True  # the second fit puts uninformative coefficients at the prior
    intervals: bool = True  # False: the values only, stderr NaN (the Monte Carlo refits)
    # the first fit starts at the prior instead of the equation-error estimate where the prior
    # fits the records better (False: always the estimate; the Monte Carlo refits start at the fit)
    start_at_prior: bool = True
    # coefficients the first fit starts at the prior's value: those the equation error cannot
    # tell from zero (set by refine_identification; the Monte Carlo refits start at the fit)
    start_prior: tuple[str, ...] = ()
    channels: tuple[str, ...] = CHANNELS
    surge: bool = False  # 6-DOF: the replay flies u (the surge equation), u a start state
    reconstruction: str = "linear"  # the inputs between samples (auvtui.sim.inputs)


#: the states whose window-start values are estimated along (x, y feed no output; z only
#: when it is compared, u only when it is flown)
START_STATES: tuple[str, ...] = ("v", "w", "p", "q", "r", "phi", "theta", "psi")


def start_states(options: RefineOptions) -> tuple[str, ...]:
    """The start states a fit with ``options`` estimates per window."""
    extra = (("u",) if options.surge else ()) + (("z",) if "z" in options.channels else ())
    return START_STATES + extra


def flight_columns(options: RefineOptions) -> tuple[str, ...]:
    """The columns of the replays a fit with ``options`` flies (auvtui.sim.replay.columns)."""
    from ...sim.replay import columns

    return columns(options.surge, any(c in ACCELERATION_CHANNELS for c in options.channels))


def block_samples(block_s: float, dt: float) -> int:
    """Samples of step ``dt`` averaged into one residual row: the fewest that span at least
    ``block_s`` (5 at 50 Hz, 3 at 25 Hz, 1 at 10 Hz). Rounding to the nearest took 2 at
    25 Hz, 0.08 s blocks with a quarter more rows to fly and differentiate than 0.1 s."""
    if dt <= 0:
        return 1
    return max(1, math.ceil(block_s / dt - 1e-9))


#: ``identification.latency`` entries that name one latency shared by several channels:
#: ``fins`` (the deflections together; one servo bus) and any ``a+b+...`` of channels
LATENCY_GROUPS: dict[str, tuple[str, ...]] = {"fins": ("dr", "ds", "db")}


def latency_channels(parameter: str) -> tuple[str, ...]:
    """The channels one latency parameter shifts: ``dr`` alone, ``fins`` the three deflections,
    ``dr+ds`` those two together."""
    return LATENCY_GROUPS.get(parameter) or tuple(c.strip() for c in parameter.split("+"))
