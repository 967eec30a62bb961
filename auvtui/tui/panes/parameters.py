"""Parameters pane: every hydrodynamic coefficient, its reference and identified value,
then the added-mass terms (reference values, editable)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from textual.app import ComposeResult
from textual.binding import Binding
from textual.widgets import DataTable

from ...model.dynamics import ADDED_MASS, TERMS
from ..format import PRIOR_MARK, fit_number, marked
from ..plain import Plain, PlainTable
from .base import Pane

if TYPE_CHECKING:  # pragma: no cover
    from ...model.vehicle import Vehicle

# the regressor of the highlighted term is on the detail line: a column of its own
# would push "rank" past 80 columns ("sign(v) V |r|" alone takes 15)
# Fixed widths; every number is formatted to fit its column (fit_number), so no
# cell is ever cut into a different value.
COLUMNS = (
    ("name", 6),
    ("reference", 10),
    ("identified", 10),
    ("error %", 8),
    ("share %", 8),
    ("VIF", 8),
    ("ident.", 6),
    ("rank", 4),
)
WIDTH = dict(COLUMNS)
ROW_NAMES = tuple(t.name for t in TERMS) + tuple(a.name for a in ADDED_MASS)


def fmt(value: float | None, spec: str = ".4g") -> str:
    """Kept for callers outside the table: ``format`` with '-' for None / NaN."""
    import math

    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return format(value, spec)


class ParametersPane(Pane):
    pane_id = "parameters"
    title = "1 Parameters"
    help = (
        "every hydrodynamic coefficient of the model: its reference value (edit with {parameters.edit}; "
        "edits are marked * and saved in the session), the identified value of the latest "
        "run (the value the identified model holds; p: kept at the prior, the fit is on the line "
        "under the table), its error, force share, VIF and whether it is identifiable; then the "
        "added-mass terms (reference only, editable). The line under the table explains "
        "the highlighted row."
    )

    BINDINGS = [
        Binding(
            "e", "edit", "Edit ref", id="parameters.edit", tooltip="edit the highlighted reference value"
        ),
        Binding(
            "V",
            "vehicle",
            "Vehicle",
            id="parameters.vehicle",
            tooltip="choose the vehicle (bundled list or a path)",
        ),
    ]

    _rows: tuple[tuple[str, ...], ...] = ()  # the cells the table shows

    def compose(self) -> ComposeResult:
        yield Plain("", id="parameters-head", classes="pane-status")
        table: DataTable[str] = PlainTable(id="parameters-table", cursor_type="row", zebra_stripes=True)
        for label, width in COLUMNS:
            table.add_column(label, width=width)
        yield table
        yield Plain("", id="parameters-detail", classes="pane-detail")

    def on_mount(self) -> None:
        self.refresh_view()

    def on_resize(self) -> None:
        self.size_detail()
        self.keep_cursor_visible()

    @property
    def table(self) -> DataTable:
        return self.query_one("#parameters-table", DataTable)

    def focus_main(self) -> None:
        self.table.focus()

    def highlighted_name(self) -> str | None:
        table = self.table
        if table.row_count == 0 or table.cursor_row >= len(ROW_NAMES):
            return None
        return ROW_NAMES[table.cursor_row]

    def keep_cursor_visible(self) -> None:
        table = self.table
        if table.row_count:
            self.call_after_refresh(table.move_cursor, row=table.cursor_row, scroll=True)

    def refresh_view(self) -> None:
        ws = self.ws
        table = self.table
        try:
            vehicle = ws.vehicle
        except Exception as exc:  # noqa: BLE001 - shown to the user
            vehicle = None
            self.query_one("#parameters-head", Plain).update(f"vehicle: {exc}")
        self.name_reference_column(ws.reference_word)
        result = ws.result
        coefs = result.identification.coefficients if result is not None else {}
        sens = result.sensitivity if result is not None else None
        overrides = ws.overrides
        rows: list[tuple[str, ...]] = []
        for term in TERMS:
            ref = vehicle.coefficients.get(term.name) if vehicle is not None else None
            ref_text = marked(ref, WIDTH["reference"], term.name in overrides)
            c = coefs.get(term.name)
            if c is not None:
                ident = "yes" if c.identifiable else "no"
                # the value the identified model holds (the exported one), "p": the prior
                cells = (
                    marked(c.model_value, WIDTH["identified"], c.kept_at_prior, char=PRIOR_MARK),
                    fit_number(c.model_error_pct, WIDTH["error %"]),
                    fit_number(c.share_pct, WIDTH["share %"]),
                    fit_number(c.vif, WIDTH["VIF"]),
                    ident,
                )
            else:
                cells = ("-", "-", "-", "-", "-")
            rank = sens.rank_of(term.name) if sens is not None else None
            rows.append((term.name, ref_text, *cells, fit_number(rank, WIDTH["rank"])))
        for a in ADDED_MASS:
            ref = vehicle.added_mass.get(a.name) if vehicle is not None else None
            rows.append(
                (
                    a.name,
                    marked(ref, WIDTH["reference"], a.name in overrides),
                    "added",
                    "mass",
                    "-",
                    "-",
                    "-",
                    "-",
                )
            )
        if tuple(rows) != self._rows:  # most redraws (a maneuver edited, a run started) change no cell
            self._rows = tuple(rows)
            row = table.cursor_row
            table.clear()
            for row_cells in rows:
                table.add_row(*row_cells, key=row_cells[0])
            if table.row_count:
                table.move_cursor(row=min(row, table.row_count - 1), scroll=True)
        self.refresh_head(vehicle)
        self.size_detail()
        self.update_detail()

    def name_reference_column(self, word: str) -> None:
        """The vehicle's own values are the ``prior`` of a measured session, else the ``reference``."""
        from rich.text import Text

        table = self.table
        column = list(table.columns.values())[1]
        if str(column.label) != word:
            column.label = Text(word)
            table.refresh()

    def refresh_head(self, vehicle: Vehicle | None = None) -> None:
        ws = self.ws
        if vehicle is None:
            try:
                vehicle = ws.vehicle
            except Exception:  # noqa: BLE001 - the table shows it
                return
        n_over = len(ws.overrides)
        word = ws.reference_word
        head = f"vehicle {vehicle.name}" + (" (the prior; measured logs)" if ws.measured else "")
        if ws.session.vehicle != vehicle.name:  # a path
            head += f" ({ws.session.vehicle})"
        if n_over:
            head += f", {n_over} {word} value{'s' if n_over > 1 else ''} edited (*)"
        if ws.running:
            head += f" - identifying... ({ws.run_status})" if ws.stage == "identify" else " - run in progress"
        elif ws.result is None:
            head += " - press r to identify"
        self.query_one("#parameters-head", Plain).update(head)

    def detail_text(self, name: str | None) -> str:
        """The explanation of row ``name`` (the line(s) under the table)."""
        result = self.ws.result
        text = ""
        term = next((t for t in TERMS if t.name == name), None)
        if term is not None:
            text = f"{name}: {term.dof} {term.equation}, regressor {term.regressor}"
            if result is not None and name in result.identification.coefficients:
                c = result.identification.coefficients[name]
                text += " - identifiable" if c.identifiable else " - not identifiable"
                if c.reason:
                    text += f": {c.reason}"
                elif c.collinear:
                    text += f" (collinear: VIF {c.vif:.3g} > 10, fragile under noise)"
                if c.identified is not None:
                    if c.kept_at_prior:
                        text += (
                            f"; fit {c.identified:.6g}, model {c.model_value:.6g} (the prior, {PRIOR_MARK})"
                        )
                    else:
                        text += f"; identified {c.identified:.6g}"
                    stderr = getattr(c, "stderr", None)
                    ci = getattr(c, "ci95", None)
                    if stderr is not None:
                        text += f", stderr {stderr:.3g}"
                    # the reason may already give the interval ("95 % interval [lo, hi] includes zero")
                    if ci is not None and "interval [" not in (c.reason or ""):
                        text += f", 95 % CI [{ci[0]:.4g}, {ci[1]:.4g}]"
        elif name is not None:
            text = f"{name}: added-mass term (prime), {self.ws.reference_word} only; e edits it"
        return text

    def size_detail(self) -> None:
        """The detail area as tall as the longest row's text needs (at least two lines):
        every text shows whole, and the table keeps one height while the cursor moves."""
        import textwrap

        detail = self.query_one("#parameters-detail", Plain)
        width = self.size.width - 2  # the detail's padding
        if width < 10:
            return
        lines = max(len(textwrap.wrap(self.detail_text(n), width)) for n in ROW_NAMES)
        detail.styles.min_height = max(2, lines)

    def update_detail(self) -> None:
        self.query_one("#parameters-detail", Plain).update(self.detail_text(self.highlighted_name()))
        self.keep_cursor_visible()  # a taller detail area shrinks the table

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        self.update_detail()

    def action_edit(self) -> None:
        name = self.highlighted_name()
        if name is None:
            return
        if any(t.name == name for t in TERMS):
            self.auv.edit_coefficient(name)
        else:
            self.auv.edit_added_mass(name)

    def action_vehicle(self) -> None:
        self.auv.choose_vehicle()
