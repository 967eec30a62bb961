"""Reading YAML files for sessions and vehicles: safe loading, line numbers, one-line errors.

Files are read with a subclass of PyYAML's ``SafeLoader`` (no Python objects can be
built from a file) that also reads ``1e-6`` and ``5E3`` as numbers, as YAML 1.2 does;
plain YAML 1.1 would read them as text and a user would be told a number is a string.
Every problem raises :class:`~auvtui.errors.InputError` naming the file and, where the
file has one, the line.
"""

from __future__ import annotations

import copy
import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ..errors import InputError

MAX_FILE_BYTES = 4 * 1024 * 1024  # sessions and vehicle files are a few kB
MAX_DEPTH = 64  # nesting of mappings and lists
MAX_NODES = 200_000  # nodes of the document with every alias expanded
SHOWN = 60  # characters of a value an error message echoes

_LIMITS = (
    f"a YAML file under {MAX_FILE_BYTES // (1024 * 1024)} MiB, nested at most {MAX_DEPTH} deep, "
    f"at most {MAX_NODES} values with aliases expanded"
)


class Loader(yaml.SafeLoader):
    """SafeLoader that also resolves exponent-only floats (``1e-6``) and refuses
    nesting deeper than MAX_DEPTH while composing (before any recursion runs deep)."""

    _depth = 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark
                raise InputError(
                    f"nested more than {MAX_DEPTH} levels deep", line=mark.line + 1, allowed=_LIMITS
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


_EXPONENT_FLOAT = re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$")

Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789"))


class Dumper(yaml.SafeDumper):
    """SafeDumper that knows :class:`Loader`'s extra float form, so a string such
    as ``"0E0"`` or ``"1e5"`` is written quoted and reads back as the same string."""


Dumper.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeDumper.yaml_implicit_resolvers.items()}
Dumper.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789"))


def dump(data: Any, **options: Any) -> str:
    """``data`` as YAML text that :func:`parse_yaml` reads back unchanged
    (keys in their order, 100 columns, unless ``options`` say otherwise)."""
    options.setdefault("sort_keys", False)
    options.setdefault("width", 100)
    return yaml.dump(data, Dumper=Dumper, **options)


def clip(text: str, limit: int = SHOWN) -> str:
    """``text`` cut to about ``limit`` characters for an error message."""
    text = str(text)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _key_name(node: yaml.Node, constructor: yaml.constructor.SafeConstructor) -> str:
    """The key as the constructed mapping has it (``1`` -> "1", ``yes`` -> "True")."""
    if isinstance(node, yaml.ScalarNode):
        try:
            return str(constructor.construct_object(node))
        except (yaml.YAMLError, ValueError, OverflowError):
            return node.value
    return f"<{getattr(node, 'id', 'node')}>"


def expanded_size(root: yaml.Node, limit: int = MAX_NODES) -> int:
    """Number of nodes of the document with every alias expanded (each distinct node
    is counted once, its size memoised: linear in the file). Raises InputError above
    ``limit`` or for an alias that contains itself."""
    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise InputError(
                "an alias refers to the mapping or list that contains it",
                line=node.start_mark.line + 1,
                allowed="aliases of finished nodes only",
            )
        active.add(key)
        total = 1
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                total += size(k) + size(v)
                if total > limit:
                    break
        elif isinstance(node, yaml.SequenceNode):
            for item in node.value:
                total += size(item)
                if total > limit:
                    break
        active.discard(key)
        if total > limit:
            raise InputError(
                f"with its aliases expanded the file holds more than {limit} values",
                line=node.start_mark.line + 1,
                allowed=_LIMITS,
            )
        sizes[key] = total
        return total

    return size(root)


def _merged_sources(value: yaml.Node) -> list[yaml.MappingNode]:
    """The mappings a merge key (``<<: *a`` or ``<<: [*a, *b]``) brings in."""
    if isinstance(value, yaml.MappingNode):
        return [value]
    if isinstance(value, yaml.SequenceNode):
        return [v for v in value.value if isinstance(v, yaml.MappingNode)]
    return []


