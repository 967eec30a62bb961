"""The TUI's editable state, without Textual: the session and its edits, the
modified flag, the reference simulations, the run in progress and the history of
finished runs (kept with the session in a ``<session>.runs.yaml`` file next to
it), and the recovery file that keeps unsaved edits across a dropped connection.

The panes read and change this state only through the typed methods below;
every change that can be refused returns the one-line error text (and changes
nothing) or None.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ...errors import InputError
from ...model.maneuvers import Maneuver, maneuver_from_dict
from ...sessions.files import load_session, load_session_vehicle, save_session
from ...sessions.logentry import LogEntry
from ...sessions.session import Session, default_session, session_from_dict
from ...sim.measurement import MeasurementModel, Outliers
from ...storage import yamlfile
from ...units import knots
from .archive import StoredRun, keep_run, load_run
from .recovery import (
    example_name,
    is_example_path,
    left_behind,
    recovery_base,
    recovery_path,
    register,
    remove_quietly,
    same_path,
    set_aside,
    state_dir,
    state_runs_path,
)
from .runs import (
    RunRecord,
    append_run,
    clock,
    read_runs,
    run_folder,
    runs_folder,
    runs_path,
    write_runs,
)

MAX_MONTE_CARLO = 1000  # as --monte-carlo


@dataclasses.dataclass(frozen=True)
class FileStamp:
    """A file as it was read or written: its time, size and content hash."""

    mtime_ns: int
    size: int
    sha256: str


def stamp_of(path: Path | None) -> FileStamp | None:
    """The stamp of ``path`` now (None: no such file, or not readable)."""
    import hashlib

    if path is None:
        return None
    try:
        st = path.stat()
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None
    return FileStamp(st.st_mtime_ns, st.st_size, digest)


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
        # history: the numbers of ``runs`` in the session's own history file, and (a session
        # without a file of the user's) in this process's history in the state folder
        self.runs: list[RunRecord] = []
        self.kept_numbers: set[int] = set()
        self.state_numbers: set[int] = set()
        self.history_error: str | None = None
        self.stored: StoredRun | None = None  # the shown result, when reloaded from its folder
        self.shown_run: int | None = None  # the history number of the run the panes show
        self.recovery_dirty = False
        self.disk_stamp: FileStamp | None = None  # the session file as it was read or written
        self.offered: set[Path] = set()  # files left behind, offered already in this process
        self.written: set[Path] = set()  # recovery and state-run files this workspace wrote
        self.is_open: Callable[[], bool] = lambda: True  # the app says when it has closed
        register(self)
        self._load_history()
        self.disk_stamp = stamp_of(self.path)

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

    @property
    def measured(self) -> bool:
        """Whether the session identifies from measured logs: its vehicle is then the
        prior (the starting model), no truth, and the words say so."""
        from ...sessions.logentry import is_log

        return any(is_log(m) for m in self.session.training)

    @property
    def reference_word(self) -> str:
        """What the vehicle's own values are called: ``prior`` (measured logs) or ``reference``."""
        return "prior" if self.measured else "reference"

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

    def finish_run(self, result: Any, report: str | None = None) -> RunRecord:
        """The run ended with ``result`` (and its report text, made in the worker): it
        becomes the latest and joins the history."""
        self.running = False
        self.result = result
        self.stored = None
        self.kept_result = None
        self.run_fraction = 1.0
        self.dof_state = {d: "done" for d in result.identification.dofs}
        self.run_status = "done"
        self.stage = "done"
        record = RunRecord.from_result(self.run_number, self.session, result, self.run_elapsed())
        record.report = report
        if getattr(self, "run_monte_carlo", 0):
            record.settings["monte_carlo"] = self.run_monte_carlo
        self.runs.append(record)
        self.shown_run = record.number
        return record

    def stop_run(self, how: str, status: str) -> None:
        """After a stopped run: the DOFs that finished stay done, the one being
        fitted is ``how`` (cancelled / failed), the rest were not run."""
        self.running = False
        self.run_status = status
        self.stage = how
        if self.kept_result is not None:  # the last completed run stays shown (and exportable)
            self.result, self.kept_result = self.kept_result, None
            number = self.shown_run
            self.run_status += f"; the results of run {number} are kept" if number else "; results kept"
        for dof, state in self.dof_state.items():
            if state == "fitting":
                self.dof_state[dof] = how
            elif state == "pending":
                self.dof_state[dof] = "not run"

    # ---- the run history ----------------------------------------------------------------
    @property
    def owns_file(self) -> bool:
        """Whether the session is a file of the user's (its runs are kept next to it)."""
        return self.path is not None and not self.is_example and self.path.is_file()

    def history_file(self) -> Path:
        """Where finished runs are appended: next to the session file of the user's, or this
        process's history in the state folder (a bundled example, a new session)."""
        if self.owns_file:
            assert self.path is not None
            return runs_path(self.path)
        example = example_name(self.path)
        return state_runs_path(None if example else self.path, example)

    def save_history(self) -> str | None:
        """Each finished run not yet kept is appended to :meth:`history_file` under its lock
        (what another process appended stays), its results kept in its run folder, so a run
        is never lost on quit or a dropped connection; the error text or None. Nothing is
        written over a history that could not be read."""
        target = self.history_file()
        own = self.owns_file
        done = self.kept_numbers if own else self.state_numbers
        todo = [r for r in self.runs if r.number not in done]
        if not todo:
            return None
        if own and self.history_error:
            return f"{target}: not written, it could not be read ({self.history_error})"
        try:
            if not own:
                target.parent.mkdir(parents=True, exist_ok=True)
                self.written.add(target)
            for record in todo:
                after = append_run(target, record, keep=lambda r: self._keep_folder(r, target))
                done.add(record.number)
                self._merge(after, done)
        except InputError as exc:
            if own:
                self.history_error = str(exc)
            return f"{target}: run history not written: {exc}"
        except OSError as exc:
            return f"{target}: run history not written: {exc.strerror or exc}"
        self.runs.sort(key=lambda r: r.number)
        return None

    def _keep_folder(self, record: RunRecord, history: Path) -> None:
        """The run's kept results (under the history's lock, with its final number)."""
        if record.result is None:
            return
        folder = run_folder(history, record.number)
        folder.parent.mkdir(parents=True, exist_ok=True)
        report = record.report
        if report is None:
            from ...report import text_report

            report = record.report = text_report(record.result)
        try:
            keep_run(folder, record.result, report)
        except InputError:  # a folder of that number left over: the figures are kept all the same
            return
        record.folder = folder

    def _merge(self, history: list[RunRecord], done: set[int]) -> None:
        """Runs another process appended to the same history join this one's list."""
        mine = {r.number for r in self.runs}
        target = self.history_file()
        for r in history:
            if r.number not in mine:
                r.folder = self._existing_folder(target, r.number)
                self.runs.append(r)
                done.add(r.number)

    @staticmethod
    def _existing_folder(history: Path, number: int) -> Path | None:
        folder = run_folder(history, number)
        return folder if folder.is_dir() else None

    @property
    def runs_kept(self) -> int:
        """How many runs are in the session's own history file."""
        return sum(r.number in self.kept_numbers for r in self.runs)

    @property
    def unsaved_runs(self) -> int:
        """Finished runs that are in no history file of the user's (a bundled example's, a
        new session's, or ones whose history could not be written): lost on quit or open
        unless saved (until then they are kept in the state folder across a dropped
        connection)."""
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

    def discard_state_runs(self) -> None:
        """This process's runs of a session without a file of the user's: removed (the user
        chose to lose them, quitting or opening another session)."""
        if self.owns_file:
            return
        target = self.history_file()
        remove_run_bundle(target)
        self.state_numbers.clear()

    # ---- a kept run, shown again ---------------------------------------------------------
    def stored_run(self, number: int) -> tuple[StoredRun | None, str | None]:
        """The kept files of run ``number`` (not rebuilt yet: :func:`archive.rebuild` flies
        its maneuvers, in a worker): (run, None) or (None, why not)."""
        record = self.run_by_number(number)
        if record is None:
            return None, f"no run {number} in the history"
        if record.folder is None:
            return None, f"run {number}: no results kept (only its figures: an older auvtui ran it)"
        try:
            return load_run(record.folder), None
        except InputError as exc:
            return None, f"run {number}: {exc}"
        except OSError as exc:
            return None, f"run {number}: {record.folder}: {exc.strerror or exc}"

    def show_stored(self, number: int, stored: StoredRun) -> None:
        """Show a rebuilt kept run (Parameters, Plots, export) as the latest result."""
        self.stored = stored
        self.result = stored.result
        self.kept_result = None
        self.shown_run = number
        self.dof_state = {d: "done" for d in stored.result.identification.dofs}
        self.run_fraction = 1.0
        self.stage = "done"
        self.run_status = f"showing run {number} from the history"

    def show_live(self, number: int) -> bool:
        """Show run ``number`` of this process (its full result in memory); False if it has none."""
        record = self.run_by_number(number)
        if record is None or record.result is None:
            return False
        self.stored = None
        self.result = record.result
        self.shown_run = number
        self.dof_state = {d: "done" for d in record.result.identification.dofs}
        self.run_fraction = 1.0
        self.stage = "done"
        self.run_status = f"showing run {number} from the history"
        return True

    # ---- files ------------------------------------------------------------------------
    def _load_history(self) -> None:
        self.runs = []
        self.kept_numbers = set()
        self.state_numbers = set()
        self.history_error = None
        if not self.owns_file:
            return
        history = self.history_file()
        try:
            self.runs = read_runs(history)
        except InputError as exc:
            self.history_error = str(exc)
        for r in self.runs:
            r.folder = self._existing_folder(history, r.number)
        self.kept_numbers = {r.number for r in self.runs}

    def latest_kept(self) -> int | None:
        """The newest run of the history with kept results (shown after a relaunch)."""
        with_folder = [r.number for r in self.runs if r.folder is not None]
        return max(with_folder) if with_folder else None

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
        self.stored = None
        self.shown_run = None
        self.run_status = "press r to run the identification"
        self._load_history()
        self.disk_stamp = stamp_of(self.path)
        return None

    def changed_on_disk(self) -> str | None:
        """Why saving over the session's own file needs asking first: it changed on disk
        (another editor, another auvtui) since it was opened or saved here; None otherwise.
        A new time with the same content (touched) changes nothing."""
        if self.path is None or self.disk_stamp is None or self.is_example:
            return None
        try:
            st = self.path.stat()
        except OSError:
            return None  # gone: saving writes it anew
        if (st.st_mtime_ns, st.st_size) == (self.disk_stamp.mtime_ns, self.disk_stamp.size):
            return None
        now = stamp_of(self.path)
        if now is None or now.sha256 == self.disk_stamp.sha256:
            if now is not None:
                self.disk_stamp = now
            return None
        when = datetime.fromtimestamp(st.st_mtime, UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
        return (
            f"{self.path} changed on disk since it was opened (now {st.st_size} bytes, {when}). "
            "Overwrite it with this session?"
        )

    def save_to(self, path: Path) -> str | None:
        """Save the session and its run history next to it; on failure the
        one-line error and nothing changed. Saved as another file, the session's runs
        (their kept folders too) replace that file's run history (none: an old history
        there is removed, so it never passes for this session's); :meth:`overwrite_question`
        names them first. A history file of this session that could not be read is never
        written over; runs kept in the state folder move next to the new file."""
        path = Path(path).expanduser()
        same = self.is_own_file(path) and self.owns_file
        old_history = self.history_file()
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
        self.disk_stamp = stamp_of(path)
        target = runs_path(path)
        if same:
            if self.history_error:
                if self.unsaved_runs:
                    return f"{target}: session saved, run history not written: it could not be read ({self.history_error})"
            else:
                error = self.save_history()
                if error:
                    return f"session saved; {error}"
        else:
            try:
                self._carry_runs(old_history, target)
            except OSError as exc:
                self.kept_numbers = set()
                return f"{target}: session saved, run history not written: {exc.strerror or exc}"
            self.history_error = None
        for stale in {old_recovery, self.recovery_file()}:
            remove_quietly(stale)
        return None

    def _carry_runs(self, old_history: Path, target: Path) -> None:
        """Save as: the runs (and their kept folders) become the history of ``target``,
        replacing what was there; runs kept in the state folder are removed from it."""
        import shutil

        remove_run_folders(runs_folder(target))
        if not self.runs:
            remove_quietly(target)
            self.kept_numbers = set()
        else:
            for r in self.runs:
                if r.folder is not None and r.folder.is_dir():
                    new = run_folder(target, r.number)
                    new.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copytree(r.folder, new)
                    r.folder = new
                elif r.result is not None:  # a run whose folder could not be written before
                    self._keep_folder(r, target)
            write_runs(target, self.runs)
            self.kept_numbers = {r.number for r in self.runs}
        if old_history.parent == state_dir():
            remove_run_bundle(old_history)
        self.state_numbers = set()

    def is_own_file(self, path: Path) -> bool:
        """Whether ``path`` is the session's own file (its runs are that file's history)."""
        return self.path is not None and same_path(str(path), self.path)

    def overwrite_question(self, path: Path) -> str | None:
        """The confirmation a save-as to ``path`` needs first (it names the run history
        it replaces), or None: nothing there."""
        path = Path(path).expanduser()
        history = runs_path(path)
        same = self.is_own_file(path)
        if same:
            changed = self.changed_on_disk()
            if changed is not None:
                return changed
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
    def _recovery_args(self) -> tuple[Path | None, str | None]:
        example = example_name(self.path)
        return (None if example else self.path), example

    def recovery_file(self) -> Path:
        """This process's recovery file of the session."""
        return recovery_path(*self._recovery_args())

    def claims(self) -> set[Path]:
        """The files this workspace wrote (never offered as left behind while it is open)."""
        return set(self.written)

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
            self.written.add(target)
            atomic_write_text(
                target,
                "# auvtui recovery file: unsaved edits (removed on a clean "
                "quit)\n" + yamlfile.dump(data, sort_keys=False, width=100),
            )
        except OSError as exc:
            return f"{target}: cannot write the recovery file: {exc.strerror or exc}"
        return None

    def left_behind(self) -> LeftBehind:
        """What earlier processes left of this session and did not offer yet: the newest
        readable recovery file (edits), the newest run history of a session without a file
        of the user's (runs), and a notice for each file that could not be read (set aside:
        renamed, never read again). Never raises."""
        found = LeftBehind()
        for path in left_behind(recovery_base(*self._recovery_args())):
            if path in self.offered or found.recovery is not None:
                continue
            try:
                session, when = self._read_recovery(path)
            except ForeignRecovery:
                continue  # another session's edits (an older shared file): never offered here
            except InputError as exc:
                found.notices.append(self._set_aside(path, "recovery file", exc))
                continue
            found.recovery, found.session, found.when = path, session, when
        if not self.owns_file:
            for path in left_behind(self.history_file(), "runs"):
                if path in self.offered or found.runs_file is not None:
                    continue
                try:
                    runs = read_runs(path)
                except InputError as exc:
                    found.notices.append(self._set_aside(path, "run history", exc))
                    continue
                if runs:
                    found.runs_file, found.runs = path, runs
                else:
                    remove_run_bundle(path)
        return found

    def _set_aside(self, path: Path, what: str, exc: Exception) -> str:
        self.offered.add(path)
        moved = set_aside(path)
        where = (
            f"set aside as {moved.name}" if moved is not None else "left where it is (it cannot be renamed)"
        )
        return f"{path}: the {what} could not be read ({exc}); {where}"

    def _read_recovery(self, path: Path) -> tuple[Session, str]:
        """The session kept in a recovery file, checked as a session file is, and when it
        was written. InputError for anything unreadable (hardened reader: size, nesting,
        aliases, UTF-8; then the session's own checks); ForeignRecovery for another
        session's edits."""
        data, _ = yamlfile.read_yaml(path, "recovery")
        if not isinstance(data, Mapping) or not isinstance(data.get("session"), Mapping):
            raise InputError(
                "not a recovery file", source=str(path), allowed="a file written by auvtui (session: {...})"
            )
        owner = data.get("recovery_of")
        if owner is not None and not isinstance(owner, str):
            raise InputError("recovery_of is not a path", source=str(path), field="recovery_of")
        if not same_path(owner, self.path):
            raise ForeignRecovery(str(owner))
        try:
            session = session_from_dict(
                dict(data["session"]), base_dir=self.session.base_dir, source=self.session.source
            )
            session.check_maneuvers(load_session_vehicle(session))
        except InputError as exc:
            raise exc.with_context(source=str(path)) from None
        except (TypeError, ValueError, KeyError, AttributeError, RecursionError, OSError) as exc:
            # OSError: a vehicle "path" too long for the file system, and the like
            raise InputError(f"not a session ({type(exc).__name__}: {exc})", source=str(path)) from None
        return session, str(data.get("written", "?"))

    def restore_left(self, found: LeftBehind) -> str | None:
        """Take what an earlier process left: its edits (marked modified) and its runs
        (they join this process's state-folder history, their folders moved along); the
        files it left are then this process's. Error text or None."""
        if found.recovery is not None and found.session is not None:
            self.adopt(found.session, modified=True)
            remove_quietly(found.recovery)
            self.recovery_dirty = True
        if found.runs_file is not None:
            error = self._take_runs(found.runs_file, found.runs)
            if error:
                return error
        return None

    def _take_runs(self, old: Path, runs: list[RunRecord]) -> str | None:
        import shutil

        target = self.history_file()
        self.written.add(target)
        if old == target:  # left by an earlier app of this same process: the file is ours now
            mine = {r.number for r in self.runs}
            for r in runs:
                if r.number not in mine:
                    r.folder = self._existing_folder(target, r.number)
                    self.runs.append(r)
                self.state_numbers.add(r.number)
            self.runs.sort(key=lambda r: r.number)
            return None
        taken = {r.number for r in self.runs}
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            for r in sorted(runs, key=lambda r: r.number):
                source = run_folder(old, r.number)
                if r.number in taken:
                    r.number = max(taken) + 1
                taken.add(r.number)

                def move(rec: RunRecord, source: Path = source) -> None:
                    if source.is_dir():
                        new = run_folder(target, rec.number)
                        new.parent.mkdir(parents=True, exist_ok=True)
                        shutil.move(str(source), str(new))
                        rec.folder = new

                append_run(target, r, keep=move)
                self.runs.append(r)
                self.state_numbers.add(r.number)
        except (InputError, OSError) as exc:
            return f"{old}: the runs could not all be taken over: {exc}"
        self.runs.sort(key=lambda r: r.number)
        remove_run_bundle(old)
        return None

    def discard_left(self, found: LeftBehind) -> None:
        """Remove what an earlier process left (only what was offered: never a live
        process's files, never this process's own)."""
        if found.recovery is not None:
            remove_quietly(found.recovery)
        if found.runs_file is not None:
            remove_run_bundle(found.runs_file)

    def later_left(self, found: LeftBehind) -> None:
        """Not now: the files stay, and are not offered again in this process."""
        for path in (found.recovery, found.runs_file):
            if path is not None:
                self.offered.add(path)

    def discard_recovery(self) -> None:
        """Remove this process's own recovery file (a clean quit)."""
        remove_quietly(self.recovery_file())

    # ---- export ----------------------------------------------------------------------------
    def export(
        self, folder: str | Path, *, force: bool = False, report: Callable[[Any], str] | None = None
    ) -> tuple[list[Path], str | None]:
        """Write the shown result's files to ``folder`` through the same writer as
        ``--batch --out`` (its checks, lock, temporary folder and manifest):
        (files written, error text or None). ``force`` replaces the files of an
        earlier auvtui run there, as ``--force`` does. A run reloaded from the history
        writes its kept texts and its re-created CSVs."""
        from ...outputs import write_outputs
        from ...report import output_names, text_report
        from ...storage.outdir import OutputFolder, describe_os_error
        from .archive import export_stored

        if self.result is None:
            return [], "no result to export: press r to run the identification first"
        if self.stored is not None and self.stored.result is self.result:
            try:
                return export_stored(self.stored, Path(folder).expanduser(), force), None
            except InputError as exc:
                return [], str(exc)
            except OSError as exc:
                return [], describe_os_error(exc)
        out = OutputFolder(Path(folder).expanduser(), force)
        record = self.run_by_number(self.shown_run) if self.shown_run is not None else None
        try:
            out.prepare(output_names(self.result.session))
            if report is not None:
                text = report(self.result)
            elif record is not None and record.result is self.result and record.report is not None:
                text = record.report
            else:
                text = text_report(self.result)
            files = write_outputs(out, self.result, text)
        except InputError as exc:
            return [], str(exc)
        except OSError as exc:
            return [], describe_os_error(exc)
        finally:
            out.release()
        return files, None


class ForeignRecovery(Exception):
    """A recovery file holds another session's edits."""


@dataclasses.dataclass
class LeftBehind:
    """What earlier processes left of a session (see :meth:`Workspace.left_behind`)."""

    recovery: Path | None = None
    session: Session | None = None
    when: str = "?"
    runs_file: Path | None = None
    runs: list[RunRecord] = dataclasses.field(default_factory=list)
    notices: list[str] = dataclasses.field(default_factory=list)

    @property
    def offered(self) -> bool:
        return self.recovery is not None or self.runs_file is not None


def remove_run_folders(folder: Path) -> None:
    """The run folders of a history (``mine.runs/run-NNNN`` with a manifest, auvtui's own):
    removed; anything else there is left."""
    import shutil

    if not folder.is_dir():
        return
    for entry in folder.iterdir():
        if entry.name.startswith("run-") and entry.is_dir() and (entry / "manifest.json").is_file():
            shutil.rmtree(entry, ignore_errors=True)
    with contextlib.suppress(OSError):
        folder.rmdir()


def remove_run_bundle(history: Path) -> None:
    """A state-folder history and its run folders: removed."""
    remove_run_folders(runs_folder(history))
    remove_quietly(history)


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
