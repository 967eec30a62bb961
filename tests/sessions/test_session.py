"""Tests of auvtui.sessions.session: the format, its error messages, examples, save/load."""

from __future__ import annotations

import builtins
import os
import shutil
import textwrap
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from auvtui.errors import InputError, shown_field
from auvtui.model.dynamics import DOFS, TERMS
from auvtui.model.maneuvers import MultiStep, Schedule, StraightRun, TurningCircle, VerticalZigzag, Zigzag
from auvtui.sessions.files import (
    example_path,
    list_examples,
    load_session,
    load_session_vehicle,
    load_vehicle,
    models_dir,
    save_session,
)
from auvtui.sessions.logentry import is_log
from auvtui.sessions.session import (
    DERIVATIVE_METHODS,
    SOLVERS,
    IdentificationSettings,
    Session,
    default_session,
    session_from_dict,
)
from auvtui.sim.measurement import CHANNELS as NOISE_CHANNELS
from auvtui.sim.simulate import speed_m_s


def write(folder: Path, text: str, name: str = "s.yaml") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def load_error(path) -> InputError:
    with pytest.raises(InputError) as info:
        load_session(path)
    message = str(info.value)
    assert "\n" not in message
    return info.value


# ---------------------------------------------------------------------------
# default session and examples
# ---------------------------------------------------------------------------


def test_default_session_is_the_paper_experiment():
    s = default_session()
    assert s.vehicle == "npsauv2"
    assert s.speed_kn == 6.0 and s.speed_m_s is None
    assert s.speed == pytest.approx(speed_m_s(6.0))
    assert s.dt == 0.02
    assert s.training == (Zigzag(amplitude_deg=20, switch_deg=20, first="starboard", duration_s=100),)
    assert s.validation == (
        Zigzag(amplitude_deg=10, switch_deg=10, duration_s=100),
        TurningCircle(rudder_deg=25, side="starboard", duration_s=100),
    )
    assert s.identification.derivatives == "auto"
    assert s.identification.solver == "ols"
    assert s.identification.dofs == DOFS and s.identification.terms is None
    assert len(s.identification.selected_terms) == len(TERMS)
    assert s.check_maneuvers(load_session_vehicle(s)).name == "npsauv2"
    assert "central" in DERIVATIVE_METHODS and "svr-fast" in SOLVERS


