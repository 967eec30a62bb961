"""Windowed validation of a log (each 20 s window flown from its measured state) and the
outcome judged per validation log."""

from __future__ import annotations

import math

import pytest

from auvtui.data.record import Record
from auvtui.evaluate.outcome import decide_outcome, log_outcomes
from auvtui.evaluate.validate import ValidationResult, validate_log, window_starts, windowed_replay
from auvtui.model.maneuvers import Zigzag
from auvtui.sim.simulate import simulate


@pytest.fixture(scope="module")
def log(nps, U6):
    run = simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=70), U6, 0.05)
    rec = Record.from_sim(run)
    # as a measured log: its states are what the validation compares with
    return rec


def test_window_starts():
    # 70 s at 0.05 s: windows of 400 samples start at 0, 400, 800; the tail of 201 samples is
    # more than half a window and keeps its own
    assert window_starts(1401, 0.05, 20.0) == [0, 400, 800, 1200]
    assert window_starts(1300, 0.05, 20.0) == [0, 400, 800]  # a tail of 100 joins the last
    assert window_starts(500, 0.05, 20.0) == []  # shorter than 1.5 windows


def test_windows_restart_from_the_measured_state(nps, log):
    # the model that made the log is perfect window by window too; a model with an unmodelled
    # constant yaw moment drifts off in heading over the whole log, and restarted every 20 s
    # from the measured state it errs far less
    flown, n, bad = windowed_replay(nps, log)
    assert n == 4 and bad == 0
    off = nps.with_coefficients({"N_0": 1e-4})
    v = validate_log(nps, off, log)
    assert v.windows == 4 and v.window_s == 20.0
    assert v.fit_prior_window_pct["psi"] > 99.9 and v.fit_prior_pct["psi"] > 99.9
    assert v.fit_window_pct["psi"] > 85.0 > 70.0 > v.fit_pct["psi"]
    assert v.windows_diverged == 0


def test_a_window_that_diverges_counts_as_no_skill(nps, log):
    wild = nps.with_coefficients({"K_p": 0.05, "K_pp": 0.5})
    v = validate_log(nps, wild, log)
    assert v.diverged and v.windows_diverged >= 1 and math.isfinite(v.fit_window_pct["psi"])


def vr(name, fits, prior, error=None):
    return ValidationResult(name, None, None, fit_pct=fits, measured=True, fit_prior_pct=prior, error=error)


class Ident:
    """The bits of an Identification the outcome reads."""

    def __init__(self, usable=True):
        self.usable = usable
        self.dofs = {}
        self.coefficients = {}

    def kept_reference(self):
        return []


def test_the_outcome_per_validation_log():
    checks = [
        vr("a", {"psi": 95.0, "r": 90.0}, {"psi": 50.0, "r": 40.0}),
        vr("b", {"psi": 60.0, "r": 60.0}, {"psi": 80.0, "r": 70.0}),
    ]
    logs = log_outcomes(checks)
    assert [lo.better for lo in logs] == [True, False]
    assert logs[0].identified == pytest.approx(92.5) and logs[1].prior == pytest.approx(75.0)
    out = decide_outcome(Ident(), checks)
    assert out.status == "partial" and "worse than the prior on b" in out.line()
    assert decide_outcome(Ident(), checks[:1]).status == "ok"
    diverged = [vr("c", {}, {"psi": 80.0}, error="identified model: replay diverged at t = 3 s")]
    out = decide_outcome(Ident(), checks[:1] + diverged)
    assert out.status == "partial" and "diverges on c" in out.line() and out.exit_code == 0
    assert decide_outcome(Ident(usable=False), checks[:1]).status == "nothing usable"


def test_nothing_usable_says_when_the_prior_is_kept_by_the_one_standard_error_rule():
    from auvtui.evaluate.candidates import CandidateScore, CandidateTable

    def table(reason):
        prior = CandidateScore("prior", "prior", {"a": {"psi": 80.0}}, [], 80.0, 0)
        ee = CandidateScore("equation error", "equation-error", {"a": {"psi": 81.0}}, [], 81.0, 20)
        return CandidateTable("validation logs", ["a"], [prior, ee], "prior", reason)

    kept = table("fewest changed coefficients (0) within one standard error (1.20) of the best ...")
    out = decide_outcome(Ident(), [], kept, measured=True)
    assert out.status == "nothing usable" and out.line().endswith(
        "better than the prior by more than one standard error)"
    )
    out = decide_outcome(Ident(), [], table("best mean fit % over 1 held-out records"), measured=True)
    assert out.status == "nothing usable" and out.line().endswith("better than the prior)")
