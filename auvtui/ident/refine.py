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

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import math
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

from ..model import dynamics
from ..sim import replay as _replay_module
from ..model.dynamics import DOFS, TERM_BY_NAME
from ..data.conditioning import noise_sigma
from ..errors import Cancelled, InputError
from ..sim.jitcache import kernel_jit
from ..progress import ProgressCallback, emit
from ..data.record import RECORD_INDEX, Record
from ..sim.replay import _params, _replay, replay_many
from .uncertainty import Uncertainty, ci95, interval_verdict, precision_verdict, sandwich
from ..model.vehicle import plausible_prime

Progress = ProgressCallback
#: output channels compared, in this order
CHANNELS: tuple[str, ...] = ("psi", "r", "v", "p", "phi", "theta", "q", "w")
MAX_RESTARTS = 3  # refits with the window starts corrected again
DIVERGED_RESIDUAL = 1e3  # weighted residual given to samples after a divergence


@dataclass(frozen=True)
class RefineOptions:
    """Settings of the output-error fit (the defaults serve 5 Hz .. 100 Hz records)."""

    window_s: float = 30.0  # multiple-shooting window length
    smooth_s: float = 0.5  # savgol window for the window start states
    bound_factor: float = 4.0
    max_nfev: int = 15  # per fit
    ftol: float = 1e-6
    xtol: float = 1e-6
    gtol: float = 1e-8
    rel_step: float = 1e-6  # forward-difference step, relative
    block_s: float = 0.1  # residual rows are block means over about this (s)
    correlation_s: float = 10.0  # residual autocorrelation used up to this lag (s)
    prune: bool = True  # the second fit puts uninformative coefficients at the prior
    intervals: bool = True  # False: the values only, stderr NaN (the Monte Carlo refits)
    channels: tuple[str, ...] = CHANNELS


@dataclass
class Window:
    record: Record
    x0: np.ndarray
    y: np.ndarray  # (m, n_channels) measured outputs (NaN: absent)
    weight: np.ndarray  # (n_channels,) 1 / sigma_c
    label: str


@dataclass
class RefineResult:
    """What the refinement did. ``values``: every free coefficient's estimate
    (prime); ``model_values``: the coefficients the refined model uses (pruned
    ones back at the prior); ``stderr`` / ``ci95`` per free coefficient."""

    free: tuple[str, ...]
    start: dict[str, float]
    values: dict[str, float]
    model_values: dict[str, float]
    stderr: dict[str, float]
    stderr_white: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    verdict: dict[str, str]
    pruned: tuple[str, ...]
    sigmas: dict[str, float]
    sigma_source: dict[str, str]
    cost_start: float
    cost: float
    n_residuals: int
    n_windows: int
    nfev: int
    njev: int
    max_lag: int
    status: str
    seconds: float
    residual_rms: dict[str, float] = field(default_factory=dict)
    monte_carlo: dict | None = None  # see monte_carlo()
    input_sigmas: dict[str, float] = field(default_factory=dict)  # dr, ds, db noise used

    @property
    def normalized_cost(self) -> float:
        """cost / (N/2): about 1 at the noise floor when sigma_c are right."""
        return self.cost / (0.5 * self.n_residuals) if self.n_residuals else math.nan


# ---- data preparation --------------------------------------------------------------------


def estimate_sigma(y: np.ndarray) -> float:
    """White-noise standard deviation of a sampled signal (:func:`auvtui.data.conditioning.noise_sigma`,
    the MAD of its second differences); NaN for fewer than 5 finite samples."""
    y = np.asarray(y, float)
    return noise_sigma(y) if np.count_nonzero(np.isfinite(y)) >= 5 else math.nan


def channel_sigmas(
    records: Sequence[Record], channels: Sequence[str], given: Mapping[str, float] | None = None
) -> tuple[dict[str, float], dict[str, str]]:
    """sigma_c per channel: ``given[c]`` when > 0, else estimated from all records
    (median over records), floored at 1e-6 of the channel's RMS (noise-free data)."""
    given = dict(given or {})
    sig: dict[str, float] = {}
    src: dict[str, str] = {}
    for c in channels:
        if given.get(c, 0.0) > 0.0:
            sig[c] = float(given[c])
            src[c] = "given"
            continue
        ests = [estimate_sigma(r[c]) for r in records if r.has(c)]
        ests = [e for e in ests if math.isfinite(e)]
        rms = [float(np.sqrt(np.nanmean(np.asarray(r[c], float) ** 2))) for r in records if r.has(c)]
        floor = 1e-6 * max([x for x in rms if math.isfinite(x)] + [1e-6])
        sig[c] = max(float(np.median(ests)) if ests else floor, floor)
        src[c] = "estimated"
    return sig, src


def _smoothed_states(record: Record, smooth_s: float) -> np.ndarray:
    """The record's states smoothed (savgol, order 3) for window start states; NaN -> 0."""
    X = np.array(record.states, dtype=float)
    win = round(smooth_s / record.dt) | 1
    if win >= 5 and record.n > win:
        ok = np.all(np.isfinite(X), axis=0)
        X[:, ok] = savgol_filter(X[:, ok], win, 3, axis=0, mode="interp")
    X[~np.isfinite(X)] = 0.0
    return X


INPUT_NOISE_FLOOR = {"u": 1e-4, "dr": 1e-5, "ds": 1e-5, "db": 1e-5}  # below: taken as clean