def test_default_session_reads_no_file(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("default_session() read a file")

    monkeypatch.setattr(builtins, "open", refuse)
    monkeypatch.setattr(Path, "read_text", refuse)
    monkeypatch.setattr(Path, "read_bytes", refuse)
    assert default_session().name == "paper-experiment"


def test_examples_are_listed():
    assert {"paper-experiment", "paper-procedure", "rich-training"} <= set(list_examples())


@pytest.mark.parametrize("name", list_examples())
def test_every_example_loads_and_validates(name):
    s = load_session(name)
    assert s.source == example_path(name)
    assert s.training
    vehicle = s.check_maneuvers(load_session_vehicle(s))
    for m in s.maneuvers:
        if is_log(m):  # a measured log: its file ships with the example
            assert m.path(s.base_dir).is_file()
            continue
        assert 60 <= m.duration_s <= 120
        m.program(vehicle)


def test_paper_experiment_example_is_the_default():
    assert load_session("paper-experiment") == default_session()
    assert load_session("paper-experiment").to_dict() == default_session().to_dict()


def test_paper_procedure_example():
    s = load_session("paper-procedure")
    assert (s.identification.derivatives, s.identification.solver, s.dt) == ("paper", "svr", 0.05)
    assert s.training == (Zigzag(amplitude_deg=20, switch_deg=20, duration_s=100),)
    assert "forward differences" in s.description


def test_rich_training_example_covers_the_surfaces():
    s = load_session("rich-training")
    kinds = [type(m) for m in s.training]
    assert kinds.count(Zigzag) == 2 and kinds.count(TurningCircle) == 2
    assert {m.first for m in s.training if type(m) is Zigzag} == {"starboard", "port"}
    planes = {(m.plane, m.first) for m in s.training if isinstance(m, VerticalZigzag)}
    assert {("stern_plane", "dive"), ("stern_plane", "rise")} <= planes
    multi = [set(m.surfaces) for m in s.training if isinstance(m, MultiStep)]
    assert {"bow_plane"} in multi and {"rudder", "stern_plane"} in multi
    assert s.validation == default_session().validation


def test_rich_training_identifies_every_nonzero_coefficient():
    from auvtui.pipeline import run_session

    res = run_session(load_session("rich-training"))
    for c in res.identification.coefficients.values():
        if c.reference:
            assert c.identifiable, (c.name, c.reason)
            assert c.error_pct < 1.0, (c.name, c.error_pct)
    for v in res.validation:
        assert v.fit_pct["psi"] > 99.9 and v.fit_pct["r"] > 99.9


def test_loading_an_example_path_works_too():
    assert load_session(example_path("paper-procedure")) == load_session("paper-procedure")


# ---------------------------------------------------------------------------
# malformed sessions: one-line errors naming the file, the line and the field
# ---------------------------------------------------------------------------

GOOD = """
version: 1
name: test
vehicle: npsauv2
speed_kn: 6.0
dt: 0.02
training:
  - {type: zigzag, amplitude_deg: 20, switch_deg: 20, duration_s: 60}
  - type: turning_circle
    rudder_deg: 25
    duration_s: 60
validation: []
identification:
  solver: ols
"""

# (replace this line of GOOD, by this text, expected field, expected line, words in the problem)
BAD_KEYS = [
    ("dt: 0.02", "dt: 0.02\nsede: 3", "sede", 6, "unknown key"),
    ("  solver: ols", "  solvr: ols", "identification.solvr", 13, "unknown key"),
    ("    rudder_deg: 25", "    ruder_deg: 25", "training[1].ruder_deg", 9, "unknown key"),
    ("dt: 0.02", 'dt: "0.02"', "dt", 5, "expected a number"),
    ("speed_kn: 6.0", "speed_kn: true", "speed_kn", 4, "expected a number"),
    ("dt: 0.02", "dt: -0.01", "dt", 5, "too small"),
    ("dt: 0.02", "dt: 0", "dt", 5, "too small"),
    ("dt: 0.02", "dt: 0.1", "dt", 5, "too large"),
    ("dt: 0.02", "dt: 0.02\nseed: 1.5", "seed", 6, "whole number"),
    ("speed_kn: 6.0", "speed_kn: 6.0\nspeed_m_s: 3.0", "speed_m_s", 5, "both"),
    ("speed_kn: 6.0", "speed: 6", "speed", 4, "unknown key"),
    (
        "  - {type: zigzag, amplitude_deg: 20, switch_deg: 20, duration_s: 60}",
        "  - {type: zigzig, amplitude_deg: 20}",
        "training[0].type",
        7,
        "unknown maneuver type",
    ),
    ("    rudder_deg: 25", '    rudder_deg: "25"', "training[1].rudder_deg", 9, "expected a number"),
    ("vehicle: npsauv2", "vehicle: vehicles/missing.yaml", "vehicle", 3, "not found"),
    ("vehicle: npsauv2", "vehicle: nosuchboat", "vehicle", 3, "unknown vehicle"),
    ("  solver: ols", "  solver: lasso", "identification.solver", 13, "not allowed"),
    ("  solver: ols", "  derivatives: spline", "identification.derivatives", 13, "not allowed"),
    ("  solver: ols", "  terms: [N_r, N_foo]", "identification.terms[1]", 13, "unknown term"),
    ("  solver: ols", "  dofs: [Y, N, Y]", "identification.dofs[2]", 13, "twice"),
    ("  solver: ols", "  C: -1", "identification.C", 13, "too small"),
    ("  solver: ols", "  savgol_order: 9", "identification.savgol_order", 13, "out of range"),
    ("validation: []", "validation: []\nnoise: {vv: 0.1}", "noise.vv", 12, "unknown noise channel"),
    ("validation: []", "validation: []\nnoise: {v: -0.1}", "noise.v", 12, "too small"),
    (
        "  - {type: zigzag, amplitude_deg: 20, switch_deg: 20, duration_s: 60}",
        "  - {type: zigzag, amplitude_deg: 35, switch_deg: 20, duration_s: 60}",
        "training[0].amplitude_deg",
        7,
        "exceeds the rudder limit",
    ),
    (
        "    rudder_deg: 25",
        "    rudder_deg: 25\n    start_s: 80",
        "training[1].start_s",
        10,
        "not before the end",
    ),
    ("dt: 0.02", "dt: 0.02\ndt: 0.01", "dt", 6, "duplicate key"),
]


@pytest.mark.parametrize("old,new,field,line,words", BAD_KEYS, ids=[c[2] + ":" + c[4] for c in BAD_KEYS])
def test_bad_key_names_file_line_and_field(tmp_path, old, new, field, line, words):
    text = textwrap.dedent(GOOD).lstrip("\n")
    assert old in text.splitlines()
    path = tmp_path / "bad.yaml"
    path.write_text("\n".join(new if row == old else row for row in text.splitlines()) + "\n")
    exc = load_error(path)
    assert exc.source == str(path)
    assert exc.field == field
    assert exc.line == line, str(exc)
    assert words in exc.problem
    assert exc.allowed
    # maneuvers counted from 1 in the text a user reads (field keeps the YAML index)
    assert str(exc).startswith(f"{path}:{line}: {shown_field(field)}: ")


def test_good_template_loads(tmp_path):
    s = load_session(write(tmp_path, GOOD))
    assert s.identification.solver == "ols" and len(s.training) == 2 and s.validation == ()


def test_an_unquoted_off_is_the_choice_off(tmp_path):
    # YAML 1.1 reads `off` as false: the user's word, not a boolean, in a field that offers it
    text = GOOD + "logs: {compatibility: off}\n"
    text = text.replace("identification:", "identification:\n  despike: off", 1)
    s = load_session(write(tmp_path, text))
    assert s.identification.despike == "off" and s.logs.compatibility_mode == "off"
    # `true` is not a choice of compatibility: refused, naming what is allowed
    exc = load_error(write(tmp_path, GOOD + "logs: {compatibility: true}\n", "t.yaml"))
    assert exc.field == "logs.compatibility" and "correct" in exc.allowed


def test_empty_training_list(tmp_path):
    path = write(tmp_path, "version: 1\nname: x\ntraining: []\n")
    exc = load_error(path)
    assert (exc.field, exc.line) == ("training", 3)
    assert "no training maneuver" in str(exc)


def test_missing_and_wrong_version(tmp_path):
    exc = load_error(write(tmp_path, "name: x\n"))
    assert exc.field == "version" and "missing" in exc.problem
    exc = load_error(write(tmp_path, "version: 2\n"))
    assert (exc.field, exc.line, exc.allowed) == ("version", 1, "1")
    exc = load_error(write(tmp_path, "version: '1'\n"))
    assert exc.field == "version"


def test_top_level_not_a_mapping(tmp_path):
    exc = load_error(write(tmp_path, "- version: 1\n"))
    assert exc.field == "(top level)" and "not a mapping" in exc.problem
    exc = load_error(write(tmp_path, "# nothing but a comment\n"))
    assert "empty" in exc.problem


def test_broken_yaml_gives_its_line(tmp_path):
    path = write(tmp_path, "version: 1\nname: x\ndt: [0.02\nseed: 0\n")
    exc = load_error(path)
    assert "not valid YAML" in exc.problem and exc.source == str(path)
    assert exc.line is not None and exc.line >= 3
    exc = load_error(write(tmp_path, "version: 1\n  name: x\n"))
    assert exc.line == 2


def test_missing_and_unreadable_files(tmp_path):
    missing = tmp_path / "nope.yaml"
    exc = load_error(missing)
    assert exc.source == str(missing) and "not found" in exc.problem
    assert "paper-experiment" in exc.allowed
    exc = load_error(tmp_path)  # a folder
    assert "is a folder" in exc.problem
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"version: 1\nname: \xff\xfe\n")
    assert "UTF-8" in load_error(binary).problem
    exc = load_error("no-such-example")
    assert "not found" in exc.problem


