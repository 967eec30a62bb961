"""Full-screen overlays: help (built from the bindings), run history, run comparison."""

from __future__ import annotations

from typing import TYPE_CHECKING

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical, VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import DataTable

from .footer import KeyFooter
from .format import PRIOR_MARK, fit_number, marked
from .plain import Plain, PlainTable
from .state.runs import RunRecord, compare_runs, settings_diff, shown_setting
from .typeahead import OpensForKeys

if TYPE_CHECKING:  # pragma: no cover
    from typing import Any

    from textual.app import App
    from textual.dom import DOMNode

    from .panes.base import Pane

GENERAL_HELP = (
    "Dialogs: tab / shift+tab move between fields, enter accepts (or opens a select), "
    "left / right move between the buttons, escape cancels and leaves everything as it was.\n"
    "Below 160x48 one pane shows at a time (keys 1-4); from 160x48 the four share the screen.\n"
    "Every action is also in the command palette (ctrl+p); escape closes any overlay."
)


def key_text(app: App[Any], binding: Binding) -> str:
    try:
        return app.get_key_display(binding)
    except Exception:  # noqa: BLE001 - an older Textual
        return binding.key_display or binding.key


def binding_keys(app: App[Any], node: DOMNode) -> dict[str, list[str]]:
    """Binding id (or action) -> the keys ``node`` has for it now (a keymap may have
    remapped them)."""
    keys: dict[str, list[str]] = {}
    bindings_map = node._bindings.copy()
    if app._keymap:
        bindings_map.apply_keymap(app._keymap)
    for bindings in bindings_map.key_to_bindings.values():
        for b in bindings:
            shown = key_text(app, b)
            ident = b.id or b.action
            if shown not in keys.setdefault(ident, []):
                keys[ident].append(shown)
    return keys


def pane_help(app: App[Any], pane: Pane) -> str:
    """``pane.help`` with each ``{binding.id}`` replaced by that binding's keys now
    ("enter or e"), so the words never name a key the pane does not have."""
    text = pane.help
    for ident, shown in binding_keys(app, pane).items():
        text = text.replace("{" + ident + "}", " or ".join(shown))
    return text


def binding_lines(app: App[Any], node: DOMNode) -> list[str]:
    """One line per binding of ``node`` with a description, in the order of its
    class's BINDINGS, with the keys it has now (a keymap may have remapped them)."""
    keys = binding_keys(app, node)
    out = []
    seen = set()
    for b in type(node).BINDINGS:
        if not isinstance(b, Binding):  # a (key, action) tuple: no description to show
            continue
        ident = b.id or b.action
        if not b.description or ident in seen:
            continue
        seen.add(ident)
        shown = "/".join(dict.fromkeys(keys.get(ident) or [key_text(app, b)]))
        out.append(f"  {shown:>8}  {b.tooltip or b.description}")
    return out


def help_text(app: App[Any], pane: Pane) -> str:
    """The help of ``pane``: what it is for, its keys, then the global keys (all
    read from the bindings, so a remapped key shows as remapped)."""
    parts = [f"{pane.title.split(' ', 1)[-1]} pane: {pane_help(app, pane)}", ""]
    own = binding_lines(app, pane)
    if own:
        parts += ["Keys of this pane:", *own, ""]
    parts += ["Keys everywhere:", *binding_lines(app, app), "", GENERAL_HELP]
    return "\n".join(parts)


class OverlayScreen(OpensForKeys, ModalScreen):
    """Escape (or q) closes the overlay."""

    BINDINGS = [
        Binding("escape", "close", "Close", id="overlay.close"),
        Binding("q", "close", "Close", id="overlay.q", show=False),
    ]

    def action_close(self) -> None:
        self.dismiss(None)


class HelpScreen(OverlayScreen):
    """The keys of the current pane and the global ones."""

    BINDINGS = OverlayScreen.BINDINGS + [
        Binding("question_mark,f1", "close", "Close", id="help.close", show=False)
    ]

    def __init__(self, text: str) -> None:
        super().__init__()
        self.text = text

    def compose(self) -> ComposeResult:
        with Vertical(classes="overlay"):
            yield Plain("Help: up/down and PageUp/PageDown scroll, escape closes", classes="dialog-title")
            with VerticalScroll(id="help-scroll"):
                yield Plain(self.text, id="help-text")
        yield KeyFooter()

    def on_mount(self) -> None:
        self.query_one("#help-scroll").focus()


