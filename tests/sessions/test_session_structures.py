"""The model-structure options of a session's identification block: read, checked, written."""

import pytest

from auvtui.errors import InputError
from auvtui.sessions.session import IdentificationSettings, session_from_dict

LOG = {"type": "log", "file": "a.csv"}


def _ident(**kw):
    return IdentificationSettings.from_dict(kw)


def test_structure_keys_read_and_written_only_when_set():
    s = _ident(
        model="6dof",
        extra_terms=["propeller_torque", "biases"],
        free=["h", "added_mass"],
        inputs="servo",
        output_channels=["psi", "r", "u", "z"],
        terms="select",
    )
    assert s.model == "6dof" and s.extra_terms == ("propeller_torque", "biases")
    assert s.free == ("h", "added_mass") and s.inputs == "servo" and s.terms == "select"
    d = s.to_dict()
    assert d["model"] == "6dof" and d["output_channels"] == ["psi", "r", "u", "z"] and d["terms"] == "select"
    assert IdentificationSettings.from_dict(d) == s
    plain = IdentificationSettings().to_dict()
    assert not {"model", "extra_terms", "free", "inputs", "output_channels"} & set(plain)
    assert _ident(extra_terms=None).extra_terms == ()


@pytest.mark.parametrize(
    "block, field, message",
    [
        ({"model": "6-dof"}, "identification.model", "6dof"),
        ({"extra_terms": ["torque"]}, r"identification.extra_terms\[0\]", "propeller_torque"),
        ({"extra_terms": "biases"}, "identification.extra_terms", "expected a list"),
        ({"free": ["h", "h"]}, r"identification.free\[1\]", "twice"),
        ({"free": ["x_G"]}, r"identification.free\[0\]", "z_G"),
        ({"inputs": "spline"}, "identification.inputs", "servo"),
        ({"output_channels": ["psi", "x"]}, r"identification.output_channels\[1\]", "accel|psi"),
        ({"output_channels": ["psi", "u"]}, "identification.output_channels", "6dof"),
        ({"terms": "some"}, "identification.terms", "select"),
    ],
)
def test_structure_keys_refused_with_their_field(block, field, message):
    data = {"version": 1, "training": [{"type": "zigzag"}], "identification": block}
    with pytest.raises(InputError, match=field) as exc:
        session_from_dict(data)
    assert exc.value.allowed and __import__("re").search(message, exc.value.allowed + exc.value.problem)


def test_six_dof_needs_logs_for_training(tmp_path):
    data = {"version": 1, "training": [{"type": "zigzag"}], "identification": {"model": "6dof"}}
    with pytest.raises(InputError, match=r"training\[1\]: the 6-DOF model needs logged surge"):
        session_from_dict(data)


def test_terms_list_may_name_surge_terms_in_six_dof():
    s = _ident(model="6dof", dofs=["N"], terms=["N_r", "N_dr", "X_uu", "X_nn"])
    assert s.terms == ("N_r", "N_dr", "X_uu", "X_nn")
    with pytest.raises(InputError, match="X_uu belongs to DOF X"):
        _ident(dofs=["N"], terms=["N_r", "X_uu"])
