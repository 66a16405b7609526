"""Acosta-Gordillo speed-gradient swing-up, Acosta (3.1), on energy and arm momentum.

The objective ``Q = (gamma1 E)^2 / 2 + (gamma2 p2)^2 / 2`` combines the total
energy ``E`` (zero upright at rest, (2.21)) and the arm's conjugate momentum
``p2 = (M(q) dq)_arm`` (2.20), both invariants of the unforced system. Along the
plant, ``dE/dt = dtheta_arm tau`` (passivity) and ``dp2/dt = tau`` (2.26, the arm
angle is cyclic), so

    dQ/dt = tau (gamma1^2 E dtheta_arm + gamma2^2 p2),

and the finite-form speed-pseudogradient law (3.1)

    tau = -sat_{u_max}( k (gamma1^2 E dtheta_arm + gamma2^2 p2) )

makes ``dQ/dt <= 0`` (any saturation keeps the sign). The limit set
``{E = 0} and {p2 = 0}`` is the homoclinic orbit through the upright.

Extension (off by default): ``e_target`` replaces ``E`` by ``E - E_0`` in ``Q`` (and in the
law), a level slightly above the homoclinic one. The speed-gradient argument is unchanged
(``E_0`` is a constant), but the limit set becomes an orbit that passes *over* the upright
with a small pendulum rate instead of approaching it in infinite time; under a 10 ms
backward-difference rate the law with ``E_0 = 0`` stalls short of any catch window (see
``docs/simulation.md``). :meth:`SpeedGradientSwingUp.scaled` takes it as ``e_margin`` in
units of ``m1 g l1``.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.validate import require_number

__all__ = ["SpeedGradientSwingUp"]


class SpeedGradientSwingUp(Controller):
    """Speed-gradient swing-up on ``Q = (gamma1 E)^2/2 + (gamma2 p2)^2/2``.

    Args:
        model: the plant model (energy and momentum).
        k: gain [N m per unit of ``dQ/dt / tau``].
        gamma1: energy weight [1/J].
        gamma2: momentum weight [s/(kg m^2)].
        u_max: torque limit inside the law [N m] (``math.inf`` for none).
        e_target: the energy level ``E_0`` of the objective [J] (0: Acosta's (3.1)).
    """

    name = "swingup_speed_gradient"

    def __init__(
        self,
        model: FurutaModel,
        k: float = 1.0,
        gamma1: float = 1.0,
        gamma2: float = 1.0,
        u_max: float = math.inf,
        e_target: float = 0.0,
    ) -> None:
        for nm, value in (("k", k), ("gamma1", gamma1), ("gamma2", gamma2)):
            require_number(f"SpeedGradientSwingUp '{nm}'", value, error=ControllerError)
        if not (u_max > 0):
            raise ControllerError(f"SpeedGradientSwingUp 'u_max' must be > 0, got {u_max!r}")
        if not math.isfinite(e_target):
            raise ControllerError(f"SpeedGradientSwingUp 'e_target' must be finite, got {e_target!r}")
        self.model = model
        self.k, self.gamma1, self.gamma2, self.u_max = k, gamma1, gamma2, u_max
        self.e_target = e_target

    @classmethod
    def scaled(
        cls,
        model: FurutaModel,
        k: float = 2.0,
        momentum_weight: float = 0.5,
        u_max: float = math.inf,
        e_margin: float = 0.0,
    ) -> SpeedGradientSwingUp:
        """Gains normalised by the rig: ``gamma1 = 1 / (2 m1 g l1)``, ``gamma2 = w / (M_11(0) w0)``.

        ``w0 = sqrt(m1 g l1 / M22)`` is the pendulum's natural frequency, from the model's
        potential energy and mass matrix (no rig field). ``k`` is then dimensionless: the
        torque is of the order of ``k * 2 m1 g l1`` (the pendulum's weight moment) when the arm
        moves at the pendulum's natural rate. ``e_margin`` sets ``E_0 = e_margin * m1 g l1``.
        """
        e0 = float(-model.potential_energy(np.array([0.0, math.pi])))  # 2 m1 g l1
        M = model.mass_matrix(np.zeros(2))
        w0 = math.sqrt(0.5 * e0 / float(M[1, 1]))
        m11 = float(M[0, 0])
        gamma1 = 1.0 / e0
        gamma2 = momentum_weight / (m11 * w0)
        # gamma1^2 E dtheta_arm ~ w0 / e0, so the torque -k (...) is ~ k_user e0 with k = k_user e0^2 / w0.
        return cls(
            model, k=k * e0**2 / w0, gamma1=gamma1, gamma2=gamma2, u_max=u_max, e_target=e_margin * e0 / 2.0
        )

    def objective(self, x: np.ndarray) -> float:
        """``Q(x)``."""
        q, v = x[:2], x[2:]
        E = self.model.energy(q, v)
        p2 = self.model.arm_momentum(q, v)
        return 0.5 * (self.gamma1 * (E - self.e_target)) ** 2 + 0.5 * (self.gamma2 * p2) ** 2

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]."""
        x = np.asarray(x, dtype=float)
        q, v = x[:2], x[2:]
        E = self.model.energy(q, v)
        p2 = self.model.arm_momentum(q, v)
        s = self.gamma1**2 * (E - self.e_target) * float(x[2]) + self.gamma2**2 * p2
        u = -self.k * s
        return max(-self.u_max, min(self.u_max, u))
