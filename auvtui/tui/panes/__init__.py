"""The four panes of the main screen."""

from .base import Pane
from .identification import IdentificationPane
from .maneuvers import ManeuversPane
from .parameters import ParametersPane
from .plots import PlotsPane

PANES = (ParametersPane, ManeuversPane, IdentificationPane, PlotsPane)

__all__ = ["PANES", "IdentificationPane", "ManeuversPane", "Pane", "ParametersPane", "PlotsPane"]
