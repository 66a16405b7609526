"""``torque_gain``: the actuator scale, ``applied = gain * tau`` (the textbook's empirical 5.8 factor).

The law is the plant's :func:`furuta_pin.plant.drive.applied_torque`; the regression column
is its derivative in the gain (the law is linear: the commanded torque), and in simulation
the effect is the plant's :class:`~furuta_pin.plant.drive.TorqueGain`.

A torque gain and a common scale of all inertias give the same motion (the dynamics
are homogeneous), so while this effect is in the model the fit holds the inertia
scale at the URDF's (the pendulum's gravity moment ``m1 g l1``): the gain is
relative to the URDF's inertias (:mod:`furuta_pin.identify.base_params`).
"""

from __future__ import annotations

import numpy as np

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.drive import TorqueGain as TorqueGainComponent
from furuta_pin.plant.drive import applied_torque

__all__ = ["EFFECT", "TorqueGain"]


class TorqueGain(Effect):
    """Actuator scale; parameter ``gain`` [-] (coefficient ``gain - 1`` on the column ``tau``)."""

    name = "torque_gain"
    summary = "applied torque = gain * tau"
    anchors_scale = True

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """One column, ``d applied_torque / d gain``: the commanded torque."""
        column = np.asarray(applied_torque(ctx.prepared.tau, 1.0))  # linear in the gain: the slope is tau
        return Design.linear([ctx.arm(column)], ("gain_minus_1",), lower=[-0.99])

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"gain": 1 + coefficient}``."""
        return {"gain": 1.0 + float(coeffs[0])}

    def implausible(self, params: dict[str, float]) -> str | None:
        """A gain outside [0.05, 20] is not an actuator scale."""
        g = params["gain"]
        return None if 0.05 <= g <= 20.0 else f"gain {g:.3g} outside [0.05, 20]"

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """The commanded torque."""
        return ctx.prepared.tau

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The plant's torque gain."""
        return TorqueGainComponent(params["gain"])


EFFECT = TorqueGain()