def line_map(root: yaml.Node) -> dict[str, int]:
    """1-based start line of every dotted field path (``training[1].amplitude_deg``)
    in a composed YAML document. Raises InputError on a duplicate key, including a
    key given both directly and through a merge key (``<<``), or by two merges.

    Each node is visited once: a node an alias repeats is mapped at its first place
    only (an error inside a repetition names the line of the enclosing field)."""
    lines: dict[str, int] = {}
    visited: set[int] = set()
    constructor = yaml.constructor.SafeConstructor()

    def merged_keys(node: yaml.MappingNode, seen_merges: set[int]) -> list[tuple[str, int]]:
        """(key, line) of every key a mapping has after its own merges, in order."""
        out: list[tuple[str, int]] = []
        for key_node, value_node in node.value:
            if isinstance(key_node, yaml.ScalarNode) and key_node.tag == "tag:yaml.org,2002:merge":
                for src in _merged_sources(value_node):
                    if id(src) not in seen_merges:
                        seen_merges.add(id(src))
                        out += merged_keys(src, seen_merges)
                        seen_merges.discard(id(src))
            else:
                out.append((_key_name(key_node, constructor), key_node.start_mark.line + 1))
        return out

    def walk(node: yaml.Node, path: str) -> None:
        if id(node) in visited:
            return
        visited.add(id(node))
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, str] = {}
            merges = 0
            for key_node, value_node in node.value:
                line = key_node.start_mark.line + 1
                if isinstance(key_node, yaml.ScalarNode) and key_node.tag == "tag:yaml.org,2002:merge":
                    merges += 1
                    if merges > 1:
                        raise InputError(
                            "duplicate merge key '<<'",
                            field=path or None,
                            line=line,
                            allowed="one << per mapping (a list of aliases merges several)",
                        )
                    for src in _merged_sources(value_node):
                        for key, _ in merged_keys(src, {id(src)}):
                            here = f"{path}.{key}" if path else key
                            if key in seen:
                                how = (
                                    "by two merges"
                                    if seen[key] != "directly"
                                    else "directly and through the merge key <<"
                                )
                                raise InputError(
                                    f"duplicate key {clip(key)!r} (given {how})",
                                    field=clip(here, 120),
                                    line=line,
                                    allowed="each key once per mapping, merges included",
                                )
                            seen[key] = "through <<"
                            lines.setdefault(here, line)
                    continue
                key = _key_name(key_node, constructor)
                here = f"{path}.{key}" if path else key
                if key in seen:
                    how = "" if seen[key] == "directly" else " (also given through the merge key <<)"
                    raise InputError(
                        f"duplicate key {clip(key)!r}{how}",
                        field=clip(here, 120),
                        line=line,
                        allowed="each key once per mapping, merges included",
                    )
                seen[key] = "directly"
                lines.setdefault(here, line)
                walk(value_node, here)
        elif isinstance(node, yaml.SequenceNode):
            for k, item in enumerate(node.value):
                here = f"{path}[{k}]"
                lines.setdefault(here, item.start_mark.line + 1)
                walk(item, here)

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


def read_regular_file(path: Path, what: str) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES; a FIFO, device, socket
    or folder is refused at once (opened without blocking, checked with fstat)."""
    source = str(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except IsADirectoryError:
        raise InputError("is a folder, not a file", source=source, allowed=f"a {what} file") from None
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", source=source) from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InputError("is a folder, not a file", source=source, allowed=f"a {what} file")
        if not stat.S_ISREG(st.st_mode):
            kind = (
                "a FIFO (named pipe)"
                if stat.S_ISFIFO(st.st_mode)
                else "a device"
                if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)
                else "a socket"
                if stat.S_ISSOCK(st.st_mode)
                else "not a regular file"
            )
            raise InputError(
                f"is {kind}, not a regular file", source=source, allowed=f"a regular {what} file"
            )
        if st.st_size > MAX_FILE_BYTES:
            raise InputError(
                f"is {st.st_size} bytes, too large for a {what} file",
                source=source,
                allowed=f"at most {MAX_FILE_BYTES} bytes",
            )
        chunks, total = [], 0
        while True:  # the size may change while reading: never read more than the limit
            chunk = os.read(fd, min(1 << 20, MAX_FILE_BYTES + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > MAX_FILE_BYTES:
                raise InputError(
                    f"is larger than {MAX_FILE_BYTES} bytes, too large for a {what} file",
                    source=source,
                    allowed=f"at most {MAX_FILE_BYTES} bytes",
                )
        return b"".join(chunks)
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror or exc}", source=source) from None
    finally:
        os.close(fd)


def parse_yaml(text: str, source: str, what: str) -> tuple[Any, dict[str, int]]:
    """(parsed data, line map) of YAML text: composed once (nesting limited), checked for
    alias expansion and duplicate keys, then constructed from the same node tree.
    Every failure, however deep, is one InputError line."""
    allowed = f"a YAML mapping (see the {what} file format)"
    try:
        loader = Loader(text)
        try:
            root = loader.get_single_node()
            if root is None:
                return None, {}
            expanded_size(root)
            lines = line_map(root)
            data = loader.construct_document(root)
        finally:
            loader.dispose()
    except InputError as exc:
        raise exc.with_context(source=source) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(
            f"not valid YAML: {clip(problem, 120)}",
            source=source,
            line=mark.line + 1 if mark else None,
            allowed=allowed,
        ) from None
    except RecursionError:
        raise InputError("nested too deeply to read", source=source, allowed=_LIMITS) from None
    except MemoryError:
        raise InputError("too large to read into memory", source=source, allowed=_LIMITS) from None
    except (ValueError, OverflowError, TypeError) as exc:
        # e.g. an integer of more than 4300 digits, a timestamp out of range
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"a value cannot be read: {clip(why, 80)}", source=source, allowed=allowed) from None
    return data, lines


# files read again unchanged (the bundled vehicle at every session load, the TUI's vehicle
# switches) are parsed once: keyed by the file's whole text, so an edit is never missed
_PARSED: dict[tuple[str, str, str], tuple[Any, dict[str, int]]] = {}
_PARSED_MAX_FILES = 32
_PARSED_MAX_CHARS = 256 * 1024


def read_yaml(path: Path, what: str) -> tuple[Any, dict[str, int]]:
    """(parsed data, line map) of a YAML file; ``what`` names the format in errors.
    The caller gets its own copy: a file read again with the same text is not parsed again."""
    source = str(path)
    raw = read_regular_file(Path(path), what)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(
            f"not UTF-8 text (byte {exc.start})", source=source, allowed="a UTF-8 YAML file"
        ) from None
    key = (source, what, text)
    parsed = _PARSED.get(key)
    if parsed is None:
        parsed = parse_yaml(text, source, what)
        if len(text) <= _PARSED_MAX_CHARS:
            if len(_PARSED) >= _PARSED_MAX_FILES:
                _PARSED.pop(next(iter(_PARSED)))
            _PARSED[key] = parsed
    return copy.deepcopy(parsed)
