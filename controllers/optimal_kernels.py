"""Compiled knots of the swing-up problem: RK4 of the lumped Furuta dynamics and its Jacobians.

The optimiser's knot (:class:`~furuta_pin.controllers.optimal.SwingUpProblem`) is one RK4 step of
``FurutaModel``'s forward dynamics under a held arm torque, with the rig's friction smoothed.
Called from Python per knot through Pinocchio it costs about 0.3 ms with its Jacobians, which is
what kept the NMPC above its period. This module evaluates the same knot compiled (numba, through
:func:`~furuta_pin.controllers.kernel.njit`), on the lumped form of any two-joint fixed-base chain
(the structure ``sim/compiled.py`` documents): ``M11 = a0 + a1 cos p + a2 sin p + a3 cos 2p + a4
sin 2p``, ``M12 = b0 + b1 cos p + b2 sin p``, ``M22`` constant, the potential bilinear in
``(1, cos a, sin a) x (1, cos p, sin p)``, and the Christoffel terms of ``M(p)``
(Acosta (2.11), Hernandez-Guzman (15.9)).

The coefficients are solved from ``FurutaModel.mass_matrix`` and ``FurutaModel.gravity`` (Pinocchio's
CRBA and generalised gravity) and the result is *checked*: :func:`knot_kernel` compares the
compiled ``xdot`` with Pinocchio's ABA at seeded random states, and returns ``None`` (the caller
keeps the Pinocchio path) when the largest relative error exceeds :data:`EXACT_TOL`.

Jacobians are analytic: ``d qdd = M^-1 (d r - dM qdd)`` with ``r = tau - h - g``, carried through the
four RK4 stages by the chain rule. :func:`knots` evaluates a whole horizon in one call (every
knot at its own state, with its Jacobians): the real-time iteration of
:mod:`furuta_pin.controllers.nmpc` linearises the horizon with it; :func:`rollout` is the same
for a held input sequence from one state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from furuta_pin.controllers.kernel import has_numba, njit
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["EXACT_TOL", "KnotKernel", "knot_kernel", "knots", "rollout", "step", "step_jacobians"]

#: Largest relative error of the compiled ``xdot`` against Pinocchio's ABA that is accepted.
EXACT_TOL = 1e-10

# parameter vector layout: 0-4 M11, 5-7 M12, 8 M22, 9-16 potential, 17 Coulomb [N m],
# 18 viscous [N m s/rad], 19 smoothing rate [rad/s], 20 pendulum damping [N m s/rad]
_NPRM = 21


@njit
def _xdot(c: np.ndarray, x: np.ndarray, u: float, out: np.ndarray, J: np.ndarray, jac: bool) -> None:
    """``xdot`` of the lumped model into ``out``; with ``jac`` also ``d xdot / d(x, u)`` into ``J`` (4, 5)."""
    a, p, va, vp = x[0], x[1], x[2], x[3]
    sp, cp = math.sin(p), math.cos(p)
    sa, ca = math.sin(a), math.cos(a)
    s2, c2 = 2.0 * sp * cp, cp * cp - sp * sp
    m11 = c[0] + c[1] * cp + c[2] * sp + c[3] * c2 + c[4] * s2
    dm11 = -c[1] * sp + c[2] * cp - 2.0 * c[3] * s2 + 2.0 * c[4] * c2
    m12 = c[5] + c[6] * cp + c[7] * sp
    dm12 = -c[6] * sp + c[7] * cp
    m22 = c[8]
    v = c[9:17]
    ka = v[2] + v[3] * cp + v[4] * sp
    ks = v[5] + v[6] * cp + v[7] * sp
    dka = -v[3] * sp + v[4] * cp
    dks = -v[6] * sp + v[7] * cp
    ga = -sa * ka + ca * ks
    gp = -v[0] * sp + v[1] * cp + ca * dka + sa * dks
    th = math.tanh(va / c[19])
    tau_a = u - c[17] * th - c[18] * va
    tau_p = -c[20] * vp
    r1 = tau_a - (dm11 * va * vp + dm12 * vp * vp) - ga
    r2 = tau_p + 0.5 * dm11 * va * va - gp
    det = m11 * m22 - m12 * m12
    i11, i12, i22 = m22 / det, -m12 / det, m11 / det
    qa = i11 * r1 + i12 * r2
    qp = i12 * r1 + i22 * r2
    out[0], out[1], out[2], out[3] = va, vp, qa, qp
    if not jac:
        return
    d2m11 = -c[1] * cp - c[2] * sp - 4.0 * c[3] * c2 - 4.0 * c[4] * s2
    d2m12 = -c[6] * cp - c[7] * sp
    d2ka = -v[3] * cp - v[4] * sp
    d2ks = -v[6] * cp - v[7] * sp
    dga_da = -ca * ka - sa * ks
    dga_dp = -sa * dka + ca * dks
    dgp_dp = -v[0] * cp - v[1] * sp + ca * d2ka + sa * d2ks
    # d r / d(a, p, va, vp, u), then the dM/dp qdd term on the p column
    dr1 = (
        -dga_da,
        -(d2m11 * va * vp + d2m12 * vp * vp) - dga_dp - (dm11 * qa + dm12 * qp),
        -c[17] * (1.0 - th * th) / c[19] - c[18] - dm11 * vp,
        -(dm11 * va + 2.0 * dm12 * vp),
        1.0,
    )
    dr2 = (-dga_dp, 0.5 * d2m11 * va * va - dgp_dp - dm12 * qa, dm11 * va, -c[20], 0.0)
    for j in range(5):
        J[0, j] = 0.0
        J[1, j] = 0.0
        J[2, j] = i11 * dr1[j] + i12 * dr2[j]
        J[3, j] = i12 * dr1[j] + i22 * dr2[j]
    J[0, 2] = 1.0
    J[1, 3] = 1.0


@njit
def _chain(J: np.ndarray, P: np.ndarray, ch: float, D: np.ndarray) -> None:
    """A stage's ``D = d k / d(x, u) = J[:, :4] (E + ch P) + J[:, 4] e_u'`` from the previous stage's ``P``."""
    for i in range(4):
        for j in range(5):
            acc = J[i, 4] if j == 4 else J[i, j]
            for m in range(4):
                acc += J[i, m] * ch * P[m, j]
            D[i, j] = acc


