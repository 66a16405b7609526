"""The textbook model of Hernández-Guzmán, chapter 15: (15.9), (15.10), (15.11), (15.18), section 15.4.

Coordinates are the package's (and the textbook's (15.6)): ``q = (theta_0, theta_1)``
with ``theta_0`` the arm angle and ``theta_1 = 0`` the pendulum upright, so
``q`` equals the package's ``(theta_arm, theta_pend)`` exactly. Only the *state
vector order* differs: the textbook's (15.13) is ``(theta_0, dtheta_0, theta_1,
dtheta_1)``; the package's is ``(theta_arm, theta_pend, dtheta_arm, dtheta_pend)``.
Use :func:`to_textbook_state` / :func:`from_textbook_state` to convert.

Inertia assumption. (15.4) gives the pendulum rotary kinetic energy
``J1 dtheta_1^2 / 2`` only: the pendulum has rotary inertia about its pivot axis and
none about the vertical, so (15.9) equals the package's *planar* model
(``Rig.planar()``) exactly. The physical model adds ``Jzz cos^2 theta_1 + Jyy sin^2
theta_1`` to ``M11``; see ``docs/models.md``.

Every function is vectorised: ``q`` and ``dq`` may be ``(2,)`` or ``(..., 2)``;
matrices come back as ``(..., 2, 2)``.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from furuta_pin.validate import require_number

if TYPE_CHECKING:
    from furuta_pin.description.rig import Rig

__all__ = [
    "TextbookParams",
    "abcd",
    "coriolis_matrix",
    "energy",
    "energy_control_F",
    "flatness_gain",
    "forward_dynamics",
    "from_textbook_state",
    "gravity",
    "homoclinic_velocity",
    "homoclinic_velocity_printed",
    "linear_model",
    "mass_matrix",
    "section_15_5",
    "to_textbook_state",
]

logger = logging.getLogger(__name__)


def _check(name: str, value: float, *, allow_zero: bool = False) -> None:
    require_number(
        f"Hernandez-Guzman parameter '{name}'", value, bound="non_negative" if allow_zero else "positive"
    )


@dataclass(frozen=True)
class TextbookParams:
    """The parameters of (15.9), Table 15.1."""

    I0: float  # [kg m^2] arm (and rotor) inertia about the motor axis
    L0: float  # [m] arm length, motor axis to pendulum pivot
    m1: float  # [kg] pendulum mass
    l1: float  # [m] pivot to the pendulum's centre of mass
    J1: float  # [kg m^2] pendulum inertia about the pivot-parallel axis through its COM
    g: float = 9.81  # [m/s^2] gravity

    def __post_init__(self) -> None:
        for name in ("I0", "L0", "m1", "l1", "g"):
            _check(name, getattr(self, name))
        _check("J1", self.J1, allow_zero=True)

    @classmethod
    def from_rig(cls, rig: Rig) -> TextbookParams:
        """The textbook parameters of a rig (its ``inertia_model`` is ignored: (15.9) is planar)."""
        return cls(
            I0=float(rig.arm_inertia),
            L0=float(rig.arm_length),
            m1=float(rig.pend_mass),
            l1=float(rig.pend_com),
            J1=float(rig.J1),
            g=float(rig.g),
        )

    @classmethod
    def table_15_1(cls) -> TextbookParams:
        """The printed values of Table 15.1."""
        return cls(I0=0.00023849, L0=0.1550, m1=0.02218, l1=0.129, J1=0.0001845, g=9.81)

    @property
    def det0(self) -> float:
        """``I0 (J1 + m1 l1^2) + J1 m1 L0^2``, the denominator of (15.18) [kg^2 m^4]."""
        return self.I0 * (self.J1 + self.m1 * self.l1**2) + self.J1 * self.m1 * self.L0**2


def _qv(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (2,):
        raise ValueError(f"expected the last axis of length 2 (theta_0, theta_1), got shape {q.shape}")
    return q


def _mat(m11: np.ndarray, m12: np.ndarray, m21: np.ndarray, m22: np.ndarray) -> np.ndarray:
    shape = np.broadcast(m11, m12, m21, m22).shape
    out = np.empty(shape + (2, 2))
    out[..., 0, 0] = m11
    out[..., 0, 1] = m12
    out[..., 1, 0] = m21
    out[..., 1, 1] = m22
    return out


def mass_matrix(p: TextbookParams, q: np.ndarray) -> np.ndarray:
    """M(q) of (15.9) [kg m^2].

    ``[[I0 + m1 (L0^2 + l1^2 sin^2 th1), m1 l1 L0 cos th1], [m1 l1 L0 cos th1, J1 + m1 l1^2]]``.
    """
    th1 = _qv(q)[..., 1]
    m12 = p.m1 * p.l1 * p.L0 * np.cos(th1)
    m11 = p.I0 + p.m1 * (p.L0**2 + p.l1**2 * np.sin(th1) ** 2)
    m22 = np.full_like(th1, p.J1 + p.m1 * p.l1**2)
    return _mat(m11, m12, m12, m22)


def coriolis_matrix(p: TextbookParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, dq) of (15.9) [kg m^2/s], the Christoffel factorisation (so dM/dt - 2C is skew)."""
    th1 = _qv(q)[..., 1]
    dq = _qv(dq)
    dth0, dth1 = dq[..., 0], dq[..., 1]
    h = 0.5 * p.m1 * p.l1**2 * np.sin(2.0 * th1)
    k = p.m1 * p.l1 * p.L0 * np.sin(th1)
    zero = np.zeros(np.broadcast(th1, dth0).shape)
    return _mat(h * dth1, -k * dth1 + h * dth0, -h * dth0, zero)


