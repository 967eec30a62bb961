"""Output-error refinement of identified coefficients (the prediction-error method).

Equation error (Eq. 7-9) regresses differentiated, noisy states on noisy
regressors; with realistic sensor noise its estimates are biased. The output-error
method (Morelli and Klein, *Aircraft System Identification*; MATLAB's
``nlgreyest``) instead adjusts the coefficients theta until the model, flown on
the record's own inputs (:func:`auvtui.sim.replay.replay_many`: the logged surge u(t)
and deflections), reproduces the measured outputs::

    minimise  sum over records, windows w, channels c, samples k of
              ((y_c,k - y_sim_c,k(theta)) / sigma_c)^2          c in psi r v p phi theta q w

* theta: the *free* coefficients (prime units), started at the equation-error
  estimate; every other coefficient stays at the prior (the session's vehicle);
  bounds theta0 +- ``bound_factor`` x max(|theta0|, |prior|, floor), signs free;
* multiple shooting: each record is cut into windows of ``window_s`` seconds, each
  flown from its own smoothed measured state, so a long record's cost stays
  well-shaped and one bad stretch cannot throw the whole fit;
* sigma_c: given (the measurement preset), or estimated from the data (scaled MAD
  of second differences, which a smooth signal hardly feeds at these rates);
* solver: ``scipy.optimize.least_squares(method="trf", x_scale="jac")``; the
  Jacobian is one batch of p forward-perturbed coefficient sets per evaluation
  (the nominal run is shared with the residual evaluation), flown in parallel;
* uncertainty: :func:`auvtui.ident.uncertainty.sandwich` on the final weighted
  Jacobian and residuals, per (window, channel) block: the white-residual
  Cramer-Rao bound corrected for the residuals' colour, with the residual
  autocorrelation up to ``correlation_s`` (10 s: the slow part of the residual, e.g.
  the response to noisy logged deflections, lives at the vehicle's time constants;
  a lag picked from the first fall of the autocorrelation sees only the white
  measurement noise and left the intervals too narrow);
* free coefficients whose 95 % interval includes zero or is wider than the value
  are then put back at the prior and the rest refitted once (``prune``): their
  estimate and interval are still reported.

It sees only :class:`~auvtui.data.record.Record` objects, so simulated and logged
training data are treated alike. ``progress(fraction, message)`` is called and
``cancel`` (a ``threading.Event``) checked at every model evaluation.
"""

from ... import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "options": ("CHANNELS", "RefineOptions", "START_STATES"),
        "windows": (
            "Window",
            "channel_sigmas",
            "estimate_sigma",
            "input_noise_sigmas",
            "make_windows",
            "smoothed_inputs",
        ),
        "blas": ("openblas_handles", "single_threaded_blas"),
        "solver": (
            "RefineResult",
            "free_coefficients",
            "monte_carlo",
            "monte_carlo_tasks",
            "moved_surfaces",
            "refine",
            "refine_identification",
        ),
    },
)
