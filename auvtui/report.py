"""Text report and output files of a pipeline run (no Textual).

The report reads at a glance: its first screen (20 lines) says what was identified,
how well the model predicts (the validation fits) and how far to trust it (the Trust
block: identifiability, intervals, outcome, warnings). The details follow: the settings,
the logs read, a Table-2-style coefficient table (prime x 1e5, as the paper prints them)
and the identifiability table, the per-equation fit diagnostics, the validation fit
tables, the ITTC figures of both models and ASCII plots (plotext) of the validation
tracks and headings (against a log: measured, identified and prior). Every line fits
80 columns; maneuvers are counted from 1.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .data.record import Record
from .errors import shown_field
from .ident.identify import VERDICTS
from .model.dynamics import DOF_NAMES
from .pipeline import PipelineResult
from .plotscale import equal_limits
from .sessions.logentry import is_log
from .sim.simulate import SimResult
from .storage import yamlfile
from .storage.fileio import atomic_write_text, slug
from .text import printable
from .texttable import paragraph, table

if TYPE_CHECKING:  # pragma: no cover
    from .ident.results import CoefficientResult
    from .sessions.session import Session

FIT_COLUMNS = ("psi", "r", "v", "p", "track")
LOG_FIT_COLUMNS = ("psi", "r", "v", "p", "theta", "w", "track")
WIDTH = 80  # report.txt is read in a terminal: every line fits 80 columns
GLANCE_LINES = 20  # the first screen: what was identified, how well it predicts, how far to trust it
GLANCE_FITS = 5  # validation entries named on the first screen (the rest: in the table below)
GLANCE_WARNINGS = 3
SCALE = 1e5  # the coefficient tables are in prime units x 1e5, as the paper prints them


def _fmt(x: float | None, spec: str = ".4g", none: str = "-") -> str:
    if x is None:
        return none
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("nan" if math.isnan(x) else "-inf")
    return format(x, spec)


def _scaled(x: float | None, spec: str = ".2f") -> str:
    return _fmt(None if x is None else x * SCALE, spec)


def _interval(c: CoefficientResult) -> tuple[str, str]:
    """The 95 % interval x 1e5, both ends at the precision the estimate is printed at
    (two decimals: ``2999.97 [2998.12, 3001.82]``, never ``[3000, 3000]``)."""
    if c.ci95 is None:
        return "-", "-"
    return _scaled(c.ci95[0]), _scaled(c.ci95[1])


def _lines(text: str, indent: str = "", hanging: str = "  ") -> list[str]:
    return paragraph(text, WIDTH, indent, hanging)


def _numbered(labels: Sequence[str]) -> str:
    """Maneuvers as the report counts them, from 1: ``1 zigzag 20/20, 2 turn 25 deg``."""
    return ", ".join(f"{k + 1} {label}" for k, label in enumerate(labels))


def verdict_of(c: CoefficientResult) -> str:
    """The verdict the report gives a coefficient, as its row says it: one of VERDICTS; a
    coefficient whose regressor the data did not move above the noise is not excited,
    also when the identification counted it not identifiable."""
    status = c.status
    if status == "not identifiable" and c.reason.startswith("not excited"):
        return "not excited"
    return status


def counts(res: PipelineResult) -> dict[str, int]:
    """How many coefficients of the table have each verdict (the counts the report gives
    are these, so they agree with the table), and how many the refined model keeps at
    the prior."""
    coefs = list(res.identification.coefficients.values())
    out = {v: sum(verdict_of(c) == v for c in coefs) for v in VERDICTS}
    out["total"] = len(coefs)
    out["kept at the prior"] = sum(c.kept_at_prior for c in coefs)
    return out


def uncertainty_note(res: PipelineResult) -> str:
    """One line saying where the standard errors come from."""
    ident = res.identification
    a = res.adequacy
    if ident.refinement is not None:
        text = (
            "stderr / 95 % interval: output-error (Cramer-Rao bound from the output-error "
            "Jacobian, corrected for coloured residuals)"
        )
        if a is not None and a.failed and a.intervals != "Cramer-Rao":
            text = text[:-1] + f"; where {a.intervals} gives wider ones, those)"
        return text
    return (
        "stderr / 95 % interval: equation-error regression (least-squares covariance, corrected "
        "for coloured residuals; blind to the bias of noisy regressors)"
    )


def _what_lines(res: PipelineResult) -> list[str]:
    s, ident = res.session, res.identification
    opts = ident.options
    logs = [u for u in res.logs if u.group == "training"]
    data = (
        f"{len(s.training)} measured log{'s' if len(s.training) != 1 else ''}"
        if logs and len(logs) == len(s.training)
        else f"{len(s.training)} training maneuver{'s' if len(s.training) != 1 else ''}"
        + (f" ({len(logs)} of them logs)" if logs else "")
    )
    vehicle = f"{res.vehicle.name} (the prior)" if res.measured else res.vehicle.name
    how = ident.derivatives_used or opts.derivatives
    refined = ", refined by output-error" if ident.refinement is not None else ""
    text = (
        f"What: {len(ident.coefficients)} coefficients of {vehicle} in {len(ident.dofs)} equations "
        f"({' '.join(ident.dofs)}) from {data}; derivatives {how}, solver {opts.solver}{refined}."
    )
    return _lines(text)


GLANCE_LABEL = 24  # characters of a validation label on the first screen


def _fit_phrase(fits: dict[str, float], prior: dict[str, float] | None = None) -> str:
    """``psi 96.1 (62.8)  r 98.7 (63.2)  track 97.8 (93.3)``: the identified model's fits,
    the prior's in brackets (against a log)."""
    parts = []
    for k in ("psi", "r", "track"):
        if fits.get(k) is None:
            continue
        text = f"{k} {_fmt(fits[k], '.1f')}"
        if prior is not None:
            text += f" ({_fmt(prior.get(k), '.1f')})"
        parts.append(text)
    return "  ".join(parts)


