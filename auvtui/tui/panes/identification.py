"""Identification pane: settings (edited in a form), run / cancel, progress with the
elapsed time of the running stage, per-DOF status, summary, log."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import ProgressBar, RichLog, Static

from ...model.dynamics import DOFS
from .base import Pane

if TYPE_CHECKING:  # pragma: no cover
    from ...pipeline import PipelineResult
    from ...sessions.session import IdentificationSettings

STAGE_TEXT = {
    "simulate": "simulating the training maneuvers",
    "identify": "identifying",
    "refine": "output-error refinement",
    "validate": "validating both models",
    "sensitivity": "sensitivity analysis",
    "starting": "starting",
}


def summary_text(result: PipelineResult) -> str:
    """Counts of identifiable coefficients, the worst error among the identifiable ones, the
    outcome, the model's adequacy (and why the intervals come from a resampling), the chosen
    candidate, validation fit on psi and r (and in windows from the measured state)."""
    coefs = result.identification.coefficients
    fitted = [c for c in coefs.values() if c.identified is not None]
    ok = [c for c in coefs.values() if c.identifiable]
    errors = [(c.error_pct, c.name) for c in ok if c.error_pct is not None]
    text = f"identifiable {len(ok)}/{len(coefs)} (fitted {len(fitted)})"
    if errors:
        worst, name = max(errors)
        text += f"; worst error among identifiable {worst:.3g} % ({name})"
    if result.outcome is not None:
        text += "\n" + result.outcome.line()
    adequacy = result.adequacy
    if adequacy is not None and adequacy.verdict != "not tested":
        text += "\n" + adequacy.summary()
        if adequacy.reason:
            text += "\n" + adequacy.reason
    if result.candidates is not None:
        text += f"\nmodel: {result.candidates.chosen} (of {len(result.candidates.candidates)} candidates; the table in the log)"
    for v in result.validation:
        if v.identified is None:
            text += f"\n{v.maneuver}: {v.error or 'identified model failed'}"
        else:
            text += f"\n{v.maneuver}: fit psi {v.fit_pct['psi']:.2f} %, r {v.fit_pct['r']:.2f} %"
            win = v.fit_window_pct
            if "psi" in win and "r" in win:
                text += f" ({v.window_s:g} s windows: psi {win['psi']:.1f} %, r {win['r']:.1f} %)"
    if not result.validation:
        text += "\nno validation maneuvers"
    return text


def decision_log(result: PipelineResult) -> list[str]:
    """The lines a finished run adds to the log: the outcome, the model's adequacy, the
    candidate comparison (:func:`auvtui.report.decision_lines`) and the warnings (fin signs,
    physics, the evaluation cap) the report prints first."""
    from ...report import decision_lines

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
        "(stage, elapsed time, per-equation status, log) and the summary of the latest run."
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
            "n",
            "suggest",
            "Next maneuver",
            id="identification.suggest",
            tooltip="suggest the maneuvers that would shrink the intervals most (after a refined run)",
        ),
    ]

    def compose(self) -> ComposeResult:
        yield Static("", id="ident-settings", classes="pane-settings", markup=False)
        yield ProgressBar(total=1.0, show_eta=False, id="run-progress")
        yield Static("", id="run-stage", classes="pane-status", markup=False)
        yield Static("", id="dof-status", classes="pane-status", markup=False)
        yield Static("", id="run-summary", classes="run-summary", markup=False)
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
        self.query_one("#ident-settings", Static).update(
            settings_text(ws.session.identification, ws.with_sensitivity, ws.monte_carlo)
        )
        self.query_one("#run-progress", ProgressBar).update(progress=ws.run_fraction)
        self.query_one("#dof-status", Static).update(self.dof_line())
        summary = ws.run_status
        if ws.result is not None:
            summary = summary_text(ws.result)
            if ws.stage in ("cancelled", "failed"):  # the previous run's results, kept
                summary = f"{ws.run_status}\n{summary}"
        self.query_one("#run-summary", Static).update(summary)
        self.refresh_stage()

    def refresh_stage(self) -> None:
        ws = self.ws
        if ws.running:
            stage = STAGE_TEXT.get(ws.stage, ws.stage)
            text = f"{stage}: {ws.stage_elapsed():.0f} s (run {ws.run_elapsed():.0f} s)  c cancels"
            if not ws.simulator_ready and ws.stage in ("simulate", "starting"):
                text = "preparing the simulator (first run only)... " + text
        elif ws.result is not None and ws.runs:
            text = f"run {ws.runs[-1].number} took {ws.runs[-1].seconds:.1f} s (h: history, compare)"
        else:
            text = ""
        self.query_one("#run-stage", Static).update(text)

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
        self.query_one(RichLog).write(Text(line))

    def clear_log(self) -> None:
        self.query_one(RichLog).clear()

    def action_settings(self) -> None:
        self.auv.edit_identification_settings()

    def action_suggest(self) -> None:
        self.auv.suggest_maneuvers()
