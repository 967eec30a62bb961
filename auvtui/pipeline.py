"""The whole experiment of a session: simulate training runs, identify, validate.

One door for data: every training entry becomes Records (:class:`~auvtui.data.record.Record`) before
identification sees it (a simulated maneuver through the simulator, the measurement model
and :meth:`Record.from_sim`; a ``log`` entry through :func:`auvtui.logs.read_log`, one
Record per gap-free segment). A simulated validation maneuver is flown by both models on
the reference's command program; a validation log is replayed by the identified and the
prior model on its own surge and deflections and compared with the measurement.

Both front ends (``--batch`` and the TUI) call :func:`run_session` with the same
``progress(event)`` callback (:class:`~auvtui.progress.ProgressEvent`, the fraction
of the whole run) and ``cancel`` event (a ``threading.Event``); it never imports Textual.
A warning raised during the run (numpy's RuntimeWarnings) is counted into
``PipelineResult.notes``, never printed (:mod:`auvtui.numwarnings`).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .data.compat import Compatibility, apply_compatibility
from .data.record import Record
from .errors import Cancelled, InputError
from .evaluate.adequacy import Adequacy, equation_adequacy, set_equations
from .evaluate.candidates import CandidateTable
from .evaluate.outcome import Outcome, decide_outcome
from .evaluate.sanity import Sanity, fin_signs, model_sanity
from .evaluate.sensitivity import SensitivityResult, sensitivity
from .evaluate.validate import ValidationResult, compare_models, validate_log
from .executor import ExecutorSpec
from .ident.decisions import (
    base_candidates,
    decide,
    heldout_data,
    hold,
    refined_candidates,
    refinement_chooser,
)
from .ident.equation import condition, resolve_refine
from .ident.identify import identify
from .ident.results import Identification
from .logs import LogData, LogSummary
from .model.vehicle import Vehicle
from .numwarnings import counted_warnings
from .progress import ProgressCallback, ProgressEvent, emit
from .sessions.files import load_session_vehicle
from .sessions.logentry import LogEntry, is_log
from .sessions.session import Session
from .sim.measurement import STREAM_MONTE_CARLO, STREAM_TRAINING, measure, noise_streams
from .sim.simulate import SimResult, simulate_many

# share of the progress bar per stage
_STAGES = {
    "simulate": (0.0, 0.25),
    "identify_only": (0.25, 0.7),
    "identify": (0.25, 0.4),
    "refine": (0.4, 0.7),
    "validate": (0.7, 0.9),
    "sensitivity": (0.9, 1.0),
}


@dataclass
class LogUse:
    """One log entry of the session as it was read: where it is used and its summary."""

    group: str  # "training" or "validation"
    index: int  # position in that list of the session
    entry: LogEntry
    summary: LogSummary
    segments: int

    def to_dict(self) -> dict:
        return {
            "group": self.group,
            "index": self.index,
            "label": self.entry.label(),
            **self.summary.to_dict(),
        }


@dataclass
class PipelineResult:
    """Everything a run produced (what the report, the outputs and the TUI show)."""

    session: Session
    vehicle: Vehicle  # the reference vehicle (the prior, for logs)
    identified_vehicle: Vehicle
    training: list[SimResult]  # simulated training runs as logged (noisy if measured)
    training_truth: list[SimResult]
    identification: Identification
    validation: list[ValidationResult]
    sensitivity: SensitivityResult | None = None
    timings: dict[str, float] = field(default_factory=dict)
    records: list[Record] = field(default_factory=list)  # what identification saw, in order
    logs: list[LogUse] = field(default_factory=list)  # the log entries read
    peak_memory_mb: float | None = None  # the process's peak resident memory at the end
    notes: list[str] = field(default_factory=list)  # warnings caught during the run, counted
    compatibility: Compatibility | None = None  # the sensor errors of the measured training data
    # decisions by prediction (:mod:`auvtui.ident.decisions`): the candidate models compared on
    # held-out data (None: a single candidate, nothing to compare); the model's adequacy and
    # physics sanity; the outcome judged by prediction (``outcome.status``, ``exit_code``)
    candidates: CandidateTable | None = None
    adequacy: Adequacy | None = None
    sanity: Sanity | None = None
    outcome: Outcome | None = None

    @property
    def measured(self) -> bool:
        """True when identification used a measured log (the prior is no truth)."""
        return any(u.group == "training" for u in self.logs)


#: the least Hampel threshold (scales) of the records the output-error refinement fits
REFINE_DESPIKE_THRESHOLD = 5.0


def not_refined_error() -> InputError:
    """--monte-carlo on training data the refinement does not touch (refine auto, noise-free)."""
    return InputError(
        "the Monte Carlo spread is that of the output-error refinement, and these training "
        "data are not refined (noise-free runs)",
        field="--monte-carlo",
        allowed="identification.refine: output-error, or auto with measured training data",
    )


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


def run_session(
    session: Session,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    *,
    with_sensitivity: bool = False,
    monte_carlo: int = 0,
    executor: ExecutorSpec | None = None,
) -> PipelineResult:
    """Run ``session`` end to end. Raises InputError for a bad session (naming the
    session file), SimulationError when the reference model diverges, Cancelled on cancel.
    ``executor``: where the ``monte_carlo`` refits run (default: in this process)."""
    try:
        with counted_warnings() as caught:
            result = _run(session, progress, cancel, with_sensitivity, monte_carlo, executor)
        result.notes = [n for n in (caught.note(),) if n]
        return result
    except InputError as exc:
        if exc.source is None and getattr(session, "source", None) is not None:
            raise exc.with_context(source=str(session.source)) from None
        raise


def _run(
    session: Session,
    progress: ProgressCallback | None,
    cancel: threading.Event | None,
    with_sensitivity: bool,
    monte_carlo: int = 0,
    executor: ExecutorSpec | None = None,
) -> PipelineResult:
    timings: dict[str, float] = {}
    vehicle = session.check_maneuvers(load_session_vehicle(session))
    speed, dt = session.speed, session.dt
    t0 = time.perf_counter()
    # the validation logs are read and checked first: one that cannot be replayed is refused
    # before the training runs and the identification, not after them; they are also the
    # held-out data every decision is judged on
    val_logs: dict[int, LogData] = {
        k: _read_log(session, entry, "validation", k, vehicle)
        for k, entry in enumerate(session.validation)
        if isinstance(entry, LogEntry)
    }
    for k, data in val_logs.items():
        check_replayable(session, k, data)
    truth, training, records, logs = training_data(session, vehicle, _stage(progress, "simulate"), cancel)
    records, compat = compatible_records(session, records)
    n_logs = len(logs)
    measured = bool(n_logs)
    model = session.measurement
    timings["simulate"] = time.perf_counter() - t0
    _check(cancel)
    # the fin sign convention of the training logs, before any fit
    fins = fin_signs([r for r in records if r.is_log], vehicle) if measured else []
    surge = session.identification.model == "6dof"
    heldout = heldout_data([rec for data in val_logs.values() for rec in data.records], records, surge)

    t0 = time.perf_counter()
    refining = resolve_refine(session.identification.refine, records) == "output-error"
    if monte_carlo and not refining:
        raise not_refined_error()
    result = identify(
        records,
        vehicle,
        session.identification,
        progress=_stage(progress, "identify" if refining else "identify_only"),
        cancel=cancel,
        reference_is_truth=not n_logs,
    )
    if compat is not None and compat.significant and not compat.applied:
        result.warnings.append(compatibility_warning(compat))
    # the candidates of the comparison: the prior (measured data), the equation error, the term
    # sets; only worth the work when there is something to compare
    base = (
        base_candidates(result, records, vehicle, session.identification, heldout, measured, None, cancel)
        if heldout is not None and (measured or refining)
        else []
    )
    timings["identify"] = time.perf_counter() - t0
    _check(cancel)
    if refining:
        from .ident.refine import refine_identification

        t0 = time.perf_counter()
        refine_progress = _stage(progress, "refine")
        # the stage shows from its start (despiking and the first replays take seconds)
        emit(refine_progress, "refine", 0.0, "output-error refinement: preparing the records")
        # the session's measurement model describes its simulated runs, not the logs: with
        # logs the noise levels are estimated from the data
        sigmas = {c: s for c, s in model.sigmas.items() if s > 0} if model.active and not n_logs else None
        # the refinement fits despiked records (a spike in a fitted channel pulls a
        # least-squares output error as it pulls the regression), but only gross outliers are
        # replaced: a chord in place of a Gaussian tail sample raises the block-mean cost
        # (1 % at 3 scales, none measurable at REFINE_DESPIKE_THRESHOLD)
        ident = session.identification
        fitted, _ = condition(
            records, ident.replace(despike_threshold=max(ident.despike_threshold, REFINE_DESPIKE_THRESHOLD))
        )
        result = refine_identification(
            result,
            fitted,
            vehicle,
            sigmas,
            progress=refine_progress,
            cancel=cancel,
            monte_carlo_n=monte_carlo,
            seed=noise_streams(session.seed, STREAM_MONTE_CARLO, 1)[0],
            executor=executor,
            # measured data: the rejected coefficients keep the best-predicting candidate's
            # values; simulated: the prior's (it made the data)
            chooser=refinement_chooser(vehicle, base, heldout) if measured and heldout is not None else None,
            latency=ident.latency,
        )
        timings["refine"] = time.perf_counter() - t0
        _check(cancel)
    t0 = time.perf_counter()
    candidates = None
    pool = base + refined_candidates(result) if heldout is not None else []
    if heldout is not None and len(pool) > 1:
        candidates = decide(vehicle, pool, heldout, _stage(progress, "validate"))
        result = hold(result, candidates, vehicle)
    identified = result.apply_to(vehicle)
    timings["decide"] = time.perf_counter() - t0
    adequacy = _adequacy(result)
    fit_values = {k: c.identified for k, c in result.coefficients.items() if c.identified is not None}
    # a sign the data do not give (the 95 % interval holds zero) is not judged
    sign_unknown = {
        k for k, c in result.coefficients.items() if c.ci95 is not None and c.ci95[0] <= 0.0 <= c.ci95[1]
    }
    sanity = model_sanity(identified, vehicle, speed, fit_values, sign_unknown)
    sanity.fin_signs = fins
    result.warnings.extend(adequacy.warnings() + sanity.warnings())

    t0 = time.perf_counter()
    checks, val_uses = validate_session(
        session, vehicle, identified, _stage(progress, "validate"), cancel, read=val_logs
    )
    logs.extend(val_uses)
    timings["validate"] = time.perf_counter() - t0
    outcome = decide_outcome(result, checks, candidates, measured)
    diverged = [v.maneuver for v in checks if v.error]
    if diverged:
        result.warnings.append(
            f"the identified model diverges on {len(diverged)} validation "
            f"entr{'y' if len(diverged) == 1 else 'ies'}: {', '.join(diverged)}"
        )

    sens = None
    maneuvers = [m for m in session.maneuvers if not isinstance(m, LogEntry)]
    if with_sensitivity and maneuvers:
        _check(cancel)
        t0 = time.perf_counter()
        p = _stage(progress, "sensitivity")
        sens = sensitivity(
            vehicle,
            maneuvers,
            speed,
            dt,
            names=session.identification.selected_terms,
            progress=p,
            cancel=cancel,
        )
        timings["sensitivity"] = time.perf_counter() - t0
    emit(progress, "done", 1.0, "done")
    from .storage.memory import peak_bytes

    return PipelineResult(
        session,
        vehicle,
        identified,
        training,
        truth,
        result,
        checks,
        sens,
        timings,
        records,
        logs,
        peak_memory_mb=peak_bytes() / 1e6,
        candidates=candidates,
        adequacy=adequacy,
        sanity=sanity,
        outcome=outcome,
        compatibility=compat,
    )


def compatible_records(session: Session, records: list[Record]) -> tuple[list[Record], Compatibility | None]:
    """The training records after data compatibility (session ``logs: {compatibility: ...}``):
    the sensor errors estimated over the measured records together (one set of sensors) and,
    under ``correct``, removed from them; noise-free simulated records pass unchanged."""
    mode = session.logs.compatibility_mode
    measured = [k for k, r in enumerate(records) if r.is_measured]
    if mode == "off" or not measured:
        return records, None
    fixed, compat = apply_compatibility([records[k] for k in measured], mode)
    out = list(records)
    for k, rec in zip(measured, fixed):
        out[k] = rec
    return out, compat


def compatibility_warning(compat: Compatibility) -> str:
    """The warning of significant sensor errors left in the data (``estimate``)."""
    return (
        compat.summary()
        + "; the identification used the data as logged (logs: {compatibility: correct} removes them)"
    )


@dataclass
class SessionOutcome:
    """One session of a ``--batch`` of several, as a worker hands it back: the result, or
    the exit code and one-line message of its failure."""

    result: PipelineResult | None
    code: int = 0
    message: str = ""
    seconds: float = 0.0


def run_session_task(
    session: Session, with_sensitivity: bool = False, monte_carlo: int = 0
) -> SessionOutcome:
    """:func:`run_session` as a task of an executor (a worker process or a Dask worker): a
    session's own failure is its outcome (exit 2 for its input, 1 for a failed run), not an
    exception that would stop the other sessions. Its Monte Carlo refits run in the worker."""
    from .errors import AuvError, SimulationError

    started = time.perf_counter()
    try:
        res = run_session(session, with_sensitivity=with_sensitivity, monte_carlo=monte_carlo)
    except InputError as exc:
        return SessionOutcome(None, 2, str(exc), time.perf_counter() - started)
    except (SimulationError, Cancelled, AuvError, OSError) as exc:
        return SessionOutcome(None, 1, str(exc), time.perf_counter() - started)
    return SessionOutcome(res, 0, "", time.perf_counter() - started)


def validate_session(
    session: Session,
    vehicle: Vehicle,
    identified: Vehicle,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
    read: Mapping[int, LogData] | None = None,
) -> tuple[list[ValidationResult], list[LogUse]]:
    """Every validation entry of ``session`` checked, in order: a simulated maneuver flown
    by both models (``vehicle``, the reference, and ``identified``), a log replayed by both
    on its own inputs (one result per segment); (results, the validation logs read).
    ``read``: the validation logs already read, by index. Deterministic: the TUI calls it
    again to re-create the series of a run it reloads."""
    n_val_logs = sum(is_log(m) for m in session.validation)
    emit(
        progress,
        "validate",
        0.0,
        f"validating on {len(session.validation)} maneuver{'' if len(session.validation) == 1 else 's'}"
        + (f" ({n_val_logs} of them logs)" if n_val_logs else ""),
    )
    speed, dt = session.speed, session.dt
    surge = session.identification.model == "6dof"  # the surge equation is flown too
    sim_val = [m for m in session.validation if not isinstance(m, LogEntry)]
    sim_checks = iter(
        compare_models(vehicle, identified, sim_val, speed, dt, progress=progress, cancel=cancel)
        if sim_val
        else []
    )
    checks: list[ValidationResult] = []
    logs: list[LogUse] = []
    for k, entry in enumerate(session.validation):
        if isinstance(entry, LogEntry):
            _check(cancel)
            data = (
                read[k]
                if read is not None and k in read
                else _read_log(session, entry, "validation", k, vehicle)
            )
            logs.append(LogUse("validation", k, entry, data.summary, len(data.records)))
            checks.extend(validate_log(vehicle, identified, rec, surge=surge) for rec in data.records)
        else:
            checks.append(next(sim_checks))
    return checks, logs


def _adequacy(identification: Identification) -> Adequacy:
    """The adequacy of the fit: the output-error residual tests when the refinement ran, else
    the equation-error R^2 alone; either way with the equations' R^2."""
    r2 = {d: (r.diagnostics.r2 if r.diagnostics else None) for d, r in identification.dofs.items()}
    ref = identification.refinement
    if ref is not None and ref.adequacy is not None:
        set_equations(ref.adequacy, r2)
        return ref.adequacy
    return equation_adequacy(r2)


