"""Maneuvers pane: the training and validation lists, speed and time step."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import DataTable, Input, Label, Static

from .base import Pane

GROUPS = ("training", "validation")


class ManeuversPane(Pane):
    pane_id = "maneuvers"
    title = "2 Maneuvers"

    BINDINGS = [
        Binding("a", "add", "Add", id="maneuvers.add"),
        Binding("e", "edit", "Edit", id="maneuvers.edit"),
        Binding("d", "delete", "Delete", id="maneuvers.delete"),
        Binding("t", "toggle", "Train/valid", id="maneuvers.toggle"),
    ]

    group = "training"

    def compose(self) -> ComposeResult:
        with Horizontal(classes="settings-row -above-error"):
            yield Label("speed kn", classes="setting-label")
            yield Input(id="speed-input", compact=True, classes="setting-input")
            yield Label("dt s", classes="setting-label")
            yield Input(id="dt-input", compact=True, classes="setting-input")
        yield Static("", classes="setting-error", markup=False)
        yield Static("", id="maneuvers-head", classes="pane-status", markup=False)
        table = DataTable(id="maneuvers-table", cursor_type="row", zebra_stripes=True)
        table.add_columns("#", "type", "label", "duration s")
        yield table
        yield Static("a add  enter/e edit  d delete  t switch list", classes="pane-detail")

    def on_mount(self) -> None:
        self.refresh_view()

    @property
    def table(self) -> DataTable:
        return self.query_one("#maneuvers-table", DataTable)

    def focus_main(self) -> None:
        self.table.focus()

    def refresh_view(self) -> None:
        session = self.app.session
        speed = self.query_one("#speed-input", Input)
        dt = self.query_one("#dt-input", Input)
        self.show_setting(speed, f"{session.speed_kn:g}" if session.speed_kn is not None else
                          f"{session.speed / (1852.0 / 3600.0):.4g}")
        self.show_setting(dt, f"{session.dt:g}")
        items = getattr(session, self.group)
        other = "validation" if self.group == "training" else "training"
        self.query_one("#maneuvers-head", Static).update(
            f"{self.group.capitalize()} maneuvers ({len(items)}); "
            f"{other}: {len(getattr(session, other))} (t to switch)")
        table = self.table
        row = table.cursor_row
        table.clear()
        for k, m in enumerate(items):
            table.add_row(str(k + 1), m.type, m.label(), f"{m.duration_s:g}")
        if table.row_count:
            table.move_cursor(row=min(row, table.row_count - 1))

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
        self.app.edit_maneuver(self.group, None)

    def action_edit(self) -> None:
        index = self.selected_index()
        if index is not None:
            self.app.edit_maneuver(self.group, index)

    def action_delete(self) -> None:
        index = self.selected_index()
        if index is not None:
            self.app.delete_maneuver(self.group, index)

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.action_edit()

    def apply_input(self, widget: Input) -> None:
        if widget.id == "speed-input":
            self.mark_setting(widget, self.app.set_setting("speed_kn", widget.value, "speed (kn)"))
        elif widget.id == "dt-input":
            self.mark_setting(widget, self.app.set_setting("dt", widget.value, "dt (s)"))
