"""A DC motor driven by voltage as the plant's actuator (the QUBE-Servo 2's amplifier and motor).

The command of the simulator is the armature voltage ``V`` [V] (clipped by the simulator to
the amplifier's limit, ``SimConfig.saturation``). The armature

    L di/dt = V - R i - km w,     tau = km i,

(the back-EMF constant equals the torque constant in SI units) is advanced exactly over each
substep at the held voltage and the substep's mean arm speed
(:meth:`furuta_pin.plant.motor.DCMotorParams.current_step`), so the electrical time constant
``L / R`` (0.14 ms on the QUBE-Servo 2) needs no small step; the torque over a substep is
``km`` times the mean current over it. Under voltage drive the back-EMF damps the arm by
``km^2 / R`` (2.1e-4 N m s/rad on the QUBE-Servo 2) at low frequency.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.model.declared import Motor
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.motor import DCMotorParams

__all__ = ["VoltageMotor"]


class VoltageMotor(PlantComponent):
    """The voltage-driven armature as an implicit actuator component; state ``(i, i_mean)`` [A].

    Args:
        motor: ``km``, ``R``, ``L`` and the voltage limit.

    Attributes:
        peak_current: the largest ``|i|`` since the start of the run [A].
    """

    name = "voltage_motor"
    n_states = 2
    is_actuator = True
    implicit = True

    def __init__(self, motor: Motor) -> None:
        self.motor = motor
        self._dc = DCMotorParams(km=motor.km, kb=motor.km, r=motor.r, l=motor.l)
        self.peak_current = 0.0

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """No current at the start."""
        self.peak_current = 0.0
        return np.zeros(2)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The motor torque ``(km i_mean, 0)`` over the substep [N m]."""
        return np.array([self.motor.km * float(z[1]), 0.0])

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """The exact current after the substep, and its mean over the next one at the end speed."""
        omega = 0.5 * (float(x_old[2]) + float(x_new[2]))
        i1 = self._dc.current_step(float(z[0]), float(u), omega, h)
        self.peak_current = max(self.peak_current, abs(i1))
        return np.array([i1, self._dc.mean_current(i1, float(u), float(x_new[2]), h)])
