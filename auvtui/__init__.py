"""auvtui: system identification of AUV hydrodynamics from simulated maneuvers.

The core (vehicle, dynamics, simulation, maneuvers, identification, validation,
sessions) never imports Textual; :mod:`auvtui.tui` and the ``--batch`` runner in
:mod:`auvtui.cli` are two front ends over it.
"""

__version__ = "0.1.0"
