"""Vehicle files are checked for physical consistency after parsing: density against the water,
added mass and damping against the mass and inertia. A prime file labelled SI is refused naming
the field; every bundled vehicle and the reference models pass."""

import dataclasses

import pytest

from auvtui.errors import InputError
from auvtui.model.plausibility import check_vehicle_physics
from auvtui.sessions.files import available_vehicles, load_vehicle, models_dir


@pytest.mark.parametrize("name", available_vehicles())
def test_every_bundled_vehicle_passes(name):
    load_vehicle(name)


#: prime values typed from the reference models (shared reference-models/*.yaml):
#: m', Iy', Iz' and the terms each gives (0: not given)
REFERENCE = {
    "dsrv (MSS)": (
        0.036391,
        0.001925,
        0.001925,
        {"Z_wdot": -0.031545, "M_qdot": -0.001573, "Z_w": -0.043938, "M_q": -0.01131},
    ),
    "mariner (MSS)": (
        798e-5,
        39.2e-5,
        39.2e-5,
        {"Y_vdot": -748e-5, "N_rdot": -43.8e-5, "Y_v": -1160e-5, "N_r": -166e-5},
    ),
}


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_the_reference_models_pass(nps, name):
    m, Iy, Iz, terms = REFERENCE[name]
    base = nps.with_coefficients({k: 0.0 for k in ("Y_vdot", "Z_wdot", "N_rdot", "M_qdot")})
    v = dataclasses.replace(base, m=m, Iy=Iy, Iz=Iz)
    added = {k: val for k, val in terms.items() if k.endswith("dot")}
    coefs = {k: 0.0 for k in ("Y_v", "Z_w", "N_r", "M_q")} | {
        k: val for k, val in terms.items() if not k.endswith("dot")
    }
    v = dataclasses.replace(v, added_mass={**v.added_mass, **added}, coefficients={**v.coefficients, **coefs})
    assert check_vehicle_physics(v, {}, "prime") is v


def _copy(tmp_path, name: str, edit) -> str:
    text = (models_dir() / f"{name}.yaml").read_text()
    path = tmp_path / f"{name}.yaml"
    path.write_text(edit(text))
    return str(path)


def test_a_prime_file_labelled_si_is_refused_naming_the_field(tmp_path):
    path = _copy(tmp_path, "npsauv2", lambda t: t.replace("units: prime", "units: SI"))
    with pytest.raises(InputError) as err:
        load_vehicle(path)
    text = str(err.value)
    assert len(text.splitlines()) == 1
    assert text.startswith(f"{path}:") and "added_mass.Y_vdot" in text
    assert "the numbers look prime: is the file's units: SI right?" in text


def test_an_si_file_with_prime_coefficients_is_refused(tmp_path):
    # remus100 is SI: its damping written as prime numbers (what a prime table copied into it
    # gives) converts to about 1e-4 of its mass
    def prime_damping(text: str) -> str:
        out = []
        for line in text.splitlines():
            key = line.strip().split(":")[0]
            if key in ("Y_v", "Z_w", "N_r", "M_q") and line.startswith("  "):
                line = f"  {key}: -0.01"
            out.append(line)
        return "\n".join(out) + "\n"

    path = _copy(tmp_path, "remus100", prime_damping)
    with pytest.raises(InputError, match=r"coefficients\.(Y_v|Z_w|N_r|M_q): .*look prime"):
        load_vehicle(path)


def test_an_si_file_labelled_prime_is_refused(tmp_path):
    path = _copy(tmp_path, "remus100", lambda t: t.replace("units: SI", "units: prime"))
    with pytest.raises(InputError, match=r"is the unit convention right"):
        load_vehicle(path)


@pytest.mark.parametrize(
    ("line", "field", "ok"),
    [
        ("  D: 0.191", "geometry.D", True),  # the reference remus100: 0.78 of its cylinder
        ("  D: 0.5", "geometry.D", False),  # 0.11: too light for its cylinder
        ("  D: 191", "geometry.D", False),  # in mm: longer than the vehicle
        ("  volume: 0.0296", "geometry.volume", True),  # 30.48 kg / 1030 kg/m^3
        ("  volume: 29.6", "geometry.volume", False),  # litres given as m^3
    ],
)
def test_density_against_the_water(tmp_path, line, field, ok):
    path = _copy(tmp_path, "remus100", lambda t: t.replace("  L: 1.33", "  L: 1.33\n" + line, 1))
    if ok:
        load_vehicle(path)
        return
    with pytest.raises(InputError) as err:
        load_vehicle(path)
    assert field in str(err.value) and len(str(err.value).splitlines()) == 1