def test_maneuver_not_a_mapping_and_list_field_not_a_list(tmp_path):
    exc = load_error(write(tmp_path, "version: 1\ntraining:\n  - zigzag\n"))
    assert (exc.field, exc.line) == ("training[0]", 3)
    exc = load_error(write(tmp_path, "version: 1\ntraining:\n  - {type: schedule, times_s: 5}\n"))
    assert (exc.field, exc.line) == ("training[0].times_s", 3)
    exc = load_error(write(tmp_path, "version: 1\ntraining: {type: zigzag}\n"))
    assert (exc.field, exc.line) == ("training", 2)


def test_error_in_the_vehicle_file_names_the_vehicle_file(tmp_path):
    vehicle = yaml.safe_load((models_dir() / "npsauv2.yaml").read_text())
    vehicle["geometry"]["L"] = -1.0
    (tmp_path / "boat.yaml").write_text(yaml.safe_dump(vehicle))
    exc = load_error(write(tmp_path, "version: 1\nvehicle: boat.yaml\n"))
    assert exc.source.endswith("boat.yaml") and exc.field == "geometry.L"


def test_validate_prefixes_the_maneuver_field_in_memory():
    s = default_session().replace(validation=(Zigzag(amplitude_deg=20), TurningCircle(rudder_deg=40)))
    with pytest.raises(InputError) as info:
        s.check_maneuvers(load_session_vehicle(s))
    assert info.value.field == "validation[1].rudder_deg"
    assert "30 deg" in str(info.value)