def smoothed_inputs(record: Record, smooth_s: float, given: Mapping[str, float] | None = None) -> Record:
    """The record with its noisy inputs (u, dr, ds, db) smoothed (savgol, order 3,
    ``smooth_s``): the model is flown on them, and white noise on an input is an error
    in the variables that biases output error. An input is noisy when its given sigma
    is > 0, else when its estimated noise (:func:`estimate_sigma`) is above
    :data:`INPUT_NOISE_FLOOR`; clean inputs are left exactly as they are."""
    given = dict(given or {})
    win = max(round(smooth_s / record.dt) | 1, 5)
    if record.n <= win:
        return record
    u = np.array(record.u, dtype=float)
    D = np.array(record.deflections, dtype=float)
    changed = False
    for name in ("u", "dr", "ds", "db"):
        x = u if name == "u" else D[:, ("dr", "ds", "db").index(name)]
        if not np.all(np.isfinite(x)):
            continue
        noisy = given.get(name, 0.0) > 0 if name in given else estimate_sigma(x) > INPUT_NOISE_FLOOR[name]
        if noisy:
            x[:] = savgol_filter(x, win, 3, mode="interp")
            changed = True
    return dataclasses.replace(record, u=u, deflections=D) if changed else record


def input_noise_sigmas(records: Sequence[Record], given: Mapping[str, float] | None = None) -> np.ndarray:
    """Noise std of the logged deflections dr, ds, db: given (> 0), else estimated
    (median over records), 0 when below :data:`INPUT_NOISE_FLOOR` (clean inputs)."""
    given = dict(given or {})
    out = np.zeros(3)
    for j, name in enumerate(("dr", "ds", "db")):
        if name in given:
            out[j] = max(float(given[name]), 0.0)
            continue
        ests = [estimate_sigma(r[name]) for r in records]
        ests = [e for e in ests if math.isfinite(e)]
        est = float(np.median(ests)) if ests else 0.0
        out[j] = est if est > INPUT_NOISE_FLOOR[name] else 0.0
    return out


def make_windows(
    records: Sequence[Record],
    sigmas: Mapping[str, float],
    options: RefineOptions,
    input_sigmas: Mapping[str, float] | None = None,
) -> list[Window]:
    """Cut each record into shooting windows of about ``window_s`` (the last one
    takes a short tail), each with its smoothed start state."""
    out: list[Window] = []
    weight = np.array([1.0 / sigmas[c] for c in options.channels])
    cols = [RECORD_INDEX[c] for c in options.channels]
    for rec in records:
        rec = smoothed_inputs(rec, options.smooth_s, input_sigmas)
        n = rec.n
        m = max(round(options.window_s / rec.dt), 10)
        starts = list(range(0, max(n - 1, 1), m))
        if len(starts) > 1 and n - starts[-1] < m // 2:
            starts.pop()
        smooth = _smoothed_states(rec, options.smooth_s)
        Y = np.array(rec.states[:, cols], dtype=float)
        for j, c in enumerate(options.channels):
            if not rec.has(c):
                Y[:, j] = np.nan
        for k, s in enumerate(starts):
            e = starts[k + 1] + 1 if k + 1 < len(starts) else n
            if e - s < 3:
                continue
            sub = rec.slice(s, e, label=f"{rec.label} [{rec.t[s]:.1f}, {rec.t[e - 1]:.1f}] s")
            out.append(Window(sub, smooth[s].copy(), Y[s:e], weight, sub.label))
    if not out:
        raise InputError(
            "no training record is long enough for output-error refinement",
            field="identification.refine",
            allowed="records of at least 3 samples",
        )
    return out


# ---- BLAS threads --------------------------------------------------------------------------

_BLAS_LOCK = threading.Lock()
_BLAS_DEPTH = 0
_BLAS_SAVED: list[tuple[Callable[[int], Any], int]] = []


