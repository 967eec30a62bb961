"""Tests of auvtui.sim.measurement: the sensor model, its presets and the session's measurement block."""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

from auvtui.errors import InputError
from auvtui.model.maneuvers import Zigzag
from auvtui.sessions.files import load_session
from auvtui.sessions.session import Session, session_from_dict
from auvtui.sim.measurement import (
    CHANNELS,
    PRESETS,
    STREAM_TRAINING,
    MeasurementModel,
    channel_values_text,
    measure,
    noise_streams,
    parse_channel_values,
    parse_latency,
)
from auvtui.sim.simulate import simulate

DEG = math.pi / 180.0


def test_presets_are_the_issue_levels():
    # typed from the issue's table (1 sigma, SI)
    low = PRESETS["low"]
    for c in ("p", "q", "r"):
        assert low[c] == pytest.approx(0.02 * DEG, rel=1e-3) and low[c] == 3.49e-4
    for c in ("phi", "theta"):
        assert low[c] == 8.73e-4
    assert low["psi"] == 1.745e-3
    for c in ("v", "w"):
        assert low[c] == 0.005
    for c in ("v_dot", "w_dot"):
        assert low[c] == 0.005
    assert low["z"] == 0.002 and PRESETS["medium"]["z"] == pytest.approx(0.01)  # a depth cell
    # exactly the table: every other channel is noise-free under a preset
    table = {"p", "q", "r", "phi", "theta", "psi", "v", "w", "v_dot", "w_dot", "z"}
    for c in CHANNELS:
        assert PRESETS["medium"][c] == pytest.approx(5 * low[c])
        assert PRESETS["high"][c] == pytest.approx(20 * low[c])
        assert PRESETS["none"][c] == 0.0
        assert (low[c] > 0) == (c in table), c


def flat(n=20001, value=0.3):
    t = np.arange(n) * 0.02
    return t, {"r": np.full(n, value), "p": np.sin(t), "v": np.zeros(n)}


def test_white_noise_bias_and_override():
    t, ch = flat()
    m = MeasurementModel(preset="medium", noise={"v": 0.02}, bias={"r": 0.01})
    _, y = m.apply(t, ch, 0.02, seed=3)
    assert np.std(y["r"] - 0.3) == pytest.approx(5 * 3.49e-4, rel=0.03)
    assert np.mean(y["r"]) == pytest.approx(0.31, abs=3 * 5 * 3.49e-4 / math.sqrt(len(t)))
    assert np.std(y["v"]) == pytest.approx(0.02, rel=0.03)  # the override, not the preset


def test_drift_is_a_random_walk():
    # increments of std drift sqrt(T): after 100 s the spread over seeds is drift * 10
    t = np.arange(5001) * 0.02
    ends = []
    for seed in range(300):
        _, y = MeasurementModel(drift={"r": 1e-3}).apply(t, {"r": np.zeros_like(t)}, 0.02, seed=seed)
        assert y["r"][0] == 0.0
        ends.append(y["r"][-1])
    assert np.std(ends) == pytest.approx(1e-3 * 10.0, rel=0.15)


def test_rate_latency_and_quantization():
    t = np.arange(1001) * 0.02  # 20 s at 50 Hz
    x = 0.01 * t**2
    m = MeasurementModel(rate_hz=10)
    tl, y = m.apply(t, {"q": x}, 0.02)
    assert len(tl) == 201 and np.allclose(np.diff(tl), 0.1)
    np.testing.assert_array_equal(y["q"], x[::5])  # noise-free: the truth at the log instants
    # 0.04 s = two simulation steps late; 0.01 s = half a step: linear interpolation
    _, y = MeasurementModel(rate_hz=10, latency_s=0.04).apply(t, {"q": x}, 0.02)
    np.testing.assert_allclose(y["q"][1:], 0.01 * (tl[1:] - 0.04) ** 2, rtol=1e-14)
    assert y["q"][0] == x[0]
    _, y = MeasurementModel(latency_s={"q": 0.01}).apply(t, {"q": x}, 0.02)
    # the chord between the two neighbouring samples, by hand
    assert y["q"][10] == pytest.approx(0.5 * (x[9] + x[10]), abs=1e-15)
    _, y = MeasurementModel(quantization={"q": 0.05}).apply(t, {"q": x}, 0.02)
    steps = y["q"] / 0.05
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert np.max(np.abs(y["q"] - x)) <= 0.025 + 1e-12
    # 5 Hz works; faster than the simulation does not
    tl, _ = MeasurementModel(rate_hz=5).apply(t, {"q": x}, 0.02)
    assert np.allclose(np.diff(tl), 0.2)
    with pytest.raises(InputError, match="faster than the simulation"):
        MeasurementModel(rate_hz=100).apply(t, {"q": x}, 0.02)


