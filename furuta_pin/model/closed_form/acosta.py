"""Acosta's conservative model: (2.4)-(2.26) of "Furuta's pendulum: a conservative nonlinear model".

Coordinates. Acosta's ``q = (q1, q2) = (theta, varphi)`` with ``theta`` the pendulum
angle from the vertical (``0`` upright) and ``varphi`` the arm angle; (2.1) has the same
signs as the package's COM formula, so only the ORDER differs:

    q_acosta = (theta_pend, theta_arm),   package q = (theta_arm, theta_pend).

The input is ``u`` with torque ``tau = K u`` on the arm.

Parameters (2.6): ``alpha = m r l / J``, ``beta = (J_a + m r^2) / J``, ``gamma = K / (m g l)``,
``omega0^2 = m g l / J``, where ``J`` is the pendulum's inertia about its PIVOT and ``J_a``
the arm's (with the motor). A :class:`AcostaParams` also carries ``J`` so that (2.8) and the
Hamiltonian (2.21) keep their dimensions.

Inertia assumption. (2.2)-(2.4) integrate a line of mass: the arm entry ``M22 = J_a + m r^2
+ J sin^2 q1`` carries the pendulum's whole pivot inertia ``J = J_com + m l^2`` in the
``sin^2`` term and nothing in ``cos^2``. The package's physical model has ``M11 = I0 + Jzz
+ m1 L0^2 + (m1 l1^2 + Jyy - Jzz) sin^2 p``, so the two are equal exactly for a slender rod
(``Jyy = Jxx = J_com``, ``Jzz = 0``), which all presets are; a rod with ``Jzz != 0`` (and
``Jyy = Jxx``) differs by exactly ``Jzz cos^2 p`` (see ``tests/test_cross_model.py``).

Typos found in the printed equations (each proved in ``tests/test_closed_form.py`` or
``tests/test_cross_model.py``):

* (2.13) prints ``alpha cos(theta) dq1``; it must be ``alpha cos(q1) ddq1``
  (:func:`residual_2_13_printed`).
* (2.15)-(2.17) use ``Delta`` for the determinant of the NORMALISED matrix ``M / J``,
  ``beta + sin^2 q1 - alpha^2 cos^2 q1``; the ``Delta = J (...)`` printed after (2.16) is
  the one of (2.23)-(2.25) and makes (2.15)-(2.17) dimensionally wrong (``1/J`` too small,
  :func:`accelerations_printed`).
* (2.25) is correct as printed, including the factor ``(1 + alpha^2) sin 2q1``
  (``= d Delta / d q1 / J``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from furuta_pin.errors import RigError
from furuta_pin.validate import require_number

if TYPE_CHECKING:
    from furuta_pin.description.rig import Rig

__all__ = [
    "AcostaParams",
    "accelerations",
    "accelerations_printed",
    "coriolis_matrix",
    "delta",
    "delta_normalised",
    "energy",
    "from_package_state",
    "hamilton_rhs",
    "hamiltonian",
    "mass_matrix",
    "momentum",
    "potential",
    "potential_gradient",
    "reduced_dynamics",
    "residual_2_12_2_13",
    "residual_2_13_printed",
    "routh_energy",
    "to_package_state",
    "u_from_ubar",
    "ubar_from_u",
]

logger = logging.getLogger(__name__)


def _check(name: str, value: float, *, allow_zero: bool = False) -> None:
    require_number(f"Acosta parameter '{name}'", value, bound="non_negative" if allow_zero else "positive")


@dataclass(frozen=True)
class AcostaParams:
    """Acosta's normalised parameters (2.6) and the pendulum's pivot inertia ``J``."""

    alpha: float  # [-] m r l / J
    beta: float  # [-] (J_a + m r^2) / J
    gamma: float  # [1/V or -] K / (m g l): u in the units K converts to N m
    omega0: float  # [rad/s] sqrt(m g l / J), the small-oscillation frequency of the pendulum
    J: float  # [kg m^2] pendulum inertia about its pivot, J_com + m l^2

    def __post_init__(self) -> None:
        for name in ("alpha", "beta", "gamma", "omega0", "J"):
            _check(name, getattr(self, name))
        if self.beta <= self.alpha**2:
            # det(M / J) at q1 = 0 is beta - alpha^2 = J_a / J + m r^2 (J - m l^2) / J^2 > 0
            raise RigError(
                f"Acosta parameters need beta > alpha^2 (M positive definite), got beta={self.beta!r}, "
                f"alpha^2={self.alpha**2!r}"
            )

    @classmethod
    def from_physical(
        cls, m: float, l: float, r: float, J: float, J_a: float, K: float = 1.0, g: float = 9.81
    ) -> AcostaParams:
        """(2.6) from the physical parameters of section 2.

        Args:
            m: pendulum mass [kg].
            l: pivot to the pendulum's COM (half its length 2l) [m].
            r: arm length [m].
            J: pendulum inertia about its PIVOT, ``J_com + m l^2`` [kg m^2].
            J_a: arm and motor inertia about the motor axis [kg m^2].
            K: torque constant, ``tau = K u`` [N m per unit of u].
            g: gravity [m/s^2].
        """
        for name, value in (("m", m), ("l", l), ("r", r), ("J", J), ("J_a", J_a), ("K", K), ("g", g)):
            _check(name, value)
        return cls(
            alpha=m * r * l / J,
            beta=(J_a + m * r**2) / J,
            gamma=K / (m * g * l),
            omega0=math.sqrt(m * g * l / J),
            J=J,
        )

    @classmethod
    def from_rig(cls, rig: Rig, K: float = 1.0) -> AcostaParams:
        """(2.6) of a rig: ``J = J1 + m1 l1^2`` (``J1 = Jxx``), ``J_a = arm_inertia``.

        Args:
            rig: the rig (exactly Acosta's model when ``Jyy = Jxx`` and ``Jzz = 0``).
            K: torque constant [N m per unit of u]; 1 makes ``u`` the torque in N m.
                Acosta's Table 1 has ``K = 7.4 N m/V``.
        """
        m, l1 = float(rig.pend_mass), float(rig.pend_com)
        return cls.from_physical(
            m=m,
            l=l1,
            r=float(rig.arm_length),
            J=float(rig.J1) + m * l1**2,
            J_a=float(rig.arm_inertia),
            K=K,
            g=float(rig.g),
        )

    @property
    def K(self) -> float:
        """Torque constant ``K = gamma omega0^2 J`` [N m per unit of u]."""
        return self.gamma * self.omega0**2 * self.J

    @property
    def mgl(self) -> float:
        """``m g l = omega0^2 J`` [N m]."""
        return self.omega0**2 * self.J


# ------------------------------------------------------------------ coordinates
def to_package_state(xa: np.ndarray) -> np.ndarray:
    """Acosta state ``(q1, q2, dq1, dq2) = (theta, varphi, ...)`` -> package ``(theta_arm, theta_pend, ...)``."""
    xa = np.asarray(xa, dtype=float)
    if xa.shape[-1:] != (4,):
        raise ValueError(f"expected a state with last axis of length 4, got shape {xa.shape}")
    return xa[..., [1, 0, 3, 2]]


def from_package_state(x: np.ndarray) -> np.ndarray:
    """Package state -> Acosta's ``(theta, varphi, dtheta, dvarphi)`` (the swap is an involution)."""
    return to_package_state(x)


def _mat(m11: np.ndarray, m12: np.ndarray, m21: np.ndarray, m22: np.ndarray) -> np.ndarray:
    shape = np.broadcast(m11, m12, m21, m22).shape
    out = np.empty(shape + (2, 2))
    out[..., 0, 0] = m11
    out[..., 0, 1] = m12
    out[..., 1, 0] = m21
    out[..., 1, 1] = m22
    return out


def _split(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (2,):
        raise ValueError(f"expected the last axis of length 2, got shape {v.shape}")
    return v[..., 0], v[..., 1]


# ------------------------------------------------------------------ Euler-Lagrange (2.8)-(2.16)
def mass_matrix(p: AcostaParams, q: np.ndarray) -> np.ndarray:
    """M(q) of (2.8): ``J [[1, alpha cos q1], [alpha cos q1, beta + sin^2 q1]]`` [kg m^2]."""
    q1, _ = _split(q)
    m12 = p.J * p.alpha * np.cos(q1)
    return _mat(np.full_like(q1, p.J), m12, m12, p.J * (p.beta + np.sin(q1) ** 2))


def coriolis_matrix(p: AcostaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, dq) of (2.11) [kg m^2/s] (Christoffel symbols)."""
    q1, _ = _split(q)
    dq1, dq2 = _split(dq)
    s, sc = np.sin(q1), np.sin(q1) * np.cos(q1)
    zero = np.zeros(np.broadcast(q1, dq1).shape)
    return p.J * _mat(zero, -dq2 * sc, -p.alpha * dq1 * s + dq2 * sc, dq1 * sc)


def potential(p: AcostaParams, q: np.ndarray) -> np.ndarray:
    """U(q) of (2.5): ``m g l (cos q1 - 1)`` [J], zero upright."""
    q1, _ = _split(q)
    out: np.ndarray = p.mgl * (np.cos(q1) - 1.0)
    return out


def potential_gradient(p: AcostaParams, q: np.ndarray) -> np.ndarray:
    """dV/dq of (2.11): ``J (-omega0^2 sin q1, 0)`` [N m]."""
    q1, _ = _split(q)
    out = np.zeros(q1.shape + (2,))
    out[..., 0] = -p.J * p.omega0**2 * np.sin(q1)
    return out


def energy(p: AcostaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Total energy ``dq^T M dq / 2 + U`` of (2.4)-(2.5) [J] (equals (2.21) at ``p = M dq``)."""
    dq = np.asarray(dq, dtype=float)
    out: np.ndarray = 0.5 * np.einsum("...i,...ij,...j->...", dq, mass_matrix(p, q), dq) + potential(p, q)
    return out


def residual_2_12_2_13(
    p: AcostaParams, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, u: np.ndarray | float
) -> np.ndarray:
    """Left minus right side of (2.12) and (2.13), corrected (``alpha cos q1 ddq1``) [1/s^2].

    Zero along solutions; (2.10) divided by ``J``.
    """
    q1, _ = _split(q)
    dq1, dq2 = _split(dq)
    a1, a2 = _split(ddq)
    s, c = np.sin(q1), np.cos(q1)
    r1 = a1 + p.alpha * c * a2 - 0.5 * np.sin(2 * q1) * dq2**2 - p.omega0**2 * s
    r2 = (
        p.alpha * c * a1
        + (p.beta + s**2) * a2
        - p.alpha * s * dq1**2
        + np.sin(2 * q1) * dq1 * dq2
        - p.gamma * p.omega0**2 * np.asarray(u, float)
    )
    return np.stack(np.broadcast_arrays(r1, r2), axis=-1)


def residual_2_13_printed(
    p: AcostaParams, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, u: np.ndarray | float
) -> np.ndarray:
    """(2.13) as printed, with ``alpha cos(theta) dq1`` where ``ddq1`` belongs (a typo) [1/s^2]."""
    q1, _ = _split(q)
    dq1, _ = _split(dq)
    a1, _ = _split(ddq)
    right = residual_2_12_2_13(p, q, dq, ddq, u)[..., 1]
    out: np.ndarray = right + p.alpha * np.cos(q1) * (dq1 - a1)
    return out


def delta(p: AcostaParams, q1: np.ndarray | float) -> np.ndarray:
    """``Delta(q1) = J (beta + sin^2 q1 - alpha^2 cos^2 q1) = det M / J`` [kg m^2], as printed after (2.16)/(2.26)."""
    return p.J * delta_normalised(p, q1)


def delta_normalised(p: AcostaParams, q1: np.ndarray | float) -> np.ndarray:
    """``beta + sin^2 q1 - alpha^2 cos^2 q1 = det(M / J)`` [-], the Delta that (2.15)-(2.17) need."""
    q1 = np.asarray(q1, dtype=float)
    out: np.ndarray = p.beta + np.sin(q1) ** 2 - p.alpha**2 * np.cos(q1) ** 2
    return out


def _numerators(
    p: AcostaParams, q: np.ndarray, dq: np.ndarray, u: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """The right-hand sides of (2.15) and (2.16)."""
    q1, _ = _split(q)
    dq1, dq2 = _split(dq)
    s, c = np.sin(q1), np.cos(q1)
    u = np.asarray(u, dtype=float)
    w2 = p.omega0**2
    n1 = (
        (-(p.alpha**2) * dq1**2 + (p.beta + s**2) * dq2**2 + 2 * p.alpha * c * dq1 * dq2) * s * c
        + p.beta * w2 * s
        + w2 * s**3
        - p.alpha * p.gamma * w2 * c * u
    )
    n2 = (
        p.alpha * (dq1**2 - c**2 * dq2**2) * s
        - 0.5 * (2 * dq1 * dq2 + p.alpha * w2) * np.sin(2 * q1)
        + w2 * p.gamma * u
    )
    return n1, n2


def accelerations(p: AcostaParams, q: np.ndarray, dq: np.ndarray, u: np.ndarray | float) -> np.ndarray:
    """``(ddq1, ddq2)`` of (2.15)-(2.16), divided by ``det(M / J)`` (the corrected Delta) [rad/s^2]."""
    q1, _ = _split(q)
    n1, n2 = _numerators(p, q, dq, u)
    d = delta_normalised(p, q1)
    return np.stack(np.broadcast_arrays(n1 / d, n2 / d), axis=-1)


def accelerations_printed(
    p: AcostaParams, q: np.ndarray, dq: np.ndarray, u: np.ndarray | float
) -> np.ndarray:
    """(2.15)-(2.16) with the printed ``Delta = J (...)``; equals :func:`accelerations` / J (a typo)."""
    q1, _ = _split(q)
    n1, n2 = _numerators(p, q, dq, u)
    d = delta(p, q1)
    return np.stack(np.broadcast_arrays(n1 / d, n2 / d), axis=-1)


# ------------------------------------------------------------------ partial linearisation (2.17)-(2.19)
def _n2_free(p: AcostaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    return _numerators(p, q, dq, 0.0)[1]


def u_from_ubar(p: AcostaParams, q: np.ndarray, dq: np.ndarray, ubar: np.ndarray | float) -> np.ndarray:
    """(2.17): ``omega0^2 gamma u = Delta ubar - alpha (dq1^2 - cos^2 q1 dq2^2) sin q1 + (2 dq1 dq2 + alpha omega0^2) sin 2q1 / 2``.

    With ``Delta = det(M / J)`` (see the module docstring); returns ``u``.
    """
    q1, _ = _split(q)
    ubar = np.asarray(ubar, dtype=float)
    out: np.ndarray = (delta_normalised(p, q1) * ubar - _n2_free(p, q, dq)) / (p.omega0**2 * p.gamma)
    return out


def ubar_from_u(p: AcostaParams, q: np.ndarray, dq: np.ndarray, u: np.ndarray | float) -> np.ndarray:
    """The inverse of (2.17): ``ubar = ddq2`` under input ``u``."""
    q1, _ = _split(q)
    u = np.asarray(u, dtype=float)
    out: np.ndarray = (p.omega0**2 * p.gamma * u + _n2_free(p, q, dq)) / delta_normalised(p, q1)
    return out


def reduced_dynamics(p: AcostaParams, q: np.ndarray, dq: np.ndarray, ubar: np.ndarray | float) -> np.ndarray:
    """(2.18): ``ddq1 = sin(2 q1) dq2^2 / 2 + a sin q1 - b cos q1 ubar``, ``ddq2 = ubar``; ``a = omega0^2``, ``b = alpha``."""
    q1, _ = _split(q)
    _, dq2 = _split(dq)
    ubar = np.asarray(ubar, dtype=float)
    a1 = 0.5 * np.sin(2 * q1) * dq2**2 + p.omega0**2 * np.sin(q1) - p.alpha * np.cos(q1) * ubar
    return np.stack(np.broadcast_arrays(a1, ubar), axis=-1)


def routh_energy(p: AcostaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """(2.19): ``|dq|^2 / 2 + cos(2 q1) dq2^2 / 4 + a (cos q1 - 1)`` [1/s^2]; conserved by (2.18) at ``ubar = 0``."""
    q1, _ = _split(q)
    dq1, dq2 = _split(dq)
    out: np.ndarray = (
        0.5 * (dq1**2 + dq2**2) + 0.25 * np.cos(2 * q1) * dq2**2 + p.omega0**2 * (np.cos(q1) - 1.0)
    )
    return out


# ------------------------------------------------------------------ Hamiltonian (2.20)-(2.26)
def momentum(p: AcostaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Conjugate momenta ``p = M(q) dq`` (2.20) [kg m^2/s]; ``p2`` is conserved when ``u = 0``."""
    out: np.ndarray = np.einsum("...ij,...j->...i", mass_matrix(p, q), np.asarray(dq, dtype=float))
    return out


def hamiltonian(p: AcostaParams, q: np.ndarray, mom: np.ndarray) -> np.ndarray:
    """H(q, p) of (2.21): ``p^T M^-1 p / 2 + U(q)`` [J]."""
    q1, _ = _split(q)
    p1, p2 = _split(mom)
    quad = (p.beta + np.sin(q1) ** 2) * p1**2 + p2**2 - 2 * p.alpha * p1 * p2 * np.cos(q1)
    out: np.ndarray = 0.5 * quad / delta(p, q1) + potential(p, q)
    return out


def hamilton_rhs(
    p: AcostaParams, q: np.ndarray, mom: np.ndarray, u: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """(2.23)-(2.26): ``(dq/dt, dp/dt)`` as printed (all four are correct).

    Returns:
        ``dq`` [rad/s] and ``dp`` [N m], each ``(..., 2)``.
    """
    q1, _ = _split(q)
    p1, p2 = _split(mom)
    s, c = np.sin(q1), np.cos(q1)
    D = delta(p, q1)
    dq1 = ((p.beta + s**2) * p1 - p.alpha * p2 * c) / D
    dq2 = (p2 - p.alpha * p1 * c) / D
    quad = (p.beta + s**2) * p1**2 + p2**2 - 2 * p.alpha * p1 * p2 * c
    s2 = np.sin(2 * q1)
    dp1 = (
        p.J * quad * (1 + p.alpha**2) * s2 / (2 * D**2)
        + p.J * p.omega0**2 * s
        - (p1**2 * s2 + 2 * p.alpha * p1 * p2 * s) / (2 * D)
    )
    dp2 = p.J * p.gamma * p.omega0**2 * np.asarray(u, float)
    dq_out = np.stack(np.broadcast_arrays(dq1, dq2), axis=-1)
    dp_out = np.stack(np.broadcast_arrays(dp1, dp2), axis=-1)
    return dq_out, dp_out
