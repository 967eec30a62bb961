"""The TUI's editable state, without Textual: the session and its edits, the
modified flag, the reference simulations, the run in progress and the history of
finished runs (kept with the session in a ``<session>.runs.yaml`` file next to
it), and the recovery file that keeps unsaved edits across a dropped connection.

The panes read and change this state only through the typed methods below;
every change that can be refused returns the one-line error text (and changes
nothing) or None.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from ...errors import InputError
from ...model.maneuvers import Maneuver, maneuver_from_dict
from ...sessions.files import load_session, load_session_vehicle, save_session
from ...sessions.logentry import LogEntry
from ...sessions.session import Session, default_session, session_from_dict
from ...sim.measurement import MeasurementModel, Outliers
from ...storage import yamlfile
from ...units import knots
from .recovery import example_name, is_example_path, recovery_path, remove_quietly, same_path, state_dir
from .runs import RunRecord, clock, read_runs, runs_path, write_runs

MAX_MONTE_CARLO = 1000  # as --monte-carlo


def parse_number(text: str) -> float:
    """A finite real number from user text; ValueError with a one-line message otherwise."""
    stripped = text.strip()
    if not stripped:
        raise ValueError("enter a number")
    try:
        value = float(stripped)
    except ValueError:
        raise ValueError(f"{stripped!r} is not a number") from None
    if not math.isfinite(value):
        raise ValueError(f"{stripped!r} is not a finite number")
    return value


class Workspace:
    """The session being edited and everything the TUI shows about it."""

    def __init__(self, session: Session | None = None, path: str | Path | None = None) -> None:
        self.session: Session = session if session is not None else default_session()
        if path is None and self.session.source is not None:
            path = self.session.source
        self.path: Path | None = Path(path) if path is not None else None
        self.modified = False
        self._vehicle_cache: tuple[Any, Any] | None = None
        # the latest result and the run in progress
        self.result: Any = None
        self.kept_result: Any = None  # the last completed run's result while a new one goes
        self.running = False
        self.run_id = 0  # the token of the run in progress (a stale worker's messages are dropped)
        self.run_number = 0  # the history number of the run in progress (its RunRecord's)
        self.run_fraction = 0.0
        self.run_status = "press r to run the identification"
        self.dof_state: dict[str, str] = {}
        self.log_lines: list[str] = []
        self.with_sensitivity = False
        self.monte_carlo = 0  # noise seeds of a Monte Carlo spread (0: off), a run option
        self.stage = ""
        self.stage_started = 0.0
        self.run_started = 0.0
        # reference simulations of the validation maneuvers
        self.reference_sims: list = []
        self.reference_error: str | None = None
        self.reference_token = 0
        self.reference_started = 0.0
        self.simulator_ready = False
        # history
        self.runs: list[RunRecord] = []
        self.runs_kept = 0  # how many of ``runs`` (the first ones) are in the history file
        self.history_error: str | None = None
        self.recovery_dirty = False
        self._load_history()

    # ---- reading -------------------------------------------------------------------
    @property
    def overrides(self) -> dict[str, float]:
        """The session's edited reference values (coefficient overrides)."""
        return dict(self.session.coefficient_overrides)

    @property
    def vehicle(self) -> Any:
        """The reference vehicle with the edited reference values (InputError if it cannot load)."""
        key = (self.session.vehicle_key, tuple(sorted(self.overrides.items())))
        if self._vehicle_cache is not None and self._vehicle_cache[0] == key:
            return self._vehicle_cache[1]
        vehicle = load_session_vehicle(self.session)
        self._vehicle_cache = (key, vehicle)
        return vehicle

    def base_coefficient(self, name: str) -> float | None:
        """The vehicle file's own value of ``name`` (no edits)."""
        try:
            vehicle = load_session_vehicle(self.session.replace(coefficient_overrides={}))
        except InputError:
            return None
        value = vehicle.coefficients.get(name)
        return value if value is not None else vehicle.added_mass.get(name)

    def reference_value(self, name: str) -> float | None:
        """The reference value (edits included) of a coefficient or added-mass term."""
        vehicle = self.vehicle
        value = vehicle.coefficients.get(name)
        return value if value is not None else vehicle.added_mass.get(name)

    def title(self) -> str:
        name = self.path.name if self.path is not None else "(new session)"
        return f"auvtui - {name}{' *' if self.modified else ''}"

    @property
    def is_example(self) -> bool:
        return is_example_path(self.path)

    # ---- changing the session -------------------------------------------------------------
    def set_modified(self, value: bool) -> None:
        self.modified = value
        self.recovery_dirty = value

    def adopt(self, session: Session, *, modified: bool = True) -> None:
        """Take a changed session: the latest result is out of date."""
        self.session = session
        self._vehicle_cache = None
        self.result = None
        self.kept_result = None
        self.dof_state = {}
        self.run_fraction = 0.0
        self.run_status = "session changed: press r to run the identification"
        self.set_modified(modified or self.modified)

    def try_replace(self, **changes: Any) -> str | None:
        """``session.replace(**changes)`` checked against the vehicle; the error text
        (nothing changed) or None."""
        try:
            new = self.session.replace(**changes)
            new.check_maneuvers(load_session_vehicle(new))
        except InputError as exc:
            return str(exc)
        self.adopt(new)
        return None

    def set_reference(self, name: str, value: float) -> str | None:
        """Edit one reference value; the vehicle file's own value removes the edit."""
        overrides = self.overrides
        base = self.base_coefficient(name)
        if base is not None and float(value) == base:
            overrides.pop(name, None)
        else:
            overrides[name] = float(value)
        if overrides == self.overrides:
            return None
        return self.try_replace(coefficient_overrides=overrides)

    def set_vehicle(self, ref: str) -> tuple[str | None, int]:
        """Switch the vehicle; (error, number of reference edits cleared)."""
        try:
            same = self.session.replace(vehicle=ref).vehicle_key == self.session.vehicle_key
        except InputError as exc:
            return str(exc), 0
        cleared = 0 if same else len(self.overrides)
        changes: dict[str, Any] = {"vehicle": ref}
        if cleared:
            changes["coefficient_overrides"] = {}
        error = self.try_replace(**changes)
        return error, (cleared if error is None else 0)

    def vehicle_conflicts(self, ref: str) -> list[tuple[str, int, Maneuver, str]]:
        """Maneuvers that the vehicle ``ref`` refuses: (group, index, maneuver, error)."""
        try:
            vehicle = load_session_vehicle(self.session.replace(vehicle=ref, coefficient_overrides={}))
        except InputError:
            return []
        out = []
        for group in ("training", "validation"):
            for k, m in enumerate(getattr(self.session, group)):
                if isinstance(m, LogEntry):  # a log was flown already: no limits to check
                    continue
                try:
                    m.check_limits(vehicle)
                except InputError as exc:
                    out.append((group, k, m, str(exc)))
        return out

    def clamped_maneuvers(self, ref: str) -> dict[str, tuple[Maneuver | LogEntry, ...]]:
        """The training and validation lists with the surface angles of every
        maneuver the vehicle ``ref`` refuses clamped to its limits."""
        from dataclasses import fields as dc_fields
        from dataclasses import replace as dc_replace

        vehicle = load_session_vehicle(self.session.replace(vehicle=ref, coefficient_overrides={}))
        out: dict[str, tuple[Maneuver | LogEntry, ...]] = {}
        for group in ("training", "validation"):
            items: list[Maneuver | LogEntry] = []
            for m in getattr(self.session, group):
                if isinstance(m, LogEntry):
                    items.append(m)
                    continue
                try:
                    m.check_limits(vehicle)
                    items.append(m)
                    continue
                except InputError:
                    pass
                changes: dict[str, Any] = {}
                for f in dc_fields(m):
                    lim = _limit_deg(vehicle, m, f.name)
                    if lim is None:
                        continue
                    value = getattr(m, f.name)
                    if isinstance(value, (int, float)) and abs(value) > lim:
                        changes[f.name] = math.copysign(lim, value)
                    elif isinstance(value, tuple) and any(abs(x) > lim for x in value):
                        changes[f.name] = tuple(max(-lim, min(lim, x)) for x in value)
                switch = getattr(m, "switch_deg", None)
                if switch is not None and "amplitude_deg" in changes:
                    changes["switch_deg"] = min(switch, abs(changes["amplitude_deg"]))
                items.append(dc_replace(m, **changes) if changes else m)
            out[group] = tuple(items)
        return out

    def set_number(self, name: str, text: str, label: str) -> str | None:
        """A session number typed into a pane (speed_kn, dt, seed)."""
        current = getattr(self.session, name)
        try:
            value = parse_number(text)
        except ValueError as exc:
            return f"{label}: {exc}"
        if name == "seed":
            if not value.is_integer():
                return f"{label}: {text.strip()!r} is not a whole number"
            value = int(value)
        if current is not None and value == current:
            return None
        return self.try_replace(**{name: value})

    def set_text(self, name: str, text: str) -> str | None:
        """Session name or description."""
        if getattr(self.session, name) == text:
            return None
        return self.try_replace(**{name: text})

    def set_identification(self, name: str, value: Any) -> str | None:
        ident = self.session.identification
        if getattr(ident, name) == value:
            return None
        try:
            new = ident.replace(**{name: value})
        except InputError as exc:
            return str(exc)
        return self.try_replace(identification=new)

    def set_identification_number(
        self, name: str, text: str, *, blank_default: bool = True, integer: bool = False
    ) -> str | None:
        """C, epsilon (blank: the default), thresholds as typed."""
        if text.strip() == "" and blank_default:
            value: Any = None
        else:
            try:
                value = parse_number(text)
            except ValueError as exc:
                return f"{name}: {exc}"
            if integer:
                if not value.is_integer():
                    return f"{name}: {text.strip()!r} is not a whole number"
                value = int(value)
        return self.set_identification(name, value)

    def measurement_from(self, values: Mapping[str, Any]) -> MeasurementModel:
        """The measurement model of the session form's values (InputError naming the
        ``measurement.*`` field, checked as the session file's ``measurement:`` block). A
        key the values do not hold is kept as it is; no latency (blank, 0) keeps the
        session's way of writing none (``0`` or ``{}``)."""
        m = self.session.measurement
        fraction = values.get("outlier_fraction")
        outliers = None
        if fraction is not None:
            size = values.get("outlier_size")
            outliers = Outliers.from_value(
                {
                    "fraction": fraction,
                    "size": 10.0 if size is None else size,
                    "channels": list(values.get("outlier_channels", ())),
                }
            )
        elif values.get("outlier_size") is not None:
            raise InputError(
                "an outlier size without a fraction",
                field="measurement.outliers.fraction",
                allowed="a fraction of the samples 0..0.5 (blank both: no outliers)",
            )
        noise = {
            k[len("noise-") :]: float(v)
            for k, v in values.items()
            if k.startswith("noise-") and v is not None
        }
        changes: dict[str, Any] = {
            "preset": values.get("preset", m.preset),
            "rate_hz": values.get("rate_hz", m.rate_hz),
            "noise": noise,
            "outliers": outliers,
        }
        for key in ("bias", "drift", "quantization"):
            if key in values:
                changes[key] = dict(values[key] or {})
        if "latency_s" in values:
            latency = values["latency_s"]
            none = not latency and not m.latency_s  # none either way: keep 0 or {} as written
            changes["latency_s"] = m.latency_s if none else latency
        return dataclasses.replace(m, **changes)

    def apply_session_settings(self, values: Mapping[str, Any]) -> str | None:
        """The session form (see ``tui.dialogs.session_settings``): speed in knots, dt,
        seed, name, description and the measurement model. The error text (naming the
        field; nothing changed) or None."""
        s = self.session
        changes: dict[str, Any] = {}
        for key in ("dt", "seed", "name", "description"):
            if key in values and values[key] != getattr(s, key):
                changes[key] = values[key]
        shown_kn = s.speed_kn if s.speed_kn is not None else knots(s.speed)
        if "speed_kn" in values and values["speed_kn"] != shown_kn:
            changes["speed_kn"] = values["speed_kn"]
        try:
            measurement = self.measurement_from(values)
        except InputError as exc:
            return str(exc)
        if measurement != s.measurement:
            changes["measurement"] = measurement
        if not changes:
            return None
        return self.try_replace(**changes)

    def apply_identification_settings(self, values: Mapping[str, Any]) -> str | None:
        """The identification form: the ``identification:`` fields plus the run options
        ``sensitivity`` and ``monte_carlo`` (kept here, not in the session). The error
        text (naming the field; nothing changed) or None."""
        values = dict(values)
        with_sensitivity = bool(values.pop("sensitivity", self.with_sensitivity))
        monte_carlo = int(values.pop("monte_carlo", self.monte_carlo) or 0)
        ident = self.session.identification
        dofs = tuple(values.get("dofs", ident.dofs))
        if not dofs:
            return "DOFs: pick at least one equation"
        if "terms" in values:
            from ...model.dynamics import TERMS

            terms = tuple(t for t in values["terms"] if any(t.startswith(d + "_") for d in dofs))
            every = tuple(t.name for t in TERMS if t.dof in dofs)
            values["terms"] = None if terms == every else terms
        try:
            new = ident.replace(**values)
        except InputError as exc:
            return str(exc)
        except TypeError as exc:  # an unknown field: a programming error, shown not raised
            return str(exc)
        if monte_carlo and not 2 <= monte_carlo <= MAX_MONTE_CARLO:
            return (
                f"Monte Carlo N: {monte_carlo} seeds (allowed: 0 (off) or 2..{MAX_MONTE_CARLO} noise seeds)"
            )
        problem = self.monte_carlo_problem(monte_carlo, new.refine)
        if problem:
            return problem
        if new != ident:
            error = self.try_replace(identification=new)
            if error:
                return error
        self.with_sensitivity = with_sensitivity
        self.monte_carlo = monte_carlo
        return None

    def monte_carlo_problem(self, monte_carlo: int | None = None, refine: str | None = None) -> str | None:
        """Why Monte Carlo N cannot run with ``refine`` on this session's training data
        (the spread is that of the output-error refinement), or None."""
        monte_carlo = self.monte_carlo if monte_carlo is None else monte_carlo
        refine = self.session.identification.refine if refine is None else refine
        session = self.session.replace(identification=self.session.identification.replace(refine=refine))
        if not monte_carlo or session.refines_training:
            return None
        why = "refine is none" if refine == "none" else "refine auto does not refine noise-free training data"
        return (
            f"Monte Carlo N needs refined training data ({why}): set refine to output-error, "
            "add measurement noise (Session settings) or set Monte Carlo N to 0"
        )

    def save_maneuver(self, group: str, index: int | None, data: Mapping[str, Any]) -> str | None:
        """Add (index None) or replace a maneuver from the dialog's dict."""
        try:
            m = maneuver_from_dict(dict(data))
        except InputError as exc:
            return str(exc)
        except Exception as exc:  # noqa: BLE001 - shown in the dialog, never a traceback
            return f"{type(exc).__name__}: {exc}"
        items = list(getattr(self.session, group))
        if index is None:
            items.append(m)
        else:
            items[index] = m
        return self.try_replace(**{group: tuple(items)})

    def reader_vehicle(self) -> Any:
        """The vehicle a log is read against (None when it cannot load)."""
        try:
            return self.vehicle
        except InputError:
            return None

    def save_log_entry(
        self, group: str, index: int | None, data: Mapping[str, Any], role: str | None = None
    ) -> str | None:
        """Add (index None) or replace a ``log`` entry from the log dialog's mapping, in the
        list ``role`` (default ``group``; an edited entry moves there): :func:`read_log_entry`
        then :meth:`put_log_entry`. A file the reader refuses gives its one-line error and
        nothing is added."""
        entry, error = read_log_entry(data, self.session.base_dir, self.reader_vehicle())
        if error is not None or entry is None:
            return error
        return self.put_log_entry(group, index, entry, role)

    def put_log_entry(
        self, group: str, index: int | None, entry: LogEntry, role: str | None = None
    ) -> str | None:
        """Put a log entry (read already) into the list ``role``: appended, or replacing
        entry ``index`` of ``group`` (moved when ``role`` is the other list)."""
        role = role or group
        if role not in ("training", "validation"):
            return f"list: {role!r} (allowed: training, validation)"
        lists = {g: list(getattr(self.session, g)) for g in ("training", "validation")}
        if index is not None:
            if role == group:
                lists[group][index] = entry
            else:
                if group == "training" and len(lists[group]) == 1:
                    return "list: a session needs at least one training entry (add another first)"
                del lists[group][index]
                lists[role].append(entry)
        else:
            lists[role].append(entry)
        changes = {g: tuple(v) for g, v in lists.items() if tuple(v) != getattr(self.session, g)}
        if not changes:
            return None
        return self.try_replace(**changes)

    def delete_maneuver(self, group: str, index: int) -> str | None:
        items = list(getattr(self.session, group))
        if group == "training" and len(items) == 1:
            return "a session needs at least one training maneuver: add another before deleting this one"
        del items[index]
        return self.try_replace(**{group: tuple(items)})

    # ---- runs ---------------------------------------------------------------------
    def next_run_number(self) -> int:
        """The number the next finished run gets in the history."""
        return max((r.number for r in self.runs), default=0) + 1

    def start_run(self) -> int:
        """A run starts: its token (``run_id``) is returned, its number is ``run_number``."""
        self.run_id += 1
        self.run_number = self.next_run_number()
        self.running = True
        if self.result is not None:
            self.kept_result = self.result
        self.result = None
        self.run_fraction = 0.0
        self.dof_state = {d: "pending" for d in self.session.identification.dofs}
        self.run_status = "running..."
        self.log_lines = []
        self.stage = "starting"
        self.run_started = self.stage_started = clock()
        self.run_monte_carlo = self.monte_carlo
        return self.run_id

    def progress(self, fraction: float, stage: str, dof: str | None, text: str) -> None:
        """A progress event of the current run: ``stage`` simulate / identify /
        validate / sensitivity / done, ``dof`` the equation being fitted. The bar never
        goes back (a refinement that restarts its fit reports lower fractions again)."""
        self.run_fraction = max(self.run_fraction, fraction)
        if stage != self.stage:
            self.stage = stage
            self.stage_started = clock()
        if stage == "identify" and dof is not None:
            for d, state in self.dof_state.items():
                if state == "fitting" and d != dof:
                    self.dof_state[d] = "done"
            if dof in self.dof_state:
                self.dof_state[dof] = "fitting"
        else:  # another stage, or the identification's end (no equation): all fitted
            for d, state in self.dof_state.items():
                if state == "fitting":
                    self.dof_state[d] = "done"

    def stage_elapsed(self, now: float | None = None) -> float:
        return (now if now is not None else clock()) - self.stage_started

    def run_elapsed(self, now: float | None = None) -> float:
        return (now if now is not None else clock()) - self.run_started

    def finish_run(self, result: Any) -> RunRecord:
        """The run ended with ``result``: it becomes the latest and joins the history."""
        self.running = False
        self.result = result
        self.kept_result = None
        self.run_fraction = 1.0
        self.dof_state = {d: "done" for d in result.identification.dofs}
        self.run_status = "done"
        self.stage = "done"
        record = RunRecord.from_result(self.run_number, self.session, result, self.run_elapsed())
        if getattr(self, "run_monte_carlo", 0):
            record.settings["monte_carlo"] = self.run_monte_carlo
        self.runs.append(record)
        return record

    def stop_run(self, how: str, status: str) -> None:
        """After a stopped run: the DOFs that finished stay done, the one being
        fitted is ``how`` (cancelled / failed), the rest were not run."""
        self.running = False
        self.run_status = status
        self.stage = how
        if self.kept_result is not None:  # the last completed run stays shown (and exportable)
            self.result, self.kept_result = self.kept_result, None
            number = self.runs[-1].number if self.runs else None
            self.run_status += f"; the results of run {number} are kept" if number else "; results kept"
        for dof, state in self.dof_state.items():
            if state == "fitting":
                self.dof_state[dof] = how
            elif state == "pending":
                self.dof_state[dof] = "not run"

    def save_history(self) -> str | None:
        """After a run: the run history written next to the session file (atomic), so a
        run is never lost on quit; the error text or None. Nothing is written for a
        session without a file of the user's, nor over a history that could not be read."""
        if self.path is None or self.is_example or not self.path.is_file() or not self.runs:
            return None
        target = runs_path(self.path)
        if self.history_error:
            return f"{target}: not written, it could not be read ({self.history_error})"
        try:
            write_runs(target, self.runs)
        except OSError as exc:
            return f"{target}: run history not written: {exc.strerror or exc}"
        self.runs_kept = len(self.runs)
        return None

    @property
    def unsaved_runs(self) -> int:
        """Finished runs that are in no history file (a bundled example's, a new
        session's, or ones whose history could not be written): lost on quit or open."""
        return len(self.runs) - self.runs_kept

    def unsaved_question(self) -> str | None:
        """What quitting or opening another session would lose, as the start of the
        question asked first (no full stop), or None when nothing would be lost."""
        n = self.unsaved_runs
        runs = (
            f"{n} run{'s' if n != 1 else ''} of this session {'are' if n != 1 else 'is'} in no history file"
        )
        if self.modified and n:
            return f"The session has unsaved changes, and {runs} (lost unless saved)"
        if self.modified:
            return "The session has unsaved changes"
        if n:
            return f"{runs} and would be lost"
        return None

    def run_by_number(self, number: int) -> RunRecord | None:
        return next((r for r in self.runs if r.number == number), None)

    # ---- files ------------------------------------------------------------------------
    def _load_history(self) -> None:
        self.runs = []
        self.runs_kept = 0
        self.history_error = None
        if self.path is None or self.is_example:
            return
        try:
            self.runs = read_runs(runs_path(self.path))
        except InputError as exc:
            self.history_error = str(exc)
        self.runs_kept = len(self.runs)

    def load(self, ref: str) -> str | None:
        """Open another session (path or example name)."""
        try:
            session = load_session(ref)
        except InputError as exc:
            return str(exc)
        self.path = session.source
        self.running = False
        self.run_id += 1
        self.reference_token += 1
        self.adopt(session, modified=False)
        self.set_modified(False)
        self.run_status = "press r to run the identification"
        self._load_history()
        return None

    def save_to(self, path: Path) -> str | None:
        """Save the session and its run history next to it; on failure the
        one-line error and nothing changed. Saved as another file, the session's runs
        replace that file's run history (none: an old history there is removed, so
        it never passes for this session's); :meth:`overwrite_question` names them
        first. A history file of this session that could not be read is never written over."""
        path = Path(path).expanduser()
        same = self.is_own_file(path)
        try:
            saved = save_session(self.session, path)
        except InputError as exc:
            return str(exc)
        except OSError as exc:
            return f"{path}: cannot write file: {exc.strerror or exc}"
        old_recovery = self.recovery_file()
        self.session = saved
        self.path = path
        self._vehicle_cache = None
        self.set_modified(False)
        target = runs_path(path)
        if same and self.history_error:
            if self.runs_kept < len(self.runs):
                return f"{target}: session saved, run history not written: it could not be read ({self.history_error})"
        else:
            try:
                if self.runs:
                    write_runs(target, self.runs)
                elif not same and target.exists():
                    target.unlink()
            except OSError as exc:
                self.runs_kept = 0
                return f"{target}: session saved, run history not written: {exc.strerror or exc}"
            self.runs_kept = len(self.runs)
            self.history_error = None
        for stale in {old_recovery, recovery_path(path)}:
            remove_quietly(stale)
        return None

    def is_own_file(self, path: Path) -> bool:
        """Whether ``path`` is the session's own file (its runs are that file's history)."""
        return self.path is not None and same_path(str(path), self.path)

    def overwrite_question(self, path: Path) -> str | None:
        """The confirmation a save-as to ``path`` needs first (it names the run history
        it replaces), or None: nothing there."""
        path = Path(path).expanduser()
        history = runs_path(path)
        same = self.is_own_file(path)
        if same or not history.exists():
            return f"{path} exists. Overwrite it?" if path.exists() else None
        try:
            n = len(read_runs(history))
            lost = f"its {n} runs are lost" if n != 1 else "its 1 run is lost"
        except InputError:
            lost = "it could not be read, and is lost"
        m = len(self.runs)
        instead = (
            f"this session's {m} run{'s' if m != 1 else ''} {'take' if m != 1 else 'takes'} its place"
            if m
            else "this session has no runs: it is removed"
        )
        head = (
            f"{path} exists. Overwrite it?"
            if path.exists()
            else f"{path} is new, but a run history is there."
        )
        return f"{head} Its run history {history.name} is replaced too: {lost} ({instead})."

    def save_check(self, text: str) -> tuple[Path | None, str | None]:
        """Where a save-as of ``text`` goes, or why not."""
        path = Path(text).expanduser()
        if path.is_dir():
            return None, f"{path}: is a folder: give a file name"
        if is_example_path(path):
            return None, f"{path}: is a bundled example: choose another file"
        return path, None

    # ---- recovery ------------------------------------------------------------------------
    def recovery_file(self) -> Path:
        example = example_name(self.path)
        return recovery_path(None if example else self.path, example)

    def recovery_label(self) -> str:
        """The session a recovery file belongs to, as the offer names it."""
        example = example_name(self.path)
        if example is not None:
            return f"the bundled example {example}"
        if self.path is None:
            return f"the new session {self.session.name}" if self.session.name else "the new session"
        return str(self.path)

    def write_recovery(self) -> str | None:
        """Write the unsaved session to the recovery file (atomic); error text or None."""
        from ...storage.fileio import atomic_write_text

        self.recovery_dirty = False
        target = self.recovery_file()
        if not self.modified:
            remove_quietly(target)
            return None
        data = {
            "recovery_of": str(self.path) if self.path is not None else None,
            "written": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "session": self.session.to_dict(),
        }
        try:
            if target.parent == state_dir():
                target.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(
                target,
                "# auvtui recovery file: unsaved edits (removed on a clean "
                "quit)\n" + yamlfile.dump(data, sort_keys=False, width=100),
            )
        except OSError as exc:
            return f"{target}: cannot write the recovery file: {exc.strerror or exc}"
        return None

    def pending_recovery(self) -> tuple[Path, str] | None:
        """A recovery file left by an earlier process: (file, when it was written)."""
        target = self.recovery_file()
        if not target.is_file():
            return None
        try:
            data = yaml.safe_load(target.read_text(encoding="utf-8"))
            when = str(data.get("written", "?"))
            owner = data.get("recovery_of")
        except (OSError, yaml.YAMLError, AttributeError):
            return target, "?"
        if not same_path(None if owner is None else str(owner), self.path):
            return None  # another session's edits (an older shared file): never offered here
        return target, when

    def restore_recovery(self) -> str | None:
        """Adopt the session kept in the recovery file (marked modified)."""
        target = self.recovery_file()
        try:
            data = yaml.safe_load(target.read_text(encoding="utf-8"))
            owner = data.get("recovery_of")
            if not same_path(None if owner is None else str(owner), self.path):
                return f"{target}: holds the edits of {owner or 'a new session'}, not of this session"
            session = session_from_dict(
                data["session"], base_dir=self.session.base_dir, source=self.session.source
            )
            session.check_maneuvers(load_session_vehicle(session))
        except InputError as exc:
            return f"{target}: {exc}"
        except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
            return f"{target}: cannot read the recovery file: {exc}"
        self.adopt(session, modified=True)
        return None

    def discard_recovery(self) -> None:
        remove_quietly(self.recovery_file())

    # ---- export ----------------------------------------------------------------------------
    def export(
        self, folder: str | Path, *, force: bool = False, report: Callable[[Any], str] | None = None
    ) -> tuple[list[Path], str | None]:
        """Write the latest result's files to ``folder`` through the same writer as
        ``--batch --out`` (its checks, lock, temporary folder and manifest):
        (files written, error text or None). ``force`` replaces the files of an
        earlier auvtui run there, as ``--force`` does."""
        from ...outputs import write_outputs
        from ...report import output_names, text_report
        from ...storage.outdir import OutputFolder, describe_os_error

        if self.result is None:
            return [], "no result to export: press r to run the identification first"
        out = OutputFolder(Path(folder).expanduser(), force)
        try:
            out.prepare(output_names(self.result.session))
            text = report(self.result) if report is not None else text_report(self.result)
            files = write_outputs(out, self.result, text)
        except InputError as exc:
            return [], str(exc)
        except OSError as exc:
            return [], describe_os_error(exc)
        finally:
            out.release()
        return files, None