# ---------------------------------------------------------------------------
# the Session object
# ---------------------------------------------------------------------------


def test_speed_in_either_unit_and_replace():
    s = default_session()
    t = s.replace(speed_m_s=2.0)
    assert (t.speed_kn, t.speed_m_s, t.speed) == (None, 2.0, 2.0)
    assert t.replace(speed_kn=4.0).speed == pytest.approx(speed_m_s(4.0))
    with pytest.raises(InputError, match="both"):
        s.replace(speed_kn=6.0, speed_m_s=2.0)
    with pytest.raises(InputError) as info:
        s.replace(dt=0.06)
    assert info.value.field == "dt"
    with pytest.raises(InputError) as info:
        s.replace(identification=s.identification.replace(derivatives="savgol", savgol_window_s=0.05))
    assert info.value.field == "identification.savgol_window_s"
    assert s.replace(seed=3) != s and s.replace(seed=3).replace(seed=0) == s


def test_identification_settings_checks():
    with pytest.raises(InputError) as info:
        IdentificationSettings(dofs=("Y",), terms=("N_r",))
    assert info.value.field == "terms[0]" and "not in dofs" in info.value.problem
    with pytest.raises(InputError) as info:
        IdentificationSettings(dofs=("Y", "N"), terms=("N_r",))
    assert "no term of DOF Y" in info.value.problem
    reduced = IdentificationSettings(dofs=("N",), terms=("N_r", "N_v", "N_dr"))
    assert reduced.selected_terms == ("N_r", "N_v", "N_dr")
    assert IdentificationSettings.from_dict(reduced.to_dict()) == reduced


def test_to_dict_writes_every_key():
    d = default_session().to_dict()
    assert list(d) == [
        "version",
        "name",
        "description",
        "vehicle",
        "speed_kn",
        "dt",
        "seed",
        "measurement",
        "coefficient_overrides",
        "training",
        "validation",
        "identification",
    ]
    assert set(d["identification"]) == set(IdentificationSettings().to_dict())
    assert session_from_dict(d) == default_session()


