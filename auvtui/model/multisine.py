"""Orthogonal phase-optimised multisine inputs (Morelli, *Multiple input design for
real-time parameter estimation in the frequency domain*, 2003).

m inputs share one period T. The harmonics k of f0 = 1 / T inside the frequency band
are dealt out to the inputs in turn (input j gets the k-th, (k + m)-th, ... harmonic
of the band), so the inputs' harmonic sets are disjoint and the signals are mutually
orthogonal over the period: a fit can tell the response to each input apart even when
all are flown at once. Each input is a sum of cosines of equal amplitude (a flat power
spectrum on its set)::

    u_j(tau) = sum over k in K_j of cos(2 pi k tau / T + phi_k)

The phases are chosen for a small relative peak factor RPF = (max u - min u) /
(2 sqrt(2) rms u) (1 for a single sine): Schroeder's phases as the start, then
iterative clipping (clip the signal below its peak, take the phases of the clipped
signal's Fourier series at the set's harmonics, repeat; the best phases seen are kept).
Last, each signal is shifted in time (all its phases together: the RPF does not change)
so that it starts with an upward zero crossing; being periodic, it also ends at zero.
Signals are normalised to a peak of 1.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

CLIP_LEVELS = (0.9, 0.8)  # clipping levels tried, as fractions of the peak
CLIP_ITERATIONS = 40  # per level


@dataclass(frozen=True)
class MultisineDesign:
    """Harmonic sets, phases and normalisation of m orthogonal multisines of period T."""

    period: float  # s
    harmonics: tuple[tuple[int, ...], ...]  # per input, harmonic numbers k (frequency k / T)
    phases: tuple[tuple[float, ...], ...]  # per input, rad, one per harmonic
    peak: tuple[float, ...]  # per input, the peak |u| of the unit-amplitude sum
    rpf: tuple[float, ...]  # per input, the relative peak factor
    rpf_schroeder: tuple[float, ...]  # per input, the RPF of Schroeder's phases (the start)

    def frequencies(self, j: int) -> np.ndarray:
        """Frequencies (Hz) of input ``j``."""
        return np.array(self.harmonics[j], float) / self.period

    def values(self, tau: np.ndarray) -> np.ndarray:
        """The normalised signals (len(tau), m) at times ``tau`` (s) into the period,
        each within [-1, 1]."""
        tau = np.asarray(tau, float)
        out = np.empty((tau.size, len(self.harmonics)))
        for j, (ks, ph) in enumerate(zip(self.harmonics, self.phases)):
            w = 2.0 * math.pi * np.array(ks, float) / self.period
            u = np.cos(np.outer(tau.ravel(), w) + np.array(ph)[None, :]).sum(axis=1)
            out[:, j] = np.clip(u / self.peak[j], -1.0, 1.0)
        return out

    def max_rate(self, j: int) -> float:
        """Largest |du/dt| (1/s) of normalised input ``j`` (on a fine grid over the period)."""
        ks = np.array(self.harmonics[j], float)
        tau = np.linspace(0.0, self.period, max(2048, 64 * int(ks.max())), endpoint=False)
        w = 2.0 * math.pi * ks / self.period
        du = -(np.sin(np.outer(tau, w) + np.array(self.phases[j])[None, :]) * w[None, :]).sum(axis=1)
        return float(np.max(np.abs(du)) / self.peak[j])


def relative_peak_factor(u: np.ndarray) -> float:
    """(max - min) / (2 sqrt(2) rms) of a sampled zero-mean signal."""
    rms = float(np.sqrt(np.mean(u**2)))
    return float((u.max() - u.min()) / (2.0 * math.sqrt(2.0) * rms)) if rms > 0 else math.nan


def band_harmonics(n_inputs: int, period: float, band_hz: tuple[float, float]) -> list[list[int]]:
    """Harmonic numbers of 1 / ``period`` inside ``band_hz``, dealt out to the inputs in turn."""
    lo = max(1, math.ceil(band_hz[0] * period - 1e-9))
    hi = math.floor(band_hz[1] * period + 1e-9)
    ks = list(range(lo, hi + 1))
    if len(ks) < n_inputs:
        raise InputError(
            f"the band {band_hz[0]:g} to {band_hz[1]:g} Hz holds {len(ks)} harmonic"
            f"{'' if len(ks) == 1 else 's'} of 1 / {period:g} s, fewer than the {n_inputs} surface"
            f"{'' if n_inputs == 1 else 's'}",
            field="band_hz",
            allowed=f"a band at least {n_inputs / period:.3g} Hz wide, or a longer signal",
        )
    return [ks[j::n_inputs] for j in range(n_inputs)]


def _synth(ks: np.ndarray, phases: np.ndarray, n: int) -> np.ndarray:
    spec = np.zeros(n // 2 + 1, complex)
    spec[ks] = 0.5 * n * np.exp(1j * phases)
    return np.fft.irfft(spec, n)


def optimise_phases(ks: list[int], grid: int | None = None) -> tuple[np.ndarray, float, float]:
    """Phases of the unit cosines at harmonics ``ks`` with a small relative peak factor:
    (phases, RPF, RPF of the Schroeder start)."""
    k = np.array(ks, dtype=np.int64)
    n_h = len(k)
    n = grid or max(256, 1 << math.ceil(math.log2(8 * int(k.max()) + 1)))
    i = np.arange(1, n_h + 1)
    start = -math.pi * i * (i - 1) / n_h  # Schroeder
    best = start.copy()
    best_rpf = rpf0 = relative_peak_factor(_synth(k, start, n))
    if n_h == 1:
        return best, best_rpf, rpf0
    for level in CLIP_LEVELS:
        ph = best.copy()
        for _ in range(CLIP_ITERATIONS):
            u = _synth(k, ph, n)
            peak = float(np.max(np.abs(u)))
            clipped = np.clip(u, -level * peak, level * peak)
            ph = np.angle(np.fft.rfft(clipped)[k])
            r = relative_peak_factor(_synth(k, ph, n))
            if r < best_rpf - 1e-12:
                best, best_rpf = ph.copy(), r
    return best, best_rpf, rpf0


def _zero_start(k: np.ndarray, ph: np.ndarray, period: float, n: int) -> np.ndarray:
    """Phases shifted in time so the signal starts at an upward zero crossing."""
    tau = np.linspace(0.0, period, n, endpoint=False)
    w = 2.0 * math.pi * k / period

    def u(t: np.ndarray) -> np.ndarray:
        return np.cos(np.outer(np.atleast_1d(t), w) + ph[None, :]).sum(axis=1)

    vals = u(tau)
    up = np.nonzero((vals[:-1] < 0.0) & (vals[1:] >= 0.0))[0]
    if len(up) == 0:
        return ph
    a, b = float(tau[up[0]]), float(tau[up[0] + 1])
    for _ in range(60):  # bisection on the crossing
        mid = 0.5 * (a + b)
        if u(np.array([mid]))[0] < 0.0:
            a = mid
        else:
            b = mid
    t0 = 0.5 * (a + b)
    return np.mod(ph + w * t0 + math.pi, 2.0 * math.pi) - math.pi


@functools.lru_cache(maxsize=256)
def design_multisine(n_inputs: int, period: float, band_hz: tuple[float, float]) -> MultisineDesign:
    """The orthogonal multisine design of ``n_inputs`` signals of period ``period`` (s) on
    the harmonics inside ``band_hz`` (Hz)."""
    sets = band_harmonics(n_inputs, period, band_hz)
    phases, peaks, rpfs, rpf0s = [], [], [], []
    for ks in sets:
        ph, rpf, rpf0 = optimise_phases(ks)
        k = np.array(ks, float)
        fine = max(4096, 128 * int(k.max()))
        ph = _zero_start(k, ph, period, fine)
        tau = np.linspace(0.0, period, fine, endpoint=False)
        w = 2.0 * math.pi * k / period
        u = np.cos(np.outer(tau, w) + ph[None, :]).sum(axis=1)
        # the peak between grid points: each of the highest samples' neighbourhoods sampled densely
        step = period / fine
        near = np.concatenate([tau[i] + np.linspace(-step, step, 401) for i in np.argsort(-np.abs(u))[:8]])
        peak = max(
            float(np.max(np.abs(u))), float(np.max(np.abs(np.cos(np.outer(near, w) + ph).sum(axis=1))))
        )
        phases.append(tuple(float(x) for x in ph))
        peaks.append(peak)
        rpfs.append(relative_peak_factor(u))
        rpf0s.append(rpf0)
    return MultisineDesign(
        float(period),
        tuple(tuple(s) for s in sets),
        tuple(phases),
        tuple(peaks),
        tuple(rpfs),
        tuple(rpf0s),
    )
