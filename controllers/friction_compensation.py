"""Friction compensation (Acosta section 2.4, Fig. 4): any controller plus a LuGre observer.

The wrapper runs the LuGre model (2.28)-(2.30) as an observer on the *measured* arm
velocity and adds its friction estimate to the inner controller's torque (positive
feedback of ``tau_r``, so that the compensated arm behaves as the conservative model):

    tau = inner(t, x) + tau_r_hat,     tau_r_hat = sigma0 z + sigma1 dz/dt + sigma2 v_meas.

The observer state is advanced once per control sample with the exact update
(:meth:`furuta_pin.plant.friction.LuGreParams.z_step`) over ``ts``, holding the measured
velocity, so it is stable for any ``sigma0``.
"""

from __future__ import annotations

import math

import numpy as np

from furuta_pin.controllers.base import Controller
from furuta_pin.errors import ControllerError
from furuta_pin.plant.friction import LuGreParams

__all__ = ["FrictionCompensated"]


class FrictionCompensated(Controller):
    """Wrap a controller with LuGre friction compensation on the arm.

    Args:
        inner: any :class:`~furuta_pin.controllers.base.Controller`.
        friction: the estimated LuGre parameters.
        ts: the control sample period [s].
        gain: fraction of the estimate that is added (1 = full compensation).

    Attributes:
        estimate: the last friction estimate [N m].
    """

    def __init__(self, inner: Controller, friction: LuGreParams, ts: float, gain: float = 1.0) -> None:
        if not isinstance(inner, Controller):
            raise ControllerError(f"FrictionCompensated needs a Controller, got {type(inner).__name__}")
        if not (math.isfinite(ts) and ts > 0.0):
            raise ControllerError(f"FrictionCompensated field 'ts' must be > 0 s, got {ts!r}")
        if not (math.isfinite(gain) and gain >= 0.0):
            raise ControllerError(f"FrictionCompensated field 'gain' must be >= 0, got {gain!r}")
        self.inner = inner
        self.friction = friction
        self.ts = float(ts)
        self.gain = float(gain)
        self.name = f"{inner.name}+lugre"
        self.z = 0.0
        self.estimate = 0.0

    @property
    def mode(self) -> str:
        """The inner controller's mode."""
        return self.inner.mode

    def reset(self) -> None:
        """Reset the inner controller and the observer."""
        self.inner.reset()
        self.z = 0.0
        self.estimate = 0.0

    def observe(self, v: float) -> float:
        """Advance the observer by one sample at the measured velocity ``v``; the estimate [N m]."""
        z0 = self.z
        self.z = self.friction.z_step(z0, v, self.ts)
        z_dot = (self.z - z0) / self.ts
        s2 = self.friction.sigma2[0] if v >= 0.0 else self.friction.sigma2[1]  # type: ignore[index]
        self.estimate = self.friction.sigma0 * self.z + self.friction.sigma1 * z_dot + s2 * v
        return self.estimate

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Inner torque plus the friction estimate [N m]."""
        u = float(self.inner(t, x))
        return u + self.gain * self.observe(float(x[2]))
