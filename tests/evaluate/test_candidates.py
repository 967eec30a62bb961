"""Decisions by prediction: candidates flown on held-out records, hybrids searched group by
group, divergence disqualifies, leave-one-out folds fly each record with its own fit."""

from __future__ import annotations

import math

import pytest

from auvtui.data.record import Record
from auvtui.evaluate.candidates import (
    FIT_FLOOR,
    Candidate,
    HeldOut,
    compare,
    score,
    score_of,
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