def read_log_entry(
    data: Mapping[str, Any], base_dir: Path | None, vehicle: Any = None
) -> tuple[LogEntry | None, str | None]:
    """A ``log`` entry from the log dialog's mapping, its file read with the real reader
    (:meth:`LogEntry.info`): (entry, None), or (None, the reader's one-line error). Changes
    nothing, so it can run in a thread. A relative path is from the session file's folder
    (a session without a file: the current folder, written as an absolute path)."""
    try:
        entry = LogEntry.from_dict(dict(data))
        if base_dir is None and not Path(entry.file).expanduser().is_absolute():
            entry = dataclasses.replace(entry, file=str(Path(entry.file).expanduser().absolute()))
        entry = entry.resolved_in(base_dir)
    except InputError as exc:
        return None, str(exc)
    try:
        entry.info(base_dir, vehicle)
    except InputError as exc:
        return None, str(exc)
    except Exception as exc:  # noqa: BLE001 - a reader failure is shown, never a traceback
        return None, f"{entry.file}: cannot be read ({type(exc).__name__}: {exc})"
    return entry, None


def reference_runs(
    vehicle: Any, entries: Any, speed: float, dt: float, base_dir: Path | None = None
) -> tuple[list[Any], str | None]:
    """What the Plots pane shows before a run, one item per validation entry: a
    simulated maneuver flown by the reference model (a SimResult); a measured log read
    with the real reader, one :class:`~auvtui.evaluate.validate.ValidationResult` per segment
    (``measured``, no identified model yet) with the prior (reference) model replayed on
    the log's own inputs. Returns the items done and the first error (or None)."""
    from ...errors import SimulationError
    from ...evaluate.validate import ValidationResult, log_fit_table, measured_initial_state
    from ...sessions.logentry import is_log
    from ...sim.replay import replay
    from ...sim.simulate import simulate

    out: list[Any] = []
    try:
        for m in entries:
            if not is_log(m):
                out.append(simulate(vehicle, m, speed, dt))
                continue
            for rec in m.read(base_dir, vehicle).records:
                prior = replay(
                    vehicle, rec, measured_initial_state(rec), label=f"{rec.label} (prior)", errors="return"
                )
                check = ValidationResult(rec.label, rec, None, measured=True, prior=prior)
                status = prior.meta.get("status")
                if status is not None and not status.ok:
                    check.prior_error = f"prior model: {status.message()}"
                else:
                    check.fit_prior_pct = log_fit_table(rec, prior)
                out.append(check)
    except (InputError, SimulationError) as exc:
        return out, str(exc)
    except Exception as exc:  # noqa: BLE001 - shown in the Plots pane, never a traceback
        return out, f"{type(exc).__name__}: {exc}"
    return out, None


def _limit_deg(vehicle: Any, m: Maneuver, name: str) -> float | None:
    """The deflection limit (deg) that maneuver field ``name`` is held to, or None."""
    limits = vehicle.limits
    for surface in ("rudder", "stern_plane", "bow_plane"):
        if name == f"{surface}_deg" and surface in limits:
            return float(limits[surface].max_deg)
    if name == "amplitude_deg":
        surfaces = getattr(m, "surfaces", None) or (getattr(m, "surface", None),)
        values = [float(limits[s].max_deg) for s in surfaces if s in limits]
        return min(values) if values else None
    return None