@njit
def _step(
    c: np.ndarray, x: np.ndarray, u: float, h: float, out: np.ndarray, F: np.ndarray, jac: bool, w: np.ndarray
) -> None:
    """One RK4 step into ``out``; with ``jac`` its Jacobian ``d x_next / d(x, u)`` into ``F`` (4, 5).

    ``w`` is scratch of shape (9, 4, 5): the stages' slopes, Jacobians and chain products.
    """
    k = w[0]  # rows 0-3: k1..k4, row 4 (first 4 entries): the stage state
    J1, J2, J3, J4 = w[1], w[2], w[3], w[4]
    D2, D3, D4 = w[5], w[6], w[7]
    xs = w[8, 0, :4]
    _xdot(c, x, u, k[0], J1, jac)
    for i in range(4):
        xs[i] = x[i] + 0.5 * h * k[0, i]
    _xdot(c, xs, u, k[1], J2, jac)
    for i in range(4):
        xs[i] = x[i] + 0.5 * h * k[1, i]
    _xdot(c, xs, u, k[2], J3, jac)
    for i in range(4):
        xs[i] = x[i] + h * k[2, i]
    _xdot(c, xs, u, k[3], J4, jac)
    for i in range(4):
        out[i] = x[i] + (h / 6.0) * (k[0, i] + 2.0 * k[1, i] + 2.0 * k[2, i] + k[3, i])
    if not jac:
        return
    # D_s = d k_s / d(x, u) = J_s [[E + c_s h D_{s-1}], [e_u']], E = [I | 0], D_1 = J_1
    _chain(J2, J1, 0.5 * h, D2)
    _chain(J3, D2, 0.5 * h, D3)
    _chain(J4, D3, h, D4)
    for i in range(4):
        for j in range(5):
            F[i, j] = (1.0 if i == j else 0.0) + (h / 6.0) * (
                J1[i, j] + 2.0 * D2[i, j] + 2.0 * D3[i, j] + D4[i, j]
            )


