"""What to fly next: the maneuver designer over a run of a session (``auvtui --suggest``
and the TUI's suggestion view).

A session is run (:func:`auvtui.pipeline.run_session`, with the output-error refinement
whatever its ``identification.refine`` says: the design needs its intervals), the
candidates of :func:`auvtui.evaluate.design.candidate_maneuvers` are flown with the
identified model and scored (:mod:`auvtui.evaluate.design`), and the result is a ranked
table, the greedy sequence within a time budget, the session with that sequence added to
its training maneuvers, and the command series of the suggestions. No Textual here.
"""

from __future__ import annotations

import math
import statistics
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from .errors import InputError
from .evaluate.design import (
    DesignBasis,
    DesignLimits,
    Flight,
    MapLike,
    Suggestion,
    candidate_maneuvers,
    command_csv_text,
    design_basis,
    greedy_sequence,
    suggest,
)
from .ident.uncertainty import Z95
from .model.maneuvers import Maneuver
from .pipeline import PipelineResult, run_session
from .progress import ProgressCallback, emit
from .sessions.logentry import LogEntry
from .sessions.session import Session
from .storage.fileio import slug


@dataclass
class DesignResult:
    """The design over one run: the basis, every candidate that keeps the limits (best
    first), those refused, the greedy sequence, and the settings."""

    basis: DesignBasis
    ranked: list[Suggestion]
    refused: list[Flight]
    sequence: list[Suggestion]
    limits: DesignLimits
    focus: tuple[str, ...]
    budget_s: float
    candidates: int
    seconds: float
    vehicle: str = ""
    notes: list[str] = field(default_factory=list)


def default_duration(session: Session) -> float:
    """The candidates' duration: the median duration of the session's simulated training
    maneuvers (100 s with logs only)."""
    runs = [m.duration_s for m in session.training if isinstance(m, Maneuver)]
    return float(statistics.median(runs)) if runs else 100.0


def refined_session(session: Session) -> Session:
    """``session`` with the output-error refinement on (what the design needs)."""
    if session.identification.refine == "output-error":
        return session
    return session.replace(identification=session.identification.replace(refine="output-error"))


def design_for(
    res: PipelineResult,
    limits: DesignLimits,
    focus: Sequence[str] = (),
    budget_s: float | None = None,
    map_fn: MapLike = map,
    progress: ProgressCallback | None = None,
) -> DesignResult:
    """Score the candidates on the run ``res`` (whose identification was refined)."""
    started = time.perf_counter()
    session = res.session
    emit(progress, "design", 0.0, "information of the data flown")
    basis = design_basis(res.identification, res.records, res.identified_vehicle, session.speed, session.dt)
    cands = candidate_maneuvers(res.identified_vehicle, limits, limits.duration_s)
    emit(progress, "design", 0.3, f"flying and scoring {len(cands)} candidate maneuvers")
    ranked, refused = suggest(basis, cands, limits, tuple(focus), map_fn)
    budget = limits.duration_s if budget_s is None else float(budget_s)
    sequence = greedy_sequence(basis, ranked, budget, focus=tuple(focus))
    emit(progress, "design", 1.0, "design done")
    return DesignResult(
        basis,
        ranked,
        refused,
        sequence,
        limits,
        tuple(focus),
        budget,
        len(cands),
        time.perf_counter() - started,
        res.identified_vehicle.name,
    )


def suggest_session(
    session: Session,
    limits: DesignLimits | None = None,
    focus: Sequence[str] = (),
    budget_s: float | None = None,
    map_fn: MapLike = map,
    progress: ProgressCallback | None = None,
    cancel: threading.Event | None = None,
) -> tuple[PipelineResult, DesignResult]:
    """Run ``session`` (refined) and design on it."""
    session = refined_session(session)
    if limits is None:
        limits = DesignLimits(duration_s=default_duration(session))
    res = run_session(session, progress=progress, cancel=cancel)
    return res, design_for(res, limits, focus, budget_s, map_fn, progress)


def parse_focus(text: str | None) -> tuple[str, ...]:
    """``--focus Y_vv,M_wq``: names, comma or space separated."""
    if not text:
        return ()
    return tuple(x for x in text.replace(",", " ").split() if x)


# ---- text --------------------------------------------------------------------------


def _w(se: float) -> str:
    """95 % interval width (prime x 1e5, as the report shows coefficients)."""
    return f"{2 * Z95 * se * 1e5:.3g}" if math.isfinite(se) else "-"


