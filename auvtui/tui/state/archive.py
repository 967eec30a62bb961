"""A finished run kept on disk, so that after a relaunch it can be shown and exported again.

Each run of the history has a folder beside the history file (``mine.runs/run-0007/``
next to ``mine.runs.yaml``; for a session without a file of the user's, in the state
folder) holding what ``--out`` writes as text, byte for byte: ``results.yaml``,
``identified-model.yaml``, ``report.txt`` and ``session.yaml`` (the session that ran),
plus ``reference-model.yaml`` (the reference vehicle, edits applied) and a
``manifest.json``. The folder is written as one transaction (complete or absent), some
80 kB a run.

Time series are not kept: they are nine tenths of an ``--out`` folder (6-14 MB for the
bundled examples). :func:`rebuild` re-creates them with the pipeline's own code from the
kept session and models (each validation maneuver flown, each validation log replayed,
each simulated training maneuver flown and measured with its seed), so the panes show and
an export writes what the run itself would have. A validation log changed on disk since
the run gives other figures than results.yaml holds: the rebuilt run says so."""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ...errors import InputError
from ...progress import ProgressCallback
from ...storage import yamlfile

TEXT_FILES = ("results.yaml", "identified-model.yaml", "report.txt")
REFERENCE_MODEL = "reference-model.yaml"
SESSION_FILE = "session.yaml"


def keep_run(folder: Path, result: Any, report_text: str) -> None:
    """Write the kept files of ``result`` (its report ``report_text``) to ``folder``, a new
    folder (InputError if it exists and is not empty; OSError when it cannot be written)."""
    from ...outputs import write_files
    from ...report import output_files
    from ...storage.outdir import OutputFolder

    files: dict[str, Any] = {k: v for k, v in output_files(result, report_text).items() if k in TEXT_FILES}
    files[REFERENCE_MODEL] = "# The reference vehicle of the run (prime units)\n" + yamlfile.dump(
        result.vehicle.to_dict(), sort_keys=False, width=100
    )
    files[SESSION_FILE] = result.session
    out = OutputFolder(folder)
    try:
        out.prepare(list(files))
        write_files(out, files)
    finally:
        out.release()


@dataclass
class StoredRun:
    """A run read back from its folder: the texts it wrote, the session that ran, both
    vehicles, and (after :func:`rebuild`) a :class:`~auvtui.pipeline.PipelineResult`
    the panes show and :func:`export_stored` writes."""

    folder: Path
    texts: dict[str, str]
    results: dict[str, Any]
    session: Any
    vehicle: Any
    identified: Any
    result: Any = None
    notes: list[str] = field(default_factory=list)


def load_run(folder: Path) -> StoredRun:
    """The kept files of a run (InputError naming the file that is missing or bad)."""
    from ...sessions.files import load_session, load_vehicle
    from ...storage.yamlfile import read_regular_file

    if not folder.is_dir():
        raise InputError("no kept results (an older auvtui kept only the figures)", source=str(folder))
    texts = {}
    for name in TEXT_FILES:
        raw = read_regular_file(folder / name, "kept run")
        try:
            texts[name] = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(f"not UTF-8 text (byte {exc.start})", source=str(folder / name)) from None
    results, _ = yamlfile.parse_yaml(texts["results.yaml"], str(folder / "results.yaml"), "results")
    if not isinstance(results, Mapping) or not isinstance(results.get("coefficients"), Mapping):
        raise InputError("not a results file written by auvtui", source=str(folder / "results.yaml"))
    session = load_session(str(folder / SESSION_FILE))
    vehicle = load_vehicle(str(folder / REFERENCE_MODEL))
    identified = load_vehicle(str(folder / "identified-model.yaml"))
    return StoredRun(folder, texts, dict(results), session, vehicle, identified)


def _float(value: Any, default: float = math.nan) -> float:
    return default if value is None else float(value)


