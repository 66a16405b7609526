"""Input-output linearising stabiliser with the "fictitious" output of Acosta (3.3).

In Acosta's coordinates ``q1`` is the pendulum and ``q2`` the arm; in the
package's, ``q1 = theta_pend`` and ``q2 = theta_arm`` with the same signs. The output

    y = dq2 + k1 cos(q1) dq1 + k2 sin(q1)                                   (3.3)

has relative degree one. With the pendulum acceleration affine in the arm
acceleration ``a`` (collocated partial linearisation, (2.17)-(2.18);
``ddq1 = alpha + beta a``, :mod:`.pfl`),

    dy/dt = a (1 + k1 cos q1 beta) + k1 cos q1 alpha - k1 sin q1 dq1^2 + k2 cos q1 dq1,

and the law ``dy/dt = -ky y`` gives ``a``, then the torque. On ``y = 0`` the zero
dynamics linearised at the upright are
``(1 - k1 b) ddq1 = a0 q1 + b k2 dq1`` with Acosta's ``a0 = omega_0^2`` and
``b = alpha = m r l / J`` (2.6): they are exponentially stable (the output is
exponentially minimum phase) when ``k1 b > 1`` and ``k2 > 0``. The arm angle is
not regulated (only its rate through ``y``).

The decoupling factor ``1 + k1 cos q1 beta`` vanishes where ``cos^2 q1 = 1 / (k1 b)``;
near that angle the law is singular. The implementation keeps its magnitude at
least ``min_decoupling`` (same sign), and the actuator's saturation does the rest.

The joints' declared viscous damping ``(b_arm, b_pend)`` enters ``h`` as ``h + (b_arm dq2, b_pend dq1)``:
the linearisation is then exact for the damped rig. Left out, a constant arm rate on ``y = 0``
(``dq2 = -k2 sin q1``) meets an uncompensated torque ``b_arm dq2``, and on the QUBE-Servo 2
(``b_arm = 1e-3`` N m s/rad under a 0.05 N m limit) the pendulum falls from 0.05 rad.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import Kernel, njit
from furuta_pin.controllers.lumped import N_MODEL, model_block, model_terms, pinocchio_terms
from furuta_pin.controllers.pfl import affine_terms, arm_torque, pendulum_affine, upright_affine
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["IOLinearising", "io_law", "io_torque"]


@njit
def io_torque(
    k1: float,
    k2: float,
    ky: float,
    min_decoupling: float,
    p: float,
    va: float,
    vp: float,
    m11: float,
    m12: float,
    m22: float,
    h1: float,
    h2: float,
    b_arm: float = 0.0,
    b_pend: float = 0.0,
) -> float:
    """The arm torque [N m] that gives ``dy/dt = -ky y`` for the output (3.3) (module docstring).

    ``b_arm``, ``b_pend`` [N m s/rad] are the joints' viscous damping, added to ``h``.
    """
    h1 = h1 + b_arm * va
    h2 = h2 + b_pend * vp
    alpha, beta = affine_terms(m12, m22, h2)
    c, s = math.cos(p), math.sin(p)
    dec = 1.0 + k1 * c * beta
    if abs(dec) < min_decoupling:
        dec = math.copysign(min_decoupling, dec)
    drift = k1 * c * alpha - k1 * s * vp * vp + k2 * c * vp
    y = va + k1 * c * vp + k2 * s
    a = (-ky * y - drift) / dec
    return arm_torque(m11, m12, h1, alpha, beta, a)


@njit
def io_law(prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float) -> float:
    """(3.3) as a kernel: the model block (:mod:`.lumped`), then ``(k1, k2, ky, min_decoupling, b_arm, b_pend)``."""
    m11, m12, m22, h1, h2 = model_terms(prm, a, p, va, vp)[:5]
    g = prm[N_MODEL:]
    return io_torque(g[0], g[1], g[2], g[3], p, va, vp, m11, m12, m22, h1, h2, g[4], g[5])


class IOLinearising(Controller):
    """Input-output linearisation on ``y = dq2 + k1 cos q1 dq1 + k2 sin q1`` (Acosta (3.3)).

    Args:
        model: the plant model.
        k1: output gain on the pendulum rate (needs ``k1 b > 1``) [s... dimensionless].
        k2: output gain on the pendulum angle [1/s], > 0.
        ky: output convergence rate ``dy/dt = -ky y`` [1/s].
        min_decoupling: smallest magnitude kept for ``1 + k1 cos q1 beta``.
        damping: the joints' viscous damping ``(arm, pendulum)`` the law compensates [N m s/rad].
    """

    name = "io_linearising"

    def __init__(
        self,
        model: FurutaModel,
        k1: float,
        k2: float,
        ky: float = 10.0,
        min_decoupling: float = 0.05,
        damping: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        for nm, value in (("k1", k1), ("k2", k2), ("ky", ky), ("min_decoupling", min_decoupling)):
            if not (math.isfinite(value) and value > 0):
                raise ControllerError(f"IOLinearising '{nm}' must be a finite number > 0, got {value!r}")
        if len(damping) != 2 or not all(math.isfinite(b) and b >= 0 for b in damping):
            raise ControllerError(f"IOLinearising 'damping' must be two finite numbers >= 0, got {damping!r}")
        self.damping = (float(damping[0]), float(damping[1]))
        self.model = model
        self.k1, self.k2, self.ky, self.min_decoupling = k1, k2, ky, min_decoupling
        _, beta0, _, _ = pendulum_affine(model, np.zeros(4))
        self.b = -beta0  # Acosta's alpha = m r l / J (upright, cos q1 = 1)
        if self.k1 * self.b <= 1.0:
            raise ControllerError(
                f"IOLinearising needs k1 b > 1 for minimum-phase zero dynamics; b = {self.b:.4g}, "
                f"so k1 > {1.0 / self.b:.4g}, got k1 = {k1!r}"
            )

    @classmethod
    def from_model(
        cls,
        model: FurutaModel,
        margin: float = 10.0,
        k2: float = 5.0,
        ky: float = 10.0,
        damping: tuple[float, float] = (0.0, 0.0),
    ) -> IOLinearising:
        """Gains by rule: ``k1 = margin / b`` (so ``k1 b = margin``), ``k2``, ``ky`` and ``damping`` as given.

        The default ``k1 b = 10`` puts the singular angle at ``acos(1 / sqrt(10)) = 1.249`` rad, which
        bounds the region of attraction (docs/simulation.md).
        """
        _, beta0, _, _ = pendulum_affine(model, np.zeros(4))
        return cls(model, k1=margin / -beta0, k2=k2, ky=ky, damping=damping)

    @classmethod
    def scaled(
        cls,
        model: FurutaModel,
        margin: float = 10.0,
        zeta: float = 1.0,
        ky_w0: float = 1.0,
        damping: tuple[float, float] = (0.0, 0.0),
    ) -> IOLinearising:
        """Gains in the rig's units: ``k1 b = margin``, zero dynamics damped at ``zeta``, ``ky = ky_w0 w0``.

        On ``y = 0`` the zero dynamics linearised at the upright are ``ddq1 = -(a0 / (m - 1)) q1 -
        (b k2 / (m - 1)) dq1`` (``m = k1 b``; module docstring), so ``k2 = 2 zeta w_z (m - 1) / b``
        with ``w_z = sqrt(a0 / (m - 1))`` gives them the damping ratio ``zeta``; ``w0 = sqrt(a0)``
        is Acosta's (2.18) frequency. The fixed ``k2 = 5`` of :meth:`from_model` damps them at
        0.05 (kasahara) to 0.21 (acosta), and on acosta's LuGre arm the light damping leaves a
        0.09 rad stick-slip oscillation (``bench/controllers_everyrig.py``); ``zeta = 1`` holds
        acosta within 0.022 rad.
        """
        a0, beta0 = upright_affine(model)
        b = -beta0
        w_z = math.sqrt(a0 / (margin - 1.0)) if margin > 1.0 and a0 > 0.0 else math.nan
        k2 = 2.0 * zeta * w_z * (margin - 1.0) / b
        return cls(model, k1=margin / b, k2=k2, ky=ky_w0 * math.sqrt(max(a0, 0.0)), damping=damping)

    @property
    def singular_angle(self) -> float:
        """The pendulum angle where the decoupling factor vanishes, ``acos(1 / sqrt(k1 b))`` [rad]."""
        return math.acos(1.0 / math.sqrt(self.k1 * self.b))

    def output(self, x: np.ndarray) -> float:
        """``y`` of (3.3) [rad/s]."""
        q1, dq1, dq2 = float(x[1]), float(x[3]), float(x[2])
        return dq2 + self.k1 * math.cos(q1) * dq1 + self.k2 * math.sin(q1)

    def kernel(self) -> Kernel | None:
        """(3.3) as a compiled kernel (:func:`io_law`); ``None`` when the closed form is not exact."""
        block = model_block(self.model)
        if block is None:
            return None
        gains = (self.k1, self.k2, self.ky, self.min_decoupling, *self.damping)
        return Kernel(io_law, np.append(block, gains), (self.name, self.name), name=self.name)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: :func:`io_torque` on Pinocchio's ``M`` and ``h``."""
        x = np.asarray(x, dtype=float)
        m11, m12, m22, h1, h2 = pinocchio_terms(self.model, x)[:5]
        return float(
            io_torque(
                self.k1,
                self.k2,
                self.ky,
                self.min_decoupling,
                float(x[1]),
                float(x[2]),
                float(x[3]),
                m11,
                m12,
                m22,
                h1,
                h2,
                *self.damping,
            )
        )
