"""report.txt at a glance: 80 columns, its first 20 lines say what was identified, how
well the model predicts and how far to trust it; intervals at the estimate's precision;
maneuvers counted from 1; counts that agree with the table; measured, identified and
prior drawn in log plots; --help from the real defaults."""

from __future__ import annotations

import re

import pytest

from auvtui.cli import main
from auvtui.pipeline import run_session
from auvtui.report import GLANCE_LINES, WIDTH, counts, text_report
from auvtui.sessions.files import example_path, list_examples, load_session
from auvtui.sessions.session import default_session


@pytest.fixture(scope="module")
def log_run():
    """The bundled trial-logs session without its refinement (seconds, not a minute)."""
    s = load_session("trial-logs")
    s = s.replace(identification=s.identification.replace(refine="none", solver="ols"))
    return run_session(s)


@pytest.fixture(scope="module")
def sim_run():
    return run_session(default_session())


def section(lines: list[str], title: str) -> list[str]:
    """The lines of the table under ``title`` (its header, rule and rows)."""
    start = next(k for k, line in enumerate(lines) if line.startswith(title))
    rule = next(k for k in range(start, len(lines)) if lines[k].startswith("----"))
    end = next((k for k in range(rule + 1, len(lines)) if not lines[k].strip()), len(lines))
    return lines[rule - 1 : end]


@pytest.mark.parametrize("which", ["log_run", "sim_run"])
def test_every_line_fits_80_columns_and_the_first_screen_answers(which, request):
    res = request.getfixturevalue(which)
    text = text_report(res)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= WIDTH, max(lines, key=len)
    head = "\n".join(lines[:GLANCE_LINES])
    assert head.startswith(f"auvtui report: {res.session.name}\nWhat: 31 coefficients of npsauv2")
    assert "How well it predicts (NRMSE fit %" in head
    for k, v in enumerate(res.validation, 1):  # each validation entry's fit, counted from 1
        assert re.search(rf"\n  {k} {re.escape(v.maneuver)} +psi {v.fit_pct['psi']:.1f}", head), head
    n = counts(res)
    assert f"\n  identified {n['identified']} of {n['total']} coefficients" in head
    trust = head.index("Trust:\n")
    if res.adequacy is not None:  # the verdict opens the Trust block
        assert head[trust:].startswith(
            f"Trust:\n  adequacy: {res.adequacy.verdict.replace('mismatch', 'model mismatch')}"
        )
    if res.candidates is not None:  # the candidate kept, on the first screen; the comparison in 80 columns
        assert f"kept by prediction: {res.candidates.chosen}" in " ".join(head.split())
        assert "\nCandidate models, each flown on" in text
    assert "outcome: " in head
    assert lines[GLANCE_LINES - 1].strip() == "" or "Details" in "\n".join(lines[: GLANCE_LINES + 2])


def test_intervals_are_printed_at_the_estimates_precision(sim_run):
    rows = section(text_report(sim_run, plots=False).splitlines(), "Identified coefficients")[2:]
    rows = [r for r in rows if re.match(r"[A-Z]_\w+ ", r)]
    checked = 0
    for row in rows:
        cells = row.replace(" p ", "   ").split()  # "p": kept at the prior
        if len(cells) < 7 or cells[2] == "-":
            continue
        decimals = {len(x.split(".")[1]) for x in (cells[2], cells[4], cells[5])}
        assert decimals == {2}, row
        checked += 1
    assert checked >= 20
    y_r = next(r for r in rows if r.startswith("Y_r "))
    lo, hi = (float(x) for x in y_r.split()[4:6])
    assert lo < float(y_r.split()[2]) < hi and lo != hi  # was [3000, 3000] around 2999.97


def verdicts_of(lines: list[str]) -> dict[str, str]:
    """Coefficient -> the identifiable column of the report's identifiability table."""
    table = section(lines, "Identifiability")
    at = table[0].index("identifiable")  # where the verdict column starts
    out = {}
    for row in table[2:]:
        if re.match(r"[A-Z]_\w+ ", row):  # a continuation line of a wrapped reason starts with spaces
            out[row.split()[0]] = row[at:].strip()
    return out


def check_counts(res, expect_not_excited: list[str]) -> None:
    text = text_report(res, plots=False)
    lines = text.splitlines()
    verdicts = verdicts_of(lines)
    not_excited = [n for n, v in verdicts.items() if v.startswith("not excited")]
    identified = [n for n, v in verdicts.items() if v.startswith("yes")]
    assert not_excited == expect_not_excited
    n = counts(res)
    assert n["not excited"] == len(not_excited) and n["identified"] == len(identified)
    glance = " ".join(" ".join(lines[:GLANCE_LINES]).split())
    assert f"not excited {len(not_excited)} ({', '.join(not_excited)})" in glance
    assert f"{len(not_excited)} not excited" in " ".join(text.split())


def test_counts_agree_with_the_table(sim_run):
    check_counts(sim_run, ["Z_ds", "Z_db", "M_ds", "M_db"])


def test_maneuvers_count_from_1(log_run):
    text = text_report(log_run, plots=False)
    assert "training[0]" not in text and "validation[0]" not in text
    assert "\ntraining 1 zigzag 20/20 stbd:" in text and "\nvalidation 3 turn 20 deg port:" in text


@pytest.mark.slow
def test_the_trial_logs_report_at_a_glance():
    """The bundled trial-logs, refined as it is: 80 columns; the first 20 lines answer what,
    how well, how far to trust it; db, which the logs do not move above their noise, is
    counted not excited as its rows say (the count said 0)."""
    res = run_session(load_session("trial-logs"))
    text = text_report(res)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= WIDTH
    head = "\n".join(lines[:GLANCE_LINES])
    for words in ("What: ", "How well it predicts", "Trust:", "adequacy: ", "identified ", "outcome: "):
        assert words in head, words
    check_counts(res, ["Z_db", "M_db"])


def test_a_reason_speaks_the_tables_unit(log_run):
    """A not-identifiable reason quotes its interval in prime x 1e5, as the value table
    above it (the interval was in prime units next to values x 1e5)."""
    text = text_report(log_run, plots=False)
    for name, c in log_run.identification.coefficients.items():
        if c.ci95 is None or "includes zero" not in c.reason:
            continue
        lo, hi = c.ci95[0] * 1e5, c.ci95[1] * 1e5
        assert f"95 % interval [{lo:.2f}, {hi:.2f}] includes" in " ".join(text.split()), name
        return
    pytest.fail("no interval that includes zero in this run")


def test_log_plots_draw_the_measurement_the_identified_model_and_the_prior(log_run):
    text = text_report(log_run)
    plots = text[text.index("track, x (north, m)") :]
    for legend in ("measured", "identified", "prior", "psi measured", "psi identified", "psi prior"):
        assert legend in plots, legend
    assert "reference" not in plots


def test_help_describes_the_real_default_session(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    d = default_session()
    ident = d.identification
    assert f"derivatives {ident.derivatives}, solver {ident.solver}, refine {ident.refine}" in text
    assert ", ".join(m.label() for m in d.validation) in text
    assert "central differences, fast exact SVR" not in text


def test_list_examples_shows_each_file(capsys):
    assert main(["--list-examples"]) == 0
    out = capsys.readouterr().out
    for name in list_examples():
        assert f"{name:18s} {example_path(name)}" in out
        assert example_path(name).is_file()
