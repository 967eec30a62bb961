"""Plots pane: reference vs identified responses of one validation maneuver.

The plots are drawn in a thread worker from series downsampled to the plot's
width (a long validation run has 10^5 samples; a plot at 80 columns shows 80
braille columns of 2 dots), so the UI never waits for them; while a drawing is
under way the status line says so. The x-y track has equal scales (a circle
looks round); the reference is drawn as a line, the identified model with ``x``
markers (readable without colour); ``d`` shows the difference identified -
reference; ``b`` the identified-vs-reference coefficient chart; the ITTC figures of
both models stand next to zigzag and turning-circle plots.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from rich.text import Text
from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, VerticalScroll
from textual.message import Message
from textual.timer import Timer

from ...model.dynamics import TERMS
from ...plotscale import equal_limits
from ..format import PRIOR_MARK, marked
from ..plain import Plain
from .base import Pane

if TYPE_CHECKING:  # pragma: no cover
    from textual_plotext.plot import Plot

    from ...data.record import Record
    from ...evaluate.validate import ValidationResult
    from ...pipeline import PipelineResult
    from ...sim.simulate import SimResult

_deg = np.degrees


def _same(a: np.ndarray) -> np.ndarray:
    return a


# signal key, title, unit, channels (channel, scale, label) drawn from one SimResult
SIGNALS: tuple[tuple[str, str, str, tuple[tuple[str, Any, str], ...]], ...] = (
    ("psi", "heading psi", "deg", (("psi", _deg, "psi"),)),
    ("r", "yaw rate r", "deg/s", (("r", _deg, "r"),)),
    ("v", "sway v", "m/s", (("v", _same, "v"),)),
    ("p", "roll rate p", "deg/s", (("p", _deg, "p"),)),
    ("phi", "roll phi", "deg", (("phi", _deg, "phi"),)),
    ("theta", "pitch theta", "deg", (("theta", _deg, "theta"),)),
    ("q", "pitch rate q", "deg/s", (("q", _deg, "q"),)),
    ("w", "heave w", "m/s", (("w", _same, "w"),)),
    ("z", "depth z", "m", (("z", _same, "z"),)),
    ("rudder", "rudder", "deg", (("dr", _deg, "dr"),)),
    ("stern", "stern plane", "deg", (("ds", _deg, "ds"),)),
    ("bow", "bow plane", "deg", (("db", _deg, "db"),)),
)
SIGNAL_KEYS = tuple(s[0] for s in SIGNALS)

REF_MARKER = "braille"  # a continuous line
ID_MARKER = "x"  # sparse crosses on top: both readable without colour
PRIOR_MARKER = "o"  # against a measured log: the prior (reference) model replayed, rings

ITTC_ROWS = {
    "zigzag": (
        ("1st ovs.", "first_overshoot_deg", "deg"),
        ("2nd ovs.", "second_overshoot_deg", "deg"),
        ("t turn", "initial_turning_time", "s"),
        ("t check", "time_to_check_yaw", "s"),
        ("period", "period", "s"),
    ),
    "turning_circle": (
        ("advance", "advance", "m"),
        ("transfer", "transfer", "m"),
        ("tact. D", "tactical_diameter", "m"),
        ("steady D", "steady_diameter", "m"),
        ("r", "steady_yaw_rate_deg_s", "deg/s"),
        ("drift", "drift_angle_deg", "deg"),
    ),
}


def downsample(n: int, points: int) -> np.ndarray:
    """Indices of at most ``points`` samples spread evenly over ``n`` (ends kept)."""
    if n <= points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max(points, 2)).round().astype(int))


@dataclass
class PlotJob:
    """What one drawing needs, copied out of the app state (the worker reads nothing else)."""

    token: int
    mode: str  # signal / residual / bars
    signal: int
    ref: Any
    ident: Any
    track_size: tuple[int, int]
    main_size: tuple[int, int]
    theme: str
    result: Any = None
    prior: Any = None  # a measured log: the prior model replayed on the log's inputs
    measured: bool = False  # ``ref`` is a measured log (drawn as "meas")
    base: str = ""  # the label of ``ref``: meas, prior (a measured session's vehicle) or ref


def _finite_pairs(x: np.ndarray, y: np.ndarray) -> tuple[list, list]:
    """x, y where both are finite (a log may lack a channel: NaN throughout)."""
    ok = np.isfinite(x) & np.isfinite(y)
    return x[ok].tolist(), y[ok].tolist()


class PlotsDrawn(Message):
    def __init__(self, token: int, track: Text | None, main: Text, points: int) -> None:
        super().__init__()
        self.token = token
        self.track = track
        self.main = main
        self.points = points


def _new_plot(width: int, height: int, theme: str) -> Plot:
    from textual_plotext.plot import Plot

    plt = Plot()
    plt.plotsize(width, height)
    plt._set_size(width, height)
    plt.theme(theme)
    return plt


def draw_track(job: PlotJob) -> tuple[Text, int]:
    width, height = job.track_size
    plt = _new_plot(width, height, job.theme)
    ref, ident = job.ref, job.ident
    cols = max(width - 9, 4)
    rows = max(height - 4, 2)
    idx = downsample(len(ref.t), 2 * cols)
    ys, xs = ref["x"][idx], ref["y"][idx]
    all_x, all_y = [xs], [ys]
    px, py = _finite_pairs(xs, ys)
    points = len(px)
    if px:
        plt.plot(px, py, label=job.base or ("meas" if job.measured else "ref"), marker=REF_MARKER)
    for run, label, marker in ((ident, "id", ID_MARKER), (job.prior, "prior", PRIOR_MARKER)):
        if run is None:
            continue
        jdx = downsample(len(run.t), max(cols // 2, 8))
        ix, iy = run["y"][jdx], run["x"][jdx]
        fx, fy = _finite_pairs(ix, iy)
        if fx:
            plt.scatter(fx, fy, label=label, marker=marker)
        all_x.append(ix)
        all_y.append(iy)
        points += len(fx)
    (xa, xb), (ya, yb) = equal_limits(np.concatenate(all_x), np.concatenate(all_y), cols, rows)
    plt.xlim(xa, xb)
    plt.ylim(ya, yb)
    plt.title("x-y track (m)")
    plt.xlabel("y east")
    return Text.from_ansi(plt.build()), points


def draw_signal(job: PlotJob) -> tuple[Text, int]:
    width, height = job.main_size
    plt = _new_plot(width, height, job.theme)
    _, title, unit, curves = SIGNALS[job.signal]
    ref, ident = job.ref, job.ident
    cols = max(width - 9, 4)
    idx = downsample(len(ref.t), 2 * cols)
    t = ref.t[idx]
    points = 0
    base = job.base or ("meas" if job.measured else "ref")
    models = [
        (run, label, marker)
        for run, label, marker in (
            (ident, "id", ID_MARKER),
            (job.prior, "prior", PRIOR_MARKER),
        )
        if run is not None
    ]
    residual = job.mode == "residual" and bool(models)
    for channel, scale, _name in curves:
        r = scale(ref[channel])
        if residual:
            for k, (run, label, marker) in enumerate(models):
                n = min(len(ref.t), len(run.t))
                jdx = idx[idx < n] if k == 0 else downsample(n, max(cols // 2, 8))
                diff = scale(run[channel][:n]) - r[:n]
                x, y = _finite_pairs(ref.t[jdx], diff[jdx])
                if not x:
                    continue
                if k == 0:
                    plt.plot(x, y, label=f"{label} - {base}", marker=REF_MARKER)
                else:
                    plt.scatter(x, y, label=f"{label} - {base}", marker=marker)
                points += len(x)
            continue
        x, y = _finite_pairs(t, r[idx])
        if x:
            plt.plot(x, y, label=base, marker=REF_MARKER)
        points += len(x)
        for run, label, marker in models:
            jdx = downsample(len(run.t), max(cols // 2, 8))
            x, y = _finite_pairs(run.t[jdx], scale(run[channel])[jdx])
            if x:
                plt.scatter(x, y, label=label, marker=marker)
            points += len(x)
    if not points:
        return Text(f"{title}: not in this log"), 0
    plt.title(f"{'difference ' if residual else ''}{title} ({unit})")
    plt.xlabel("t (s)")
    return Text.from_ansi(plt.build()), points


def bar_chart(result: PipelineResult, width: int, word: str = "ref") -> Text:
    """Identified against reference for every fitted coefficient: two bars each
    (reference ``#``, identified ``=``: the value the identified model holds, marked
    ``p`` when that is the prior), scaled per equation, negative to the left."""
    coefs = result.identification.coefficients
    half = max((width - 36) // 2, 4)
    prior = any(c.kept_at_prior for c in coefs.values())
    lines = [f"{'':6}{'-' * half}0{'-' * half} {word} # id =" + (f" ({PRIOR_MARK}: prior)" if prior else "")]
    for dof in dict.fromkeys(t.dof for t in TERMS):
        names = [t.name for t in TERMS if t.dof == dof and t.name in coefs]
        if not names:
            continue
        values = [
            abs(v)
            for n in names
            for v in (coefs[n].reference, coefs[n].model_value)
            if v is not None and math.isfinite(v)
        ]
        top = max(values, default=0.0) or 1.0
        for name in names:
            c = coefs[name]
            # "id": the value the identified model holds ("p": the prior, the fit not kept)
            for label, value, ch in ((word, c.reference, "#"), ("id", c.model_value, "=")):
                if value is None or not math.isfinite(value):
                    body = " " * half + "|" + " " * half
                    num = "-"
                else:
                    n = int(round(abs(value) / top * half))
                    left = (" " * (half - n) + ch * n) if value < 0 else " " * half
                    right = (ch * n + " " * (half - n)) if value > 0 else " " * half
                    body = left + "|" + right
                    num = marked(value, 9, label == "id" and c.kept_at_prior, char=PRIOR_MARK)
                flag = "" if label == word or c.identifiable else " not ident."
                lines.append(f"{name if label == word else '':6}{body} {label:{len(word)}} {num}{flag}")
    return Text("\n".join(lines))


def ittc_text(kind: str, ref: dict, ident: dict | None) -> str:
    rows = ITTC_ROWS.get(kind)
    if not rows:
        return ""
    out = [f"{'ITTC':12}{'ref':>6} {'id':>6}"]
    for label, key, unit in rows:
        a = ref.get(key)
        b = ident.get(key) if ident else None
        fa = "-" if a is None else f"{a:.3g}"
        fb = "-" if b is None else f"{b:.3g}"
        out.append(f"{(label + ' ' + unit):12}{fa:>6} {fb:>6}")
    return "\n".join(out)


def log_fit_text(check: ValidationResult) -> str:
    """Fit % against a measured log of the identified and the prior model, next to the plot."""
    names = list(dict.fromkeys([*check.fit_pct, *check.fit_prior_pct]))
    if not names:
        return ""
    out = [f"{'fit %':12}{'id':>6} {'prior':>6}"]
    for name in names:
        a, b = check.fit_pct.get(name), check.fit_prior_pct.get(name)
        fa = "-" if a is None or not math.isfinite(a) else f"{a:.1f}"
        fb = "-" if b is None or not math.isfinite(b) else f"{b:.1f}"
        out.append(f"{name:12}{fa:>6} {fb:>6}")
    return "\n".join(out)


class PlotsPane(Pane):
    pane_id = "plots"
    title = "4 Plots"
    help = (
        "the validation maneuvers flown by the reference model and the identified one: the "
        "x-y track (equal scales), one signal at a time ({plots.signal}: psi, r, v, p, phi, theta, q, w, z "
        "and each surface), the difference identified - reference ({plots.residual}), the coefficient chart "
        "({plots.bars}), and the ITTC figures of both models next to zigzag and turning-circle plots. "
        "Reference: a line; identified: x markers. Against a measured log: the measurement (meas) "
        "as the line, the identified model as x, the prior (the vehicle the session starts from) as o."
    )

    BINDINGS = [
        Binding("s", "next_signal", "Signal", id="plots.signal", tooltip="next signal"),
        Binding("m", "next_maneuver", "Maneuver", id="plots.maneuver", tooltip="next validation maneuver"),
        Binding(
            "d", "residual", "Diff", id="plots.residual", tooltip="difference identified - reference on / off"
        ),
        Binding(
            "b",
            "bars",
            "Coefs",
            id="plots.bars",
            tooltip="identified-vs-reference coefficient chart on / off",
        ),
    ]

    can_focus = True
    signal_index = 0
    maneuver_index = 0
    mode = "signal"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.token = 0
        self.drawing = False
        self.last_points = 0
        self._pending_resize: Timer | None = None
        self.stale = False  # the workspace changed while the pane was hidden
        self._drawn_size: tuple[int, int] | None = None  # the pane's size at the last drawing

    def compose(self) -> ComposeResult:
        yield Plain("", id="plots-status", classes="pane-status")
        with Horizontal(id="plots-row"):
            yield Plain("", id="plot-track", classes="plot-view")
            yield Plain("", id="plot-signal", classes="plot-view")
            yield Plain("", id="ittc-table")
        with VerticalScroll(id="bars-view"):
            yield Plain("", id="bars-chart")

    def on_mount(self) -> None:
        self.query_one("#bars-view").display = False
        self.refresh_view()

    def on_show(self) -> None:
        if self.stale:
            self.refresh_view()

    def shown(self) -> bool:
        """Whether the pane is on screen (at 80x24 only the active pane is; before the
        first layout it has no size): a hidden pane draws nothing until it is shown."""
        if not self.size.width:
            return False
        node: Any = self
        while node is not None and node is not self.screen:
            if not node.display:
                return False
            node = node.parent
        return True

    def on_resize(self) -> None:
        if self._pending_resize is not None:
            self._pending_resize.stop()
        self._pending_resize = self.set_timer(0.15, self._resized)

    def _resized(self) -> None:
        self._pending_resize = None
        if not self.stale and (self.size.width, self.size.height) == self._drawn_size:
            return  # shown again at the size it was drawn at (on_show has redrawn it)
        self.refresh_view()

    @property
    def busy(self) -> bool:
        """A drawing is due (a resize waits 0.15 s for the size to settle) or under way."""
        return self._pending_resize is not None or self.drawing

    def focus_main(self) -> None:
        self.focus()

    def runs(self) -> list[tuple[str, Any, Any, Any, Any]]:
        """(label, reference run or measured Record, identified run or None,
        ValidationResult or None, prior replay or None) per validation entry (a log:
        per segment)."""
        ws = self.ws
        if ws.result is not None:
            return [(v.maneuver, v.reference, v.identified, v, v.prior) for v in ws.result.validation]
        out = []
        for r in ws.reference_sims:
            if getattr(r, "measured", False):  # a log: measured, with the prior replayed
                out.append((r.maneuver, r.reference, None, r, r.prior))
            else:
                out.append((r.label, r, None, None, None))
        return out

    def plot_theme(self) -> str:
        theme = self.app.theme
        return "textual-dark" if theme == "textual-dark" else "clear"

    def refresh_view(self) -> None:
        ws = self.ws
        runs = self.runs()
        status = self.query_one("#plots-status", Plain)
        track = self.query_one("#plot-track", Plain)
        signal = self.query_one("#plot-signal", Plain)
        ittc = self.query_one("#ittc-table", Plain)
        bars = self.query_one("#bars-view")
        self.token += 1
        self.drawing = False  # a drawing under way is for an older token: dropped
        self.stale = not self.shown()
        if self.stale:
            return
        if self.mode == "bars":
            self.query_one("#plots-row").display = False
            bars.display = True
            if ws.result is None:
                self.query_one("#bars-chart", Plain).update(
                    "no identified coefficients yet: press r to run the identification"
                )
            else:
                short = "prior" if ws.measured else "ref"
                self.query_one("#bars-chart", Plain).update(bar_chart(ws.result, self.size.width, short))
            status.update(f"coefficients: identified vs {ws.reference_word} (b: back to the plots)")
            return
        self.query_one("#plots-row").display = True
        bars.display = False
        if not runs:
            if ws.reference_error:
                status.update(f"reference simulation failed: {ws.reference_error}")
            elif not ws.session.validation:
                status.update("no validation maneuvers: add one in the Maneuvers pane (2)")
            elif not ws.simulator_ready:
                status.update("preparing the simulator (first run only)...")
            else:
                status.update("simulating the validation maneuvers...")
            for view in (track, signal):
                view.update("")
            ittc.update("")
            return
        self.maneuver_index %= len(runs)
        self.signal_index %= len(SIGNALS)
        label, ref, ident, check, prior = runs[self.maneuver_index]
        measured = bool(check is not None and check.measured)
        title = SIGNALS[self.signal_index][1]
        if measured:
            what = (
                "measured vs identified (x) vs prior (o)"
                if ident is not None
                else ("measured vs prior (o) (r: identify)")
            )
            if self.mode == "residual":
                what = "difference from measured: id, prior (o)"
            if check.error or check.prior_error:
                what += "; " + "; ".join(e for e in (check.error, check.prior_error) if e)
        else:
            word = "prior" if ws.measured else "ref"  # a measured session's vehicle is the prior
            what = f"{word} vs identified" if ident is not None else f"{ws.reference_word} only (r: identify)"
            if self.mode == "residual":
                what = (
                    f"difference id - {word}"
                    if ident is not None
                    else f"{ws.reference_word} only (r: identify)"
                )
        status.update(f"{label} ({self.maneuver_index + 1}/{len(runs)}) {title}: {what}")
        kind = getattr(ref.maneuver, "type", "")
        figures = ""
        if measured:
            figures = log_fit_text(check)
        elif kind in ITTC_ROWS:
            from ...evaluate.validate import ittc_figures

            ref_fig = check.ittc_reference if check is not None else ittc_figures(ref)
            id_fig = check.ittc_identified if check is not None else None
            figures = ittc_text(kind, ref_fig, id_fig)
        ittc.update(figures)
        ittc.display = bool(figures)
        self.drawing = True
        self.app.call_after_refresh(self._start_drawing, self.token, ref, ident, prior, measured)

    def _start_drawing(
        self,
        token: int,
        ref: SimResult | Record,
        ident: SimResult | Record | None,
        prior: SimResult | Record | None = None,
        measured: bool = False,
    ) -> None:
        if token != self.token:
            return
        self._drawn_size = (self.size.width, self.size.height)
        track = self.query_one("#plot-track", Plain)
        signal = self.query_one("#plot-signal", Plain)

        def size(w: Plain) -> tuple[int, int]:
            return max(w.content_size.width, 10), max(w.content_size.height, 5)

        job = PlotJob(
            token,
            self.mode,
            self.signal_index,
            ref,
            ident,
            size(track),
            size(signal),
            self.plot_theme(),
            prior=prior,
            measured=measured,
            base="meas" if measured else ("prior" if self.ws.measured else "ref"),
        )
        if not self.last_points:
            track.update("drawing...")
            signal.update("drawing...")
        self.draw_worker(job)

    @work(thread=True, exclusive=True, exit_on_error=False, group="plots")
    def draw_worker(self, job: PlotJob) -> None:
        try:
            track, n1 = draw_track(job)
            main, n2 = draw_signal(job)
        except Exception as exc:  # noqa: BLE001 - shown in place of the plot
            self.post_message(PlotsDrawn(job.token, None, Text(f"plot failed: {exc}"), 0))
            return
        self.post_message(PlotsDrawn(job.token, track, main, n1 + n2))

    def on_plots_drawn(self, message: PlotsDrawn) -> None:
        if message.token != self.token:
            return
        self.drawing = False
        self.last_points = message.points
        if message.track is not None:
            self.query_one("#plot-track", Plain).update(message.track)
        self.query_one("#plot-signal", Plain).update(message.main)

    def action_next_signal(self) -> None:
        self.signal_index = (self.signal_index + 1) % len(SIGNALS)
        if self.mode == "bars":
            self.mode = "signal"
        self.refresh_view()

    def action_next_maneuver(self) -> None:
        n = max(1, len(self.runs()))
        self.maneuver_index = (self.maneuver_index + 1) % n
        if self.mode == "bars":
            self.mode = "signal"
        self.refresh_view()

    def action_residual(self) -> None:
        self.mode = "signal" if self.mode == "residual" else "residual"
        self.refresh_view()

    def action_bars(self) -> None:
        self.mode = "signal" if self.mode == "bars" else "bars"
        self.refresh_view()
