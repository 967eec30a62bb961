"""The refinement's own decisions on auvtui's own model: at the noise floor nothing is
re-weighted and the Cramer-Rao intervals stand; the evaluation cap is a warning; the
coefficients the intervals reject hold the values of the candidate the chooser picks; a
Monte Carlo can redraw the residuals in blocks."""

from __future__ import annotations

import numpy as np
import pytest

from auvtui.data.record import Record
from auvtui.evaluate.candidates import Candidate
from auvtui.ident.refine import RefineOptions, refine
from auvtui.ident.refine.solver import block_bootstrap_index
from auvtui.model.maneuvers import MultiStep, Zigzag
from auvtui.sim.measurement import MeasurementModel, measure, noise_streams
from auvtui.sim.simulate import simulate

LATERAL = ("Y_v", "Y_r", "Y_dr", "N_v", "N_r", "N_dr", "Y_vr", "N_rr")


@pytest.fixture(scope="module")
def records(nps, U6):
    runs = [
        simulate(nps, Zigzag(amplitude_deg=20, switch_deg=20, duration_s=50), U6, 0.02),
        simulate(
            nps,
            MultiStep(
                surfaces=("rudder",),
                amplitude_deg=20,
                levels=2,
                hold_min_s=1,
                hold_max_s=3,
                seed=5,
                duration_s=50,
            ),
            U6,
            0.02,
        ),
        simulate(nps, Zigzag(amplitude_deg=10, switch_deg=10, first="port", duration_s=50), U6, 0.02),
    ]
    model = MeasurementModel(preset="low", rate_hz=10.0)
    streams = noise_streams(0, 0, len(runs))
    return [Record.from_sim(measure(r, model, seed=streams[k])) for k, r in enumerate(runs)], model


def test_at_the_noise_floor_nothing_is_reweighted_and_the_tests_pass(nps, records):
    recs, model = records
    start = {k: nps.coefficients[k] * 1.1 for k in LATERAL}
    res = refine(recs, nps, start, LATERAL, {c: s for c, s in model.sigmas.items() if s > 0})
    assert res.sigma_raised == () and res.sigmas == res.noise_sigmas
    ad = res.adequacy
    assert ad.verdict == "adequate" and not ad.failed and ad.intervals == "Cramer-Rao"
    assert abs(ad.normalized_cost - 1.0) < 0.1
    assert set(res.interval_source.values()) == {"Cramer-Rao"}
    assert len(ad.consistency) == 3 and res.folds and set(res.folds) == {r.label for r in recs}
    assert res.costs["first fit"] <= res.costs["equation-error start"]
    assert res.warnings == []


def test_stopping_at_the_evaluation_cap_is_a_warning(nps, records):
    recs, model = records
    start = {k: nps.coefficients[k] * 1.3 for k in LATERAL}
    res = refine(recs, nps, start, LATERAL, None, RefineOptions(max_nfev=2))
    assert any("stopped at its cap of 2 evaluations" in w for w in res.warnings)


def test_rejected_coefficients_hold_the_chosen_candidates_values(nps, records):
    # Y_wp (w p) is hardly excited by horizontal runs: its interval rejects it. With a chooser
    # that picks "the candidate" it holds that candidate's value in the refit, not the prior's
    recs, model = records
    sig = {c: s for c, s in model.sigmas.items() if s > 0}
    free = (*LATERAL, "Y_wp")
    start = {k: nps.coefficients[k] * 1.1 for k in free}
    seen = []

    def chooser(extra):
        seen.extend(c.name for c in extra)
        return Candidate("the candidate", "equation-error", {"Y_wp": 0.0123})

    res = refine(recs, nps, start, free, sig, chooser=chooser)
    assert "Y_wp" in res.pruned
    assert seen == ["output error (first fit)"] and res.held_from == "the candidate"
    assert res.pruned_values["Y_wp"] == 0.0123
    for k in res.pruned:
        if k != "Y_wp":
            assert res.pruned_values[k] == nps.coefficients[k]
    without = refine(recs, nps, start, free, sig)
    assert without.held_from == "prior"
    assert all(without.pruned_values[k] == nps.coefficients[k] for k in without.pruned)


def test_a_block_bootstrap_keeps_blocks_whole():
    rng = np.random.default_rng(0)
    idx = block_bootstrap_index(103, 10, rng)
    assert len(idx) == 103 and idx.min() >= 0 and idx.max() < 103
    # inside each block of 10 the indices run on by one (modulo the record length)
    steps = np.diff(idx.reshape(-1)[:100].reshape(10, 10), axis=1) % 103
    assert np.all(steps == 1)
