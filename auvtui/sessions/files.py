"""Reading and writing vehicle and session files: the one place that touches them.

YAML is parsed by :mod:`auvtui.storage.yamlfile` (the one YAML reader); the parsed
mappings are checked by :func:`auvtui.model.vehicle.vehicle_from_dict` and
:func:`auvtui.sessions.session.session_from_dict`, which do no I/O. Files are written
atomically (:func:`auvtui.storage.fileio.atomic_write_text`). Every problem raises
:class:`~auvtui.errors.InputError` naming the file and, where the file has one,
the line.
"""

from __future__ import annotations

import os
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import yaml

from .. import checks
from ..errors import InputError
from ..logs.vehicleref import bundled_models
from ..model.plausibility import check_vehicle_physics
from ..model.vehicle import Vehicle, vehicle_from_dict
from ..storage import yamlfile
from ..storage.fileio import atomic_write_text
from ..storage.yamlfile import line_of, read_yaml
from .session import Session, is_vehicle_path, session_from_dict, vehicle_key_of

__all__ = [
    "models_dir",
    "available_vehicles",
    "resolve_vehicle_path",
    "load_vehicle",
    "save_vehicle",
    "list_examples",
    "example_path",
    "load_session",
    "save_session",
    "load_session_vehicle",
]


# ---- vehicle files ---------------------------------------------------------------------


def models_dir() -> Path:
    """The folder of the bundled vehicle files (``auvtui/models/``)."""
    return bundled_models()


def available_vehicles() -> list[str]:
    return sorted(p.stem for p in models_dir().glob("*.yaml"))


def resolve_vehicle_path(ref: str, base_dir: Path | None = None) -> Path:
    """A bundled vehicle name (``npsauv2``) or a path (relative to ``base_dir``)."""
    candidate = checks.expand_user(ref, "vehicle")
    if candidate.suffix in (".yaml", ".yml") or os.sep in ref or "/" in ref:
        if not candidate.is_absolute() and base_dir is not None:
            candidate = base_dir / candidate
        if candidate.is_dir():
            raise InputError(
                f"{checks.shown(str(candidate), 120)} is a folder, not a vehicle file",
                field="vehicle",
                allowed="a bundled name ("
                + ", ".join(available_vehicles())
                + ") or a path to a vehicle file",
            )
        if not candidate.exists():  # a FIFO or device is refused by the reader, by name
            raise InputError(
                f"vehicle file {checks.shown(str(candidate), 120)} not found",
                field="vehicle",
                allowed="a bundled name ("
                + ", ".join(available_vehicles())
                + ") or a path to a vehicle file",
            )
        return candidate
    bundled = models_dir() / f"{ref}.yaml"
    if not bundled.is_file():
        raise InputError(
            f"unknown vehicle {checks.shown(ref)}",
            field="vehicle",
            allowed="a bundled name (" + ", ".join(available_vehicles()) + ") or a path to a vehicle file",
        )
    return bundled


def load_vehicle(ref: str | os.PathLike, base_dir: Path | None = None) -> Vehicle:
    """Load a vehicle by bundled name or path; errors name the file and field."""
    path = resolve_vehicle_path(str(ref), base_dir)
    data, lines = read_yaml(path, "vehicle")
    try:
        vehicle = vehicle_from_dict(data, source=str(path))
        # physical consistency after parsing: density, added mass and damping against L
        return check_vehicle_physics(vehicle, data.get("geometry"), data.get("units"))
    except InputError as exc:
        raise exc.with_context(source=str(path), line=line_of(lines, exc.field)) from None


def save_vehicle(vehicle: Vehicle, path: Path) -> None:
    """Write a prime vehicle file atomically (temporary file, then rename)."""
    text = "# Vehicle file written by auvtui (prime units; see docs/sessions.md, 'Vehicle files').\n"
    text += yamlfile.dump(vehicle.to_dict(), sort_keys=False, width=100)
    atomic_write_text(Path(path), text)


# ---- the vehicle of a session ------------------------------------------------------------


