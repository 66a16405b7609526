"""A torque controller on a voltage-driven motor: the voltage that gives the asked torque.

The motor's statics ``V = R i + km w`` with ``tau = km i`` give the voltage for a torque
``tau`` at the measured arm rate ``w``,

    V = (R / km) tau + km w,

which cancels the back-EMF on the arm (the inductance's lag ``L / R`` is neglected; 0.14 ms
on the QUBE-Servo 2, against a 2 ms sample). The simulator clips ``V`` to the amplifier's limit.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from furuta_pin.controllers.base import Controller, Wrapper
from furuta_pin.controllers.kernel import Kernel, compile_composed, kernel_of, wrap_kernel
from furuta_pin.model.declared import Motor

__all__ = ["VoltageCommand", "voltage_law"]

#: A kernel law ``law(prm, mem, t, a, p, da, dp) -> u`` (see :mod:`.kernel`).
Law = Callable[..., float]

_COMPOSED: dict[Law, Law] = {}


def voltage_law(inner: Law) -> Law:
    """The voltage command around a torque kernel (compiled once per inner law).

    Its parameters are ``(R / km, km, slot, inner params)``: the voltage ``(R / km) tau + km w`` of the
    inner torque ``tau`` at the arm rate ``w``, with ``tau`` kept in ``mem[slot]`` (after the inner
    kernel's memory) as :attr:`VoltageCommand.torque`.
    """
    if inner not in _COMPOSED:

        def law(
            prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
        ) -> float:
            torque = inner(prm[3:], mem, t, a, p, va, vp)
            mem[int(prm[2])] = torque
            return float(prm[0] * torque + prm[1] * va)

        _COMPOSED[inner] = compile_composed(law)
    return _COMPOSED[inner]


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

    def kernel(self) -> Kernel | None:
        """The wrapper as one compiled kernel around the inner one (:func:`voltage_law`; ``None`` without)."""
        inner = kernel_of(self.inner)
        if inner is None:
            return None

        def restore(m: np.ndarray) -> None:
            self.torque = float(m[0])

        def head(slot: int) -> np.ndarray:
            return np.array((self.motor.r / self.motor.km, self.motor.km, float(slot)))

        return wrap_kernel(inner, voltage_law(inner.law), head, np.array([self.torque]), restore, self.name)

    def __call__(self, t: float, x: np.ndarray) -> float:
        """The armature voltage [V] for the inner torque at the measured arm rate."""
        self.torque = float(self.inner(t, x))
        return self.motor.r / self.motor.km * self.torque + self.motor.km * float(x[2])