def _openblas_handles() -> list[tuple[Callable[[int], Any], Callable[[], int]]]:
    """(set, get) thread-count functions of every OpenBLAS loaded in this process (numpy
    and scipy each bring their own), found in /proc/self/maps; [] elsewhere."""
    if not sys.platform.startswith("linux"):
        return []
    paths: list[str] = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as f:
            for line in f:
                name = line.rstrip("\n").split(maxsplit=5)[-1]
                if "openblas" in name.rsplit("/", 1)[-1].lower() and name not in paths:
                    paths.append(name)
    except OSError:
        return []
    out: list[tuple[Callable[[int], Any], Callable[[], int]]] = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix, suffix in (("scipy_", "64_"), ("scipy_", ""), ("", "64_"), ("", "")):
            setter = getattr(lib, f"{prefix}openblas_set_num_threads{suffix}", None)
            getter = getattr(lib, f"{prefix}openblas_get_num_threads{suffix}", None)
            if setter is not None and getter is not None:
                getter.restype = ctypes.c_int
                setter.argtypes = [ctypes.c_int]
                out.append((setter, getter))
                break
    return out


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread. The refinement alternates parallel
    numba kernels (both cores) with BLAS calls on tall matrices (61,000 x 31 at 50 Hz);
    multi-threaded BLAS on the shared 2-core machine then waits for a busy core at every
    call: measured 26 s wall with the default threads against 10 s with one."""
    global _BLAS_DEPTH
    with _BLAS_LOCK:
        if _BLAS_DEPTH == 0:
            _BLAS_SAVED.clear()
            for setter, getter in _openblas_handles():
                _BLAS_SAVED.append((setter, int(getter())))
                setter(1)
        _BLAS_DEPTH += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS_DEPTH -= 1
            if _BLAS_DEPTH == 0:
                for setter, n in _BLAS_SAVED:
                    setter(n)
                _BLAS_SAVED.clear()


# ---- the fit -------------------------------------------------------------------------

#: the states whose window-start values are estimated along (x, y, z feed no output)
START_STATES: tuple[str, ...] = ("v", "w", "p", "q", "r", "phi", "theta", "psi")


# the kernel inlines replay.py and dynamics.py: its disk cache follows all three files
_njit = kernel_jit(__file__, _replay_module, dynamics)


@_njit(parallel=True)
def _fly_jobs(job_win, job_par, X0, off, dts, urefs, U, D, C, minv, phys, servo, out_off, X):
    """Replay job j: window ``job_win[j]`` (samples off[w]:off[w+1] of U, D) with
    coefficient set ``job_par[j]`` from ``X0[j]`` into X[out_off[j]:...]. One
    parallel call for every (window, coefficient set, start state) of an evaluation."""
    for j in numba.prange(job_win.shape[0]):
        w = job_win[j]
        a, b = off[w], off[w + 1]
        p = job_par[j]
        o = out_off[j]
        _replay(X0[j], dts[w], U[a:b], D[a:b], C[p], minv[p], phys[p], servo[p], urefs[w], X[o : o + (b - a)])


@_njit(parallel=True)
def _residual_rows(X, out_off, n_win, fine_off, blk_w, blk_s, blk_e, ymeas, finite, count, weight, cols, R):
    """Block-mean weighted residual rows R[s, b * C + c] of flight set s (jobs s * n_win + w
    in X at out_off): sqrt(n_b) / sigma_c x mean over block b of (y - y_sim) on channel c,
    samples without a measurement left out, a diverged sample counted as
    DIVERGED_RESIDUAL sigma_c."""
    nb = blk_w.shape[0]
    nc = cols.shape[0]
    for jb in numba.prange(R.shape[0] * nb):
        s = jb // nb
        b = jb - s * nb
        w = blk_w[b]
        base = out_off[s * n_win + w] - fine_off[w]
        for c in range(nc):
            col = cols[c]
            acc = 0.0
            for i in range(blk_s[b], blk_e[b]):
                if finite[i, c]:
                    e = ymeas[i, c] - X[base + i, col]
                    if not np.isfinite(e):
                        e = DIVERGED_RESIDUAL / weight[c]
                    acc += e
            R[s, b * nc + c] = acc / np.sqrt(count[b, c]) * weight[c] if count[b, c] > 0 else 0.0


@_njit(parallel=True)
def _difference_rows(X, out_off, n_win, blk_w, blk_i0, blk_a, rootn, weight, cols, h, J):
    """Rows of d(residual) / d(parameter k) from a coarse-grid flight: set 0 nominal, set
    k + 1 with parameter k moved by h[k] (jobs s * n_win + w in X at out_off). The change
    is interpolated at the block centre (local coarse sample blk_i0[b] + blk_a[b]); row
    b * C + c of column k is minus it, times sqrt(n_b) / sigma_c, 0 when not finite."""
    nb = blk_w.shape[0]
    nc = cols.shape[0]
    for b in numba.prange(nb):
        w = blk_w[b]
        a = blk_a[b]
        o0 = out_off[w] + blk_i0[b]
        for k in range(h.shape[0]):
            o1 = out_off[(k + 1) * n_win + w] + blk_i0[b]
            for c in range(nc):
                col = cols[c]
                d = (1.0 - a) * (X[o1, col] - X[o0, col]) + a * (X[o1 + 1, col] - X[o0 + 1, col])
                v = -d / h[k] * rootn[b, c] * weight[c]
                J[b * nc + c, k] = v if np.isfinite(v) else 0.0


class _Grid:
    """The windows' inputs concatenated (optionally every ``step``-th sample), for _fly_jobs."""

    def __init__(self, windows: Sequence[Window], step: int = 1):
        self.step = step
        idx = [np.arange(0, w.y.shape[0], step) for w in windows]
        self.idx = idx
        self.lengths = np.array([len(i) for i in idx], dtype=np.int64)
        self.off = np.concatenate([[0], np.cumsum(self.lengths)]).astype(np.int64)
        self.U = np.ascontiguousarray(np.concatenate([w.record.u[i] for w, i in zip(windows, idx)]))
        self.D = np.ascontiguousarray(
            np.concatenate([np.nan_to_num(w.record.deflections[i], nan=0.0) for w, i in zip(windows, idx)])
        )
        self.dts = np.array([w.record.dt * step for w in windows])
        self.urefs = np.array([float(np.mean(w.record.u)) for w in windows])

    def repeated(self, k: int, D: np.ndarray) -> "_Grid":
        """The grid's windows ``k`` times over (window j of copy i is window i W + j), with
        the inputs ``D`` (k x samples, 3): one flight for k input variants."""
        out = object.__new__(_Grid)
        out.step = self.step
        out.idx = self.idx * k
        out.lengths = np.tile(self.lengths, k)
        out.off = np.concatenate([[0], np.cumsum(out.lengths)]).astype(np.int64)
        out.U = np.ascontiguousarray(np.tile(self.U, k))
        out.D = np.ascontiguousarray(D)
        out.dts = np.tile(self.dts, k)
        out.urefs = np.tile(self.urefs, k)
        return out


