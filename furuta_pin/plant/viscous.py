"""Viscous friction on the arm alone, an explicit plant component of the arm's friction law.

``tau = -sigma2 dtheta_arm``: the viscous part of
:class:`furuta_pin.model.friction.CoulombViscous` with no Coulomb level, evaluated by that
law's own :meth:`~furuta_pin.model.friction.CoulombViscous.torque`. A smooth torque needs no
implicit step; with a Coulomb level the same law is the set-valued
:class:`furuta_pin.plant.friction.ArmFriction` instead.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.model.friction import CoulombViscous
from furuta_pin.plant.base import PlantComponent

__all__ = ["ArmViscous"]


class ArmViscous(PlantComponent):
    """The arm's viscous friction ``(-law.torque(dtheta_arm), 0)``.

    Args:
        law: a :class:`~furuta_pin.model.friction.CoulombViscous` without Coulomb level.

    Raises:
        ValueError: the law has a Coulomb level (that is :class:`~furuta_pin.plant.friction.ArmFriction`).
    """

    name = "viscous_arm"

    def __init__(self, law: CoulombViscous) -> None:
        if not isinstance(law, CoulombViscous) or law.tau_c != (0.0, 0.0):
            raise ValueError(
                "ArmViscous field 'law' must be a CoulombViscous with tau_c = 0 (no Coulomb level)"
            )
        self.law = law

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The viscous torque on the arm [N m]."""
        return np.array([-float(self.law.torque(float(x[2]))), 0.0])