def load_session_vehicle(session: Session) -> Vehicle:
    """The session's vehicle (bundled name, or a path relative to the session's
    ``base_dir``) with its coefficient overrides. Errors name the session file, or
    the vehicle file when the problem is in that file. (:meth:`Session.check_maneuvers`
    checks the maneuvers against it.)"""
    try:
        vehicle = load_vehicle(session.vehicle, session.base_dir)
        if session.coefficient_overrides:
            vehicle = vehicle.with_coefficients(session.coefficient_overrides)
    except InputError as exc:
        if exc.source is None and session.source is not None:
            raise exc.with_context(source=str(session.source)) from None
        raise
    return vehicle


# ---- session files ---------------------------------------------------------------------


def _examples_root() -> Traversable:
    return resources.files("auvtui.examples")


def list_examples() -> list[str]:
    """Names of the bundled example sessions (``auvtui/examples/*.yaml``)."""
    return sorted(p.name[:-5] for p in _examples_root().iterdir() if p.name.endswith(".yaml") and p.is_file())


def example_path(name: str) -> Path:
    """The file of a bundled example session."""
    if name not in list_examples():
        raise InputError(
            f"unknown example session {checks.shown(name)}",
            field="session",
            allowed=", ".join(list_examples()),
        )
    return Path(str(_examples_root() / f"{name}.yaml"))


def load_session(ref: str | os.PathLike) -> Session:
    """Load and validate a session file, or a bundled example by name.

    Every problem raises InputError naming the file, the line (where the file
    has one), the dotted field, the problem and what is allowed."""
    text_ref = os.fspath(ref)
    path = checks.expand_user(text_ref, "session")
    if (
        not path.is_file()
        and not isinstance(ref, os.PathLike)
        and not is_vehicle_path(text_ref)
        and text_ref in list_examples()
    ):
        path = example_path(text_ref)
    source = str(path)
    if not path.exists():
        raise InputError(
            "session file not found",
            source=source,
            allowed="a path to a session file or a bundled example: " + ", ".join(list_examples()),
        )
    data, lines = read_yaml(path, "session")
    try:
        session = session_from_dict(data, base_dir=path.absolute().parent, source=path)
        session.check_maneuvers(load_session_vehicle(session))
    except InputError as exc:
        if exc.source is not None and exc.source != source:
            raise  # an error inside the vehicle file names that file
        raise exc.with_context(source=source, line=line_of(lines, exc.field)) from None
    return session


# ---- writing --------------------------------------------------------------------------


def _rebased_vehicle(session: Session, folder: Path) -> str:
    """The vehicle reference as written in a file in ``folder``: bundled names
    and absolute paths unchanged, relative paths relative to ``folder``."""
    ref = session.vehicle
    if not is_vehicle_path(ref) or checks.expand_user(ref, "vehicle").is_absolute():
        return ref
    target = vehicle_key_of(ref, session.base_dir)
    try:
        rel = os.path.relpath(target, os.path.abspath(folder))
    except ValueError:  # another drive (Windows): keep it absolute
        return target
    rel = Path(rel).as_posix()
    if not is_vehicle_path(rel):
        rel = f"./{rel}"  # keep it a path, not a bundled name
    return rel


def _rebased_logs(session: Session, entries: tuple, folder: Path) -> tuple:
    """Log entries as written in a file in ``folder``: a relative ``file`` (and ``msg_types``)
    made relative to ``folder`` (it was relative to the session's own folder), except a log
    of the installation (a bundled example's), written absolute; maneuvers unchanged."""
    from .logentry import is_log

    return tuple(m.rebased(session.base_dir, folder) if is_log(m) else m for m in entries)


def session_text(session: Session, path: str | os.PathLike) -> tuple[Session, str]:
    """The session as it would live in ``path`` (vehicle and log paths rebased, ``source``
    and ``base_dir`` set) and the text of that file; writes nothing."""
    path = checks.expand_user(path, "path")
    folder = path.absolute().parent
    saved = session.replace(
        vehicle=_rebased_vehicle(session, folder),
        base_dir=folder,
        source=path,
        training=_rebased_logs(session, session.training, folder),
        validation=_rebased_logs(session, session.validation, folder),
        logs=session.logs.rebased(session.base_dir, folder),
    )
    data = saved.to_dict()
    body = yamlfile.dump(data, sort_keys=False, width=100, allow_unicode=True)
    if yaml.load(body, Loader=yamlfile.Loader) != data:
        # PyYAML writes some characters (NEL, U+0085) raw with allow_unicode, and reads
        # them back as line breaks; escaping every non-ASCII character is always exact.
        body = yamlfile.dump(data, sort_keys=False, width=100, allow_unicode=False)
        if yaml.load(body, Loader=yamlfile.Loader) != data:
            raise InputError(
                "the session cannot be written faithfully as YAML",
                source=str(path),
                field="name",
                allowed="plain text in name and description",
            )
    return saved, "# auvtui session file, format version 1 (see docs/sessions.md).\n" + body


