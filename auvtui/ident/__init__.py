"""Identification: equation error by regression (identify, solvers, svr), the
output-error refinement with its intervals (refine, uncertainty).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "identify": (
            "identify",
            "Identification",
            "IdentifyOptions",
            "DERIVATIVE_METHODS",
            "DESPIKE_MODES",
            "REFINE_METHODS",
        ),
        "solvers": (
            "SOLVERS",
            "fit_linear",
        ),
        "refine": (
            "refine",
            "refine_identification",
            "RefineOptions",
            "RefineResult",
            "monte_carlo",
        ),
        "uncertainty": ("Uncertainty",),
    },
)
