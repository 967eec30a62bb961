"""Identification pane: settings (edited in a form), run / cancel, progress with the
elapsed time of the running stage, per-DOF status, summary, log."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import ProgressBar, RichLog

from ...model.dynamics import DOFS
from ...text import printable
from ..plain import Plain
from .base import Pane

if TYPE_CHECKING:  # pragma: no cover
    from ...pipeline import PipelineResult
    from ...sessions.session import IdentificationSettings, Session

STAGE_TEXT = {
    "simulate": "simulating the training maneuvers",
    "identify": "identifying",
    "refine": "output-error refinement",
    "validate": "validating both models",
    "sensitivity": "sensitivity analysis",
    "starting": "starting",
}


def stage_text(stage: str, session: Session) -> str:
    """What the running stage does, in the words of the session's data: a measured log is
    read, not simulated; the models are validated against the measurement."""
    from ...sessions.logentry import is_log

    if stage == "simulate":
        logs = sum(is_log(m) for m in session.training)
        if logs == len(session.training):
            return "reading the training logs"
        if logs:
            return "simulating the training maneuvers, reading the logs"
        return STAGE_TEXT["simulate"]
    if stage == "validate" and session.validation and all(is_log(m) for m in session.validation):
        return "replaying both models on the validation logs"
    return STAGE_TEXT.get(stage, stage)


def summary_text(result: PipelineResult) -> str:
    """Counts of identifiable coefficients, the worst error among the identifiable ones,
    validation fit on psi and r (the prior's against a log, and in windows from the measured
    state); the outcome, adequacy and chosen candidate are the trust entry's."""
    coefs = result.identification.coefficients
    fitted = [c for c in coefs.values() if c.identified is not None]
    ok = [c for c in coefs.values() if c.identifiable]
    errors = [(c.error_pct, c.name) for c in ok if c.error_pct is not None]
    text = f"identifiable {len(ok)}/{len(coefs)} (fitted {len(fitted)})"
    if errors:
        worst, name = max(errors)
        text += f"; worst error among identifiable {worst:.3g} % ({name})"
    if result.compatibility is not None and result.compatibility.parameters:
        text += "\n" + result.compatibility.summary()
    for v in result.validation:
        if v.identified is None:
            text += f"\n{v.maneuver}: {v.error or 'identified model failed'}"
        else:
            text += f"\n{v.maneuver}: fit psi {v.fit_pct['psi']:.2f} %, r {v.fit_pct['r']:.2f} %"
            prior = v.fit_prior_pct if v.measured else {}
            if prior.get("psi") is not None and prior.get("r") is not None:
                text += f" (prior {prior['psi']:.2f} %, {prior['r']:.2f} %)"
            win = v.fit_window_pct
            if "psi" in win and "r" in win:
                text += f" ({v.window_s:g} s windows: psi {win['psi']:.1f} %, r {win['r']:.1f} %)"
    if not result.validation:
        text += "\nno validation maneuvers"
    return text


def trust_text(result: PipelineResult) -> str | None:
    """How far to trust the run, in a few lines that fit the pane at 80x24: the adequacy
    verdict, the outcome and what was not excited, where the intervals come from, the
    candidate kept by prediction; how many warnings ``t`` shows (with the rest)."""
    from ...report import adequacy_phrase, counts, outcome_line, trust_warnings, verdict_of

    n = counts(result)
    ident = result.identification
    lines = []
    adequacy = adequacy_phrase(result)
    if adequacy:
        lines.append(adequacy)
    parts = [outcome_line(result)]
    if n["not excited"]:
        names = [c.name for c in ident.coefficients.values() if verdict_of(c) == "not excited"]
        parts.append(f"not excited: {', '.join(names)}")
    lines.append("trust: " + "; ".join(parts))
    source = "output-error" if ident.refinement is not None else "equation-error regression"
    a = result.adequacy
    widened = a is not None and a.failed and a.intervals != "Cramer-Rao"
    lines.append(
        f"intervals: {source}" + (", widened by a jackknife (the residual tests failed)" if widened else "")
    )
    t = result.candidates
    if t is not None:
        chosen, prior = t.score_of(t.chosen), t.score_of("prior")
        text = f"kept: {t.chosen}"
        if chosen is not None:
            text += f" (held-out {chosen.score:.1f} %" + (
                f", prior {prior.score:.1f} %)" if prior is not None and prior is not chosen else ")"
            )
        lines.append(text)
    warnings = len(trust_warnings(result))
    tail = [f"{warnings} warning{'s' if warnings != 1 else ''}"] if warnings else []
    if a is not None:
        tail.append("the adequacy tests")
    if t is not None:
        tail.append("the candidate models")
    if tail:
        lines.append("t: " + ", ".join(tail))
    return "\n".join(lines)


