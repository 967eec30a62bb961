"""Reading YAML files for sessions and vehicles: safe loading, line numbers, one-line errors.

Files are read with a subclass of PyYAML's ``SafeLoader`` (no Python objects can be
built from a file) that also reads ``1e-6`` and ``5E3`` as numbers, as YAML 1.2 does;
plain YAML 1.1 would read them as text and a user would be told a number is a string.
Every problem raises :class:`~auvtui.errors.InputError` naming the file and, where the
file has one, the line.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Mapping

import yaml

from .errors import InputError


class Loader(yaml.SafeLoader):
    """SafeLoader that also resolves exponent-only floats (``1e-6``)."""


Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def _key_name(node: yaml.Node, constructor: yaml.constructor.SafeConstructor) -> str:
    """The key as the constructed mapping has it (``1`` -> "1", ``yes`` -> "True")."""
    if isinstance(node, yaml.ScalarNode):
        try:
            return str(constructor.construct_object(node))
        except yaml.YAMLError:
            return node.value
    return f"<{node.id}>"


def line_map(root: yaml.Node) -> dict[str, int]:
    """1-based start line of every dotted field path (``training[1].amplitude_deg``)
    in a composed YAML document. Raises InputError on a duplicate key."""
    lines: dict[str, int] = {}
    active: set[int] = set()
    constructor = yaml.constructor.SafeConstructor()

    def walk(node: yaml.Node, path: str) -> None:
        if id(node) in active:  # recursive alias
            return
        active.add(id(node))
        if isinstance(node, yaml.MappingNode):
            seen: set[str] = set()
            for key_node, value_node in node.value:
                key = _key_name(key_node, constructor)
                here = f"{path}.{key}" if path else key
                line = key_node.start_mark.line + 1
                if key in seen and key != "<<":
                    raise InputError(f"duplicate key {key!r}", field=here, line=line,
                                     allowed="each key once per mapping")
                seen.add(key)
                lines.setdefault(here, line)
                walk(value_node, here)
        elif isinstance(node, yaml.SequenceNode):
            for k, item in enumerate(node.value):
                here = f"{path}[{k}]"
                lines.setdefault(here, item.start_mark.line + 1)
                walk(item, here)
        active.discard(id(node))

    lines["(top level)"] = root.start_mark.line + 1
    walk(root, "")
    return lines


def line_of(lines: Mapping[str, int], dotted: str | None) -> int | None:
    """Line of ``dotted``, or of its nearest enclosing field that is in the file."""
    while dotted:
        if dotted in lines:
            return lines[dotted]
        cut = max(dotted.rfind("."), dotted.rfind("["))
        dotted = dotted[:cut] if cut > 0 else ""
    return None


def read_yaml(path: Path, what: str) -> tuple[Any, dict[str, int]]:
    """(parsed data, line map) of a YAML file; ``what`` names the format in errors."""
    source = str(path)
    if path.is_dir():
        raise InputError("is a folder, not a file", source=source, allowed=f"a {what} file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", source=source) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", source=source,
                         allowed="a UTF-8 YAML file") from None
    try:
        root = yaml.compose(text, Loader=Loader)
        data = yaml.load(text, Loader=Loader)  # noqa: S506 - Loader is a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"not valid YAML: {problem}", source=source,
                         line=mark.line + 1 if mark else None,
                         allowed=f"a YAML mapping (see the {what} file format)") from None
    try:
        lines = line_map(root) if root is not None else {}
    except InputError as exc:
        raise exc.with_context(source=source) from None
    return data, lines
