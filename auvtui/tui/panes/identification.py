"""Identification pane: solver settings, run / cancel, progress, per-DOF status, summary."""

from __future__ import annotations

import math

from textual.app import ComposeResult
from textual.containers import Horizontal
from textual.widgets import Checkbox, Input, Label, Log, ProgressBar, Select, Static

from ...dynamics import DOFS
from ...session import DERIVATIVE_METHODS, SOLVERS
from .base import Pane


def summary_text(result) -> str:
    """Counts of identifiable coefficients, the worst error, validation fit on psi and r."""
    coefs = result.identification.coefficients
    fitted = [c for c in coefs.values() if c.identified is not None]
    ok = [c for c in coefs.values() if c.identifiable]
    errors = [(c.error_pct, c.name) for c in ok if c.error_pct is not None]
    text = f"identifiable {len(ok)}/{len(coefs)} (fitted {len(fitted)})"
    if errors:
        worst, name = max(errors)
        text += f"; worst error {worst:.3g} % ({name})"
    for v in result.validation:
        if v.identified is None:
            text += f"\n{v.maneuver}: {v.error or 'identified model failed'}"
        else:
            text += (f"\n{v.maneuver}: fit psi {v.fit_pct['psi']:.2f} %, "
                     f"r {v.fit_pct['r']:.2f} %")
    if not result.validation:
        text += "\nno validation maneuvers"
    return text


def cond_text(value: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "not excited"
    return f"cond {value:.3g}"


class IdentificationPane(Pane):
    pane_id = "identification"
    title = "3 Identification"

    def compose(self) -> ComposeResult:
        ident = self.app.session.identification
        with Horizontal(classes="settings-row"):
            yield Label("solver", classes="setting-label")
            yield Select([(s, s) for s in SOLVERS], allow_blank=False, id="solver-select",
                         value=ident.solver,
                         compact=True, classes="setting-select")
            yield Label("deriv.", classes="setting-label")
            yield Select([(d, d) for d in DERIVATIVE_METHODS], allow_blank=False,
                         value=ident.derivatives, id="derivatives-select", compact=True, classes="setting-select")
        with Horizontal(classes="settings-row -above-error"):
            yield Label("C", classes="setting-label")
            yield Input(id="c-input", placeholder="default", compact=True, classes="setting-input")
            yield Label("epsilon", classes="setting-label")
            yield Input(id="epsilon-input", placeholder="default", compact=True,
                        classes="setting-input")
            yield Checkbox("sensitivity", id="sensitivity-check", compact=True)
        yield Static("", classes="setting-error", markup=False)
        yield ProgressBar(total=1.0, show_eta=False, id="run-progress")
        yield Static("", id="dof-status", classes="pane-status", markup=False)
        yield Static("", id="run-summary", classes="run-summary", markup=False)
        yield Log(id="run-log", highlight=False)

    def on_mount(self) -> None:
        self.refresh_view()
        log = self.query_one(Log)
        for line in self.app.log_lines:
            log.write_line(line)

    def focus_main(self) -> None:
        self.query_one("#solver-select", Select).focus()

    def refresh_view(self) -> None:
        app = self.app
        ident = app.session.identification
        with self.prevent(Select.Changed, Checkbox.Changed):
            self.query_one("#solver-select", Select).value = ident.solver
            self.query_one("#derivatives-select", Select).value = ident.derivatives
            self.query_one("#sensitivity-check", Checkbox).value = app.with_sensitivity
        for ident_id, value in (("#c-input", ident.C), ("#epsilon-input", ident.epsilon)):
            self.show_setting(self.query_one(ident_id, Input), "" if value is None else f"{value:g}")
        self.query_one("#run-progress", ProgressBar).update(progress=app.run_fraction)
        self.query_one("#dof-status", Static).update(self.dof_line())
        summary = app.run_status
        if app.result is not None:
            summary = summary_text(app.result)
        self.query_one("#run-summary", Static).update(summary)

    def dof_line(self) -> str:
        app = self.app
        dofs = app.session.identification.dofs
        parts = []
        for dof in DOFS:
            if dof not in dofs:
                parts.append(f"{dof} off")
                continue
            state = app.dof_state.get(dof, "pending")
            if state == "done" and app.result is not None and dof in app.result.identification.dofs:
                state = cond_text(app.result.identification.dofs[dof].condition_number)
            parts.append(f"{dof} {state}")
        return "  ".join(parts)

    def write_log(self, line: str) -> None:
        self.query_one(Log).write_line(line)

    def clear_log(self) -> None:
        self.query_one(Log).clear()

    def on_select_changed(self, event: Select.Changed) -> None:
        event.stop()
        if event.value is Select.BLANK:
            return
        name = {"solver-select": "solver", "derivatives-select": "derivatives"}.get(event.select.id or "")
        if name is not None:
            error = self.app.set_identification(name, str(event.value))
            if error:
                self.app.notify(error, severity="error")
                self.refresh_view()

    def on_checkbox_changed(self, event: Checkbox.Changed) -> None:
        event.stop()
        self.app.with_sensitivity = event.value

    def apply_input(self, widget: Input) -> None:
        name = {"c-input": "C", "epsilon-input": "epsilon"}.get(widget.id or "")
        if name is not None:
            self.mark_setting(widget, self.app.set_identification_number(name, widget.value))
