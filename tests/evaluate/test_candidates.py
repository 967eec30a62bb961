"""Decisions by prediction: candidates flown on held-out records, hybrids searched group by
group, divergence disqualifies, leave-one-out folds fly each record with its own fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvtui.data.record import Record
from auvtui.evaluate.candidates import (
    FIT_FLOOR,
    Candidate,
    CandidateScore,
    HeldOut,
    below_prior,
    choose,
    compare,
    guarded,
    score,
    score_of,
    score_se,
    table_text,
)
from auvtui.model.maneuvers import VerticalZigzag, Zigzag
from auvtui.sim.simulate import simulate_many


@pytest.fixture(scope="module")
def held(nps, U6):
    """Noise-free runs of the true vehicle (npsauv2): a zigzag and a vertical zigzag."""
    runs = simulate_many(
        [
            (nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=40), U6),
            (nps, VerticalZigzag(amplitude_deg=15, switch_deg=10, duration_s=40), U6),
        ],
        dt=0.05,
    )
    return [Record.from_sim(r) for r in runs]


def lateral_off(nps):
    return {k: 1.3 * nps.coefficients[k] for k in ("N_r", "N_v", "Y_v", "N_dr")}


def vertical_off(nps):
    return {k: 1.3 * nps.coefficients[k] for k in ("M_q", "M_w", "Z_w", "M_ds")}


def test_the_hybrid_of_the_right_groups_wins(nps, held):
    # "prior": the truth with its lateral coefficients 30 % off; "fit": the truth with its
    # vertical ones off. Neither is right; lateral from the fit and vertical from the prior is
    # the truth itself, and the group-wise search must find it.
    prior = nps.with_coefficients(lateral_off(nps))
    cands = [
        Candidate("prior", "prior", {}),
        Candidate(
            "fit",
            "equation-error",
            {**{k: nps.coefficients[k] for k in lateral_off(nps)}, **vertical_off(nps)},
        ),
    ]
    table = compare(prior, cands, HeldOut("validation logs", held))
    win = table.score_of(table.chosen)
    parts = table.chosen_candidate.parts
    assert (
        table.chosen.startswith("hybrid") and parts["sway-yaw"] == "fit" and parts["heave-pitch"] == "prior"
    )
    assert win.score > 99.9
    assert win.score > table.score_of("prior").score and win.score > table.score_of("fit").score
    # the table holds fit % per record and channel, and renders in a few lines
    assert set(win.fits) == {r.label for r in held} and {"psi", "r", "theta", "w"} <= set(
        win.fits[held[1].label]
    )
    text = table_text(table)
    assert text.splitlines()[0].startswith("Candidate models on 2 held-out records") and "* hybrid" in text


def test_a_candidate_that_diverges_is_not_chosen(nps, held):
    # roll damping of the wrong sign: the replay diverges on the zigzag; its other record is
    # flown perfectly, yet it must lose to a model that flies everything
    cands = [
        Candidate("diverges", "equation-error", {"K_p": 0.05, "K_pp": 0.5}),
        Candidate("off", "equation-error", vertical_off(nps)),
    ]
    table = compare(nps, cands, HeldOut("validation logs", held), hybrids=False)
    bad = table.score_of("diverges")
    assert bad.diverged and all(v == FIT_FLOOR for v in bad.fits[bad.diverged[0]].values())
    assert table.chosen == "off"


def test_a_candidate_whose_mass_matrix_is_impossible_scores_as_diverged(nps, held):
    # a hybrid can combine the added-mass estimates of two candidates into a mass matrix that
    # is not positive definite: it is flown nowhere, not an error of the whole comparison
    cands = [
        Candidate("impossible", "hybrid", {"K_vdot": 0.5, "Y_pdot": 0.5}),
        Candidate("off", "equation-error", vertical_off(nps)),
    ]
    table = compare(nps, cands, HeldOut("validation logs", held), hybrids=False)
    bad = table.score_of("impossible")
    assert bad.diverged == [r.label for r in held] and table.chosen == "off"


def test_scores_clip_each_fit():
    # one channel at -5000 % counts as -100 %: (100 + 90 - 100) / 3 = 30
    assert score_of({"a": {"psi": 100.0, "r": 90.0, "theta": -5000.0}}) == pytest.approx(30.0)
    assert math.isnan(score_of({}))


def test_leave_one_out_flies_each_record_with_its_fold(nps, held):
    # the candidate's own values are wrong; its fold for the zigzag is the truth: flown by
    # fold, the zigzag is perfect and the vertical zigzag is not
    wrong = {**lateral_off(nps), **vertical_off(nps)}
    truth = {k: nps.coefficients[k] for k in wrong}
    cand = Candidate("c", "equation-error", wrong, folds={held[0].label: truth})
    by_fold = score(nps, cand, HeldOut("leave one maneuver out", held, by_fold=True))
    plain = score(nps, cand, HeldOut("validation logs", held))
    assert by_fold.fits[held[0].label]["psi"] > 99.9 > 95.0 > plain.fits[held[0].label]["psi"]
    assert by_fold.fits[held[1].label] == plain.fits[held[1].label]


def _six_dof_log(nps):
    """A log of a 6-DOF vehicle (the replay flying u) on an rpm step with rudder steps: its
    surge model, and the record with the flown u as the logged one."""
    import dataclasses

    from auvtui.data.record import RECORD_STATES
    from auvtui.sim.replay import replay

    surge = {"X_uu": -2e-3, "X_nn": 2.5e-6, "X_wq": -0.2, "X_vr": 0.02, "X_drdr": -0.01, "X_udot": -7.6e-3}
    truth = nps.with_coefficients(surge)
    dt, n = 0.05, 1601
    t = np.arange(n) * dt
    defl = np.zeros((n, 3))
    defl[:, 0] = np.where((t // 10) % 2 == 1, 0.15, -0.15)
    rec = Record(
        label="rpm step",
        t=t,
        dt=dt,
        u=np.full(n, 2.6),
        states=np.zeros((n, len(RECORD_STATES))),
        deflections=defl,
        L=nps.L,
        vehicle=nps.name,
        rpm=np.where(t < 30, 1200.0, 700.0),
    )
    x0 = np.zeros(12)
    x0[11] = 2.6
    flown = replay(truth, rec, x0, surge=True)
    return truth, surge, dataclasses.replace(flown, label="rpm step", source="simulated", meta={})


def test_six_dof_candidates_fly_u_and_take_the_surge_equation_as_a_group(nps):
    # the prior has the true lateral model but no thrust (X_nn 0): flying u it would stop, so
    # it keeps the logged u. A candidate with the true surge equation and 30 % off lateral
    # coefficients; the hybrid of the prior's lateral groups and the candidate's surge is the
    # truth, found only when the surge equation is a group and the candidates fly u.
    truth, surge, log = _six_dof_log(nps)
    assert np.ptp(log.u) > 0.5  # the speed really changes
    prior = truth.with_coefficients({"X_nn": 0.0})
    fit = Candidate("fit", "equation-error", {**surge, **lateral_off(nps)})
    stopped = Candidate("no thrust", "equation-error", dict(lateral_off(nps)))
    held6 = HeldOut("validation logs", [log], surge=True)
    assert "surge" in held6.groups and "surge" not in HeldOut("validation logs", [log]).groups
    # flown u: a candidate without thrust slows down and turns slower than measured
    no_thrust = score(prior, stopped, held6).score
    assert no_thrust < score(prior, stopped, HeldOut("validation logs", [log])).score - 1.0
    table = compare(prior, [Candidate("prior", "prior", {}), fit, stopped], held6)
    assert table.chosen_candidate.parts.get("surge") == "fit", table.chosen
    assert table.score_of(table.chosen).fits["rpm step"]["r"] > 99.9


def _scored(
    name: str, changed: int, per_record: list[float], diverged: tuple[str, ...] = ()
) -> CandidateScore:
    fits = {f"log {k}": {"psi": v, "r": v} for k, v in enumerate(per_record)}
    return CandidateScore(name, "terms", fits, list(diverged), score_of(fits), changed)


def test_a_richer_candidate_must_beat_a_simpler_one_by_more_than_the_spread_of_its_score():
    simple = _scored("simple", 8, [80.0, 90.0, 70.0, 60.0])
    # better on one record by 8 points, worse on three by 1: the mean is 1.25 higher, but the
    # paired differences (8, -1, -1, -1) have sd 4.5 (by hand), a standard error of 2.25
    lucky = _scored("lucky", 12, [88.0, 89.0, 69.0, 59.0])
    assert lucky.score - simple.score == pytest.approx(1.25)
    assert score_se(lucky, simple) == pytest.approx(2.25)
    win, top = choose([lucky, simple])
    assert top is lucky and win is simple
    # better on every record (by 1 and 1.5): the same 1.25 in the mean, a standard error of
    # 0.1443 (sd 0.2887 / 2): the richer one is chosen
    steady = _scored("steady", 12, [81.0, 91.5, 71.0, 61.5])
    assert score_se(steady, simple) == pytest.approx(0.5 / math.sqrt(3) / 2)
    assert choose([steady, simple]) == (steady, steady)
    # among equals in the coefficients they change, the higher score
    twin = _scored("twin", 8, [80.5, 90.0, 70.0, 60.0])
    assert choose([lucky, simple, twin])[0] is twin
    # one record: no spread to estimate, the best score wins
    assert choose([_scored("a", 12, [88.0]), _scored("b", 8, [80.0])])[0].name == "a"
    # a candidate that diverged is never preferred for being simple
    assert choose([steady, _scored("div", 0, [81.0, 91.5, 71.0, 61.0], ("log 0",))])[0] is steady
    # nor is the prior: within the spread of the best it is kept only when it is the best
    prior = CandidateScore("prior", "prior", simple.fits, [], simple.score, 0)
    assert choose([lucky, prior]) == (lucky, lucky)
    assert choose([prior, _scored("worse", 12, [79.0, 90.0, 70.0, 60.0])])[0] is prior
    # a hybrid keeping the prior's values in some groups is a simpler model like any other
    keeps = _scored("hybrid YN prior", 4, [80.0, 90.0, 70.0, 60.0])
    assert choose([lucky, keeps, prior])[0] is keeps


def _typed_fits(monkeypatch, table: dict[str, dict[str, dict[str, float]]]) -> None:
    """Make every candidate fly to the fit % typed in ``table`` (name -> record -> channel)."""
    import auvtui.evaluate.candidates as mod

    monkeypatch.setattr(mod, "fits_many", lambda prior, cands, heldout: [(table[c.name], []) for c in cands])


def test_the_chosen_model_keeps_to_the_prior_in_the_guarded_channels(monkeypatch, nps):
    # typed by hand: "wide" has the best mean (about 91.7) but falls 2 points below the prior's
    # r on record b; "keeps" (mean 81.6) is 0.5 below on psi of a, within the 1-point margin,
    # and 30 below on v of b, which is not guarded; the prior scores 75.
    table = {
        "prior": {"a": {"psi": 90.0, "r": 80.0, "v": 70.0}, "b": {"psi": 60.0, "r": 90.0, "v": 60.0}},
        "wide": {"a": {"psi": 99.0, "r": 99.0, "v": 99.0}, "b": {"psi": 95.0, "r": 88.0, "v": 70.0}},
        "keeps": {"a": {"psi": 89.5, "r": 95.0, "v": 95.0}, "b": {"psi": 90.0, "r": 90.0, "v": 30.0}},
    }
    _typed_fits(monkeypatch, table)
    cands = [Candidate(n, "prior" if n == "prior" else "equation-error", {}) for n in table]
    held = HeldOut("validation logs", [])
    result = compare(nps, cands, held, hybrids=False)
    s = {n: result.score_of(n) for n in table}
    assert s["wide"].score == pytest.approx((99 * 3 + 95 + 88 + 70) / 6)
    assert below_prior(s["wide"], s["prior"]) == pytest.approx(2.0)
    assert below_prior(s["keeps"], s["prior"]) == pytest.approx(0.5)
    assert [x.name for x in guarded(result.scores)] == ["prior", "keeps"]
    assert result.chosen == "keeps"
    assert (
        "fell more than 1 point below the prior in psi/r/theta" in result.reason
        and "wide, by 2.0" in result.reason
    )
    # without the prior among the candidates (simulated training data) the best mean wins
    del table["prior"]
    result = compare(nps, cands[1:], held, hybrids=False)
    assert result.chosen == "wide" and "below the prior" not in result.reason


def test_below_prior_counts_a_missing_or_floored_channel_at_the_floor():
    from auvtui.evaluate.candidates import CandidateScore

    prior = CandidateScore("prior", "prior", {"a": {"psi": 50.0, "theta": -400.0}}, [], 0.0, 0)
    # theta: both clipped at -100, no drop; psi missing: counts at -100, a drop of 150
    cand = CandidateScore("c", "terms", {"a": {"theta": -100.0}}, [], 0.0, 0)
    assert below_prior(cand, prior) == pytest.approx(150.0)
    assert below_prior(prior, prior) == 0.0


def test_hybrid_takes_the_strip_extent_with_sway_and_yaw(nps):
    """The strip cross-flow extent the equation error estimated travels with the sway-yaw
    group (whose equations estimate it), not with heave-pitch, and the hybrid's vehicle has it."""
    from auvtui.evaluate.candidates import hybrid

    strip = Candidate(
        "strip", "terms", {"N_cf": -0.05, "Y_cf": -0.08, "M_cf": -0.03, "cross_flow_extent": 1.3}
    )
    other = Candidate("other", "terms", {"N_r": -0.01, "M_q": -0.02})
    mixed = hybrid({"sway-yaw": strip, "roll": other, "heave-pitch": other}, nps)
    assert mixed.values == {"N_cf": -0.05, "Y_cf": -0.08, "cross_flow_extent": 1.3, "M_q": -0.02}
    assert mixed.vehicle(nps).cross_flow_extent == 1.3
    flipped = hybrid({"sway-yaw": other, "roll": other, "heave-pitch": strip}, nps)
    assert "cross_flow_extent" not in flipped.values and flipped.vehicle(nps).cross_flow_extent == 1.0
