"""The paper case at the low preset with the shipped defaults: the noise issue's figure on one
seed where the first refit stops short (its window starts were corrected at a poor
equation-error estimate), checked against a refit started at the true coefficients."""

import pytest

from auvtui.ident.identify import condition
from auvtui.ident.refine import RefineOptions, refine
from auvtui.ident.refine.solver import refine_options
from auvtui.pipeline import run_session
from auvtui.sessions.files import load_session
from auvtui.sim.measurement import MeasurementModel


@pytest.mark.slow
def test_paper_case_at_low_flags_only_coefficients_within_5_percent():
    s = load_session("paper-experiment")
    s = s.replace(measurement=MeasurementModel(preset="low"), seed=200, noise={})
    res = run_session(s)
    ref = res.identification.refinement
    assert ref is not None  # refine: auto refines noisy training data
    flagged = [c for c in res.identification.coefficients.values() if c.identifiable]
    assert len(flagged) >= 10
    for c in flagged:
        assert c.reference != 0.0, c.name
        assert c.error_pct <= 5.0, (c.name, c.error_pct)
    # the fit reaches the minimum a start at the truth reaches (to one unit of cost)
    records, _ = condition(res.records, s.identification)
    sigmas = {c: v for c, v in s.measurement.sigmas.items() if v > 0}
    truth = {k: res.vehicle.coefficients[k] for k in ref.free}
    # with the pipeline's own settings (its channels: depth too, the presets give its noise)
    options = refine_options(s.identification, records, sigmas, RefineOptions())
    best = refine(records, res.vehicle, truth, ref.free, sigmas, options)
    assert ref.cost <= best.cost + 1.0
    assert not any(v.error for v in res.validation)  # the identified model does not diverge
