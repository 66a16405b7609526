"""The momentum form of the Furuta dynamics, as regressors linear in the inertial parameters.

With ``p = M(q) qdot`` the conjugate momenta, the Euler-Lagrange equations
(Acosta (2.20) and (2.11); Hernández-Guzmán (15.9)) read

    dp/dt = tau + dL/dq,        dL/dq = 1/2 qdot^T (dM/dq) qdot - g(q) = C(q, qdot)^T qdot - g(q),

and both ``p`` and ``dL/dq`` are linear in the 20 standard inertial parameters of
:meth:`furuta_pin.model.dynamics.FurutaModel.inertial_parameters`. Only first derivatives
of the angles appear: that is what lets :mod:`furuta_pin.identify.regression`
avoid a second numerical derivative.

Evaluation. Rotating the whole chain about the first (arm) joint does not change
the kinetic energy, so ``M`` depends on ``theta_pend`` only; on a level base the
gravity torque does too. Every entry of the joint-torque regressor is then a
trigonometric polynomial of degree 2 in ``theta_pend`` (the pendulum's inertia is
transformed by a rotation, quadratic in ``cos``/``sin``). :class:`MomentumRegressor`
samples Pinocchio's regressor (``computeJointTorqueRegressor``, through
:meth:`~furuta_pin.model.dynamics.FurutaModel.regressor`) at five angles, solves for the
coefficients once, checks them at random configurations, and then evaluates
whole logs with NumPy.
"""

from __future__ import annotations

import logging

import numpy as np

from furuta_pin.errors import URDFError
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["MomentumRegressor", "N_STANDARD", "interval_balance"]

logger = logging.getLogger(__name__)

N_STANDARD = 20  # standard inertial parameters: 10 per moving link
_ANGLES = np.array([0.0, 0.4 * np.pi, 0.8 * np.pi, 1.2 * np.pi, 1.6 * np.pi])


def interval_balance(p: np.ndarray, h: np.ndarray, ts: float) -> np.ndarray:
    """The momentum balance over each sample interval, ``(p[k+1] - p[k]) / ts - (h[k] + h[k+1]) / 2``.

    The integral of ``dp/dt - dL/dq = tau`` over ``[t_k, t_k+1]`` divided by ``ts``, with the
    trapezoid rule for ``dL/dq``: it equals the mean torque of the interval, the held command.

    Args:
        p: momenta (or their regressor) at the samples, (N, ...).
        h: ``dL/dq`` (or its regressor) at the samples, (N, ...).
        ts: the sample period [s].

    Returns:
        (N - 1, ...) interval values.
    """
    out: np.ndarray = (p[1:] - p[:-1]) / ts - 0.5 * (h[1:] + h[:-1])
    return out


def _basis(theta: np.ndarray) -> np.ndarray:
    """The degree-2 trigonometric basis ``(1, cos, sin, cos 2, sin 2)``, shape (N, 5)."""
    theta = np.asarray(theta, dtype=float).reshape(-1)
    return np.column_stack(
        (np.ones_like(theta), np.cos(theta), np.sin(theta), np.cos(2 * theta), np.sin(2 * theta))
    )


def _basis_derivative(theta: np.ndarray) -> np.ndarray:
    """d/dtheta of :func:`_basis`, shape (N, 5)."""
    theta = np.asarray(theta, dtype=float).reshape(-1)
    return np.column_stack(
        (np.zeros_like(theta), -np.sin(theta), np.cos(theta), -2 * np.sin(2 * theta), 2 * np.cos(2 * theta))
    )


