"""Kasahara and Kato's model: (11)-(16), P1..P5 of (13), linearisation (19)-(22).

Coordinates. Kasahara's ``q = (theta, phi)`` with ``theta`` the arm angle and
``phi = 0`` the pendulum HANGING (``z_p = -l_p cos phi`` in (3)); ``phi = pi`` is the
upright equilibrium they stabilise. With the package's ``theta_pend = 0`` upright,

    theta = theta_arm,   phi = pi - theta_pend,   so  dphi = -dtheta_pend.

The (constant) Jacobian ``T = d q_kasahara / d q_package = diag(1, -1)`` transforms

    M_pkg = T^T D T,   C_pkg = T^T C_k T,   g_pkg = T^T g_k,   tau_pkg = T^T tau_k,

and since the torque acts on the arm only, ``tau_pkg = tau_k = (tau, 0)``.

Inertia assumption. (2) gives the pendulum's rotary energy as ``I_p dphi^2 / 2`` only,
and (1) the arm's as ``I_a dtheta^2 / 2``: ``I_a`` is the arm's inertia about the motor
axis and the pendulum has rotary inertia about its pivot axis only. So (14) equals
the package's PLANAR model (``Rig.planar()``) with ``P1 = I0 + m1 L0^2``,
``P2 = m1 l1^2``, ``P3 = m1 L0 l1``, ``P4 = m1 l1``, ``P5 = J1``.

The printed P1..P5 of section 4 are not those of the printed masses and lengths;
see :func:`section4_parts` and ``docs/models.md``.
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
    "PRINTED_A",
    "PRINTED_B",
    "PRINTED_D",
    "KasaharaParams",
    "coriolis_matrix",
    "determinant",
    "energy",
    "forward_dynamics",
    "from_package_state",
    "gravity",
    "linear_model",
    "mass_matrix",
    "package_coriolis",
    "package_gravity",
    "package_mass_matrix",
    "section4_parts",
    "to_package_state",
]

logger = logging.getLogger(__name__)

#: The printed entries of (22): A[1, 2], A[3, 2], B[1], B[3] (B[3] is 20.95396 in the text above (22)).
PRINTED_A = (78.82, 93.20)
PRINTED_B = (45.25, 20.95396)
#: The printed d of section 4 at phi = pi.
PRINTED_D = 0.001465

_T = np.diag([1.0, -1.0])


def _check(name: str, value: float, *, allow_zero: bool = False) -> None:
    require_number(f"Kasahara parameter '{name}'", value, bound="non_negative" if allow_zero else "positive")


@dataclass(frozen=True)
class KasaharaParams:
    """The five parameters of Kasahara (13) and gravity."""

    P1: float  # [kg m^2] I_a + m_p L_a^2
    P2: float  # [kg m^2] m_p l_p^2
    P3: float  # [kg m^2] m_p L_a l_p
    P4: float  # [kg m] m_p l_p
    P5: float  # [kg m^2] I_p (pendulum inertia about its COM, pivot-parallel axis)
    g: float = 9.81  # [m/s^2]

    def __post_init__(self) -> None:
        for name in ("P1", "P2", "P4", "g"):
            _check(name, getattr(self, name))
        _check("P3", self.P3, allow_zero=True)
        _check("P5", self.P5, allow_zero=True)

    @classmethod
    def from_physical(
        cls, I_a: float, m_p: float, L_a: float, l_p: float, I_p: float, g: float = 9.81
    ) -> KasaharaParams:
        """P1..P5 of (13) from the physical parameters.

        Args:
            I_a: arm inertia about the motor axis as it enters T_a of (1) [kg m^2].
            m_p: pendulum mass [kg].
            L_a: arm length, motor axis to pivot [m].
            l_p: pivot to the pendulum's COM [m].
            I_p: pendulum inertia about its COM (pivot-parallel axis) [kg m^2].
            g: gravity [m/s^2].
        """
        for name, value in (("I_a", I_a), ("m_p", m_p), ("L_a", L_a), ("l_p", l_p)):
            _check(name, value)
        _check("I_p", I_p, allow_zero=True)
        return cls(
            P1=I_a + m_p * L_a**2,
            P2=m_p * l_p**2,
            P3=m_p * L_a * l_p,
            P4=m_p * l_p,
            P5=I_p,
            g=g,
        )

    @classmethod
    def from_rig(cls, rig: Rig) -> KasaharaParams:
        """P1..P5 of a rig (``I_a = arm_inertia`` about the motor axis, ``I_p = J1``)."""
        return cls.from_physical(
            I_a=float(rig.arm_inertia),
            m_p=float(rig.pend_mass),
            L_a=float(rig.arm_length),
            l_p=float(rig.pend_com),
            I_p=float(rig.J1),
            g=float(rig.g),
        )

    @classmethod
    def printed(cls) -> KasaharaParams:
        """The values printed in section 4 (four significant digits)."""
        return cls(P1=0.03631, P2=0.03065, P3=0.03070, P4=0.3838, P5=0.03567, g=9.81)


# ------------------------------------------------------------------ coordinates
def to_package_state(xk: np.ndarray) -> np.ndarray:
    """Kasahara state ``(theta, phi, dtheta, dphi)`` -> package ``(theta_arm, theta_pend, ...)``.

    Both are in (q, v) order; Kasahara's (19) orders ``(theta, dtheta, phi, dphi)``, see
    :func:`linear_model`.
    """
    xk = np.asarray(xk, dtype=float)
    out: np.ndarray = xk.copy()
    out[..., 1] = np.pi - xk[..., 1]
    out[..., 3] = -xk[..., 3]
    return out


def from_package_state(x: np.ndarray) -> np.ndarray:
    """Package state -> Kasahara ``(theta, phi, dtheta, dphi)``; ``phi = pi - theta_pend``."""
    return to_package_state(x)  # the map is an involution


# ------------------------------------------------------------------ dynamics (Kasahara coordinates)
def _mat(m11: np.ndarray, m12: np.ndarray, m21: np.ndarray, m22: np.ndarray) -> np.ndarray:
    shape = np.broadcast(m11, m12, m21, m22).shape
    out = np.empty(shape + (2, 2))
    out[..., 0, 0] = m11
    out[..., 0, 1] = m12
    out[..., 1, 0] = m21
    out[..., 1, 1] = m22
    return out


def mass_matrix(p: KasaharaParams, q: np.ndarray) -> np.ndarray:
    """D(q) of (14), ``q = (theta, phi)`` [kg m^2]."""
    phi = np.asarray(q, dtype=float)[..., 1]
    d12 = p.P3 * np.cos(phi)
    return _mat(p.P1 + p.P2 * np.sin(phi) ** 2, d12, d12, np.full_like(phi, p.P2 + p.P5))


def coriolis_matrix(p: KasaharaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, dq) of (15) [kg m^2/s]."""
    phi = np.asarray(q, dtype=float)[..., 1]
    dq = np.asarray(dq, dtype=float)
    dth, dphi = dq[..., 0], dq[..., 1]
    sc = np.sin(phi) * np.cos(phi)
    zero = np.zeros(np.broadcast(phi, dth).shape)
    return _mat(p.P2 * dphi * sc, p.P2 * dth * sc - p.P3 * dphi * np.sin(phi), -p.P2 * dth * sc, zero)


