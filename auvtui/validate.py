"""Validation: re-simulate maneuvers with the identified model and compare.

For each validation maneuver both models are simulated (in one compiled batch)
and compared by fit % (NRMSE, MATLAB ``compare`` style: 100 is perfect) on the
heading psi, yaw rate r, sway velocity v, roll rate p and the x-y track, plus
pitch theta and heave w for vertical maneuvers; and by the ITTC figures of the
maneuver (zigzag overshoots and times, turning-circle advance, transfer,
diameters) of both models side by side.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import threading
from typing import Sequence

from .errors import SimulationError
from .progress import ProgressCallback
from .ittc import fit_percent, track_fit_percent, turning_figures, zigzag_figures
from .maneuvers import Maneuver, TurningCircle, VerticalZigzag, Zigzag
from .simulate import SimResult, simulate_many
from .vehicle import Vehicle

FIT_SIGNALS = ("psi", "r", "v", "p", "theta", "w")


def ittc_figures(result: SimResult) -> dict:
    """The ITTC figures of a run, by maneuver type ({} for other maneuvers)."""
    m = result.maneuver
    if isinstance(m, VerticalZigzag):
        return zigzag_figures(result.t, result["theta"], result[f"cmd_{m.plane}"], m.switch).as_dict()
    if isinstance(m, Zigzag):
        return zigzag_figures(result.t, result["psi"], result["cmd_rudder"], m.switch).as_dict()
    if isinstance(m, TurningCircle):
        return turning_figures(result.t, result["x"], result["y"], result["psi"], result["r"],
                               result["v"], result.speed, result["cmd_rudder"], result.L).as_dict()
    return {}


def fit_table(reference: SimResult, other: SimResult) -> dict[str, float]:
    out = {name: fit_percent(reference[name], other[name]) for name in FIT_SIGNALS}
    out["track"] = track_fit_percent(reference["x"], reference["y"], other["x"], other["y"])
    return out


@dataclass
class ValidationResult:
    maneuver: str
    reference: SimResult
    identified: SimResult | None
    fit_pct: dict[str, float] = field(default_factory=dict)
    ittc_reference: dict = field(default_factory=dict)
    ittc_identified: dict = field(default_factory=dict)
    error: str | None = None


def compare_models(reference_vehicle: Vehicle, identified_vehicle: Vehicle,
                   maneuvers: Sequence[Maneuver], speed: float, dt: float,
                   progress: ProgressCallback | None = None,
                   cancel: threading.Event | None = None) -> list[ValidationResult]:
    """Simulate every maneuver with both models and compare them.

    Both models follow the command program built for the reference vehicle: the
    same deflections at the same times (a zigzag still switches on each model's
    own heading). A model whose control derivative has the wrong sign therefore
    turns the wrong way and shows it, instead of being handed the mirrored
    rudder its own sign would ask for."""
    programs = [m.program(reference_vehicle) for m in maneuvers]
    runs = [(reference_vehicle, m, speed, p) for m, p in zip(maneuvers, programs)] + \
           [(identified_vehicle, m, speed, p) for m, p in zip(maneuvers, programs)]
    sims = simulate_many(runs, dt=dt, progress=progress, cancel=cancel, errors="return")
    ref_runs, id_runs = sims[:len(maneuvers)], sims[len(maneuvers):]
    out = []
    for m, ref, ident in zip(maneuvers, ref_runs, id_runs):
        if isinstance(ref, SimulationError):
            raise ref  # the reference model itself cannot do this maneuver
        if isinstance(ident, SimulationError):
            out.append(ValidationResult(m.label(), ref, None, ittc_reference=ittc_figures(ref),
                                        error=f"identified model: {ident}"))
            continue
        out.append(ValidationResult(m.label(), ref, ident, fit_table(ref, ident), ittc_figures(ref),
                                    ittc_figures(ident)))
    return out