def test_missing_keys_take_the_defaults(tmp_path):
    s = load_session(write(tmp_path, "version: 1\n"))
    assert s == Session()
    assert s.training == default_session().training


# ---------------------------------------------------------------------------
# saving
# ---------------------------------------------------------------------------


def _comparable(session):
    """to_dict with each log entry's file as the absolute file it reads (a saved copy
    rewrites relative log paths, like vehicle paths)."""
    d = session.to_dict()
    for group in ("training", "validation"):
        for entry, m in zip(d[group], getattr(session, group)):
            if is_log(m):
                entry["file"] = m.resolved
    return d


@pytest.mark.parametrize("name", list_examples())
def test_every_example_round_trips(tmp_path, name):
    s = load_session(name)
    path = tmp_path / f"{name}.yaml"
    saved = save_session(s, path)
    assert saved == s and saved.source == path
    text = path.read_text()
    assert text.startswith("# ")
    again = load_session(path)
    assert again == s
    assert _comparable(again) == _comparable(s)
    save_session(again, tmp_path / "second.yaml")
    assert (tmp_path / "second.yaml").read_text() == text


def test_relative_vehicle_path_survives_save_as(tmp_path, monkeypatch):
    home = tmp_path / "project"
    (home / "vehicles").mkdir(parents=True)
    shutil.copy(models_dir() / "npsauv2.yaml", home / "vehicles" / "boat.yaml")
    path = write(home, "version: 1\nvehicle: vehicles/boat.yaml\n")
    monkeypatch.chdir(tmp_path)  # not the session's folder
    s = load_session(path)
    reference = load_vehicle("npsauv2")
    assert load_session_vehicle(s).coefficients == reference.coefficients

    elsewhere = tmp_path / "other" / "deeper" / "copy.yaml"
    elsewhere.parent.mkdir(parents=True)
    saved = save_session(s, elsewhere)
    assert yaml.safe_load(elsewhere.read_text())["vehicle"] == "../../project/vehicles/boat.yaml"
    monkeypatch.chdir(home)
    copy = load_session(elsewhere)
    assert copy == s == saved
    assert load_session_vehicle(copy).coefficients == reference.coefficients

    # saved next to the vehicle: still written as a path, not mistaken for a bundled name
    plain = home / "vehicles" / "plainname"
    shutil.copy(models_dir() / "npsauv2.yaml", plain)
    t = s.replace(vehicle="vehicles/plainname")
    save_session(t, home / "vehicles" / "s.yaml")
    assert yaml.safe_load((home / "vehicles" / "s.yaml").read_text())["vehicle"] == "./plainname"
    assert load_session(home / "vehicles" / "s.yaml") == t


