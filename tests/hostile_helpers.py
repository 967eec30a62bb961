"""Files whose text a terminal would obey or Textual would parse: markup and escape
sequences in a session's name, its labels and a log's column names."""

from __future__ import annotations

from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "auvtui" / "examples"
HOSTILE_NAME = "[draft] \x1b]2;pwned\x07 [/]"
HOSTILE_LABEL = "zz [/] \x1b[31m red [b]bold"


def hostile_session(folder: Path) -> Path:
    """A log session whose name, labels and CSV columns hold markup and escape sequences."""
    lines = (EXAMPLES / "trial-logs" / "zigzag-20-20.csv").read_text().splitlines()
    head = next(k for k, line in enumerate(lines) if line.startswith("t,"))
    lines[head] += ",[/],\x1b[2J"
    for k in range(head + 1, len(lines)):
        lines[k] += ",1,2"
    (folder / "bad.csv").write_text("\n".join(lines) + "\n")
    path = folder / "hostile.yaml"
    path.write_text(
        "version: 1\n"
        'name: "[draft] \\e]2;pwned\\a [/]"\n'
        "vehicle: npsauv2\nspeed_kn: 6\ndt: 0.05\n"
        "training:\n"
        '  - {type: log, file: bad.csv, label: "zz [/] \\e[31m red [b]bold", end_s: 30}\n'
        "validation:\n"
        '  - {type: log, file: bad.csv, label: "val [/]", start_s: 30}\n'
        "identification: {derivatives: savgol, savgol_window_s: 1.5, refine: none, solver: ols}\n"
    )
    return path