def gravity(p: KasaharaParams, q: np.ndarray) -> np.ndarray:
    """g(q) of (16): ``(0, P4 g sin phi)`` [N m]."""
    phi = np.asarray(q, dtype=float)[..., 1]
    out = np.zeros(phi.shape + (2,))
    out[..., 1] = p.P4 * p.g * np.sin(phi)
    return out


def forward_dynamics(p: KasaharaParams, q: np.ndarray, dq: np.ndarray, tau: np.ndarray | float) -> np.ndarray:
    """(18): ``qdd = D^-1 (tau - C dq - g)`` in Kasahara coordinates, ``tau`` on the arm [rad/s^2]."""
    dq = np.asarray(dq, dtype=float)
    D = mass_matrix(p, q)
    rhs = -np.einsum("...ij,...j->...i", coriolis_matrix(p, q, dq), dq) - gravity(p, q)
    rhs = rhs + np.stack(np.broadcast_arrays(np.asarray(tau, float), np.zeros(())), axis=-1)
    return np.linalg.solve(D, rhs[..., None])[..., 0]


def energy(p: KasaharaParams, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """T + V of (5), ``V = -P4 g cos phi`` (zero at pivot height) [J].

    The package's energy (zero upright at rest) is this minus ``P4 g``.
    """
    dq = np.asarray(dq, dtype=float)
    kin = 0.5 * np.einsum("...i,...ij,...j->...", dq, mass_matrix(p, q), dq)
    out: np.ndarray = kin - p.P4 * p.g * np.cos(np.asarray(q, dtype=float)[..., 1])
    return out


def determinant(p: KasaharaParams, phi: np.ndarray | float) -> np.ndarray:
    """d of (19): ``P1 P2 + P1 P5 + P2^2 sin^2 phi + P2 P5 sin^2 phi - P3^2 cos^2 phi`` = det D [kg^2 m^4]."""
    phi = np.asarray(phi, dtype=float)
    s2, c2 = np.sin(phi) ** 2, np.cos(phi) ** 2
    out: np.ndarray = p.P1 * p.P2 + p.P1 * p.P5 + p.P2**2 * s2 + p.P2 * p.P5 * s2 - p.P3**2 * c2
    return out


def linear_model(p: KasaharaParams) -> tuple[np.ndarray, np.ndarray]:
    """(21)-(22): ``(A, B)`` about the upright ``phi = pi``, state ``(theta, dtheta, phi - pi, dphi)``.

    Entries: ``A[1, 2] = P3 P4 g / d``, ``A[3, 2] = P1 P4 g / d``, ``B[1] = (P2 + P5) / d``,
    ``B[3] = P3 / d`` with ``d = P1 P2 + P1 P5 - P3^2`` ((19) at ``phi = pi``).
    """
    d = float(determinant(p, math.pi))
    A = np.zeros((4, 4))
    A[0, 1] = A[2, 3] = 1.0
    A[1, 2] = p.P3 * p.P4 * p.g / d
    A[3, 2] = p.P1 * p.P4 * p.g / d
    B = np.array([[0.0], [(p.P2 + p.P5) / d], [0.0], [p.P3 / d]])
    return A, B


# ------------------------------------------------------------------ in package coordinates
def package_mass_matrix(p: KasaharaParams, q_pkg: np.ndarray) -> np.ndarray:
    """``T^T D T`` at the Kasahara angles of package angles ``(theta_arm, theta_pend)``."""
    q_pkg = np.asarray(q_pkg, dtype=float)
    qk = np.stack((q_pkg[..., 0], np.pi - q_pkg[..., 1]), axis=-1)
    out: np.ndarray = _T @ mass_matrix(p, qk) @ _T
    return out


def package_coriolis(p: KasaharaParams, q_pkg: np.ndarray, v_pkg: np.ndarray) -> np.ndarray:
    """``T^T C_k(q_k, T v) T``, the Coriolis matrix in package coordinates."""
    q_pkg, v_pkg = np.asarray(q_pkg, dtype=float), np.asarray(v_pkg, dtype=float)
    qk = np.stack((q_pkg[..., 0], np.pi - q_pkg[..., 1]), axis=-1)
    vk = v_pkg @ _T
    out: np.ndarray = _T @ coriolis_matrix(p, qk, vk) @ _T
    return out


def package_gravity(p: KasaharaParams, q_pkg: np.ndarray) -> np.ndarray:
    """``T^T g_k``, the gravity torque in package coordinates."""
    q_pkg = np.asarray(q_pkg, dtype=float)
    qk = np.stack((q_pkg[..., 0], np.pi - q_pkg[..., 1]), axis=-1)
    return gravity(p, qk) @ _T


# ------------------------------------------------------------------ section 4 arithmetic
@dataclass(frozen=True)
class Section4:
    """The recomputed quantities of Kasahara section 4 next to the printed ones."""

    I_hub: float  # [kg m^2] m_hub/8 (0.011^2 - 0.003^2), printed 9.10e-8
    I_enc: float  # [kg m^2] m_enc/8 0.00635^2, printed 2.01e-8
    I_opt: float  # [kg m^2] m_opt/8 0.03^2, printed 1.82e-6
    I_pla: float  # [kg m^2] m_pla/12 (0.074^2 + 0.0185^2), printed 4.60e-6
    m_a: float  # [kg] m_hub + m_opt + m_pla + m_mot, printed 4.32e-2
    l_a: float  # [m] (m_pla 0.037 + m_opt 0.061) / m_a (with the printed m_a), printed 3.10e-2
    I_a: float  # [kg m^2] the printed sum with l1 = l_a, printed 1.10e-5
    P_from_section4: KasaharaParams  # P1..P5 of (13) from the printed m_p, I_p, L_a, L_p/2 and I_a


def section4_parts() -> Section4:
    """Recompute every derived number of section 4 from its printed inputs.

    The formulas are taken as printed (including ``l1`` in the I_a sum, read as ``l_a``,
    and the minus sign inside I_hub); ``l_p = L_p / 2`` is an assumption (not printed).
    """
    m_hub, m_enc, m_opt, m_pla, m_mot = 6.50e-3, 4.0e-3, 16.2e-3, 9.50e-3, 1.09e-2
    I_hub = m_hub / 8 * (0.011**2 - 0.003**2)
    I_enc = m_enc / 8 * 0.00635**2
    I_opt = m_opt / 8 * 0.03**2
    I_pla = m_pla / 12 * (0.074**2 + 0.0185**2)
    m_a = m_hub + m_opt + m_pla + m_mot
    m_a_printed = 4.32e-2
    l_a = (m_pla * 0.037 + m_opt * 0.061) / m_a_printed
    l1 = 3.10e-2
    I_a = I_hub + m_hub * l1**2 + I_opt + m_opt * (0.061 - l1) ** 2 + I_pla + m_pla * (l1 - 0.033) ** 2
    m_p, I_p, L_a, L_p = 2.37e-2, 1.76e-4, 8.0e-2, 20.0e-2
    P = KasaharaParams.from_physical(I_a=1.10e-5, m_p=m_p, L_a=L_a, l_p=L_p / 2, I_p=I_p)
    return Section4(I_hub, I_enc, I_opt, I_pla, m_a, l_a, I_a, P)