def _predict_lines(res: PipelineResult) -> list[str]:
    if not res.validation:
        return ["How well it predicts: no validation maneuvers (add some to know)."]
    measured = any(v.measured for v in res.validation)
    base = "measured, the prior's in brackets" if measured else "the reference model"
    out = _lines(f"How well it predicts (NRMSE fit %; 100 = {base}):")
    shown = res.validation[:GLANCE_FITS]
    labels = [f"{k} {v.maneuver}" for k, v in enumerate(shown, 1)]
    labels = [t if len(t) <= GLANCE_LABEL else t[: GLANCE_LABEL - 3] + "..." for t in labels]
    pad = max(len(t) for t in labels)
    for label, v in zip(labels, shown):
        if v.identified is None:
            text = f"{label}: {v.error or 'the identified model failed'}"
        elif v.measured:
            text = f"{label:{pad}}  " + _fit_phrase(v.fit_pct, v.fit_prior_pct)
        else:
            text = f"{label:{pad}}  " + _fit_phrase(v.fit_pct)
        out += _lines(text, indent="  ", hanging="    ")
    if len(res.validation) > GLANCE_FITS:
        out.append(f"  ... {len(res.validation) - GLANCE_FITS} more in the validation tables below")
    return out


def adequacy_phrase(res: PipelineResult) -> str | None:
    """The adequacy verdict in a few words: ``adequacy: model mismatch, fit poorly: channels
    r, psi; equations Z`` (None: no verdict in the result)."""
    a = res.adequacy
    if a is None:
        return None
    if a.verdict == "adequate":
        return "adequacy: adequate (the residuals are at the noise floor)"
    if a.verdict != "mismatch":
        return f"adequacy: {a.verdict}"
    parts = []
    if a.poor_channels:
        parts.append("channels " + ", ".join(a.poor_channels))
    if a.poor_equations:
        parts.append("equations " + ", ".join(a.poor_equations))
    return "adequacy: model mismatch" + (
        "; fit poorly: " + "; ".join(parts) if parts else " (not at the noise floor)"
    )


def intervals_phrase(res: PipelineResult) -> str:
    """Where the intervals come from: the output-error refinement or the equation-error
    regression, widened by the jackknife where the residual tests failed."""
    ident = res.identification
    source = "output-error refinement" if ident.refinement is not None else "equation-error regression"
    text = f"intervals from the {source}"
    a = res.adequacy
    if a is not None and a.failed:
        tests = ", ".join(a.failed)
        plural = "s" if len(a.failed) > 1 else ""
        if a.intervals != "Cramer-Rao":
            text += f", widened by {a.intervals}"
        text += f" (the residuals fail the {tests} test{plural})"
    return text


def chosen_phrase(res: PipelineResult) -> str | None:
    """Which candidate model was kept and how it predicts next to the prior, or None (no
    comparison ran)."""
    t = res.candidates
    if t is None:
        return None
    chosen, prior = t.score_of(t.chosen), t.score_of("prior")
    text = f"kept by prediction: {t.chosen} (best of {len(t.scores)} candidates"
    if chosen is not None:
        text += f": mean fit {chosen.score:.1f} %"
        if prior is not None and prior is not chosen:
            text += f", prior {prior.score:.1f} %"
        text += f", {len(t.records)} held-out record{'s' if len(t.records) != 1 else ''}"
    return text + ")"


def trust_lines(res: PipelineResult) -> list[str]:
    """The Trust block: how far to trust the identified model. The adequacy verdict, its
    identifiability (the verdicts the coefficient table gives, counted from it), the
    outcome and where the intervals come from, the candidate kept by prediction, then the
    result's other warnings (physics checks among them)."""
    n = counts(res)
    ident = res.identification
    opts = ident.options
    text = (
        f"identified {n['identified']} of {n['total']} coefficients (95 % interval within "
        f"+-{opts.interval_pct:g} %); not identifiable {n['not identifiable']}"
    )
    for verdict in ("not excited", "fit failed", "implausible"):
        if n[verdict]:
            names = [c.name for c in ident.coefficients.values() if verdict_of(c) == verdict]
            text += f"; {verdict} {n[verdict]} ({', '.join(names)})"
    if n["kept at the prior"]:
        text += f"; the model keeps the prior's value of {n['kept at the prior']}"
    out = ["Trust:"]
    adequacy = adequacy_phrase(res)
    if adequacy:
        out += _lines(adequacy, indent="  ", hanging="  ")
    out += _lines(text, indent="  ", hanging="  ")
    summary = summarize(res)
    if summary["worst_error_pct"] is not None:
        out += _lines(
            f"worst error among the identified: {summary['worst_error_pct']:.3g} % ({summary['worst_name']})",
            indent="  ",
        )
    out += _lines(f"{outcome_line(res)}; {intervals_phrase(res)}", indent="  ", hanging="  ")
    chosen = chosen_phrase(res)
    if chosen:
        out += _lines(chosen, indent="  ", hanging="  ")
    warnings = [shown_field(w) for w in trust_warnings(res)]
    for w in warnings[:GLANCE_WARNINGS]:
        out += _lines(f"warning: {w}", indent="  ", hanging="    ")
    if len(warnings) > GLANCE_WARNINGS:
        out.append(f"  ... {len(warnings) - GLANCE_WARNINGS} more warnings under Details")
    return out


def trust_warnings(res: PipelineResult) -> list[str]:
    """The result's warnings less those the Trust block already says in its own words (the
    adequacy verdict and where the intervals come from)."""
    said = set(res.adequacy.warnings()) if res.adequacy is not None else set()
    return [w for w in res.identification.warnings if w not in said]


