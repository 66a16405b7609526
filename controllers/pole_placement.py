"""Pole placement: the state-feedback gain that puts the closed-loop poles where asked.

For the single-input Furuta plant the gain is unique (Ackermann's formula
``K = e_n' C_o^-1 phi(A)``, with ``phi`` the desired characteristic polynomial),
so the design reproduces any other method's gain from that method's poles: for
example the Table 15.2 poles give the Table 15.3 gains.

Convention: ``u = -K (x - x_ref)`` on the package state ``(theta_arm, theta_pend,
dtheta_arm, dtheta_pend)``, ``u`` the arm torque [N m]. Poles are continuous
(``s``-plane, 1/s); with a sample period ``ts`` they are mapped to ``z = exp(s ts)``
and placed on the zero-order-hold model, so the sampled loop has exactly the
requested equivalent poles.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import scipy.signal

from furuta_pin.controllers.base import StateFeedback
from furuta_pin.errors import DesignError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import UPRIGHT, check_controllable, controllability_matrix, linearise, zoh

__all__ = ["PolePlacement", "check_poles", "place_gain"]

logger = logging.getLogger(__name__)


def check_poles(poles: Sequence[complex] | np.ndarray, n: int = 4) -> np.ndarray:
    """Validate requested poles: ``n`` finite numbers, closed under complex conjugation.

    Returns:
        The poles as a complex array.

    Raises:
        DesignError: wrong count, non-finite, or a complex pole without its conjugate.
    """
    p = np.asarray(poles, dtype=complex).reshape(-1)
    if p.shape != (n,):
        raise DesignError(f"expected {n} poles, got {p.size}")
    if not np.all(np.isfinite(p)):
        raise DesignError(f"poles must be finite, got {p.tolist()}")
    scale = max(np.abs(p).max(), 1.0)
    a = np.sort_complex(p)
    b = np.sort_complex(p.conj())
    if np.abs(a - b).max() > 1e-9 * scale:
        raise DesignError(
            "poles must come in complex-conjugate pairs (a real gain cannot place "
            f"{', '.join(f'{z:g}' for z in p)})"
        )
    return p


def place_gain(A: np.ndarray, B: np.ndarray, poles: Sequence[complex] | np.ndarray) -> np.ndarray:
    """The gain ``K`` with ``eig(A - B K) = poles``: Ackermann's formula for a single input.

    A multi-input ``B`` is placed by :func:`scipy.signal.place_poles` instead.

    Raises:
        DesignError: bad poles, or ``(A, B)`` not controllable.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n = A.shape[0]
    p = check_poles(poles, n)
    check_controllable(A, B)
    if B.shape[1] != 1:
        result = scipy.signal.place_poles(A, B, p)
        return np.asarray(result.gain_matrix)
    coeffs = np.real(np.poly(p))
    phi = np.zeros_like(A)
    for c in coeffs:
        phi = phi @ A + c * np.eye(n)
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    K = np.linalg.solve(controllability_matrix(A, B).T, e_n) @ phi
    got = np.sort_complex(np.linalg.eigvals(A - B @ K[None, :]))
    err = np.abs(got - np.sort_complex(p)).max() / max(np.abs(p).max(), 1.0)
    if err > 1e-6:
        logger.warning("pole placement is ill-conditioned: closed-loop poles off by %.3g (relative)", err)
    out: np.ndarray = K[None, :]
    return out


class PolePlacement(StateFeedback):
    """State feedback designed by pole placement.

    Args:
        K: gain, 4 numbers in the package's state order.
        x_ref: the equilibrium regulated to (default the upright origin).
        poles: the continuous poles the gain was designed for (for the record).
        ts: the sample period of a discrete design, or ``None`` [s].
        name: a label for logs.
    """

    def __init__(
        self,
        K: np.ndarray,
        x_ref: np.ndarray | None = None,
        *,
        poles: Sequence[complex] | None = None,
        ts: float | None = None,
        name: str = "pole_placement",
    ) -> None:
        super().__init__(K, x_ref=x_ref, name=name)
        self.poles = None if poles is None else np.asarray(poles, dtype=complex)
        self.ts = ts

    @classmethod
    def from_model(
        cls,
        model: FurutaModel,
        poles: Sequence[complex] | np.ndarray,
        ts: float | None = None,
        x_eq: np.ndarray = UPRIGHT,
    ) -> PolePlacement:
        """Place ``poles`` (continuous, 1/s) on ``linearise(model, x_eq)``; with ``ts``, place ``exp(poles ts)`` on its ZOH model.

        Raises:
            DesignError: bad poles or ``ts``, or not controllable.
        """
        A, B = linearise(model, x_eq)
        p = check_poles(poles, A.shape[0])
        if ts is None:
            K = place_gain(A, B, p)
        else:
            Ad, Bd = zoh(A, B, ts)
            K = place_gain(Ad, Bd, np.exp(p * ts))
        return cls(K.reshape(-1), x_ref=np.array(x_eq, dtype=float), poles=p.tolist(), ts=ts)
