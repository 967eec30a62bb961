"""Model adequacy: do the residuals of a fit look like the measurement noise they should be?

An output-error fit whose model class holds the vehicle leaves residuals that are the sensor
noise: per channel their mean square over the noise variance (the *normalized cost*) is about 1
with a spread of about sqrt(2/n), they are white, and the residuals of two channels (two
sensors) are uncorrelated. A vehicle outside the model class leaves a deterministic structure
error instead: the cost far above 1, residuals that follow the motion (coloured), channels that
err together, and training maneuvers that disagree on the coefficients. The tests here read
the normalized residual rows of a fit (block means over about 0.1 s, divided by each
channel's *noise* sigma, not by the weight the fit used) and say so:

* ``cost``: per channel mean(e^2) against 1 +- its expected spread;
* ``whiteness``: per channel the pooled autocorrelation rho(tau) of the rows, tau = 1..L, and
  the variance inflation 1 + 2 sum (1 - tau/(L+1)) rho(tau) it implies for a mean;
* ``cross-correlation``: the lag-0 correlation of every pair of channels;
* ``consistency``: each training maneuver fitted alone against the fit of the others, a
  chi-square in the directions the maneuver determines (computed by the refinement, which
  holds the Jacobian; :class:`Consistency` carries the result).

Two levels: a *mismatch verdict* (:data:`COST_FAR`, :data:`INFLATION_FAR`: far from the noise
floor, the warning and the report's first lines name the channels and equations that fit
poorly) and the *interval tests* (statistically outside the noise model, stricter): when one
fails the Cramer-Rao intervals are not to be trusted and the refinement takes its intervals
from a jackknife over the training maneuvers instead (:attr:`Adequacy.intervals`, with the one
line :attr:`Adequacy.reason`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

#: mismatch verdict: a channel's normalized cost (mean square over the noise variance) above this
COST_FAR = 2.0
#: mismatch verdict: a channel's residual variance inflation (colour) above this
INFLATION_FAR = 3.0
#: interval tests: a channel's cost beyond 1 + this many expected spreads sqrt(2/n) ...
COST_SPREADS = 5.0
#: ... and, when the noise sigma was estimated from the data (its own error of some per cent),
#: beyond 1 + this
COST_TOL_ESTIMATED = 0.3
#: interval tests: the residual colour of a channel inflates a mean's variance by more than this
INFLATION_TOL = 1.5
#: interval tests: |lag-0 correlation| of two channels' residuals above this
CROSS_TOL = 0.25
#: interval tests: a maneuver's consistency chi-square with a p-value below this (Bonferroni
#: over the maneuvers), or the sum over the maneuvers below :data:`CONSISTENCY_POOLED_P` (the
#: one-step statistics of a model that holds the vehicle run about 1.2 x their degrees of
#: freedom, so the levels are strict)
CONSISTENCY_P = 1e-6
CONSISTENCY_POOLED_P = 1e-4
#: an equation-error equation whose R^2 is below this fits poorly
R2_POOR = 0.9
#: which equations a poorly fitted channel points at
CHANNEL_EQUATIONS = {
    "psi": ("N",),
    "r": ("N",),
    "v": ("Y",),
    "p": ("K",),
    "phi": ("K",),
    "theta": ("M",),
    "q": ("M",),
    "w": ("Z",),
}


@dataclass(frozen=True)
class ChannelFit:
    """One channel's residual against its noise: RMS (SI), the noise sigma (SI) and where it
    comes from, their ratio squared (the normalized cost), the residual colour."""

    channel: str
    rms: float
    noise: float
    noise_source: str
    cost: float  # mean square of the normalized rows
    n: int  # rows
    inflation: float  # 1 + 2 sum (1 - tau/(L+1)) rho(tau)
    lag1: float  # rho(1)

    @property
    def spread(self) -> float:
        """The expected spread of :attr:`cost` for white noise of the stated sigma."""
        return math.sqrt(2.0 / self.n) if self.n else math.nan

    def to_dict(self) -> dict:
        return {
            "rms": self.rms,
            "noise": self.noise,
            "noise_source": self.noise_source,
            "normalized_cost": self.cost,
            "rows": self.n,
            "inflation": self.inflation,
            "lag1": self.lag1,
        }


@dataclass(frozen=True)
class Consistency:
    """A training maneuver fitted alone against the fit of all the others: the chi-square of
    their difference over the directions the maneuver determines, its degrees of freedom and
    p-value, and the coefficient that differs most (in standard deviations)."""

    label: str
    chi2: float
    dof: int
    p: float
    worst: str = ""
    worst_sd: float = math.nan

    def to_dict(self) -> dict:
        return {
            "maneuver": self.label,
            "chi2": self.chi2,
            "dof": self.dof,
            "p": self.p,
            "worst": self.worst or None,
            "worst_sd": self.worst_sd,
        }


@dataclass
class Adequacy:
    """The adequacy of a fit (see the module docstring). ``verdict``: ``adequate``,
    ``mismatch`` or ``not tested``; ``failed``: the interval tests that failed, each with its
    one-line reason; ``intervals``: where the reported intervals come from."""

    verdict: str = "not tested"
    source: str = ""  # what was tested: "output-error residuals" or "equation-error R^2"
    channels: dict[str, ChannelFit] = field(default_factory=dict)
    cross: list[tuple[str, str, float]] = field(default_factory=list)  # |rho| > CROSS_TOL
    consistency: list[Consistency] = field(default_factory=list)
    equations_r2: dict[str, float] = field(default_factory=dict)
    failed: dict[str, str] = field(default_factory=dict)  # test -> reason
    intervals: str = "Cramer-Rao"
    normalized_cost: float = math.nan  # over every channel, with the noise sigmas

    @property
    def poor_channels(self) -> list[str]:
        """Channels far from the noise floor (cost or colour), worst first."""
        bad = [c for c in self.channels.values() if c.cost > COST_FAR or c.inflation > INFLATION_FAR]
        return [c.channel for c in sorted(bad, key=lambda c: -c.cost)]

    @property
    def poor_equations(self) -> list[str]:
        """Equations that fit poorly: the equation of a poorly fitted channel, or (with a
        mismatch verdict) an equation-error R^2 below :data:`R2_POOR`."""
        out = []
        if self.verdict == "mismatch":
            out = [d for d, r2 in self.equations_r2.items() if math.isfinite(r2) and r2 < R2_POOR]
        for c in self.poor_channels:
            for d in CHANNEL_EQUATIONS.get(c, ()):
                if d not in out:
                    out.append(d)
        return out

    @property
    def mismatch(self) -> bool:
        return self.verdict == "mismatch"

    @property
    def reason(self) -> str:
        """One line: why the intervals are what they are (empty when every test passed)."""
        if not self.failed:
            return ""
        tests = ", ".join(self.failed)
        return (
            f"intervals from {self.intervals}: the residuals fail the {tests} test"
            + ("s" if len(self.failed) > 1 else "")
            + " ("
            + "; ".join(self.failed.values())
            + ")"
        )

    def summary(self) -> str:
        """The verdict in one line (the report's and the TUI's first lines)."""
        if self.verdict == "not tested":
            return "model adequacy: not tested"
        if self.verdict == "adequate":
            what = (
                f"normalized cost {self.normalized_cost:.3g}"
                if math.isfinite(self.normalized_cost)
                else self.source
            )
            return f"model adequacy: adequate ({what}; residuals at the noise floor)"
        parts = []
        if self.poor_channels:
            worst = self.channels[self.poor_channels[0]]
            parts.append(
                "channels " + ", ".join(self.poor_channels) + f" (worst {worst.channel}: residual RMS "
                f"{math.sqrt(max(worst.cost, 0.0)):.3g} x its noise)"
            )
        if self.poor_equations:
            eq = []
            for d in self.poor_equations:
                r2 = self.equations_r2.get(d)
                eq.append(f"{d} (R^2 {r2:.2f})" if r2 is not None and math.isfinite(r2) else d)
            parts.append("equations " + ", ".join(eq))
        return "model mismatch: the model does not reach the noise floor; fit poorly: " + (
            "; ".join(parts) or self.source
        )

    def warnings(self) -> list[str]:
        """What results.yaml's ``warnings`` carries: the mismatch verdict and the interval line."""
        out = []
        if self.mismatch:
            out.append(self.summary())
        if self.reason:
            out.append(self.reason)
        return out

    def to_dict(self) -> dict:
        return {
            "verdict": self.verdict,
            "source": self.source,
            "summary": self.summary(),
            "normalized_cost": self.normalized_cost,
            "poor_channels": self.poor_channels,
            "poor_equations": self.poor_equations,
            "tests_failed": dict(self.failed),
            "intervals": self.intervals,
            "intervals_reason": self.reason or None,
            "channels": {c: f.to_dict() for c, f in self.channels.items()},
            "cross_correlation": [{"channels": [a, b], "rho": r} for a, b, r in self.cross],
            "consistency": [c.to_dict() for c in self.consistency],
            "equations_r2": dict(self.equations_r2),
        }