def coefficients_of(results: Mapping[str, Any]) -> dict[str, Any]:
    """The coefficient results of a results.yaml mapping (what the panes read)."""
    from ...ident.identify import CoefficientResult

    truth = bool(results.get("reference_is_truth", True))
    out = {}
    for name, c in results["coefficients"].items():
        ci = c.get("ci95")
        out[name] = CoefficientResult(
            name=str(name),
            dof=str(c.get("dof", str(name)[0])),
            regressor=str(c.get("regressor", "")),
            reference=c.get("reference"),
            identified=c.get("identified"),
            share_pct=_float(c.get("share_pct")),
            vif=_float(c.get("vif")),
            excited=bool(c.get("excited", True)),
            identifiable=bool(c.get("identifiable")),
            reason=str(c.get("reason") or ""),
            stderr=c.get("stderr"),
            ci95=(float(ci[0]), float(ci[1])) if ci else None,
            uncertainty=str(c.get("uncertainty") or ""),
            start=c.get("equation_error_value"),
            stderr_mc=c.get("stderr_monte_carlo"),
            verdict=str(c.get("verdict") or ""),
            reference_is_truth=truth,
            kept_at_prior=bool(c.get("kept_at_prior", False)),
        )
    return out


def equations_of(results: Mapping[str, Any]) -> dict[str, Any]:
    from ...ident.identify import DofResult
    from ...ident.solvers import FitDiagnostics

    out = {}
    for dof, e in (results.get("equations") or {}).items():
        diagnostics = None
        if e.get("solver") is not None:
            diagnostics = FitDiagnostics(
                solver=str(e["solver"]),
                n_samples=int(results.get("n_samples") or 0),
                intercept=_float(e.get("intercept"), 0.0),
                rms_residual=_float(e.get("rms_residual")),
                r2=_float(e.get("r2")),
                n_support=e.get("n_support"),
                iterations=None,
                seconds=_float(e.get("seconds"), 0.0),
                converged=bool(e.get("converged", True)),
                fallback=e.get("fallback"),
            )
        out[str(dof)] = DofResult(
            dof=str(dof),
            terms=tuple(e.get("terms") or ()),
            condition_number=_float(e.get("condition_number")),
            diagnostics=diagnostics,
            excited=e.get("verdict") != "not excited",
            note=str(e.get("note") or ""),
            verdict=str(e.get("verdict") or ""),
        )
    return out


def adequacy_of(results: Mapping[str, Any]) -> Any:
    """The adequacy verdict results.yaml holds (None: the run had none)."""
    from ...evaluate.adequacy import Adequacy, ChannelFit

    a = results.get("adequacy")
    if not isinstance(a, Mapping):
        return None
    channels = {
        str(name): ChannelFit(
            str(name),
            _float(c.get("rms")),
            _float(c.get("noise")),
            str(c.get("noise_source") or ""),
            _float(c.get("normalized_cost")),
            int(c.get("rows") or 0),
            _float(c.get("inflation"), 1.0),
            _float(c.get("lag1"), 0.0),
        )
        for name, c in (a.get("channels") or {}).items()
        if isinstance(c, Mapping)
    }
    return Adequacy(
        verdict=str(a.get("verdict") or "not tested"),
        source=str(a.get("source") or ""),
        channels=channels,
        equations_r2={str(k): _float(v) for k, v in (a.get("equations_r2") or {}).items()},
        failed={str(k): str(v) for k, v in (a.get("tests_failed") or {}).items()},
        intervals=str(a.get("intervals") or "Cramer-Rao"),
        normalized_cost=_float(a.get("normalized_cost")),
    )


def outcome_of(results: Mapping[str, Any]) -> Any:
    """The outcome judged by prediction results.yaml holds (None: the run had none)."""
    from ...evaluate.outcome import Outcome

    detail = results.get("outcome_detail")
    if not isinstance(detail, Mapping) or not results.get("outcome"):
        return None
    return Outcome(str(results["outcome"]), [str(r) for r in detail.get("reasons") or []])


def candidates_of(results: Mapping[str, Any]) -> Any:
    """The comparison of candidate models results.yaml holds (None: none ran)."""
    from ...evaluate.candidates import CandidateScore, CandidateTable

    t = results.get("candidates")
    if not isinstance(t, Mapping):
        return None
    scores = [
        CandidateScore(
            str(c.get("name")),
            str(c.get("kind") or ""),
            {
                str(r): {str(k): _float(v) for k, v in f.items()}
                for r, f in (c.get("fit_pct") or {}).items()
                if isinstance(f, Mapping)
            },
            [str(d) for d in c.get("diverged") or []],
            _float(c.get("score")),
            int(c.get("changed") or 0),
        )
        for c in t.get("candidates") or []
        if isinstance(c, Mapping)
    ]
    return CandidateTable(
        str(t.get("held_out") or ""),
        [str(r) for r in t.get("records") or []],
        scores,
        str(t.get("chosen") or ""),
        str(t.get("reason") or ""),
    )


