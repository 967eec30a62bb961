"""The whole experiment of a session: simulate training runs, identify, validate.

Both front ends (``--batch`` and the TUI) call :func:`run_session` with the same
``progress(event)`` callback (:class:`~auvtui.progress.ProgressEvent`, the fraction
of the whole run) and ``cancel`` event (a ``threading.Event``); it never imports Textual.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from .errors import Cancelled, InputError
from .identify import Identification, identify
from .progress import ProgressCallback, ProgressEvent, emit
from .sensitivity import SensitivityResult, sensitivity
from .measurement import measure
from .simulate import SimResult, simulate_many
from .files import load_session_vehicle
from .session import Session
from .validate import ValidationResult, compare_models
from .vehicle import Vehicle

# share of the progress bar per stage
_STAGES = {"simulate": (0.0, 0.25), "identify_only": (0.25, 0.7), "identify": (0.25, 0.4),
           "refine": (0.4, 0.7), "validate": (0.7, 0.9), "sensitivity": (0.9, 1.0)}


@dataclass
class PipelineResult:
    """Everything a run produced (what the report, the outputs and the TUI show)."""

    session: Session
    vehicle: Vehicle                     # the reference vehicle
    identified_vehicle: Vehicle
    training: list[SimResult]            # what identification saw (noisy if the session adds noise)
    training_truth: list[SimResult]
    identification: Identification
    validation: list[ValidationResult]
    sensitivity: SensitivityResult | None = None
    timings: dict[str, float] = field(default_factory=dict)


def _stage(progress: ProgressCallback | None, name: str) -> ProgressCallback | None:
    """A callback that relays a stage's events as its share of the whole run."""
    if progress is None:
        return None
    lo, hi = _STAGES[name]
    stage = "identify" if name == "identify_only" else name

    def report(event: ProgressEvent) -> None:
        progress(event.rescaled(lo, hi, stage=stage))

    return report


def _check(cancel: threading.Event | None) -> None:
    if cancel is not None and cancel.is_set():
        raise Cancelled("run cancelled")


def run_session(session: Session, progress: ProgressCallback | None = None,
                cancel: threading.Event | None = None, *,
                with_sensitivity: bool = False, monte_carlo: int = 0) -> PipelineResult:
    """Run ``session`` end to end. Raises InputError for a bad session (naming the
    session file), SimulationError when the reference model diverges, Cancelled on cancel."""
    try:
        return _run(session, progress, cancel, with_sensitivity, monte_carlo)
    except InputError as exc:
        if exc.source is None and getattr(session, "source", None) is not None:
            raise exc.with_context(source=str(session.source)) from None
        raise


def _run(session: Session, progress: ProgressCallback | None, cancel: threading.Event | None,
         with_sensitivity: bool, monte_carlo: int = 0) -> PipelineResult:
    timings: dict[str, float] = {}
    vehicle = session.check_maneuvers(load_session_vehicle(session))
    speed, dt = session.speed, session.dt
    t0 = time.perf_counter()
    p = _stage(progress, "simulate")
    emit(p, "simulate", 0.0, f"simulating {len(session.training)} training maneuvers")
    truth = simulate_many([(vehicle, m, speed) for m in session.training], dt=dt, progress=p,
                          cancel=cancel)
    model = session.measurement
    training = [measure(r, model, seed=session.seed + k) if model.active else r
                for k, r in enumerate(truth)]
    timings["simulate"] = time.perf_counter() - t0
    _check(cancel)

    t0 = time.perf_counter()
    refining = session.identification.refine == "output-error"
    result = identify(training, vehicle, session.identification,
                      progress=_stage(progress, "identify" if refining else "identify_only"),
                      cancel=cancel)
    timings["identify"] = time.perf_counter() - t0
    _check(cancel)
    if refining:
        from .record import Record
        from .refine import refine_identification

        t0 = time.perf_counter()
        records = [r if isinstance(r, Record) else Record.from_sim(r) for r in training]
        sigmas = {c: s for c, s in model.sigmas.items() if s > 0} if model.active else None
        result = refine_identification(result, records, vehicle, sigmas,
                                       progress=_stage(progress, "refine"), cancel=cancel,
                                       monte_carlo_n=monte_carlo, seed=session.seed + 1000)
        timings["refine"] = time.perf_counter() - t0
        _check(cancel)
    identified = result.apply_to(vehicle)

    t0 = time.perf_counter()
    p = _stage(progress, "validate")
    emit(p, "validate", 0.0, f"validating on {len(session.validation)} maneuvers")
    checks = compare_models(vehicle, identified, session.validation, speed, dt, progress=p,
                            cancel=cancel) if session.validation else []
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
    emit(progress, "done", 1.0, "done")
    return PipelineResult(session, vehicle, identified, training, truth, result, checks, sens, timings)