def autocorrelation(rows: Sequence[np.ndarray], max_lag: int) -> tuple[np.ndarray, int]:
    """Pooled autocorrelation rho(0..max_lag) of several residual sequences (each one window
    of one channel; NaN rows left out), and the number of rows."""
    acc = np.zeros(max_lag + 1)
    n = 0
    for e in rows:
        e = np.asarray(e, dtype=float)
        e = e[np.isfinite(e)]
        m = len(e)
        if m < 3:
            continue
        L = min(max_lag, m - 1)
        for tau in range(L + 1):
            acc[tau] += float(e[: m - tau] @ e[tau:])
        n += m
    if n == 0 or acc[0] <= 0:
        return np.zeros(max_lag + 1), n
    return acc / acc[0], n


def inflation(rho: np.ndarray) -> float:
    """Variance inflation of a mean by the residual colour rho(0..L), Bartlett-tapered."""
    L = len(rho) - 1
    if L < 1:
        return 1.0
    k = np.arange(1, L + 1)
    return float(max(1.0 + 2.0 * np.sum((1.0 - k / (L + 1.0)) * rho[1:]), 0.0))


def residual_adequacy(
    windows: Sequence[np.ndarray],
    channels: Sequence[str],
    noise: Mapping[str, float],
    noise_source: Mapping[str, str],
    rms: Mapping[str, float],
    max_lag: int,
) -> Adequacy:
    """The cost, whiteness and cross-correlation tests of a fit's residuals. ``windows``: per
    shooting window the rows (m_w, C) of residual over noise sigma (NaN: no measurement),
    columns ``channels``; ``noise`` / ``noise_source`` the noise sigma (SI) of each channel and
    "given" or "estimated"; ``rms`` the residual RMS (SI); ``max_lag`` the lags (rows) of the
    whiteness test."""
    out = Adequacy(source="output-error residuals")
    total, count = 0.0, 0
    for j, c in enumerate(channels):
        cols = [np.asarray(W[:, j], dtype=float) for W in windows]
        vals = np.concatenate(cols) if cols else np.zeros(0)
        vals = vals[np.isfinite(vals)]
        if len(vals) < 10:
            continue
        cost = float(np.mean(vals**2))
        rho, n = autocorrelation(cols, max_lag)
        out.channels[c] = ChannelFit(
            c,
            float(rms.get(c, math.nan)),
            float(noise[c]),
            str(noise_source.get(c, "")),
            cost,
            n,
            inflation(rho),
            float(rho[1]) if len(rho) > 1 else 0.0,
        )
        total += float(np.sum(vals**2))
        count += len(vals)
    out.normalized_cost = total / count if count else math.nan
    names = list(out.channels)
    idx = [list(channels).index(c) for c in names]
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            num = den_a = den_b = 0.0
            for W in windows:
                x, y = W[:, idx[a]], W[:, idx[b]]
                ok = np.isfinite(x) & np.isfinite(y)
                num += float(x[ok] @ y[ok])
                den_a += float(x[ok] @ x[ok])
                den_b += float(y[ok] @ y[ok])
            if den_a > 0 and den_b > 0:
                rho_ab = num / math.sqrt(den_a * den_b)
                if abs(rho_ab) > CROSS_TOL:
                    out.cross.append((names[a], names[b], rho_ab))
    out.cross.sort(key=lambda t: -abs(t[2]))
    _decide(out)
    return out


