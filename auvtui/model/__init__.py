"""The vehicle model: the equations of motion and their terms (dynamics), the vehicle's
mass, geometry and coefficients (vehicle), the standard maneuvers as command programs
(maneuvers) and the time-step rules (timestep). Nothing here runs a simulation.

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "dynamics": (
            "STATES",
            "STATE_INDEX",
            "ACCELERATIONS",
            "SURFACES",
            "DOFS",
            "TERMS",
            "TERM_BY_NAME",
            "TERMS_BY_DOF",
            "ADDED_MASS",
            "state_rates",
            "regressors",
            "kinematics",
        ),
        "vehicle": (
            "Vehicle",
            "vehicle_from_dict",
            "mass_matrix_prime",
            "plausible_prime",
            "MAX_PRIME",
        ),
        "maneuvers": (
            "Maneuver",
            "Program",
            "Zigzag",
            "TurningCircle",
            "VerticalZigzag",
            "MANEUVER_TYPES",
            "maneuver_from_dict",
        ),
        "timestep": (
            "DEFAULT_DT",
            "MIN_DT",
            "MAX_DT",
            "speed_m_s",
            "check_steps",
        ),
    },
)
