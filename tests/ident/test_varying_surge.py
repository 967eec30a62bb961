"""Identification from records whose surge varies, constant force terms, partial fits.

The varying-surge data are made here by a small RK4 loop over the model's own
right-hand side with u(t) and the deflections as inputs (the session simulator
holds u constant), and the accelerations are that right-hand side at the samples:
noise-free "measured" accelerations, so the coefficients must come back exactly.
"""

import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from auvtui.ident.identify import IdentifyOptions, identify, prime_data, regressor_matrix, targets
from auvtui.model.dynamics import DOFS, TERMS_BY_DOF, state_rates
from auvtui.model.maneuvers import StraightRun, Zigzag
from auvtui.model.vehicle import kernel_params
from auvtui.sim.simulate import simulate


@dataclass
class Rec:
    """The few fields identification reads (what a Record provides)."""

    label: str
    t: np.ndarray
    dt: float
    L: float
    cols: dict
    accelerations: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name):
        return self.t if name == "t" else self.cols[name]


def fly(vehicle, u_of_t, d_of_t, duration=120.0, dt=0.02, label="varying surge"):
    """RK4 with u(t) and the deflections (dr, ds, db)(t) as inputs."""
    p = kernel_params(vehicle, 1.0)
    phys = p.phys.copy()
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    X = np.zeros((n, 14))
    A = np.zeros((n, 5))

    def f(x, tk):
        y = x.copy()
        y[11:14] = d_of_t(tk)
        phys[0] = u_of_t(tk)
        return np.array(state_rates(y, y[11:14], p.C, p.minv, phys, p.servo), dtype=float)

    x = np.zeros(14)
    x[11:14] = d_of_t(0.0)
    for k in range(n):
        X[k] = x
        X[k, 11:14] = d_of_t(t[k])
        A[k] = f(x, t[k])[:5]
        if k + 1 < n:
            k1 = f(x, t[k])
            k2 = f(x + 0.5 * dt * k1, t[k] + 0.5 * dt)
            k3 = f(x + 0.5 * dt * k2, t[k] + 0.5 * dt)
            k4 = f(x + dt * k3, t[k] + dt)
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    names = ("v", "w", "p", "q", "r", "x", "y", "z", "phi", "theta", "psi", "dr", "ds", "db")
    cols = {nm: X[:, i] for i, nm in enumerate(names)}
    cols["u"] = np.array([u_of_t(tk) for tk in t])
    return Rec(label, t, dt, vehicle.L, cols, A)


def _inputs(tk):
    return np.array(
        [
            0.3 * math.sin(0.25 * tk) + 0.12 * math.sin(0.61 * tk),
            0.12 * math.sin(0.33 * tk) + 0.05 * math.sin(0.9 * tk),
            0.0,
        ]
    )


@pytest.fixture(scope="module")
def surging(nps):
    # surge between 2.2 and 3.9 m/s: +-28 % around 3.05 m/s
    return fly(nps, lambda tk: 3.05 * (1.0 + 0.28 * math.sin(2 * math.pi * tk / 45.0)), _inputs)


@pytest.mark.slow
def test_equation_7_balances_per_sample_with_varying_surge(nps, surging):
    data = prime_data([surging], "measured")
    np.testing.assert_allclose(data.U, surging["u"], rtol=0, atol=0)
    T = targets(data, nps)
    for dof, terms in ((d, TERMS_BY_DOF[d]) for d in DOFS):
        names = [t.name for t in terms]
        c = np.array([nps.coefficients[n] for n in names])
        resid = T[dof] - regressor_matrix(data, names) @ c
        assert np.abs(resid).max() < 1e-12 * np.abs(T[dof]).max(), dof
    # one constant speed (the mean) instead of each sample's own: Eq. (7) no longer balances
    data.U = np.full_like(data.U, surging["u"].mean())
    wrong = prime_data([surging], "measured")
    wrong.v, wrong.r = surging["v"] / data.U, surging["r"] * nps.L / data.U
    Tw = targets(wrong, nps)
    names = [t.name for t in TERMS_BY_DOF["N"]]
    c = np.array([nps.coefficients[n] for n in names])
    assert np.abs(Tw["N"] - regressor_matrix(wrong, names) @ c).max() > 1e-3 * np.abs(Tw["N"]).max()


