"""The import graph of a package, read from its source: every import statement,
at module level, inside functions (lazy) and under ``if TYPE_CHECKING:``.

Used by ``test_layers.py``; kept free of the package so it can read a planted copy."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class Import:
    source: str  # the importing module
    target: str  # the imported module (the deepest module of the package the import names)
    names: tuple[str, ...]  # the names taken from it (``from target import a, b``)
    line: int


def module_names(root: Path, package: str) -> dict[str, Path]:
    """{module name: file} of every module under ``root`` (the package's folder)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = path.relative_to(root).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join((package, *parts))] = path
    return out


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def imports(root: Path, package: str) -> Iterator[Import]:
    modules = module_names(root, package)
    for module, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _absolute(node, module, path.name == "__init__.py")
                if target != package and not target.startswith(package + "."):
                    continue
                names = tuple(a.name for a in node.names)
                submodules = [n for n in names if f"{target}.{n}" in modules]
                for name in submodules:  # ``from pkg import module``
                    yield Import(module, f"{target}.{name}", (), node.lineno)
                rest = tuple(n for n in names if n not in submodules)
                if rest or not submodules:
                    yield Import(module, target, rest, node.lineno)
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name == package or alias.name.startswith(package + "."):
                        yield Import(module, alias.name, (), node.lineno)


def graph(root: Path, package: str) -> dict[str, set[str]]:
    modules = module_names(root, package)
    edges: dict[str, set[str]] = {m: set() for m in modules}
    for imp in imports(root, package):
        if imp.target in modules and imp.target != imp.source:
            edges[imp.source].add(imp.target)
    return edges


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_crossings(root: Path, package: str, *, extra: dict[str, Path] | None = None) -> list[str]:
    """``from m import _x`` and ``m._x`` where m is another module of the package: one
    line per use, as ``file:line: name``. ``extra`` adds files outside the package that
    must keep to the same rule (the tests)."""
    modules = module_names(root, package)
    files = dict(modules)
    files.update(extra or {})
    out = []
    for module, path in files.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        aliases: dict[str, str] = {}  # local name -> module of the package
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                is_package = path.name == "__init__.py" and module in modules
                target = _absolute(node, module, is_package)
                if not (target == package or target.startswith(package + ".")):
                    continue
                for a in node.names:
                    if f"{target}.{a.name}" in modules:
                        aliases[a.asname or a.name] = f"{target}.{a.name}"
                    elif _private(a.name) and target != module:
                        out.append(f"{path}:{node.lineno}: {target}.{a.name}")
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith(package + ".") and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and _private(node.attr):
                base = node.value
                dotted = []
                while isinstance(base, ast.Attribute):
                    dotted.append(base.attr)
                    base = base.value
                if isinstance(base, ast.Name):
                    head = aliases.get(base.id, base.id if base.id == package else None)
                    if head is None:
                        continue
                    target = ".".join([head, *reversed(dotted)])
                    if target in modules and target != module:
                        out.append(f"{path}:{node.lineno}: {target}.{node.attr}")
    return sorted(set(out))
