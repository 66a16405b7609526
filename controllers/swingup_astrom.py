"""Åström-Furuta energy swing-up [Acosta ref. 1], on the arm acceleration.

Åström and Furuta (2000) neglect the pendulum's reaction on the arm and treat
the arm acceleration ``a`` as the input. The pendulum's own energy (zero upright,
``theta_pend = 0``)

    E_p = (J1 + m1 l1^2) dtheta_pend^2 / 2 + m1 g l1 (cos theta_pend - 1)

then obeys ``dE_p/dt = -m1 l1 L0 cos(theta_pend) dtheta_pend a`` (the package's
``M_12 = m1 l1 L0 cos theta_pend``), and the law

    a = sat_{a_max}( k (E_p / (m1 g l1)) sign(dtheta_pend cos theta_pend) )

gives ``dE_p/dt = -m1 l1 L0 k (E_p / m1 g l1) |dtheta_pend cos theta_pend| <= 0`` for
``E_p < 0``: the energy rises to zero, the homoclinic orbit. The arm is not
regulated. The torque is computed from ``a`` by collocated partial feedback
linearisation on the full model (:mod:`.pfl`), which restores the reaction the
design neglected.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.errors import ControllerError
from furuta_pin.model import FurutaModel

from .base import Controller
from .pfl import torque_for_arm_acceleration

__all__ = ["AstromFurutaSwingUp"]


class AstromFurutaSwingUp(Controller):
    """Åström-Furuta energy swing-up.

    Args:
        model: the plant model (pendulum parameters and the torque map).
        k: energy gain [rad/s^2] per unit of normalised energy ``E_p / (m1 g l1)``.
        a_max: arm-acceleration limit [rad/s^2] (Åström-Furuta's ``n g``, here on the arm).
    """

    name = "swingup_astrom"

    def __init__(self, model: FurutaModel, k: float = 60.0, a_max: float = 30.0) -> None:
        for nm, value in (("k", k), ("a_max", a_max)):
            if not (math.isfinite(value) and value > 0):
                raise ControllerError(
                    f"AstromFurutaSwingUp '{nm}' must be a finite number > 0, got {value!r}"
                )
        self.model = model
        self.k = k
        self.a_max = a_max
        M = model.mass_matrix(np.zeros(2))
        self._m22 = float(M[1, 1])
        self._mgl = float(-model.potential_energy(np.array([0.0, math.pi])) / 2.0)

    def pendulum_energy(self, x: np.ndarray) -> float:
        """``E_p`` [J], zero upright at rest, ``-2 m1 g l1`` hanging."""
        return 0.5 * self._m22 * float(x[3]) ** 2 + self._mgl * (math.cos(float(x[1])) - 1.0)

    def arm_acceleration(self, x: np.ndarray) -> float:
        """The commanded arm acceleration [rad/s^2]."""
        s = float(x[3]) * math.cos(float(x[1]))
        sign = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
        if sign == 0.0 and self.pendulum_energy(x) < -1e-12:
            sign = 1.0  # at rest hanging, kick in a fixed direction to start
        a = self.k * self.pendulum_energy(x) / self._mgl * sign
        return max(-self.a_max, min(self.a_max, a))

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]."""
        x = np.asarray(x, dtype=float)
        return torque_for_arm_acceleration(self.model, x, self.arm_acceleration(x))