def test_failed_save_keeps_the_old_file(tmp_path, monkeypatch):
    path = tmp_path / "s.yaml"
    save_session(default_session(), path)
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(InputError) as info:
        save_session(default_session().replace(seed=5), path)
    assert "No space left" in str(info.value) and info.value.source == str(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


# ---------------------------------------------------------------------------
# property: every valid session survives save -> load
# ---------------------------------------------------------------------------

_text = st.text(st.characters(blacklist_categories=("Cs",)), max_size=20)
_deg = lambda hi: st.floats(0.5, hi, allow_nan=False).map(lambda x: round(x, 3))  # noqa: E731
_dur = st.floats(20.0, 120.0).map(lambda x: round(x, 2))

_maneuver = st.one_of(
    st.builds(
        Zigzag,
        amplitude_deg=_deg(30),
        switch_deg=st.none() | _deg(30),
        first=st.sampled_from(["starboard", "port"]),
        executes=st.integers(0, 5),
        duration_s=_dur,
        name=st.none() | _text,
    ),
    st.builds(
        VerticalZigzag,
        amplitude_deg=_deg(20),
        switch_deg=_deg(15),
        first=st.sampled_from(["dive", "rise"]),
        plane=st.sampled_from(["stern_plane", "bow_plane"]),
        duration_s=_dur,
    ),
    st.builds(
        TurningCircle, rudder_deg=_deg(30), side=st.sampled_from(["starboard", "port"]), duration_s=_dur
    ),
    st.builds(StraightRun, duration_s=_dur),
    st.builds(
        Schedule, times_s=st.just((0.0, 5.0)), rudder_deg=st.tuples(_deg(30), _deg(30)), duration_s=_dur
    ),
    st.builds(
        MultiStep,
        surfaces=st.sampled_from([("rudder",), ("rudder", "stern_plane")]),
        amplitude_deg=_deg(20),
        seed=st.integers(0, 99),
        duration_s=_dur,
    ),
)


@st.composite
def _settings(draw):
    dofs = tuple(draw(st.lists(st.sampled_from(DOFS), min_size=1, max_size=5, unique=True)))
    terms = None
    if draw(st.booleans()):
        terms = tuple(t.name for t in TERMS if t.dof in dofs)
    return IdentificationSettings(
        derivatives=draw(st.sampled_from(DERIVATIVE_METHODS)),
        solver=draw(st.sampled_from(SOLVERS)),
        C=draw(st.none() | st.floats(1e-3, 1e3)),
        epsilon=draw(st.none() | st.floats(0, 0.5)),
        ridge_alpha=draw(st.floats(1e-9, 1.0)),
        dofs=dofs,
        terms=terms,
        share_threshold_pct=draw(st.floats(0, 100)),
        savgol_order=draw(st.integers(2, 6)),
    )


@st.composite
def _sessions(draw):
    speed = draw(st.floats(0.5, 12.0))
    kn = draw(st.booleans())
    return Session(
        name=draw(_text),
        description=draw(_text),
        speed_kn=speed if kn else None,
        speed_m_s=None if kn else speed,
        dt=draw(st.sampled_from([0.01, 0.02, 0.025, 0.05])),
        seed=draw(st.integers(0, 2**40)),
        noise=draw(st.dictionaries(st.sampled_from(NOISE_CHANNELS), st.floats(0, 0.1), max_size=3)),
        training=tuple(draw(st.lists(_maneuver, min_size=1, max_size=3))),
        validation=tuple(draw(st.lists(_maneuver, max_size=2))),
        identification=draw(_settings()),
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(session=_sessions())
@pytest.mark.slow
def test_generated_sessions_round_trip(tmp_path_factory, session):
    path = tmp_path_factory.mktemp("rt") / "s.yaml"
    save_session(session, path)
    assert load_session(path) == session


def test_coefficient_overrides_change_the_reference_vehicle(tmp_path):
    s = default_session().replace(coefficient_overrides={"N_r": -0.02, "Y_vdot": -0.06})
    v = load_session_vehicle(s)
    assert v.coefficients["N_r"] == -0.02 and v.added_mass["Y_vdot"] == -0.06
    path = tmp_path / "s.yaml"
    save_session(s, path)
    again = load_session(str(path))
    assert again == s and load_session_vehicle(again).coefficients["N_r"] == -0.02
    path.write_text(path.read_text().replace("N_r: -0.02", "N_rx: -0.02"))
    with pytest.raises(InputError, match=r"coefficient_overrides\.N_rx.*unknown coefficient"):
        load_session(str(path))


def test_time_step_bounds(tmp_path):
    for bad in ("0.0001", "0.1", "-0.02", "0"):
        exc = load_error(write(tmp_path, f"version: 1\ndt: {bad}\n"))
        assert exc.field == "dt" and "0.001" in exc.allowed


def test_text_that_reads_as_an_exponent_float_round_trips(tmp_path):
    # the session loader reads 1e-6 as a number, so the writer must quote such text
    from auvtui.sessions.files import load_session, save_session
    from auvtui.sessions.session import default_session

    for text in ("0E0", "1e5", "-2E-3"):
        save_session(default_session().replace(description=text), tmp_path / "s.yaml")
        assert load_session(tmp_path / "s.yaml").description == text
