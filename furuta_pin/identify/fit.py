"""The joint fit: base parameters and effect coefficients by constrained linear least squares.

Unknowns: ``dbeta = beta - beta_nominal`` (base parameters) and the linear
coefficients ``c`` of the active effects (for fixed nonlinear settings). On the
filtered training segment (rows: samples x joints, N m),

    r = F[tau + sum_e offset_e] - F[Phi_b] beta_nominal - (F[Phi_b] dbeta - sum_e F[D_e] c_e),

and ``||r||^2`` is minimised with:

* the pendulum's lateral centre of mass held at the URDF's (``lateral_row @ dbeta = 0``),
  so that an encoder offset is not absorbed (see :mod:`.base_params`);
* the inertia scale ``s`` (pendulum gravity moment relative to the URDF's) held at 1
  while a torque gain is active; otherwise free within ``[1 / (1 + tol), 1 + tol]``
  (``tol = scale_tolerance``, the URDF's uncertainty). A fit that wants it outside is
  held at the bound: a larger scale change is a torque gain (the same motion; step 4
  of the identification method), which the selection tests on held-out data like any effect. Except when
  the wanted scale is at or below :data:`UNFIXED_SCALE`: the log's command does not
  fix the scale (with little torque the equations are homogeneous in the inertias,
  and least squares shrink them towards the trivial solution 0), so the scale is held
  at the URDF's, 1. Holding it at the bound there put it at 0.800 on 10 of 12 real
  logs, with no evidence for that value;
* combinations of base parameters that this log does not excite (relative singular
  value of the equilibrated regressor below ``rcond``) kept at the URDF's values;
* the effects' bounds (friction >= 0, ...), by :func:`scipy.optimize.lsq_linear`.

Sticking. Where an active friction effect declares the arm at rest
(:meth:`Effect.reaction_intervals`), static friction is set-valued: the arm's torque
there is the reaction that holds it, an unknown of its own in each such interval.
Those unknowns are eliminated exactly: the filtered rows (regressor, effect columns
and torque) are projected onto the orthogonal complement of the filtered unit
impulses of the arm rows at those intervals (:meth:`Fitter._reaction_basis`), on the
training and the held-out segment alike. Whatever the arm row holds in a stuck
interval (the reaction, the smoother's spread of the stop, a wrong friction sign
near the reversal) then leaves no trace in the residual, and the remaining rows are
fitted as before. The projection's removed samples are counted as parameters by the
selection's F-test (:meth:`Fitter.reaction_dof`). On the Coulomb log of ``tests/test_identify_effects.py``
the held-out error after the fit went from 2.6e-4 N m (the reaction written from the
momentum with the arm's rate set to zero) to 3.7e-5 N m, at 1.3 times the clean twin's
floor (docs/identification.md, "Stuck intervals and the Coulomb fit").

The directions projected out are those of the filtered impulses with a singular value
above :data:`REACTION_RCOND` of the largest: every direction, so that a torque inside a
rest leaves the fit unchanged to rounding (at 1e-6 a torque of +-0.05 N m inside the rests
moved the Coulomb levels by 5e-9 relative, and by 7e-8 with the law's stops added to the rests;
at 1e-8 and 1e-10 within the test's 1e-8). The choice trades that invariance against the
information the nearly dependent directions hold: on the armature round trip
(``tests/test_identify_roundtrip.py::test_armature_comes_back``, 12 s) the standard error of
``b_emf`` is 22.4 / 24.4 / 25.6 % of it at 1e-6 / 1e-8 / 1e-10 (the test asks < 25 %).
The filtered impulses of neighbouring
intervals are nearly parallel, and a
direction removes the share of the filtered noise it carries, not one sample: the
standard errors count the directions through ``tr(P K P)`` (:func:`_filtered_noise_cov`),
with ``K`` the filtered error's covariance (:func:`noise_kernel`). The F-test keeps its
count of ``2 B`` per second of rest, at least one per rest (:meth:`Fitter.reaction_dof`;
docs/identification.md, "The round trip: rests and standard errors", says why); the test of
a friction law against its own reactions, where both fits share the projection, counts the
held-out samples by the noise share (:meth:`Fitter.projected_samples`).
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import signal
from scipy.linalg import block_diag, toeplitz
from scipy.optimize import lsq_linear

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, Tie, holding_drive, law_stops

__all__ = ["Active", "FitResult", "Fitter"]

logger = logging.getLogger(__name__)

Settings = dict[str, float]
DESIGN_CACHE = 64  # [-] most recent effect designs and filtered rows kept
REACTION_RCOND = 1e-8  # [-] filtered rest impulses: relative singular value of the directions projected out
UNFIXED_SCALE = 0.25  # [-] a wanted inertia scale at or below this: the log does not fix the scale


def scale_was_held(wanted: float, scale: float) -> bool:
    """Whether a fit was given another inertia scale than the one it wanted (held at a bound, or at 1)."""
    return bool(abs(wanted - scale) > 1e-12)


@dataclass
class Active:
    """An effect in the model with its nonlinear settings."""

    effect: Effect
    settings: Settings = field(default_factory=dict)

    def key(self) -> tuple[str, tuple[tuple[str, float], ...]]:
        """A hashable identity."""
        return self.effect.name, tuple(sorted(self.settings.items()))


@dataclass
class FitResult:
    """A fitted model.

    Attributes:
        active: the effects with their settings.
        beta: base parameters, (nb,).
        coeffs: linear coefficients per active effect.
        params: physical parameters per active effect.
        residual_train: filtered training residual, (m_train, 2) [N m].
        residual_holdout: filtered held-out residual, (m_holdout, 2) [N m].
        scale: inertia scale relative to the URDF [-].
        scale_wanted: the scale the fit reached before the range ``[1 / (1 + tol), 1 + tol]``
            was imposed (equal to ``scale`` inside it) [-].
        unidentified: base-parameter combinations held at the URDF's values (unit vectors, (nb,)).
        beta_se: standard errors of ``beta``, (nb,) (0 for the held combinations) [units of beta].
        coeff_cov: covariance of each active effect's linear coefficients, (k, k) each.
        params_se: standard errors of each active effect's parameters (NaN for a nonlinear
            setting, fixed by the search and not by the linear fit).
        ties: the structural ties the fit imposed between effects' coefficients
            (:meth:`.effects.base.Effect.tie`).
    """

    active: list[Active]
    beta: np.ndarray
    coeffs: list[np.ndarray]
    params: list[dict[str, float]]
    residual_train: np.ndarray
    residual_holdout: np.ndarray
    scale: float
    unidentified: list[np.ndarray]
    scale_wanted: float = float("nan")
    beta_se: np.ndarray = field(default_factory=lambda: np.zeros(0))
    coeff_cov: list[np.ndarray] = field(default_factory=list)
    params_se: list[dict[str, float]] = field(default_factory=list)
    ties: list[Tie] = field(default_factory=list)

    def wald(self, i: int) -> float:
        """Wald statistic ``c^T Cov^-1 c`` of the ``i``-th active effect's linear coefficients [-].

        The effect's 95 % confidence region of the coefficients contains zero when this is
        below the chi-square quantile ``chi2_k(0.95)`` (``1.96^2`` for one coefficient).
        """
        c, cov = self.coeffs[i], self.coeff_cov[i]
        if c.size == 0:
            return float("inf")
        return float(c @ np.linalg.pinv(cov, rcond=1e-12, hermitian=True) @ c)

    @property
    def rss_train(self) -> float:
        """Training residual sum of squares [N^2 m^2]."""
        return float(np.sum(self.residual_train**2))

    @property
    def rss_holdout(self) -> float:
        """Held-out residual sum of squares [N^2 m^2]."""
        return float(np.sum(self.residual_holdout**2))

    def rmse_holdout(self) -> tuple[float, float]:
        """Held-out RMS residual of each joint (arm, pendulum) [N m]."""
        r = self.residual_holdout
        return float(np.sqrt(np.mean(r[:, 0] ** 2))), float(np.sqrt(np.mean(r[:, 1] ** 2)))

    def combined_holdout(self) -> float:
        """``R = sqrt(rmse_arm^2 + rmse_pend^2)`` on the held-out segment [N m]."""
        a, p = self.rmse_holdout()
        return float(np.hypot(a, p))

    @property
    def scale_held(self) -> bool:
        """The fit wanted an inertia scale outside its range (held at the bound, or at 1)."""
        return scale_was_held(self.scale_wanted, self.scale)

    def params_of(self, name: str) -> dict[str, float] | None:
        """Parameters of an active effect, or None."""
        for a, p in zip(self.active, self.params):
            if a.effect.name == name:
                return p
        return None


def _null_space(C: np.ndarray, n: int) -> np.ndarray:
    if C.shape[0] == 0:
        return np.eye(n)
    _, s, vt = np.linalg.svd(C)
    rank = int(np.sum(s > 1e-12 * max(s.max(), 1e-300)))
    out: np.ndarray = vt[rank:].T
    return out


def _tie_matrix(active: list[Active], ks: list[int]) -> tuple[np.ndarray | None, list[Tie]]:
    """The matrix ``T`` of the model's ties, every coefficient ``c = T c_free``, and the ties; ``(None, [])`` if none.

    Block-diagonal over the active effects (``ks`` their coefficient counts): an effect's
    :meth:`.effects.base.Effect.tie` with the others, or the identity.
    """
    ties = [a.effect.tie([b.effect for b in active if b is not a]) for a in active]
    if all(t is None for t in ties):
        return None, []
    T: np.ndarray = block_diag(*(np.eye(k) if t is None else t.matrix() for t, k in zip(ties, ks)))
    return T, [t for t in ties if t is not None]


def _params_se(active: Active, c: np.ndarray, cov: np.ndarray) -> dict[str, float]:
    """Standard errors of an effect's parameters: the coefficients' covariance through ``params``'s Jacobian.

    ``params`` is linear in the coefficients for most effects; the Jacobian is taken by
    central differences (step 1e-6 of the coefficient's scale). A parameter that does not
    depend on the coefficients (a nonlinear setting) has no standard error from the
    linear fit: NaN.
    """
    base = active.effect.params(c, active.settings)
    if c.size == 0:
        return {k: float("nan") for k in base}
    J = np.zeros((len(base), c.size))
    for j in range(c.size):
        h = 1e-6 * max(abs(float(c[j])), float(np.sqrt(max(cov[j, j], 0.0))), 1e-300)
        up, dn = c.copy(), c.copy()
        up[j] += h
        dn[j] -= h
        pu, pd = active.effect.params(up, active.settings), active.effect.params(dn, active.settings)
        J[:, j] = [(pu[k] - pd[k]) / (2 * h) for k in base]
    var = np.einsum("ij,jk,ik->i", J, cov, J)
    dependent = np.any(J != 0.0, axis=1)
    return {
        k: float(np.sqrt(max(v, 0.0))) if dep else float("nan") for k, v, dep in zip(base, var, dependent)
    }


NOISE_EXPONENTS = (0.0, 4.0)  # [-] the unfiltered error density: a white part and a part rising as f^4
KERNEL_TAIL = 1e-12  # [-] the filtered-noise autocovariance is cut where it falls below this of its peak
SHAPE_BAND = 2.0  # [f_c] the residual's periodogram below this frequency fixes the density's shape


def filtered_density(prep: Any, f: np.ndarray, exponent: float) -> np.ndarray:
    """Density of the filtered residual for an unfiltered density ``(f / f_c)^exponent``: ``|H|^4 (f / f_c)^exponent``.

    ``H`` is one pass of the residual filter ``F`` (which runs forward and backward).
    """
    _, h = signal.sosfreqz(prep.sos, worN=f, fs=1.0 / prep.ts)
    out: np.ndarray = np.abs(h) ** 4 * (f / prep.config.cutoff) ** exponent
    return out


def noise_kernel(prep: Any, exponent: float) -> np.ndarray:
    """Autocovariance of the filtered residual for the unfiltered density ``(f / f_c)^exponent``, lags ``-L..L``.

    Two densities span the model of the interval error: encoder quantisation (the
    floor) is white in the angles, and the momentum balance differentiates the angle
    twice (rate, then the momentum's difference), so its density rises as ``f^4``;
    what the model lacks or misstates (friction near a reversal, a spring) is slow and
    is taken as white. ``c`` is the inverse transform of :func:`filtered_density`: inside
    a segment ``Cov(F e) = sigma^2 K`` with ``K`` the Toeplitz matrix of ``c``.
    """
    nfft = 1 << int(np.ceil(np.log2(64.0 / (prep.config.cutoff * prep.ts))))
    c = np.fft.irfft(filtered_density(prep, np.fft.rfftfreq(nfft, prep.ts), exponent), nfft)
    c = np.concatenate((c[nfft // 2 + 1 :], c[: nfft // 2 + 1]))
    mid = c.size // 2
    keep = np.flatnonzero(np.abs(c) > KERNEL_TAIL * c[mid])
    half = int(max(mid - keep.min(), keep.max() - mid))
    out: np.ndarray = c[mid - half : mid + half + 1]
    return out


def kernel_apply(c: np.ndarray, X: np.ndarray) -> np.ndarray:
    """``K X`` for the Toeplitz ``K`` of the symmetric kernel ``c`` on the rows of ``X`` (m, k)."""
    if X.shape[0] == 0 or X.shape[1] == 0:
        return np.zeros_like(X)
    out: np.ndarray = signal.fftconvolve(X, c[:, None], mode="same", axes=0)
    return out


def kernel_trace(c: np.ndarray, m: int) -> float:
    """``tr K`` of the ``m x m`` Toeplitz matrix of the kernel ``c``."""
    return float(m * c[c.size // 2])


def density_shape(prep: Any, r: np.ndarray, units: list[float] | None = None) -> np.ndarray:
    """Shares of the :data:`NOISE_EXPONENTS` densities in one joint's filtered residual ``r`` (m,), summing to 1.

    Non-negative least squares of the residual's periodogram below :data:`SHAPE_BAND`
    ``f_c`` on the filtered densities (:func:`filtered_density`), each scaled to unit
    variance, so that a weight is that part's share of the filtered residual's variance.
    A residual without power in the band is taken as quantisation alone. ``units``: the
    densities' variances (the kernels' zero lags), computed here when not given.
    """
    from scipy.optimize import nnls

    fallback = np.zeros(len(NOISE_EXPONENTS))
    fallback[-1] = 1.0
    m = r.size
    nfft = 1 << int(np.ceil(np.log2(max(2 * m, 16))))
    f = np.fft.rfftfreq(nfft, prep.ts)
    band = (f > 0) & (f <= SHAPE_BAND * prep.config.cutoff)
    pgram = np.abs(np.fft.rfft(r, nfft)) ** 2
    if not np.any(band) or not np.any(pgram[band] > 0):
        return fallback
    if units is None:
        units = [float(k[k.size // 2]) for k in (noise_kernel(prep, e) for e in NOISE_EXPONENTS)]
    cols = [filtered_density(prep, f[band], e) / u for e, u in zip(NOISE_EXPONENTS, units)]
    X = np.stack(cols, axis=1)
    scale = X.max(axis=0)
    w, _ = nnls(X / scale, pgram[band] / pgram[band].max())
    w = w / scale
    total = float(np.sum(w))
    if not total > 0:
        return fallback
    out: np.ndarray = w / total
    return out


def density_mix(prep: Any, r: np.ndarray, parts: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The kernel of one joint's residual density, and its weights (:func:`density_shape`).

    ``parts`` are the :data:`NOISE_EXPONENTS` kernels (:func:`noise_kernel`); the mix is
    ``sum_i w_i c_i / c_i(0)``, each part scaled to unit variance, centred on the longest.
    """
    half = max(c.size for c in parts) // 2
    w = density_shape(prep, r, [float(c[c.size // 2]) for c in parts])
    mixed = np.zeros(2 * half + 1)
    for wi, ci in zip(w, parts):
        h = ci.size // 2
        mixed[half - h : half + h + 1] += wi * ci / ci[h]
    return mixed, w


def one_joint_cov(prep: Any, A: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Covariance of one joint's least squares ``y = A c + r`` by the fit's noise model (:func:`_filtered_noise_cov`).

    The joint's rows alone, no rest projection: its kernel is read from ``r``
    (:func:`density_mix`) and the other joint has no rows.
    """
    m, p = A.shape
    c, _ = density_mix(prep, r, [noise_kernel(prep, e) for e in NOISE_EXPONENTS])
    A2, r2 = np.zeros((2 * m, p)), np.zeros(2 * m)
    A2[0::2], r2[0::2] = A, r
    ginv = np.linalg.pinv(A.T @ A)
    return _filtered_noise_cov(A2, r2, ginv, [c, c], [kernel_trace(c, m), 1.0])


def _filtered_noise_cov(
    A: np.ndarray, r: np.ndarray, ginv: np.ndarray, kernels: list[np.ndarray], traces: list[float]
) -> np.ndarray:
    """Covariance of the least-squares solution for the filter's own correlation of the residual.

    Model: the unfiltered interval error of joint ``j`` has the density shape of
    ``kernels[j]`` (:func:`density_shape` of the residual) and an unknown level
    ``sigma_j^2``; the filtered, rest-projected residual is then ``P F e`` with
    ``Cov = sigma_j^2 P K_j P`` (``K_j`` the Toeplitz matrix of the kernel), and
    ``Cov(x) = G^-1 (sum_j sigma_j^2 A_j^T K_j A_j) G^-1`` (``G = A^T A``, ``A = P A``
    already projected, ``A_j`` its rows of joint ``j``). ``sigma_j^2`` solve the two
    expected residual sums of squares, ``E[r_j^T r_j] = sigma_j^2 (t_j - 2 tr(G^-1 B_j)) +
    sum_k sigma_k^2 tr(G^-1 B_k G^-1 A_j^T A_j)`` with ``B_j = A_j^T K_j A_j`` and ``t_j =
    tr(P_j K_j P_j)`` (``traces[j]``): every fitted parameter and every projected rest
    direction is counted by the share of the filtered noise it removes (a direction near
    the top of the filtered impulses' spectrum counts one sample, a nearly null one nothing).
    """
    p = A.shape[1]
    if p == 0:
        return np.zeros((0, 0))
    rows = [A[0::2], A[1::2]]
    res = [r[0::2], r[1::2]]
    B = [Aj.T @ kernel_apply(c, Aj) for Aj, c in zip(rows, kernels)]
    AA = [Aj.T @ Aj for Aj in rows]
    coef = np.zeros((2, 2))
    for j in range(2):
        for k in range(2):
            coef[j, k] = float(np.trace(ginv @ B[k] @ ginv @ AA[j]))
        coef[j, j] += float(traces[j]) - 2.0 * float(np.trace(ginv @ B[j]))
    rss = np.array([float(x @ x) for x in res])
    try:
        sig2 = np.linalg.solve(coef, rss)
    except np.linalg.LinAlgError:
        sig2 = rss / np.maximum(np.diag(coef), 1e-300)
    if np.any(sig2 < 0):  # few samples per parameter: the joint-wise estimate
        sig2 = rss / np.maximum(np.diag(coef), 1e-300)
    sig2 = np.maximum(sig2, 0.0)
    mid = sig2[0] * B[0] + sig2[1] * B[1]
    out: np.ndarray = ginv @ mid @ ginv
    return out


class Fitter:
    """Fits models on one prepared log (filters and caches every design once).

    Args:
        ctx: the effect context (prepared log, base parameters...).
        refit_inertia: refit the base parameters (False keeps the URDF's).
        scale_tolerance: allowed relative inertia-scale error without a torque gain.
        rcond: relative singular value below which a base-parameter combination is not identified.
    """

    def __init__(
        self,
        ctx: EffectContext,
        refit_inertia: bool = True,
        scale_tolerance: float = 0.25,
        rcond: float = 1e-3,
    ) -> None:
        self.ctx = ctx
        self.refit_inertia = refit_inertia
        self.scale_tolerance = float(scale_tolerance)
        self.rcond = float(rcond)
        prep = ctx.prepared
        self._phi = {s: prep.filtered(ctx.phi_b, s) for s in ("train", "holdout")}
        u = ctx.arm(prep.tau)
        self._u = {s: prep.filtered(u, s) for s in ("train", "holdout")}
        self._cache: dict[object, tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None, object]] = {}
        self._designs: OrderedDict[object, Any] = OrderedDict()
        self.evaluations = 0

    # ----------------------------------------------------------------- designs
    def design(self, active: Active) -> Design:
        """The (unfiltered) design of an effect at its settings (least-recently-used cache)."""
        d: Design = self._lru(
            ("design", active.key()), lambda: active.effect.design(self.ctx, active.settings)
        )
        return d

    def _lru(self, key: object, make: Callable[[], Any]) -> Any:
        """``make()`` cached under ``key``, keeping the :data:`DESIGN_CACHE` most recent designs and rows.

        The nonlinear searches evaluate many settings once each; a bounded cache keeps the
        memory linear in the log's length, not in the number of evaluations.
        """
        if key in self._designs:
            self._designs.move_to_end(key)
            return self._designs[key]
        value = make()
        self._designs[key] = value
        if len(self._designs) > DESIGN_CACHE:
            self._designs.popitem(last=False)
        return value

    # --------------------------------------------------------------------- fit
    def fit(self, active: list[Active]) -> FitResult:
        """The least-squares fit of the base parameters and the coefficients of ``active``."""
        self.evaluations += 1
        bp = self.ctx.bp
        designs = [self.design(a) for a in active]
        ks = [d.columns.shape[2] for d in designs]
        anchored = any(a.effect.anchors_scale for a in active)
        lower = np.concatenate([d.lower for d in designs]) if designs else np.zeros(0)
        upper = np.concatenate([d.upper for d in designs]) if designs else np.zeros(0)
        T, ties = _tie_matrix(active, ks)
        if T is not None:  # c = T c_free: a free coefficient's bounds are the tightest of those it sets
            lower = np.array([lower[T[:, j] > 0].max() for j in range(T.shape[1])])
            upper = np.array([upper[T[:, j] > 0].min() for j in range(T.shape[1])])
        react = self._reaction(active)
        rkey = None if react is None else react.tobytes()
        Ab, Ae, y = self._rows(active, react, rkey, "train")
        if T is not None:
            Ae = Ae @ T
        g_nom = float(bp.gravity_row @ bp.nominal)
        rows = [bp.lateral_row]
        rhs = [0.0]
        if anchored:
            rows.append(bp.gravity_row)
            rhs.append(0.0)
        dbeta, c, unident, cov = self._solve(Ab, Ae, y, np.array(rows), np.array(rhs), lower, upper, rkey)
        s = 1.0 + float(bp.gravity_row @ dbeta) / g_nom
        wanted = s
        hi, lo = 1.0 + self.scale_tolerance, 1.0 / (1.0 + self.scale_tolerance)
        if self.refit_inertia and not anchored and not lo <= s <= hi:
            target = 1.0 if s <= UNFIXED_SCALE else (hi if s > hi else lo)
            rows.append(bp.gravity_row)
            rhs.append((target - 1.0) * g_nom)
            dbeta, c, unident, cov = self._solve(Ab, Ae, y, np.array(rows), np.array(rhs), lower, upper, rkey)
            s = target
        beta = bp.nominal + dbeta
        res = {"train": (y - Ab @ dbeta - Ae @ c).reshape(-1, 2)}
        A1, A2, yy = self._rows(active, react, rkey, "holdout")
        if T is not None:
            A2 = A2 @ T
        res["holdout"] = (yy - A1 @ dbeta - A2 @ c).reshape(-1, 2)
        W, ginv, A = cov
        nw = W.shape[1]
        kernels, traces = self.noise_model(react, rkey, res["train"])
        cov_x = _filtered_noise_cov(A, res["train"].reshape(-1), ginv, kernels, traces)
        beta_se = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", W, cov_x[:nw, :nw], W), 0.0))
        if T is not None:  # back to every effect's own coefficients
            c = T @ c
            t_full = block_diag(np.eye(nw), T)
            cov_x = t_full @ cov_x @ t_full.T
        coeffs, params, coeff_cov, params_se = [], [], [], []
        i = 0
        for a, k in zip(active, ks):
            ci = c[i : i + k]
            cc = cov_x[nw + i : nw + i + k, nw + i : nw + i + k]
            i += k
            coeffs.append(ci)
            params.append(a.effect.params(ci, a.settings))
            coeff_cov.append(cc)
            params_se.append(_params_se(a, ci, cc))
        return FitResult(
            active=list(active),
            beta=beta,
            coeffs=coeffs,
            params=params,
            residual_train=res["train"],
            residual_holdout=res["holdout"],
            scale=s,
            unidentified=unident,
            scale_wanted=wanted,
            beta_se=beta_se,
            coeff_cov=coeff_cov,
            params_se=params_se,
            ties=ties,
        )

    def evaluate(self, active: list[Active], coeffs: list[np.ndarray]) -> FitResult:
        """The residuals of ``active`` with the given coefficients and the URDF's inertias; nothing fitted.

        How a saved model is checked on another log (``--validate``).
        """
        react = self._reaction(active)
        rkey = None if react is None else react.tobytes()
        c = np.concatenate(coeffs) if coeffs else np.zeros(0)
        res = {}
        for seg in ("train", "holdout"):
            _, Ae, y = self._rows(active, react, rkey, seg)
            res[seg] = (y - Ae @ c).reshape(-1, 2)
        params = [a.effect.params(ci, a.settings) for a, ci in zip(active, coeffs)]
        beta = self.ctx.bp.nominal.copy()
        return FitResult(list(active), beta, list(coeffs), params, res["train"], res["holdout"], 1.0, [], 1.0)

    def law_stops(self, fit: FitResult, i: int) -> np.ndarray | None:
        """The stops the fitted arm law of ``fit.active[i]`` predicts (:func:`.effects.base.law_stops`), or None.

        The drive (:func:`.effects.base.holding_drive`) is computed with the fit's base
        parameters and the interval torques of its other effects, the arm's friction laws
        (those with :meth:`Effect.arm_friction` fields: zero at rest) left out.
        """
        band = fit.active[i].effect.static_band(fit.params[i])
        if band is None:
            return None
        other = np.zeros((self.ctx.n, 2))
        for a, c, p in zip(fit.active, fit.coeffs, fit.params):
            if a.effect.arm_friction(p) is not None:
                continue
            d = self.design(a)
            other += d.columns @ c
            if d.offset is not None:
                other += d.offset
        drive = holding_drive(self.ctx, fit.beta, other)
        return law_stops(self.ctx.prepared, drive, band)

    def effect_columns(self, fit: FitResult) -> tuple[np.ndarray, np.ndarray]:
        """The filtered effect columns of ``fit`` on the training and held-out rows, ``(2 m, k)`` each.

        The columns the fit's effect coefficients multiply (arm and pendulum rows
        interleaved, the rest reactions projected out), for refitting them with a traced term.
        """
        react = self._reaction(fit.active)
        rkey = None if react is None else react.tobytes()
        train = self._rows(fit.active, react, rkey, "train")[1]
        return train, self._rows(fit.active, react, rkey, "holdout")[1]

    def _rows(
        self, active: list[Active], react: np.ndarray | None, rkey: bytes | None, seg: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Filtered least-squares rows of one segment: ``(A_base, A_effects, y)`` (blocks cached).

        Without reaction intervals these are the filtered regressor, effect columns and
        torque. In the reaction intervals the arm's friction is the reaction (static
        friction is set-valued): every arm torque there is replaced by the one that
        holds the arm still, ``tau - Phi0 beta - effects`` with ``Phi0`` the interval
        regressor of the motion with the arm's rate set to zero at the stuck samples
        (:meth:`_stuck_regressor`). The arm row of those intervals then reads
        ``(Phi0 - Phi) beta`` with no torque and no effect: the smoothing leaks some arm
        motion into the stuck samples, and the filter sees that leak balanced by its
        counterpart outside them instead of a torque impulse.
        """
        bp = self.ctx.bp
        nb = bp.nb
        bkey = ("base", rkey, seg)
        if bkey not in self._cache:
            phi, u = self._phi[seg], self._u[seg]
            Ab0 = phi.reshape(-1, nb)
            y0 = (u - np.einsum("mij,j->mi", phi, bp.nominal)).reshape(-1)
            if react is not None:
                Q = self._reaction_basis(react, rkey, seg)
                Ab0 = Ab0 - Q @ (Q.T @ Ab0)
                y0 = y0 - Q @ (Q.T @ y0)
            self._cache[bkey] = (Ab0, y0, None)  # type: ignore[assignment]
        Ab, y, _ = self._cache[bkey]
        y = y.copy()  # type: ignore[union-attr]
        parts = []
        for a in active:
            E, o = self._lru(("rows", a.key(), rkey, seg), lambda a=a: self._effect_rows(a, react, seg))  # type: ignore[misc]  # a lambda with a default binding the loop variable
            parts.append(E)
            if o is not None:
                y = y + o
        Ae = np.hstack(parts) if parts else np.zeros((len(y), 0))
        return Ab, Ae, y  # type: ignore[return-value]

    def _reaction_basis(self, react: np.ndarray, rkey: bytes | None, seg: str) -> np.ndarray:
        """Orthonormal basis of the filtered arm-row impulses at the reaction intervals of ``seg``, (2 m, r).

        The span of the free reactions' filtered rows: projecting a column onto its
        complement fits one free arm torque per reaction interval and removes it.
        """
        key = ("rbasis", rkey, seg)
        if key not in self._cache:
            prep = self.ctx.prepared
            sl = prep.segment_slices()[0 if seg == "train" else 1]
            idx = react[(react >= sl.start) & (react < sl.stop)]
            X = np.zeros((prep.n, idx.size))
            X[idx, np.arange(idx.size)] = 1.0
            F = prep.filtered(X, seg)
            Z = np.zeros((F.shape[0] * 2, idx.size))
            Z[0::2] = F
            if idx.size:
                U, sv, _ = np.linalg.svd(Z, full_matrices=False)
                Q = U[:, sv > REACTION_RCOND * sv.max()]
            else:
                Q = np.zeros((Z.shape[0], 0))
            self._cache[key] = (Q, None, None)  # type: ignore[assignment]
        return self._cache[key][0]  # type: ignore[return-value]

    def _effect_rows(
        self, active: Active, react: np.ndarray | None, seg: str
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """An effect's filtered columns (negated) and fixed part on one segment, zero in the reaction intervals."""
        prep = self.ctx.prepared
        d = self.design(active)
        cols, off = d.columns, d.offset
        if react is not None:
            cols = cols.copy()
            cols[react, 0, :] = 0.0
            if off is not None:
                off = off.copy()
                off[react, 0] = 0.0
        fc = prep.filtered(cols, seg)
        E = -fc.reshape(fc.shape[0] * 2, fc.shape[2])
        o = None if off is None else prep.filtered(off, seg).reshape(-1)
        if react is not None:
            Q = self._reaction_basis(react, react.tobytes(), seg)
            E = E - Q @ (Q.T @ E)
            o = None if o is None else o - Q @ (Q.T @ o)
        return E, o

    def kernel(self, exponent: float = NOISE_EXPONENTS[-1]) -> np.ndarray:
        """The filtered-noise autocovariance of this log's residual filter (:func:`noise_kernel`, cached)."""
        key = ("kernel", exponent)
        if key not in self._cache:
            self._cache[key] = (noise_kernel(self.ctx.prepared, exponent), None, None)  # type: ignore[assignment]
        return self._cache[key][0]  # type: ignore[return-value]

    def _rest_kernel(
        self, react: np.ndarray | None, rkey: bytes | None, seg: str, exponent: float = NOISE_EXPONENTS[-1]
    ) -> float:
        """``tr(P K P)`` of the arm rows of ``seg``: the filtered noise they keep after the rests (cached)."""
        m = self._phi[seg].shape[0]
        c = self.kernel(exponent)
        tk = kernel_trace(c, m)
        if react is None:
            return tk
        key = ("rkernel", rkey, seg, exponent)
        if key not in self._cache:
            Qa = self._reaction_basis(react, rkey, seg)[0::2]
            t = tk - float(np.sum(Qa * kernel_apply(c, Qa)))
            self._cache[key] = (t, None, None)  # type: ignore[assignment]
        return self._cache[key][0]  # type: ignore[return-value]

    def noise_model(
        self, react: np.ndarray | None, rkey: bytes | None, residual: np.ndarray
    ) -> tuple[list[np.ndarray], list[float]]:
        """Per joint, the kernel of the training residual's density and ``tr(P_j K_j P_j)``.

        The density is the mix of :data:`NOISE_EXPONENTS` that :func:`density_shape` reads
        from the residual ``(m, 2)``; the trace is the filtered noise the joint's rows keep.
        """
        m = self._phi["train"].shape[0]
        parts = [self.kernel(e) for e in NOISE_EXPONENTS]
        kernels, traces = [], []
        for j in range(2):
            c, w = density_mix(self.ctx.prepared, residual[:, j], parts)
            t = 0.0
            for wi, ci, e in zip(w, parts, NOISE_EXPONENTS):
                tr = self._rest_kernel(react, rkey, "train", e) if j == 0 else kernel_trace(ci, m)
                t += wi * tr / ci[ci.size // 2]
            kernels.append(c)
            traces.append(t)
        return kernels, traces

    def projected_samples(self, fit: FitResult) -> float:
        """Independent held-out samples that ``fit``'s residual keeps after its reactions' projection, both joints [-].

        The noise-share count ``tr(P K P)^2 / tr((P K P)^2)`` per joint, with ``K`` the filtered
        error's covariance on the held-out segment (the density :meth:`noise_model` reads from
        the training residual) and ``P`` the projection off the reactions' filtered impulses
        (the arm's rows; the identity for the pendulum's and without reactions). A direction
        removes the share of the noise it carries: a long rest about ``2 B`` per second, an
        isolated interval a small fraction of one sample
        (``tests/test_identify_select.py``; docs/identification.md, "The round trip: rests and
        standard errors").
        """
        react = self._reaction(fit.active)
        rkey = None if react is None else react.tobytes()
        kernels, _ = self.noise_model(react, rkey, fit.residual_train)
        m = fit.residual_holdout.shape[0]
        Qa = self._reaction_basis(react, rkey, "holdout")[0::2] if react is not None else np.zeros((m, 0))
        total = 0.0
        for j, c in enumerate(kernels):
            h = c.size // 2
            col = np.zeros(m)
            col[: min(h + 1, m)] = c[h : h + min(h + 1, m)]
            K = toeplitz(col)
            if j == 0 and Qa.shape[1]:
                KQ = K @ Qa
                K = K - KQ @ Qa.T - Qa @ KQ.T + Qa @ (Qa.T @ KQ) @ Qa.T  # P K P, P = I - Qa Qa^T
            total += float(np.trace(K) ** 2 / np.sum(K * K))
        return total

    def reaction_dof(self, active: list[Active], seg: str = "holdout") -> float:
        """Independent samples of ``seg`` that the free reactions of ``active`` remove (both joints) [-].

        ``2 B`` per second of reaction intervals (``B`` the filter's noise bandwidth),
        at least one per run of consecutive intervals: a rest shorter than the
        filter's resolution still removes one.
        """
        react = self._reaction(active)
        if react is None:
            return 0.0
        prep = self.ctx.prepared
        kept = prep.kept(seg)
        idx = react[(react >= kept.min()) & (react <= kept.max())] if kept.size else react[:0]
        if idx.size == 0:
            return 0.0
        starts = np.flatnonzero(np.diff(idx) > 1) + 1
        lengths = np.diff(np.concatenate(([0], starts, [idx.size])))
        per = 2.0 * prep.noise_bandwidth * prep.ts
        return float(np.sum(np.maximum(lengths * per, 1.0)))

    def _reaction(self, active: list[Active]) -> np.ndarray | None:
        idx = [a.effect.reaction_intervals(self.ctx) for a in active]
        found: list[np.ndarray] = [i for i in idx if i is not None]
        return np.unique(np.concatenate(found)) if found else None

    def _solve(
        self,
        Ab: np.ndarray,
        Ae: np.ndarray,
        y: np.ndarray,
        C: np.ndarray,
        d: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        rkey: bytes | None = None,
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """``(dbeta, c, unidentified, (W, Ginv, A))``: ``dbeta = d0 + W x_w``, ``A`` the rows of ``(x_w, c)``.

        ``Ginv = (A^T A)^-1``.
        """
        d0, W, unident = self._subspace(Ab, C, d, rkey)
        dbeta, c, unident, ginv = self._bounded(Ab, Ae, y, d0, W, lower, upper, unident)
        return dbeta, c, unident, (W, ginv, np.hstack((Ab @ W, Ae)))

    def _subspace(
        self, Ab: np.ndarray, C: np.ndarray, d: np.ndarray, rkey: bytes | None
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Particular solution of the constraints and the identified directions (cached)."""
        key = ("subspace", rkey, C.tobytes(), d.tobytes())
        if key in self._cache:
            return self._cache[key]  # type: ignore[return-value]
        nb = Ab.shape[1]
        unident: list[np.ndarray] = []
        if self.refit_inertia:
            d0 = np.linalg.lstsq(C, d, rcond=None)[0] if C.shape[0] else np.zeros(nb)
            N = _null_space(C, nb)
            B = Ab @ N
            norms = np.linalg.norm(B, axis=0)
            norms[norms == 0] = 1.0
            _, s, vt = np.linalg.svd(B / norms, full_matrices=False)
            keep = s > self.rcond * s[0] if s.size else np.zeros(0, bool)
            V = (vt.T / norms[:, None])[:, keep] if s.size else np.zeros((N.shape[1], 0))
            W = N @ V
            for j in np.flatnonzero(~keep):
                w = N @ (vt[j] / norms)
                unident.append(w / np.linalg.norm(w))
        else:
            d0 = np.zeros(nb)
            W = np.zeros((nb, 0))
        self._cache[key] = (d0, W, unident)  # type: ignore[assignment]
        return d0, W, unident

    def _bounded(
        self,
        Ab: np.ndarray,
        Ae: np.ndarray,
        y: np.ndarray,
        d0: np.ndarray,
        W: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        unident: list[np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], np.ndarray]:
        yy = y - Ab @ d0
        A = np.hstack((Ab @ W, Ae))
        nw = W.shape[1]
        if A.shape[1] == 0:
            return d0, np.zeros(0), unident, np.zeros((0, 0))
        cn = np.linalg.norm(A, axis=0)
        cn[cn == 0] = 1.0
        lo = np.concatenate((np.full(nw, -np.inf), lower)) * cn
        hi = np.concatenate((np.full(nw, np.inf), upper)) * cn
        # the small normal-equation form: ||A x - y||^2 = ||R x - z||^2 + const, R^T R = A^T A
        An = A / cn
        G = An.T @ An
        b = An.T @ yy
        try:
            # a column the log leaves all zero (torque_gain without input, with the URDF's inertias
            # the only column) makes G zero: its coefficient is then 0, not a singular solve
            trace = float(np.trace(G))
            jitter = 1e-13 * trace if trace > 0 else 1.0
            R = np.linalg.cholesky(G + jitter * np.eye(G.shape[0])).T
        except np.linalg.LinAlgError:
            R = np.linalg.qr(An, mode="r")
        z = np.linalg.solve(R.T, b)
        if np.all(np.isinf(lo)) and np.all(np.isinf(hi)):
            x = np.linalg.solve(R, z)
        else:
            x = lsq_linear(R, z, bounds=(lo, hi), method="bvls").x
        x = x / cn
        ginv = np.linalg.pinv(G, rcond=1e-12, hermitian=True) / np.outer(cn, cn)
        return d0 + W @ x[:nw], x[nw:], unident, ginv
