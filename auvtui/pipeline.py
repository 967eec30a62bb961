"""The whole experiment of a session: simulate training runs, identify, validate.

Both front ends (``--batch`` and the TUI) call :func:`run_session` with the same
``progress(fraction, message)`` callback and ``cancel`` event (a
``threading.Event``); it never imports Textual.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from .errors import Cancelled, InputError
from .identify import Identification, identify
from .sensitivity import SensitivityResult, sensitivity
from .measurement import measure
from .simulate import SimResult, simulate_many
from .validate import ValidationResult, validate

Progress = Callable[[float, str], None]

# share of the progress bar per stage
_STAGES = {"simulate": (0.0, 0.25), "identify": (0.25, 0.7), "validate": (0.7, 0.9),
           "sensitivity": (0.9, 1.0)}


@dataclass
class PipelineResult:
    session: object
    vehicle: object                      # the reference vehicle
    identified_vehicle: object
    training: list[SimResult]            # what identification saw (noisy if the session adds noise)
    training_truth: list[SimResult]
    identification: Identification
    validation: list[ValidationResult]
    sensitivity: SensitivityResult | None = None
    timings: dict[str, float] = field(default_factory=dict)


def _stage(progress: Progress | None, name: str) -> Progress | None:
    if progress is None:
        return None
    lo, hi = _STAGES[name]

    def report(fraction: float, message: str) -> None:
        progress(lo + (hi - lo) * max(0.0, min(1.0, fraction)), message)

    return report


def _check(cancel) -> None:
    if cancel is not None and cancel.is_set():
        raise Cancelled("run cancelled")


def run_session(session, progress: Progress | None = None, cancel=None, *,
                with_sensitivity: bool = False) -> PipelineResult:
    """Run ``session`` end to end. Raises InputError for a bad session (naming the
    session file), SimulationError when the reference model diverges, Cancelled on cancel."""
    try:
        return _run(session, progress, cancel, with_sensitivity)
    except InputError as exc:
        if exc.source is None and getattr(session, "source", None) is not None:
            raise exc.with_context(source=str(session.source)) from None
        raise


def _run(session, progress, cancel, with_sensitivity) -> PipelineResult:
    timings: dict[str, float] = {}
    vehicle = session.validate()
    speed, dt = session.speed, session.dt
    t0 = time.perf_counter()
    p = _stage(progress, "simulate")
    if p:
        p(0.0, f"simulating {len(session.training)} training maneuvers")
    truth = simulate_many([(vehicle, m, speed) for m in session.training], dt=dt, progress=p,
                          cancel=cancel)
    model = session.measurement
    training = [measure(r, model, seed=session.seed + k) if model.active else r
                for k, r in enumerate(truth)]
    timings["simulate"] = time.perf_counter() - t0
    _check(cancel)

    t0 = time.perf_counter()
    result = identify(training, vehicle, session.identification,
                      progress=_stage(progress, "identify"), cancel=cancel)
    identified = result.apply_to(vehicle)
    timings["identify"] = time.perf_counter() - t0
    _check(cancel)

    t0 = time.perf_counter()
    p = _stage(progress, "validate")
    if p:
        p(0.0, f"validating on {len(session.validation)} maneuvers")
    checks = validate(vehicle, identified, session.validation, speed, dt, progress=p, cancel=cancel) \
        if session.validation else []
    timings["validate"] = time.perf_counter() - t0

    sens = None
    if with_sensitivity:
        _check(cancel)
        t0 = time.perf_counter()
        p = _stage(progress, "sensitivity")
        maneuvers = list(session.training) + list(session.validation)
        sens = sensitivity(vehicle, maneuvers, speed, dt, names=session.identification.selected_terms,
                           progress=p, cancel=cancel)
        timings["sensitivity"] = time.perf_counter() - t0
    if progress is not None:
        progress(1.0, "done")
    return PipelineResult(session, vehicle, identified, training, truth, result, checks, sens, timings)