def glance_lines(res: PipelineResult) -> list[str]:
    """The first screen of the report (at most :data:`GLANCE_LINES` lines): what was
    identified, how well it predicts, how far to trust it."""
    out = [f"auvtui report: {res.session.name}", *_what_lines(res), *_predict_lines(res), *trust_lines(res)]
    if len(out) > GLANCE_LINES:  # a long Trust block: its tail is under Details anyway
        out = out[: GLANCE_LINES - 1] + ["  ... (the rest under Details)"]
    return out


def settings_lines(res: PipelineResult) -> list[str]:
    s, ident = res.session, res.identification
    opts = ident.options
    if res.logs and all(is_log(m) for m in s.maneuvers):
        head = f"vehicle {res.vehicle.name} (the prior, L = {res.vehicle.L:g} m), measured logs only"
    else:
        head = f"vehicle {res.vehicle.name} (L = {res.vehicle.L:g} m), speed {s.speed:.4g} m/s, dt {s.dt:g} s"
    out = _lines(
        f"{head}, derivatives {opts.derivatives}, solver {opts.solver}, {ident.n_samples} samples per equation"
    )
    out += _lines("training: " + _numbered([m.label() for m in s.training]))
    if s.validation:
        out += _lines("validation: " + _numbered([m.label() for m in s.validation]))
    if s.measurement.active:
        tail = " (simulated maneuvers only)" if res.logs else ""
        out += _lines("measurement: " + s.measurement.describe() + tail)
    if ident.derivatives_used and ident.derivatives_used != opts.derivatives:
        out += _lines(f"derivatives {opts.derivatives}: {ident.derivatives_used}")
    if ident.despiked is not None:
        total = sum(ident.despiked.values())
        where = ", ".join(f"{k} {v}" for k, v in ident.despiked.items() if v)
        out += _lines(
            f"despike: Hampel filter, {opts.despike_window} samples, "
            f"{opts.despike_threshold:g} scaled MADs: {total} samples replaced"
            + (f" ({where})" if where else "")
        )
    for line in compatibility_lines(res):
        out += _lines(line, hanging="    ")
    for text in ident.warnings:
        out += _lines(f"warning: {shown_field(text)}", hanging="    ")
    for text in getattr(res, "notes", []):
        out += _lines(f"note: {shown_field(text)}", hanging="    ")
    return out


def compatibility_lines(res: PipelineResult) -> list[str]:
    """The data-compatibility estimate: one line of what it found, one of every sensor error."""
    comp = res.compatibility
    if comp is None:
        return []
    lines = [comp.summary() + f" [logs: {{compatibility: {comp.mode}}}]"]
    if comp.parameters:
        lines.append(
            "  sensor errors (95 % intervals; * significant): "
            + "; ".join(p.describe() for p in comp.parameters)
        )
    return lines


def logs_lines(res: PipelineResult) -> list[str]:
    if not res.logs:
        return []
    out = ["", "Logs read"]
    for use in res.logs:
        out += _lines(f"{use.group} {use.index + 1} {use.entry.label()}:")
        for line in use.summary.lines():
            out += _lines(line, indent="  ", hanging="    ")
    return out


_PRIME_INTERVAL = re.compile(r"95 % interval \[([-+0-9.eE]+), ([-+0-9.eE]+)\] includes zero")
_PRIME_WIDTH = re.compile(r"95 % interval ([-+0-9.eE]+) wider than the value")
_PRIME_IMPLAUSIBLE = re.compile(r"implausible: \|([-+0-9.eE]+)\| > ([-+0-9.eE]+) in prime units")


def reason_text(c: CoefficientResult) -> str:
    """Why a coefficient is or is not identifiable, in the coefficient table's unit (prime
    x 1e5, the interval at the estimate's precision): the identification words its
    reasons with intervals and values in prime units."""
    text = c.reason
    if c.ci95 is not None:
        lo, hi = _interval(c)
        width = _scaled(c.ci95[1] - c.ci95[0])
        text = _PRIME_INTERVAL.sub(f"95 % interval [{lo}, {hi}] includes zero", text)
        text = _PRIME_WIDTH.sub(f"95 % interval {width} wide, wider than the value", text)

    def scaled(m: re.Match[str]) -> str:
        return f"implausible: |{float(m[1]) * SCALE:.4g}| > {float(m[2]) * SCALE:.4g}"

    return _PRIME_IMPLAUSIBLE.sub(scaled, text)


def verdict_text(c: CoefficientResult) -> str:
    """The identifiable column: yes, or no with the reason (``not excited: ...`` when the
    data did not excite it, as the counts say)."""
    if c.identifiable:
        text = "yes (collinear)" if c.collinear else "yes"
    elif verdict_of(c) == "not excited":
        text = reason_text(c) if c.reason.startswith("not excited") else "not excited"
    else:
        text = "no: " + reason_text(c) if c.reason else f"no: {c.status}"
    if c.kept_at_prior and c.identified is not None:
        text += f"; fit {_scaled(c.identified)}"
    return text


