"""``viscous_arm``: viscous friction on the arm, ``e_arm = -b dtheta_arm`` (Acosta (2.30), sigma2 term).

The law is the viscous part ``sigma2 v`` of the plant's
:class:`furuta_pin.model.friction.CoulombViscous` (or of
:class:`~furuta_pin.model.friction.LuGreParams` beside :mod:`.lugre_arm`); the regression
column is that law per unit ``sigma2``, and in simulation ``b`` is the ``sigma2`` of the
arm's one friction component (:func:`.base.compose_components`).
"""

from __future__ import annotations

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext
from furuta_pin.model.friction import CoulombViscous

__all__ = ["EFFECT", "ViscousArm"]

_UNIT = CoulombViscous(tau_c=0.0, sigma2=1.0)


class ViscousArm(Effect):
    """Viscous arm friction; parameter ``b`` [N m s/rad] >= 0."""

    name = "viscous_arm"
    summary = "e_arm = -b dtheta_arm"

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """One column, the law's torque per unit ``sigma2``, ``-dtheta_arm``."""
        v = ctx.prepared.interval_mean(ctx.prepared.v[:, 0])
        col = ctx.arm(-np.asarray(_UNIT.torque(v)))
        return Design.linear([col], ("b",), lower=[0.0])

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"b": ...}`` [N m s/rad]."""
        return {"b": float(coeffs[0])}

    def arm_friction(self, params: dict[str, float]) -> dict[str, object] | None:
        """The viscous coefficient ``sigma2`` of the arm's one friction law."""
        b = max(params["b"], 0.0)
        return {"sigma2": b} if b > 0.0 else None


EFFECT = ViscousArm()
