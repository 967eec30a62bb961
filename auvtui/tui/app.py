"""The auvtui Textual application and its entry point :func:`run_tui`."""

from __future__ import annotations

import sys
import threading
from pathlib import Path
from typing import Any

from textual import work
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.widgets import Footer, Header, TabbedContent, TabPane

from ..errors import Cancelled, InputError, SimulationError
from ..maneuvers import maneuver_from_dict
from ..progress import ProgressEvent
from ..files import (available_vehicles, list_examples, load_session, load_session_vehicle,
                     save_session)
from ..session import Session, default_session
from .commands import ActionsProvider
from .dialogs import ChoiceDialog, ConfirmDialog, ManeuverDialog, NumberDialog, parse_number
from .messages import ReferenceReady, RunFinished, RunProgress
from .panes import PANES, IdentificationPane, ManeuversPane, ParametersPane, Pane, PlotsPane
from .themes import ANSI_DARK, ANSI_LIGHT, THEME_CYCLE, initial_theme

WIDE_MIN = (160, 48)
PANE_IDS = tuple(p.pane_id for p in PANES)


def _is_example(path: Path | None) -> bool:
    if path is None:
        return False
    try:
        from ..files import example_path
        return any(Path(example_path(n)).resolve() == path.resolve() for n in list_examples())
    except (InputError, OSError):
        return False