def coefficient_lines(res: PipelineResult) -> list[str]:
    """Two tables in prime x 1e5, the unit in each header: the values with their
    uncertainty, then why each is (not) identifiable."""
    coefs = list(res.identification.coefficients.values())
    word = "prior" if res.measured else "reference"
    out = [""]
    if res.measured:
        out += _lines(
            f"Identified coefficients, prime x 1e5 (prior = {res.vehicle.name}, the starting model, "
            "not a truth: no error %)"
        )
    else:
        out += _lines(
            "Identified coefficients, prime x 1e5 (error % = 100 |identified - reference| / |reference|)"
        )
    rows = []
    for c in coefs:
        lo, hi = _interval(c)
        rows.append(
            [
                c.name,
                _scaled(c.reference),
                _scaled(c.model_value) + (" p" if c.kept_at_prior else ""),
                _scaled(c.stderr, ".3g"),
                lo,
                hi,
                _fmt(c.model_error_pct, ".3g"),
            ]
        )
    out += table(["coef", word, "identified", "stderr", "95 % low", "95 % high", "error %"], rows)
    if any(c.kept_at_prior for c in coefs):
        out += _lines(
            "identified: the value identified-model.yaml holds; p: the model keeps the "
            "prior (its fit is in the next table; stderr and interval are the fit's)"
        )
    out += _lines(uncertainty_note(res))
    out += ["", *_lines("Identifiability (share: RMS force share of the term; values prime x 1e5)")]
    sens = res.sensitivity
    headers = ["coef", "regressor", "share %", "VIF"] + (["rank"] if sens else []) + ["identifiable"]
    rows = []
    for c in coefs:
        row = [c.name, c.regressor, _fmt(c.share_pct, ".3g"), _fmt(c.vif, ".3g")]
        if sens:
            row.append(_fmt(sens.rank_of(c.name), "d"))
        rows.append([*row, verdict_text(c)])
    out += table(headers, rows, "ll" + "r" * (len(headers) - 3) + "l", wrap=(len(headers) - 1,))
    return out


def refinement_lines(res: PipelineResult) -> list[str]:
    ref = res.identification.refinement
    if ref is None:
        return []
    held = getattr(ref, "held_from", "prior")
    lines = [
        f"Output-error refinement: {len(ref.free)} coefficients freed, {len(ref.pruned)} held "
        f"at the {held}'s values ({', '.join(ref.pruned) or 'none'}); {ref.n_windows} shooting windows, "
        f"{ref.nfev} evaluations, {ref.njev} Jacobians, {ref.seconds:.2f} s",
        f"cost {ref.cost_start:.4g} -> {ref.cost:.4g} (per residual / 0.5: "
        f"{ref.normalized_cost:.3f}, about 1 at the noise floor); {ref.status}",
        "sigma (SI): " + ", ".join(f"{c} {v:.3g} ({ref.sigma_source[c]})" for c, v in ref.sigmas.items()),
    ]
    if ref.latency is not None:
        lines.append(ref.latency.line())
    if ref.monte_carlo:
        mc = ref.monte_carlo
        lines.append(
            f"Monte Carlo over {mc['n']} noise seeds (parametric bootstrap): spread / stderr "
            f"median {_fmt(mc['median_ratio'], '.3g')}; disagree (ratio outside 0.5..2): "
            + (", ".join(mc["disagree"]) or "none")
        )
    return lines


def equation_lines(res: PipelineResult) -> list[str]:
    rows = []
    for d, r in res.identification.dofs.items():
        diag = r.diagnostics
        rows.append(
            [
                f"{d} ({DOF_NAMES[d]})",
                _fmt(r.condition_number, ".3g"),
                _fmt(diag.r2 if diag else None, ".6f"),
                _fmt(diag.rms_residual if diag else None, ".2e"),
                _fmt(diag.intercept if diag else None, ".2e"),
                _fmt(diag.n_support if diag else None),
                _fmt(diag.seconds if diag else None, ".3f"),
                r.note,
            ]
        )
    headers = ["equation", "cond", "R^2", "rms resid", "intercept", "SVs", "fit s", "note"]
    out = ["", "Per equation (residuals in prime units)"]
    out += table(headers, rows, "l" + "r" * 6 + "l", wrap=(7,))
    return out


def summary_lines(res: PipelineResult) -> list[str]:
    n = counts(res)
    summary = summarize(res)
    parts = [f"{n[v]} {v}" for v in VERDICTS if n[v]]
    out = [""]
    text = f"coefficients: {n['total']} in the table: {', '.join(parts)}"
    if not res.measured:  # against a prior there is no error to give
        text += (
            f"; worst error among the identified non-zero ones: "
            f"{_fmt(summary['worst_error_pct'], '.3g')} % ({summary['worst_name'] or '-'})"
        )
    out += _lines(text)
    out += _lines(outcome_line(res))
    out += decision_lines(res)
    if res.peak_memory_mb is not None:
        from .sessions.footprint import estimate_session

        refinement = getattr(res.identification, "refinement", None)
        mc = (refinement.monte_carlo or {}).get("n", 0) if refinement is not None else 0
        est = estimate_session(res.session, with_sensitivity=res.sensitivity is not None, monte_carlo=mc)
        out += _lines(f"memory: peak {res.peak_memory_mb:.0f} MB (estimated before the run: {est.mb:.0f} MB)")
    return out


def validation_lines(res: PipelineResult) -> list[str]:
    out: list[str] = []
    numbered = list(enumerate(res.validation, 1))
    simulated = [(k, v) for k, v in numbered if not v.measured]
    measured = [(k, v) for k, v in numbered if v.measured]
    if simulated:
        out += ["", "Validation fit % (NRMSE, 100 = identical to the reference model)"]
        rows = []
        for k, v in simulated:
            label = f"{k} {v.maneuver}"
            if v.error:
                rows.append([label] + ["-"] * len(FIT_COLUMNS) + [v.error])
            else:
                rows.append([label] + [_fmt(v.fit_pct.get(c), ".3f") for c in FIT_COLUMNS] + [""])
        out += table(
            ["maneuver", *FIT_COLUMNS, "note"], rows, "l" + "r" * len(FIT_COLUMNS) + "l", wrap=(0, 6)
        )
    if measured:
        out += [""]
        out += _lines(
            "Validation against measured logs: fit % (NRMSE, 100 = the measurement) of the "
            f"identified model (id) and of the prior ({res.vehicle.name}), both flown on the log's "
            "own surge and deflections from its initial state"
        )
        rows = []
        for k, v in measured:
            quiet = set(v.quiet)
            for who, fits, err in (("id", v.fit_pct, v.error), ("prior", v.fit_prior_pct, v.prior_error)):
                name = f"{k} {v.maneuver}" if who == "id" else ""
                if err:
                    rows.append([name, who] + ["-"] * len(LOG_FIT_COLUMNS) + [err])
                else:
                    cells = [
                        "quiet" if c in quiet and c in fits else _fmt(fits.get(c), ".1f")
                        for c in LOG_FIT_COLUMNS
                    ]
                    rows.append([name, who, *cells, ""])
        headers = ["log", "model", *LOG_FIT_COLUMNS, "note"]
        out += table(headers, rows, "ll" + "r" * len(LOG_FIT_COLUMNS) + "l", wrap=(0, len(headers) - 1))
        if any(v.quiet for _, v in measured):
            out += _lines(
                "quiet: the measured channel hardly moves (its spread is under 3 noise sigmas), so "
                "its fit % measures the noise, not the model (the numbers are in results.yaml)"
            )
    return out


