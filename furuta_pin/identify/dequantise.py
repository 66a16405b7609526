"""Angles below one encoder count: the posterior mean of a smooth motion given each reading's count cell.

An encoder reading ``r_k`` says only that the angle lies in its count cell,
``|theta(t_k) - r_k| <= delta / 2``. At 1600 counts per revolution and 200 Hz the reading
error is uniform and nearly white where the arm moves (1.7 counts per sample), and
correlated where it dwells; both pass the 2.5 Hz residual filter as the clean floor
(docs/identification.md, "The clean floor, step by step"). The true angle is smooth, so the
cells of neighbouring samples together say more than each alone.

Model (model-free: kinematic only, no dynamics of the rig):

* prior: the angle's fourth difference over one sample is white Gaussian,
  ``D4 theta ~ N(0, (snap ts^4)^2)``, an improper prior (cubics are free) whose precision
  ``lam D4^T D4`` is banded;
* likelihood: uniform on each reading's cell.

The posterior is not Gaussian; expectation propagation (Minka 2001, "Expectation
propagation for approximate Bayesian inference", sec. 3; the box-likelihood moments are
those of the truncated normal) replaces each cell by a Gaussian site whose moments match
the cell times the rest of the posterior (the *cavity*). Each round needs the posterior's
marginal variances, the diagonal of the inverse of the banded precision, from its
Cholesky factor by Takahashi's recursion (Takahashi, Fagan and Chen 1973). The estimate is
the posterior mean, kept inside each reading's cell.

:func:`count_step` finds the encoder's step from the readings themselves (they lie on a
lattice); angles that are not on one (already filtered, noisy after the count, or
continuous) are left as they are.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from scipy import special
from scipy.linalg import cho_solve_banded, cholesky_banded

from furuta_pin.jit import njit

__all__ = ["count_step", "dequantise", "snap_precision"]

logger = logging.getLogger(__name__)

ORDER = 4  # [-] the prior's difference order: white fourth difference (snap)
ROUNDS = 30  # [-] expectation-propagation rounds (the seeds' floors are equal to 3 digits at 80)
DAMPING = 0.5  # [-] the fraction of each round's site update taken
LATTICE_TOL = 1e-3  # [count] a reading's largest distance from the lattice (10-digit CSV values: 1e-7)
MIN_LEVELS = 8  # [-] fewer distinct readings than this are no evidence of a lattice
_NARROW = (
    1e-3  # [cavity sd] a cell narrower than this is treated as uniform (truncated-normal moments cancel)
)


def count_step(x: np.ndarray) -> float | None:
    """The step ``delta`` [rad] of the lattice ``x0 + k delta`` the readings ``x`` lie on, or None.

    The smallest gap between distinct readings, refined over all gaps (each an integer number
    of steps within :data:`LATTICE_TOL`); None when fewer than :data:`MIN_LEVELS` distinct values
    occur or any reading lies off the lattice.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    levels = np.unique(x)
    if levels.size < MIN_LEVELS:
        return None
    gaps = np.diff(levels)
    span = float(levels[-1] - levels[0])
    gaps = gaps[gaps > 1e-12 * max(span, 1.0)]
    if gaps.size == 0:
        return None
    k = gaps / gaps.min()
    if np.max(np.abs(k - np.round(k))) > LATTICE_TOL:
        return None
    step = float(np.sum(gaps) / np.sum(np.round(k)))
    c = (x - levels[0]) / step
    if np.max(np.abs(c - np.round(c))) > LATTICE_TOL:
        return None
    return step


def snap_precision(step: float, snap: float, ts: float) -> float:
    """The prior's precision ``lam`` in counts, ``(delta / (snap ts^4))^2`` [1 / count^2]."""
    return float((step / (snap * ts**4)) ** 2)


