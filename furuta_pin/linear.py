"""Linearisation of the Furuta dynamics from Pinocchio's analytic ABA derivatives.

``xdot = f(x, u)`` with ``x = (q, v)`` and ``u`` the arm torque, linearised as
``A = df/dx``, ``B = df/du`` at an equilibrium (the upright ``x = 0`` or the
hanging ``x = (0, pi, 0, 0)``), in the package's state order. Compare the
textbook's (15.18), which orders its state ``(theta_0, dtheta_0, theta_1, dtheta_1)``.
"""

from __future__ import annotations

import numpy as np

from .model import FurutaModel

__all__ = ["UPRIGHT", "HANGING", "linearise"]

UPRIGHT = np.zeros(4)
HANGING = np.array([0.0, np.pi, 0.0, 0.0])


def linearise(
    model: FurutaModel, x_eq: np.ndarray = UPRIGHT, u_eq: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians ``(A, B)`` of the state equation at ``(x_eq, u_eq)``.

    Args:
        model: the dynamics.
        x_eq: the operating state, package order.
        u_eq: the operating arm torque [N m].

    Returns:
        ``A`` (4 x 4) and ``B`` (4 x 1).
    """
    x_eq = np.asarray(x_eq, dtype=float)
    dq, dv, minv = model.aba_derivatives(x_eq[:2], x_eq[2:], np.array([u_eq, 0.0]))
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    A[2:, :2] = dq
    A[2:, 2:] = dv
    B = np.zeros((4, 1))
    B[2:, 0] = minv[:, 0]
    return A, B
