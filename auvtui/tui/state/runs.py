"""The run history: one :class:`RunRecord` per finished run (its settings, coefficients
and fit figures), kept next to the session in ``<session>.runs.yaml``, and the
comparison of two runs."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from ...errors import InputError
from ...ident.options import IDENTIFICATION_FORM
from ...sessions.session import Session
from ...storage import yamlfile

RUNS_SUFFIX = ".runs.yaml"


HISTORY_VERSION = 1


def clock() -> float:
    """The clock of elapsed times (a test replaces it for stable snapshots)."""
    return time.monotonic()


def finite_or_none(value: Any) -> float | None:
    if value is None:
        return None
    x = float(value)
    return x if math.isfinite(x) else None


@dataclass
class RunRecord:
    """One finished identification run: what ran, when, what came out.

    ``coefficients``: name -> {reference, identified, error_pct, identifiable} (identified:
    the value the identified model holds; with ``kept_at_prior: true`` and the ``fit``
    when a refined model keeps the prior);
    ``fits``: validation maneuver label -> {signal: fit %} (or {"error": text});
    ``ittc``: label -> {"reference": {...}, "identified": {...}}. ``result`` is
    the full :class:`~auvtui.pipeline.PipelineResult` of a run of this process
    (None for a run read back from a history file), ``report`` its report text;
    ``folder`` where its results are kept (:mod:`.archive`; None: figures only)."""

    number: int
    timestamp: str
    settings: dict[str, Any]
    coefficients: dict[str, dict[str, Any]]
    fits: dict[str, dict[str, Any]]
    ittc: dict[str, dict[str, Any]] = field(default_factory=dict)
    seconds: float = 0.0
    result: Any = field(default=None, compare=False, repr=False)
    report: str | None = field(default=None, compare=False, repr=False)  # its report.txt text
    folder: Path | None = field(default=None, compare=False, repr=False)  # its kept results

    @property
    def label(self) -> str:
        s = self.settings
        return f"run {self.number} ({s.get('solver')}, {s.get('derivatives')})"

    def short_time(self, today: str | None = None) -> str:
        """When the run finished (UTC), in 11 characters at most: the time of a run of
        ``today`` (YYYY-MM-DD, default the current UTC date), month-day and minutes of an
        older one (a history file keeps runs over days)."""
        stamp = self.timestamp
        if len(stamp) < 19:
            return stamp
        if today is None:
            import datetime

            today = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d")
        return stamp[11:19] if stamp[:10] == today else f"{stamp[5:10]} {stamp[11:16]}"

    def worst_error(self) -> tuple[float, str] | None:
        errors = [
            (c["error_pct"], name)
            for name, c in self.coefficients.items()
            if c.get("identifiable") and c.get("error_pct") is not None
        ]
        return max(errors) if errors else None

    def mean_fit(self, signal: str = "psi") -> float | None:
        values = [f[signal] for f in self.fits.values() if f.get(signal) is not None]
        return sum(values) / len(values) if values else None

    @classmethod
    def from_result(cls, number: int, session: Session, result: Any, seconds: float = 0.0) -> RunRecord:
        ident = result.identification
        opts = ident.options
        settings = {
            "solver": opts.solver,
            "derivatives": opts.derivatives,
            "C": opts.C,
            "epsilon": opts.epsilon,
            "dofs": list(opts.dofs),
            "terms": None if opts.terms is None else list(opts.terms),
            "vehicle": session.vehicle,
            "speed_m_s": round(session.speed, 6),
            "dt": session.dt,
            "measurement": session.measurement.describe(),
            "refine": getattr(opts, "refine", "none"),
            "training": [m.label() for m in session.training],
            "validation": [m.label() for m in session.validation],
        }
        # every identification setting (a field added later is recorded too), the session's
        # noise seed and edited reference values, and whether sensitivity ran
        for f in dataclasses.fields(opts):
            if f.name not in settings:
                settings[f.name] = plain_value(getattr(opts, f.name))
        settings["seed"] = session.seed
        settings["coefficient_overrides"] = dict(session.coefficient_overrides)
        settings["sensitivity"] = result.sensitivity is not None
        settings["measured"] = bool(getattr(result, "measured", False))  # the vehicle is a prior
        coefs: dict[str, dict[str, Any]] = {}
        for name, c in ident.coefficients.items():
            # "identified": the value the identified model holds; a coefficient the refined
            # model keeps at the prior has "kept_at_prior" and its fit in "fit"
            coefs[name] = {
                "reference": finite_or_none(c.reference),
                "identified": finite_or_none(c.model_value),
                "error_pct": finite_or_none(c.model_error_pct),
                "identifiable": bool(c.identifiable),
            }
            if c.kept_at_prior:
                coefs[name].update(kept_at_prior=True, fit=finite_or_none(c.identified))
            for extra in ("stderr", "ci95"):
                value = getattr(c, extra, None)
                if value is not None:
                    coefs[name][extra] = (
                        finite_or_none(value)
                        if not isinstance(value, (tuple, list))
                        else [finite_or_none(v) for v in value]
                    )
        fits: dict[str, dict[str, Any]] = {}
        ittc: dict[str, dict[str, Any]] = {}
        for v in result.validation:
            if v.identified is None:
                fits[v.maneuver] = {"error": v.error or "identified model failed"}
            else:
                fits[v.maneuver] = {k: finite_or_none(x) for k, x in v.fit_pct.items()}
            ittc[v.maneuver] = {
                "reference": plain_figures(v.ittc_reference),
                "identified": plain_figures(v.ittc_identified),
            }
        stamp = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        return cls(number, stamp, settings, coefs, fits, ittc, round(seconds, 3), result)

    def to_dict(self) -> dict[str, Any]:
        return {
            "number": self.number,
            "timestamp": self.timestamp,
            "seconds": self.seconds,
            "settings": self.settings,
            "coefficients": self.coefficients,
            "fits": self.fits,
            "ittc": self.ittc,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str) -> RunRecord:
        try:
            return cls(
                int(data["number"]),
                str(data["timestamp"]),
                dict(data["settings"]),
                {str(k): dict(v) for k, v in data["coefficients"].items()},
                {str(k): dict(v) for k, v in data["fits"].items()},
                {str(k): dict(v) for k, v in (data.get("ittc") or {}).items()},
                float(data.get("seconds", 0.0)),
            )
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(
                f"not a run record ({type(exc).__name__}: {exc})",
                field=where,
                allowed="a run written by auvtui",
            ) from None


def plain_value(value: Any) -> Any:
    """A setting as YAML writes it plainly (tuples as lists, floats finite or None)."""
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return finite_or_none(value)
    if isinstance(value, (list, tuple)):
        return [plain_value(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): plain_value(v) for k, v in value.items()}
    return str(value)


#: the order settings are named in (what a user changes most first); others follow by name
SETTING_ORDER = IDENTIFICATION_FORM + (
    "vehicle",
    "coefficient_overrides",
    "speed_m_s",
    "dt",
    "seed",
    "measurement",
    "training",
    "validation",
    "sensitivity",
    "monte_carlo",
)
DEFAULT_SHOWN = {"C": "default", "epsilon": "default", "savgol_window_s": "auto", "terms": "all"}


def shown_setting(key: str, value: Any) -> str:
    """A setting's value as the history and the comparison show it."""
    if value is None:
        return DEFAULT_SHOWN.get(key, "-")
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return ", ".join(shown_setting(key, v) for v in value) if value else "none"
    if isinstance(value, Mapping):
        return ", ".join(f"{k} {shown_setting(key, v)}" for k, v in value.items()) if value else "none"
    return str(value)