class TrustScreen(OverlayScreen):
    """How far to trust the shown run: the adequacy tests, the candidate models compared on
    held-out data, every warning (scrolls)."""

    def __init__(self, title: str, text: str) -> None:
        super().__init__()
        self.title_text, self.text = title, text

    def compose(self) -> ComposeResult:
        with Vertical(classes="overlay"):
            yield Plain(self.title_text, classes="dialog-title")
            with VerticalScroll(id="trust-scroll"):
                yield Plain(self.text, id="trust-text")
        yield KeyFooter()

    def on_mount(self) -> None:
        self.query_one("#trust-scroll").focus()


def run_row(run: RunRecord, before: RunRecord | None = None) -> tuple[str, ...]:
    """The history row of ``run``: its settings, figures and what changed since ``before``
    (the run before it): every setting that differs, by name."""
    worst = run.worst_error()
    fit = run.mean_fit("psi")
    s = run.settings
    changed = "-" if before is None else (", ".join(k for k, _, _ in settings_diff(before, run)) or "same")
    return (
        str(run.number),
        str(s.get("solver")),
        str(s.get("derivatives")),
        str(s.get("refine", "-")),
        f"{fit_number(worst[0], 5)} {worst[1]}" if worst else "-",
        "-" if fit is None else f"{fit:.2f}",
        changed,
    )


HISTORY_COLUMNS = (
    ("", 1),
    ("run", 3),
    ("solver", 8),
    ("deriv.", 7),
    ("refine", 12),
    ("worst err %", 11),
    ("psi fit", 7),
    ("changed", 40),
)


def run_detail(run: RunRecord, before: RunRecord | None) -> str:
    """The lines under the history table: when the run finished and how long it took, its
    settings, and each setting that differs from the run before (values)."""
    s = run.settings
    head = f"run {run.number}: {run.short_time()} UTC, {run.seconds:.1f} s; " + ", ".join(
        f"{k} {shown_setting(k, s[k])}"
        for k in ("solver", "derivatives", "refine", "C", "epsilon", "dt", "measurement")
        if k in s
    )
    if before is None:
        return head
    diff = settings_diff(before, run)
    if not diff:
        return head + f"\nsame settings as run {before.number}"
    return head + f"\nsince run {before.number}: " + "; ".join(f"{k} {a} -> {b}" for k, a, b in diff)


class HistoryScreen(OverlayScreen):
    """Every finished run of the session; pick two to compare."""

    BINDINGS = OverlayScreen.BINDINGS + [
        Binding("space", "mark", "Mark", id="history.mark"),
        Binding("enter", "compare", "Compare", id="history.compare", priority=True),
        Binding(
            "v",
            "view",
            "View",
            id="history.view",
            tooltip="show the highlighted run in the panes (x exports it)",
        ),
    ]

    def __init__(self, runs: list[RunRecord]) -> None:
        super().__init__()
        self.runs = runs
        self.marked: list[int] = []

    def compose(self) -> ComposeResult:
        with Vertical(classes="overlay"):
            yield Plain(
                "Run history: space marks two runs, enter compares them (or the highlighted run "
                "with the one before it), v shows a run in the panes",
                classes="dialog-title",
            )
            table: DataTable[str] = PlainTable(id="history-table", cursor_type="row", zebra_stripes=True)
            for label, width in HISTORY_COLUMNS:
                table.add_column(label, width=width)
            yield table
            yield Plain("", id="history-detail", classes="history-detail")
            yield Plain("", id="history-status", classes="dialog-error")
        yield KeyFooter()

    def on_mount(self) -> None:
        self.fill()
        table = self.query_one(DataTable)
        if table.row_count:
            table.move_cursor(row=table.row_count - 1)
        table.focus()

    def fill(self) -> None:
        table = self.query_one(DataTable)
        row = table.cursor_row
        table.clear()
        for k, run in enumerate(self.runs):
            mark = "x" if run.number in self.marked else " "
            table.add_row(mark, *run_row(run, self.runs[k - 1] if k else None), key=str(run.number))
        if table.row_count:
            table.move_cursor(row=min(max(row, 0), table.row_count - 1))
        self.show_detail()

    def show_detail(self) -> None:
        run = self.highlighted()
        text = ""
        if run is not None:
            k = self.runs.index(run)
            text = run_detail(run, self.runs[k - 1] if k else None)
        self.query_one("#history-detail", Plain).update(text)

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        self.show_detail()

    def highlighted(self) -> RunRecord | None:
        table = self.query_one(DataTable)
        if not table.row_count:
            return None
        return self.runs[min(table.cursor_row, len(self.runs) - 1)]

    def action_mark(self) -> None:
        run = self.highlighted()
        if run is None:
            return
        if run.number in self.marked:
            self.marked.remove(run.number)
        else:
            self.marked.append(run.number)
            self.marked = self.marked[-2:]
        self.fill()

    def pair(self) -> tuple[RunRecord, RunRecord] | None:
        by_number = {r.number: r for r in self.runs}
        if len(self.marked) == 2:
            a, b = sorted(self.marked)
            return by_number[a], by_number[b]
        run = self.highlighted()
        if run is None:
            return None
        k = self.runs.index(run)
        if k == 0:
            return None
        return self.runs[k - 1], run

    def action_view(self) -> None:
        run = self.highlighted()
        if run is None:
            return
        self.dismiss(None)
        self.app.view_run(run.number)  # type: ignore[attr-defined]

    def action_compare(self) -> None:
        pair = self.pair()
        status = self.query_one("#history-status", Plain)
        if pair is None:
            status.update("two runs are needed: run again (r) with other settings, then compare")
            status.add_class("-shown")
            return
        self.app.push_screen(CompareScreen(*pair))


