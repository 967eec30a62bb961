"""Data as every later step sees it: the Record (uniform time grid, states, deflections,
surge, accelerations), its conditioning (unwrap, despike, noise floor) and its data
compatibility (sensor biases, scale factors and delays from the kinematics).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "record": (
            "Record",
            "RECORD_STATES",
            "RECORD_INDEX",
            "DEFLECTIONS",
            "is_measured",
            "sampled_at",
            "measured_instants",
            "SAMPLED_AT",
        ),
        "compat": (
            "Compatibility",
            "SensorParameter",
            "apply_compatibility",
            "estimate_compatibility",
            "shift_channels",
        ),
        "conditioning": (
            "despike",
            "noise_sigma",
        ),
        "order": (
            "median",
            "exceeds_quantile",
        ),
    },
)