def settings_diff(a: RunRecord, b: RunRecord) -> list[tuple[str, str, str]]:
    """The settings in which run ``b`` differs from run ``a``: (name, a's value, b's), in
    :data:`SETTING_ORDER`. A setting one of them did not record (an older auvtui) is
    unknown there, not different. ``monte_carlo`` absent is 0 (off)."""
    sa, sb = dict(a.settings), dict(b.settings)
    for s in (sa, sb):
        s.setdefault("monte_carlo", 0)
    keys = [k for k in SETTING_ORDER if k in sa and k in sb]
    keys += sorted(k for k in sa if k in sb and k not in SETTING_ORDER)
    return [(k, shown_setting(k, sa[k]), shown_setting(k, sb[k])) for k in keys if sa[k] != sb[k]]


def plain_figures(figures: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in (figures or {}).items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[str(k)] = finite_or_none(v)
        elif isinstance(v, (list, tuple)):
            out[str(k)] = [finite_or_none(x) if isinstance(x, (int, float)) else x for x in v]
        else:
            out[str(k)] = v if isinstance(v, (str, bool)) or v is None else str(v)
    return out


@dataclass(frozen=True)
class CompareRow:
    name: str
    reference: float | None
    a: float | None
    b: float | None

    @property
    def difference(self) -> float | None:
        if self.a is None or self.b is None:
            return None
        return self.b - self.a


def compare_runs(
    a: RunRecord, b: RunRecord
) -> tuple[list[CompareRow], list[tuple[str, str, float | None, float | None]]]:
    """Coefficient rows (reference, run a, run b; difference b - a) and fit rows
    (maneuver, signal, fit a, fit b) of two runs."""
    names = list(a.coefficients) + [n for n in b.coefficients if n not in a.coefficients]
    rows = []
    for name in names:
        ca, cb = a.coefficients.get(name, {}), b.coefficients.get(name, {})
        ref = ca.get("reference", cb.get("reference"))
        rows.append(CompareRow(name, ref, ca.get("identified"), cb.get("identified")))
    fits = []
    labels = list(a.fits) + [m for m in b.fits if m not in a.fits]
    for label in labels:
        fa, fb = a.fits.get(label, {}), b.fits.get(label, {})
        for signal in ("psi", "r", "v", "track"):
            fits.append((label, signal, fa.get(signal), fb.get(signal)))
    return rows, fits


def runs_path(session_path: Path) -> Path:
    """``mine.yaml`` -> ``mine.runs.yaml`` (same folder)."""
    return session_path.with_name(session_path.stem + RUNS_SUFFIX)


def runs_folder(history: Path) -> Path:
    """The folder of a history's run folders: ``mine.runs.yaml`` -> ``mine.runs/``."""
    return history.with_name(history.name.removesuffix(".yaml"))


def run_folder(history: Path, number: int) -> Path:
    """Where run ``number`` of a history keeps its results: ``mine.runs/run-0007/``."""
    return runs_folder(history) / f"run-{number:04d}"


HISTORY_HEAD = "# auvtui run history of the session next to this file\n"


def parse_runs(text: str, source: str) -> list[RunRecord]:
    """The run records of a history file's text (empty text: none); InputError naming
    ``source`` for anything that is not a history written by auvtui."""
    from ...storage.yamlfile import parse_yaml

    if not text.strip():
        return []
    data, _ = parse_yaml(text, source, "run history")
    runs = data.get("runs") if isinstance(data, Mapping) else None
    if not isinstance(data, Mapping) or not isinstance(runs, (list, type(None))):
        raise InputError(
            "not a run history",
            source=source,
            field="runs",
            allowed="a file written by auvtui (version: 1, runs: [...])",
        )
    out = []
    for k, item in enumerate(runs or []):
        if not isinstance(item, Mapping):
            raise InputError("not a run record", source=source, field=f"runs[{k}]")
        try:
            out.append(RunRecord.from_dict(item, f"runs[{k}]"))
        except InputError as exc:
            raise exc.with_context(source=source) from None
    return out


def read_runs(path: Path) -> list[RunRecord]:
    """The run history saved with a session (empty when there is none), read through
    the hardened reader (size, nesting, aliases, UTF-8)."""
    if not path.is_file():
        return []
    from ...storage.yamlfile import read_regular_file

    raw = read_regular_file(path, "run history")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=str(path)) from None
    return parse_runs(text, str(path))


