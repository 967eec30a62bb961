"""The files of a run: what ``--batch --out DIR`` and the TUI's export write.

One writer for both front ends: :func:`write_outputs` puts the report, results.yaml,
identified-model.yaml, session.yaml and the CSVs of a :class:`~auvtui.pipeline.RunResult`
into an :class:`~auvtui.storage.outdir.OutputFolder` (its lock, temporary folder and
manifest)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def _write_file(path: Path, content: Any) -> None:
    """One output file inside the temporary folder."""
    from .report import write_csv
    from .sessions.files import save_session
    from .sessions.session import Session
    from .storage.fileio import atomic_write_text

    if isinstance(content, str):
        atomic_write_text(path, content)
    elif isinstance(content, Session):
        save_session(content, path, os_errors=True)
    else:
        write_csv(path, content)


def write_outputs(folder: Any, res: Any, report: str) -> list[Path]:
    """Write the run ``res`` (its report text ``report``) into ``folder``; the files written."""
    from .report import output_files

    files = dict(output_files(res, report))
    files["session.yaml"] = res.session
    return write_files(folder, files)


def write_files(folder: Any, files: dict[str, Any]) -> list[Path]:
    """Write ``files`` (relative name -> text, a Session or a run for a CSV) into
    ``folder`` (an :class:`~auvtui.storage.outdir.OutputFolder`); the files written."""
    return folder.write(files, _write_file)


def write_suggestions(folder: Any, files: dict[str, Any]) -> list[Path]:
    """The files of ``--suggest --out DIR`` (texts and a session) into ``folder``."""
    return folder.write(files, _write_file)