def training_data(
    session: Session,
    vehicle: Vehicle,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
) -> tuple[list[SimResult], list[SimResult], list[Record], list[LogUse]]:
    """(true runs, runs as logged, the Records identification sees, the training logs read):
    every simulated training maneuver flown and logged through the session's measurement
    model, every training log read, in the session's order. A Record is measured
    (:func:`auvtui.data.record.is_measured`) exactly when :attr:`Session.refines_training` says the
    session's training data are."""
    speed, dt = session.speed, session.dt
    simulated = [m for m in session.training if not isinstance(m, LogEntry)]
    n_logs = len(session.training) - len(simulated)
    emit(
        progress,
        "simulate",
        0.0,
        f"simulating {len(simulated)} training maneuver{'' if len(simulated) == 1 else 's'}"
        + (f", reading {n_logs} log{'' if n_logs == 1 else 's'}" if n_logs else ""),
    )
    truth = (
        simulate_many([(vehicle, m, speed) for m in simulated], dt=dt, progress=progress, cancel=cancel)
        if simulated
        else []
    )
    model = session.measurement
    streams = noise_streams(session.seed, STREAM_TRAINING, len(truth))
    training = [measure(r, model, seed=streams[k]) if model.active else r for k, r in enumerate(truth)]
    records: list[Record] = []
    logs: list[LogUse] = []
    runs = iter(training)
    for k, entry in enumerate(session.training):
        if isinstance(entry, LogEntry):
            data = _read_log(session, entry, "training", k, vehicle)
            records.extend(data.records)
            logs.append(LogUse("training", k, entry, data.summary, len(data.records)))
        else:
            records.append(Record.from_sim(next(runs)))
    return truth, training, records, logs


