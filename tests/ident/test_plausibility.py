"""Range and plausibility checks of user files: each a one-line InputError (exit 2)."""

import pytest
import yaml

from auvtui.cli import main
from auvtui.errors import InputError
from auvtui.sessions.files import load_vehicle, models_dir


def vehicle_file(tmp_path, change):
    data = yaml.safe_load((models_dir() / "npsauv2.yaml").read_text())
    change(data)
    path = tmp_path / "v.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def relabel_si(d):
    # the prime mass written as SI: 0.0713 kg for a 5.3 m vehicle
    d["geometry"]["mass"] = d["geometry"].pop("m_prime")


VEHICLE_CASES = {
    # a prime file relabelled SI: a 5.3 m vehicle of 71 g
    "prime relabelled SI": (relabel_si, "geometry.mass", "not plausible"),
    "servo rate underflow": (
        lambda d: d["control_limits"]["rudder"].update(rate_deg_s=1e-300),
        "control_limits.rudder.rate_deg_s",
        "too small",
    ),
    "servo time constant": (
        lambda d: d["control_limits"]["rudder"].update(time_constant_s=1e-300),
        "control_limits.rudder.time_constant_s",
        "too small",
    ),
    "servo rate overflow": (
        lambda d: d["control_limits"]["stern_plane"].update(rate_deg_s=1e300),
        "control_limits.stern_plane.rate_deg_s",
        "too large",
    ),
    "not positive definite": (
        lambda d: d["added_mass"].update(Y_rdot=0.5, N_vdot=0.5),
        "added_mass",
        "not positive definite",
    ),
    "inertia of a point": (lambda d: d["geometry"].update(Iz_prime=2e-7), "geometry.Iz", "gyration"),
}


@pytest.mark.parametrize("case", sorted(VEHICLE_CASES))
def test_vehicle_plausibility(tmp_path, case):
    change, field, words = VEHICLE_CASES[case]
    path = vehicle_file(tmp_path, change)
    with pytest.raises(InputError) as info:
        load_vehicle(str(path))
    text = str(info.value)
    assert len(text.splitlines()) == 1 and str(path) in text
    assert info.value.field.startswith(field.split(".")[0]) and words in text, text
    if "." in field:
        assert info.value.field.startswith(field), info.value.field


def test_bundled_vehicles_are_plausible():
    for name in ("npsauv2", "remus100"):
        v = load_vehicle(name)
        assert 1e-3 <= v.m <= 0.5


SESSION_CASES = {
    "noise 1e308": ("noise: {v: 1e308}\n", "noise.v", "beyond any sensor"),
    "measurement noise 1e308": (
        "measurement: {noise: {r: 1e308}}\n",
        "measurement.noise.r",
        "beyond any sensor",
    ),
    "bias huge": ("measurement: {bias: {psi: -1e300}}\n", "measurement.bias.psi", "beyond any sensor"),
    "multistep after the end": (
        "training:\n  - {type: multistep, start_s: 130, duration_s: 120}\n",
        "training[1].start_s",
        "not before the end",
    ),
    "multistep holds": (
        "training:\n  - {type: multistep, hold_min_s: 5, hold_max_s: 1}\n",
        "training[1].hold_max_s",
        "shorter than",
    ),
    "schedule after the end": (
        ("training:\n  - {type: schedule, times_s: [70], rudder_deg: [10], duration_s: 60}\n"),
        "training[1].times_s",
        "end of the run",
    ),
    "window overflow": (
        "identification: {derivatives: savgol, savgol_window_s: 1e308}\n",
        "identification.savgol_window_s",
        "too large",
    ),
    "window against the run": (
        (
            "training:\n  - {type: zigzag, duration_s: 30}\n"
            "identification: {derivatives: savgol, savgol_window_s: 2.0}\n"
        ),
        "identification.savgol_window_s",
        "twentieth",
    ),
    "huge seed": ("seed: 123456789012345678901234567890\n", "seed", "out of range"),
}


@pytest.mark.parametrize("case", sorted(SESSION_CASES))
def test_session_plausibility_exit_2_one_line(tmp_path, capsys, case):
    text, field, words = SESSION_CASES[case]
    path = tmp_path / "s.yaml"
    path.write_text("version: 1\n" + text)
    assert main(["--batch", "--quiet", "--no-plots", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert str(path) in err and field in err and words in err, err


def test_vehicle_sources_must_be_text(tmp_path):
    # found by the fuzz test: a NaN citation was copied into identified-model.yaml as .nan
    path = vehicle_file(tmp_path, lambda d: d["sources"].insert(0, float("nan")))
    with pytest.raises(InputError) as info:
        load_vehicle(str(path))
    assert info.value.field == "sources[0]"