def compare_title(a: RunRecord, b: RunRecord) -> str:
    """What the comparison is of, and every setting in which the two runs differ
    (``refine auto vs none``): the first line of the screen, always in view."""
    diff = settings_diff(a, b)
    head = f"A = run {a.number}, B = run {b.number}: "
    if not diff:
        return head + "the same settings"
    return head + "; ".join(f"{k} {va} vs {vb}" for k, va, vb in diff)


COMPARE_COLUMNS = (
    ("", 11),
    ("reference", 9),
    ("A", 9),
    ("B", 9),
    ("B - A", 9),
    ("A err %", 7),
    ("B err %", 7),
)


class CompareScreen(OverlayScreen):
    """Two runs side by side. The settings that differ head the screen (always in view);
    one scrolling table holds them again row by row, then the coefficients with their
    difference, then the validation fits of both runs."""

    def __init__(self, a: RunRecord, b: RunRecord) -> None:
        super().__init__()
        self.a, self.b = a, b

    def compose(self) -> ComposeResult:
        with Vertical(classes="overlay"):
            yield Plain(compare_title(self.a, self.b), id="compare-title", classes="compare-title")
            table: DataTable[str] = PlainTable(id="compare-table", cursor_type="row", zebra_stripes=True)
            measured = any(r.settings.get("measured") for r in (self.a, self.b))
            for label, width in COMPARE_COLUMNS:
                table.add_column("prior" if measured and label == "reference" else label, width=width)
            yield table
            yield Plain("", id="compare-fits", classes="compare-fits")
        yield KeyFooter()

    def on_mount(self) -> None:
        a, b = self.a, self.b
        rows, fits = compare_runs(a, b)
        table = self.query_one(DataTable)
        for k, va, vb in settings_diff(a, b):
            table.add_row(k, "setting", va, vb, "", "", "", key=f"setting:{k}")
        for r in rows:
            ca, cb = a.coefficients.get(r.name, {}), b.coefficients.get(r.name, {})
            ea, eb = ca.get("error_pct"), cb.get("error_pct")
            table.add_row(
                r.name,
                fit_number(r.reference, 9),
                marked(r.a, 9, bool(ca.get("kept_at_prior")), char=PRIOR_MARK),
                marked(r.b, 9, bool(cb.get("kept_at_prior")), char=PRIOR_MARK),
                fit_number(r.difference, 9),
                fit_number(ea, 7),
                fit_number(eb, 7),
                key=r.name,
            )
        labels = list(dict.fromkeys(label for label, *_ in fits))
        for label, signal, fa, fb in fits:
            number = labels.index(label) + 1
            diff = None if fa is None or fb is None else fb - fa
            table.add_row(
                f"fit {signal} {number}",
                "fit %",
                _pct(fa),
                _pct(fb),
                fit_number(diff, 9),
                "",
                "",
                key=f"fit:{number}:{signal}",
            )
        self.query_one("#compare-fits", Plain).update(fits_text(a, b, labels))
        table.focus()


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"


def fits_text(a: RunRecord, b: RunRecord, labels: list[str]) -> str:
    """Under the table: which validation maneuver each fit row's number is, the errors of
    models that failed, and the mark of a value kept at the prior."""
    lines = []
    if labels:
        lines.append("fit % rows: " + "; ".join(f"{k + 1} {label}" for k, label in enumerate(labels)))
    else:
        lines.append("no validation maneuvers")
    for name, run in (("A", a), ("B", b)):
        for label, fit in run.fits.items():
            if "error" in fit:
                lines.append(f"{name} {label}: {fit['error']}")
    if any(c.get("kept_at_prior") for run in (a, b) for c in run.coefficients.values()):
        lines.append(f"{PRIOR_MARK}: the model keeps the prior's value (the fit was not kept)")
    return "\n".join(lines)
