"""Maneuvers pane: the training and validation lists and the session settings."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable, Static

from ..format import fit_number
from .base import Pane

GROUPS = ("training", "validation")


def settings_line(session) -> str:
    speed = f"{session.speed_kn:g} kn" if session.speed_kn is not None else f"{session.speed:g} m/s"
    noise = ", ".join(f"{k} {v:g}" for k, v in session.noise.items()) or "none"
    return f"speed {speed}  dt {session.dt:g} s  seed {session.seed}  noise {noise}"


class ManeuversPane(Pane):
    pane_id = "maneuvers"
    title = "2 Maneuvers"
    help = (
        "the maneuvers simulated for training (the data the coefficients are identified "
        "from) and for validation (flown by both models and compared); t switches the list. "
        "S edits the session settings: speed, time step, noise, seed, name, description."
    )

    BINDINGS = [
        Binding("a", "add", "Add", id="maneuvers.add", tooltip="add a maneuver to this list"),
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
            tooltip="session settings: speed, dt, noise, seed, name, description",
        ),
    ]

    group = "training"

    def compose(self) -> ComposeResult:
        yield Static("", id="session-settings", classes="pane-status", markup=False)
        yield Static("", id="maneuvers-head", classes="pane-status", markup=False)
        table = DataTable(id="maneuvers-table", cursor_type="row", zebra_stripes=True)
        for label, width in (("#", 2), ("type", 14), ("label", 36), ("duration s", 10)):
            table.add_column(label, width=width)
        yield table

    def on_mount(self) -> None:
        self.refresh_view()

    @property
    def table(self) -> DataTable:
        return self.query_one("#maneuvers-table", DataTable)

    def focus_main(self) -> None:
        self.table.focus()

    def refresh_view(self) -> None:
        session = self.ws.session
        self.query_one("#session-settings", Static).update(settings_line(session) + "  (S edits)")
        items = getattr(session, self.group)
        other = "validation" if self.group == "training" else "training"
        self.query_one("#maneuvers-head", Static).update(
            f"{self.group.capitalize()} maneuvers ({len(items)}); "
            f"{other}: {len(getattr(session, other))} (t to switch)"
        )
        table = self.table
        row = table.cursor_row
        table.clear()
        for k, m in enumerate(items):
            table.add_row(str(k + 1), m.type, m.label(), fit_number(m.duration_s, 10, 6))
        if table.row_count:
            table.move_cursor(row=min(row, table.row_count - 1), scroll=True)

    def reset_inputs(self) -> None:
        self.group = "training"

    def selected_index(self) -> int | None:
        table = self.table
        if table.row_count == 0:
            return None
        return table.cursor_row

    def action_toggle(self) -> None:
        self.group = "validation" if self.group == "training" else "training"
        self.table.move_cursor(row=0)
        self.refresh_view()

    def action_add(self) -> None:
        self.app.edit_maneuver(self.group, None)  # type: ignore[attr-defined]

    def action_edit(self) -> None:
        index = self.selected_index()
        if index is not None:
            self.app.edit_maneuver(self.group, index)  # type: ignore[attr-defined]

    def action_delete(self) -> None:
        index = self.selected_index()
        if index is not None:
            self.app.delete_maneuver(self.group, index)  # type: ignore[attr-defined]

    def action_settings(self) -> None:
        self.app.edit_session_settings()  # type: ignore[attr-defined]

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.action_edit()
