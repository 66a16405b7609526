"""The supervisor: swing up, then catch with a stabiliser (Hernández-Guzmán sections 15.7, 15.10).

Each sample the supervisor picks the upright target ``theta1d`` as the multiple
of ``2 pi`` nearest the (unwrapped) pendulum angle, so the catch works however
many turns the pendulum has made. (The C++ listing's ``if (theta1 < pi)
theta1d = 0 else theta1d = 6.2832`` is the same rule on ``[0, 2 pi + pi)`` only.)

The catch test is one of

* ``"simulation"`` (Fig. 15.8): ``sqrt(3 (theta1 - theta1d)^2 + 0.1 dtheta1^2) < 0.2``;
* ``"experiment"`` (C++ listing, section 15.10): ``3 (theta1 - theta1d)^2 + dtheta1^2 < 0.05``.

Once caught, the supervisor stays in balance mode (the C++ ``cambio`` latch)
with ``theta1d`` frozen. With ``fallback`` set to an angle [rad], it returns to
swing-up if ``|theta1 - theta1d|`` exceeds it (off by default, as in the C++).

The stabiliser receives the state with ``theta1d`` subtracted from the pendulum
angle (a state about the upright ``0``); the arm angle is passed unchanged.
"""

from __future__ import annotations

import logging
import math
from typing import Literal

import numpy as np

from furuta_pin.errors import ControllerError

from .base import Controller

__all__ = ["CATCH_TESTS", "Supervisor", "catch_test", "nearest_upright"]

logger = logging.getLogger(__name__)

CatchName = Literal["simulation", "experiment"]
TWO_PI = 2.0 * math.pi


def nearest_upright(theta_pend: float) -> float:
    """The multiple of 2 pi nearest the unwrapped pendulum angle [rad]."""
    return TWO_PI * math.floor(theta_pend / TWO_PI + 0.5)


def _simulation(e: float, de: float) -> bool:
    return math.sqrt(3.0 * e * e + 0.1 * de * de) < 0.2


def _experiment(e: float, de: float) -> bool:
    return 3.0 * e * e + de * de < 0.05


CATCH_TESTS = {"simulation": _simulation, "experiment": _experiment}


def catch_test(name: str, error: float, rate: float) -> bool:
    """Evaluate the named catch condition on the pendulum error [rad] and rate [rad/s]."""
    try:
        return CATCH_TESTS[name](error, rate)
    except KeyError:
        raise ControllerError(f"unknown catch test {name!r}; valid: {', '.join(CATCH_TESTS)}") from None


class Supervisor(Controller):
    """Swing-up until the catch condition holds, then the stabiliser.

    Args:
        swing_up: the swing-up law (sees the raw measured state).
        stabiliser: the balancing law (sees the state about ``theta1d``).
        catch: ``"simulation"`` or ``"experiment"`` (see the module docstring).
        fallback: return to swing-up beyond this pendulum error [rad]; ``None`` latches.
        name: a label.

    Attributes:
        theta1d: the upright target chosen at the catch [rad] (``None`` before).
        t_catch: the time of the (last) catch [s] (``None`` before).
    """

    def __init__(
        self,
        swing_up: Controller,
        stabiliser: Controller,
        catch: CatchName = "simulation",
        fallback: float | None = None,
        name: str = "supervisor",
    ) -> None:
        if catch not in CATCH_TESTS:
            raise ControllerError(f"unknown catch test {catch!r}; valid: {', '.join(CATCH_TESTS)}")
        if fallback is not None and not (math.isfinite(fallback) and fallback > 0):
            raise ControllerError(f"Supervisor 'fallback' must be an angle > 0 rad or None, got {fallback!r}")
        self.swing_up = swing_up
        self.stabiliser = stabiliser
        self.catch = catch
        self.fallback = fallback
        self.name = name
        self.reset()

    def reset(self) -> None:
        """Start in swing-up mode."""
        self.balancing = False
        self.theta1d: float | None = None
        self.t_catch: float | None = None
        self.swing_up.reset()
        self.stabiliser.reset()

    @property
    def mode(self) -> str:
        """``"balance"`` after the catch, ``"swing_up"`` before."""
        return "balance" if self.balancing else "swing_up"

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m] from the swing-up or the stabiliser."""
        x = np.asarray(x, dtype=float)
        if self.balancing:
            assert self.theta1d is not None
            if self.fallback is not None and abs(x[1] - self.theta1d) > self.fallback:
                logger.info(
                    "t = %.3f s: pendulum fell (%.3f rad off), back to swing-up", t, x[1] - self.theta1d
                )
                self.balancing = False
                self.swing_up.reset()
        if not self.balancing:
            target = nearest_upright(float(x[1]))
            if CATCH_TESTS[self.catch](float(x[1]) - target, float(x[3])):
                self.balancing = True
                self.theta1d = target
                self.t_catch = t
                self.stabiliser.reset()
                logger.info("t = %.3f s: caught at theta1d = %.4f rad", t, target)
        if self.balancing:
            assert self.theta1d is not None
            z = x.copy()
            z[1] -= self.theta1d
            return float(self.stabiliser(t, z))
        return float(self.swing_up(t, x))