def test_varying_surge_recovers_every_coefficient(nps, surging):
    res = identify([surging], nps, IdentifyOptions(derivatives="measured", solver="ols"))
    checked = 0
    for c in res.coefficients.values():
        if c.excited and c.reference:
            assert c.error_pct < 1e-4, (c.name, c.error_pct)
            checked += 1
    assert checked >= 20
    # finite differences of the logged states: close, not exact
    cen = identify([surging], nps, IdentifyOptions(derivatives="central", solver="ols"))
    for name in ("Y_v", "Y_r", "N_v", "N_r", "N_dr", "Z_w", "M_q", "M_ds"):
        assert cen.coefficients[name].error_pct < 0.5, name


@pytest.mark.slow
def test_surge_variation_is_warned_above_ten_percent(nps, surging, U6):
    res = identify([surging], nps, IdentifyOptions(derivatives="measured", solver="ols"))
    text = [w for w in res.warnings if "surge varies" in w]
    u = surging["u"]
    spread = 100 * (u.max() - u.min()) / u.mean()  # (3.90 - 2.20) / 3.13 over the 120 s
    assert len(text) == 1 and f"{spread:.0f} %" in text[0] and surging.label in text[0]
    assert 50 < spread < 60
    steady = fly(nps, lambda tk: 3.0 * (1.0 + 0.04 * math.sin(tk / 7.0)), _inputs, duration=40)
    res = identify([steady], nps, IdentifyOptions(derivatives="measured", solver="ols", dofs=("N",)))
    assert not [w for w in res.warnings if "surge varies" in w]
    sim = simulate(nps, Zigzag(amplitude_deg=20, duration_s=40), U6, 0.05)
    assert identify([sim], nps, IdentifyOptions(solver="ols")).warnings == []


def test_samples_at_low_surge_are_left_out_and_counted(nps):
    # the first 10 s creep at 0.5 m/s, then 3 m/s: prime scaling by a tiny U would swamp the fit
    rec = fly(nps, lambda tk: 0.5 if tk < 10.0 else 3.0, _inputs, duration=60)
    res = identify([rec], nps, IdentifyOptions(derivatives="measured", solver="ols"))
    assert any("500 of 3001 samples" in w for w in res.warnings), res.warnings
    assert res.n_samples == 2501


def test_constant_roll_moment_gives_the_hand_computed_heel(nps, U6):
    # K_0 u^2 against the restoring moment: sin(phi) = K_0' 0.5 rho L^3 u^2 / (m g h)
    k0 = 2e-4
    heeled = nps.with_coefficients({"K_0": k0})
    run = simulate(heeled, StraightRun(duration_s=150), U6, 0.05)
    expect = math.asin(k0 * 0.5 * nps.rho * nps.L**3 * U6**2 / (nps.mass_kg * nps.g * nps.h))
    assert abs(expect) > math.radians(0.5)
    assert run["phi"][-1] == pytest.approx(expect, rel=1e-4)
    assert abs(run["psi"][-1]) < 1e-6 and abs(run["v"][-1]) < 1e-6  # heel alone, no turn


def test_constant_terms_are_identified_when_asked(nps, U6):
    truth = nps.with_coefficients({"Y_0": 3e-5, "K_0": 2e-4, "N_0": -1.5e-5})
    runs = [
        simulate(truth, Zigzag(amplitude_deg=20, duration_s=60), U6, 0.02),
        simulate(truth, Zigzag(amplitude_deg=10, first="port", duration_s=60), U6, 0.02),
    ]
    opts = dict(derivatives="measured", solver="ols", dofs=("Y", "K", "N"))
    res = identify(runs, nps, IdentifyOptions(constant_terms=True, **opts), reference=truth)
    for name in ("Y_0", "K_0", "N_0", "Y_v", "N_r", "K_p"):
        assert res.coefficients[name].error_pct < 1e-4, name
    # the default leaves them out (0 reproduces the paper's model) and the fit suffers
    plain = identify(runs, nps, IdentifyOptions(**opts), reference=truth)
    assert "K_0" not in plain.coefficients
    assert plain.dofs["K"].diagnostics.r2 < res.dofs["K"].diagnostics.r2 - 1e-3
    # listed by name in terms: identified too
    named = identify(
        runs,
        nps,
        IdentifyOptions(
            terms=("K_p", "K_r", "K_v", "K_0"), dofs=("K",), derivatives="measured", solver="ols"
        ),
        reference=truth,
    )
    assert named.coefficients["K_0"].error_pct < 1e-3