def _record_text(record: RunRecord) -> str:
    return yamlfile.dump([record.to_dict()], sort_keys=False, width=100)


def append_run(
    path: Path, record: RunRecord, keep: Callable[[RunRecord], None] | None = None
) -> list[RunRecord]:
    """Append ``record`` to the history at ``path`` (created if new) under an exclusive
    lock: what another process appended is read first and never replaced. A number
    another process took already is replaced by the next free one; ``keep(record)`` runs
    under the lock with the final number (it writes the run's folder). Returns the
    history as it now is. InputError when the file is not a history (it is left as it
    is), OSError when it cannot be written."""
    from ...storage.filelock import locked_append

    with locked_append(path) as handle:
        text = handle.read()
        runs = parse_runs(text, str(path))
        taken = {r.number for r in runs}
        if record.number in taken:
            record.number = max(taken) + 1
        if keep is not None:
            keep(record)
        add = ""
        if not text.strip():
            add = HISTORY_HEAD + f"version: {HISTORY_VERSION}\nruns:\n"
        elif not text.endswith("\n"):
            add = "\n"
        add += _record_text(record)
        try:  # never append what would spoil the file
            after = parse_runs(text + add, str(path))
        except InputError:
            after = []
        if len(after) != len(runs) + 1:
            raise InputError(
                "the history does not end with its list of runs: nothing appended",
                source=str(path),
                allowed="a file written by auvtui",
            )
        handle.write(add)
    return after


def write_runs(path: Path, runs: list[RunRecord]) -> None:
    """Replace the history at ``path`` with ``runs`` (a save as over another session,
    which the user confirmed), atomically and under the history's lock."""
    from ...storage.fileio import atomic_write_text
    from ...storage.filelock import locked_append

    body = f"version: {HISTORY_VERSION}\nruns:\n" + "".join(_record_text(r) for r in runs)
    with locked_append(path):
        atomic_write_text(path, HISTORY_HEAD + body)
