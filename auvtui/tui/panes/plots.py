"""Plots pane: reference vs identified responses of one validation maneuver."""

from __future__ import annotations

import numpy as np
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.widgets import Static
from textual_plotext import PlotextPlot

from .base import Pane

# signal key, title, unit, (channel, scale, label) per curve from one SimResult
SIGNALS = (
    ("psi", "heading psi", "deg", (("psi", np.degrees, "psi"),)),
    ("rudder", "rudder", "deg", (("cmd_rudder", np.degrees, "command"), ("dr", np.degrees, "dr"))),
    ("r", "yaw rate r", "deg/s", (("r", np.degrees, "r"),)),
    ("v", "sway v", "m/s", (("v", lambda a: a, "v"),)),
)


class PlotsPane(Pane):
    pane_id = "plots"
    title = "4 Plots"

    BINDINGS = [
        Binding("s", "next_signal", "Signal", id="plots.signal"),
        Binding("m", "next_maneuver", "Maneuver", id="plots.maneuver"),
    ]

    can_focus = True
    signal_index = 0
    maneuver_index = 0

    def compose(self) -> ComposeResult:
        yield Static("", id="plots-status", classes="pane-status", markup=False)
        with Horizontal(id="plots-row"):
            yield PlotextPlot(id="plot-track")
            yield PlotextPlot(id="plot-signal")

    def on_mount(self) -> None:
        self.refresh_view()

    def focus_main(self) -> None:
        self.focus()

    def runs(self) -> list[tuple[str, object, object | None]]:
        """(label, reference SimResult, identified SimResult or None) per validation maneuver."""
        app = self.app
        if app.result is not None:
            return [(v.maneuver, v.reference, v.identified) for v in app.result.validation]
        return [(r.label, r, None) for r in app.reference_sims]

    def refresh_view(self) -> None:
        app = self.app
        runs = self.runs()
        status = self.query_one("#plots-status", Static)
        track = self.query_one("#plot-track", PlotextPlot)
        signal = self.query_one("#plot-signal", PlotextPlot)
        for plot in (track, signal):
            plot.plt.clear_figure()
        if not runs:
            if app.reference_error:
                status.update(f"reference simulation failed: {app.reference_error}")
            elif not app.session.validation:
                status.update("no validation maneuvers: add one in the Maneuvers pane (2)")
            else:
                status.update("simulating the validation maneuvers... press r to run identification")
            for plot in (track, signal):
                plot.refresh()
            return
        self.maneuver_index %= len(runs)
        self.signal_index %= len(SIGNALS)
        label, ref, ident = runs[self.maneuver_index]
        key, title, unit, curves = SIGNALS[self.signal_index]
        # one line at 80 columns; the footer shows the keys (s signal, m maneuver)
        what = "reference vs identified" if ident is not None else "reference only (r: identify)"
        status.update(f"{label} ({self.maneuver_index + 1}/{len(runs)}) {title}: {what}")
        plt = track.plt
        plt.title("track x-y (m)")
        plt.plot(ref["y"].tolist(), ref["x"].tolist(), label="reference", marker="braille")
        if ident is not None:
            plt.plot(ident["y"].tolist(), ident["x"].tolist(), label="identified", marker="braille")
        plt.xlabel("y east")
        plt = signal.plt
        plt.title(f"{title} ({unit})")
        t = ref.t.tolist()
        for channel, scale, name in curves:
            plt.plot(t, scale(ref[channel]).tolist(), label=f"{name} ref", marker="braille")
            if ident is not None:
                plt.plot(ident.t.tolist(), scale(ident[channel]).tolist(), label=f"{name} id",
                         marker="braille")
        plt.xlabel("t (s)")
        for plot in (track, signal):
            plot.refresh()

    def action_next_signal(self) -> None:
        self.signal_index = (self.signal_index + 1) % len(SIGNALS)
        self.refresh_view()

    def action_next_maneuver(self) -> None:
        n = max(1, len(self.runs()))
        self.maneuver_index = (self.maneuver_index + 1) % n
        self.refresh_view()