def ittc_lines(res: PipelineResult) -> list[str]:
    out: list[str] = []
    for k, v in enumerate(res.validation, 1):
        if v.measured or not v.ittc_reference:
            continue
        out += ["", f"ITTC figures: {k} {v.maneuver}"]
        rows = []
        for key, ref in v.ittc_reference.items():
            if key in ("notes", "executes", "side", "L", "switch_deg"):
                continue
            other = v.ittc_identified.get(key) if v.ittc_identified else None
            numbers = isinstance(ref, (int, float)) and isinstance(other, (int, float))
            diff = (other - ref) if numbers else None
            rows.append([key, _fmt(ref, ".4g"), _fmt(other, ".4g"), _fmt(diff, ".3g")])
        out += table(["figure", "reference", "identified", "difference"], rows)
    return out


def sensitivity_lines(res: PipelineResult) -> list[str]:
    sens = res.sensitivity
    if not sens:
        return []
    out = [""]
    out += _lines(
        f"Sensitivity (response change %: zero-value = coefficient set to 0, change-value "
        f"= +-{sens.change_pct:g} %; over the training and validation maneuvers; values prime x 1e5)"
    )
    rows = [
        [
            str(t.rank),
            t.name,
            _fmt(t.value * SCALE, ".2f"),
            _fmt(t.zero_pct, ".3g"),
            _fmt(t.change_pct, ".3g"),
            t.keep or "dropped",
        ]
        for t in sens.terms
    ]
    out += table(["rank", "coef", "value", "zero-value %", "change-value %", "model"], rows, "rlrrrl")
    out += _lines(
        f"proposed reduced model ({len(sens.reduced_terms)} terms): " + ", ".join(sens.reduced_terms)
    )
    if sens.zeros:
        out += _lines("zero in the vehicle (nothing to perturb): " + ", ".join(sens.zeros))
    return out


def plot_lines(res: PipelineResult, width: int) -> list[str]:
    out: list[str] = []
    for v in res.validation:
        if v.identified is None:
            continue
        prior = v.prior if v.measured else None
        ref = v.reference
        if not (isinstance(ref, Record) and not (ref.has("x") and ref.has("y"))):
            out += ["", track_plot(ref, v.identified, width=width, prior=prior, measured=v.measured)]
        out += ["", time_plot(ref, v.identified, width=width, prior=prior, measured=v.measured)]
    return out


def text_report(res: PipelineResult, plots: bool = True, width: int = WIDTH) -> str:
    """The report: the first screen at a glance (:func:`glance_lines`), then the details
    (settings, logs, the coefficient tables, the refinement, the equations, the counts,
    validation, ITTC figures, sensitivity) and the ASCII plots, every line at most 80
    columns; control characters of labels and names escaped."""
    parts = glance_lines(res)
    parts += ["", "Details", *settings_lines(res)]
    parts += logs_lines(res)
    parts += coefficient_lines(res)
    extra = refinement_lines(res)
    if extra:
        parts += [""] + [line for text in extra for line in _lines(text)]
    parts += equation_lines(res)
    parts += summary_lines(res)
    parts += validation_lines(res)
    parts += ittc_lines(res)
    parts += sensitivity_lines(res)
    if plots:
        parts += plot_lines(res, width)
    return printable("\n".join(parts) + "\n")


def outcome(res: PipelineResult) -> str:
    """``ok`` (every fit converged, directly or through its fallback, nothing implausible),
    ``partial`` (some equation failed or some value is implausible) or ``nothing usable``
    (no coefficient identified: the batch run exits 1). A pipeline run carries it judged by
    prediction (:mod:`auvtui.evaluate.outcome`)."""
    if res.outcome is not None:
        return res.outcome.status
    ident = res.identification
    if not ident.usable:
        return "nothing usable"
    bad = [r for r in ident.dofs.values() if r.verdict == "failed"]
    if bad or ident.kept_reference():
        return "partial"
    return "ok"


def decision_lines(res: PipelineResult) -> list[str]:
    """The decisions by prediction: the model's adequacy and why the intervals are what they
    are, then the candidate comparison (:func:`candidate_lines`) when there was one."""
    lines: list[str] = []
    if res.adequacy is not None:
        lines += _lines(res.adequacy.summary())
        if res.adequacy.reason:
            lines += _lines(res.adequacy.reason)
    return lines + candidate_lines(res)


CANDIDATES_SHOWN = 8  # the best ones, then the chosen one and the prior if not among them