def gravity(p: TextbookParams, q: np.ndarray) -> np.ndarray:
    """g(q) of (15.9) [N m]: ``(0, -m1 l1 g sin th1)``."""
    th1 = _qv(q)[..., 1]
    out = np.zeros(th1.shape + (2,))
    out[..., 1] = -p.m1 * p.l1 * p.g * np.sin(th1)
    return out


def forward_dynamics(p: TextbookParams, q: np.ndarray, dq: np.ndarray, tau: np.ndarray | float) -> np.ndarray:
    """Accelerations (15.14): ``qdd = M^-1 (F - C dq - g)`` with ``F = (tau, 0)`` [rad/s^2].

    Args:
        p: parameters.
        q: angles ``(theta_0, theta_1)``, shape ``(2,)`` or ``(..., 2)``.
        dq: velocities, same shape.
        tau: arm torque [N m], scalar or broadcastable to the batch shape.
    """
    q, dq = _qv(q), _qv(dq)
    M = mass_matrix(p, q)
    C = coriolis_matrix(p, q, dq)
    rhs = -np.einsum("...ij,...j->...i", C, dq) - gravity(p, q)
    rhs = rhs + np.stack(np.broadcast_arrays(np.asarray(tau, float), np.zeros(())), axis=-1)
    return np.linalg.solve(M, rhs[..., None])[..., 0]


def energy(p: TextbookParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Total energy E of (15.10): ``dq^T M dq / 2 + m1 g l1 (cos th1 - 1)`` [J]; zero upright at rest."""
    q, dq = _qv(q), _qv(dq)
    M = mass_matrix(p, q)
    kin = 0.5 * np.einsum("...i,...ij,...j->...", dq, M, dq)
    out: np.ndarray = kin + p.m1 * p.g * p.l1 * (np.cos(q[..., 1]) - 1.0)
    return out


def energy_control_F(p: TextbookParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """F(q, dq) of the swing-up law (15.10) [kg^2 m^4 / s^2].

    ``F = -(J1 + m1 l1^2) m1 l1^2 dth1 dth0 sin 2th1 - m1^2 l1^3 L0 dth0^2 cos th1 sin 2th1 / 2
    - m1^2 l1^2 L0 g cos th1 sin th1 + (J1 + m1 l1^2) m1 l1 L0 dth1^2 sin th1``.
    It is the free arm acceleration times ``det M``: ``det M(q) ddth0 = F + (J1 + m1 l1^2) tau``,
    so the ``det(dM/dt)`` printed in (15.10) must read ``det M(q)`` (``det(dM/dt) = -(m1 l1 L0
    dth1 sin th1)^2`` vanishes at rest).
    """
    q, dq = _qv(q), _qv(dq)
    th1 = q[..., 1]
    dth0, dth1 = dq[..., 0], dq[..., 1]
    jp = p.J1 + p.m1 * p.l1**2
    s, c, s2 = np.sin(th1), np.cos(th1), np.sin(2.0 * th1)
    out: np.ndarray = (
        -jp * p.m1 * p.l1**2 * dth1 * dth0 * s2
        - 0.5 * p.m1**2 * p.l1**3 * p.L0 * dth0**2 * c * s2
        - p.m1**2 * p.l1**2 * p.L0 * p.g * c * s
        + jp * p.m1 * p.l1 * p.L0 * dth1**2 * s
    )
    return out


def abcd(p: TextbookParams) -> tuple[float, float, float, float]:
    """The constants ``(a, b, c, d)`` of section 15.4 (the non-trivial entries of (15.18)).

    ``a = -g m1^2 l1^2 L0 / D``, ``b = (I0 + m1 L0^2) m1 l1 g / D``, ``c = (J1 + m1 l1^2) / D``,
    ``d = -m1 l1 L0 / D`` with ``D = I0 (J1 + m1 l1^2) + J1 m1 L0^2``.
    """
    D = p.det0
    a = -p.g * p.m1**2 * p.l1**2 * p.L0 / D
    b = (p.I0 + p.m1 * p.L0**2) * p.m1 * p.l1 * p.g / D
    c = (p.J1 + p.m1 * p.l1**2) / D
    d = -p.m1 * p.l1 * p.L0 / D
    return a, b, c, d


def flatness_gain(p: TextbookParams) -> tuple[float, float]:
    """``(d (a + b h), h)`` of (15.19), ``h = (J1 + m1 l1^2) / (m1 l1 L0)``; the gain of (15.20)."""
    a, b, _, d = abcd(p)
    h = (p.J1 + p.m1 * p.l1**2) / (p.m1 * p.l1 * p.L0)
    return d * (a + b * h), h


def linear_model(p: TextbookParams) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of (15.18) about the upright (15.16), in the TEXTBOOK state order (15.13).

    The state is ``(theta_0, dtheta_0, theta_1, dtheta_1)``; ``B`` is ``(4, 1)``.
    """
    a, b, c, d = abcd(p)
    A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, a, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, b, 0.0]])
    B = np.array([[0.0], [c], [0.0], [d]])
    return A, B


