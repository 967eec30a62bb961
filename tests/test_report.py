"""The text report's plots: the x-y track at equal scales."""

import numpy as np

from auvtui.report import track_plot


class Track:
    """What track_plot reads of a run: x (north), y (east) and a label."""

    def __init__(self, x, y):
        self._data = {"x": np.asarray(x, dtype=float), "y": np.asarray(y, dtype=float)}
        self.label = "circle"

    def __getitem__(self, key):
        return self._data[key]


def test_track_plot_draws_a_circle_round(monkeypatch):
    monkeypatch.setenv("COLUMNS", "60")  # a narrow terminal: the report is a file, as wide as asked
    # a circle of radius 40 m: a character cell is about twice as tall as wide, so a round
    # drawing spans twice as many columns as rows
    a = np.linspace(0.0, 2.0 * np.pi, 400)
    run = Track(100.0 + 40.0 * np.cos(a), 20.0 + 40.0 * np.sin(a))
    text = track_plot(run, run, width=100, height=22)
    lines = text.splitlines()
    assert max(len(line) for line in lines) == 100
    top = next(k for k, line in enumerate(lines) if "┌" in line)
    bottom = next(k for k, line in enumerate(lines) if "└" in line)
    rows = []
    cols: list[int] = []
    for k in range(top + 1, bottom):  # inside the frame: no title, no tick labels
        line = lines[k].replace("xx identified", " " * 13).replace("oo reference", " " * 12)
        hits = [c for c, ch in enumerate(line) if ch in "xo" and c > lines[top].index("┌")]
        if hits:
            rows.append(k)
            cols += hits
    width, height = max(cols) - min(cols) + 1, max(rows) - min(rows) + 1
    assert 1.7 <= width / height <= 2.3, (width, height, text)