@njit
def _rollout(
    c: np.ndarray, x0: np.ndarray, us: np.ndarray, h: float, X: np.ndarray, F: np.ndarray, jac: bool
) -> None:
    X[0] = x0
    out = np.empty(4)
    Fk = np.empty((4, 5))
    w = np.empty((9, 4, 5))
    for k in range(us.shape[0]):
        _step(c, X[k], us[k], h, out, Fk, jac, w)
        X[k + 1] = out
        if jac:
            F[k] = Fk


def _scratch() -> np.ndarray:
    """Scratch for :func:`_step`."""
    return np.empty((9, 4, 5))


def step(c: np.ndarray, x: np.ndarray, u: float, h: float) -> np.ndarray:
    """One RK4 step of length ``h`` [s] under the held torque ``u`` [N m] (parameters ``c``)."""
    out = np.empty(4)
    _step(
        c, np.ascontiguousarray(x, dtype=float), float(u), float(h), out, np.empty((4, 5)), False, _scratch()
    )
    return out


def step_jacobians(c: np.ndarray, x: np.ndarray, u: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(d x_next / d x, d x_next / d u)`` of :func:`step`, (4, 4) and (4,)."""
    F = np.empty((4, 5))
    _step(c, np.ascontiguousarray(x, dtype=float), float(u), float(h), np.empty(4), F, True, _scratch())
    return F[:, :4].copy(), F[:, 4].copy()


def rollout(
    c: np.ndarray, x0: np.ndarray, us: np.ndarray, h: float, jacobians: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """States (N + 1, 4) of the held inputs ``us`` (N,) from ``x0``, and the knot Jacobians (N, 4, 5).

    ``F[k] = d x_{k+1} / d(x_k, u_k)``: its first four columns are ``F_x``, the last ``F_u``.
    """
    us = np.ascontiguousarray(us, dtype=float).reshape(-1)
    X = np.empty((us.size + 1, 4))
    F = np.empty((us.size, 4, 5)) if jacobians else np.empty((0, 4, 5))
    _rollout(c, np.ascontiguousarray(x0, dtype=float), us, float(h), X, F, jacobians)
    return X, (F if jacobians else None)


@dataclass(frozen=True)
class KnotKernel:
    """The compiled knot's parameters and how well they match Pinocchio.

    Attributes:
        params: the parameter vector of the kernels (inertia, potential, friction).
        max_rel_error: largest relative error of ``xdot`` against Pinocchio's ABA at the check states [1].
    """

    params: np.ndarray  # [kg m^2, J, N m, N m s/rad, rad/s]
    max_rel_error: float  # [1]


def _coefficients(model: FurutaModel) -> np.ndarray:
    """``(M11 (5), M12 (3), M22, potential (8))`` solved on a grid of Pinocchio evaluations."""
    n = 12
    grid = 2.0 * math.pi * np.arange(n) / n + 0.1
    arm = np.linspace(-2.5, 2.9, n)  # M must not depend on the arm angle: the check catches it if it does
    Ms = np.array([model.mass_matrix(np.array((a, p))) for a, p in zip(arm, grid)])
    c1, s1 = np.cos(grid), np.sin(grid)
    basis11 = np.column_stack((np.ones(n), c1, s1, np.cos(2 * grid), np.sin(2 * grid)))
    basis12 = np.column_stack((np.ones(n), c1, s1))
    m11 = np.linalg.lstsq(basis11, Ms[:, 0, 0], rcond=None)[0]
    m12 = np.linalg.lstsq(basis12, Ms[:, 0, 1], rcond=None)[0]
    m22 = float(np.mean(Ms[:, 1, 1]))
    # g = dV/dq with V = v0 cp + v1 sp + ca (v2 + v3 cp + v4 sp) + sa (v5 + v6 cp + v7 sp)
    ga_, gp_ = np.meshgrid(2.0 * math.pi * np.arange(5) / 5 + 0.3, 2.0 * math.pi * np.arange(5) / 5 + 0.2)
    rows: list[tuple[float, ...]] = []
    rhs: list[float] = []
    for a, p in zip(ga_.ravel(), gp_.ravel()):
        g = model.gravity(np.array((a, p)))
        sa, ca, sp, cp = math.sin(a), math.cos(a), math.sin(p), math.cos(p)
        rows.append((0.0, 0.0, -sa, -sa * cp, -sa * sp, ca, ca * cp, ca * sp))
        rows.append((-sp, cp, 0.0, -ca * sp, ca * cp, 0.0, -sa * sp, sa * cp))
        rhs.extend((g[0], g[1]))
    pot = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    return np.concatenate((m11, m12, [m22], pot))


def knot_kernel(
    model: FurutaModel,
    coulomb: float,
    viscous: float,
    smoothing: float,
    pend_damping: float,
    warm: bool = True,
) -> KnotKernel | None:
    """The compiled knot of ``model`` with the optimiser's friction, or ``None`` where it is not exact.

    ``None`` without numba (the plain-Python kernels would be slower than Pinocchio) or when the
    lumped form misses Pinocchio's ABA by more than :data:`EXACT_TOL` at seeded random states.

    Args:
        model: the Furuta model.
        coulomb: smoothed Coulomb level of the arm [N m].
        viscous: arm viscous coefficient [N m s/rad].
        smoothing: the Coulomb term's ``tanh`` rate [rad/s].
        pend_damping: pendulum viscous coefficient [N m s/rad].
        warm: compile :func:`knots` now (a solver's horizon), not inside a timed solve; a caller that
            steps one knot at a time (the rate observer) passes ``False`` and saves its compilation.
    """
    if not has_numba():  # pragma: no cover - numba is a core dependency
        return None
    c = np.concatenate((_coefficients(model), [coulomb, viscous, smoothing, pend_damping]))
    rigid = np.concatenate((c[:17], [0.0, 0.0, 1.0, 0.0]))
    rng = np.random.default_rng(20260517)
    out, J = np.empty(4), np.empty((4, 5))
    worst = 0.0
    for _ in range(24):
        x = np.concatenate((rng.uniform(-math.pi, math.pi, 2), rng.normal(0.0, 5.0, 2)))
        u = float(rng.normal())
        # the rigid bodies only: the friction is the same closed-form law on both paths
        ref = model.aba(x[:2], x[2:], np.array((u, 0.0)))
        _xdot(rigid, x, u, out, J, False)
        scale = max(1.0, float(np.abs(ref).max()))
        worst = max(worst, float(np.abs(out[2:] - ref).max()) / scale)
    if worst > EXACT_TOL:
        return None
    if warm:
        knots(c, np.zeros((1, 4)), np.zeros(1), 1e-3)  # compile now, not inside a timed solve
    return KnotKernel(params=c, max_rel_error=worst)


@njit
def _knots(c: np.ndarray, X: np.ndarray, U: np.ndarray, h: float, Xn: np.ndarray, F: np.ndarray) -> None:
    out = np.empty(4)
    Fk = np.empty((4, 5))
    w = np.empty((9, 4, 5))
    for k in range(U.shape[0]):
        _step(c, X[k], U[k], h, out, Fk, True, w)
        Xn[k] = out
        F[k] = Fk


def knots(c: np.ndarray, X: np.ndarray, U: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Every knot at its own state (multiple shooting): ``x_next`` (N, 4) of ``(X_k, U_k)`` and the Jacobians (N, 4, 5).

    ``X`` holds at least N states; only the first N are used.
    """
    U = np.ascontiguousarray(U, dtype=float).reshape(-1)
    Xn = np.empty((U.size, 4))
    F = np.empty((U.size, 4, 5))
    _knots(c, np.ascontiguousarray(X, dtype=float), U, float(h), Xn, F)
    return Xn, F
