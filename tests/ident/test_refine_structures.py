"""The output-error refinement with the model structures: physical parameters freed, depth
and accelerometer channels compared, surge flown, and the inputs between samples."""

import dataclasses

import numpy as np
import pytest

from auvtui.data.record import Record
from auvtui.ident.identify import IdentifyOptions
from auvtui.ident.refine import RefineOptions, refine
from auvtui.ident.refine.solver import refine_options
from auvtui.model.maneuvers import MultiStep, Zigzag
from auvtui.sim.measurement import PRESETS, MeasurementModel, measure
from auvtui.sim.simulate import simulate_many

LOW = {c: s for c, s in PRESETS["low"].items() if s > 0}


@pytest.fixture(scope="module")
def runs_of(U6):
    """True runs of a vehicle: a zigzag and a rudder and stern-plane multi-step, 60 s each."""
    cache = {}

    def make(vehicle):
        key = id(vehicle)
        if key not in cache:
            maneuvers = [
                Zigzag(amplitude_deg=20, switch_deg=20, duration_s=60),
                MultiStep(
                    surfaces=("rudder", "stern_plane"),
                    amplitude_deg=20,
                    levels=2,
                    hold_min_s=1.0,
                    hold_max_s=3.0,
                    seed=5,
                    duration_s=60,
                ),
            ]
            cache[key] = simulate_many([(vehicle, m, U6) for m in maneuvers], dt=0.02)
        return cache[key]

    return make


def _logged(runs, rate_hz=10.0, preset="none", seed=0):
    model = MeasurementModel(preset=preset, rate_hz=rate_hz)
    return [Record.from_sim(measure(r, model, seed=seed + k)) for k, r in enumerate(runs)]


def test_metacentric_height_freed_is_found(nps, runs_of):
    """Data of a vehicle whose h is 10 % above the prior's: freed, h comes back (noise-free,
    the coefficients it couples with refined along)."""
    truth = nps.with_coefficients({"h": 1.1 * nps.h})
    recs = _logged(runs_of(truth))
    free = ("Y_v", "N_r", "K_p", "M_q", "h")
    start = {k: nps.coefficients[k] for k in free[:-1]}
    res = refine(recs, nps, start, free, LOW, RefineOptions(prune=False, reconstruction="servo"))
    assert res.values["h"] == pytest.approx(truth.h, rel=1e-4)
    assert res.values["K_p"] == pytest.approx(nps.coefficients["K_p"], rel=1e-4)
    assert res.cost < 1e-3 * res.cost_start


def test_added_mass_freed_is_found(nps, runs_of):
    truth = nps.with_coefficients({"N_rdot": 1.2 * nps.added_mass["N_rdot"]})
    recs = _logged(runs_of(truth))
    free = ("N_r", "N_dr", "N_rdot")
    start = {k: nps.coefficients[k] for k in free[:-1]}
    res = refine(recs, nps, start, free, LOW, RefineOptions(prune=False, reconstruction="servo"))
    assert res.values["N_rdot"] == pytest.approx(truth.added_mass["N_rdot"], rel=1e-4)


def test_auto_channels_add_depth_and_accelerometers_when_their_noise_is_given(nps, runs_of):
    recs = _logged(runs_of(nps), preset="low")
    opts = refine_options(IdentifyOptions(), recs, LOW, RefineOptions())
    assert opts.channels == RefineOptions().channels + ("z",)  # the accelerometers when listed
    assert opts.reconstruction == "servo"  # the presets leave the deflections clean
    clean = _logged(runs_of(nps))
    assert refine_options(IdentifyOptions(), clean, LOW, RefineOptions()).reconstruction == "servo"
    # a log estimates its noise: no optional channel unless listed
    logs = [dataclasses.replace(r, source="trial.csv") for r in clean]
    opts = refine_options(IdentifyOptions(), logs, None, RefineOptions())
    assert opts.channels == RefineOptions().channels and opts.reconstruction == "linear"
    listed = IdentifyOptions(output_channels=("psi", "r", "z"))
    assert refine_options(listed, logs, None, RefineOptions()).channels == ("psi", "r", "z")


def test_depth_and_accelerations_fitted_at_the_noise_floor(nps, runs_of):
    """Noisy 10 Hz logs with z, v_dot, w_dot compared too: at the truth every channel's
    residual is its noise (the replay's z and accelerations are the simulator's)."""
    recs = _logged(runs_of(nps), preset="low", seed=3)
    listed = IdentifyOptions(output_channels=RefineOptions().channels + ("z", "v_dot", "w_dot"))
    opts = refine_options(listed, recs, LOW, RefineOptions(prune=False))
    free = ("Y_v", "N_r", "M_q", "Z_w")
    start = {k: 1.05 * nps.coefficients[k] for k in free}
    res = refine(recs, nps, start, free, LOW, opts)
    assert 0.85 < res.normalized_cost < 1.15
    for c in ("z", "v_dot", "w_dot"):
        assert res.residual_rms[c] == pytest.approx(LOW[c], rel=0.15), c
    for k in free:
        assert abs(res.values[k] - nps.coefficients[k]) < 4 * res.stderr[k], k


def test_servo_inputs_remove_the_low_rate_bias(nps, runs_of):
    """Noise-free 10 Hz logs: with linear inputs the refined control derivatives are off by
    several stderr of a `low` suite, with the servo's path they are exact."""
    recs = _logged(runs_of(nps))
    free = ("Y_dr", "N_dr", "M_ds", "Z_ds", "N_r", "M_q")
    start = {k: nps.coefficients[k] for k in free}
    errs = {}
    for recon in ("linear", "servo"):
        res = refine(recs, nps, start, free, LOW, RefineOptions(prune=False, reconstruction=recon))
        errs[recon] = {k: abs(res.values[k] / nps.coefficients[k] - 1) for k in free}
    assert max(errs["servo"].values()) < 1e-5
    assert max(errs["linear"].values()) > 100 * max(errs["servo"].values())


def test_surge_flown_and_its_coefficients_refined(nps):
    """6-DOF data (the replay flying u on an rpm step): from a start 10 % off, the surge
    coefficients and u are refined by output error with u compared."""
    from test_structures import _rpm, fly

    surge = {"X_uu": -2e-3, "X_nn": 2.5e-6, "X_wq": -0.2, "X_vr": 0.02, "X_drdr": -0.01, "X_udot": -7.6e-3}
    truth = nps.with_coefficients(surge)
    recs = [
        fly(truth, lambda t: np.full_like(t, 2.6), seconds=120.0, rpm=_rpm, surge=True, k=k, u0=2.6)
        for k in range(2)
    ]
    recs = [r.slice(0, r.n, label=r.label) for r in recs]
    free = ("X_uu", "X_nn", "X_drdr", "N_r")
    start = {k: 1.1 * truth.coefficients[k] for k in free}
    sig = {**LOW, "u": 0.005}
    opts = refine_options(IdentifyOptions(model="6dof"), recs, sig, RefineOptions(prune=False))
    assert opts.surge and "u" in opts.channels
    # how the data were flown; from the start, not the true prior
    opts = dataclasses.replace(opts, reconstruction="linear", start_at_prior=False)
    res = refine(recs, truth, start, free, sig, opts)
    for k in free:
        assert res.values[k] == pytest.approx(truth.coefficients[k], rel=1e-4), k
