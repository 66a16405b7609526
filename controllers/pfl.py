"""Collocated partial feedback linearisation: the arm torque for a desired arm acceleration.

Acosta (2.17)-(2.18): a change of input ``u -> u_bar`` makes the actuated
coordinate a double integrator, ``ddq_2 = u_bar``. On the package's model
``M(q) qdd + h(q, v) = (tau, 0)``, the pendulum row gives the pendulum
acceleration for an arm acceleration ``a``,

    ddtheta_pend = alpha(x) + beta(x) a,  alpha = -h_2 / M_22,  beta = -M_21 / M_22,

and the arm row the torque ``tau = M_11 a + M_12 ddtheta_pend + h_1``. Both are
computed from the Pinocchio model, so they hold for the physical and the planar
inertia assumption alike.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.controllers.kernel import njit
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["affine_terms", "arm_torque", "pendulum_affine", "torque_for_arm_acceleration", "upright_affine"]


@njit
def affine_terms(m12: float, m22: float, h2: float) -> tuple[float, float]:
    """``(alpha, beta)`` of ``ddtheta_pend = alpha + beta a``: ``alpha = -h_2 / M_22``, ``beta = -M_21 / M_22``."""
    return -h2 / m22, -m12 / m22


@njit
def arm_torque(m11: float, m12: float, h1: float, alpha: float, beta: float, a: float) -> float:
    """The arm row: ``tau = M_11 a + M_12 (alpha + beta a) + h_1`` [N m] for the arm acceleration ``a``."""
    return m11 * a + m12 * (alpha + beta * a) + h1


def pendulum_affine(model: FurutaModel, x: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    """``(alpha, beta, M, h)``: ``ddtheta_pend = alpha + beta * ddtheta_arm`` at state ``x``."""
    q, v = x[:2], x[2:]
    M = model.mass_matrix(q)
    h = model.nonlinear_effects(q, v)
    alpha, beta = affine_terms(float(M[1, 0]), float(M[1, 1]), float(h[1]))
    return float(alpha), float(beta), M, h


def torque_for_arm_acceleration(model: FurutaModel, x: np.ndarray, a: float) -> float:
    """The arm torque [N m] that gives the arm acceleration ``a`` [rad/s^2] at state ``x``."""
    alpha, beta, M, h = pendulum_affine(model, np.asarray(x, dtype=float))
    return float(arm_torque(float(M[0, 0]), float(M[0, 1]), float(h[0]), alpha, beta, a))


def upright_affine(model: FurutaModel) -> tuple[float, float]:
    """``(a0, beta)`` at the upright: ``alpha = a0 q1`` to first order (central difference) and ``beta(0)``.

    In Acosta's (2.18), linearised at the upright, ``ddq1 = a0 q1 - b u_bar`` with ``b = -beta``.
    """
    eps = 1e-6
    ap, beta0, _, _ = pendulum_affine(model, np.array([0.0, eps, 0.0, 0.0]))
    am, _, _, _ = pendulum_affine(model, np.array([0.0, -eps, 0.0, 0.0]))
    return (ap - am) / (2.0 * eps), beta0
