"""Command line: ``auvtui [SESSION]`` opens the TUI, ``auvtui --batch [SESSION]`` runs headless.

The batch path imports no Textual module (a test proves it). Exit codes:
0 success; 2 invalid input (one line on stderr, no traceback); 1 a failure
during the run (divergence and the like); 130 interrupted with Ctrl-C.
"""

from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from pathlib import Path

from . import __version__
from .progress import ProgressEvent

EPILOG = """\
SESSION is a session file (YAML, see README "Session files") or the name of a
bundled example (--list-examples). Without SESSION the embedded default is used:
the seed paper's experiment (npsauv2 at 6 kn, 20/20 zigzag training, 10/10 zigzag
and 25 deg turning circle validation, central differences, fast exact SVR).

batch outputs (--out DIR; DIR must be empty or new unless --force):
  results.yaml            coefficients {reference, identified, error_pct, share_pct,
                          vif, identifiable, ...}, per-equation diagnostics,
                          validation fit % and ITTC figures of both models
  identified-model.yaml   a vehicle file with the identified coefficients
  session.yaml            the fully resolved session that ran (auvtui --batch
                          DIR/session.yaml reproduces the run)
  report.txt              the text report printed to stdout
  training/*.csv          time series of every training maneuver
  validation/*.csv        time series of every validation maneuver, both models

exit codes: 0 success, 1 run failed (e.g. divergence), 2 invalid input,
130 interrupted (Ctrl-C).
"""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="auvtui", formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
        description="System identification of AUV hydrodynamics: simulate standard maneuvers, "
                    "identify the viscous coefficients with a linear-kernel epsilon-SVR, validate.")
    p.add_argument("session", nargs="?", help="session file or bundled example name")
    p.add_argument("--batch", action="store_true", help="run the whole pipeline without a terminal UI")
    p.add_argument("--out", type=Path, metavar="DIR", help="write results, model, session and CSVs to DIR")
    p.add_argument("--force", action="store_true", help="allow --out into a non-empty DIR (files are replaced)")
    p.add_argument("--sensitivity", action="store_true",
                   help="also run the zero-value / change-value sensitivity analysis")
    p.add_argument("--no-plots", action="store_true", help="leave the ASCII plots out of the report")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--list-examples", action="store_true", help="list the bundled example sessions")
    p.add_argument("--version", action="version", version=f"auvtui {__version__}")
    return p


def _error(message: str) -> None:
    print(f"auvtui: error: {message}", file=sys.stderr)


class _ProgressLine:
    """Progress on stderr: one line per message (a terminal sees it update)."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.last = ""
        self.tty = sys.stderr.isatty()
        self.started = time.perf_counter()

    def __call__(self, event: ProgressEvent) -> None:
        message = event.message
        if self.quiet or message == self.last:
            return
        self.last = message
        text = f"[{100 * event.fraction:5.1f} %] {message}"
        if self.tty:
            print("\r\033[K" + text, end="", file=sys.stderr, flush=True)
        else:
            print(text, file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.quiet:
            if self.tty:
                print(file=sys.stderr)
            print(f"finished in {time.perf_counter() - self.started:.2f} s", file=sys.stderr)


def _check_out_dir(out: Path, force: bool) -> None:
    """Refuse a bad --out before any work: not a folder, not empty (without
    --force), or a place where no folder can be made or written."""
    from .errors import InputError

    if out.exists() and not out.is_dir():
        raise InputError(f"{out} exists and is not a folder", field="--out",
                         allowed="a new or empty folder (or --force for a non-empty one)")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError(f"{out} is not empty; nothing was written", field="--out",
                         allowed="a new or empty folder, or --force to replace files in it")
    parent = out if out.is_dir() else next((p for p in out.absolute().parents if p.exists()), None)
    if parent is None or not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot create or write {out}", field="--out",
                         allowed="a folder in a writable place")


def _write_outputs(out: Path, res, report: str) -> list[Path]:
    from .fileio import atomic_write_text
    from .report import output_files, write_csv
    from .files import save_session

    out.mkdir(parents=True, exist_ok=True)
    # with --force: time series of an earlier run with other maneuvers must not linger
    for sub in ("training", "validation"):
        folder = out / sub
        if folder.is_dir():
            for old in folder.glob("*.csv"):
                old.unlink()
    written = []
    for name, content in output_files(res, report).items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, str):
            atomic_write_text(path, content)
        else:
            write_csv(path, content)
        written.append(path)
    save_session(res.session, out / "session.yaml")
    written.append(out / "session.yaml")
    return written


def run_batch(args) -> int:
    from .errors import AuvError, Cancelled, InputError, SimulationError
    from .pipeline import run_session
    from .report import text_report
    from .files import load_session
    from .session import default_session

    cancel = threading.Event()
    progress = _ProgressLine(args.quiet)
    try:
        session = load_session(args.session) if args.session else default_session()
        if args.out is not None:
            _check_out_dir(args.out, args.force)
        res = run_session(session, progress=progress, cancel=cancel,
                          with_sensitivity=args.sensitivity)
        report = text_report(res, plots=not args.no_plots)
        progress.close()
        sys.stdout.write(report)
        sys.stdout.flush()
        if args.out is not None:
            files = _write_outputs(args.out, res, report)
            if not args.quiet:
                print(f"wrote {len(files)} files to {args.out}", file=sys.stderr)
        return 0
    except KeyboardInterrupt:
        cancel.set()
        print("\nauvtui: interrupted", file=sys.stderr)
        return 130
    except InputError as exc:
        _error(str(exc))
        return 2
    except (SimulationError, Cancelled) as exc:
        _error(str(exc))
        return 1
    except AuvError as exc:
        _error(str(exc))
        return 1
    except OSError as exc:
        _error(f"{getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}")
        return 1
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback on request
        if os.environ.get("AUVTUI_DEBUG"):
            raise
        _error(f"internal error: {type(exc).__name__}: {exc} (set AUVTUI_DEBUG=1 for the traceback)")
        return 1


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.list_examples:
        from .files import list_examples, load_session

        for name in list_examples():
            text = " ".join(load_session(name).description.split())
            print(f"{name:18s} {text if len(text) <= 90 else text[:89].rstrip() + '...'}")
        return 0
    if args.batch:
        return run_batch(args)
    if args.out is not None or args.sensitivity or args.no_plots or args.force or args.quiet:
        _error("--out, --force, --sensitivity, --no-plots and --quiet go with --batch")
        return 2
    from .tui.app import run_tui  # Textual is imported only here

    try:
        return run_tui(args.session)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