class _Problem:
    """Output-error residuals and their Jacobian over all shooting windows.

    Residual rows are *block means*: each window's samples are taken in blocks of
    ``block`` consecutive samples (about ``block_s`` seconds) and a row is
    sqrt(n_b) x mean over the block of (y - y_sim) / sigma_c. For white noise a row
    is again N(0, 1), and the information lost is only the signal's variation
    inside a block, which the vehicle's slow dynamics hardly have at 0.1 s; the
    fit then works on 5x fewer rows at 50 Hz (none are merged at 10 Hz).
    The Jacobian's replays run on the coarse grid of every ``block``-th sample
    and are interpolated to the block centres; so do the start-state sensitivities.

    Window start states: the smoothed measured state ``x0`` plus a correction that
    is eliminated by linear least squares (variable projection): with S_w the
    sensitivity of window w's rows to its 8 start states, the residual used is
    (I - Q_w Q_w^T) r_w (Q_w an orthonormal basis of S_w), i.e. the cost minimised
    over the start states to first order; the Jacobian is projected alike."""

    def __init__(
        self,
        prior,
        free: Sequence[str],
        windows: Sequence[Window],
        options: RefineOptions,
        progress: Progress | None,
        cancel,
        frac: tuple[float, float],
        title: str,
        block: int = 1,
    ):
        self.prior = prior
        self.free = tuple(free)
        self.windows = windows
        self.options = options
        self.progress = progress
        self.cancel = cancel
        self.frac = frac
        self.title = title
        self.nfev = 0
        self.njev = 0
        self._cache: tuple[bytes, np.ndarray] | None = None
        self._jcache: tuple[bytes, np.ndarray] | None = None
        self.cols = np.array([RECORD_INDEX[c] for c in options.channels], dtype=np.int64)
        self.block = block
        self.fine = _Grid(windows, 1)
        self.coarse = _Grid(windows, block) if block > 1 else self.fine
        nch = len(options.channels)
        Y = np.concatenate([w.y for w in windows])  # (Nf, C)
        finite = np.isfinite(Y)
        self.ymeas = np.ascontiguousarray(np.where(finite, Y, 0.0))
        self.finite = np.ascontiguousarray(finite)
        self.weight = np.ascontiguousarray(windows[0].weight, dtype=float)
        starts, blk_w, blk_i0, blk_a, row_off = [], [], [], [], [0]
        for w, win in enumerate(windows):
            m = win.y.shape[0]
            fa = int(self.fine.off[w])
            n_c = int(self.coarse.lengths[w])
            bs = np.arange(0, m, block)
            nb = np.minimum(bs + block, m) - bs
            starts.append(fa + bs)
            pos = (bs + 0.5 * (nb - 1)) / block
            i0 = np.minimum(np.floor(pos).astype(np.int64), n_c - 2)
            blk_w.append(np.full(len(bs), w, dtype=np.int64))
            blk_i0.append(i0)
            blk_a.append(pos - i0)
            row_off.append(row_off[-1] + len(bs) * nch)
        self.starts = np.concatenate(starts).astype(np.int64)
        self.ends = np.append(self.starts[1:], len(Y)).astype(np.int64)
        self.blk_w = np.concatenate(blk_w)
        self.blk_i0 = np.concatenate(blk_i0).astype(np.int64)
        self.blk_a = np.concatenate(blk_a).astype(float)
        self.row_off = np.array(row_off)
        # samples with a measurement per (block, channel)
        self.count = np.ascontiguousarray(np.add.reduceat(finite.astype(float), self.starts, axis=0))
        self.rootn = np.sqrt(self.count)
        self.rows = int(self.row_off[-1])
        self.n_samples = int(finite.sum())
        C0, self.minv, self.phys, self.servo = _params(prior, 1.0)
        self.C0 = C0.copy()
        self.slot = []
        self.unit = np.zeros(len(self.free))
        for j, name in enumerate(self.free):
            term = TERM_BY_NAME[name]
            self.slot.append((DOFS.index(term.dof), term.index))
            self.unit[j] = prior.scale(term.length_power)
            self.C0[DOFS.index(term.dof), term.index] = 0.0
        self.x0 = np.stack([w.x0 for w in windows])
        sig = dict(zip(options.channels, 1.0 / np.asarray(self.weight)))
        self.start_limit = np.array([5.0 * sig.get(s, 0.0) for s in START_STATES])
        self.Q: list[np.ndarray] | None = None
        self.scale = np.ones(len(self.free))

    # -- coefficient sets and replays --
    def _C(self, thetas: np.ndarray) -> np.ndarray:
        C = np.repeat(self.C0[None], len(thetas), axis=0)
        for j, (d, k) in enumerate(self.slot):
            C[:, d, k] = thetas[:, j] * self.unit[j]
        return C

    def _fly_raw(
        self, grid: _Grid, thetas: np.ndarray, x0s: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Fly every coefficient set of ``thetas`` (P, p) on every window of ``grid``, or
        with ``x0s`` (K, W', 11) K start-state variants with set 0 (W' = the grid's windows).
        Returns (states (samples, 11), offset of job s * W' + w, number of sets)."""
        thetas = np.atleast_2d(thetas)
        P = len(thetas)
        W = len(grid.lengths)
        C = self._C(thetas)
        minv = np.repeat(self.minv[None], P, axis=0)
        phys = np.repeat(self.phys[None], P, axis=0)
        servo = np.repeat(self.servo[None], P, axis=0)
        if x0s is None:
            sets = P
            job_win = np.tile(np.arange(W, dtype=np.int64), P)
            job_par = np.repeat(np.arange(P, dtype=np.int64), W)
            X0 = np.tile(self.x0, (P * W // len(self.x0), 1))
        else:
            sets = len(x0s)
            job_win = np.tile(np.arange(W, dtype=np.int64), sets)
            job_par = np.zeros(sets * W, dtype=np.int64)
            X0 = x0s.reshape(sets * W, -1)
        lengths = grid.lengths[job_win]
        out_off = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
        X = np.empty((int(out_off[-1]), 11))
        _fly_jobs(
            job_win,
            job_par,
            np.ascontiguousarray(X0),
            grid.off,
            grid.dts,
            grid.urefs,
            grid.U,
            grid.D,
            np.ascontiguousarray(C),
            minv,
            phys,
            servo,
            out_off,
            X,
        )
        return X, out_off, sets

    def _fly(self, grid: _Grid, thetas: np.ndarray) -> np.ndarray:
        """Output channels (P, samples, C) of every coefficient set on every window of ``grid``."""
        X, _, sets = self._fly_raw(grid, thetas)
        return X[:, self.cols].reshape(sets, -1, len(self.cols))

    def _rows(self, X: np.ndarray, out_off: np.ndarray, sets: int, n_win: int | None = None) -> np.ndarray:
        """Block-mean weighted residual rows (sets, rows) of a fine-grid flight."""
        R = np.empty((sets, self.rows))
        _residual_rows(
            X,
            out_off,
            len(self.windows) if n_win is None else n_win,
            self.fine.off,
            self.blk_w,
            self.starts,
            self.ends,
            self.ymeas,
            self.finite,
            self.count,
            self.weight,
            self.cols,
            R,
        )
        return R

    def _drows(self, X: np.ndarray, out_off: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Rows (rows, len(h)) of d(residual) from a coarse-grid flight of 1 + len(h) sets."""
        J = np.empty((self.rows, len(h)))
        _difference_rows(
            X,
            out_off,
            len(self.windows),
            self.blk_w,
            self.blk_i0,
            self.blk_a,
            self.rootn,
            self.weight,
            self.cols,
            np.ascontiguousarray(h, dtype=float),
            J,
        )
        return J

    def _project(self, r: np.ndarray) -> np.ndarray:
        """(I - Q Q^T) per window on the first axis of r (rows, ...), in place."""
        if self.Q is None:
            return r
        for w, Q in enumerate(self.Q):
            a, b = self.row_off[w], self.row_off[w + 1]
            seg = r[a:b]
            seg -= Q @ (Q.T @ seg)
        return r

    def _tick(self, what: str) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise Cancelled("refinement cancelled")
        lo, hi = self.frac
        f = min(1.0, (self.nfev + self.njev) / max(2 * self.options.max_nfev, 1))
        emit(self.progress, "refine", lo + (hi - lo) * f, f"{self.title}: {what}")

    def raw_residuals(self, theta: np.ndarray) -> np.ndarray:
        return self._rows(*self._fly_raw(self.fine, np.asarray(theta, float)[None]))[0]

    # -- start states --
    def start_sensitivity(self, theta: np.ndarray, update: bool) -> None:
        """S_w at ``theta`` and the projections Q_w for the fit; with ``update`` the
        window starts first move by their linear least-squares correction, clipped to
        5 sigma of each measured state's noise (a start state is measured: it cannot be
        far off; an unclipped correction at a poor theta would soak up the
        coefficients' error)."""
        self._tick("start-state sensitivities")
        idx = [RECORD_INDEX[s] for s in START_STATES]
        h = 1e-6
        for attempt in range(2 if update else 1):
            variants = np.repeat(self.x0[None], len(idx) + 1, axis=0)
            for i, k in enumerate(idx):
                variants[i + 1, :, k] += h
            S = self._drows(*self._fly_raw(self.coarse, theta[None], variants)[:2], np.full(len(idx), h))
            if attempt == 1 or not update:
                break
            base = self.raw_residuals(theta)
            for w in range(len(self.windows)):
                a, b = self.row_off[w], self.row_off[w + 1]
                delta, *_ = np.linalg.lstsq(S[a:b], -base[a:b], rcond=None)
                self.x0[w, idx] += np.clip(delta, -self.start_limit, self.start_limit)
        self.Q = []
        for w in range(len(self.windows)):
            a, b = self.row_off[w], self.row_off[w + 1]
            q, rr = np.linalg.qr(S[a:b])
            dg = np.abs(np.diag(rr))
            keep = dg > 1e-10 * max(dg.max(), 1e-300)
            self.Q.append(np.ascontiguousarray(q[:, keep]))
        self._cache = None
        self._jcache = None

    # -- least_squares callbacks --
    def residuals(self, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, float)
        key = theta.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1]
        self._tick(f"evaluation {self.nfev + 1}")
        self.nfev += 1
        r = self._project(self.raw_residuals(theta))
        self._cache = (key, r)
        return r

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        theta = np.asarray(theta, float)
        key = theta.tobytes()
        if self._jcache is not None and self._jcache[0] == key:
            return self._jcache[1]  # least_squares' last Jacobian, asked again for the intervals
        self._tick(f"Jacobian {self.njev + 1} ({len(theta)} coefficient sets)")
        self.njev += 1
        h = self.options.rel_step * np.maximum(np.abs(theta), self.scale)
        sets = np.repeat(theta[None], len(theta) + 1, axis=0)
        sets[1:] += np.diag(h)
        X, out_off, _ = self._fly_raw(self.coarse, sets)
        J = self._project(self._drows(X, out_off, h))
        self._jcache = (key, J)
        return J

    def input_noise_covariance(
        self,
        theta: np.ndarray,
        J: np.ndarray,
        input_sigma: np.ndarray,
        smooth_s: float,
        draws: int = 8,
        seed: int = 0,
    ) -> np.ndarray:
        """Covariance the noise on the logged deflections adds (errors in variables):
        ``draws`` fresh noise realisations of std ``input_sigma`` (dr, ds, db), smoothed
        as the inputs were, are added to the inputs; each moves the residuals by dr_k and,
        to first order, the estimate by (J^T J)^-1 J^T dr_k. The residual-based
        covariance misses this part: the response to input noise looks like the
        coefficients' own sensitivities. The draws are flown in one parallel call."""
        p = len(theta)
        if not np.any(input_sigma > 0):
            return np.zeros((p, p))
        rng = np.random.default_rng(seed)
        base = self.residuals(theta)
        A = J.T @ J
        d = np.sqrt(np.maximum(np.diag(A), 1e-300))
        Ainv = np.linalg.pinv(A / np.outer(d, d), rcond=1e-13, hermitian=True) / np.outer(d, d)
        self._tick("input-noise propagation")
        Ds = []
        for _ in range(draws):
            D = self.fine.D.copy()
            for w in range(len(self.windows)):
                a, b = self.fine.off[w], self.fine.off[w + 1]
                n = rng.normal(size=(b - a, 3)) * input_sigma[None, :]
                win = max(round(smooth_s / self.windows[w].record.dt) | 1, 5)
                if b - a > win:
                    n = savgol_filter(n, win, 3, axis=0, mode="interp")
                D[a:b] += n
            Ds.append(D)
        W = len(self.windows)
        grid = self.fine.repeated(draws, np.concatenate(Ds))
        X, out_off, _ = self._fly_raw(grid, np.asarray(theta, float)[None])
        # the flight is one set over draws x W windows: rows of draw k are those of jobs k W + w
        R = self._rows(X, out_off, draws, W)
        steps = [Ainv @ (J.T @ (self._project(R[k]) - base)) for k in range(draws)]
        S = np.array(steps)
        return S.T @ S / draws

    def blocks(self, theta: np.ndarray, J: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(residual rows, Jacobian rows) per window and channel."""
        r = self.residuals(theta)
        nch = len(self.options.channels)
        out = []
        for w in range(len(self.windows)):
            a, b = self.row_off[w], self.row_off[w + 1]
            rr = r[a:b].reshape(-1, nch)
            JJ = J[a:b].reshape(rr.shape[0], nch, -1)
            cnt = self.count[(a // nch) : (b // nch)]
            for c in range(nch):
                ok = cnt[:, c] > 0
                if ok.sum() >= 2:
                    out.append((rr[ok, c], JJ[ok, c, :]))
        return out


def _no_intervals(p: int, lag: int) -> Uncertainty:
    nan = np.full(p, math.nan)
    return Uncertainty(nan, nan.copy(), np.full((p, p), math.nan), lag)


def _bounds(start: np.ndarray, prior: np.ndarray, factor: float) -> tuple[np.ndarray, np.ndarray]:
    span = factor * np.maximum(np.maximum(np.abs(start), np.abs(prior)), 1e-5)
    return start - span, start + span


def _solve(problem: _Problem, theta0: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    opts = problem.options
    theta0 = np.clip(theta0, lo + 1e-12 * (hi - lo), hi - 1e-12 * (hi - lo))
    return least_squares(
        problem.residuals,
        theta0,
        jac=problem.jacobian,
        bounds=(lo, hi),
        method="trf",
        x_scale="jac",
        ftol=opts.ftol,
        xtol=opts.xtol,
        gtol=opts.gtol,
        max_nfev=opts.max_nfev,
    )


def refine(
    records: Sequence[Record],
    prior,
    start: Mapping[str, float],
    free: Sequence[str],
    sigmas: Mapping[str, float] | None = None,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel=None,
) -> RefineResult:
    """Refine the coefficients ``free`` (prime) by output error on ``records``.

    ``prior`` is the vehicle supplying everything else (known terms, and the value
    of every coefficient not freed); ``start`` the starting values (the
    equation-error estimate); ``sigmas`` per-channel noise standard deviations
    (SI; missing ones estimated from the data)."""
    with single_threaded_blas():
        return _refine(records, prior, start, free, sigmas, options, progress, cancel)


def _refine(records, prior, start, free, sigmas, options, progress, cancel) -> RefineResult:
    started = time.perf_counter()
    free = tuple(free)
    if not free:
        raise InputError(
            "no coefficient to refine",
            field="identification.refine",
            allowed="training data that makes some coefficient identifiable",
        )
    sig, src = channel_sigmas(records, options.channels, sigmas)
    windows = make_windows(records, sig, options, sigmas)
    dt = min(r.dt for r in records)
    block = max(1, round(options.block_s / dt))
    theta_start = np.array([float(start.get(k, prior.coefficients[k])) for k in free])
    theta_prior = np.array([float(prior.coefficients[k]) for k in free])
    lo, hi = _bounds(theta_start, theta_prior, options.bound_factor)
    problem = _Problem(
        prior,
        free,
        windows,
        options,
        progress,
        cancel,
        (0.0, 0.6),
        f"output-error refinement of {len(free)} coefficients",
        block,
    )
    problem.scale = np.maximum(np.abs(theta_start), 1e-8)
    cost_start = 0.5 * float(np.sum(problem.raw_residuals(theta_start) ** 2))
    problem.start_sensitivity(theta_start, update=False)
    sol = _solve(problem, theta_start, lo, hi)
    theta = sol.x
    J = problem.jacobian(theta)
    lag = max(2, round(options.correlation_s / (block * dt)))
    # the first fit's intervals decide the pruning (and are reported for the pruned ones)
    needed = options.intervals or options.prune
    unc = sandwich(problem.blocks(theta, J), max_lag=lag) if needed else _no_intervals(len(free), lag)
    verdict = {k: interval_verdict(float(v), float(s)) for k, v, s in zip(free, theta, unc.stderr)}
    pruned = tuple(k for k in free if verdict[k]) if options.prune else ()
    keep = tuple(k for k in free if k not in pruned) or free
    if len(keep) == len(free):
        pruned = ()
    # second fit: the window starts corrected at the first fit's theta, the uninformative
    # coefficients back at the prior
    idx = [free.index(k) for k in keep]
    sub = _Problem(
        prior,
        keep,
        windows,
        options,
        progress,
        cancel,
        (0.6, 1.0),
        f"refit of {len(keep)} coefficients" + (f" ({len(pruned)} at the prior)" if pruned else ""),
        block,
    )
    sub.scale = problem.scale[idx]
    sub.x0 = problem.x0.copy()
    start2 = theta[idx].copy()
    if pruned:
        start2 = np.clip(start2, lo[idx], hi[idx])
    sub.start_sensitivity(start2, update=True)
    sol2 = _solve(sub, start2, lo[idx], hi[idx])
    # the window starts were corrected at the first fit's theta: where that was far off
    # (a poor equation-error start), correct them again at the refit and refit, while the
    # cost still drops by more than a unit (a 1-sigma change of one coefficient)
    for _ in range(MAX_RESTARTS):
        before = 0.5 * float(np.sum(sub.residuals(sol2.x) ** 2))
        saved_x0 = sub.x0.copy()
        sub.start_sensitivity(sol2.x, update=True)
        again = _solve(sub, sol2.x, lo[idx], hi[idx])
        after = 0.5 * float(np.sum(sub.residuals(again.x) ** 2))
        if after < before:
            sol2 = again
        else:
            sub.x0 = saved_x0
            sub.start_sensitivity(sol2.x, update=False)
            break
        if before - after < 1.0:
            break
    J2 = sub.jacobian(sol2.x)
    unc2 = (
        sandwich(sub.blocks(sol2.x, J2), max_lag=lag) if options.intervals else _no_intervals(len(keep), lag)
    )
    in_sig = input_noise_sigmas(records, sigmas)
    input_sigmas = dict(zip(("dr", "ds", "db"), map(float, in_sig)))
    if np.any(in_sig > 0) and options.intervals:
        extra = sub.input_noise_covariance(sol2.x, J2, in_sig, options.smooth_s)
        cov = unc2.covariance + extra
        unc2 = Uncertainty(np.sqrt(np.maximum(np.diag(cov), 0.0)), unc2.stderr_white, cov, unc2.max_lag)
    values = dict(zip(free, map(float, theta)))
    stderr = dict(zip(free, map(float, unc.stderr)))
    white = dict(zip(free, map(float, unc.stderr_white)))
    for k, v, se, w in zip(keep, sol2.x, unc2.stderr, unc2.stderr_white):
        values[k], stderr[k], white[k] = float(v), float(se), float(w)
        verdict[k] = interval_verdict(float(v), float(se))
    final_problem, final_theta, final_unc, final_sol = sub, sol2.x, unc2, sol2
    nfev, njev = problem.nfev + sub.nfev, problem.njev + sub.njev
    model_values = {k: (float(prior.coefficients[k]) if k in pruned else values[k]) for k in free}
    r = final_problem.residuals(final_theta)
    cost = 0.5 * float(np.sum(r**2))
    rms = _channel_rms(final_problem, final_theta, sig)
    emit(progress, "refine", 1.0, "output-error refinement done")
    return RefineResult(
        free=free,
        start=dict(zip(free, map(float, theta_start))),
        values=values,
        model_values=model_values,
        stderr=stderr,
        stderr_white=white,
        ci95={k: ci95(values[k], stderr[k]) for k in free},
        verdict=verdict,
        pruned=pruned,
        sigmas=sig,
        sigma_source=src,
        cost_start=cost_start,
        cost=cost,
        n_residuals=final_problem.rows,
        n_windows=len(windows),
        nfev=nfev,
        njev=njev,
        max_lag=final_unc.max_lag,
        status=str(final_sol.message),
        seconds=time.perf_counter() - started,
        residual_rms=rms,
        input_sigmas=input_sigmas,
    )


def _channel_rms(problem: _Problem, theta: np.ndarray, sig: Mapping[str, float]) -> dict[str, float]:
    """RMS of the fine-grid output error per channel (SI), from the fitted start states."""
    sim = problem._fly(problem.fine, np.asarray(theta, float)[None])[0]
    e = np.where(problem.finite, problem.ymeas - sim, np.nan)
    return {
        c: float(np.sqrt(np.nanmean(e[:, j] ** 2))) if problem.finite[:, j].any() else math.nan
        for j, c in enumerate(problem.options.channels)
    }


# ---- Monte Carlo -------------------------------------------------------------------------

MC_DISAGREE = 2.0  # MC spread and analytic stderr disagree when their ratio leaves 1/2 .. 2


def monte_carlo(
    records: Sequence[Record],
    prior,
    result: RefineResult,
    n: int,
    seed: int = 0,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel=None,
) -> dict:
    """The spread of the refined coefficients over ``n`` noise seeds (a parametric
    bootstrap that works for simulated and logged records alike): each record's
    inputs are flown with the refined model from the record's smoothed start, white
    noise of the fit's sigma_c is added to the compared channels, and the kept
    coefficients are refitted from the refined values. Returns the summary stored in
    ``result.monte_carlo``: ``n``, ``stderr`` per coefficient, ``ratio`` (MC /
    analytic), ``median_ratio``, ``disagree`` (ratio outside 1/2 .. 2)."""
    names = tuple(k for k in result.free if k not in result.pruned)
    fitted = prior.with_coefficients(result.model_values)
    cols = [RECORD_INDEX[c] for c in options.channels]
    clean = []
    for rec in records:
        x0 = _smoothed_states(rec, options.smooth_s)[0]
        X, status = replay_many([fitted], rec, x0)
        if status[0].ok:
            clean.append((rec, X[0]))
    if not clean:
        raise InputError(
            "the refined model diverges on every training record",
            field="--monte-carlo",
            allowed="a run whose refined model flies",
        )
    rng = np.random.default_rng(seed)
    in_sig = input_noise_sigmas(records, result.input_sigmas)
    start = {k: result.values[k] for k in names}
    # the refits need only their values: no intervals (the fits do not depend on them)
    quick = dataclasses.replace(options, prune=False, max_nfev=8, intervals=False)
    sigmas = {**result.input_sigmas, **result.sigmas}

    def datasets() -> Iterator[list[Record]]:
        """The noisy copies of the records, seed after seed (one in memory at a time)."""
        for _ in range(n):
            synth = []
            for rec, X in clean:
                states = np.array(rec.states, dtype=float)
                for j, c in zip(cols, options.channels):
                    if rec.has(c):
                        states[:, j] = X[:, j] + rng.normal(0.0, result.sigmas[c], rec.n)
                defl = np.array(rec.deflections, dtype=float)
                if np.any(in_sig > 0):  # the logged inputs are noisy too (errors in variables)
                    defl = defl + rng.normal(size=defl.shape) * in_sig[None, :]
                synth.append(dataclasses.replace(rec, states=states, deflections=defl))
            yield synth

    draws = []
    for k, synth in enumerate(datasets()):
        if cancel is not None and cancel.is_set():
            raise Cancelled("Monte Carlo cancelled")
        emit(progress, "refine", k / max(n, 1), f"Monte Carlo seed {k + 1} of {n}")
        res = refine(synth, prior, start, names, sigmas, quick, cancel=cancel)
        draws.append([res.values[name] for name in names])
    D = np.array(draws)
    sd = D.std(axis=0, ddof=1) if n > 1 else np.full(len(names), math.nan)
    ratio = {
        k: float(sd[j] / result.stderr[k]) if result.stderr[k] > 0 else math.nan for j, k in enumerate(names)
    }
    finite = [r for r in ratio.values() if math.isfinite(r)]
    summary = {
        "n": int(n),
        "stderr": {k: float(sd[j]) for j, k in enumerate(names)},
        "ratio": ratio,
        "median_ratio": float(np.median(finite)) if finite else math.nan,
        "disagree": [
            k for k, r in ratio.items() if math.isfinite(r) and not 1 / MC_DISAGREE <= r <= MC_DISAGREE
        ],
    }
    emit(progress, "refine", 1.0, f"Monte Carlo over {n} seeds done")
    return summary


# ---- glue: an equation-error Identification refined ---------------------------------------

#: the deflection in each control term's regressor
CONTROL_INPUT = {"Y_dr": "dr", "N_dr": "dr", "Z_ds": "ds", "M_ds": "ds", "Z_db": "db", "M_db": "db"}
MOVED_SNR = 10.0  # a surface counts as moved when its RMS swing exceeds 10 x its noise


def moved_surfaces(records: Sequence[Record]) -> dict[str, bool]:
    """Whether each deflection really moves in the records: its standard deviation
    above ``MOVED_SNR`` x its white-noise level (:func:`estimate_sigma`). A surface
    held at zero but logged with noise is not an input the data can identify."""
    out = {}
    for name in ("dr", "ds", "db"):
        moved = False
        for r in records:
            x = np.asarray(r[name], float)
            x = x[np.isfinite(x)]
            if len(x) < 5:
                continue
            sd = float(np.std(x))
            noise = estimate_sigma(x)
            if sd > 0 and sd > MOVED_SNR * (noise if math.isfinite(noise) else 0.0):
                moved = True
        out[name] = moved
    return out


def free_coefficients(identification, records: Sequence[Record]) -> tuple[str, ...]:
    """The coefficients the refinement frees: every excited one whose regressor is
    not hopelessly collinear (VIF within the threshold; the constant u^2 terms
    too) and, for a control term, whose surface really moves. Share is not asked:
    on noisy data the equation-error share of a term is itself noisy; the
    output-error intervals decide instead."""
    vmax = identification.options.vif_threshold
    moved = moved_surfaces(records)
    out = []
    for c in identification.coefficients.values():
        if not c.excited or c.identified is None:
            continue
        if c.name in CONTROL_INPUT and not moved[CONTROL_INPUT[c.name]]:
            continue
        if TERM_BY_NAME[c.name].is_constant or (math.isfinite(c.vif) and c.vif <= vmax):
            out.append(c.name)
    return tuple(out)


def refine_identification(
    identification,
    records: Sequence[Record],
    prior,
    sigmas: Mapping[str, float] | None = None,
    options: RefineOptions = RefineOptions(),
    progress: Progress | None = None,
    cancel=None,
    monte_carlo_n: int = 0,
    seed: int = 0,
):
    """``identification`` (equation error) refined by output error on ``records``: a
    new Identification whose coefficients carry the refined values, output-error
    stderr and 95 % intervals, and the interval verdict as their identifiability;
    ``.refinement`` holds the :class:`RefineResult` and the model it applies."""
    free = free_coefficients(identification, records)
    moved = moved_surfaces(records)
    start = {k: identification.coefficients[k].identified for k in free}
    res = refine(records, prior, start, free, sigmas, options, progress, cancel)
    if monte_carlo_n > 0:
        res.monte_carlo = monte_carlo(records, prior, res, monte_carlo_n, seed, options, progress, cancel)
    coefs = {}
    for name, c in identification.coefficients.items():
        if name not in res.values:
            if c.excited and c.identified is not None:
                why = c.reason or "not refined"
                if name in CONTROL_INPUT and not moved[CONTROL_INPUT[name]]:
                    why = f"not excited: {CONTROL_INPUT[name]} does not move above its noise"
                c = dataclasses.replace(
                    c,
                    identifiable=False,
                    start=c.identified,
                    reason=why + "; kept at the prior",
                    kept_at_prior=True,
                )
            coefs[name] = c
            continue
        verdict = res.verdict[name] or precision_verdict(
            res.values[name], res.stderr[name], getattr(identification.options, "interval_pct", 5.0)
        )
        reason = verdict
        if name in res.pruned:
            reason += "; kept at the prior in the refined model"
        mc = res.monte_carlo["stderr"].get(name) if res.monte_carlo else None
        if mc is not None and res.monte_carlo and name in res.monte_carlo["disagree"]:
            reason = (reason + "; " if reason else "") + (
                f"Monte Carlo spread {mc:.3g} disagrees with the stderr {res.stderr[name]:.3g}"
            )
        coefs[name] = dataclasses.replace(
            c,
            identified=res.values[name],
            start=c.identified,
            stderr=res.stderr[name],
            ci95=res.ci95[name],
            uncertainty="output-error",
            identifiable=not verdict,
            reason=reason,
            stderr_mc=mc,
            # what apply_to puts in the model: the prior for a pruned or implausible value
            kept_at_prior=name in res.pruned or not plausible_prime(res.model_values[name]),
        )
    return dataclasses.replace(
        identification, coefficients=coefs, refinement=res, seconds=identification.seconds + res.seconds
    )


__all__ = [
    "CHANNELS",
    "RefineOptions",
    "RefineResult",
    "Uncertainty",
    "channel_sigmas",
    "estimate_sigma",
    "free_coefficients",
    "make_windows",
    "refine",
    "refine_identification",
]
