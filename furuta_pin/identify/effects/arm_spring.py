"""``arm_spring``: the torque of a cable or slip ring, ``e_arm = -k (theta_arm - theta_rest)``.

The law is the plant's :func:`furuta_pin.plant.spring.spring_torque`; the two regression
columns are that law per unit ``k`` and per unit ``k theta_rest``, and in simulation the
effect is the plant's :class:`~furuta_pin.plant.spring.ArmSpring`.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.spring import ArmSpring as ArmSpringComponent
from furuta_pin.plant.spring import spring_torque

__all__ = ["EFFECT", "ArmSpring"]


class ArmSpring(Effect):
    """A spring on the arm; parameters ``k`` [N m/rad] >= 0 and ``theta_rest`` [rad].

    Linear in ``(k, k theta_rest)``: columns ``-theta_arm`` and ``1``.
    """

    name = "arm_spring"
    summary = "e_arm = -k (theta_arm - theta_rest)"
    constant_arm = True  # k theta_rest

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Columns ``spring_torque(theta_arm, 1, 0) = -theta_arm`` and ``spring_torque(0, 1, 1) = 1``."""
        qa = ctx.prepared.interval_mean(ctx.prepared.q[:, 0])
        per_k = np.asarray(spring_torque(qa, 1.0, 0.0))
        per_k_rest = np.asarray(spring_torque(np.zeros_like(qa), 1.0, 1.0))
        return Design.linear(
            [ctx.arm(per_k), ctx.arm(per_k_rest)], ("k", "k_theta_rest"), lower=[0.0, -np.inf]
        )

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"k", "theta_rest"}``."""
        k = float(coeffs[0])
        rest = float(coeffs[1]) / k if k > 0 else 0.0
        return {"k": k, "theta_rest": rest}

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """The arm angle."""
        return ctx.prepared.interval_mean(ctx.prepared.q[:, 0])

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The plant's arm spring."""
        return ArmSpringComponent(max(params["k"], 0.0), params["theta_rest"])


EFFECT = ArmSpring()
