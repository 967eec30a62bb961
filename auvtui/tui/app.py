"""The auvtui Textual application and its entry point :func:`run_tui`.

The editable state lives in a :class:`~auvtui.tui.state.workspace.Workspace` (no Textual);
the app owns the screens, the dialogs and the workers, and the panes draw the
workspace through its typed methods."""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from textual import events, work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.css.query import NoMatches
from textual.dom import DOMNode
from textual.message import Message
from textual.widgets import Header, TabbedContent, TabPane

from ..errors import Cancelled, InputError, SimulationError
from ..progress import ProgressEvent
from ..sessions.files import available_vehicles, list_examples, load_session
from ..sessions.session import Session, default_session
from ..sim.measurement import CHANNEL_VALUES_EXAMPLE
from ..text import printable, printable_line
from . import compat
from .commands import ActionsProvider
from .dialogs import (
    ChoiceDialog,
    ConfirmDialog,
    ManeuverDialog,
    NumberDialog,
    SettingsDialog,
    identification_settings,
    session_settings,
)
from .footer import KeyFooter
from .messages import ReferenceReady, RunFinished, RunProgress, RunRebuilt
from .panes import (
    PANES,
    IdentificationPane,
    ManeuversPane,
    Pane,
    ParametersPane,
    PlotsPane,
)
from .panes.identification import decision_log
from .screens import HelpScreen, HistoryScreen, TrustScreen, help_text
from .state.workspace import Workspace
from .themes import (
    ANSI_DARK,
    ANSI_LIGHT,
    NO_COLOR_THEME,
    THEME_CYCLE,
    initial_theme,
    no_color,
)
from .typeahead import RETRY_S, TypeAhead, screen_ready

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Callable, Sequence

    from ..model.maneuvers import Maneuver
    from ..model.vehicle import Vehicle
    from ..sessions.logentry import LogEntry
    from .state.archive import StoredRun

compat.apply()

WIDE_MIN = (160, 48)
PANE_IDS = tuple(p.pane_id for p in PANES)
AUTOSAVE_S = 2.0
LIBSVM_WARN_S = 30.0


PREPARING = "preparing the simulator (first run only)"


class SimulatorPreparing(Message):
    """The reference worker found no compiled simulator in the cache: it compiles now."""


def kernels_ready(maneuvers: Any) -> bool:
    """Whether the kernels the reference runs of ``maneuvers`` need are in numba's disk
    cache (simulated maneuvers: the simulator; logs: the replay). Imports numba: call
    it in a worker, never before the first paint."""
    from ..sessions.logentry import is_log
    from ..sim import jitcache, replay, simulate

    needed = {replay if is_log(m) else simulate for m in maneuvers}
    return all(jitcache.kernels_cached(str(module.__file__)) for module in needed)


def libsvm_estimate_s(n_samples: int) -> float:
    """Seconds a libsvm (SMO) fit of one equation of ``n_samples`` rows takes on a
    2-core machine, as it grows (about n^2): 2,000 samples take about 5 s per
    equation (docs/development.md: 25 s for the paper's procedure over 5 equations)."""
    return 5.0 * (n_samples / 2000.0) ** 2


