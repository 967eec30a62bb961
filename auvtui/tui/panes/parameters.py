"""Parameters pane: every hydrodynamic coefficient, its reference and identified value."""

from __future__ import annotations

import math

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable, Static

from ...dynamics import TERMS
from .base import Pane

# the regressor of the highlighted term is on the detail line: a column of its own
# would push "rank" past 80 columns ("sign(v) V |r|" alone takes 15)
# Fixed widths (every formatted value fits): auto widths are computed when the app is
# idle, so a redraw could show the previous contents' widths for a moment.
COLUMNS = (("name", 5), ("reference", 10), ("identified", 10), ("error %", 9), ("share %", 9),
           ("VIF", 7), ("ident.", 6), ("rank", 4))


def fmt(value, spec: str = ".4g") -> str:
    if value is None:
        return "-"
    if isinstance(value, float) and math.isnan(value):
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return format(value, spec)


class ParametersPane(Pane):
    pane_id = "parameters"
    title = "1 Parameters"

    BINDINGS = [
        Binding("e", "edit", "Edit ref", id="parameters.edit"),
        Binding("V", "vehicle", "Vehicle", id="parameters.vehicle"),
    ]

    def compose(self) -> ComposeResult:
        yield Static("", id="parameters-head", classes="pane-status", markup=False)
        table = DataTable(id="parameters-table", cursor_type="row", zebra_stripes=True)
        for label, width in COLUMNS:
            table.add_column(label, width=width)
        yield table
        yield Static("", id="parameters-detail", classes="pane-detail", markup=False)

    def on_mount(self) -> None:
        self.refresh_view()

    @property
    def table(self) -> DataTable:
        return self.query_one("#parameters-table", DataTable)

    def highlighted_name(self) -> str | None:
        table = self.table
        if table.row_count == 0:
            return None
        return TERMS[table.cursor_row].name if table.cursor_row < len(TERMS) else None

    def refresh_view(self) -> None:
        app = self.app
        table = self.table
        row = table.cursor_row
        table.clear()
        try:
            vehicle = app.vehicle
        except Exception as exc:  # noqa: BLE001 - shown to the user
            vehicle = None
            self.query_one("#parameters-head", Static).update(f"vehicle: {exc}")
        result = app.result
        coefs = result.identification.coefficients if result is not None else {}
        sens = result.sensitivity if result is not None else None
        overrides = app.overrides
        for term in TERMS:
            ref = vehicle.coefficients.get(term.name) if vehicle is not None else None
            ref_text = fmt(ref)
            if term.name in overrides:
                ref_text += "*"
            c = coefs.get(term.name)
            if c is not None:
                ident = "yes" if c.identifiable else "no"
                cells = (fmt(c.identified), fmt(c.error_pct, ".3g"), fmt(c.share_pct, ".3g"),
                         fmt(c.vif, ".3g"), ident)
            else:
                cells = ("-", "-", "-", "-", "-")
            rank = sens.rank_of(term.name) if sens is not None else None
            table.add_row(term.name, ref_text, *cells, fmt(rank, "d"),
                          key=term.name)
        if table.row_count:
            table.move_cursor(row=min(row, table.row_count - 1))
        if vehicle is not None:
            n_over = len(overrides)
            head = f"vehicle {vehicle.name}"
            if app.session.vehicle != vehicle.name:  # a path
                head += f" ({app.session.vehicle})"
            if n_over:
                head += f", {n_over} reference value{'s' if n_over > 1 else ''} edited (*)"
            if result is None:
                head += " - press r to identify"
            self.query_one("#parameters-head", Static).update(head)
        self.update_detail()

    def update_detail(self) -> None:
        name = self.highlighted_name()
        result = self.app.result
        text = ""
        if name is not None:
            term = next(t for t in TERMS if t.name == name)
            text = f"{name}: {term.dof} {term.equation}, regressor {term.regressor}"
            if result is not None and name in result.identification.coefficients:
                c = result.identification.coefficients[name]
                text += " - identifiable" if c.identifiable else " - not identifiable"
                if c.reason:
                    text += f": {c.reason}"
                elif c.collinear:
                    text += f" (collinear: VIF {c.vif:.3g} > 10, fragile under noise)"
        self.query_one("#parameters-detail", Static).update(text)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        self.update_detail()

    def action_edit(self) -> None:
        name = self.highlighted_name()
        if name is not None:
            self.app.edit_coefficient(name)

    def action_vehicle(self) -> None:
        self.app.choose_vehicle()
