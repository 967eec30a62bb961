"""The package's layers: no import circle, no private name taken across modules, and
every import pointing down the layer order (lazy and TYPE_CHECKING imports included).
Each check is also run on a planted fault, so it is seen to fail."""

from __future__ import annotations

from pathlib import Path

import importgraph

import auvtui

PACKAGE = Path(auvtui.__file__).resolve().parent
TESTS = Path(__file__).resolve().parent

#: low to high, as names inside the package ("" is its ``__init__``); a module may import
#: from its own layer or any lower one. A subpackage is a layer with all it holds.
LAYERS: tuple[tuple[str, ...], ...] = (
    (
        "",
        "errors",
        "progress",
        "text",
        "texttable",
        "units",
        "plotscale",
        "numwarnings",
        "executor",
        "examples",
        "models",
    ),
    ("checks", "fields"),
    ("storage",),
    ("model",),
    ("data",),
    ("sim", "logs"),
    ("ident", "evaluate"),
    ("sessions",),
    ("pipeline", "suggest"),
    ("report",),
    ("outputs",),
    ("tui",),
    ("cli", "__main__"),
)


def layer_of(module: str, package: str = "auvtui") -> int:
    inner = module[len(package) + 1 :] if module != package else ""
    best, rank = -1, None
    for k, names in enumerate(LAYERS):
        for name in names:
            if (inner == name or inner.startswith(name + ".")) and len(name) > best:
                best, rank = len(name), k
    assert rank is not None, f"{module} is in no layer: add it to LAYERS"
    return rank


def upward_imports(root: Path, package: str) -> list[str]:
    """Imports from a higher layer; a ``__main__`` is an entry point on top of all."""
    out = []
    for imp in importgraph.imports(root, package):
        if imp.source.endswith(".__main__"):
            continue
        if layer_of(imp.target, package) > layer_of(imp.source, package):
            out.append(f"{imp.source}:{imp.line} imports {imp.target}")
    return out


def test_no_import_circle():
    assert importgraph.cycles(importgraph.graph(PACKAGE, "auvtui")) == []


def test_imports_point_down_the_layers():
    assert upward_imports(PACKAGE, "auvtui") == []


def test_no_private_name_crosses_a_module():
    tests = {f"tests.{p.stem}": p for p in TESTS.rglob("*.py")}
    assert importgraph.private_crossings(PACKAGE, "auvtui", extra=tests) == []


def test_every_module_has_a_layer():
    for module in importgraph.module_names(PACKAGE, "auvtui"):
        layer_of(module)


def plant(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root


def test_a_planted_circle_is_found_lazy_and_type_checking_imports_too(tmp_path):
    root = plant(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "def f():\n    from .b import g\n    return g\n",
            "b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .c import h\n",
            "c.py": "from . import a\n",
            "d.py": "from .a import f\n",
        },
    )
    assert importgraph.cycles(importgraph.graph(root, "pkg")) == [["pkg.a", "pkg.b", "pkg.c"]]


def test_a_planted_private_name_is_found(tmp_path):
    root = plant(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "_hidden = 1\n__version__ = '1'\n",
            "b.py": "from .a import _hidden, __version__\n",
            "c.py": "from . import a\nx = a._hidden\n",
            "d.py": "def f():\n    import pkg.a as m\n    return m._hidden\n",
        },
    )
    found = importgraph.private_crossings(root, "pkg")
    assert [line.split(": ")[1] for line in found] == ["pkg.a._hidden"] * 3
    assert {Path(line.split(":")[0]).name for line in found} == {"b.py", "c.py", "d.py"}


def test_a_planted_upward_import_is_found(tmp_path):
    root = plant(
        tmp_path,
        {
            "__init__.py": "",
            "errors.py": "",
            "model/__init__.py": "",
            "model/dynamics.py": "def f():\n    from ..sessions import files\n",
            "sessions/__init__.py": "",
            "sessions/files.py": "from ..model import dynamics\n",
        },
    )
    assert upward_imports(root, "pkg") == ["pkg.model.dynamics:2 imports pkg.sessions.files"]


def test_each_subpackage_names_an_api_that_resolves():
    import importlib

    for name in ("model", "data", "sim", "ident", "evaluate", "sessions", "storage"):
        package = importlib.import_module(f"auvtui.{name}")
        assert package.__all__, name
        for api_name in package.__all__:
            assert getattr(package, api_name) is not None, f"auvtui.{name}.{api_name}"