def trust_detail(result: PipelineResult, width: int) -> str:
    """Everything that says how far to trust the run, for an overlay ``width`` columns
    wide: the adequacy verdict and why the intervals are what they are, the outcome, the
    candidate models compared on held-out data (a table), every warning."""
    from ...report import candidate_lines, intervals_phrase, outcome_line, trust_warnings

    lines = []
    a = result.adequacy
    if a is not None:
        lines += [a.summary(), *([a.reason] if a.reason else [])]
    else:
        lines.append("model adequacy: not tested in this run")
    lines.append(outcome_line(result))
    if a is None or not a.reason:  # the reason says where the intervals come from
        lines.append(intervals_phrase(result))
    table = candidate_lines(result, width)
    lines += table if table else ["", "no candidate models compared (no held-out data, or one candidate)"]
    warnings = trust_warnings(result)
    if warnings:
        lines += ["", "Warnings:", *[f"- {w}" for w in warnings]]
    return "\n".join(lines)


#: what the pane shows of a finished run, in order: (id, text of a result or None). The
#: adequacy verdict and the candidate kept by prediction are part of the trust entry.
RESULT_SECTIONS: tuple[tuple[str, Callable[[PipelineResult], str | None]], ...] = (
    ("summary", summary_text),
    ("trust", trust_text),
)


def decision_log(result: PipelineResult) -> list[str]:
    """The lines a finished run adds to the log: the outcome, the model's adequacy, the
    candidate comparison (:func:`auvtui.report.decision_lines`) and the warnings (fin signs,
    physics, the evaluation cap) the report prints first."""
    from ...report import decision_lines

    adequacy = result.adequacy
    if (
        result.candidates is None
        and not result.identification.warnings
        and not (adequacy and adequacy.mismatch)
    ):
        return []  # nothing to say beyond the summary
    lines = [result.outcome.line()] if result.outcome is not None else []
    lines += [part for line in decision_lines(result) for part in line.splitlines() if part]
    said = set(lines)
    lines += [f"warning: {w}" for w in result.identification.warnings if w not in said]
    return lines


