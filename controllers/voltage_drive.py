"""A torque controller on a voltage-driven motor: the voltage that gives the asked torque.

The motor's statics ``V = R i + km w`` with ``tau = km i`` give the voltage for a torque
``tau`` at the measured arm rate ``w``,

    V = (R / km) tau + km w,

which cancels the back-EMF on the arm (the inductance's lag ``L / R`` is neglected; 0.14 ms
on the QUBE-Servo 2, against a 2 ms sample). The simulator clips ``V`` to the amplifier's limit.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.controllers.base import Controller, Wrapper
from furuta_pin.model.declared import Motor

__all__ = ["VoltageCommand"]


class VoltageCommand(Wrapper):
    """Wrap a torque controller so that it commands the motor's voltage [V].

    Args:
        inner: the torque controller.
        motor: the motor's ``km`` and ``R``.

    Attributes:
        torque: the inner controller's last torque [N m].
    """

    def __init__(self, inner: Controller, motor: Motor) -> None:
        self.inner = inner
        self.motor = motor
        self.name = inner.name
        self.torque = 0.0

    def __call__(self, t: float, x: np.ndarray) -> float:
        """The armature voltage [V] for the inner torque at the measured arm rate."""
        self.torque = float(self.inner(t, x))
        return self.motor.r / self.motor.km * self.torque + self.motor.km * float(x[2])
