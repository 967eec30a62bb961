"""Evaluation of an identified model: validation by re-simulation and fit % (validate),
the ITTC maneuver figures (ittc) and the coefficients' sensitivity (sensitivity).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "validate": (
            "ValidationResult",
            "validate_log",
            "compare_models",
            "log_fit_table",
        ),
        "ittc": (
            "fit_percent",
            "zigzag_figures",
            "turning_figures",
        ),
        "sensitivity": (
            "SensitivityResult",
            "sensitivity",
        ),
    },
)
