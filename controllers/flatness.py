"""The flatness-based stabiliser of Hernandez-Guzman section 15.6, from its four design gains.

The linearisation (15.18) is flat with output ``y = z1 + h z3`` and
``Y / tau = D / (s^2 (s^2 - b))`` with ``D = d (a + b h)`` (15.20). The loops of
Fig. 15.4 feed back ``y'''`` with ``kv`` and ``y'' + kd y' + kp y`` with ``beta``,
(15.24), which is the state feedback (15.21) ``tau = -K z`` with (15.25):

    k1 = -beta kp,   k2 = -beta kd,   k3 = -(beta (a + b h) + beta kp h),
    k4 = -(kv (a + b h) + beta kd h),

in the textbook's state order ``(theta_0, dtheta_0, theta_1, dtheta_1)``. The
controller works in the package order, so its gain is ``(k1, k3, k2, k4)``;
``u`` is the arm torque [N m], ``u = -K (x - x_ref)``.

The constants ``a, b, c, d, h`` are read from the rig's own linearisation
(:func:`furuta_pin.model.linear.flat_constants`), so the design applies to any rig.
For the textbook rig (Table 15.1, planar inertia) and the Table 15.2 gains it
gives Table 15.3.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from furuta_pin.controllers.base import StateFeedback
from furuta_pin.errors import DesignError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import UPRIGHT, FlatConstants, flat_constants, from_textbook_order, linearise
from furuta_pin.validate import require_number

__all__ = ["TABLE_15_2", "FlatnessController", "FlatnessGains", "textbook_gain"]

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class FlatnessGains:
    """The design gains of Fig. 15.4 / Table 15.2."""

    kv: float  # [1/(kg m^2 s^2)]^-1 s: gain on y''' (inner velocity loop)
    beta: float  # [kg m^2]-scaled gain on y'' + kd y' + kp y
    kd: float  # [1/s] derivative gain of the outer loop
    kp: float  # [1/s^2] proportional gain of the outer loop

    def __post_init__(self) -> None:
        for name in ("kv", "beta", "kd", "kp"):
            require_number(f"flatness gain '{name}'", getattr(self, name), bound="any", error=DesignError)
        if self.beta == 0.0:
            raise DesignError("flatness gain 'beta' must be non-zero (it multiplies the whole outer loop)")


#: The four gain sets a) to d) of Table 15.2, as printed (kv and beta as the printed multiples).
TABLE_15_2: dict[str, FlatnessGains] = {
    "a": FlatnessGains(kv=2.3755e-4, beta=0.0041, kd=2.88, kp=2.88),
    "b": FlatnessGains(kv=1.2 * 2.3755e-4, beta=1.4 * 0.0041, kd=4.59, kp=4.59),
    "c": FlatnessGains(kv=1.4 * 2.3755e-4, beta=1.8 * 0.0041, kd=5.62, kp=5.62),
    "d": FlatnessGains(kv=2.0 * 2.3755e-4, beta=2.8 * 0.0041, kd=7.0, kp=7.0),
}


def textbook_gain(fc: FlatConstants, gains: FlatnessGains) -> np.ndarray:
    """(15.25): ``K = (k1, k2, k3, k4)`` in the textbook's order ``(theta_0, dtheta_0, theta_1, dtheta_1)``."""
    ab = fc.a + fc.b * fc.h
    kv, beta, kd, kp = gains.kv, gains.beta, gains.kd, gains.kp
    return np.array([-beta * kp, -beta * kd, -(beta * ab + beta * kp * fc.h), -(kv * ab + beta * kd * fc.h)])


class FlatnessController(StateFeedback):
    """The state feedback (15.21) with the gain (15.25) of the flatness design.

    Args:
        K: gain, 4 numbers in the package's state order.
        x_ref: the equilibrium regulated to (default the upright origin).
        gains: the design gains it came from (for the record).
        constants: the flatness constants of the rig (for the record).
        name: a label for logs.
    """

    def __init__(
        self,
        K: np.ndarray,
        x_ref: np.ndarray | None = None,
        *,
        gains: FlatnessGains | None = None,
        constants: FlatConstants | None = None,
        name: str = "flatness",
    ) -> None:
        super().__init__(K, x_ref=x_ref, name=name)
        self.gains = gains
        self.constants = constants

    @classmethod
    def from_gains(
        cls, fc: FlatConstants, kv: float, beta: float, kd: float, kp: float, x_eq: np.ndarray = UPRIGHT
    ) -> FlatnessController:
        """The controller for flatness constants ``fc`` and the design gains of Fig. 15.4."""
        gains = FlatnessGains(kv=kv, beta=beta, kd=kd, kp=kp)
        K = from_textbook_order(textbook_gain(fc, gains))
        return cls(K, x_ref=np.array(x_eq, dtype=float), gains=gains, constants=fc)

    @classmethod
    def from_model(
        cls, model: FurutaModel, kv: float, beta: float, kd: float, kp: float, x_eq: np.ndarray = UPRIGHT
    ) -> FlatnessController:
        """Design on ``linearise(model, x_eq)``, reading ``a, b, c, d, h`` from it.

        Raises:
            DesignError: bad gains, or the linearisation lacks the structure of (15.18).
        """
        A, B = linearise(model, x_eq)
        ctrl = cls.from_gains(flat_constants(A, B), kv, beta, kd, kp, x_eq=x_eq)
        poles = np.linalg.eigvals(A - B @ ctrl.K[None, :])
        if np.max(poles.real) >= 0.0:
            logger.warning(
                "flatness gains %s do not stabilise %r: closed-loop poles %s", ctrl.gains, model, poles
            )
        return ctrl
