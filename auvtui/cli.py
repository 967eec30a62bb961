"""Command line: ``auvtui [SESSION]`` opens the TUI, ``auvtui --batch [SESSION]`` runs headless.

The batch path imports no Textual module (a test proves it). Exit codes:
0 success; 2 invalid input (one line on stderr, no traceback); 1 a failure
during the run (divergence, a full disk and the like); 128 + n stopped by signal n
(130 Ctrl-C, 143 SIGTERM, 129 SIGHUP). ``--out`` is written as one transaction
(:mod:`auvtui.storage.outdir`).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import time
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from . import __version__
from .progress import ProgressEvent

if TYPE_CHECKING:  # pragma: no cover
    from .executor import ExecutorSpec
    from .sessions.session import Session

EPILOG = """\
{default}

batch outputs (--out DIR; DIR must be empty or new unless --force; written into a
temporary folder beside DIR and renamed into place, so DIR is complete or absent;
one run per DIR at a time; --force removes only files an earlier run listed in
DIR/manifest.json, never through a symbolic link):
  results.yaml            coefficients {reference, identified, error_pct, share_pct,
                          vif, identifiable, ...}, per-equation diagnostics,
                          validation fit % and ITTC figures of both models
  identified-model.yaml   a vehicle file with the identified coefficients
  session.yaml            the fully resolved session that ran (auvtui --batch
                          DIR/session.yaml reproduces the run)
  report.txt              the text report printed to stdout (80 columns; its
                          first 20 lines: what was identified, how well it
                          predicts, how far to trust it)
  training/*.csv          time series of every training maneuver
  validation/*.csv        time series of every validation maneuver, both models
                          (a log: measured, identified and prior)
  manifest.json           every file above with its size and SHA-256, written last

auvtui --batch A.yaml B.yaml ... runs several sessions, each a task of the executor
(--workers N local processes, default one per core; --scheduler ADDRESS a Dask
cluster), the reports in the order given; with --out DIR each writes DIR/A, DIR/B.

auvtui --export-logs SESSION --out DIR writes every simulated maneuver of SESSION
(with its measurement noise) as a canonical CSV log, plus DIR/session.yaml that
reads them back as log entries.

auvtui --suggest SESSION [--budget-s S] [--top N] [--focus COEF,...] ranks candidate
maneuvers (zigzags, turns, vertical zigzags, 3211 / 211 steps, multisines) by the
predicted shrink of the 95 % intervals; with --out DIR it writes suggestions.txt,
session.yaml (the session with the greedy sequence added) and commands/*.csv
(t, dr, ds, db in rad: the command series of each suggestion).

exit codes: 0 success, 1 run failed (e.g. divergence, disk full), 2 invalid input,
130 interrupted (Ctrl-C), 143 SIGTERM, 129 SIGHUP (nothing half-written is left).
"""


def default_session_text() -> str:
    """The first paragraph of the help: what SESSION is, and the embedded default session
    described from the session itself (its settings as they are, never out of date)."""
    import textwrap

    from .sessions.session import default_session

    s = default_session()
    ident = s.identification
    speed = f"{s.speed_kn:g} kn" if s.speed_kn is not None else f"{s.speed:g} m/s"
    text = (
        "SESSION is a session file (YAML, see docs/sessions.md) or the name of a bundled example "
        f"(--list-examples). Without SESSION the embedded default is used: {s.name}, {s.vehicle} "
        f"at {speed}, dt {s.dt:g} s; training {', '.join(m.label() for m in s.training)}; validation "
        f"{', '.join(m.label() for m in s.validation)}; derivatives {ident.derivatives}, solver "
        f"{ident.solver}, refine {ident.refine}."
    )
    return textwrap.fill(text, width=80, break_on_hyphens=False)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="auvtui",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG.replace("{default}", default_session_text()),
        description="System identification of AUV hydrodynamics: simulate standard maneuvers, "
        "identify the viscous coefficients with a linear-kernel epsilon-SVR, validate.",
    )
    p.add_argument(
        "session",
        nargs="*",
        help="session file or bundled example name (--batch takes several: each runs as a task "
        "of the executor, with --out DIR each in its own DIR/NAME)",
    )
    p.add_argument("--batch", action="store_true", help="run the whole pipeline without a terminal UI")
    p.add_argument("--out", type=Path, metavar="DIR", help="write results, model, session and CSVs to DIR")
    p.add_argument(
        "--force", action="store_true", help="allow --out into a non-empty DIR (files are replaced)"
    )
    p.add_argument(
        "--sensitivity",
        action="store_true",
        help="also run the zero-value / change-value sensitivity analysis",
    )
    p.add_argument(
        "--monte-carlo",
        type=int,
        default=0,
        metavar="N",
        help="with identification.refine: output-error, also the spread of the refined "
        "coefficients over N noise seeds (compared with their standard errors)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="worker processes for the heavy loops (the --monte-carlo refits, several sessions); "
        "default: one per core; 1: everything in this process",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the heavy loops on the Dask cluster whose scheduler is at ADDRESS "
        "(tcp://host:8786; needs auvtui[dask])",
    )
    p.add_argument("--no-plots", action="store_true", help="leave the ASCII plots out of the report")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--list-examples", action="store_true", help="list the bundled example sessions")
    p.add_argument(
        "--export-logs",
        metavar="SESSION",
        help="write the session's simulated maneuvers (with their noise) as canonical CSV "
        "logs and a session.yaml reading them back, to --out DIR",
    )
    g = p.add_argument_group("maneuver design (--suggest)")
    g.add_argument(
        "--suggest",
        metavar="SESSION",
        help="run the session and rank candidate maneuvers by how much they would shrink "
        "the coefficients' 95 %% intervals (--out DIR: the session with the best sequence "
        "added and the command series as CSV)",
    )
    g.add_argument(
        "--budget-s",
        type=float,
        metavar="S",
        help="flight time of the greedy sequence (default: one maneuver)",
    )
    g.add_argument("--top", type=int, default=5, metavar="N", help="rows of the ranked table (default 5)")
    g.add_argument(
        "--focus", metavar="COEF,...", help="A-optimal on these coefficients (default: D-optimal on all)"
    )
    g.add_argument(
        "--duration-s",
        type=float,
        metavar="S",
        help="candidate duration (default: the median training maneuver's)",
    )
    g.add_argument(
        "--max-deflection-deg", type=float, metavar="DEG", help="deflection limit (default: the vehicle's)"
    )
    g.add_argument(
        "--max-rate-deg-s", type=float, metavar="DEG_S", help="deflection rate limit (default: the servo's)"
    )
    g.add_argument(
        "--depth-band-m", type=float, default=10.0, metavar="M", help="largest depth change (default 10 m)"
    )
    g.add_argument(
        "--max-pitch-deg", type=float, default=20.0, metavar="DEG", help="largest pitch (default 20 deg)"
    )
    p.add_argument("--version", action="version", version=f"auvtui {__version__}")
    return p


def _error(message: str) -> None:
    from .text import printable_line

    print(f"auvtui: error: {printable_line(message)}", file=sys.stderr)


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
        from .text import printable_line

        text = f"[{100 * event.fraction:5.1f} %] {printable_line(message)}"
        if self.tty:
            print("\r\033[K" + text, end="", file=sys.stderr, flush=True)
        else:
            print(text, file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.quiet:
            if self.tty:
                print(file=sys.stderr)
            print(f"finished in {time.perf_counter() - self.started:.2f} s", file=sys.stderr)


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: unwind like Ctrl-C (temporary files removed)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_signal(signum: int, frame: FrameType | None) -> None:
    raise Terminated(signum)


def _install_signal_handlers() -> dict:
    """SIGTERM and SIGHUP unwind like SIGINT; SIGXFSZ is ignored so that a file-size
    limit is an OSError naming the file, not a silent kill. Returns the old handlers."""
    old: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return old
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None:
            old[sig] = signal.signal(sig, _on_signal)
    if hasattr(signal, "SIGXFSZ"):
        old[signal.SIGXFSZ] = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    return old


def _restore_signal_handlers(old: dict) -> None:
    for sig, handler in old.items():
        signal.signal(sig, handler if handler is not None else signal.SIG_DFL)


class _Command:
    """One command's run: SIGTERM and SIGHUP handled while it runs (:func:`_install_signal_handlers`),
    an exception that ends it turned into its exit code (:func:`exit_code`, after the one line
    saying why), its output folders released and the old handlers restored however it ends::

        cmd = _Command()
        with cmd:
            ...
            return 0
        return cmd.code
    """

    def __init__(self) -> None:
        self.cancel = threading.Event()
        self.folders: list[Any] = []
        self.code = 1
        self._old: dict = {}

    def __enter__(self) -> _Command:
        self._old = _install_signal_handlers()
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: Any) -> bool:
        try:
            if exc is None:
                return False
            code = exit_code(exc, self.cancel)
            if code is None:
                return False
            self.code = code
            return True
        finally:
            for folder in self.folders:
                folder.release()
            _restore_signal_handlers(self._old)


def exit_code(exc: BaseException, cancel: threading.Event | None = None) -> int | None:
    """The exit code of a command that ``exc`` ended, after one line on stderr saying why:
    130 Ctrl-C, 128 + n signal n, 2 invalid input, 1 a failure during the run (an error of
    auvtui's own, an OS error naming the file, an internal error). None: let it propagate
    (SystemExit and the like, or an internal error with AUVTUI_DEBUG set). ``cancel`` is set
    on an interruption, so running work stops."""
    from .errors import AuvError, InputError
    from .storage.outdir import describe_os_error

    if isinstance(exc, KeyboardInterrupt):
        if cancel is not None:
            cancel.set()
        print("\nauvtui: interrupted", file=sys.stderr)
        return 130
    if isinstance(exc, Terminated):
        if cancel is not None:
            cancel.set()
        name = signal.Signals(exc.signum).name
        print(f"\nauvtui: stopped by {name}; nothing half-written was left", file=sys.stderr)
        return 128 + exc.signum
    if isinstance(exc, InputError):
        _error(str(exc))
        return 2
    if isinstance(exc, AuvError):  # a simulation that diverged, a cancelled fit
        _error(str(exc))
        return 1
    if isinstance(exc, OSError):
        _error(describe_os_error(exc))
        return 1
    if isinstance(exc, Exception) and not os.environ.get("AUVTUI_DEBUG"):
        _error(f"internal error: {type(exc).__name__}: {exc} (set AUVTUI_DEBUG=1 for the traceback)")
        return 1
    return None


def _check_monte_carlo(n: int, session: Session) -> None:
    """--monte-carlo N: 0 (off) or 2..1000 seeds, and only with an output-error refinement."""
    from .errors import InputError

    if n == 0:
        return
    if not 2 <= n <= 1000:
        raise InputError(f"{n} seeds", field="--monte-carlo", allowed="0 (off) or 2..1000")
    if session.identification.refine == "none":
        raise InputError(
            "the Monte Carlo spread is that of the output-error refinement",
            field="--monte-carlo",
            allowed="a session with identification.refine: output-error (or auto, on measured data)",
        )
    if not session.refines_training:
        from .pipeline import not_refined_error

        raise not_refined_error()


def _executor_spec(args: argparse.Namespace) -> ExecutorSpec:
    from .executor import ExecutorSpec, check_workers

    if args.workers is not None:
        check_workers(args.workers)
    if args.scheduler is not None and args.workers is not None:
        from .errors import InputError

        raise InputError(
            "--workers counts local processes; a Dask cluster has its own workers",
            field="--workers",
            allowed="--workers N or --scheduler ADDRESS, not both",
        )
    return ExecutorSpec(workers=args.workers, scheduler=args.scheduler)


def run_batch(args: argparse.Namespace) -> int:
    if len(args.session) > 1:
        return run_batch_many(args)
    from .outputs import write_outputs
    from .pipeline import run_session
    from .report import output_names, text_report
    from .sessions.files import load_session
    from .sessions.footprint import check_session_memory
    from .sessions.session import default_session
    from .storage.outdir import OutputFolder

    progress = _ProgressLine(args.quiet)
    folder = None
    cmd = _Command()
    with cmd:
        spec = _executor_spec(args)
        session = load_session(args.session[0]) if args.session else default_session()
        _check_monte_carlo(args.monte_carlo, session)
        check_session_memory(session, with_sensitivity=args.sensitivity, monte_carlo=args.monte_carlo)
        if args.out is not None:
            folder = OutputFolder(args.out, args.force)
            cmd.folders.append(folder)
            folder.prepare(output_names(session))
        res = run_session(
            session,
            progress=progress,
            cancel=cmd.cancel,
            with_sensitivity=args.sensitivity,
            monte_carlo=args.monte_carlo,
            executor=spec,
        )
        report = text_report(res, plots=not args.no_plots)
        progress.close()
        sys.stdout.write(report)
        sys.stdout.flush()
        if folder is not None:
            files = write_outputs(folder, res, report)
            if not args.quiet:
                print(f"wrote {len(files)} files to {args.out}", file=sys.stderr)
        if res.outcome is not None and res.outcome.exit_code:
            why = "; ".join(res.outcome.reasons) or "nothing usable"
            _error(f"{why}; the report" + (" and results.yaml say" if folder else " says") + " why")
            return res.outcome.exit_code
        if res.outcome is None and not res.identification.usable:
            _error(
                "no coefficient could be identified (every fit failed, was implausible or not "
                "identifiable); the report" + (" and results.yaml say" if folder else " says") + " why"
            )
            return 1
        return 0
    return cmd.code


def session_folders(refs: list[str]) -> list[str]:
    """The subfolder of ``--out`` each session of a ``--batch`` of several writes into: the
    session file's name without ``.yaml`` (a bundled example's name), made safe for a file
    name; a name taken already gets ``-2``, ``-3`` ..."""
    from .storage.fileio import slug

    out: list[str] = []
    for ref in refs:
        stem = Path(ref).name
        for ext in (".yaml", ".yml"):
            if stem.lower().endswith(ext):
                stem = stem[: -len(ext)]
        base = slug(stem) or "session"
        name, k = base, 1
        while name in out:
            k += 1
            name = f"{base}-{k}"
        out.append(name)
    return out


def run_batch_many(args: argparse.Namespace) -> int:
    """``--batch a.yaml b.yaml ...``: every session checked first (files, memory, output
    folders: nothing runs when one is refused), then each run as a task of the executor;
    the reports printed in the order given, ``--out DIR`` written as DIR/NAME per session
    (:func:`session_folders`). Exit 0 when every session gave 0, else the first failure's
    code (2: input, 1: a failed run or nothing usable)."""
    from .errors import InputError
    from .executor import open_executor, run_tasks, stop_pool
    from .outputs import write_outputs
    from .pipeline import run_session_task
    from .report import output_names, text_report
    from .sessions.files import load_session
    from .sessions.footprint import estimate_session
    from .storage.memory import available_bytes
    from .storage.outdir import OutputFolder

    started = time.perf_counter()
    cmd = _Command()
    folders = cmd.folders
    with cmd:
        spec = _executor_spec(args)
        names = session_folders(args.session)
        sessions = []
        for ref in args.session:
            session = load_session(ref)
            _check_monte_carlo(args.monte_carlo, session)
            sessions.append(session)
        estimates = [
            estimate_session(s, with_sensitivity=args.sensitivity, monte_carlo=args.monte_carlo)
            for s in sessions
        ]
        at_once = 1 if spec.scheduler is not None else min(spec.local_workers, len(sessions))
        need = sum(sorted((e.bytes for e in estimates), reverse=True)[:at_once])
        free = available_bytes()
        if free is not None and need > free:
            raise InputError(
                f"{at_once} of these sessions at once need about {need / 1e9:.2g} GB at their peak; "
                f"{free / 1e9:.2g} GB are available",
                field="--workers",
                allowed="fewer workers (--workers N runs N sessions at once), or smaller sessions",
            )
        if args.out is not None:
            for name, session in zip(names, sessions):
                folder = OutputFolder(args.out / name, args.force)
                folders.append(folder)
                folder.prepare(output_names(session))
        if not args.quiet:
            print(
                f"auvtui: {len(sessions)} sessions on {spec.describe()}"
                + (f", each into {args.out}/NAME" if args.out is not None else ""),
                file=sys.stderr,
                flush=True,
            )

        def done(k: int, n: int) -> None:
            if not args.quiet:
                print(f"auvtui: {k} of {n} sessions finished", file=sys.stderr, flush=True)

        tasks = [(s, args.sensitivity, args.monte_carlo) for s in sessions]
        with open_executor(spec, tasks=len(tasks)) as pool:
            try:
                outcomes = run_tasks(pool, run_session_task, tasks, cancel=cmd.cancel, done=done)
            except BaseException:
                stop_pool(pool)
                raise
        code = 0
        for k, outcome in enumerate(outcomes):
            res = outcome.result
            if res is None:
                _error(f"session {args.session[k]}: {outcome.message}")
                code = code or outcome.code
                continue
            report = text_report(res, plots=not args.no_plots)
            sys.stdout.write(report + ("\n" if k + 1 < len(outcomes) else ""))
            sys.stdout.flush()
            if folders:
                write_outputs(folders[k], res, report)
            if not res.identification.usable:
                _error(f"session {args.session[k]}: no coefficient could be identified; the report says why")
                code = code or 1
        if not args.quiet:
            where = f"; wrote {len(folders)} folders in {args.out}" if folders else ""
            print(f"finished in {time.perf_counter() - started:.2f} s{where}", file=sys.stderr)
        return code
    return cmd.code


def run_export(args: argparse.Namespace) -> int:
    """``--export-logs SESSION --out DIR``: simulated maneuvers as canonical CSV logs."""
    from .errors import InputError
    from .sessions.files import load_session
    from .sessions.footprint import check_session_memory
    from .sessions.logexport import export_session_logs

    cmd = _Command()
    with cmd:
        if args.session or args.batch:
            raise InputError(
                "--export-logs takes the session itself and runs nothing else",
                field="--export-logs",
                allowed="auvtui --export-logs SESSION --out DIR",
            )
        if args.out is None:
            raise InputError(
                "no output folder", field="--out", allowed="auvtui --export-logs SESSION --out DIR"
            )
        session = load_session(args.export_logs)
        check_session_memory(session, export=True)
        done = export_session_logs(session, args.out, cancel=cmd.cancel, force=args.force)
        if not args.quiet:
            print(
                f"wrote {len(done.logs)} logs and {done.session_file} "
                f"(auvtui --batch {done.session_file} identifies from them)",
                file=sys.stderr,
            )
        return 0
    return cmd.code


def run_suggest(args: argparse.Namespace) -> int:
    """``--suggest SESSION``: rank the next maneuvers; with --out the session and commands."""
    from .errors import InputError
    from .evaluate.design import DesignLimits
    from .sessions.files import load_session
    from .storage.outdir import OutputFolder
    from .suggest import (
        check_limits_args,
        command_files,
        default_duration,
        design_text,
        parse_focus,
        session_with,
        suggest_session,
    )

    progress = _ProgressLine(args.quiet)
    folder = None
    cmd = _Command()
    with cmd:
        if args.session or args.batch:
            raise InputError(
                "--suggest takes the session itself and runs nothing else",
                field="--suggest",
                allowed="auvtui --suggest SESSION [--budget-s S] [--top N] [--focus COEF,...]",
            )
        if args.top < 1:
            raise InputError(f"{args.top}", field="--top", allowed="a whole number >= 1")
        focus = parse_focus(args.focus)
        from .model.dynamics import TERM_BY_NAME

        for name in focus:
            if name not in TERM_BY_NAME:
                raise InputError(
                    f"unknown coefficient {name!r}",
                    field="--focus",
                    allowed="coefficient names, e.g. Y_vv,M_wq",
                )
        session = load_session(args.suggest)
        limits = DesignLimits(
            max_deflection_deg=args.max_deflection_deg,
            max_rate_deg_s=args.max_rate_deg_s,
            depth_band_m=args.depth_band_m,
            max_pitch_deg=args.max_pitch_deg,
            duration_s=args.duration_s if args.duration_s is not None else default_duration(session),
        )
        check_limits_args(limits)
        if args.budget_s is not None and not args.budget_s >= limits.duration_s:
            raise InputError(
                f"{args.budget_s:g} s is shorter than one candidate ({limits.duration_s:g} s)",
                field="--budget-s",
                allowed="a budget >= --duration-s",
            )
        if args.out is not None:
            folder = OutputFolder(args.out, args.force)
            cmd.folders.append(folder)
            folder.prepare()
        res, design = suggest_session(
            session, limits, parse_focus(args.focus), args.budget_s, progress=progress, cancel=cmd.cancel
        )
        text = design_text(design, args.top)
        progress.close()
        sys.stdout.write(text)
        sys.stdout.flush()
        if folder is not None:
            from .outputs import write_suggestions

            files = {
                "suggestions.txt": text,
                "session.yaml": session_with(res.session, [s.maneuver for s in design.sequence]),
                **command_files(design, args.top),
            }
            written = write_suggestions(folder, files)
            if not args.quiet:
                print(f"wrote {len(written)} files to {args.out}", file=sys.stderr)
        return 0 if design.ranked else 1
    return cmd.code


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.list_examples:
        from .errors import AuvError
        from .sessions.files import example_path, list_examples, load_session
        from .text import printable_line

        for name in list_examples():  # the name (what SESSION takes), its file, what it does
            try:
                text = " ".join(load_session(name).description.split())
            except (AuvError, OSError) as exc:  # a damaged install: list it, say why, go on
                text = f"(cannot be read: {' '.join(str(exc).split())})"
            text = text if len(text) <= 60 else text[:59].rstrip() + "..."
            print(printable_line(f"{name:18s} {example_path(name)}"))
            print(printable_line(f"{'':18s} {text}"))
        return 0
    if args.export_logs is None:
        if args.suggest is not None:
            return run_suggest(args)
        design_flags = (
            args.budget_s,
            args.focus,
            args.duration_s,
            args.max_deflection_deg,
            args.max_rate_deg_s,
        )
        if (
            any(v is not None for v in design_flags)
            or args.top != 5
            or args.depth_band_m != 10.0
            or args.max_pitch_deg != 20.0
        ):
            _error("--budget-s, --top, --focus, --duration-s and the limits go with --suggest SESSION")
            return 2
    if args.export_logs is not None or args.batch:
        from .numwarnings import counted_warnings

        # a warning outside the pipeline's own count (reading, writing) is one line of ours
        with counted_warnings() as caught:
            code = run_export(args) if args.export_logs is not None else run_batch(args)
        if caught.total and not args.quiet:
            print(f"auvtui: note: {caught.note()}", file=sys.stderr)
        return code
    if (
        args.out is not None
        or args.sensitivity
        or args.no_plots
        or args.force
        or args.quiet
        or args.monte_carlo
        or args.workers is not None
        or args.scheduler is not None
    ):
        _error(
            "--out, --force, --sensitivity, --monte-carlo, --workers, --scheduler, --no-plots and "
            "--quiet go with --batch"
        )
        return 2
    if len(args.session) > 1:
        _error("the TUI opens one session (several go with --batch)")
        return 2
    from .tui.app import run_tui  # Textual is imported only here

    try:
        return run_tui(args.session[0] if args.session else None)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