_PERM = (0, 2, 1, 3)  # package (a, p, da, dp) <-> textbook (th0, dth0, th1, dth1); an involution


def to_textbook_state(x: np.ndarray) -> np.ndarray:
    """Package state ``(theta_arm, theta_pend, dtheta_arm, dtheta_pend)`` -> textbook (15.13) order."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (4,):
        raise ValueError(f"expected a state with last axis of length 4, got shape {x.shape}")
    return x[..., list(_PERM)]


def from_textbook_state(z: np.ndarray) -> np.ndarray:
    """Textbook state ``(theta_0, dtheta_0, theta_1, dtheta_1)`` -> package order."""
    return to_textbook_state(z)


def homoclinic_velocity(p: TextbookParams, theta1: np.ndarray | float) -> np.ndarray:
    """The pendulum speed on the ``E = 0``, ``dtheta_0 = 0`` orbit (the curve of Fig. 15.3) [rad/s].

    From ``(J1 + m1 l1^2) dth1^2 / 2 + m1 g l1 (cos th1 - 1) = 0`` (the line above (15.11)):
    ``dth1 = +sqrt(2 m1 g l1 (1 - cos th1) / (J1 + m1 l1^2))`` (the orbit has both signs).
    The printed (15.11) puts ``(1 - cos th1)`` outside the square root, which is a typo:
    see :func:`homoclinic_velocity_printed` and ``tests/test_closed_form.py``.
    """
    th1 = np.asarray(theta1, dtype=float)
    out: np.ndarray = np.sqrt(2.0 * p.m1 * p.g * p.l1 * (1.0 - np.cos(th1)) / (p.J1 + p.m1 * p.l1**2))
    return out


def homoclinic_velocity_printed(p: TextbookParams, theta1: np.ndarray | float) -> np.ndarray:
    """(15.11) as printed: ``sqrt(2 m1 g l1 / (J1 + m1 l1^2)) (1 - cos th1)`` (wrong; kept to prove it)."""
    th1 = np.asarray(theta1, dtype=float)
    out: np.ndarray = math.sqrt(2.0 * p.m1 * p.g * p.l1 / (p.J1 + p.m1 * p.l1**2)) * (1.0 - np.cos(th1))
    return out


@dataclass(frozen=True)
class Section155:
    """The inertias of section 15.5 recomputed from its printed parts."""

    I_C: float  # [kg m^2] joint cylinder, m R^2 / 2 with m = 0.015 kg, R = 0.006 m
    I_1: float  # [kg m^2] pendulum stick, m1 (2 l1)^2 / 12
    J1: float  # [kg m^2] I_C + I_1 (printed 0.0001845)
    I_r: float  # [kg m^2] rotor, (m_m / 2 + 0.005) r_r^2 / 2 with r_r = D / 4, D = 0.05 m, m_m = 0.6 kg
    I_s: float  # [kg m^2] arm stick, m0 L0^2 / 3 with m0 = 0.027 kg
    I0: float  # [kg m^2] I_r + I_s (printed 0.00023849)


def section_15_5() -> Section155:
    """Recompute J1 and I0 of section 15.5 from the printed masses and sizes."""
    m1, l1, L0 = 0.02218, 0.129, 0.155
    m, R = 0.015, 0.012 / 2
    I_C = 0.5 * m * R**2
    I_1 = m1 * (2 * l1) ** 2 / 12.0
    D, m_m, m0 = 0.05, 0.6, 0.027
    r_r = 0.5 * D / 2
    I_r = 0.5 * (m_m / 2 + 0.005) * r_r**2
    I_s = m0 * L0**2 / 3.0
    return Section155(I_C=I_C, I_1=I_1, J1=I_C + I_1, I_r=I_r, I_s=I_s, I0=I_r + I_s)
