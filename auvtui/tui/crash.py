"""What the TUI does when a bug escapes: keep the user's work, write a crash log, say where.

Textual stops the app on an unhandled exception and restores the terminal; before that,
:func:`keep_work` writes the unsaved session to its recovery file and the run history to
its file (each step on its own, so one failing never stops the next), and
:func:`write_crash_log` puts the traceback in a file of the state folder. The app then
prints one line naming both instead of a screenful of traceback (``AUVTUI_DEBUG=1``
prints the traceback too) and exits 1."""

from __future__ import annotations

import os
import platform
import sys
import traceback
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

CRASH_EXIT = 1


def crash_log_path(folder: Path, now: datetime | None = None) -> Path:
    stamp = (now or datetime.now(UTC)).strftime("%Y%m%d-%H%M%S")
    return folder / f"crash-{stamp}-{os.getpid()}.log"


def write_crash_log(error: BaseException, folder: Path, context: dict[str, Any]) -> Path | None:
    """The traceback of ``error`` and what the app was doing, in a new file of ``folder``;
    its path, or None when nothing could be written (the one-line message says so)."""
    from .. import __version__

    lines = [
        f"auvtui {__version__} crashed at {datetime.now(UTC):%Y-%m-%dT%H:%M:%SZ}",
        f"python {platform.python_version()} on {platform.platform()}",
    ]
    lines += [f"{key}: {value}" for key, value in context.items()]
    lines.append("")
    lines += traceback.format_exception(type(error), error, error.__traceback__)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        path = crash_log_path(folder)
        with open(path, "x", encoding="utf-8") as out:
            out.write("\n".join(line.rstrip("\n") for line in lines) + "\n")
    except OSError:
        return None
    return path


def keep_work(workspace: Any) -> list[str]:
    """Write what the user would lose: unsaved edits to the recovery file, finished runs
    to the session's run history. Returns one phrase per thing kept (or not kept)."""
    kept: list[str] = []
    try:
        if workspace.modified:
            error = workspace.write_recovery()
            kept.append(
                error or f"unsaved edits kept in {workspace.recovery_file()} (offered on the next start)"
            )
    except Exception as exc:  # noqa: BLE001 - the app is going down: report, never raise
        kept.append(f"unsaved edits not kept: {type(exc).__name__}: {exc}")
    try:
        n = workspace.unsaved_runs
        error = workspace.save_history()  # each run is kept as it finishes: normally nothing left
        if error:
            kept.append(error)
        elif n:
            runs = f"{n} run{'s' if n != 1 else ''}"
            where = (
                "in the run history"
                if workspace.unsaved_runs == 0
                else f"in {workspace.history_file()} (offered on the next start)"
            )
            kept.append(f"{runs} kept {where}")
    except Exception as exc:  # noqa: BLE001 - as above
        kept.append(f"runs not kept: {type(exc).__name__}: {exc}")
    return kept


def crash_message(error: BaseException, log: Path | None, kept: list[str]) -> str:
    where = f"the traceback is in {log}" if log is not None else "no crash log could be written"
    text = f"auvtui: internal error: {type(error).__name__}: {error}; {where}"
    if kept:
        text += "; " + "; ".join(kept)
    return text


def print_crash(message: str, error: BaseException) -> None:
    if os.environ.get("AUVTUI_DEBUG"):
        traceback.print_exception(type(error), error, error.__traceback__, file=sys.stderr)
    from ..text import printable_line

    print(printable_line(message), file=sys.stderr)