def design_text(d: DesignResult, top: int = 5) -> str:
    """The ranked table, the widths per coefficient before / after the best ones, the
    greedy sequence and the session entries."""
    b = d.basis
    crit = f"A-optimal on {', '.join(d.focus)}" if d.focus else "D-optimal"
    lines = [
        f"Maneuver design ({crit}): {d.candidates} candidates of {d.limits.duration_s:g} s, "
        f"{len(d.ranked)} within the limits, scored in {d.seconds:.1f} s",
        f"limits: deflection {_lim(d.limits.max_deflection_deg, 'the vehicle')} deg, rate "
        f"{_lim(d.limits.max_rate_deg_s, 'the servo')} deg/s, depth change <= {d.limits.depth_band_m:g} m, "
        f"pitch <= {d.limits.max_pitch_deg:g} deg",
        "",
    ]
    best = d.ranked[:top]
    head = (
        f"{'rank':>4}  {'maneuver':<46} {'D gain':>7} {'A ratio':>7} {'width x':>7} {'dz m':>5} {'pitch':>5}"
    )
    lines += [head, "-" * len(head)]
    for k, s in enumerate(best, 1):
        lines.append(
            f"{k:>4}  {s.maneuver.label()[:46]:<46} {s.d_gain:7.2f} {s.a_ratio:7.3f} {s.median_ratio:7.3f} "
            f"{s.flight.depth_change_m:5.1f} {s.flight.pitch_deg:5.1f}"
        )
    lines += [
        "D gain: log det of the information after / before; A ratio: mean after / before variance"
        + (" of the focus" if d.focus else "")
        + f"; width x: median after / before 95 % width over the {len(b.judged)} coefficients with share >= 1 %",
        "",
    ]
    shown = list(d.focus) + [k for k in b.names if k not in d.focus]
    cols = best[:3]
    head = f"{'coef':<6} {'now':>9} {'before':>9} " + " ".join(
        f"{'after #' + str(k):>9}" for k in range(1, len(cols) + 1)
    )
    lines += [
        "95 % interval width per coefficient (prime x 1e5): now = as the refinement reports it, "
        "before / after = predicted at the identified model (prior: not excited by the data so far)",
        head,
        "-" * len(head),
    ]
    before = b.stderr_model_now
    for name in shown:
        lines.append(
            f"{name:<6} {_w(b.stderr_now.get(name, math.nan)):>9} "
            f"{_w(before[name]) if math.isfinite(b.stderr_now.get(name, math.nan)) else 'prior':>9} "
            + " ".join(f"{_w(s.stderr_after[name]):>9}" for s in cols)
        )
    lines.append("")
    if d.sequence:
        total = sum(s.duration_s for s in d.sequence)
        lines.append(
            f"Greedy sequence within {d.budget_s:g} s ({total:g} s; each scored given those before it):"
        )
        for k, s in enumerate(d.sequence, 1):
            lines.append(
                f"  {k}. {s.maneuver.label()}  (D gain {s.d_gain:.2f}, width x {s.median_ratio:.3f})"
            )
        lines += ["", "As session entries (training:):"]
        lines += [f"  - {_flow(s.maneuver)}" for s in d.sequence]
    if d.refused:
        lines += ["", f"{len(d.refused)} candidates refused by the limits, e.g.:"]
        lines += [f"  {f.maneuver.label()}: {'; '.join(f.violations)}" for f in d.refused[:3]]
    return "\n".join(lines) + "\n"


def _lim(value: float | None, default: str) -> str:
    return f"<= {value:g}" if value is not None else f"within {default}'s limit"


def _flow(m: Maneuver) -> str:
    """A maneuver as a one-line YAML flow mapping."""
    parts = []
    for k, v in m.to_dict().items():
        if k == "type":
            v = f'"{v}"' if str(v).isdigit() else v
        elif isinstance(v, list):
            v = "[" + ", ".join(f"{x:g}" if isinstance(x, float) else str(x) for x in v) + "]"
        elif isinstance(v, float):
            v = f"{v:g}"
        parts.append(f"{k}: {v}")
    return "{" + ", ".join(parts) + "}"


def session_with(session: Session, maneuvers: Sequence[Maneuver]) -> Session:
    """``session`` with ``maneuvers`` added to its training."""
    training: tuple[Maneuver | LogEntry, ...] = tuple(session.training) + tuple(maneuvers)
    return session.replace(training=training)


def command_files(d: DesignResult, top: int = 5) -> dict[str, str]:
    """``commands/NN-label.csv`` of the greedy sequence and the best ``top``."""
    out: dict[str, str] = {}
    picked = [("seq", s) for s in d.sequence] + [("top", s) for s in d.ranked[:top]]
    for k, (kind, s) in enumerate(picked, 1):
        name = f"commands/{kind}-{k:02d}-{slug(s.maneuver.label())}.csv"
        out[name] = command_csv_text(s.flight, d.vehicle)
    return out


def check_limits_args(limits: DesignLimits) -> None:
    """Positive limits, a duration the simulator takes."""
    for name, value in (
        ("--max-deflection-deg", limits.max_deflection_deg),
        ("--max-rate-deg-s", limits.max_rate_deg_s),
        ("--depth-band-m", limits.depth_band_m),
        ("--max-pitch-deg", limits.max_pitch_deg),
        ("--duration-s", limits.duration_s),
    ):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise InputError(f"{value:g}", field=name, allowed="a positive number")
    if limits.max_pitch_deg >= 85:
        raise InputError(f"{limits.max_pitch_deg:g} deg", field="--max-pitch-deg", allowed="below 85 deg")
    if limits.duration_s < 10:
        raise InputError(f"{limits.duration_s:g} s", field="--duration-s", allowed="at least 10 s")