def pooled_consistency(results: Sequence[Consistency]) -> tuple[float, int]:
    """The sum of the maneuvers' consistency chi-squares and of their degrees of freedom."""
    return float(sum(c.chi2 for c in results)), int(sum(c.dof for c in results))


def add_consistency(adequacy: Adequacy, results: Sequence[Consistency]) -> None:
    """Record the per-maneuver consistency results and re-decide the tests."""
    adequacy.consistency = list(results)
    _decide(adequacy)


def _decide(out: Adequacy) -> None:
    """The verdict and the failed interval tests from what ``out`` holds."""
    failed: dict[str, str] = {}
    costly = []
    for c in out.channels.values():
        tol = COST_TOL_ESTIMATED if c.noise_source == "estimated" else COST_SPREADS * c.spread
        if c.cost > 1.0 + tol:
            costly.append(c)
    if costly:
        worst = max(costly, key=lambda c: c.cost)
        failed["cost"] = (
            f"normalized cost above its expected spread in {', '.join(c.channel for c in costly)}; "
            f"{worst.channel} {worst.cost:.3g}"
        )
    coloured = [c for c in out.channels.values() if c.inflation > INFLATION_TOL]
    if coloured:
        worst = max(coloured, key=lambda c: c.inflation)
        failed["whiteness"] = (
            f"coloured residuals in {', '.join(c.channel for c in coloured)}; {worst.channel}: "
            f"lag-1 correlation {worst.lag1:.2f}, variance inflation {worst.inflation:.3g}"
        )
    if out.cross:
        a, b, r = out.cross[0]
        failed["cross-correlation"] = f"{len(out.cross)} channel pairs correlated; {a}-{b} {r:+.2f}"
    if out.consistency:
        k = len(out.consistency)
        bad = [c for c in out.consistency if c.p < CONSISTENCY_P / k]
        from scipy.stats import chi2 as chi2_dist  # here: scipy.stats takes a while to import

        total, dof = pooled_consistency(out.consistency)
        pooled_p = float(chi2_dist.sf(total, dof)) if dof else 1.0
        if bad or pooled_p < CONSISTENCY_POOLED_P:
            worst_c = min(bad or out.consistency, key=lambda c: c.p)
            failed["consistency"] = (
                f"{len(bad)} of {k} maneuvers disagree with the others (all together chi-square "
                f"{total:.4g} on {dof} dof); {worst_c.label}: chi-square {worst_c.chi2:.3g} on "
                f"{worst_c.dof} dof"
                + (f", {worst_c.worst} off by {worst_c.worst_sd:.1f} sd" if worst_c.worst else "")
            )
    out.failed = failed
    # the output-error channels decide when there are any (a noisy equation-error fit has a low
    # R^2 by the noise alone); the equation-error R^2 decides without them
    if out.channels:
        far = any(c.cost > COST_FAR or c.inflation > INFLATION_FAR for c in out.channels.values())
        out.verdict = "mismatch" if far else "adequate"
    elif out.equations_r2:
        poor = any(math.isfinite(r2) and r2 < R2_POOR for r2 in out.equations_r2.values())
        out.verdict = "mismatch" if poor else "adequate"


def equation_adequacy(r2: Mapping[str, float | None]) -> Adequacy:
    """Adequacy from the equation-error fits alone (no output-error residuals): an equation
    whose R^2 is below :data:`R2_POOR` fits poorly."""
    out = Adequacy(source="equation-error R^2")
    out.equations_r2 = {d: float(v) for d, v in r2.items() if v is not None and math.isfinite(v)}
    _decide(out)
    return out


def set_equations(adequacy: Adequacy, r2: Mapping[str, float | None]) -> None:
    """Add the equation-error R^2 values to an output-error adequacy and re-decide."""
    adequacy.equations_r2 = {d: float(v) for d, v in r2.items() if v is not None and math.isfinite(v)}
    _decide(adequacy)
