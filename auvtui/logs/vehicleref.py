"""The vehicle a log is of, given as a Vehicle, a bundled vehicle's name or a vehicle file.

The readers need only its name, its length L and which control surfaces it can move (a
deflection channel is required only for those). A name (``"remus100"``) or a path is read with
the project's hardened YAML reader and checked by :func:`auvtui.model.vehicle.vehicle_from_dict`,
as a session reads it.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..model.vehicle import vehicle_from_dict
from ..storage.yamlfile import line_of, read_yaml


def bundled_models() -> Path:
    """The folder of the bundled vehicle files (``auvtui/models/``)."""
    try:
        path = Path(str(resources.files("auvtui.models")))
        if path.is_dir() and any(path.glob("*.yaml")):
            return path
    except (ModuleNotFoundError, TypeError):
        pass
    return Path(__file__).resolve().parents[1] / "models"


def vehicle_of(ref: Any) -> Any:
    """``ref`` itself when it is a vehicle (anything with ``surface_can_move``), else the
    vehicle of a bundled name or of a vehicle file path."""
    if ref is None or hasattr(ref, "surface_can_move"):
        return ref
    if not isinstance(ref, (str, os.PathLike)):
        raise InputError(
            f"vehicle must be a Vehicle, a bundled name or a vehicle file, got {type(ref).__name__}",
            field="vehicle",
            allowed="e.g. vehicle='remus100'",
        )
    text = os.fspath(ref)
    folder = bundled_models()
    names = sorted(p.stem for p in folder.glob("*.yaml"))
    path = Path(text).expanduser()
    if not (path.suffix in (".yaml", ".yml") or os.sep in text or "/" in text):
        path = folder / f"{text}.yaml"
        if not path.is_file():
            raise InputError(
                f"unknown vehicle {text!r}",
                field="vehicle",
                allowed="a bundled name (" + ", ".join(names) + ") or a path to a vehicle file",
            )
    elif not path.exists():
        raise InputError(
            f"vehicle file {text!r} not found",
            field="vehicle",
            allowed="a bundled name (" + ", ".join(names) + ") or a path to a vehicle file",
        )
    data, lines = read_yaml(path, "vehicle")
    try:
        return vehicle_from_dict(data, source=str(path))
    except InputError as exc:
        raise exc.with_context(source=str(path), line=line_of(lines, exc.field)) from None