def test_outliers_count_and_size():
    t = np.arange(10001) * 0.02
    x = np.sin(0.3 * t)
    m = MeasurementModel(outliers={"fraction": 0.01, "size": 10})
    _, y = m.apply(t, {"q": x, "v": x}, 0.02, seed=1)
    jump = np.abs(y["q"] - x)
    hit = jump > 1e-12
    assert hit.sum() == 100  # round(0.01 * 10001)
    np.testing.assert_allclose(jump[hit], 10 * np.std(x))
    assert 20 < (y["q"] - x)[hit].clip(0).astype(bool).sum() < 80  # both signs
    np.testing.assert_array_equal(y["v"], x)  # v is not an outlier channel by default


def test_measure_is_reproducible_and_leaves_the_truth_alone(nps, U6):
    r = simulate(nps, Zigzag(duration_s=20), U6, 0.02)
    before = r.states.copy()
    m = MeasurementModel(
        preset="low", rate_hz=10, outliers={"fraction": 0.02}, noise={"u": 0.005, "dr": 1.745e-3}
    )
    a, b, c = measure(r, m, seed=4), measure(r, m, seed=4), measure(r, m, seed=5)
    np.testing.assert_array_equal(r.states, before)
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a["u"], b["u"])
    assert not np.array_equal(a.states, c.states)
    assert a.dt == pytest.approx(0.1) and len(a.t) == 201 and r.dt == 0.02 and len(r.t) == 1001
    # u and the deflections carry the noise given for them explicitly
    assert np.std(a["ds"] - r["ds"][::5]) == 0.0  # no preset noise on the inputs
    assert np.std(a["dr"] - r["dr"][::5]) == pytest.approx(1.745e-3, rel=0.25)
    assert np.std(a["u"] - U6) == pytest.approx(0.005, rel=0.25)
    assert np.all(r["u"] == U6)


SESSION = """
version: 1
vehicle: npsauv2
speed_kn: 6.0
dt: 0.02
training:
  - {type: zigzag, amplitude_deg: 20, switch_deg: 20, duration_s: 60}
validation: []
measurement:
  preset: medium
  rate_hz: 10
  noise: {r: 1.0e-3}
  bias: {q: 1.0e-4}
  drift: {psi: 1.0e-5}
  outliers: {fraction: 0.01, size: 10}
  latency_s: 0.02
  quantization: {psi: 1.0e-4}
"""


