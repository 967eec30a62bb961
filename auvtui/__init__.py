"""auvtui: system identification of AUV hydrodynamics from simulated maneuvers.

The core (vehicle, dynamics, simulation, maneuvers, identification, validation,
sessions) never imports Textual; :mod:`auvtui.tui` and the ``--batch`` runner in
:mod:`auvtui.cli` are two front ends over it.
"""

from collections.abc import Callable
from typing import Any

__version__ = "0.1.0"


def lazy_api(package: str, api: dict[str, tuple[str, ...]]) -> tuple[Callable[[str], Any], list[str]]:
    """A subpackage's public names, loaded on first use: ``(__getattr__, __all__)`` for
    its ``__init__`` from ``{module: (names...)}``. Naming the API there costs no
    import, so reaching one light module (constants the TUI shows) never loads the
    heavy ones beside it (numba kernels, scipy)."""
    where = {name: module for module, names in api.items() for name in names}

    def __getattr__(name: str) -> Any:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        import importlib

        return getattr(importlib.import_module(f"{package}.{module}"), name)

    return __getattr__, sorted(where)
