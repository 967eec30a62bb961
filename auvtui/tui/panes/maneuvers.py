"""Maneuvers pane: the training and validation lists and the session settings."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable

from ...errors import InputError
from ...sessions.logentry import LogEntry, is_log
from ..format import fit_number
from ..plain import Plain, PlainTable
from .base import Pane

if TYPE_CHECKING:  # pragma: no cover
    from ...sessions.session import Session
    from ...sim.measurement import MeasurementModel

GROUPS = ("training", "validation")


def measurement_line(m: MeasurementModel) -> str:
    """The measurement model in a few words: preset, logging rate, what else is set."""
    text = m.preset
    if m.rate_hz is not None:
        text += f" {m.rate_hz:g} Hz"
    extra = [name for name in ("noise", "bias", "drift", "quantization") if getattr(m, name)]
    if any(m.latency(c) > 0 for c in ("u", "r", "psi")) or (isinstance(m.latency_s, Mapping) and m.latency_s):
        extra.append("latency")
    if m.outliers is not None and m.outliers.fraction > 0:
        extra.append(f"outliers {100 * m.outliers.fraction:g} %")
    if extra:
        text += " +" + ",".join(extra)
    return text


def settings_line(session: Session) -> str:
    speed = f"{session.speed_kn:g} kn" if session.speed_kn is not None else f"{session.speed:g} m/s"
    return (
        f"speed {speed}  dt {session.dt:g} s  seed {session.seed}  "
        f"meas. {measurement_line(session.measurement)}"
    )


class ManeuversPane(Pane):
    pane_id = "maneuvers"
    title = "2 Maneuvers"
    help = (
        "the maneuvers simulated for training (the data the coefficients are identified "
        "from) and for validation (flown by both models and compared), and measured logs "
        "({maneuvers.add_log} adds one: the file is read before it is added); "
        "{maneuvers.toggle} switches the list. {maneuvers.settings} edits the session "
        "settings: speed, time step, seed, name, description and the measurement model (noise preset, logging rate, latency, outliers, noise per channel)."
    )

    BINDINGS = [
        Binding("a", "add", "Add", id="maneuvers.add", tooltip="add a maneuver to this list"),
        Binding(
            "l",
            "add_log",
            "Log",
            id="maneuvers.add_log",
            tooltip="add a measured log (csv, mat, bag) to training or validation",
        ),
        Binding(
            "e", "edit", "Edit", id="maneuvers.edit", tooltip="edit the highlighted maneuver (also enter)"
        ),
        Binding("d", "delete", "Delete", id="maneuvers.delete", tooltip="delete the highlighted maneuver"),
        Binding(
            "t",
            "toggle",
            "List",
            id="maneuvers.toggle",
            tooltip="switch between the training and validation lists",
        ),
        Binding(
            "S",
            "settings",
            "Session",
            id="maneuvers.settings",
            tooltip="session settings: speed, dt, seed, name, description, measurement model",
        ),
    ]

    group = "training"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._log_lines: dict[tuple[str, str, int, str], str] = {}
        self._rows: tuple[tuple[str, ...], ...] = ()  # the cells the table shows

    def compose(self) -> ComposeResult:
        yield Plain("", id="session-settings", classes="pane-status")
        yield Plain("", id="maneuvers-head", classes="pane-status")
        table: DataTable[str] = PlainTable(id="maneuvers-table", cursor_type="row", zebra_stripes=True)
        for label, width in (("#", 2), ("type", 14), ("label", 36), ("duration s", 10)):
            table.add_column(label, width=width)
        yield table
        yield Plain("", id="maneuver-detail", classes="pane-status")

    def on_mount(self) -> None:
        self.refresh_view()

    @property
    def table(self) -> DataTable:
        return self.query_one("#maneuvers-table", DataTable)

    def focus_main(self) -> None:
        self.table.focus()

    def refresh_view(self) -> None:
        session = self.ws.session
        self.query_one("#session-settings", Plain).update(settings_line(session) + "  (S edits)")
        items = getattr(session, self.group)
        other = "validation" if self.group == "training" else "training"
        self.query_one("#maneuvers-head", Plain).update(
            f"{self.group.capitalize()} maneuvers ({len(items)}); "
            f"{other}: {len(getattr(session, other))} (t to switch)"
        )
        table = self.table
        rows = tuple(
            (str(k + 1), m.type, m.label(), fit_number(m.duration_s, 10, 6)) for k, m in enumerate(items)
        )
        if rows != self._rows:  # a redraw after another pane's change leaves the cells as they are
            self._rows = rows
            row = table.cursor_row
            table.clear()
            for cells in rows:
                table.add_row(*cells)
            if table.row_count:
                table.move_cursor(row=min(row, table.row_count - 1), scroll=True)
        self.show_detail()

    def show_detail(self) -> None:
        """Under the table, for a highlighted log entry: its file, duration, rate,
        segments and warnings (or why the file cannot be read); hidden otherwise."""
        detail = self.query_one("#maneuver-detail", Plain)
        index = self.selected_index()
        items = getattr(self.ws.session, self.group)
        entry = items[index] if index is not None and index < len(items) else None
        if entry is None or not is_log(entry):
            detail.display = False
            return
        detail.display = True
        detail.update(self._log_line(entry))

    def _log_line(self, entry: LogEntry) -> str:
        session = self.ws.session
        path = entry.path(session.base_dir)
        try:
            key = (self.group, str(path), path.stat().st_mtime_ns, repr(entry))
        except OSError:
            key = None
        if key is not None and key in self._log_lines:
            return self._log_lines[key]
        try:
            line = "log " + entry.info(session.base_dir, self.ws.vehicle).line()
        except InputError as exc:
            line = f"log {entry.label()}: cannot be read: {exc}"
        if key is not None:
            self._log_lines[key] = line
        return line

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        self.show_detail()

    def reset_inputs(self) -> None:
        self.group = "training"

    def selected_index(self) -> int | None:
        table = self.table
        if table.row_count == 0:
            return None
        return table.cursor_row

    def action_toggle(self) -> None:  # type: ignore[override]  # not DOMNode.action_toggle(attr)
        self.group = "validation" if self.group == "training" else "training"
        self.table.move_cursor(row=0)
        self.refresh_view()

    def action_add(self) -> None:
        self.auv.edit_maneuver(self.group, None)

    def action_edit(self) -> None:
        index = self.selected_index()
        if index is None:
            return
        if is_log(getattr(self.ws.session, self.group)[index]):
            self.edit_log(index)
        else:
            self.auv.edit_maneuver(self.group, index)

    def action_add_log(self) -> None:
        self.edit_log(None)

    def edit_log(self, index: int | None) -> None:
        """The log dialog: add (index None) or edit a log entry of the shown list."""
        from ..dialogs import LogDialog
        from ..state.workspace import read_log_entry

        group = self.group
        entry = getattr(self.ws.session, group)[index] if index is not None else None

        base, vehicle = self.ws.session.base_dir, self.ws.reader_vehicle()

        def read(data: Mapping[str, Any]) -> tuple[LogEntry | None, str | None]:
            return read_log_entry(data, base, vehicle)

        def put(new: LogEntry, role: str) -> str | None:
            return self.auv.apply(self.ws.put_log_entry(group, index, new, role))

        def done(result: tuple[LogEntry, str] | None) -> None:
            if result is None:
                return
            _, role = result
            if role != self.group:
                self.group = role
            items = getattr(self.ws.session, role)
            self.refresh_view()
            if index is None or role != group:
                self.table.move_cursor(row=len(items) - 1)

        title = "Add a log" if index is None else f"Edit {group} entry {index + 1}"
        self.auv.push_screen(LogDialog(title, entry, group, read, put), done)

    def action_delete(self) -> None:
        index = self.selected_index()
        if index is not None:
            self.auv.delete_maneuver(self.group, index)

    def action_settings(self) -> None:
        self.auv.edit_session_settings()

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.action_edit()
