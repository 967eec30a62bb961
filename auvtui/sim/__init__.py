"""Simulation: the compiled integrator of the model (simulate), the replay of a model on
a Record's own inputs (replay), the sensor model that turns a run into measured data
(measurement) and the numba cache keyed on the physics sources (jitcache).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "simulate": (
            "SimResult",
            "simulate",
            "simulate_many",
        ),
        "replay": (
            "replay",
            "replay_many",
        ),
        "measurement": (
            "MeasurementModel",
            "Outliers",
            "PRESETS",
            "CHANNELS",
            "measure",
        ),
        "jitcache": (
            "kernel_jit",
            "kernels_cached",
        ),
    },
)
