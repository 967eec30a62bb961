"""Vehicle files: every bundled file loads, REMUS converts to prime, bad files fail clearly."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from auvtui.errors import InputError
from auvtui.model.dynamics import ALL_TERMS, TERMS
from auvtui.model.vehicle import mass_matrix_prime, prime_scale, vehicle_from_dict
from auvtui.sessions.files import available_vehicles, load_vehicle, models_dir, save_vehicle

MODELS = Path(__file__).resolve().parents[2] / "auvtui" / "models"


@pytest.mark.parametrize("path", sorted(MODELS.glob("*.yaml")), ids=lambda p: p.stem)
def test_every_model_file_loads(path):
    v = load_vehicle(str(path))
    assert v.name == path.stem
    assert set(v.coefficients) == {t.name for t in ALL_TERMS}
    assert np.all(np.linalg.eigvals(mass_matrix_prime(v)).real > 0)
    assert path.stem in available_vehicles()


def test_remus_prime_conversion_matches_the_reference_table(remus):
    # prime x 1e5 values derived in the reference-model README (rho 1030, L 1.33)
    table = {
        "Y_v": -3139.5,
        "Y_r": 430.8,
        "Y_vv": -14380.1,
        "Y_rr": 39.2,
        "Y_dr": 1058.2,
        "Y_wp": 2930.0,
        "Z_w": -3139.5,
        "Z_q": -430.8,
        "Z_ww": -14380.1,
        "Z_ds": -1058.2,
        "M_w": 1980.8,
        "M_q": -124.1,
        "M_ds": -507.6,
        "N_v": -1980.8,
        "N_r": -124.1,
        "N_rr": -4385.9,
        "N_dr": -507.6,
    }
    for name, x1e5 in table.items():
        assert remus.coefficients[name] * 1e5 == pytest.approx(x1e5, rel=2e-4, abs=0.06), name
    added = {
        "Y_vdot": -2930.0,
        "Y_rdot": 119.8,
        "N_vdot": 119.8,
        "N_rdot": -227.7,
        "Z_wdot": -2930.0,
        "M_qdot": -227.7,
    }
    for name, x1e5 in added.items():
        assert remus.added_mass[name] * 1e5 == pytest.approx(x1e5, rel=5e-4), name
    assert remus.m * 1e5 == pytest.approx(2515.7, rel=1e-4)
    assert remus.Iz * 1e5 == pytest.approx(161.0, rel=1e-3)


def test_prime_scale_powers():
    rho, L = 1000.0, 2.0
    assert prime_scale("Y_v", rho, L) == 0.5 * rho * L**2  # force, no rate
    assert prime_scale("Y_r", rho, L) == 0.5 * rho * L**3  # force, one rate
    assert prime_scale("N_rr", rho, L) == 0.5 * rho * L**5  # moment, two rates
    assert prime_scale("N_dr", rho, L) == 0.5 * rho * L**3  # moment, u^2 delta
    assert prime_scale("N_rdot", rho, L) == 0.5 * rho * L**5
    assert prime_scale("Y_vdot", rho, L) == 0.5 * rho * L**3
    assert prime_scale("mass", rho, L) == 0.5 * rho * L**3


def test_si_and_prime_files_agree(tmp_path, nps):
    data = yaml.safe_load((MODELS / "npsauv2.yaml").read_text())
    si = dict(data, units="SI")
    si["coefficients"] = {k: v * prime_scale(k, nps.rho, nps.L) for k, v in data["coefficients"].items()}
    si["added_mass"] = {k: v * prime_scale(k, nps.rho, nps.L) for k, v in data["added_mass"].items()}
    geo = dict(data["geometry"])
    geo["mass"] = geo.pop("m_prime") * prime_scale("mass", nps.rho, nps.L)
    for k in ("Ix", "Iy", "Iz"):
        geo[k] = geo.pop(f"{k}_prime") * prime_scale(k, nps.rho, nps.L)
    si["geometry"] = geo
    v = vehicle_from_dict(si)
    for t in TERMS:
        assert v.coefficients[t.name] == pytest.approx(nps.coefficients[t.name], rel=1e-12, abs=1e-18)
    assert v.m == pytest.approx(nps.m, rel=1e-12)


def test_save_and_reload_round_trip(tmp_path, nps, remus):
    for v in (nps, remus):
        path = tmp_path / f"{v.name}.yaml"
        save_vehicle(v, path)
        again = load_vehicle(str(path))
        assert dict(again.coefficients) == pytest.approx(dict(v.coefficients))
        assert dict(again.added_mass) == pytest.approx(dict(v.added_mass))
        assert again.limits == v.limits and again.L == v.L and again.m == pytest.approx(v.m)


def write(tmp_path, mutate):
    data = yaml.safe_load((MODELS / "npsauv2.yaml").read_text())
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.mark.parametrize(
    "mutate, field, words",
    [
        (lambda d: d["coefficients"].update(Y_vvv=1.0), "coefficients.Y_vvv", "unknown coefficient"),
        (lambda d: d["added_mass"].update(Q_dot=1.0), "added_mass.Q_dot", "unknown coefficient"),
        (lambda d: d["geometry"].pop("L"), "geometry.L", "missing"),
        (lambda d: d.pop("control_limits"), "control_limits", "missing"),
        (lambda d: d["geometry"].update(L="long"), "geometry.L", "expected a number"),
        (lambda d: d["geometry"].update(L=-5.3), "geometry.L", "too small"),
        (lambda d: d["geometry"].update(L=1e200), "geometry.L", "too large"),
        (lambda d: d["coefficients"].update(N_r=1e300), "coefficients.N_r", "implausibly large"),
        (lambda d: d.update(description=[1, 2]), "description", "expected text"),
        (lambda d: d["coefficients"].update(Y_v=True), "coefficients.Y_v", "expected a number"),
        (lambda d: d.update(units="imperial"), "units", "unknown unit"),
        (lambda d: d.update(colour="red"), "colour", "unknown key"),
        (
            lambda d: d["control_limits"]["rudder"].pop("rate_deg_s"),
            "control_limits.rudder.rate_deg_s",
            "missing",
        ),
        (lambda d: d["geometry"].update(mass=5000.0), "geometry.m_prime", "both forms"),
        (lambda d: d["added_mass"].update(Y_vdot=1.0), "added_mass", "not positive"),
    ],
)
def test_bad_vehicle_files_give_one_line_errors(tmp_path, mutate, field, words):
    path = write(tmp_path, mutate)
    with pytest.raises(InputError) as err:
        load_vehicle(str(path))
    msg = str(err.value)
    assert "\n" not in msg
    assert str(path) in msg and field in msg and words in msg


def test_broken_yaml_names_file_and_line(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\ngeometry: {L: 5\n  rho: [\n")
    with pytest.raises(InputError) as err:
        load_vehicle(str(path))
    assert str(path) in str(err.value) and "YAML" in str(err.value)


def test_unknown_vehicle_name_lists_the_bundled_ones():
    with pytest.raises(InputError, match="npsauv2"):
        load_vehicle("nautilus")
    with pytest.raises(InputError, match="not found"):
        load_vehicle("does/not/exist.yaml")


def test_unknown_coefficient_in_update(nps):
    with pytest.raises(InputError, match="unknown coefficient"):
        nps.with_coefficients({"Y_q": 1.0})


def test_models_dir_is_found():
    assert (models_dir() / "npsauv2.yaml").is_file()


def test_every_subpackage_is_installed():
    """A non-editable install only ships the packages pyproject lists."""
    import tomllib

    root = Path(__file__).resolve().parents[2]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "auvtui").rglob("__init__.py")}
    assert found <= listed, found - listed


def test_optional_keys_may_be_left_out(tmp_path):
    def strip(d):
        for key in ("description", "sources", "notes"):
            d.pop(key)
        d["geometry"].pop("g")

    v = load_vehicle(str(write(tmp_path, strip)))
    full = load_vehicle("npsauv2")
    assert v.sources == () and v.description == "" and v.notes == "" and v.g == 9.81
    assert v.z_G == 0.0 and v.coefficients == full.coefficients
    assert "sources" not in v.to_dict() and "z_G" not in v.to_dict()["geometry"]


@pytest.mark.parametrize("z_G, words", [(3.0, "too large"), ("deep", "expected a number")])
def test_bad_z_G_is_refused(tmp_path, z_G, words):
    with pytest.raises(InputError, match=rf"geometry\.z_G: .*{words}"):
        load_vehicle(str(write(tmp_path, lambda d: d["geometry"].update(z_G=z_G))))


def test_models_dir_is_found_from_a_source_checkout(monkeypatch):
    """Where the package lookup fails (a zip import, a damaged install), the bundled files
    are still found, by their place in the tree."""
    from auvtui.logs import vehicleref

    def no_package(name):
        raise ModuleNotFoundError(name)

    monkeypatch.setattr(vehicleref.resources, "files", no_package)
    assert {"npsauv2", "remus100"} <= set(available_vehicles())
    assert (models_dir() / "remus100.yaml").is_file()
