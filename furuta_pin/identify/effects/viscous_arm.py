"""``viscous_arm``: viscous friction on the arm, ``e_arm = -b dtheta_arm`` (Acosta (2.30), sigma2 term)."""

from __future__ import annotations

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.model.friction import CoulombViscous
from furuta_pin.plant.base import PlantComponent

__all__ = ["EFFECT", "ViscousArm", "ViscousArmComponent"]


class ViscousArmComponent(PlantComponent):
    """The torque ``(-b dtheta_arm, 0)``, evaluated by the friction law's own code.

    The viscous part (``sigma2``) of :class:`~furuta_pin.model.friction.CoulombViscous`.

    Args:
        b: coefficient [N m s/rad].
    """

    name = "viscous_arm"

    def __init__(self, b: float) -> None:
        self.b = float(b)
        self.law = CoulombViscous(tau_c=0.0, sigma2=self.b)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The viscous torque [N m]."""
        return np.array([-float(self.law.torque(float(x[2]))), 0.0])


class ViscousArm(Effect):
    """Viscous arm friction; parameter ``b`` [N m s/rad] >= 0."""

    name = "viscous_arm"
    summary = "e_arm = -b dtheta_arm"

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """One column, ``-dtheta_arm``."""
        col = ctx.arm(-ctx.prepared.interval_mean(ctx.prepared.v[:, 0]))
        return Design.linear([col], ("b",), lower=[0.0])

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"b": ...}`` [N m s/rad]."""
        return {"b": float(coeffs[0])}

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The viscous torque."""
        return ViscousArmComponent(params["b"])


EFFECT = ViscousArm()