def save_session(session: Session, path: str | os.PathLike, *, os_errors: bool = False) -> Session:
    """Write ``session`` to ``path`` atomically; returns the session as it now
    lives in that file (vehicle path rebased, ``source`` and ``base_dir`` set),
    which equals ``session``. A failed write is an InputError naming the file, or
    with ``os_errors`` the OSError itself (naming the file: a full disk is no input error)."""
    path = checks.expand_user(path, "path")
    saved, text = session_text(session, path)
    # through a symbolic link: the file it points at is replaced, the link stays
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    kept = _keep_comments(target, saved.to_dict())
    if kept is not None:
        text = kept
    try:
        atomic_write_text(target, text)
    except OSError as exc:
        if os_errors:
            raise
        raise InputError(f"cannot write file: {exc.strerror or exc}", source=str(path)) from None
    return saved


def _merge_into(node: Any, new: Any) -> Any:
    """``new`` written into the round-trip node ``node``: mappings and same-length lists
    are updated in place (their comments stay), unchanged scalars keep their spelling."""
    from ruamel.yaml.comments import CommentedMap, CommentedSeq

    if isinstance(node, CommentedMap) and isinstance(new, dict):
        for key in [k for k in node if k not in new]:
            del node[key]
        for key, value in new.items():
            node[key] = _merge_into(node[key], value) if key in node else value
        return node
    if isinstance(node, CommentedSeq) and isinstance(new, list) and len(node) == len(new):
        for k, value in enumerate(new):
            node[k] = _merge_into(node[k], value)
        return node
    same_kind = isinstance(node, bool) == isinstance(new, bool) and isinstance(node, str) == isinstance(
        new, str
    )
    if same_kind and not isinstance(new, (dict, list)) and node == new:
        return node
    return new


def _null_representer() -> type:
    """ruamel's round-trip representer writing None as ``null``, the plain form's spelling
    (its own writes ``C:`` with no value); a subclass, so ruamel's own class is untouched."""
    from ruamel.yaml.representer import RoundTripRepresenter

    class NullRepresenter(RoundTripRepresenter):
        pass

    NullRepresenter.add_representer(
        type(None), lambda rep, _: rep.represent_scalar("tag:yaml.org,2002:null", "null")
    )
    return NullRepresenter


def _keep_comments(path: Path, data: dict) -> str | None:
    """The text of the session file at ``path`` with ``data`` written into it, so that its
    comments and layout survive a save (ruamel.yaml round trip); None when there is no
    such file, it cannot be read, or the result would not read back as ``data``."""
    try:
        import io

        from ruamel.yaml import YAML
        from ruamel.yaml.comments import CommentedMap

        from ..storage.yamlfile import parse_yaml

        old_text = read_yaml_text(path)
        if old_text is None or "#" not in old_text:
            return None
        rt = YAML(typ="rt")
        rt.width = 100
        rt.preserve_quotes = True
        rt.indent(mapping=2, sequence=4, offset=2)
        rt.Representer = _null_representer()
        doc = rt.load(old_text)
        if not isinstance(doc, CommentedMap):
            return None
        doc = _merge_into(doc, data)
        buffer = io.StringIO()
        rt.dump(doc, buffer)
        text = buffer.getvalue()
        back, _ = parse_yaml(text, str(path), "session")
        return text if back == data else None
    except Exception:  # noqa: BLE001 - any trouble: write the plain form (comments lost, data exact)
        return None


def read_yaml_text(path: Path) -> str | None:
    """The text of an existing regular session file (None if there is none or it is odd)."""
    from ..storage.yamlfile import read_regular_file

    if not path.exists():
        return None
    try:
        return read_regular_file(path, "session").decode("utf-8")
    except (InputError, UnicodeDecodeError):
        return None