def test_constant_terms_in_the_identified_model_file(nps):
    doc = nps.with_coefficients({"K_0": 1e-4}).to_dict()
    assert doc["coefficients"]["K_0"] == 1e-4 and "Y_0" not in doc["coefficients"]
    assert "K_0" not in nps.to_dict()["coefficients"]


def test_partial_identification_warns_when_the_prior_disagrees(nps, U6):
    # data from a vehicle whose roll differs from the prior's; only sway and yaw identified
    foreign = nps.with_coefficients({"K_p": 3 * nps.coefficients["K_p"], "K_v": -0.02, "K_r": 0.01})
    runs = [simulate(foreign, Zigzag(amplitude_deg=20, duration_s=60), U6, 0.02)]
    opts = IdentifyOptions(derivatives="central", solver="ols", dofs=("Y", "N"))
    warned = identify(runs, nps, opts).warnings
    roll = [w for w in warned if w.startswith("equation K (roll)")]
    assert len(roll) == 1 and "npsauv2" in roll[0] and "identification.dofs" in roll[0]
    assert not [w for w in warned if w.startswith("equation Z")]
    # the same partial fit on data of the prior's own vehicle: nothing to warn about
    own = [simulate(nps, Zigzag(amplitude_deg=20, duration_s=60), U6, 0.02)]
    assert identify(own, nps, opts).warnings == []


def test_session_constant_terms_switch():
    from auvtui.errors import InputError
    from auvtui.sessions.session import IdentificationSettings

    assert "K_0" not in IdentificationSettings().selected_terms
    on = IdentificationSettings.from_dict({"constant_terms": True, "dofs": ["Y", "K"]})
    assert [n for n in on.selected_terms if n.endswith("_0")] == ["Y_0", "K_0"]
    assert IdentificationSettings.from_dict({"terms": ["N_r", "N_0"], "dofs": ["N"]}).selected_terms == (
        "N_r",
        "N_0",
    )
    with pytest.raises(InputError, match="constant_terms.*true or false"):
        IdentificationSettings.from_dict({"constant_terms": "yes"})


def test_restoring_terms_of_eq_7_use_each_samples_own_surge(nps):
    # two samples at rest, rolled 10 deg and pitched 5 deg, one at 1 m/s and one at 2 m/s:
    # the known restoring terms moved to the left of Eq. (7) are m' g h / U^2 cos(theta)
    # sin(phi) (roll) and m' g h / U^2 sin(theta) (pitch), a quarter at twice the speed
    from auvtui.ident.equation import PrimeData

    z = np.zeros(2)
    phi, theta = math.radians(10.0), math.radians(5.0)
    data = PrimeData(
        v=z, w=z, p=z, q=z, r=z, phi=np.full(2, phi), theta=np.full(2, theta),
        dr=z, ds=z, db=z, acc=np.zeros((2, 5)), U=np.array([1.0, 2.0]),
    )  # fmt: skip
    y = targets(data, nps)
    mgh = nps.m * nps.g * nps.h / np.array([1.0, 4.0])
    np.testing.assert_allclose(y["K"], mgh * math.cos(theta) * math.sin(phi), rtol=1e-12)
    np.testing.assert_allclose(y["M"], mgh * math.sin(theta), rtol=1e-12)
    np.testing.assert_allclose(y["Y"], 0.0, atol=1e-15)
