"""The output-error problem: residuals and Jacobian of the windows for a coefficient
vector, the window start states estimated along, and the blocks the intervals use."""

from __future__ import annotations

import threading
from collections.abc import Iterator, Sequence

import numpy as np
from scipy.signal import savgol_filter

from ...errors import Cancelled
from ...model.dynamics import DOFS, DOFS6, TERM_BY_NAME
from ...model.vehicle import Vehicle, physical_value
from ...progress import emit
from ...sim.replay import replay_params
from .kernels import Grid, difference_rows, fly_jobs, residual_rows
from .options import Progress, RefineOptions, flight_columns, start_states
from .windows import Window

#: the most a Jacobian's flight of coefficient sets holds at once (bytes): the sets are
#: flown in chunks of this size (all at once on short records)
FLIGHT_BYTES = 16_000_000


class Problem:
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
        prior: Vehicle,
        free: Sequence[str],
        windows: Sequence[Window],
        options: RefineOptions,
        progress: Progress | None,
        cancel: threading.Event | None,
        frac: tuple[float, float],
        title: str,
        block: int = 1,
        like: Problem | None = None,
    ) -> None:
        """``like``: a problem on the same ``windows``, ``options`` and ``block`` whose
        grids and measured rows this one shares (read only: a refit of fewer coefficients
        does not hold a second copy of the data)."""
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
        flown = flight_columns(options)
        self.ncol = len(flown)
        self.cols = np.array([flown.index(c) for c in options.channels], dtype=np.int64)
        self.block = block
        if like is not None and like.windows is windows and like.block == block and like.options == options:
            self._share(like)
        else:
            self._data(windows, options, block, prior)
        C0, self.minv, self.minv6, self.phys = replay_params(prior, 1.0)
        self.C0 = C0.copy()
        self.slot = []
        self.unit = np.zeros(len(self.free))
        #: the free physical parameters (h, z_G, added mass): they change the mass matrix
        #: and the restoring term, so each coefficient set gets its own minv and phys
        self.physical = [j for j, name in enumerate(self.free) if name not in TERM_BY_NAME]
        for j, name in enumerate(self.free):
            if name not in TERM_BY_NAME:
                self.slot.append((-1, -1))
                self.unit[j] = 1.0
                continue
            term = TERM_BY_NAME[name]
            self.slot.append((DOFS6.index(term.dof), term.index))
            self.unit[j] = prior.scale(term.length_power)
            self.C0[DOFS6.index(term.dof), term.index] = 0.0
            if term.group not in ("seed", "extension", "constant") and term.dof in DOFS:
                self.phys[9] = 1.0  # a free extra term: the kernels must add the extra terms
        self.x0 = np.stack([w.x0 for w in windows])
        self.start_states = start_states(options)
        sig = dict(zip(options.channels, 1.0 / np.asarray(self.weight)))
        self.start_limit = np.array([5.0 * sig.get(s, 0.0) for s in self.start_states])
        self.start_index = [flown.index(s) if s in flown else -1 for s in self.start_states]
        self.Q: list[np.ndarray] | None = None
        self.scale = np.ones(len(self.free))
        self._physics_cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    _SHARED = (
        "fine",
        "coarse",
        "ymeas",
        "finite",
        "weight",
        "starts",
        "ends",
        "blk_w",
        "blk_i0",
        "blk_a",
        "row_off",
        "count",
        "rootn",
        "rows",
        "n_samples",
    )

    def _share(self, like: Problem) -> None:
        for name in self._SHARED:
            setattr(self, name, getattr(like, name))

    def _data(self, windows: Sequence[Window], options: RefineOptions, block: int, prior: Vehicle) -> None:
        """The grids and the measured rows of ``windows``."""
        self.fine = Grid(windows, 1, options.reconstruction, prior)
        self.coarse = Grid(windows, block, options.reconstruction, prior) if block > 1 else self.fine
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

    # -- coefficient sets and replays --
    def _C(self, thetas: np.ndarray) -> np.ndarray:
        C = np.repeat(self.C0[None], len(thetas), axis=0)
        for j, (d, k) in enumerate(self.slot):
            if d >= 0:
                C[:, d, k] = thetas[:, j] * self.unit[j]
        return C

    def _physics(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(minv, minv6, phys) per coefficient set: the prior's, or with the free physical
        parameters of each set (a mass matrix that is not invertible gives NaN: that
        flight diverges)."""
        P = len(thetas)
        if not self.physical:
            return (
                np.repeat(self.minv[None], P, axis=0),
                np.repeat(self.minv6[None], P, axis=0),
                np.repeat(self.phys[None], P, axis=0),
            )
        minv = np.empty((P, 5, 5))
        minv6 = np.empty((P, 6, 6))
        phys = np.empty((P, len(self.phys)))
        for i, theta in enumerate(thetas):
            values = {self.free[j]: float(theta[j]) for j in self.physical}
            key = np.array([values[self.free[j]] for j in self.physical]).tobytes()
            if key not in self._physics_cache:
                try:
                    vehicle = physical_value(self.prior, values)
                    _, a, b, c = replay_params(vehicle, 1.0)
                except (np.linalg.LinAlgError, ValueError):
                    a, b, c = np.full((5, 5), np.nan), np.full((6, 6), np.nan), self.phys.copy()
                c = c.copy()
                c[9] = max(c[9], self.phys[9])
                self._physics_cache[key] = (a, b, c)
            minv[i], minv6[i], phys[i] = self._physics_cache[key]
        return minv, minv6, phys

    def _fly_raw(
        self, grid: Grid, thetas: np.ndarray, x0s: np.ndarray | None = None, out: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """Fly every coefficient set of ``thetas`` (P, p) on every window of ``grid``, or
        with ``x0s`` (K, W', 12) K start-state variants with set 0 (W' = the grid's windows).
        Returns (flight columns (samples, m), offset of job s * W' + w, number of sets); ``out``:
        a C-contiguous array of that shape to fly into."""
        thetas = np.atleast_2d(thetas)
        P = len(thetas)
        W = len(grid.lengths)
        C = self._C(thetas)
        minv, minv6, phys = self._physics(thetas)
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
        X = np.empty((int(out_off[-1]), self.ncol)) if out is None else out
        fly_jobs(
            job_win,
            job_par,
            np.ascontiguousarray(X0),
            grid.off,
            grid.dts,
            grid.urefs,
            grid.IN,
            grid.INM,
            np.ascontiguousarray(C),
            minv,
            minv6,
            phys,
            out_off,
            X,
        )
        return X, out_off, sets

    def _fly(self, grid: Grid, thetas: np.ndarray) -> np.ndarray:
        """Output channels (P, samples, C) of every coefficient set on every window of ``grid``."""
        X, _, sets = self._fly_raw(grid, thetas)
        return X[:, self.cols].reshape(sets, -1, len(self.cols))

    def _rows(self, X: np.ndarray, out_off: np.ndarray, sets: int, n_win: int | None = None) -> np.ndarray:
        """Block-mean weighted residual rows (sets, rows) of a fine-grid flight."""
        R = np.empty((sets, self.rows))
        residual_rows(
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
        difference_rows(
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
        idx = self.start_index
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
        p = len(theta)
        per_set = max(int(self.coarse.off[-1]) * self.ncol * 8, 1)
        chunk = int(min(p, max(1, FLIGHT_BYTES // per_set - 1)))
        if chunk >= p:  # one flight of the nominal and every perturbed set
            sets = np.repeat(theta[None], p + 1, axis=0)
            sets[1:] += np.diag(h)
            X, out_off, _ = self._fly_raw(self.coarse, sets)
            J = self._drows(X, out_off, h)
        else:
            # a long record: the nominal flown once, the perturbed sets in chunks of at most
            # FLIGHT_BYTES behind a copy of it; every column is the same to the bit (each job
            # flies alone) and the flights never hold p + 1 copies of the coarse grid
            nominal, off0, _ = self._fly_raw(self.coarse, theta[None])
            n0 = len(nominal)
            J = np.empty((self.rows, p))
            for a in range(0, p, chunk):
                b = min(p, a + chunk)
                sets = np.repeat(theta[None], b - a, axis=0)
                sets[:, a:b] += np.diag(h[a:b])
                X = np.empty((n0 * (b - a + 1), self.ncol))
                X[:n0] = nominal
                _, offs, _ = self._fly_raw(self.coarse, sets, out=X[n0:])
                J[:, a:b] = self._drows(X, np.concatenate([off0[:-1], n0 + offs]), h[a:b])
                del X
        J = self._project(J)
        self._jcache = (key, J)
        return J

    def release(self) -> None:
        """Drop the cached residuals and Jacobian and the start-state projection (a fit done
        with, while another runs): :meth:`start_sensitivity` before it is evaluated again."""
        self._cache = None
        self._jcache = None
        self.Q = None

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
        Ds, DMs = [], []
        for _ in range(draws):
            D = self.fine.D.copy()
            DM = self.fine.INM[:, 1:4].copy()  # empty for linear inputs
            for w in range(len(self.windows)):
                a, b = self.fine.off[w], self.fine.off[w + 1]
                n = rng.normal(size=(b - a, 3)) * input_sigma[None, :]
                win = max(round(smooth_s / self.windows[w].record.dt) | 1, 5)
                if b - a > win:
                    n = savgol_filter(n, win, 3, axis=0, mode="interp")
                D[a:b] += n
                if len(DM):  # the reconstruction moved by the noise's mean over each interval
                    DM[a : b - 1] += 0.5 * (n[:-1] + n[1:])
                    DM[b - 1] += n[-1]
            Ds.append(D)
            DMs.append(DM)
        W = len(self.windows)
        grid = self.fine.repeated(draws, np.concatenate(Ds), np.concatenate(DMs))
        X, out_off, _ = self._fly_raw(grid, np.asarray(theta, float)[None])
        # the flight is one set over draws x W windows: rows of draw k are those of jobs k W + w
        R = self._rows(X, out_off, draws, W)
        steps = [Ainv @ (J.T @ (self._project(R[k]) - base)) for k in range(draws)]
        S = np.array(steps)
        return S.T @ S / draws

    def blocks(self, theta: np.ndarray, J: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(residual rows, Jacobian rows) per window and channel."""
        return list(self.iter_blocks(theta, J))

    def iter_blocks(self, theta: np.ndarray, J: np.ndarray) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """:meth:`blocks` one at a time (each block's rows are a copy)."""
        r = self.residuals(theta)
        nch = len(self.options.channels)
        for w in range(len(self.windows)):
            a, b = self.row_off[w], self.row_off[w + 1]
            rr = r[a:b].reshape(-1, nch)
            JJ = J[a:b].reshape(rr.shape[0], nch, -1)
            cnt = self.count[(a // nch) : (b // nch)]
            for c in range(nch):
                ok = cnt[:, c] > 0
                if ok.sum() >= 2:
                    yield rr[ok, c], JJ[ok, c, :]