def test_session_measurement_block_round_trips(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(textwrap.dedent(SESSION).lstrip("\n"))
    s = load_session(path)
    m = s.measurement
    assert m.preset == "medium" and m.rate_hz == 10 and s.log_dt == pytest.approx(0.1)
    assert m.sigma("r") == 1e-3 and m.sigma("q") == pytest.approx(5 * 3.49e-4)
    assert m.outliers.channels == ("p", "q", "r") and m.latency("v") == 0.02
    assert session_from_dict(s.to_dict()) == s


def test_channel_value_pairs_as_typed_in_the_session_form():
    # the syntax only; channel names and limits are the model's (the session file's) checks
    read = lambda text: parse_channel_values(text, "measurement.bias")  # noqa: E731
    assert read("") == {} and read("  ") == {} and read("r 0.001,") == {"r": 0.001}
    assert read("r 0.001, psi -0.01") == {"r": 0.001, "psi": -0.01}
    assert read("r=1e-3, psi: 2e-3") == {"r": 1e-3, "psi": 2e-3}  # = and : read too
    assert read("foo 1") == {"foo": 1.0}  # refused by the model, not here
    for text, where, words in (
        ("r", "measurement.bias:", "entry 1 'r' is not a channel and a value"),
        ("r 1, psi", "measurement.bias:", "entry 2 'psi'"),
        ("r 1 2", "measurement.bias:", "entry 1"),
        ("r abc", "measurement.bias.r:", "'abc' is not a number"),
        ("r 1, r 2", "measurement.bias.r:", "given twice"),
    ):
        with pytest.raises(InputError) as err:
            read(text)
        assert str(err.value).startswith(where) and words in str(err.value), (text, str(err.value))
        assert "allowed:" in str(err.value) and "\n" not in str(err.value)
    assert "e.g. r 0.001, psi 0.01" in str(pytest.raises(InputError, read, "r").value)
    # one delay or per channel; blank is none
    assert parse_latency("") == 0.0 and parse_latency(" 0.04 ") == 0.04
    assert parse_latency("r 0.05, psi 0.1") == {"r": 0.05, "psi": 0.1}
    with pytest.raises(InputError, match=r"^measurement.latency_s: .*one delay in s, or channel"):
        parse_latency("soon")
    # shown as typed back, exactly
    values = {"r": 0.001, "psi": 1 / 3, "q": -2.5e-7, "dr": 0.0}
    assert channel_values_text({"r": 0.001, "psi": 0.01}) == "r 0.001, psi 0.01"
    assert parse_channel_values(channel_values_text(values), "x") == values
    assert channel_values_text({}) == ""
    # the model refuses what the session file refuses, naming field and channel
    with pytest.raises(InputError, match=r"measurement.bias.foo: unknown channel 'foo' \(allowed: u v w"):
        MeasurementModel(bias=read("r 1e-3, foo 1"))


def test_old_top_level_noise_is_read():
    s = session_from_dict({"version": 1, "noise": {"r": 1e-3}})
    assert s.measurement.sigma("r") == 1e-3 and s.measurement.preset == "none"
    assert s.measurement.active and s.log_dt == s.dt
    assert session_from_dict(s.to_dict()) == s
    assert Session(noise={"r": 1e-3}) == s
    with pytest.raises(InputError, match="both"):
        session_from_dict({"version": 1, "noise": {"r": 1e-3}, "measurement": {"noise": {"q": 1}}})


BAD = [
    ("  preset: medium", "  preset: loud", "measurement.preset", 9, "unknown preset"),
    ("  rate_hz: 10", "  rate_hz: 2", "measurement.rate_hz", 10, "too small"),
    ("  rate_hz: 10", "  rate_hz: 100", "measurement.rate_hz", 10, "faster than the simulation"),
    ("  rate_hz: 10", "  rate_hz: ten", "measurement.rate_hz", 10, "expected a number"),
    ("  noise: {r: 1.0e-3}", "  noise: {rr: 1.0e-3}", "measurement.noise.rr", 11, "unknown channel"),
    ("  noise: {r: 1.0e-3}", "  noise: {r: -1}", "measurement.noise.r", 11, "too small"),
    ("  bias: {q: 1.0e-4}", "  bias: [q]", "measurement.bias", 12, "expected a mapping"),
    ("  drift: {psi: 1.0e-5}", "  drift: {psi: .nan}", "measurement.drift.psi", 13, "not finite"),
    (
        "  outliers: {fraction: 0.01, size: 10}",
        "  outliers: {fraction: 0.9, size: 10}",
        "measurement.outliers.fraction",
        14,
        "too large",
    ),
    (
        "  outliers: {fraction: 0.01, size: 10}",
        "  outliers: {fraction: 0.01, sise: 10}",
        "measurement.outliers.sise",
        14,
        "unknown key",
    ),
    (
        "  outliers: {fraction: 0.01, size: 10}",
        "  outliers: {channels: [p, pp]}",
        "measurement.outliers.channels[1]",
        14,
        "unknown channel",
    ),
    ("  latency_s: 0.02", "  latency_s: -0.02", "measurement.latency_s", 15, "too small"),
    (
        "  quantization: {psi: 1.0e-4}",
        "  quantisation: {psi: 1.0e-4}",
        "measurement.quantisation",
        16,
        "unknown key",
    ),
]


@pytest.mark.parametrize("old,new,field,line,words", BAD, ids=[c[2] + ":" + c[4] for c in BAD])
def test_bad_measurement_field_is_one_line(tmp_path, old, new, field, line, words):
    text = textwrap.dedent(SESSION).lstrip("\n")
    assert old in text.splitlines()
    path = tmp_path / "bad.yaml"
    path.write_text("\n".join(new if row == old else row for row in text.splitlines()) + "\n")
    with pytest.raises(InputError) as info:
        load_session(path)
    exc = info.value
    assert "\n" not in str(exc)
    assert exc.field == field and words in exc.problem and exc.allowed
    assert str(exc).startswith(f"{path}:{line}: {field}: "), str(exc)


def test_pipeline_identifies_from_a_10hz_log():
    from auvtui.pipeline import run_session

    s = session_from_dict(
        {
            "version": 1,
            "validation": [],
            "measurement": {"rate_hz": 10},
            "identification": {"derivatives": "central", "dofs": ["N"]},
        }
    )
    res = run_session(s)
    assert res.training[0].dt == pytest.approx(0.1) and res.training_truth[0].dt == 0.02
    assert len(res.training[0].t) == 1001
    err = res.identification.coefficients["N_dr"].error_pct
    assert err is not None and err < 1.0


def test_5hz_and_10hz_logs_identify_with_the_auto_window():
    from auvtui.ident.identify import auto_savgol_window_s, savgol_window_samples
    from auvtui.pipeline import run_session

    # the rule: 0.5 s, but at least 2 x order + 3 = 9 samples for the cubic
    assert savgol_window_samples(None, 0.02, 3) == 25
    assert savgol_window_samples(None, 0.1, 3) == 9 and auto_savgol_window_s(0.1, 3) == pytest.approx(0.9)
    assert savgol_window_samples(None, 0.2, 3) == 9 and auto_savgol_window_s(0.2, 3) == pytest.approx(1.8)
    for rate in (5, 10):
        s = session_from_dict(
            {
                "version": 1,
                "validation": [],
                "measurement": {"preset": "low", "rate_hz": rate},
                "identification": {"dofs": ["N"], "solver": "ols"},
            }
        )
        res = run_session(s)
        assert res.training[0].dt == pytest.approx(1.0 / rate)
        assert (
            res.identification.derivatives_used.startswith("savgol")
            and "9 samples" in res.identification.derivatives_used
        )
        err = res.identification.coefficients["N_dr"].error_pct
        assert err is not None and err < 5.0, (rate, err)


def test_the_refinement_fits_the_despiked_records(monkeypatch):
    # 1 % spikes of 10 x the signal std in r: the output-error fit must see the records the
    # regression saw, with the spikes replaced, not the raw ones
    import auvtui.ident.refine as refine_mod
    from auvtui.model.maneuvers import Zigzag
    from auvtui.pipeline import run_session
    from auvtui.sessions.files import load_session

    seen = {}

    class Stop(Exception):
        pass

    def capture(identification, records, *args, **kwargs):
        seen["records"] = records
        raise Stop

    monkeypatch.setattr(refine_mod, "refine_identification", capture)
    s = load_session("paper-experiment").replace(
        training=(Zigzag(duration_s=40),),
        validation=(),
        measurement=MeasurementModel(preset="low", outliers={"fraction": 0.01, "size": 10.0}),
    )
    with pytest.raises(Stop):
        run_session(s)
    (rec,) = seen["records"]
    raw = measure(simulate_for(s), s.measurement, seed=noise_streams(s.seed, STREAM_TRAINING, 1)[0])
    r_raw, r_fit = raw["r"], rec["r"]
    size = 10 * np.std(r_fit)
    assert np.max(np.abs(np.diff(r_raw))) > 0.5 * size  # the raw log has its spikes
    assert np.max(np.abs(np.diff(r_fit))) < 0.1 * size  # the fitted record has none
    # without spikes no Gaussian sample is replaced (a chord in place of a tail sample would
    # raise the output-error cost above the noise floor)
    clean = s.replace(measurement=MeasurementModel(preset="low"))
    with pytest.raises(Stop):
        run_session(clean)
    (rec,) = seen["records"]
    raw = measure(
        simulate_for(clean), clean.measurement, seed=noise_streams(clean.seed, STREAM_TRAINING, 1)[0]
    )
    np.testing.assert_array_equal(rec.states[:, :5], raw.states[:, :5])


def simulate_for(session):
    from auvtui.sessions.files import load_session_vehicle

    (m,) = session.training
    return simulate(load_session_vehicle(session), m, session.speed, session.dt)


def test_commands_are_sampled_at_the_logging_instants(nps, U6):
    # a 50 Hz run logged at 10 Hz, 7 Hz and with a 0.03 s latency: the commands of logged
    # sample k are those of the simulation step nearest to its time, k * 5 at 10 Hz (the
    # commands are not measured). Step numbers in the command column make this exact.
    r = simulate(nps, Zigzag(duration_s=30), U6, 0.02)
    r.commands[:, 0] = np.arange(len(r.t))  # the step number in place of the rudder command
    for rate, steps in ((10.0, 5.0), (7.0, 50.0 / 7.0)):
        logged = measure(r, MeasurementModel(rate_hz=rate, latency_s=0.03), seed=0)
        expected = np.round(np.arange(len(logged.t)) * steps)
        np.testing.assert_array_equal(logged.commands[:, 0], expected)
        np.testing.assert_allclose(logged.t, r.t[expected.astype(int)], atol=0.5 * 0.02)


def test_every_run_of_every_seed_draws_its_own_noise_stream():
    # seed s + k gave training run k of seed s the stream of run 0 of seed s + k: seeds 3 and 4
    # shared runs. With SeedSequence(seed).spawn no two (seed, run) pairs share a stream, and a
    # run's stream does not depend on how many runs there are.
    seen = {}
    for seed in range(6):
        for k, child in enumerate(noise_streams(seed, STREAM_TRAINING, 4)):
            draw = tuple(np.random.default_rng(child).standard_normal(4))
            assert draw not in seen, (seed, k, seen.get(draw))
            seen[draw] = (seed, k)
    assert noise_streams(3, STREAM_TRAINING, 2)[1].generate_state(2).tolist() == (
        noise_streams(3, STREAM_TRAINING, 7)[1].generate_state(2).tolist()
    )
    # the branches are apart too: training run 0 is not validation run 0 nor Monte Carlo draw 0
    a, b, c = (noise_streams(3, p, 1)[0].generate_state(2).tolist() for p in (0, 1, 2))
    assert a != b and b != c and a != c
    # the pipeline draws training run k from that stream (the old seed + k would repeat
    # seed 1's run 0 as seed 0's run 1)
    from auvtui.model.maneuvers import Zigzag
    from auvtui.pipeline import training_data
    from auvtui.sessions.files import load_session, load_session_vehicle

    s = load_session("paper-experiment").replace(
        training=(Zigzag(duration_s=8), Zigzag(duration_s=8)),
        measurement=MeasurementModel(preset="low"),
        seed=0,
    )
    s1 = s.replace(seed=1)
    veh = load_session_vehicle(s)
    _, runs0, _, _ = training_data(s, veh)
    _, runs1, _, _ = training_data(s1, veh)
    assert not np.array_equal(runs0[1].states, runs1[0].states)
    first = simulate(veh, s.training[0], s.speed, s.dt)
    expect = measure(first, s.measurement, seed=noise_streams(0, STREAM_TRAINING, 2)[0])
    np.testing.assert_array_equal(runs0[0].states[:, :5], expect.states[:, :5])