class AuvApp(App):
    """System identification of AUV hydrodynamics: parameters, maneuvers, runs, plots."""

    CSS_PATH = "app.tcss"
    TITLE = "auvtui"
    COMMANDS = App.COMMANDS | {ActionsProvider}

    _PANES_GROUP = Binding.Group("Panes", compact=True)
    BINDINGS = [
        Binding("1", "show_pane('parameters')", "Parameters", id="app.pane1", group=_PANES_GROUP),
        Binding("2", "show_pane('maneuvers')", "Maneuvers", id="app.pane2", group=_PANES_GROUP),
        Binding("3", "show_pane('identification')", "Identification", id="app.pane3",
                group=_PANES_GROUP),
        Binding("4", "show_pane('plots')", "Plots", id="app.pane4", group=_PANES_GROUP),
        Binding("r", "run", "Run", id="app.run"),
        Binding("c", "cancel_run", "Cancel", id="app.cancel"),
        Binding("o", "open", "Open", id="app.open"),
        Binding("w", "save", "Save", id="app.save"),
        Binding("W", "save_as", "Save as", id="app.save_as"),
        Binding("T", "cycle_theme", "Theme", id="app.theme", show=False),
        Binding("q", "quit", "Quit", id="app.quit"),
    ]

    def __init__(self, session: Session | None = None, path: str | Path | None = None) -> None:
        super().__init__()
        self.session: Session = session if session is not None else default_session()
        if path is None and self.session.source is not None:
            path = self.session.source
        self.path: Path | None = Path(path) if path is not None else None
        self.modified = False
        self._vehicle_cache: tuple[Any, Any] | None = None
        self.result = None
        self.reference_sims: list = []
        self.reference_error: str | None = None
        self._reference_token = 0
        self.run_fraction = 0.0
        self.run_status = "press r to run the identification"
        self.dof_state: dict[str, str] = {}
        self.log_lines: list[str] = []
        self.with_sensitivity = False
        self.cancel_event: threading.Event | None = None
        self._run_id = 0
        self.running = False
        self.wide = False
        self.register_theme(ANSI_DARK)
        self.register_theme(ANSI_LIGHT)
        self.theme = initial_theme()

    # ---- layout -------------------------------------------------------------------
    def compose(self) -> ComposeResult:
        yield Header()
        with TabbedContent(initial="parameters", id="tabs"):
            for cls in PANES:
                with TabPane(cls.title, id=cls.pane_id):
                    yield cls(id=f"{cls.pane_id}-pane")
        yield Footer(compact=True)

    def on_mount(self) -> None:
        self.update_title()
        self.apply_layout(self.size.width, self.size.height)
        self.pane(ParametersPane).focus_main()
        self.simulate_reference()

    def on_resize(self, event) -> None:
        self.apply_layout(event.size.width, event.size.height)

    def apply_layout(self, width: int, height: int) -> None:
        wide = width >= WIDE_MIN[0] and height >= WIDE_MIN[1]
        if wide == self.wide and self.is_mounted:
            pass
        self.wide = wide
        self.screen.set_class(wide, "-wide")
        tabs = self.query_one(TabbedContent)
        for tab_pane in tabs.query(TabPane):
            tab_pane.display = wide or tab_pane.id == tabs.active

    def pane(self, cls: type[Pane]) -> Any:
        return self.query_one(cls)

    def panes(self) -> list[Pane]:
        return list(self.query(Pane).results(Pane))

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
    @property
    def overrides(self) -> dict[str, float]:
        """The session's edited reference values (coefficient overrides)."""
        return dict(self.session.coefficient_overrides)

    @property
    def vehicle(self):
        """The reference vehicle with the edited reference values."""
        key = (self.session.vehicle_key, tuple(sorted(self.overrides.items())))
        if self._vehicle_cache is not None and self._vehicle_cache[0] == key:
            return self._vehicle_cache[1]
        vehicle = load_session_vehicle(self.session)
        self._vehicle_cache = (key, vehicle)
        return vehicle

    def update_title(self) -> None:
        # "(new session)": no file yet; " *": changed since opened or saved
        name = self.path.name if self.path is not None else "(new session)"
        self.title = f"auvtui - {name}{' *' if self.modified else ''}"
        self.sub_title = self.session.name

    def set_modified(self, value: bool) -> None:
        self.modified = value
        self.update_title()

    def refresh_panes(self) -> None:
        for pane in self.panes():
            pane.refresh_view()

    def change_session(self, session: Session, *, modified: bool = True,
                       keep_result: bool = False) -> None:
        """Adopt a changed session: the old result is out of date, panes redraw."""
        self.session = session
        self._vehicle_cache = None
        if not keep_result:
            self.result = None
            self.dof_state = {}
            self.run_fraction = 0.0
            self.run_status = "session changed: press r to run the identification"
            self.simulate_reference()
        self.set_modified(modified or self.modified)
        self.refresh_panes()

    def try_replace(self, **changes: Any) -> str | None:
        """Apply ``session.replace(**changes)`` after validating against the vehicle;
        returns an error text (and changes nothing) on failure."""
        try:
            new = self.session.replace(**changes)
            new.check_maneuvers(load_session_vehicle(new))
        except InputError as exc:
            return str(exc)
        self.change_session(new)
        return None

    # ---- parameters --------------------------------------------------------------
    def edit_coefficient(self, name: str) -> None:
        current = self.vehicle.coefficients.get(name, 0.0)

        def done(value: float | None) -> None:
            if value is None or value == current:
                return  # cancelled, or accepted as it was: no override
            self.set_reference(name, value)

        self.push_screen(NumberDialog(f"Reference value of {name} (prime)", current,
                                      help_text="a finite number; enter to accept, escape to cancel"),
                         done)

    def set_reference(self, name: str, value: float) -> None:
        """Edit one reference value. The vehicle file's own value removes the edit."""
        overrides = self.overrides
        try:
            base = load_session_vehicle(self.session.replace(coefficient_overrides={})).coefficients.get(name)
        except InputError:
            base = None
        if base is not None and float(value) == base:
            overrides.pop(name, None)
        else:
            overrides[name] = float(value)
        if overrides == self.overrides:
            return
        error = self.try_replace(coefficient_overrides=overrides)
        if error:
            self.notify(error, severity="error")

    def choose_vehicle(self) -> None:
        def check(ref: str) -> str | None:
            # the edited reference values belong to the old vehicle: another
            # vehicle starts from its own file's values
            try:
                same = self.session.replace(vehicle=ref).vehicle_key == self.session.vehicle_key
            except InputError as exc:
                return str(exc)
            cleared = 0 if same else len(self.overrides)
            changes: dict[str, Any] = {"vehicle": ref}
            if cleared:
                changes["coefficient_overrides"] = {}
            error = self.try_replace(**changes)
            if error is None and cleared:
                self.notify(f"{cleared} edited reference value{'s' if cleared > 1 else ''} "
                            "cleared (they were for the previous vehicle)")
            return error

        self.push_screen(ChoiceDialog("Vehicle: choose a bundled one or type a path",
                                      available_vehicles(), "path to a vehicle .yaml file",
                                      check, help_text=f"current: {self.session.vehicle}"))

    # ---- maneuvers -----------------------------------------------------------------
    def edit_maneuver(self, group: str, index: int | None) -> None:
        items = list(getattr(self.session, group))
        original = items[index] if index is not None else None

        def check(data: dict) -> str | None:
            try:
                m = maneuver_from_dict(data)
            except InputError as exc:
                return str(exc)
            except Exception as exc:  # noqa: BLE001 - shown in the dialog, never a traceback
                return f"{type(exc).__name__}: {exc}"
            new = list(items)
            if index is None:
                new.append(m)
            else:
                new[index] = m
            return self.try_replace(**{group: tuple(new)})

        title = f"{'Add' if index is None else 'Edit'} {group} maneuver"
        self.push_screen(ManeuverDialog(title, original, check))

    def delete_maneuver(self, group: str, index: int) -> None:
        items = list(getattr(self.session, group))
        label = items[index].label()
        if group == "training" and len(items) == 1:
            self.notify("a session needs at least one training maneuver: add another "
                        "before deleting this one", severity="warning")
            return

        def done(choice: str | None) -> None:
            if choice != "delete":
                return
            del items[index]
            error = self.try_replace(**{group: tuple(items)})
            if error:
                self.notify(error, severity="error")

        self.push_screen(ConfirmDialog(f"Delete {group} maneuver {label!r}?",
                                       [("delete", "Delete"), ("keep", "Keep")], focus="keep"),
                         done)

    def set_setting(self, name: str, text: str, label: str) -> str | None:
        """Apply a session number typed into a pane; returns the error text (the
        session unchanged) or None."""
        current = getattr(self.session, name)
        try:
            value = parse_number(text)
        except ValueError as exc:
            return f"{label}: {exc}"
        if current is not None and value == current:
            return None
        return self.try_replace(**{name: value})

    # ---- identification settings -------------------------------------------------------
    def set_identification(self, name: str, value: Any) -> str | None:
        """Change one identification setting; returns the error text (nothing
        changed) or None."""
        ident = self.session.identification
        if getattr(ident, name) == value:
            return None
        try:
            new = ident.replace(**{name: value})
        except InputError as exc:
            return str(exc)
        return self.try_replace(identification=new)

    def set_identification_number(self, name: str, text: str) -> str | None:
        """C or epsilon as typed (blank: the default); returns the error text or None."""
        if text.strip() == "":
            value = None
        else:
            try:
                value = parse_number(text)
            except ValueError as exc:
                return f"{name}: {exc}"
        return self.set_identification(name, value)

    # ---- runs ---------------------------------------------------------------------------
    def add_log(self, line: str) -> None:
        self.log_lines.append(line)
        try:
            self.pane(IdentificationPane).write_log(line)
        except Exception:  # noqa: BLE001 - not mounted yet
            pass

    def action_run(self) -> None:
        if self.running:
            self.notify("a run is already going: press c to cancel it", severity="warning")
            return
        self._run_id += 1
        self.cancel_event = threading.Event()
        self.running = True
        self.result = None
        self.run_fraction = 0.0
        self.dof_state = {d: "pending" for d in self.session.identification.dofs}
        self.run_status = "running..."
        self.log_lines = []
        self.pane(IdentificationPane).clear_log()
        self.add_log(f"run {self._run_id}: {self.session.identification.solver}, "
                 f"{self.session.identification.derivatives} derivatives")
        self.refresh_panes()
        self.identify_worker(self.session, self.cancel_event, self._run_id,
                             self.with_sensitivity)

    @work(thread=True, exclusive=True, exit_on_error=False, group="identify")
    def identify_worker(self, target, cancel: threading.Event, run_id: int,
                        with_sensitivity: bool) -> None:
        from ..pipeline import run_session

        def progress(event: ProgressEvent) -> None:
            self.post_message(RunProgress(event, run_id))

        try:
            result = run_session(target, progress=progress, cancel=cancel,
                                 with_sensitivity=with_sensitivity)
        except Cancelled:
            self.post_message(RunFinished(None, "cancelled", run_id))
        except (InputError, SimulationError) as exc:
            self.post_message(RunFinished(None, str(exc), run_id, error=True))
        except Exception as exc:  # noqa: BLE001 - reported, never a traceback
            self.post_message(RunFinished(None, f"{type(exc).__name__}: {exc}", run_id, error=True))
        else:
            self.post_message(RunFinished(result, "done", run_id))

    def on_run_progress(self, message: RunProgress) -> None:
        if message.run_id != self._run_id:
            return
        self.run_fraction = message.fraction
        event = message.event
        text = event.message
        if event.stage == "identify" and event.equation is not None:
            for d, state in self.dof_state.items():
                if state == "fitting":
                    self.dof_state[d] = "done"
            self.dof_state[event.equation] = "fitting"
        elif event.stage == "identify":  # equation None: every equation is done
            for d, state in self.dof_state.items():
                if state == "fitting":
                    self.dof_state[d] = "done"
        self.add_log(f"{100 * message.fraction:5.1f} % {text}")
        self.pane(IdentificationPane).refresh_view()

    def on_run_finished(self, message: RunFinished) -> None:
        if message.run_id != self._run_id:
            return
        self.running = False
        if message.result is not None:
            self.result = message.result
            self.run_fraction = 1.0
            self.dof_state = {d: "done" for d in self.result.identification.dofs}
            self.run_status = "done"
            self.add_log("done")
            self.notify("identification done")
        elif message.error:
            self.run_status = f"failed: {message.status}"
            self.stop_dof_states("failed")
            self.add_log(self.run_status)
            self.notify(message.status, severity="error")
        else:
            self.run_status = "cancelled"
            self.stop_dof_states("cancelled")
            self.add_log("cancelled")
            self.notify("run cancelled", severity="warning")
        self.refresh_panes()

    def stop_dof_states(self, how: str) -> None:
        """After a stopped run: the DOFs that finished stay done, the one being
        fitted is ``how`` (cancelled / failed), the rest were not run."""
        for dof, state in self.dof_state.items():
            if state == "fitting":
                self.dof_state[dof] = how
            elif state == "pending":
                self.dof_state[dof] = "not run"

    def action_cancel_run(self) -> None:
        if not self.running or self.cancel_event is None:
            self.notify("no run to cancel")
            return
        self.cancel_event.set()
        self.run_status = "cancelling..."
        self.pane(IdentificationPane).refresh_view()

    def simulate_reference(self) -> None:
        self._reference_token += 1
        self.reference_sims = []
        self.reference_error = None
        if not self.session.validation:
            return
        try:
            vehicle = self.vehicle
        except InputError as exc:
            self.reference_error = str(exc)
            return
        self.reference_worker(vehicle, self.session.validation, self.session.speed,
                              self.session.dt, self._reference_token)

    @work(thread=True, exclusive=True, exit_on_error=False, group="reference")
    def reference_worker(self, vehicle, maneuvers, speed: float, dt: float, token: int) -> None:
        from ..simulate import simulate

        sims, error = [], None
        try:
            for m in maneuvers:
                sims.append(simulate(vehicle, m, speed, dt))
        except (InputError, SimulationError) as exc:
            error = str(exc)
        except Exception as exc:  # noqa: BLE001
            error = f"{type(exc).__name__}: {exc}"
        self.post_message(ReferenceReady(sims, error, token))

    def on_reference_ready(self, message: ReferenceReady) -> None:
        if message.token != self._reference_token:
            return
        self.reference_sims = message.sims
        self.reference_error = message.error
        try:
            self.pane(PlotsPane).refresh_view()
        except Exception:  # noqa: BLE001 - shutting down
            pass

    # ---- sessions ---------------------------------------------------------------------
    def load(self, ref: str) -> str | None:
        try:
            session = load_session(ref)
        except InputError as exc:
            return str(exc)
        self.path = session.source
        self.cancel_running()
        for pane in self.panes():
            pane.reset_inputs()
        self.change_session(session, modified=False)
        self.set_modified(False)
        self.notify(f"opened {self.path}")
        return None

    def action_open(self) -> None:
        def open_now() -> None:
            self.push_screen(ChoiceDialog("Open a session: an example or a file path",
                                          list_examples(), "path to a session .yaml file",
                                          self.load))

        if self.modified:
            def done(choice: str | None) -> None:
                if choice == "discard":
                    open_now()
            self.push_screen(ConfirmDialog("Discard unsaved changes and open another session?",
                                           [("discard", "Discard"), ("cancel", "Cancel")],
                                           focus="cancel"), done)
        else:
            open_now()

    def save_to(self, path: Path) -> str | None:
        """Save; on failure return the one-line error and change nothing."""
        try:
            saved = save_session(self.session, path)
        except InputError as exc:
            return str(exc)
        except OSError as exc:
            return f"{path}: cannot write file: {exc.strerror or exc}"
        self.session = saved
        self.path = Path(path)
        self._vehicle_cache = None
        self.set_modified(False)
        self.notify(f"saved {path}")
        return None

    def action_save(self, then=None) -> None:
        if self.path is None or _is_example(self.path):
            self.action_save_as(then)
            return
        error = self.save_to(self.path)
        if error:
            self.notify(error, severity="error", timeout=10)
        elif then is not None:
            then()

    def action_save_as(self, then=None) -> None:
        def check(text: str) -> str | None:
            path = Path(text).expanduser()
            if path.is_dir():
                return f"{path}: is a folder: give a file name"
            if _is_example(path):
                return f"{path}: is a bundled example: choose another file"
            if path.exists():
                def confirm(choice: str | None) -> None:
                    if choice == "overwrite":
                        error = self.save_to(path)
                        if error:
                            self.notify(error, severity="error", timeout=10)
                        else:
                            self.pop_screen()  # the save-as dialog
                            if then is not None:
                                then()
                self.push_screen(ConfirmDialog(f"{path} exists. Overwrite it?",
                                               [("overwrite", "Overwrite"), ("cancel", "Cancel")],
                                               focus="cancel"),
                                 confirm)
                return "file exists"
            return self.save_to(path)

        def done(text: str | None) -> None:
            if text is not None and then is not None:
                then()

        start = str(self.path) if self.path is not None and not _is_example(self.path) else ""
        self.push_screen(ChoiceDialog("Save session as", [], "path of the new session file",
                                      check, value=start), done)

    # ---- themes, quitting -------------------------------------------------------------
    def action_cycle_theme(self) -> None:
        names = list(THEME_CYCLE)
        index = names.index(self.theme) if self.theme in names else -1
        self.theme = names[(index + 1) % len(names)]
        self.notify(f"theme {self.theme}")

    def cancel_running(self) -> None:
        if self.cancel_event is not None:
            self.cancel_event.set()
        self._run_id += 1
        self.running = False

    def exit_now(self) -> None:
        self.cancel_running()
        self.exit(0)

    async def action_quit(self) -> None:
        if not self.modified:
            self.exit_now()
            return

        def done(choice: str | None) -> None:
            if choice == "save":
                self.action_save(then=self.exit_now)
            elif choice == "discard":
                self.exit_now()

        self.push_screen(ConfirmDialog("The session has unsaved changes.",
                                       [("save", "Save"), ("discard", "Discard"),
                                        ("cancel", "Cancel")]), done)

    # ---- command palette ------------------------------------------------------------------
    def palette_commands(self) -> list[tuple[str, Any, str]]:
        def pane_action(cls, name):
            def run() -> None:
                self.action_show_pane(cls.pane_id)
                getattr(self.pane(cls), f"action_{name}")()
            return run

        def show(pane_id):
            return lambda: self.action_show_pane(pane_id)

        return [
            ("Show parameters", show("parameters"), "pane 1 (key 1)"),
            ("Show maneuvers", show("maneuvers"), "pane 2 (key 2)"),
            ("Show identification", show("identification"), "pane 3 (key 3)"),
            ("Show plots", show("plots"), "pane 4 (key 4)"),
            ("Edit reference value", pane_action(ParametersPane, "edit"),
             "edit the highlighted coefficient (e, Parameters)"),
            ("Choose vehicle", pane_action(ParametersPane, "vehicle"), "V, Parameters"),
            ("Add maneuver", pane_action(ManeuversPane, "add"), "a, Maneuvers"),
            ("Edit maneuver", pane_action(ManeuversPane, "edit"), "e / enter, Maneuvers"),
            ("Delete maneuver", pane_action(ManeuversPane, "delete"), "d, Maneuvers"),
            ("Toggle training / validation list", pane_action(ManeuversPane, "toggle"),
             "t, Maneuvers"),
            ("Run identification", self.action_run, "r"),
            ("Cancel run", self.action_cancel_run, "c"),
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
    return 0