class AuvApp(App):
    """System identification of AUV hydrodynamics: parameters, maneuvers, runs, plots."""

    CSS_PATH = "app.tcss"
    TITLE = "auvtui"
    COMMANDS = App.COMMANDS | {ActionsProvider}

    BINDINGS = [
        # tab / shift+tab as priority bindings: the screen's own (non-priority) ones run
        # only after the key has bubbled up from the focused input, so in a burst of keys
        # (typed fast, pasted by tmux, over SSH) the characters after a tab went into the
        # field the tab had left; a priority binding moves the focus before the next key
        Binding("tab", "app.focus_next", show=False, priority=True, id="app.focus_next"),
        Binding("shift+tab", "app.focus_previous", show=False, priority=True, id="app.focus_previous"),
        Binding("1", "show_pane('parameters')", "Parameters", id="app.pane1", show=False),
        Binding("2", "show_pane('maneuvers')", "Maneuvers", id="app.pane2", show=False),
        Binding("3", "show_pane('identification')", "Identification", id="app.pane3", show=False),
        Binding("4", "show_pane('plots')", "Plots", id="app.pane4", show=False),
        Binding("r", "run", "Run", id="app.run", tooltip="run the identification"),
        Binding("c", "cancel_run", "Cancel", id="app.cancel", tooltip="cancel the run"),
        Binding(
            "h", "history", "Runs", id="app.history", tooltip="run history: compare two runs side by side"
        ),
        Binding(
            "x",
            "export",
            "Export",
            id="app.export",
            tooltip="export report, results, model and CSVs to a folder",
        ),
        Binding("o", "open", "Open", id="app.open", show=False, tooltip="open a session"),
        Binding(
            "w", "save", "Save", id="app.save", show=False, tooltip="save (save as when there is no file yet)"
        ),
        Binding("W", "save_as", "Save as", id="app.save_as", show=False, tooltip="save as"),
        Binding(
            "T",
            "cycle_theme",
            "Theme",
            id="app.theme",
            show=False,
            tooltip="cycle theme: textual-dark, ansi-dark, ansi-light",
        ),
        Binding("question_mark,f1", "help", "Help", id="app.help", key_display="?", tooltip="this help"),
        Binding("escape", "hide_keys", "Close the keys panel", id="app.hide_keys", show=False, priority=True),
        Binding("q", "quit", "Quit", id="app.quit"),
    ]

    def __init__(
        self, session: Session | None = None, path: str | Path | None = None, *, offer_recovery: bool = True
    ) -> None:
        # NO_COLOR: native ANSI colours, so Textual's filter drops every colour and
        # keeps bold / reverse / underline (its monochrome filter turned the ansi
        # theme into black on black)
        super().__init__(ansi_color=True if no_color() else None)
        self.workspace = Workspace(session, path)
        self.workspace.is_open = lambda: self.is_running  # its files are left behind once closed
        self.offer_recovery = offer_recovery
        self.cancel_event: threading.Event | None = None
        self.wide = False
        self.plot_seconds: list[float] = []
        self.preparing_simulator = False
        self.design_cache: dict[str, Any] = {}  # the maneuver design of the latest run result
        self.release_armed = False
        self.typeahead = TypeAhead(self, self._deliver_key, self.top_ready)
        self.crash: BaseException | None = None
        self.crash_text = ""
        self.register_theme(ANSI_DARK)
        self.register_theme(ANSI_LIGHT)
        self.register_theme(NO_COLOR_THEME)
        self.theme = initial_theme()
        self.set_class(no_color(), "-no-color")

    # the few attributes tests and the palette read directly ------------------------------
    @property
    def ws(self) -> Workspace:
        return self.workspace

    @property
    def session(self) -> Session:
        return self.workspace.session

    @property
    def modified(self) -> bool:
        return self.workspace.modified

    @property
    def result(self) -> Any:
        return self.workspace.result

    @property
    def running(self) -> bool:
        return self.workspace.running

    @property
    def vehicle(self) -> Any:
        return self.workspace.vehicle

    @property
    def overrides(self) -> dict[str, float]:
        return self.workspace.overrides

    def notify(
        self,
        message: str,
        *,
        title: str = "",
        severity: Any = "information",
        timeout: float | None = None,
        markup: bool = False,
    ) -> None:
        """Textual's notification, shown as plain text: a message quotes file names, log
        columns and labels, which Textual would parse as markup (a column ``[/]`` raised,
        ``[draft]`` vanished) and whose escape sequences the terminal would obey."""
        super().notify(
            printable(message), title=printable_line(title), severity=severity, timeout=timeout, markup=False
        )

    # ---- layout -------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield Header()
        with TabbedContent(initial="parameters", id="tabs"):
            for cls in PANES:
                with TabPane(cls.title, id=cls.pane_id):
                    yield cls(id=f"{cls.pane_id}-pane")
        # the palette (ctrl+p) is in the help: at 80 columns the footer has room
        # for the pane's keys and r, h, x, ?, q only
        yield KeyFooter(show_command_palette=False)

    def on_mount(self) -> None:
        self.update_title()
        self.apply_layout(self.size.width, self.size.height)
        self.pane(ParametersPane).focus_main()
        self.set_interval(AUTOSAVE_S, self.autosave)
        self.set_interval(1.0, self.tick)
        # the first paint comes before the (maybe compiling) reference simulation
        self.call_after_refresh(self.simulate_reference)
        if self.offer_recovery:
            self.call_after_refresh(self.check_recovery)
        else:
            self.call_after_refresh(self.show_latest_run)

    def on_resize(self, event: events.Resize) -> None:
        self.apply_layout(event.size.width, event.size.height)

    def apply_layout(self, width: int, height: int) -> None:
        self.wide = width >= WIDE_MIN[0] and height >= WIDE_MIN[1]
        self.screen.set_class(self.wide, "-wide")
        tabs = self.query_one(TabbedContent)
        titles = {cls.pane_id: cls.title for cls in PANES}
        for tab_pane in tabs.query(TabPane):
            tab_pane.display = self.wide or tab_pane.id == tabs.active
            # the grid has no tabs: each pane's frame carries its title (key and name)
            tab_pane.border_title = titles.get(tab_pane.id or "", "") if self.wide else None

    def pane(self, cls: type[Pane]) -> Any:
        return self.query_one(cls)

    def panes(self) -> list[Pane]:
        return list(self.query(Pane).results(Pane))

    def current_pane(self) -> Pane:
        focused = self.screen.focused if self.screen is self.screen_stack[0] else None
        node: DOMNode | None = focused
        while node is not None:
            if isinstance(node, Pane):
                return node
            node = node.parent
        active = self.query_one(TabbedContent).active
        return next(p for p in self.panes() if p.pane_id == active)

    def action_show_pane(self, pane_id: str) -> None:
        tabs = self.query_one(TabbedContent)
        if not self.wide:
            tabs.active = pane_id
        cls = next(c for c in PANES if c.pane_id == pane_id)
        self.call_after_refresh(self.pane(cls).focus_main)

    def on_tabbed_content_tab_activated(self, event: TabbedContent.TabActivated) -> None:
        if self.wide:
            self.apply_layout(self.size.width, self.size.height)

    # ---- state ----------------------------------------------------------------------
    def update_title(self) -> None:
        if self.preparing_simulator:  # short enough for the header at 80 columns
            self.title = "auvtui" + (" *" if self.modified else "")
            self.sub_title = PREPARING
            return
        self.title = printable_line(self.workspace.title())
        self.sub_title = printable_line(self.session.name)

    def set_preparing(self, preparing: bool) -> None:
        """The app-wide state while numba compiles the simulator (a fresh install or
        an edited physics source): in the header, whatever pane is shown."""
        if preparing != self.preparing_simulator:
            self.preparing_simulator = preparing
            self.update_title()

    def refresh_panes(self) -> None:
        self.update_title()
        for pane in self.panes():
            pane.refresh_view()

    def session_changed(self) -> None:
        """After the workspace adopted a changed session: redraw, re-simulate."""
        self.simulate_reference()
        self.refresh_panes()

    def change_session(self, session: Session, *, modified: bool = True) -> None:
        self.workspace.adopt(session, modified=modified)
        self.session_changed()

    def apply(self, error: str | None) -> str | None:
        """The outcome of a workspace change: redraw when it went through."""
        if error is None:
            self.session_changed()
        return error

    # ---- parameters --------------------------------------------------------------
    def edit_coefficient(self, name: str) -> None:
        current = self.vehicle.coefficients.get(name, 0.0)

        def done(value: float | None) -> None:
            if value is None or value == current:
                return  # cancelled, or accepted as it was: no override
            self.set_reference(name, value)

        self.push_screen(
            NumberDialog(
                f"Reference value of {name} (prime)",
                current,
                help_text="a finite number; enter to accept, escape to cancel",
            ),
            done,
        )

    def edit_added_mass(self, name: str) -> None:
        current = float(self.vehicle.added_mass.get(name, 0.0))

        def done(value: float | None) -> None:
            if value is not None and value != current:
                self.set_reference(name, value)

        self.push_screen(NumberDialog(f"Added-mass value {name} (prime)", current), done)

    def set_reference(self, name: str, value: float) -> None:
        error = self.apply(self.workspace.set_reference(name, value))
        if error:
            self.notify(error, severity="error", timeout=10)

    def choose_vehicle(self) -> None:
        def check(ref: str) -> str | None:
            conflicts = self.workspace.vehicle_conflicts(ref)
            if conflicts:
                names = ", ".join(f"{g} {k + 1}" for g, k, _, _ in conflicts)

                def done(choice: str | None) -> None:
                    if choice == "clamp":
                        try:
                            lists = self.workspace.clamped_maneuvers(ref)
                        except InputError as exc:
                            self.notify(str(exc), severity="error", timeout=10)
                            return
                        error = self.workspace.try_replace(vehicle=ref, coefficient_overrides={}, **lists)
                        if error:
                            self.notify(error, severity="error", timeout=10)
                        else:
                            self.pop_screen()
                            self.session_changed()
                            self.notify(f"vehicle {ref}: maneuvers clamped to its limits ({names})")

                self.push_screen(
                    ConfirmDialog(
                        f"{len(conflicts)} maneuver(s) exceed the limits of {ref} ({names}): "
                        f"{conflicts[0][3]}. Clamp them to its limits?",
                        [("clamp", "Clamp"), ("cancel", "Cancel")],
                        focus="cancel",
                    ),
                    done,
                )
                return "maneuvers exceed the new vehicle's limits"
            error, cleared = self.workspace.set_vehicle(ref)
            if error is None:
                self.session_changed()
                if cleared:
                    self.notify(
                        f"{cleared} edited reference value{'s' if cleared > 1 else ''} "
                        "cleared (they were for the previous vehicle)"
                    )
            return error

        self.push_screen(
            ChoiceDialog(
                "Vehicle: pick a bundled one or type a path",
                available_vehicles(),
                "path to a vehicle .yaml file",
                check,
                help_text=f"current: {self.session.vehicle}",
            )
        )

    # ---- maneuvers -----------------------------------------------------------------
    def edit_maneuver(self, group: str, index: int | None) -> None:
        items = list(getattr(self.session, group))
        original = items[index] if index is not None else None

        def check(data: dict) -> str | None:
            return self.apply(self.workspace.save_maneuver(group, index, data))

        title = f"{'Add' if index is None else 'Edit'} {group} maneuver"
        if index is not None:
            title += f" {index + 1}"
        self.push_screen(ManeuverDialog(title, original, check))

    def delete_maneuver(self, group: str, index: int) -> None:
        items = list(getattr(self.session, group))
        label = items[index].label()
        if group == "training" and len(items) == 1:
            self.notify(
                "a session needs at least one training maneuver: add another before deleting this one",
                severity="warning",
            )
            return

        def done(choice: str | None) -> None:
            if choice != "delete":
                return
            error = self.apply(self.workspace.delete_maneuver(group, index))
            if error:
                self.notify(error, severity="error", timeout=10)

        self.push_screen(
            ConfirmDialog(
                f"Delete {group} maneuver {index + 1} {label!r}?",
                [("delete", "Delete"), ("keep", "Keep")],
                focus="keep",
            ),
            done,
        )

    def edit_session_settings(self) -> None:
        def check(values: dict[str, Any]) -> str | None:
            before = self.session
            error = self.workspace.apply_session_settings(values)
            if error is None and self.session is before:
                return None  # OK without an edit: nothing to redraw or simulate again
            return self.apply(error)

        self.push_screen(
            SettingsDialog(
                "Session settings",
                session_settings(self.session),
                check,
                help_text="enter or OK applies all; escape changes nothing\n"
                f"per channel (SI): channel value pairs, e.g. {CHANNEL_VALUES_EXAMPLE}",
            )
        )

    def edit_identification_settings(self) -> None:
        ws = self.workspace

        def check(values: dict[str, Any]) -> str | None:
            before = ws.session
            error = ws.apply_identification_settings(values)
            if error is None and ws.session is before:
                self.refresh_panes()  # a run option changed, the session did not
                return None
            return self.apply(error)

        self.push_screen(
            SettingsDialog(
                "Identification settings",
                identification_settings(ws.session.identification, ws.with_sensitivity, ws.monte_carlo),
                check,
                help_text="space ticks a DOF or term; enter or OK applies all; escape changes nothing",
            )
        )

    # ---- runs ---------------------------------------------------------------------------
    def add_log(self, line: str) -> None:
        self.workspace.log_lines.append(line)
        if self.shutting_down:
            return
        with contextlib.suppress(NoMatches):  # not mounted yet: the pane shows log_lines then
            self.pane(IdentificationPane).write_log(line)

    def training_samples(self) -> int:
        return int(sum(round(m.duration_s / self.session.dt) + 1 for m in self.session.training))

    def action_run(self) -> None:
        if self.running:
            self.notify("a run is already going: press c to cancel it", severity="warning")
            return
        problem = self.workspace.monte_carlo_problem()
        if problem:  # refused before anything runs (3 opens the form)
            self.notify(problem, title="not run", severity="error", timeout=20)
            return
        if self.session.identification.solver == "svr":
            n = self.training_samples()
            estimate = libsvm_estimate_s(n) * len(self.session.identification.dofs)
            if estimate > LIBSVM_WARN_S:

                def done(choice: str | None) -> None:
                    if choice == "run":
                        self.start_run()

                self.push_screen(
                    ConfirmDialog(
                        f"libsvm (svr) on {n:,} samples per equation will take about "
                        f"{estimate:.0f} s (it grows as n^2); svr-fast reaches the same optimum in "
                        "well under a second. Run anyway?",
                        [("run", "Run"), ("cancel", "Cancel")],
                        focus="cancel",
                    ),
                    done,
                )
                return
        self.start_run()

    def start_run(self) -> None:
        run_id = self.workspace.start_run()
        self.cancel_event = threading.Event()
        self.pane(IdentificationPane).clear_log()
        ident = self.session.identification
        # the history number (the run record's), not the worker token run_id
        self.add_log(f"run {self.workspace.run_number}: {ident.solver}, {ident.derivatives} derivatives")
        self.refresh_panes()
        self.identify_worker(
            self.session,
            self.cancel_event,
            run_id,
            self.workspace.with_sensitivity,
            self.workspace.monte_carlo,
        )

    @work(thread=True, exclusive=True, exit_on_error=False, group="identify")
    def identify_worker(
        self,
        target: Session,
        cancel: threading.Event,
        run_id: int,
        with_sensitivity: bool,
        monte_carlo: int = 0,
    ) -> None:
        from ..pipeline import run_session

        def progress(event: ProgressEvent) -> None:
            self.post_message(RunProgress(event, run_id))

        try:
            result = run_session(
                target,
                progress=progress,
                cancel=cancel,
                with_sensitivity=with_sensitivity,
                monte_carlo=monte_carlo,
            )
        except Cancelled:
            self.post_message(RunFinished(None, "cancelled", run_id))
        except (InputError, SimulationError) as exc:
            self.post_message(RunFinished(None, str(exc), run_id, error=True))
        except Exception as exc:  # noqa: BLE001 - reported, never a traceback
            self.post_message(RunFinished(None, f"{type(exc).__name__}: {exc}", run_id, error=True))
        else:
            from ..report import text_report

            try:  # the report.txt text is kept with the run: made here, not in the UI thread
                report = text_report(result)
            except Exception:  # noqa: BLE001 - made again on export, where an error shows
                report = None
            self.post_message(RunFinished(result, "done", run_id, report=report))

    def on_run_progress(self, message: RunProgress) -> None:
        if self.shutting_down:  # a worker's message after the panes were taken down
            return
        ws = self.workspace
        if message.run_id != ws.run_id or not ws.running:
            return
        ws.progress(message.fraction, message.stage, message.dof, message.text)
        self.add_log(f"{100 * message.fraction:5.1f} % {ws.run_elapsed():6.1f} s {message.text}")
        self.pane(IdentificationPane).refresh_view()
        if message.stage == "identify":
            self.pane(ParametersPane).refresh_head()

    def tick(self) -> None:
        """Once a second: the elapsed time of a running stage."""
        if self.workspace.running and not self.shutting_down:
            self.pane(IdentificationPane).refresh_stage()

    def on_run_finished(self, message: RunFinished) -> None:
        if self.shutting_down:  # a worker's message after the panes were taken down
            return
        ws = self.workspace
        if message.run_id != ws.run_id:
            return
        if message.result is not None:
            record = ws.finish_run(message.result, message.report)
            error = ws.save_history()  # may give the run the next free number (another auvtui)
            ws.shown_run = record.number
            for line in decision_log(message.result):
                self.add_log(line)
            self.add_log(f"done in {record.seconds:.1f} s (run {record.number} kept in the history: h)")
            self.notify(f"identification done: run {record.number}")
            if error:
                self.notify(error, severity="warning", timeout=20)
        elif message.error:
            ws.stop_run("failed", f"failed: {message.status}")
            self.add_log(ws.run_status)
            self.notify(message.status, title="run failed", severity="error", timeout=20)
        else:
            ws.stop_run("cancelled", "cancelled")
            self.add_log("cancelled")
            self.notify("run cancelled", severity="warning")
        self.refresh_panes()

    def action_cancel_run(self) -> None:
        if not self.running or self.cancel_event is None:
            self.notify("no run to cancel")
            return
        self.cancel_event.set()
        self.workspace.run_status = "cancelling..."
        self.pane(IdentificationPane).refresh_view()

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "hide_keys":
            try:
                return bool(self.screen.query("HelpPanel"))
            except Exception:  # noqa: BLE001 - no screen yet
                return False
        if action == "cancel_run":
            return self.running  # shown in the footer only while a run goes
        return True

    def action_hide_keys(self) -> None:
        self.action_hide_help_panel()

    # ---- reference simulations -----------------------------------------------------------
    def simulate_reference(self) -> None:
        ws = self.workspace
        ws.reference_token += 1
        ws.reference_sims = []
        ws.reference_error = None
        if not self.session.validation:
            self.refresh_plots()
            return
        try:
            vehicle = self.vehicle
        except InputError as exc:
            ws.reference_error = str(exc)
            self.refresh_plots()
            return
        self.refresh_plots()
        self.reference_worker(
            vehicle, self.session.validation, self.session.speed, self.session.dt, ws.reference_token
        )

    def refresh_plots(self) -> None:
        if self.shutting_down:
            return
        with contextlib.suppress(NoMatches):  # not mounted yet: the pane draws on mount
            self.pane(PlotsPane).refresh_view()

    @work(thread=True, exclusive=True, exit_on_error=False, group="reference")
    def reference_worker(
        self, vehicle: Vehicle, maneuvers: Sequence[Maneuver | LogEntry], speed: float, dt: float, token: int
    ) -> None:
        from .state.workspace import reference_runs

        if not kernels_ready(maneuvers):
            self.post_message(SimulatorPreparing())
        sims, error = reference_runs(vehicle, maneuvers, speed, dt, self.session.base_dir)
        self.post_message(ReferenceReady(sims, error, token))

    def on_simulator_preparing(self, message: SimulatorPreparing) -> None:
        if self.shutting_down:  # a worker's message after the panes were taken down
            return
        if not self.workspace.simulator_ready:
            self.set_preparing(True)

    def on_reference_ready(self, message: ReferenceReady) -> None:
        if self.shutting_down:  # a worker's message after the panes were taken down
            return
        ws = self.workspace
        if message.token != ws.reference_token:
            return
        ws.reference_sims = message.sims
        ws.reference_error = message.error
        ws.simulator_ready = True
        self.set_preparing(False)
        self.refresh_plots()

    # ---- history, export ----------------------------------------------------------------
    def action_history(self) -> None:
        if not self.workspace.runs:
            self.notify("no finished run yet: press r to run the identification")
            return
        self.push_screen(HistoryScreen(self.workspace.runs))

    def show_trust(self) -> None:
        """The adequacy tests, the candidate models and every warning of the shown run."""
        from .panes.identification import trust_detail

        if self.result is None:
            self.notify("no finished run yet: press r to run the identification")
            return
        shown = self.workspace.shown_run
        title = (f"Run {shown}" if shown is not None else "The run") + (
            ": how far to trust it (up/down scroll, escape closes)"
        )
        width = max(40, self.size.width - 4)
        self.push_screen(TrustScreen(title, trust_detail(self.result, width)))

    def suggest_maneuvers(self) -> None:
        """The suggestion overlay on the latest run (which must carry output-error intervals)."""
        res = self.result
        if res is None or res.identification.refinement is None:
            self.notify(
                "the suggestions need the output-error intervals: set identification refine to "
                "output-error (or auto with noisy data) and run (r)",
                severity="warning",
            )
            return
        from ..evaluate.design import DesignLimits
        from ..suggest import default_duration, design_for
        from .suggestions import SuggestScreen

        limits = DesignLimits(duration_s=default_duration(res.session))
        cache = self.design_cache

        def compute() -> Any:
            if cache.get("result") is not res:
                cache.clear()
                cache["design"], cache["result"] = design_for(res, limits), res
            return cache["design"]

        def add(m: Any) -> str | None:
            return self.apply(self.workspace.save_maneuver("training", None, m.to_dict()))

        self.push_screen(SuggestScreen(compute, add))

    def action_export(self) -> None:
        if self.result is None:
            self.notify("nothing to export yet: press r to run the identification first", severity="warning")
            return

        def write(folder: str, force: bool) -> str | None:
            files, error = self.workspace.export(folder, force=force)
            if error is None:  # the whole path: a relative one is taken from the working folder
                self.notify(
                    f"exported {len(files)} files to {Path(folder).expanduser().resolve()}", timeout=8
                )
            return error

        def check(text: str) -> str | None:
            folder = Path(text).expanduser()
            if folder.is_dir() and any(folder.iterdir()):

                def confirm(choice: str | None) -> None:
                    if choice == "replace":
                        error = write(text, True)
                        if error:
                            self.notify(error, severity="error", timeout=20)
                        else:
                            self.pop_screen()  # the folder dialog

                self.push_screen(
                    ConfirmDialog(
                        f"{folder} is not empty. Replace the auvtui files in it?",
                        [("replace", "Replace"), ("cancel", "Cancel")],
                        focus="cancel",
                    ),
                    confirm,
                )
                return "folder not empty"
            return write(text, False)

        start = ""
        if self.workspace.path is not None and not self.workspace.is_example:
            start = str(self.workspace.path.with_name(self.workspace.path.stem + "-results"))
        self.push_screen(
            ChoiceDialog(
                "Export the latest run: report.txt, results.yaml, "
                "identified-model.yaml, session.yaml and the CSVs",
                [],
                "folder (new or empty)",
                check,
                value=start,
                help_text=f"the same files as auvtui --batch --out DIR; a relative DIR is in {Path.cwd()}",
            )
        )

    def action_help(self) -> None:
        if isinstance(self.screen, HelpScreen):
            self.pop_screen()
            return
        if len(self.screen_stack) > 1:
            return
        pane = self.current_pane()
        self.push_screen(HelpScreen(help_text(self, pane)))

    # ---- sessions ---------------------------------------------------------------------
    def load(self, ref: str) -> str | None:
        if self.cancel_event is not None:
            self.cancel_event.set()
        old_recovery = self.workspace.recovery_file()
        old_state_runs = None if self.workspace.owns_file else self.workspace.history_file()
        error = self.workspace.load(ref)
        if error:
            return error
        from .state.recovery import remove_quietly
        from .state.workspace import remove_run_bundle

        remove_quietly(old_recovery)
        if old_state_runs is not None:  # saved, or the user chose to lose them
            remove_run_bundle(old_state_runs)
        for pane in self.panes():
            pane.reset_inputs()
        self.session_changed()
        self.notify(f"opened {self.workspace.path}")
        if self.workspace.history_error:
            self.notify(self.workspace.history_error, severity="warning", timeout=10)
        self.check_recovery()
        return None

    def action_open(self) -> None:
        def open_now() -> None:
            self.push_screen(
                ChoiceDialog(
                    "Open a session: an example or a file path",
                    list_examples(),
                    "path to a session .yaml file",
                    self.load,
                )
            )

        question = self.workspace.unsaved_question()
        if question is not None:

            def done(choice: str | None) -> None:
                if choice == "save":  # then open, once the save went through
                    self.action_save(then=open_now)
                elif choice == "discard":
                    open_now()

            self.push_screen(
                ConfirmDialog(
                    f"{question}: save before opening another?",
                    [("save", "Save"), ("discard", "Discard"), ("cancel", "Cancel")],
                    focus="cancel",
                ),
                done,
            )
        else:
            open_now()

    def save_to(self, path: Path) -> str | None:
        """Save; on failure return the one-line error and change nothing."""
        error = self.workspace.save_to(path)
        self.update_title()
        if error is None:
            self.notify(f"saved {path}")
        return error

    def action_save(self, then: Callable[[], object] | None = None) -> None:
        ws = self.workspace
        if ws.path is None or ws.is_example:
            self.action_save_as(then)
            return
        path = ws.path

        def save_now() -> None:
            error = self.save_to(path)
            if error:
                self.notify(error, severity="error", timeout=10)
            elif then is not None:
                then()

        changed = ws.changed_on_disk()
        if changed is None:
            save_now()
            return

        def done(choice: str | None) -> None:
            if choice == "overwrite":
                save_now()

        self.push_screen(
            ConfirmDialog(changed, [("overwrite", "Overwrite"), ("cancel", "Cancel")], focus="cancel"), done
        )

    def action_save_as(self, then: Callable[[], object] | None = None) -> None:
        def check(text: str) -> str | None:
            path, error = self.workspace.save_check(text)
            if error or path is None:
                return error
            question = self.workspace.overwrite_question(path)
            if question is not None:

                def confirm(choice: str | None) -> None:
                    if choice == "overwrite":
                        error = self.save_to(path)
                        if error:
                            self.notify(error, severity="error", timeout=10)
                        else:
                            self.pop_screen()  # the save-as dialog
                            if then is not None:
                                then()

                self.push_screen(
                    ConfirmDialog(
                        question,
                        [("overwrite", "Overwrite"), ("cancel", "Cancel")],
                        focus="cancel",
                    ),
                    confirm,
                )
                return "file exists"
            return self.save_to(path)

        def done(text: str | None) -> None:
            if text is not None and then is not None:
                then()

        ws = self.workspace
        start = str(ws.path) if ws.path is not None and not ws.is_example else ""
        self.push_screen(
            ChoiceDialog("Save session as", [], "path of the new session file", check, value=start), done
        )

    # ---- autosave and recovery ---------------------------------------------------------
    def autosave(self) -> None:
        """Every few seconds: unsaved edits go to the recovery file."""
        if self.workspace.recovery_dirty:
            error = self.workspace.write_recovery()
            if error:
                self.notify(error, severity="warning", timeout=10)

    def check_recovery(self) -> None:
        """Offer what an earlier auvtui left of this session (unsaved edits, runs of a
        session without a file), one offer at a time; a file that cannot be read is set
        aside with a notice, never a crash."""
        try:
            found = self.workspace.left_behind()
        except Exception as exc:  # noqa: BLE001 - a bad leftover never stops the app
            self.notify(
                f"earlier files of this session not checked: {type(exc).__name__}: {exc}", severity="warning"
            )
            return
        for notice in found.notices:
            self.notify(notice, severity="warning", timeout=20)
        if not found.offered:
            self.show_latest_run()
            return
        parts = []
        if found.recovery is not None:
            parts.append(f"unsaved edits (written {found.when}) in {found.recovery}")
        if found.runs_file is not None:
            n = len(found.runs)
            parts.append(f"{n} finished run{'s' if n != 1 else ''} in {found.runs_file}")
        question = (
            f"An earlier auvtui left {' and '.join(parts)} of {self.workspace.recovery_label()}. "
            "Restore them?"
        )

        def done(choice: str | None) -> None:
            if choice == "restore":
                error = self.workspace.restore_left(found)
                if error:
                    self.notify(error, severity="error", timeout=20)
                self.session_changed()
                what = []
                if found.recovery is not None:
                    what.append("unsaved edits restored (w saves them)")
                if found.runs_file is not None:
                    what.append(f"{len(found.runs)} runs restored (h lists them)")
                self.notify("; ".join(what))
            elif choice == "discard":
                self.workspace.discard_left(found)
            else:
                self.workspace.later_left(found)
            self.call_later(self.check_recovery)  # the next one left behind, if any

        self.push_screen(
            ConfirmDialog(
                question,
                [("restore", "Restore"), ("discard", "Discard"), ("later", "Not now")],
                focus="restore",
            ),
            done,
        )

    # ---- the latest run, shown again after a relaunch -----------------------------------
    def show_latest_run(self) -> None:
        """No result yet, and the history keeps one: show the newest (its series re-created
        in a worker)."""
        ws = self.workspace
        if ws.result is not None or ws.running:
            return
        number = ws.latest_kept()
        if number is not None:
            self.view_run(number, quiet=True)

    def view_run(self, number: int, quiet: bool = False) -> None:
        """Show run ``number`` of the history in the panes (and export it with x)."""
        ws = self.workspace
        if ws.running:
            self.notify("a run is going: cancel it (c) to view another", severity="warning")
            return
        if ws.show_live(number):
            self.refresh_panes()
            self.refresh_plots()
            return
        stored, error = ws.stored_run(number)
        if stored is None:
            if not quiet:
                self.notify(error or f"run {number} cannot be shown", severity="warning", timeout=10)
            return
        ws.run_status = f"re-creating the plots of run {number}..."
        self.refresh_panes()
        self.rebuild_worker(stored, number, ws.reference_token)

    @work(thread=True, exclusive=True, exit_on_error=False, group="rebuild")
    def rebuild_worker(self, stored: StoredRun, number: int, token: int) -> None:
        from .state.archive import rebuild

        try:
            rebuild(stored)
        except Exception as exc:  # noqa: BLE001 - shown, never a traceback
            text = (
                str(exc) if isinstance(exc, (InputError, SimulationError)) else f"{type(exc).__name__}: {exc}"
            )
            self.post_message(RunRebuilt(None, number, token, f"run {number} cannot be shown: {text}"))
            return
        self.post_message(RunRebuilt(stored, number, token, None))

    def on_run_rebuilt(self, message: RunRebuilt) -> None:
        if self.shutting_down:
            return
        ws = self.workspace
        if message.token != ws.reference_token or ws.running:
            return  # another session opened, or a run started meanwhile
        if message.stored is None:
            ws.run_status = message.error or "the run cannot be shown"
            self.notify(ws.run_status, severity="warning", timeout=10)
        else:
            ws.show_stored(message.number, message.stored)
            for note in message.stored.notes:
                self.notify(note, severity="warning", timeout=10)
        self.refresh_panes()
        self.refresh_plots()

    # ---- themes, quitting -------------------------------------------------------------
    def action_cycle_theme(self) -> None:
        names = list(THEME_CYCLE)
        index = names.index(self.theme) if self.theme in names else -1
        self.theme = names[(index + 1) % len(names)]
        self.notify(f"theme {self.theme}")

    def cancel_running(self) -> None:
        if self.cancel_event is not None:
            self.cancel_event.set()
        self.workspace.run_id += 1
        self.workspace.running = False

    def exit_now(self) -> None:
        """A clean quit: this process's recovery file and (a session without a file of the
        user's) its kept runs go; the user saved them or chose to lose them."""
        self.cancel_running()
        self.workspace.discard_recovery()
        self.workspace.discard_state_runs()
        self.exit(0)

    async def action_quit(self) -> None:
        question = self.workspace.unsaved_question()
        if question is None:
            self.exit_now()
            return

        def done(choice: str | None) -> None:
            if choice == "save":
                self.action_save(then=self.exit_now)
            elif choice == "discard":
                self.exit_now()

        self.push_screen(
            ConfirmDialog(
                f"{question}.",
                [("save", "Save"), ("discard", "Discard"), ("cancel", "Cancel")],
                focus="cancel",
            ),
            done,
        )

    @property
    def shutting_down(self) -> bool:
        """Quitting was decided, or Textual is taking the screens down."""
        return self.return_code is not None or not self.is_running

    # ---- type-ahead ----------------------------------------------------------------------
    async def on_event(self, event: events.Event) -> None:
        """A key typed while a dialog opens waits for it (in order): see :mod:`.typeahead`.
        Keys typed after quitting was decided go nowhere: the screens are being taken down,
        and a dialog opened then would mount into a dying app."""
        if isinstance(event, events.Key):
            if self.shutting_down:  # also a key bubbling back up from a widget
                return
            if not event.is_forwarded:
                if not self.typeahead.holds(event):
                    await self.typeahead.send(event)
                else:
                    await self.release_keys()
                return
        await super().on_event(event)

    async def _deliver_key(self, event: events.Key) -> None:
        if not self.shutting_down:
            await super().on_event(event)

    def top_ready(self) -> bool:
        """Whether the screen on top takes keys (none does once the screens are gone)."""
        if not self.screen_stack:
            return False
        return screen_ready(self.screen)

    async def release_keys(self) -> None:
        # quitting, or Textual taking the screens down (a retry timer can fire then): no
        # screen to take the keys
        if self.shutting_down or not self.screen_stack:
            self.typeahead.clear()
            return
        if await self.typeahead.release() and not self.release_armed:
            self.release_armed = True
            self.set_timer(RETRY_S, self.retry_release)

    async def retry_release(self) -> None:
        self.release_armed = False
        await self.release_keys()

    # ---- a bug that escapes ---------------------------------------------------------------
    def _handle_exception(self, error: Exception) -> None:
        """Textual's last stop for an unhandled exception (it then exits with code 1):
        keep the user's work and write the crash log first, while the state is whole."""
        if self.crash is None:
            from .crash import crash_message, keep_work, write_crash_log
            from .state.recovery import state_dir

            self.crash = error
            kept = keep_work(self.workspace)
            context = {
                "session": self.workspace.path or "(no file)",
                "screen": type(self.screen).__name__ if self.screen_stack else "-",
                "size": f"{self.size.width}x{self.size.height}",
            }
            log = write_crash_log(error, state_dir(), context)
            self.crash_text = crash_message(error, log, kept)
        super()._handle_exception(error)

    def _print_error_renderables(self) -> None:
        """After a crash the one line of :mod:`.crash` replaces Textual's screenful of
        traceback (the traceback is in the crash log; ``AUVTUI_DEBUG=1`` prints it)."""
        if self.crash is None:
            super()._print_error_renderables()
            return
        from .crash import print_crash

        self._exit_renderables.clear()
        print_crash(self.crash_text, self.crash)

    # ---- command palette ------------------------------------------------------------------
    def palette_commands(self) -> list[tuple[str, Any, str]]:
        def pane_action(cls: type[Pane], name: str) -> Callable[[], None]:
            def run() -> None:
                self.action_show_pane(cls.pane_id)
                getattr(self.pane(cls), f"action_{name}")()

            return run

        def show(pane_id: str) -> Callable[[], None]:
            return lambda: self.action_show_pane(pane_id)

        return [
            ("Show parameters", show("parameters"), "pane 1 (key 1)"),
            ("Show maneuvers", show("maneuvers"), "pane 2 (key 2)"),
            ("Show identification", show("identification"), "pane 3 (key 3)"),
            ("Show plots", show("plots"), "pane 4 (key 4)"),
            ("Help", self.action_help, "? or F1: the keys of the current pane"),
            (
                "Edit reference value",
                pane_action(ParametersPane, "edit"),
                "edit the highlighted coefficient (e, Parameters)",
            ),
            ("Choose vehicle", pane_action(ParametersPane, "vehicle"), "V, Parameters"),
            ("Add maneuver", pane_action(ManeuversPane, "add"), "a, Maneuvers"),
            ("Edit maneuver", pane_action(ManeuversPane, "edit"), "e / enter, Maneuvers"),
            ("Delete maneuver", pane_action(ManeuversPane, "delete"), "d, Maneuvers"),
            ("Toggle training / validation list", pane_action(ManeuversPane, "toggle"), "t, Maneuvers"),
            (
                "Session settings",
                self.edit_session_settings,
                "speed, dt, noise, name, description (S, Maneuvers)",
            ),
            (
                "Identification settings",
                self.edit_identification_settings,
                "solver, derivatives, C, epsilon, DOFs, terms, thresholds (enter, Identification)",
            ),
            ("Run identification", self.action_run, "r"),
            ("Cancel run", self.action_cancel_run, "c"),
            ("Run history and comparison", self.action_history, "h"),
            (
                "How far to trust the run",
                self.show_trust,
                "the adequacy tests, candidate models and warnings (t, Identification)",
            ),
            ("Export results", self.action_export, "x: the same files as --batch --out"),
            ("Next plot signal", pane_action(PlotsPane, "next_signal"), "s, Plots"),
            ("Next plot maneuver", pane_action(PlotsPane, "next_maneuver"), "m, Plots"),
            ("Open session", self.action_open, "o"),
            ("Save session", self.action_save, "w"),
            ("Save session as", self.action_save_as, "W"),
            ("Cycle theme", self.action_cycle_theme, "T: default, ansi-dark, ansi-light"),
            ("Quit", lambda: self.run_worker(self.action_quit()), "q"),
        ]


def run_tui(session_ref: str | None) -> int:
    """Start the TUI on ``session_ref`` (a path or example name; None = the default
    session). Prints a one-line error and returns 2 on a bad session."""
    try:
        session = load_session(session_ref) if session_ref else default_session()
    except InputError as exc:
        print(f"auvtui: error: {exc}", file=sys.stderr)
        return 2
    app = AuvApp(session)
    app.run()
    if app.crash is not None:
        from .crash import CRASH_EXIT

        return CRASH_EXIT
    return 0 if app.return_code in (None, 0) else app.return_code


__all__ = ["AuvApp", "os", "run_tui"]