def cond_text(value: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "not excited"
    return f"cond {value:.3g}"


def settings_text(ident: IdentificationSettings, with_sensitivity: bool, monte_carlo: int = 0) -> str:
    c = "default" if ident.C is None else f"{ident.C:g}"
    eps = "default" if ident.epsilon is None else f"{ident.epsilon:g}"
    terms = "all terms" if ident.terms is None else f"{len(ident.terms)} terms"
    refine = "" if ident.refine == "none" else f"  refine {ident.refine}"
    mc = f" MC {monte_carlo}" if monte_carlo else ""
    return (
        f"solver {ident.solver}  deriv. {ident.derivatives}  C {c}  eps {eps}{refine}{mc}\n"
        f"DOFs {' '.join(ident.dofs)} ({terms})  sensitivity {'on' if with_sensitivity else 'off'}"
        "  (enter edits)"
    )


class IdentificationPane(Pane):
    pane_id = "identification"
    title = "3 Identification"
    help = (
        "how the coefficients are identified (solver, derivative method, C, epsilon, DOFs, "
        "terms, thresholds: {identification.settings} opens the settings form), what to fly next "
        "({identification.suggest}: candidates ranked by how much they would shrink the 95 % intervals, "
        "after a run with the output-error refinement), the run in progress "
        "(stage, elapsed time, per-equation status, log) and the summary of the latest run: how "
        "well it predicts, and how far to trust it ({identification.trust} shows the adequacy "
        "tests, the candidate models compared on held-out data and every warning)."
    )

    can_focus = True

    BINDINGS = [
        Binding(
            "enter,e",
            "settings",
            "Settings",
            id="identification.settings",
            key_display="enter",
            tooltip="edit the identification settings",
        ),
        Binding(
            "t",
            "trust",
            "Trust",
            id="identification.trust",
            tooltip="the adequacy tests, the candidate models and every warning of the shown run",
        ),
        Binding(
            "n",
            "suggest",
            "Next maneuver",
            id="identification.suggest",
            tooltip="suggest the maneuvers that would shrink the intervals most (after a refined run)",
        ),
    ]

    def compose(self) -> ComposeResult:
        yield Plain("", id="ident-settings", classes="pane-settings")
        yield ProgressBar(total=1.0, show_eta=False, id="run-progress")
        yield Plain("", id="run-stage", classes="pane-status")
        yield Plain("", id="dof-status", classes="pane-status")
        yield Plain("", id="run-summary", classes="run-summary")
        for name, _ in RESULT_SECTIONS[1:]:  # the summary is #run-summary (the status before a run)
            yield Plain("", id=f"result-{name}", classes="result-section")
        # wrapped, not cut at the pane's edge (at 80x24 a refinement's lines are longer)
        yield RichLog(id="run-log", wrap=True, markup=False, highlight=False, min_width=20)

    def on_mount(self) -> None:
        self.refresh_view()
        for line in self.ws.log_lines:
            self.write_log(line)

    def focus_main(self) -> None:
        self.focus()

    def refresh_view(self) -> None:
        ws = self.ws
        self.query_one("#ident-settings", Plain).update(
            settings_text(ws.session.identification, ws.with_sensitivity, ws.monte_carlo)
        )
        self.query_one("#run-progress", ProgressBar).update(progress=ws.run_fraction)
        self.query_one("#dof-status", Plain).update(self.dof_line())
        summary = ws.run_status
        if ws.result is not None:
            summary = summary_text(ws.result)
            if ws.stage in ("cancelled", "failed"):  # the previous run's results, kept
                summary = f"{ws.run_status}\n{summary}"
        self.query_one("#run-summary", Plain).update(summary)
        for name, text_of in RESULT_SECTIONS[1:]:
            section = self.query_one(f"#result-{name}", Plain)
            text = text_of(ws.result) if ws.result is not None else None
            section.display = bool(text)
            section.update(text or "")
        self.refresh_stage()

    def refresh_stage(self) -> None:
        ws = self.ws
        if ws.running:
            stage = stage_text(ws.stage, ws.session)
            text = f"{stage}: {ws.stage_elapsed():.0f} s (run {ws.run_elapsed():.0f} s)  c cancels"
            if not ws.simulator_ready and ws.stage in ("simulate", "starting"):
                text = "preparing the simulator (first run only)... " + text
        elif ws.result is not None and ws.runs:
            text = f"run {ws.runs[-1].number} took {ws.runs[-1].seconds:.1f} s (h: history, compare)"
        else:
            text = ""
        self.query_one("#run-stage", Plain).update(text)

    def dof_line(self) -> str:
        ws = self.ws
        dofs = ws.session.identification.dofs
        parts = []
        for dof in DOFS:
            if dof not in dofs:
                parts.append(f"{dof} off")
                continue
            state = ws.dof_state.get(dof, "pending")
            if state == "done" and ws.result is not None and dof in ws.result.identification.dofs:
                state = cond_text(ws.result.identification.dofs[dof].condition_number)
            parts.append(f"{dof} {state}")
        return "  ".join(parts)

    def write_log(self, line: str) -> None:
        self.query_one(RichLog).write(Text(printable(line)))

    def clear_log(self) -> None:
        self.query_one(RichLog).clear()

    def action_settings(self) -> None:
        self.auv.edit_identification_settings()

    def action_trust(self) -> None:
        self.auv.show_trust()

    def action_suggest(self) -> None:
        self.auv.suggest_maneuvers()
