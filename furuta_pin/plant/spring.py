"""A spring on the arm joint: the torque of a cable or a slip ring, ``tau = -k (theta_arm - theta_rest)``.

The law is :func:`spring_torque`, a pure function of the arm angle; :class:`ArmSpring`
composes it into :class:`furuta_pin.sim.simulator.Plant`, and the identification's
``arm_spring`` effect builds its regression columns from the same function
(:mod:`furuta_pin.identify.effects.arm_spring`).
"""

from __future__ import annotations

import numpy as np

from furuta_pin.plant.base import PlantComponent
from furuta_pin.validate import require_number

__all__ = ["ArmSpring", "spring_torque"]


def spring_torque(theta: np.ndarray | float, k: float, theta_rest: float = 0.0) -> np.ndarray | float:
    """The spring torque on the arm, ``-k (theta - theta_rest)`` [N m].

    Args:
        theta: arm angle(s) [rad].
        k: stiffness [N m/rad].
        theta_rest: rest angle [rad].
    """
    return (
        -k * (np.asarray(theta) - theta_rest) if not isinstance(theta, float) else -k * (theta - theta_rest)
    )


class ArmSpring(PlantComponent):
    """The arm spring as a plant component: the torque ``(spring_torque(theta_arm), 0)``.

    Args:
        k: stiffness [N m/rad], ``>= 0``.
        theta_rest: rest angle [rad].

    Raises:
        ValueError: ``k`` negative or a value not finite.
    """

    name = "arm_spring"

    def __init__(self, k: float, theta_rest: float = 0.0) -> None:
        self.k = require_number("ArmSpring field 'k'", k, bound="non_negative", error=ValueError)
        self.theta_rest = require_number(
            "ArmSpring field 'theta_rest'", theta_rest, bound="any", error=ValueError
        )

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The spring torque on the arm [N m]."""
        return np.array([spring_torque(float(x[0]), self.k, self.theta_rest), 0.0])