def check_replayable(session: Session, k: int, data: LogData) -> None:
    """A validation log is replayed on its own surge u(t), which the model needs positive
    (the vehicle under way) at every sample: refuse one that is not, naming the log, the
    first such sample and what to do."""
    for rec in data.records:
        u = rec.u
        bad = ~(u > 0)
        if not bad.any():
            continue
        i = int(np.argmax(bad))
        column = data.summary.columns.get("u", "u")
        mostly = float(np.mean(bad)) > 0.5
        raise InputError(
            f"surge u is {float(u[i]):.3g} m/s at t = {float(rec.t[i] - rec.t[0]):.2f} s of "
            f"{rec.label} ({int(bad.sum())} of {rec.n} samples <= 0); a validation log is "
            "replayed on its own surge, which must stay positive",
            source=data.summary.file,
            field=f"validation[{k}].u (column {column!r})",
            allowed="a log under way throughout: "
            + (
                "flip the sign with scale: {u: -1} if the log counts forward speed negative"
                if mostly
                else "cut the stretch with start_s / end_s"
            ),
        )


def _read_log(session: Session, entry: LogEntry, group: str, k: int, vehicle: Vehicle) -> LogData:
    """Read a log entry; an error about the entry itself (not the log file) names the session
    file and the entry."""
    try:
        return entry.read(session.base_dir, vehicle)
    except InputError as exc:
        if exc.source is None:
            raise exc.with_context(
                source=str(session.source) if session.source else None, field_prefix=f"{group}[{k}]"
            ) from None
        raise
