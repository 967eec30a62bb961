"""Text report and output files of a pipeline run (no Textual).

The report has a Table-2-style coefficient table (values x 1e5 in prime units,
as the paper prints them), the per-equation fit diagnostics, the validation fit
table, the ITTC figures of both models side by side and ASCII plots (plotext)
of the validation tracks and of heading and rudder against time.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .data.record import Record
from .model.dynamics import DOF_NAMES
from .pipeline import PipelineResult
from .plotscale import equal_limits
from .sessions.logentry import is_log
from .sim.simulate import SimResult
from .storage import yamlfile
from .storage.fileio import atomic_write_text, slug

if TYPE_CHECKING:  # pragma: no cover
    from .ident.results import CoefficientResult
    from .sessions.session import Session

FIT_COLUMNS = ("psi", "r", "v", "p", "track")
LOG_FIT_COLUMNS = ("psi", "r", "v", "p", "theta", "w", "track")


def _fmt(x: float | None, spec: str = ".4g", none: str = "-") -> str:
    if x is None:
        return none
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("nan" if math.isnan(x) else "-inf")
    return format(x, spec)


def _table(headers: list[str], rows: Iterable[list[str]], align: str | None = None) -> str:
    rows = [list(map(str, r)) for r in rows]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    align = align or "l" + "r" * (len(headers) - 1)

    def line(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if a == "l" else c.rjust(w) for c, w, a in zip(cells, widths, align))

    out = [line(headers), "  ".join("-" * w for w in widths)]
    out += [line(r) for r in rows]
    return "\n".join(s.rstrip() for s in out)


def _interval(c: CoefficientResult) -> str:
    """The 95 % interval x 1e5 as [lo, hi]."""
    if c.ci95 is None:
        return "-"
    return f"[{_fmt(c.ci95[0] * 1e5, '.4g')}, {_fmt(c.ci95[1] * 1e5, '.4g')}]"


def uncertainty_note(res: PipelineResult) -> str:
    """One line saying where the standard errors come from."""
    ident = res.identification
    if ident.refinement is not None:
        return (
            "stderr / 95 % interval: output-error (Cramer-Rao bound from the output-error "
            "Jacobian, corrected for coloured residuals)"
        )
    return (
        "stderr / 95 % interval: equation-error regression (least-squares covariance, corrected "
        "for coloured residuals; blind to the bias of noisy regressors)"
    )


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
    if ref.monte_carlo:
        mc = ref.monte_carlo
        lines.append(
            f"Monte Carlo over {mc['n']} noise seeds (parametric bootstrap): spread / stderr "
            f"median {_fmt(mc['median_ratio'], '.3g')}; disagree (ratio outside 0.5..2): "
            + (", ".join(mc["disagree"]) or "none")
        )
    return lines


def coefficient_rows(res: PipelineResult) -> list[list[str]]:
    rows = []
    sens = res.sensitivity
    for c in res.identification.coefficients.values():
        ident = "yes" if c.identifiable else "no: " + c.reason
        if c.identifiable and c.collinear:
            ident = "yes (collinear)"
        if c.kept_at_prior and c.identified is not None:
            ident += f"; fit {c.identified * 1e5:.2f}"
        rank = sens.rank_of(c.name) if sens else None
        row = [
            c.name,
            c.regressor,
            _fmt(None if c.reference is None else c.reference * 1e5, ".2f"),
            # the value the identified model holds; "p": the prior (the fit: last column)
            _fmt(None if c.model_value is None else c.model_value * 1e5, ".2f")
            + (" p" if c.kept_at_prior else ""),
            _fmt(None if c.stderr is None else c.stderr * 1e5, ".3g"),
            _interval(c),
            _fmt(c.model_error_pct, ".3g"),
            _fmt(c.share_pct, ".3g"),
            _fmt(c.vif, ".3g"),
        ]
        if sens:
            row.append(_fmt(rank, "d"))
        row.append(ident)
        rows.append(row)
    return rows


def text_report(res: PipelineResult, plots: bool = True, width: int = 100) -> str:  # noqa: C901 - to be split below complexity 20
    s = res.session
    ident = res.identification
    opts = ident.options
    parts = []
    parts.append(f"auvtui report: {s.name}")
    if res.logs and all(is_log(m) for m in s.maneuvers):
        head = f"vehicle {res.vehicle.name} (the prior, L = {res.vehicle.L:g} m), measured logs only"
    else:
        head = f"vehicle {res.vehicle.name} (L = {res.vehicle.L:g} m), speed {s.speed:.4g} m/s, dt {s.dt:g} s"
    parts.append(
        f"{head}, derivatives {opts.derivatives}, solver {opts.solver}, "
        f"{ident.n_samples} samples per equation"
    )
    parts.append("training: " + ", ".join(m.label() for m in s.training))
    if s.measurement.active:
        parts.append(
            "measurement: " + s.measurement.describe() + (" (simulated maneuvers only)" if res.logs else "")
        )
    if ident.derivatives_used and ident.derivatives_used != opts.derivatives:
        parts.append(f"derivatives {opts.derivatives}: {ident.derivatives_used}")
    if ident.despiked is not None:
        total = sum(ident.despiked.values())
        where = ", ".join(f"{k} {v}" for k, v in ident.despiked.items() if v)
        parts.append(
            f"despike: Hampel filter, {opts.despike_window} samples, "
            f"{opts.despike_threshold:g} scaled MADs: {total} samples replaced"
            + (f" ({where})" if where else "")
        )
    for text in ident.warnings:
        parts.append(f"warning: {text}")
    for text in getattr(res, "notes", []):
        parts.append(f"note: {text}")
    if res.logs:
        parts.append("")
        parts.append("Logs read")
        for use in res.logs:
            parts.append(f"{use.group}[{use.index}] {use.entry.label()}:")
            parts.extend("  " + line for line in use.summary.lines())
    parts.append("")
    if res.measured:
        parts.append(
            f"Identified coefficients (prime x 1e5; prior = {res.vehicle.name}, the starting "
            "model, not a truth: no error %; share = RMS force share of the term)"
        )
    else:
        parts.append(
            "Identified coefficients (prime x 1e5; error % = 100 |id - ref| / |ref|; share = "
            "RMS force share of the term)"
        )
    headers = [
        "coef",
        "regressor",
        "prior" if res.measured else "reference",
        "identified",
        "stderr",
        "95 % interval",
        "error %",
        "share %",
        "VIF",
    ]
    if res.sensitivity:
        headers.append("rank")
    headers.append("identifiable")
    parts.append(_table(headers, coefficient_rows(res), "ll" + "r" * (len(headers) - 3) + "l"))
    if any(c.kept_at_prior for c in ident.coefficients.values()):
        parts.append(
            "identified: the value identified-model.yaml holds; p: the refined model keeps the "
            "prior (the fit is in the last column; stderr and interval are the fit's)"
        )
    parts.append(uncertainty_note(res))
    extra = refinement_lines(res)
    if extra:
        parts.append("")
        parts += extra
    parts.append("")
    rows = []
    for d, r in ident.dofs.items():
        diag = r.diagnostics
        rows.append(
            [
                f"{d} ({DOF_NAMES[d]})",
                _fmt(r.condition_number, ".3g"),
                _fmt(diag.r2 if diag else None, ".8f"),
                _fmt(diag.rms_residual if diag else None, ".2e"),
                _fmt(diag.intercept if diag else None, ".2e"),
                _fmt(diag.n_support if diag else None),
                _fmt(diag.seconds if diag else None, ".3f"),
                r.note,
            ]
        )
    parts.append("Per equation")
    parts.append(
        _table(
            ["equation", "cond", "R^2", "rms resid", "intercept", "SVs", "fit s", "note"],
            rows,
            "l" + "r" * 6 + "l",
        )
    )
    summary = summarize(res)
    parts.append("")
    parts.append(
        f"identifiable: {summary['identifiable']} of {summary['excited']} excited coefficients "
        f"({summary['not_excited']} not excited); worst error among identifiable "
        f"non-zero ones: {_fmt(summary['worst_error_pct'], '.3g')} % "
        f"({summary['worst_name'] or '-'})"
    )
    parts.append(outcome_line(res))
    parts.extend(decision_lines(res))
    if res.peak_memory_mb is not None:
        from .sessions.footprint import estimate_session

        refinement = getattr(res.identification, "refinement", None)
        mc = (refinement.monte_carlo or {}).get("n", 0) if refinement is not None else 0
        est = estimate_session(s, with_sensitivity=res.sensitivity is not None, monte_carlo=mc)
        parts.append(f"memory: peak {res.peak_memory_mb:.0f} MB (estimated before the run: {est.mb:.0f} MB)")
    simulated = [v for v in res.validation if not v.measured]
    measured = [v for v in res.validation if v.measured]
    if simulated:
        parts.append("")
        parts.append("Validation fit % (NRMSE, 100 = identical to the reference model)")
        vrows = []
        for v in simulated:
            if v.error:
                vrows.append([v.maneuver] + ["-"] * len(FIT_COLUMNS) + [v.error])
            else:
                vrows.append([v.maneuver] + [_fmt(v.fit_pct.get(k), ".3f") for k in FIT_COLUMNS] + [""])
        parts.append(_table(["maneuver", *FIT_COLUMNS, "note"], vrows, "l" + "r" * len(FIT_COLUMNS) + "l"))
    if measured:
        parts.append("")
        parts.append(
            "Validation against measured logs: fit % (NRMSE, 100 = the measurement) of the "
            f"identified model and of the prior ({res.vehicle.name}), both flown on the log's "
            "own surge and deflections from its initial state"
        )
        cols = LOG_FIT_COLUMNS
        vrows = []
        for v in measured:
            quiet = set(v.quiet)
            for who, fits, err in (
                ("identified", v.fit_pct, v.error),
                ("prior", v.fit_prior_pct, v.prior_error),
            ):
                name = v.maneuver if who == "identified" else ""
                if err:
                    vrows.append([name, who] + ["-"] * len(cols) + [err])
                else:
                    cells = ["quiet" if k in quiet and k in fits else _fmt(fits.get(k), ".2f") for k in cols]
                    vrows.append([name, who, *cells, ""])
        parts.append(_table(["log", "model", *cols, "note"], vrows, "ll" + "r" * len(cols) + "l"))
        if any(v.quiet for v in measured):
            parts.append(
                "quiet: the measured channel hardly moves (its spread is under 3 noise sigmas), so "
                "its fit % measures the noise, not the model (the numbers are in results.yaml)"
            )
    for v in simulated:
        if not v.ittc_reference:
            continue
        parts.append("")
        parts.append(f"ITTC figures: {v.maneuver}")
        irows = []
        for key, ref in v.ittc_reference.items():
            if key in ("notes", "executes", "side", "L", "switch_deg"):
                continue
            other = v.ittc_identified.get(key) if v.ittc_identified else None
            diff = (
                (other - ref) if isinstance(ref, (int, float)) and isinstance(other, (int, float)) else None
            )
            irows.append([key, _fmt(ref, ".4g"), _fmt(other, ".4g"), _fmt(diff, ".3g")])
        parts.append(_table(["figure", "reference", "identified", "difference"], irows))
    if res.sensitivity:
        sens = res.sensitivity
        parts.append("")
        parts.append(
            f"Sensitivity (response change %: zero-value = coefficient set to 0, change-value "
            f"= +-{sens.change_pct:g} %; over the training and validation maneuvers)"
        )
        srows = [
            [
                str(t.rank),
                t.name,
                _fmt(t.value * 1e5, ".2f"),
                _fmt(t.zero_pct, ".3g"),
                _fmt(t.change_pct, ".3g"),
                t.keep or "dropped",
            ]
            for t in sens.terms
        ]
        parts.append(
            _table(["rank", "coef", "value x1e5", "zero-value %", "change-value %", "model"], srows, "rlrrrl")
        )
        parts.append(
            f"proposed reduced model ({len(sens.reduced_terms)} terms): " + ", ".join(sens.reduced_terms)
        )
        if sens.zeros:
            parts.append("zero in the vehicle (nothing to perturb): " + ", ".join(sens.zeros))
    if plots and res.validation:
        for v in res.validation:
            if v.identified is None:
                continue
            parts.append("")
            ref = v.reference
            if not (isinstance(ref, Record) and not (ref.has("x") and ref.has("y"))):
                parts.append(track_plot(v.reference, v.identified, width=width))
            parts.append(time_plot(v.reference, v.identified, width=width))
    return "\n".join(parts) + "\n"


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
    """The decisions by prediction: the model's adequacy in one line, and the candidate
    comparison (:func:`auvtui.evaluate.candidates.table_text`) when there was one."""
    lines = []
    if res.adequacy is not None:
        lines.append(res.adequacy.summary())
        if res.adequacy.reason:
            lines.append(res.adequacy.reason)
    if res.candidates is not None:
        from .evaluate.candidates import table_text

        lines.append("")
        lines.append(table_text(res.candidates))
    return lines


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
    coefs = res.identification.coefficients.values()
    excited = [c for c in coefs if c.excited]
    ok = [c for c in coefs if c.identifiable and c.error_pct is not None]
    worst = max(ok, key=lambda c: float(c.error_pct or 0.0), default=None)
    return {
        "excited": len(excited),
        "identifiable": sum(c.identifiable for c in coefs),
        "not_excited": sum(not c.excited for c in coefs),
        "worst_error_pct": worst.error_pct if worst else None,
        "worst_name": worst.name if worst else None,
    }


def _plt() -> Any:
    import plotext as plt

    plt.clear_figure()
    plt.theme("clear")
    plt.limitsize(False, False)  # the size asked for, not clipped to the terminal's: a report is a file
    return plt


def track_plot(ref: SimResult | Record, ident: SimResult | Record, width: int = 100, height: int = 22) -> str:
    """The x-y track of both runs at equal scales (a turning circle is round)."""
    plt = _plt()
    plt.plotsize(width, height)
    plt.plot(ref["y"], ref["x"], label="reference", marker="o")
    plt.plot(ident["y"], ident["x"], label="identified", marker="x")
    east = np.concatenate([np.asarray(ref["y"], dtype=float), np.asarray(ident["y"], dtype=float)])
    north = np.concatenate([np.asarray(ref["x"], dtype=float), np.asarray(ident["x"], dtype=float)])
    (e0, e1), (n0, n1) = equal_limits(east, north, max(width - 9, 4), max(height - 4, 2))
    plt.xlim(e0, e1)
    plt.ylim(n0, n1)
    plt.title(f"{ref.label}: track, x (north, m) against y (east, m)")
    return plt.uncolorize(plt.build())


def time_plot(ref: SimResult | Record, ident: SimResult | Record, width: int = 100, height: int = 22) -> str:
    plt = _plt()
    plt.plotsize(width, height)
    plt.plot(ref.t, np.degrees(ref["psi"]), label="psi reference", marker="o")
    plt.plot(ident.t, np.degrees(ident["psi"]), label="psi identified", marker="x")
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
        }
        if ref.monte_carlo:
            refinement["monte_carlo"] = dict(ref.monte_carlo)
        out["refinement"] = refinement
    if res.logs:
        out["prior"] = res.vehicle.name
        out["reference_is_truth"] = not res.measured
        out["logs"] = [use.to_dict() for use in res.logs]
    if res.sensitivity:
        out["sensitivity"] = {
            "change_pct": res.sensitivity.change_pct,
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
    files["results.yaml"] = "# auvtui results (see README 'Batch outputs')\n" + yamlfile.dump(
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
    csv = csv_names(
        [r.label for r in res.training],
        [v.maneuver for v in res.validation],
        [v.measured for v in res.validation],
    )
    for name, r in zip(csv["training"], res.training):
        files[name] = r
    for k, v in enumerate(res.validation):
        names = csv["validation"][k]
        files[names[0]] = v.reference
        if v.identified is not None:
            files[names[1]] = v.identified
        if v.prior is not None:
            files[names[2]] = v.prior
    return files
