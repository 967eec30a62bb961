"""The refinement's compiled kernels: every (window, coefficient set) replayed in one
parallel call, the block-mean weighted residual rows and the finite-difference Jacobian
rows, over a :class:`Grid` of the windows' concatenated inputs."""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

from ...model import dynamics
from ...model.vehicle import Vehicle
from ...sim import replay as _replay_module
from ...sim.inputs import input_arrays
from ...sim.jitcache import kernel_jit
from ...sim.replay import replay_kernel
from .options import DIVERGED_RESIDUAL
from .windows import Window

# the kernel inlines replay.py and dynamics.py: its disk cache follows all three files
_njit = kernel_jit(__file__, _replay_module, dynamics)


@_njit(parallel=True)
def fly_jobs(
    job_win: np.ndarray,
    job_par: np.ndarray,
    X0: np.ndarray,
    off: np.ndarray,
    dts: np.ndarray,
    urefs: np.ndarray,
    IN: np.ndarray,
    INM: np.ndarray,
    C: np.ndarray,
    minv: np.ndarray,
    minv6: np.ndarray,
    phys: np.ndarray,
    out_off: np.ndarray,
    X: np.ndarray,
) -> None:
    """Replay job j: window ``job_win[j]`` (samples off[w]:off[w+1] of the inputs IN and
    their midpoints INM) with coefficient set ``job_par[j]`` from ``X0[j]`` into
    X[out_off[j]:...]. One parallel call for every (window, coefficient set, start state)
    of an evaluation. x and y are not flown on the default 5-DOF path (their columns keep
    the start values): no fit compares them."""
    for j in numba.prange(job_win.shape[0]):
        w = job_win[j]
        a, b = off[w], off[w + 1]
        p = job_par[j]
        o = out_off[j]
        replay_kernel(
            X0[j],
            dts[w],
            IN[a:b],
            INM[a:b],
            C[p],
            minv[p],
            minv6[p],
            phys[p],
            urefs[w],
            X[o : o + (b - a)],
            False,
        )


@_njit(parallel=True)
def residual_rows(
    X: np.ndarray,
    out_off: np.ndarray,
    n_win: int,
    fine_off: np.ndarray,
    blk_w: np.ndarray,
    blk_s: np.ndarray,
    blk_e: np.ndarray,
    ymeas: np.ndarray,
    finite: np.ndarray,
    count: np.ndarray,
    weight: np.ndarray,
    cols: np.ndarray,
    R: np.ndarray,
) -> None:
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
def difference_rows(
    X: np.ndarray,
    out_off: np.ndarray,
    n_win: int,
    blk_w: np.ndarray,
    blk_i0: np.ndarray,
    blk_a: np.ndarray,
    rootn: np.ndarray,
    weight: np.ndarray,
    cols: np.ndarray,
    h: np.ndarray,
    J: np.ndarray,
) -> None:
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


class Grid:
    """The windows' inputs concatenated (optionally every ``step``-th sample), for fly_jobs:
    ``IN`` at the samples and ``INM`` at the midpoints (:func:`auvtui.sim.inputs.input_arrays`;
    on a coarse grid the midpoint of every ``step`` samples: the mean of its end samples
    with ``linear`` inputs, else the fine reconstruction at that instant)."""

    def __init__(
        self,
        windows: Sequence[Window],
        step: int = 1,
        reconstruction: str = "linear",
        vehicle: Vehicle | None = None,
    ) -> None:
        self.step = step
        idx = [np.arange(0, w.y.shape[0], step) for w in windows]
        self.idx = idx
        self.lengths = np.array([len(i) for i in idx], dtype=np.int64)
        self.off = np.concatenate([[0], np.cumsum(self.lengths)]).astype(np.int64)
        ins, mids = [], []
        linear = reconstruction == "linear"
        for w, i in zip(windows, idx):
            if w.inputs is not None and w.mids is not None:
                IN, INM = w.inputs, w.mids
            else:
                IN, INM = input_arrays(w.record, reconstruction, vehicle)
            ins.append(IN[i])
            linear = linear or len(INM) == 0
            if linear:
                continue  # the replay takes the means of the (coarse) samples itself
            if step == 1:
                mids.append(INM)
            else:
                # the instant t_i + step dt / 2: a sample (even step) or a fine midpoint (odd)
                half = i + step // 2
                ok = half < len(IN)
                m = np.repeat(IN[-1:], len(i), axis=0)
                m[ok] = IN[half[ok]] if step % 2 == 0 else INM[np.minimum(i[ok] + step // 2, len(IN) - 1)]
                mids.append(m)
        self.IN = np.ascontiguousarray(np.concatenate(ins))
        self.INM = np.zeros((0, self.IN.shape[1])) if linear else np.ascontiguousarray(np.concatenate(mids))
        self.dts = np.array([w.record.dt * step for w in windows])
        self.urefs = np.array([float(np.mean(w.record.u)) for w in windows])

    @property
    def D(self) -> np.ndarray:
        """The deflections (samples, 3) at the samples."""
        return self.IN[:, 1:4]

    def repeated(self, k: int, D: np.ndarray, DM: np.ndarray) -> Grid:
        """The grid's windows ``k`` times over (window j of copy i is window i W + j), with
        the deflections ``D`` and their midpoints ``DM`` (k x samples, 3): one flight for
        k input variants."""
        out = object.__new__(Grid)
        out.step = self.step
        out.idx = self.idx * k
        out.lengths = np.tile(self.lengths, k)
        out.off = np.concatenate([[0], np.cumsum(out.lengths)]).astype(np.int64)
        IN = np.tile(self.IN, (k, 1))
        INM = np.tile(self.INM, (k, 1))
        IN[:, 1:4] = D
        if len(INM):  # (empty: linear inputs, the replay averages the noisy samples itself)
            INM[:, 1:4] = DM
        out.IN = np.ascontiguousarray(IN)
        out.INM = np.ascontiguousarray(INM)
        out.dts = np.tile(self.dts, k)
        out.urefs = np.tile(self.urefs, k)
        return out