def sensitivity_of(results: Mapping[str, Any], vehicle: Any) -> Any:
    from ...evaluate.sensitivity import SensitivityResult, TermSensitivity

    sens = results.get("sensitivity")
    if not sens:
        return None
    terms = [
        TermSensitivity(
            name=str(t["name"]),
            dof=str(t["name"])[0],
            value=float(vehicle.coefficients.get(t["name"], 0.0)),
            zero_pct=_float(t.get("zero_value_pct")),
            change_pct=_float(t.get("change_value_pct")),
            rank=int(t.get("rank") or 0),
            keep=str(t.get("keep") or ""),
        )
        for t in sens.get("ranking") or []
    ]
    return SensitivityResult(
        terms,
        list(sens.get("zero_in_vehicle") or []),
        _float(sens.get("change_pct")),
        _float(sens.get("zero_threshold_pct")),
        _float(sens.get("change_threshold_pct")),
    )


def rebuild(
    stored: StoredRun, progress: ProgressCallback | None = None, cancel: threading.Event | None = None
) -> Any:
    """The run as a PipelineResult: figures from results.yaml, series re-created by the
    pipeline's own code (this flies the validation and the simulated training maneuvers:
    call it in a worker). Sets ``stored.result`` and ``stored.notes``."""
    from ...ident.identify import Identification
    from ...pipeline import PipelineResult, training_data, validate_session
    from ...sessions.logentry import is_log

    results, session = stored.results, stored.session
    identification = Identification(
        options=session.identification,
        coefficients=coefficients_of(results),
        dofs=equations_of(results),
        n_samples=int(results.get("n_samples") or 0),
        seconds=_float((results.get("timings_s") or {}).get("identify"), 0.0),
        warnings=[str(w) for w in results.get("warnings") or []],
        despiked=results.get("despiked"),
        derivatives_used=str(results.get("derivatives_used") or ""),
    )
    validation, logs = validate_session(session, stored.vehicle, stored.identified, progress, cancel)
    simulated = tuple(m for m in session.training if not is_log(m))
    training = (
        training_data(session.replace(training=simulated), stored.vehicle, cancel=cancel)[1]
        if simulated
        else []
    )
    stored.notes = changed_figures(results, validation)
    stored.result = PipelineResult(
        session,
        stored.vehicle,
        stored.identified,
        training,
        [],
        identification,
        validation,
        sensitivity_of(results, stored.vehicle),
        dict(results.get("timings_s") or {}),
        [],
        logs,
        peak_memory_mb=results.get("peak_memory_mb"),
        candidates=candidates_of(results),
        adequacy=adequacy_of(results),
        outcome=outcome_of(results),
    )
    return stored.result


def changed_figures(results: Mapping[str, Any], validation: list[Any]) -> list[str]:
    """Validation entries whose re-created fit differs from the kept one (a log changed
    on disk since the run): one line each."""
    kept = results.get("validation") or []
    out = []
    for old, new in zip(kept, validation):
        a, b = old.get("fit_pct") or {}, new.fit_pct or {}
        same = all(
            (a.get(k) is None and b.get(k) is None)
            or (
                a.get(k) is not None
                and b.get(k) is not None
                and math.isclose(a[k], b[k], rel_tol=1e-9, abs_tol=1e-9)
            )
            for k in set(a) | set(b)
        )
        if not same:
            out.append(
                f"{new.maneuver}: the fit now differs from the run's (its log changed since): the plots show it as it is now"
            )
    if len(kept) != len(validation):
        out.append(
            "the validation entries differ from the run's (a log changed since): the plots show them as they are now"
        )
    return out


def export_stored(stored: StoredRun, folder: Path, force: bool = False) -> list[Path]:
    """Write a rebuilt run's ``--out`` files to ``folder``: the kept texts as they are,
    the session rebased to the folder and the re-created CSVs (InputError / OSError as
    the batch writer gives them)."""
    from ...outputs import write_files
    from ...report import csv_files, output_names
    from ...storage.outdir import OutputFolder

    result = stored.result
    if result is None:
        raise InputError("the run is not rebuilt yet", source=str(stored.folder))
    files: dict[str, Any] = dict(stored.texts)
    files["session.yaml"] = stored.session
    files.update(csv_files(result.training, result.validation))
    out = OutputFolder(folder, force)
    try:
        out.prepare(output_names(stored.session))
        return write_files(out, files)
    finally:
        out.release()
