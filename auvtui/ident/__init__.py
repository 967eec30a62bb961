"""Identification: equation error by regression (identify: each equation's fit and each
coefficient's verdict; equation: the prime data, regressors and targets of Eq. 7-9;
results; options; solvers, svr), the output-error refinement with its intervals
(refine, uncertainty).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "identify": ("identify", "fit_equation", "coefficient_result"),
        "options": ("IdentifyOptions", "DERIVATIVE_METHODS", "DESPIKE_MODES", "REFINE_METHODS"),
        "equation": ("PrimeData", "prime_data", "regressor_matrix", "targets", "vif"),
        "results": ("Identification", "CoefficientResult", "DofResult", "VERDICTS"),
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