def candidate_lines(res: PipelineResult, width: int = WIDTH) -> list[str]:
    """The candidate models compared on held-out data, as tables of at most 80 columns: the
    mean fit % and the psi / r fit % per held-out record (numbered as listed below them);
    as many records to a table as fit in ``width``."""
    t = res.candidates
    if t is None:
        return []
    from .evaluate.candidates import FIT_FLOOR

    keep = t.ranked()[:CANDIDATES_SHOWN]
    for name in (t.chosen, "prior"):
        score = t.score_of(name)
        if score is not None and score not in keep:
            keep.append(score)
    out = [""]
    out += paragraph(
        f"Candidate models, each flown on {len(t.records)} held-out records ({t.mode}): mean fit % "
        f"(clipped at {FIT_FLOOR:g}) and psi/r fit % per record; * the model kept",
        width,
    )
    records = list(t.records)
    per_table = max(1, (width - 40) // 9)
    for start in range(0, max(len(records), 1), per_table):
        chunk = records[start : start + per_table]
        numbers = range(start + 1, start + len(chunk) + 1)
        rows = []
        for score in keep:
            cells = ["/".join(_fmt(score.fits.get(r, {}).get(c), ".0f") for c in ("psi", "r")) for r in chunk]
            mark = "*" if score.name == t.chosen else ""
            note = f"diverged on {len(score.diverged)}" if score.diverged else ""
            rows.append([mark, score.name, f"{score.score:.2f}", *cells, note])
        headers = ["", "candidate", "mean", *[f"{k} psi/r" for k in numbers], "note"]
        out += table(headers, rows, "llr" + "r" * len(chunk) + "l", width=width, wrap=(1, len(headers) - 1))
    out += paragraph("records: " + _numbered(records), width)
    out += paragraph(f"chosen: {t.chosen} ({t.reason})", width)
    return out


def decision_dict(res: PipelineResult) -> dict:
    """results.yaml's keys of the decisions by prediction: ``outcome_detail`` (reasons, and per
    validation log whether the identified model predicts better than the prior), ``adequacy``,
    ``sanity``, ``candidates`` (the comparison table) and, for logs, the windowed fit % per
    validation log (in ``validation``)."""
    out: dict[str, Any] = {}
    if res.outcome is not None:
        out["outcome_detail"] = res.outcome.to_dict()
    if res.adequacy is not None:
        out["adequacy"] = res.adequacy.to_dict()
    if res.sanity is not None:
        out["sanity"] = res.sanity.to_dict()
    if res.candidates is not None:
        out["candidates"] = res.candidates.to_dict()
    return out


def outcome_line(res: PipelineResult) -> str:
    """One line saying what happened: failed equations, fallbacks, implausible values."""
    ident = res.identification
    parts = [f"outcome: {outcome(res)}"]
    if res.outcome is not None and res.outcome.reasons:
        parts.extend(res.outcome.reasons)
    failed = [d for d, r in ident.dofs.items() if r.verdict == "failed"]
    fallback = [d for d, r in ident.dofs.items() if r.verdict == "fallback"]
    implausible = [k for k, c in ident.coefficients.items() if c.status == "implausible"]
    if failed:
        parts.append(f"fit failed for {', '.join(failed)} (those values are not estimates)")
    if fallback:
        how = sorted({str(getattr(ident.dofs[d].diagnostics, "fallback", None)) for d in fallback})
        parts.append(
            f"{ident.options.solver} did not converge for {', '.join(fallback)}: fitted by "
            f"the {'/'.join(how)} fallback (see the equation notes)"
        )
    if implausible:
        parts.append(f"implausible values for {', '.join(implausible)}")
    kept = ident.kept_reference()
    if kept:
        parts.append(f"the identified model keeps the reference value of {', '.join(kept)}")
    return "; ".join(parts)


def summarize(res: PipelineResult) -> dict:
    """The counts results.yaml and the report give, from the verdicts of the coefficient
    table (a coefficient whose data did not move its regressor above the noise is not
    excited, as its row says)."""
    coefs = res.identification.coefficients.values()
    not_excited = sum(verdict_of(c) == "not excited" for c in coefs)
    ok = [c for c in coefs if c.identifiable and c.error_pct is not None]
    worst = max(ok, key=lambda c: float(c.error_pct or 0.0), default=None)
    return {
        "excited": len(coefs) - not_excited,
        "identifiable": sum(c.identifiable for c in coefs),
        "not_excited": not_excited,
        "worst_error_pct": worst.error_pct if worst else None,
        "worst_name": worst.name if worst else None,
        "verdicts": {v: sum(verdict_of(c) == v for c in coefs) for v in VERDICTS},
    }


def _plt() -> Any:
    import plotext as plt

    plt.clear_figure()
    plt.theme("clear")
    plt.limitsize(False, False)  # the size asked for, not clipped to the terminal's: a report is a file
    return plt


def _runs(
    ref: SimResult | Record,
    ident: SimResult | Record,
    prior: SimResult | Record | None,
    measured: bool,
    prior_marker: str,
) -> list[tuple[SimResult | Record, str, str]]:
    """(run, label, marker) of the runs a plot draws: the reference (or the measurement), the
    identified model and, against a log, the prior."""
    runs = [(ref, "measured" if measured else "reference", "o"), (ident, "identified", "x")]
    if prior is not None:
        runs.append((prior, "prior", prior_marker))
    return runs


def track_plot(
    ref: SimResult | Record,
    ident: SimResult | Record,
    width: int = WIDTH,
    height: int = 22,
    prior: SimResult | Record | None = None,
    measured: bool = False,
) -> str:
    """The x-y track of the runs at equal scales (a turning circle is round): the
    reference (or the measurement) and the identified model, and against a log the prior."""
    plt = _plt()
    plt.plotsize(width, height)
    runs = _runs(ref, ident, prior, measured, ".")
    for run, label, marker in runs:
        plt.plot(run["y"], run["x"], label=label, marker=marker)
    east = np.concatenate([np.asarray(r["y"], dtype=float) for r, _, _ in runs])
    north = np.concatenate([np.asarray(r["x"], dtype=float) for r, _, _ in runs])
    ok = np.isfinite(east) & np.isfinite(north)
    (e0, e1), (n0, n1) = equal_limits(east[ok], north[ok], max(width - 9, 4), max(height - 4, 2))
    plt.xlim(e0, e1)
    plt.ylim(n0, n1)
    plt.title(f"{ref.label}: track, x (north, m) against y (east, m)")
    return plt.uncolorize(plt.build())


def time_plot(
    ref: SimResult | Record,
    ident: SimResult | Record,
    width: int = WIDTH,
    height: int = 22,
    prior: SimResult | Record | None = None,
    measured: bool = False,
) -> str:
    """Heading against time of the runs (as :func:`track_plot`) and the rudder."""
    plt = _plt()
    plt.plotsize(width, height)
    for run, label, marker in _runs(ref, ident, prior, measured, "+"):
        plt.plot(run.t, np.degrees(run["psi"]), label=f"psi {label}", marker=marker)
    plt.plot(ref.t, np.degrees(ref["dr"]), label="rudder", marker=".")
    plt.title(f"{ref.label}: heading psi and rudder (deg) against time (s)")
    return plt.uncolorize(plt.build())


# ---- files ----------------------------------------------------------------------------


def _clean(x: Any) -> Any:
    if isinstance(x, float):
        return None if not math.isfinite(x) else float(x)
    if isinstance(x, (np.floating, np.integer)):
        return _clean(x.item())
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def results_dict(res: PipelineResult) -> dict:
    coefs = {}
    for c in res.identification.coefficients.values():
        coefs[c.name] = {
            "dof": c.dof,
            "regressor": c.regressor,
            "reference": c.reference,
            "identified": c.identified,
            "error_pct": c.error_pct,
            "share_pct": c.share_pct,
            "vif": c.vif,
            "identifiable": c.identifiable,
            "collinear": c.collinear,
            "excited": c.excited,
            "reason": c.reason,
            "stderr": c.stderr,
            "ci95": list(c.ci95) if c.ci95 is not None else None,
            "uncertainty": c.uncertainty or None,
            "verdict": c.status,
        }
        if res.identification.refinement is not None or res.identification.model_values is not None:
            # what identified-model.yaml holds ("identified" stays the fit)
            coefs[c.name]["model_value"] = res.identified_vehicle.coefficients.get(c.name)
            coefs[c.name]["kept_at_prior"] = c.kept_at_prior
        if c.start is not None:
            coefs[c.name]["equation_error_value"] = c.start
        if c.stderr_mc is not None:
            coefs[c.name]["stderr_monte_carlo"] = c.stderr_mc
        if res.sensitivity:
            coefs[c.name]["sensitivity_rank"] = res.sensitivity.rank_of(c.name)
    dofs = {}
    for d, r in res.identification.dofs.items():
        diag = r.diagnostics
        dofs[d] = {
            "condition_number": r.condition_number,
            "terms": list(r.terms),
            "note": r.note,
            "r2": diag.r2 if diag else None,
            "rms_residual": diag.rms_residual if diag else None,
            "intercept": diag.intercept if diag else None,
            "n_support": diag.n_support if diag else None,
            "seconds": diag.seconds if diag else None,
            "verdict": r.verdict,
            "solver": diag.solver if diag else None,
            "converged": diag.converged if diag else None,
            "fallback": diag.fallback if diag else None,
        }
    validation = []
    for v in res.validation:
        if v.measured:
            validation.append(
                {
                    "log": v.maneuver,
                    "measured": True,
                    "fit_pct": dict(v.fit_pct),
                    "fit_prior_pct": dict(v.fit_prior_pct),
                    "quiet": list(v.quiet),
                    "error": v.error,
                    "prior_error": v.prior_error,
                    "window_s": v.window_s,
                    "fit_window_pct": dict(v.fit_window_pct),
                    "fit_prior_window_pct": dict(v.fit_prior_window_pct),
                    "windows": v.windows,
                    "windows_diverged": v.windows_diverged,
                }
            )
            continue
        validation.append(
            {
                "maneuver": v.maneuver,
                "fit_pct": dict(v.fit_pct),
                "ittc": {"reference": v.ittc_reference, "identified": v.ittc_identified},
                "error": v.error,
            }
        )
    out = {
        "session": res.session.name,
        "vehicle": res.vehicle.name,
        "speed_m_s": res.session.speed,
        "dt": res.session.dt,
        "derivatives": res.identification.options.derivatives,
        "solver": res.identification.options.solver,
        "n_samples": res.identification.n_samples,
        "log_dt": res.session.log_dt,
        "derivatives_used": res.identification.derivatives_used,
        "despiked": res.identification.despiked,
        "peak_memory_mb": res.peak_memory_mb,
        "outcome": outcome(res),
        "kept_reference": res.identification.kept_reference(),
        "summary": summarize(res),
        "warnings": list(res.identification.warnings),
        "notes": list(getattr(res, "notes", [])),
        "coefficients": coefs,
        "equations": dofs,
        "validation": validation,
        "timings_s": res.timings,
        **decision_dict(res),
    }
    structure = res.identification.structure()
    if structure is not None:  # the model structure options (absent for the seed model)
        out["structure"] = structure
    ref = res.identification.refinement
    if ref is not None:
        refinement: dict[str, Any] = {
            "method": "output-error",
            "free": list(ref.free),
            "pruned": list(ref.pruned),
            "windows": ref.n_windows,
            "evaluations": ref.nfev,
            "jacobians": ref.njev,
            "cost_start": ref.cost_start,
            "cost": ref.cost,
            "normalized_cost": ref.normalized_cost,
            "sigma": dict(ref.sigmas),
            "sigma_source": dict(ref.sigma_source),
            "residual_rms": dict(ref.residual_rms),
            "correlation_lag": ref.max_lag,
            "status": ref.status,
            "seconds": ref.seconds,
            "noise_sigma": dict(getattr(ref, "noise_sigmas", {})),
            "kept": getattr(ref, "kept", None),
            "costs": dict(getattr(ref, "costs", {})),
            "held_from": getattr(ref, "held_from", "prior"),
            "started_from": getattr(ref, "started_from", "equation-error estimate"),
            "start_values": dict(getattr(ref, "start_values", {})),
        }
        if ref.monte_carlo:
            refinement["monte_carlo"] = dict(ref.monte_carlo)
        if ref.latency is not None:
            refinement["latency"] = ref.latency.to_dict()
        out["refinement"] = refinement
    if res.compatibility is not None:
        out["compatibility"] = res.compatibility.to_dict()
    if res.logs:
        out["prior"] = res.vehicle.name
        out["reference_is_truth"] = not res.measured
        out["logs"] = [use.to_dict() for use in res.logs]
    if res.sensitivity:
        out["sensitivity"] = {
            "change_pct": res.sensitivity.change_pct,
            "zero_threshold_pct": res.sensitivity.zero_threshold_pct,
            "change_threshold_pct": res.sensitivity.change_threshold_pct,
            "reduced_terms": res.sensitivity.reduced_terms,
            "zero_in_vehicle": res.sensitivity.zeros,
            "ranking": [
                {
                    "rank": t.rank,
                    "name": t.name,
                    "zero_value_pct": t.zero_pct,
                    "change_value_pct": t.change_pct,
                    "keep": t.keep or None,
                }
                for t in res.sensitivity.terms
            ],
        }
    return _clean(out)


def csv_names(
    training: Iterable[str], validation: Iterable[str], measured: Iterable[bool] | None = None
) -> dict[str, list]:
    """The CSV file names --out writes for runs of these labels: the training names
    (simulated runs), and per validation entry its names: reference and identified for a
    simulated maneuver; measured, identified and prior for a log (``measured``)."""
    names: dict[str, list] = {
        "training": [f"training/{k + 1:02d}-{slug(t)}.csv" for k, t in enumerate(training)],
        "validation": [],
    }
    validation = list(validation)
    flags = list(measured) if measured is not None else [False] * len(validation)
    for k, (label, is_measured) in enumerate(zip(validation, flags)):
        base = f"validation/{k + 1:02d}-{slug(label)}"
        if is_measured:
            names["validation"].append(
                [f"{base}-measured.csv", f"{base}-identified.csv", f"{base}-prior.csv"]
            )
        else:
            names["validation"].append([f"{base}-reference.csv", f"{base}-identified.csv"])
    return names


def output_names(session: Session) -> list[str]:
    """Every file name --out will write for ``session`` (known before the run; a log split
    into segments gives one set of names per segment)."""
    from .sessions.logentry import is_log

    csv = csv_names(
        [m.label() for m in session.training if not is_log(m)],
        [m.label() for m in session.validation],
        [is_log(m) for m in session.validation],
    )
    return [
        "results.yaml",
        "identified-model.yaml",
        "report.txt",
        "session.yaml",
        *csv["training"],
        *(n for names in csv["validation"] for n in names),
    ]


def write_csv(path: Path, result: SimResult | Record) -> None:
    """A SimResult's channels, or a Record as canonical CSV (:mod:`auvtui.sessions.logexport`)."""
    if not hasattr(result, "to_columns"):
        from .sessions.logexport import write_log_csv

        write_log_csv(path, result)
        return
    cols = result.to_columns()
    names = list(cols)
    data = np.column_stack([cols[n] for n in names])
    lines = [",".join(names)]
    lines += [",".join(f"{x:.10g}" for x in row) for row in data]
    atomic_write_text(path, "\n".join(lines) + "\n")


def output_files(res: PipelineResult, report_text: str) -> dict[str, str | object]:
    """Relative file name -> content (text) or SimResult (CSV): what --out writes."""
    from .model.vehicle import Vehicle

    files: dict[str, object] = {}
    files["results.yaml"] = "# auvtui results (see docs/batch.md, 'Batch outputs')\n" + yamlfile.dump(
        results_dict(res), sort_keys=False, width=100
    )
    ident: Vehicle = res.identified_vehicle
    kept = [c.name for c in res.identification.coefficients.values() if not c.excited]
    rejected = res.identification.kept_reference()
    doc = ident.to_dict()
    doc["description"] = (
        f"{res.vehicle.name} identified by auvtui from session "
        f"{res.session.name!r} ({', '.join(m.label() for m in res.session.training)}); "
        f"derivatives {res.identification.options.derivatives}, solver "
        f"{res.identification.options.solver}."
        + (
            f" The model is the candidate that predicts held-out data best: {res.candidates.chosen} "
            f"({res.candidates.mode})."
            if res.candidates is not None
            else ""
        )
    )
    doc["notes"] = (
        "Coefficients the training data did not excite keep the reference value: "
        + (", ".join(kept) if kept else "none")
        + ". "
        + (
            "Coefficients whose fit failed or whose value was implausible keep the "
            "reference value too: " + ", ".join(rejected) + ". "
            if rejected
            else ""
        )
        + "Identifiable flags, shares and "
        "VIFs are in results.yaml. Reference vehicle notes: " + (res.vehicle.notes or "-")
    )
    files["identified-model.yaml"] = "# Identified vehicle written by auvtui (prime units)\n" + yamlfile.dump(
        doc, sort_keys=False, width=100
    )
    files["report.txt"] = report_text
    files.update(csv_files(res.training, res.validation))
    return files


def csv_files(training: Iterable[Any], validation: Iterable[Any]) -> dict[str, object]:
    """The CSV files --out writes (relative name -> run): every simulated training run as
    logged, and per validation entry its reference (or measurement), the identified model's
    run and, against a log, the prior's replay."""
    training, validation = list(training), list(validation)
    csv = csv_names(
        [r.label for r in training],
        [v.maneuver for v in validation],
        [v.measured for v in validation],
    )
    files: dict[str, object] = dict(zip(csv["training"], training))
    for k, v in enumerate(validation):
        names = csv["validation"][k]
        files[names[0]] = v.reference
        if v.identified is not None:
            files[names[1]] = v.identified
        if v.prior is not None:
            files[names[2]] = v.prior
    return files