@njit
def _inverse_diagonal(cb: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """The diagonal of ``A^-1`` from the lower banded Cholesky factor ``cb[k, i] = C[i + k, i]`` of ``A``.

    Takahashi's recursion on ``A = L D L^T`` (unit lower ``L``): from the last row up,
    ``Z_ji = -sum_k L_ki Z_kj`` (``j > i``, within the band) and
    ``Z_ii = 1 / D_i - sum_k L_ki Z_ki``; only the band of ``Z = A^-1`` is formed.
    """
    b = cb.shape[0] - 1
    n = cb.shape[1]
    z = np.zeros((b + 1, n))  # z[k, i] = Z[i + k, i]
    for i in range(n - 1, -1, -1):
        kmax = min(b, n - 1 - i)
        for j in range(kmax, 0, -1):
            s = 0.0
            for k in range(1, kmax + 1):
                lo = min(i + k, i + j)
                s += cb[k, i] / cb[0, i] * z[abs(k - j), lo]
            z[j, i] = -s
        s = 0.0
        for k in range(1, kmax + 1):
            s += cb[k, i] / cb[0, i] * z[k, i]
        z[0, i] = 1.0 / cb[0, i] ** 2 - s
    diagonal: np.ndarray = z[0].copy()
    return diagonal


def _prior_bands(n: int, lam: float) -> np.ndarray:
    """``lam D^T D`` of the :data:`ORDER`-th difference ``D`` on ``n`` samples, lower banded form."""
    row = np.array([(-1.0) ** (ORDER - i) * special.comb(ORDER, i) for i in range(ORDER + 1)])
    # D[r, c] = row[c - r]: entry (i + k, i) of D^T D sums row[m + k] row[m] over the rows r = i - m
    ab = np.zeros((ORDER + 1, n))
    for k in range(ORDER + 1):
        for m in range(ORDER + 1 - k):  # D[r, i] = row[i - r]: pairs (row[m + k], row[m]) share a row
            w = row[m + k] * row[m]
            ab[k, : n - k] += w * _coverage(n, k, m)
    return lam * ab


def _coverage(n: int, k: int, m: int) -> np.ndarray:
    """1 where sample ``i`` is position ``m`` (and ``i + k`` position ``m + k``) of some difference row, (n - k,)."""
    i = np.arange(n - k)
    r = i - m  # the row index
    return ((r >= 0) & (r <= n - 1 - ORDER)).astype(float)


def _tilted(mu: np.ndarray, var: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and variance of ``N(mu, var)`` truncated to ``[lo, hi]`` (log-domain tails, exact by symmetry)."""
    sd = np.sqrt(var)
    a = (lo - mu) / sd
    b = (hi - mu) / sd
    flip = (a + b) > 0  # work on the lower tail, where log_ndtr is accurate
    a, b = np.where(flip, -b, a), np.where(flip, -a, b)
    la, lb = special.log_ndtr(a), special.log_ndtr(b)
    log_z = lb + np.log(-np.expm1(np.minimum(la - lb, -1e-300)))
    pa = np.exp(-0.5 * a * a - 0.5 * np.log(2.0 * np.pi) - log_z)
    pb = np.exp(-0.5 * b * b - 0.5 * np.log(2.0 * np.pi) - log_z)
    mean = pa - pb
    v = 1.0 + a * pa - b * pb - mean * mean
    narrow = (b - a) < _NARROW
    mean = np.where(narrow, 0.5 * (a + b), mean)
    v = np.where(narrow, (b - a) ** 2 / 12.0, v)
    mean = np.where(flip, -mean, mean)
    return mu + sd * mean, var * np.maximum(v, 1e-12)


def _ep(r: np.ndarray, lam: float) -> np.ndarray:
    """The posterior mean of one recording, readings ``r`` in counts (cells ``r +- 1/2``) [count]."""
    n = r.size
    prior = _prior_bands(n, lam)
    lo, hi = r - 0.5, r + 0.5
    tau = np.full(n, 12.0)  # site precision: the cell's variance 1/12
    nu = tau * r
    for _ in range(ROUNDS):
        a = prior.copy()
        a[0] += tau
        cb = cholesky_banded(a, lower=True)
        m = cho_solve_banded((cb, True), nu)
        s2 = _inverse_diagonal(np.ascontiguousarray(cb))
        tc, nc = 1.0 / s2 - tau, m / s2 - nu  # the cavity: the posterior without site k
        ok = tc > 1e-12
        tc = np.where(ok, tc, 1.0)
        mt, vt = _tilted(nc / tc, 1.0 / tc, lo, hi)
        tn, nn = 1.0 / vt - tc, mt / vt - nc
        ok &= np.isfinite(tn) & np.isfinite(nn) & (tn > 0)
        tau = tau + DAMPING * (np.where(ok, tn, tau) - tau)
        nu = nu + DAMPING * (np.where(ok, nn, nu) - nu)
    a = prior.copy()
    a[0] += tau
    m = cho_solve_banded((cholesky_banded(a, lower=True), True), nu)
    out: np.ndarray = np.clip(m, lo, hi)
    return out


def dequantise(
    x: np.ndarray, ts: float, snap: float, pieces: Sequence[tuple[int, int]] | None = None
) -> np.ndarray:
    """Encoder readings ``x`` [rad] as the posterior mean of a smooth angle inside each reading's cell [rad].

    Args:
        x: the readings of one angle, (N,) [rad].
        ts: the sample period [s].
        snap: the prior's scale of the fourth difference over one sample, divided by ``ts^4``
            [rad/s^4] (see the module docstring).
        pieces: the samples ``[a, b)`` of each recording, each reconstructed alone (the lattice is
            the whole log's); None for one recording.

    Returns:
        The reconstructed angle, (N,) [rad]; ``x`` itself (a copy) when the readings lie on
        no lattice (:func:`count_step`).
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    step = count_step(x)
    out: np.ndarray = x.copy()
    if step is None:
        logger.info("readings on no encoder lattice: angles used as recorded")
        return out
    lam = snap_precision(step, snap, ts)
    for a, b in pieces or [(0, x.size)]:
        if b - a <= ORDER:
            continue
        x0 = x[a]
        out[a:b] = x0 + step * _ep((x[a:b] - x0) / step, lam)
    logger.info("dequantised readings of step %.4g rad (prior precision %.3g per count^2)", step, lam)
    return out
