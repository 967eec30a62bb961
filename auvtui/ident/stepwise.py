"""Stepwise regression: which candidate terms an equation needs (``terms: select``).

Morelli and Klein's stepwise regression (*Aircraft System Identification*, ch. 5; NASA
SIDPAC ``swr``), run automatically on the equation-error regressors of one equation:

* a candidate enters when its partial F ratio, the drop of the residual sum of squares it
  brings over the residual variance of the model with it, exceeds ``f_in`` (4); after each
  entry every term in the model whose partial F for leaving is under ``f_out`` leaves;
* along the way the predicted squared error PSE = SSE / N + sigma_max^2 p / N is kept, p
  the number of parameters and sigma_max^2 the residual variance of the fullest model (all
  candidates in); the model chosen is the one of least PSE met on the way. (SIDPAC's ``swr``
  takes for sigma_max^2 the variance of the left side about its mean, an a priori upper
  bound of the fit error; with it a term must explain more than 1 / N of that variance, about
  a 1.4 % force share at N = 5000, and noise-free data lose true terms of small share, such
  as NPS AUV II's Y_wp at 0.2 %.)

The samples of an equation-error fit are not independent: neighbouring residuals are
correlated (smoothing, derivative estimates, model mismatch on foreign data), and a partial
F taken as if they were lets every term in. Both the F ratios and the PSE penalty therefore
count the *effective* number of samples N_eff = N / (1 + 2 sum rho_k) of the fullest model's
residual (rho_k its autocorrelation, summed while it stays above the 2 / sqrt(N) a white
residual keeps under),
so that with white residuals this is SIDPAC's rule exactly.

The constant regressor (the intercept of Z_uu, M_uu ...) and the ``forced`` columns are
always in the model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

F_IN = 4.0
F_OUT = 4.0
MAX_LAG = 2000  # samples of residual autocorrelation summed at most


@dataclass
class StepwiseResult:
    """The columns chosen (indices into the candidates), the path (action, column, partial
    F, PSE after it), the least PSE, N and N_eff."""

    selected: tuple[int, ...]
    path: list[tuple[str, int, float, float]] = field(default_factory=list)
    pse: float = math.nan
    n: int = 0
    n_eff: float = math.nan


def effective_samples(e: np.ndarray) -> float:
    """N / (1 + 2 sum rho_k), the autocorrelation rho_k of ``e`` summed while it stays above
    2 / sqrt(N) (at most :data:`MAX_LAG` lags)."""
    n = len(e)
    e = e - e.mean()
    var = float(e @ e)
    if n < 4 or var <= 0:
        return float(n)
    size = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(e, size)
    acf = np.fft.irfft(f * np.conj(f), size)[: min(n, MAX_LAG + 1)] / var
    tau = 1.0
    floor = 2.0 / math.sqrt(n)  # a white residual's autocorrelation stays below this
    for k in range(1, len(acf)):
        if acf[k] <= floor:
            break
        tau += 2.0 * acf[k]
    return max(1.0, n / tau)


def _sse(A: np.ndarray, y: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(SSE, coefficients, residual, diag of (A^T A)^-1) of least squares y ~ A."""
    if A.shape[1] == 0:
        return float(y @ y), np.zeros(0), y.copy(), np.zeros(0)
    Q, R = np.linalg.qr(A)
    d = np.abs(np.diag(R))
    ok = d > 1e-10 * max(float(d.max()), 1e-300)
    if not np.all(ok):  # rank deficient: a column the others span (it cannot be told apart)
        beta, *_ = np.linalg.lstsq(A, y, rcond=None)
        r = y - A @ beta
        with np.errstate(divide="ignore"):
            diag = np.where(ok, 1.0, np.inf)
        return float(r @ r), beta, r, diag
    qy = Q.T @ y
    beta = np.linalg.solve(R, qy)
    r = y - Q @ qy
    Rinv = np.linalg.solve(R, np.eye(R.shape[0]))
    return float(r @ r), beta, r, np.sum(Rinv * Rinv, axis=1)


def stepwise(
    X: np.ndarray,
    y: np.ndarray,
    *,
    intercept: bool,
    forced: Sequence[int] = (),
    f_in: float = F_IN,
    f_out: float = F_OUT,
) -> StepwiseResult:
    """Stepwise selection among the columns of ``X`` (N, k) for the target ``y`` (N,),
    with a constant column when ``intercept``; ``forced`` columns are always in."""
    n, k = X.shape
    rms = np.sqrt(np.mean(X * X, axis=0))
    rms[rms == 0] = 1.0
    Z = X / rms
    const = np.ones((n, 1)) if intercept else np.zeros((n, 0))
    full = np.column_stack([Z, const])
    sse_full, _, e_full, _ = _sse(full, y)
    n_eff = min(float(n), effective_samples(e_full))
    ratio = n_eff / n
    sigma2 = sse_full / max(n - full.shape[1], 1)
    model = list(dict.fromkeys(int(j) for j in forced))
    n_const = const.shape[1]

    def design(cols: Sequence[int]) -> np.ndarray:
        return np.column_stack([Z[:, list(cols)], const]) if cols else const

    def pse_of(sse: float, cols: Sequence[int]) -> float:
        p = len(cols) + n_const
        return sse / n + sigma2 * p / n_eff

    sse, beta, r, diag = _sse(design(model), y)
    result = StepwiseResult(tuple(model), [], pse_of(sse, model), n, n_eff)
    best = (result.pse, tuple(model))
    for _ in range(4 * k + 4):
        changed = False
        # entry: the candidate of largest partial F
        A = design(model)
        if A.shape[1]:
            Q, _ = np.linalg.qr(A)
            res = y - Q @ (Q.T @ y)
        else:
            Q, res = None, y.copy()
        best_j, best_f = -1, 0.0
        dof = n - len(model) - n_const - 1
        for j in range(k):
            if j in model:
                continue
            z = Z[:, j] - (Q @ (Q.T @ Z[:, j]) if Q is not None else 0.0)
            zz = float(z @ z)
            if not zz > 1e-12 * float(Z[:, j] @ Z[:, j]):
                continue  # spanned by the model already
            gain = float(z @ res) ** 2 / zz
            sse_new = max(float(res @ res) - gain, 1e-300)
            f = gain / (sse_new / max(dof, 1)) * ratio
            if f > best_f:
                best_j, best_f = j, f
        if best_j >= 0 and best_f > f_in:
            model.append(best_j)
            sse, beta, r, diag = _sse(design(model), y)
            result.path.append(("enter", best_j, best_f, pse_of(sse, model)))
            changed = True
        # removal: the term of smallest partial F for leaving, unless forced or just entered
        if len(model) > 1:
            s2 = sse / max(n - len(model) - n_const, 1)
            fs = [
                (beta[i] ** 2 / diag[i] / s2 * ratio if math.isfinite(diag[i]) else 0.0, j)
                for i, j in enumerate(model)
                if j not in forced and j != (best_j if changed else -1)
            ]
            if fs:
                f_min, j_min = min(fs)
                if f_min < f_out:
                    model.remove(j_min)
                    sse, beta, r, diag = _sse(design(model), y)
                    result.path.append(("leave", j_min, f_min, pse_of(sse, model)))
                    changed = True
        value = pse_of(sse, model)
        if value < best[0]:
            best = (value, tuple(model))
        if not changed:
            break
    result.pse, chosen = best
    result.selected = tuple(sorted(chosen))
    return result