class MomentumRegressor:
    """Batch regressors of ``M(q)``, ``g(q)``, ``p`` and ``dL/dq`` for a Furuta model.

    Args:
        model: the rigid-body model (its kinematics; the inertial values do not matter).

    Raises:
        URDFError: the regressor depends on the arm angle (the arm axis is not along
            gravity), which the identification does not support.
    """

    def __init__(self, model: FurutaModel) -> None:
        self.model = model
        B = _basis(_ANGLES)  # (5, 5)
        mass = np.empty((5, 2, 2, N_STANDARD))
        grav = np.empty((5, 2, N_STANDARD))
        zero = np.zeros(2)
        for a, th in enumerate(_ANGLES):
            q = np.array([0.0, th])
            g = model.regressor(q, zero, zero)
            grav[a] = g
            for j in range(2):
                e = np.zeros(2)
                e[j] = 1.0
                mass[a, :, j, :] = model.regressor(q, zero, e) - g
        Binv = np.linalg.inv(B)
        self._mass_c = np.einsum("ba,aijk->bijk", Binv, mass)  # (5 basis, 2, 2, 20)
        self._grav_c = np.einsum("ba,aik->bik", Binv, grav)  # (5 basis, 2, 20)
        self._check()

    def _check(self) -> None:
        rng = np.random.default_rng(12345)
        scale = max(float(np.max(np.abs(self._mass_c))), float(np.max(np.abs(self._grav_c))), 1e-300)
        for _ in range(6):
            q = rng.uniform(-np.pi, np.pi, 2)
            v = rng.normal(size=2)
            a = rng.normal(size=2)
            ref = self.model.regressor(q, v, a)
            mine = self._full(q, v, a)
            err = float(np.max(np.abs(ref - mine)))
            if err > 1e-8 * scale * (1 + np.abs(v).max() ** 2 + np.abs(a).max()):
                raise URDFError(
                    f"{self.model.description.source}: the joint-torque regressor depends on the arm "
                    f"angle (error {err:.3g}); identification needs the arm axis along gravity"
                )

    def _full(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """RNEA regressor ``M a + C v + g`` rebuilt from the polynomial (for the self-check)."""
        qs = np.array([q])
        M = self.mass(qs)[0]
        out: np.ndarray = np.einsum("ijk,j->ik", M, a) + self.bias(qs, np.array([v]))[0]
        return out

    # ------------------------------------------------------------------ batches
    def mass(self, q: np.ndarray) -> np.ndarray:
        """Regressor of ``M_ij(q)``, shape (N, 2, 2, 20): ``M_ij = out[:, i, j] @ pi``."""
        out: np.ndarray = np.einsum("nb,bijk->nijk", _basis(np.asarray(q)[:, 1]), self._mass_c)
        return out

    def _mass_derivative(self, q: np.ndarray) -> np.ndarray:
        out: np.ndarray = np.einsum("nb,bijk->nijk", _basis_derivative(np.asarray(q)[:, 1]), self._mass_c)
        return out

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Regressor of the gravity torque ``g(q)``, shape (N, 2, 20)."""
        out: np.ndarray = np.einsum("nb,bik->nik", _basis(np.asarray(q)[:, 1]), self._grav_c)
        return out

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Regressor of ``p = M(q) v``, shape (N, 2, 20)."""
        out: np.ndarray = np.einsum(
            "nb,bijk,nj->nik", _basis(np.asarray(q)[:, 1]), self._mass_c, np.asarray(v)
        )
        return out

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Regressor of the RNEA bias ``C(q, v) v + g(q)`` (the torque at zero acceleration), shape (N, 2, 20).

        ``C v = dM/dt v - 1/2 d/dq (v^T M v)`` with ``dM/dt = dM/dtheta_pend * v_pend``
        (Acosta (2.20)): ``rnea(q, v, a) = M(q) a + bias(q, v)``.
        """
        v = np.asarray(v)
        dM = self._mass_derivative(q)  # d/dtheta_pend
        out: np.ndarray = np.einsum("nijk,nj->nik", dM, v) * v[:, 1, None, None] + self.gravity(q)
        out[:, 1] -= 0.5 * np.einsum("ni,nijk,nj->nk", v, dM, v)
        return out

    def lagrangian_force(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Regressor of ``dL/dq = C(q, v)^T v - g(q)``, shape (N, 2, 20).

        ``dL/dq_arm = -g_arm`` (the kinetic energy does not depend on the arm angle);
        ``dL/dq_pend = 1/2 v^T (dM/dtheta_pend) v - g_pend``.
        """
        v = np.asarray(v)
        out = -self.gravity(q)
        dM = self._mass_derivative(q)
        out[:, 1] += 0.5 * np.einsum("ni,nijk,nj->nk", v, dM, v)
        return out
