"""The source tree is the installed layout: CI runs the tests from a clone, where ``auvtui``
is imported from the tree, so every package pyproject.toml installs must be a package there
too (the bundled vehicles once sat in a top-level ``models/`` mapped to ``auvtui.models`` on
install: ``import auvtui.models`` failed in the clone only)."""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_installed_package_is_a_package_of_the_tree():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    tool = config["tool"]["setuptools"]
    assert "package-dir" not in tool, "a package-dir mapping makes the installed layout differ"
    for name in tool["packages"]:
        folder = ROOT.joinpath(*name.split("."))
        assert (folder / "__init__.py").is_file(), name
        module = importlib.import_module(name)
        assert Path(module.__file__).resolve().parent == folder.resolve(), name


def test_package_data_is_in_the_tree():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    for package, patterns in config["tool"]["setuptools"]["package-data"].items():
        folder = ROOT.joinpath(*package.split("."))
        for pattern in patterns:
            assert list(folder.glob(pattern)), f"{package}: {pattern}"
