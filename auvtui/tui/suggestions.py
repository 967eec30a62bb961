"""The suggestion overlay: the maneuver designer (:mod:`auvtui.suggest`) scored on the
latest run, its ranked candidates in a table; ``a`` (or enter) adds the highlighted one
to the training maneuvers. The scoring runs in a worker thread; escape closes."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.widgets import DataTable, Static

from .footer import KeyFooter
from .screens import OverlayScreen

if TYPE_CHECKING:  # pragma: no cover
    from ..model.maneuvers import Maneuver
    from ..suggest import DesignResult

COLUMNS = (("rank", 4), ("maneuver", 40), ("D gain", 7), ("width x", 7), ("dz m", 5), ("pitch", 5))


class SuggestScreen(OverlayScreen):
    """Ranked suggestions; ``compute()`` gives the DesignResult (called in a thread),
    ``add(maneuver)`` adds one to the training maneuvers (an error text or None)."""

    BINDINGS = OverlayScreen.BINDINGS + [
        Binding("a,enter", "add", "Add as training", id="suggest.add", priority=True),
    ]

    def __init__(self, compute: Callable[[], DesignResult], add: Callable[[Maneuver], str | None]) -> None:
        super().__init__()
        self.compute = compute
        self.add = add
        self.design: DesignResult | None = None

    def compose(self) -> ComposeResult:
        with Vertical(classes="overlay"):
            yield Static(
                "What to fly next: a (or enter) adds the highlighted maneuver to training, escape closes",
                classes="dialog-title",
            )
            yield Static("scoring the candidate maneuvers...", id="suggest-status", markup=False)
            table: DataTable[str] = DataTable(id="suggest-table", cursor_type="row", zebra_stripes=True)
            for label, width in COLUMNS:
                table.add_column(label, width=width)
            yield table
        yield KeyFooter()

    def on_mount(self) -> None:
        self.query_one(DataTable).focus()
        self.run_worker(self._work, thread=True, exclusive=True)

    def _work(self) -> None:
        try:
            design = self.compute()
        except Exception as exc:  # noqa: BLE001 - shown in the overlay, never a traceback
            self.app.call_from_thread(self._failed, f"{type(exc).__name__}: {exc}")
            return
        self.app.call_from_thread(self.show, design)

    def _failed(self, message: str) -> None:
        self.query_one("#suggest-status", Static).update(f"the design failed: {message}")

    def show(self, design: DesignResult) -> None:
        self.design = design
        crit = f"A-optimal on {', '.join(design.focus)}" if design.focus else "D-optimal"
        self.query_one("#suggest-status", Static).update(
            f"{crit}: {design.candidates} candidates of {design.limits.duration_s:g} s, "
            f"{len(design.ranked)} within the limits ({design.seconds:.1f} s); width x: median "
            "after / before 95 % width"
        )
        table = self.query_one(DataTable)
        table.clear()
        for k, s in enumerate(design.ranked, 1):
            table.add_row(
                str(k),
                s.maneuver.label(),
                f"{s.d_gain:.2f}",
                f"{s.median_ratio:.3f}",
                f"{s.flight.depth_change_m:.1f}",
                f"{s.flight.pitch_deg:.1f}",
                key=str(k),
            )

    def action_add(self) -> None:
        table = self.query_one(DataTable)
        if self.design is None or not table.row_count:
            return
        m = self.design.ranked[table.cursor_row].maneuver
        error = self.add(m)
        if error:
            self.notify(error, severity="error", timeout=10)
        else:
            self.notify(f"added to training: {m.label()} (r runs again)")
