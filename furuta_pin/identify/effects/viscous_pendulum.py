"""``viscous_pendulum``: the pendulum bearing's viscous torque, ``e_pend = -b dtheta_pend`` (Acosta (2.27)).

The law is the plant's :class:`furuta_pin.plant.friction.PendulumDamping`: the column is its
torque per unit ``c_p``, and in simulation the effect is that component.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.friction import PendulumDamping

__all__ = ["EFFECT", "ViscousPendulum"]

_UNIT = PendulumDamping(1.0)


class ViscousPendulum(Effect):
    """Viscous pendulum damping; parameter ``b`` [N m s/rad] >= 0."""

    name = "viscous_pendulum"
    summary = "e_pend = -b dtheta_pend"

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """One column, ``(0, -dtheta_pend)``."""
        col = np.zeros((ctx.n, 2))
        col[:, 1] = _UNIT.torque(
            ctx.prepared.interval_mean(ctx.prepared.v[:, 1])
        )  # the plant's law per unit b
        return Design.linear([col], ("b",), lower=[0.0])

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"b": ...}`` [N m s/rad]."""
        return {"b": float(coeffs[0])}

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """The pendulum rate."""
        return ctx.prepared.interval_mean(ctx.prepared.v[:, 1])

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The friction module's :class:`~furuta_pin.plant.friction.PendulumDamping`."""
        return PendulumDamping(max(params["b"], 0.0))


EFFECT = ViscousPendulum()
