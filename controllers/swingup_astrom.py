"""Åström-Furuta energy swing-up [Acosta ref. 1], on the arm acceleration.

Åström and Furuta (2000) neglect the pendulum's reaction on the arm and treat
the arm acceleration ``a`` as the input. The pendulum's own energy (zero upright,
``theta_pend = 0``)

    E_p = (J1 + m1 l1^2) dtheta_pend^2 / 2 + m1 g l1 (cos theta_pend - 1)

then obeys ``dE_p/dt = -m1 l1 L0 cos(theta_pend) dtheta_pend a`` (the package's
``M_12 = m1 l1 L0 cos theta_pend``; on the full Furuta model the centripetal term
``m1 l1^2 sin cos dtheta_arm^2`` adds work that does not depend on ``a``, which the
reduced model neglects), and the classical law

    a = sat_{a_max}( k ((E_p - E_0) / (m1 g l1)) sign(dtheta_pend cos theta_pend) )

gives ``dE_p/dt = -m1 l1 L0 k ((E_p - E_0) / m1 g l1) |dtheta_pend cos theta_pend|``: the
energy converges monotonically to the target ``E_0`` (Åström-Furuta's ``E_0 = 0`` is
the homoclinic orbit through the upright). The torque is computed from ``a`` by
collocated partial feedback linearisation on the full model (:mod:`.pfl`), which
restores the reaction the design neglected.

Two additions make it a practical swing-up for a catch by a stabiliser (both off
by default, so the default is the law above):

* ``e_margin``: the target ``E_0 = e_margin * m1 g l1`` slightly above zero, so the
  pendulum reliably passes over the top instead of creeping towards it (with
  ``E_0 = 0`` it only reaches the upright in infinite time, and an energy
  estimate biased by a few mJ, as a 10 ms backward difference gives, turns it
  back short of any catch region);
* ``kp_arm``, ``kd_arm``: an arm PD term ``- kp_arm theta_arm - kd_arm dtheta_arm``
  added to ``a`` (the arm is otherwise not regulated and drifts by turns).

From rest exactly at the bottom ``sign(dtheta cos theta) = 0``; the law then kicks
with ``sign = +1`` (a real rig starts from its sensor noise; a simulation does not).
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.pfl import torque_for_arm_acceleration
from furuta_pin.controllers.scales import RigScales
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.validate import require_number

__all__ = ["ASTROM_UNITS", "AstromFurutaSwingUp"]

#: The gains of :meth:`AstromFurutaSwingUp.scaled` in the rig's units: the pivot acceleration
#: limit ``L0 a_max`` as a fraction of ``g``, the energy gain ``k`` in units of ``a_max``, the
#: arm PD in units of ``w0^2`` and ``w0``. They are the textbook rig's hand-tuned ``astrom``
#: entry (k = 60, a_max = 30 rad/s^2, PD 3 1/s^2, 3 1/s) divided by its scales
#: (g / L0 = 63.3 rad/s^2, w0 = 7.12 rad/s), rounded.
#: The largest magnitude of the energy integral [m1 g l1].
INTEGRAL_CLAMP = 0.15

#: The energy integral runs only while the error is smaller than this [m1 g l1] (no wind-up
#: while the law pumps from hanging).
INTEGRAL_BAND = 0.2

ASTROM_UNITS: dict[str, float] = {
    "pivot_g": 0.5,
    "k_per_a_max": 6.0,
    "kp_w0sq": 0.06,
    "kd_w0": 0.42,
    "ki_w0": 0.08,
}


class AstromFurutaSwingUp(Controller):
    """Åström-Furuta energy swing-up.

    Args:
        model: the plant model (pendulum parameters and the torque map).
        k: energy gain [rad/s^2] per unit of normalised energy ``E_p / (m1 g l1)``.
        a_max: arm-acceleration limit [rad/s^2] (Åström-Furuta's ``n g``, here on the arm).
        e_margin: the energy target ``E_0`` in units of ``m1 g l1`` (0: the homoclinic orbit).
        kp_arm: arm-position gain of the added PD term [1/s^2].
        kd_arm: arm-rate gain of the added PD term [1/s].
        ki: integral gain on the normalised energy error [1/s] (0: none); the integral, clamped
            to ``+-INTEGRAL_CLAMP`` in units of ``m1 g l1`` and run only within ``INTEGRAL_BAND`` of
            the target, removes the steady energy shortfall
            that bearing damping leaves under a proportional law.
    """

    name = "swingup_astrom"

    def __init__(
        self,
        model: FurutaModel,
        k: float = 60.0,
        a_max: float = 30.0,
        e_margin: float = 0.0,
        kp_arm: float = 0.0,
        kd_arm: float = 0.0,
        ki: float = 0.0,
    ) -> None:
        for nm, value in (("k", k), ("a_max", a_max)):
            require_number(f"AstromFurutaSwingUp '{nm}'", value, error=ControllerError)
        for nm, value in (("e_margin", e_margin), ("kp_arm", kp_arm), ("kd_arm", kd_arm), ("ki", ki)):
            require_number(f"AstromFurutaSwingUp '{nm}'", value, bound="non_negative", error=ControllerError)
        self.model = model
        self.k = k
        self.a_max = a_max
        self.e_margin = e_margin
        self.kp_arm = kp_arm
        self.kd_arm = kd_arm
        self.ki = ki
        self.reset()
        M = model.mass_matrix(np.zeros(2))
        self._m22 = float(M[1, 1])
        self._mgl = float(-model.potential_energy(np.array([0.0, math.pi])) / 2.0)

    @classmethod
    def scaled(cls, model: FurutaModel, scales: RigScales, e_margin: float = 0.1) -> AstromFurutaSwingUp:  # noqa: D417
        """The law in the rig's units (:data:`ASTROM_UNITS`), feasible under its torque limit.

        ``a_max = min(0.5 g / L0, 0.8 tau_max / (M11 - M12^2/M22))``: half a ``g`` at the pivot,
        but never more than 80 % of what the torque limit gives the arm's effective inertia
        (hanging); ``k = 2 a_max``; the arm PD ``0.06 w0^2``, ``0.42 w0``.

        Args:
            model: the plant model.
            scales: the rig's units and torque limit.
            e_margin: the energy target ``E_0`` in units of ``m1 g l1``.
        """
        u = ASTROM_UNITS
        a_max = u["pivot_g"] * scales.g / scales.arm_length
        if scales.limited:
            a_max = min(a_max, 0.8 * scales.torque_limit / scales.arm_inertia_down)
        w0 = scales.w0
        return cls(
            model,
            k=u["k_per_a_max"] * a_max,
            a_max=a_max,
            e_margin=e_margin,
            kp_arm=u["kp_w0sq"] * w0**2,
            kd_arm=u["kd_w0"] * w0,
            ki=u["ki_w0"] * w0,
        )

    @property
    def target_energy(self) -> float:
        """``E_0`` [J]."""
        return self.e_margin * self._mgl

    def pendulum_energy(self, x: np.ndarray) -> float:
        """``E_p`` [J], zero upright at rest, ``-2 m1 g l1`` hanging."""
        return 0.5 * self._m22 * float(x[3]) ** 2 + self._mgl * (math.cos(float(x[1])) - 1.0)

    def reset(self) -> None:
        """Clear the energy integral."""
        self._integral = 0.0
        self._t: float | None = None

    def _integrate(self, t: float, err: float) -> float:
        """``ki int err dt`` (normalised, clamped), advanced to ``t`` [s] by the rectangle rule."""
        if self.ki > 0.0 and self._t is not None and t > self._t and abs(err) < INTEGRAL_BAND:
            self._integral += self.ki * err * (t - self._t)
            self._integral = max(-INTEGRAL_CLAMP, min(INTEGRAL_CLAMP, self._integral))
        self._t = t
        return self._integral

    def arm_acceleration(self, x: np.ndarray, t: float | None = None) -> float:
        """The commanded arm acceleration [rad/s^2] (``t`` [s] advances the energy integral)."""
        s = float(x[3]) * math.cos(float(x[1]))
        err = (self.pendulum_energy(x) - self.target_energy) / self._mgl
        if t is not None:
            err += self._integrate(t, err)
        sign = 1.0 if s > 0 else (-1.0 if s < 0 else 0.0)
        if sign == 0.0 and err < 0.0 and float(x[3]) == 0.0:
            sign = 1.0  # at rest below the target, kick in a fixed direction to start
        a = self.k * err * sign - self.kp_arm * float(x[0]) - self.kd_arm * float(x[2])
        return max(-self.a_max, min(self.a_max, a))

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]."""
        x = np.asarray(x, dtype=float)
        return torque_for_arm_acceleration(self.model, x, self.arm_acceleration(x, t))
