"""The drive of the arm: a voltage-driven DC motor as the plant's actuator, and a torque gain.

The command of the simulator is the armature voltage ``V`` [V] (clipped by the simulator to
the amplifier's limit, ``SimConfig.saturation``). The armature

    L di/dt = V - R i - kb w,     tau = km i,

(the back-EMF constant equals the torque constant in SI units) is advanced exactly over each
substep at the held voltage and the substep's mean arm speed
(:meth:`furuta_pin.plant.motor.DCMotorParams.current_step`), so the electrical time constant
``L / R`` (0.14 ms on the QUBE-Servo 2) needs no small step; the torque over a substep is
``km`` times the mean current over it (:meth:`~furuta_pin.plant.motor.DCMotorParams.mean_current`),
affine in the voltage, so a new command at a sample instant acts from that substep on.
Under voltage drive the back-EMF damps the arm by ``km^2 / R`` (2.1e-4 N m s/rad on the
QUBE-Servo 2) at low frequency.

A torque-commanded armature (:func:`armature_lag`) is the same law with ``km = R = 1``:
``te dtau/dt = u - tau - b_emf w`` with ``te = L / R`` and ``b_emf = km kb / R``, the command
``u`` the static torque ``km V / R`` [N m]. It is the identification's ``motor_electrical``
effect, whose regression columns are this law's interval means (:func:`armature_interval_means`);
:class:`TorqueArmature` simulates it. Both it and :class:`VoltageMotor` are the one
:class:`Armature` implementation.

:class:`TorqueGain` scales the command: the arm receives ``gain * u`` (the textbook's
empirical 5.8 factor); composed beside an actuator it adds ``(gain - 1) u``, the
identification's additive ``torque_gain`` column.
"""

from __future__ import annotations

import numpy as np

from furuta_pin.model.declared import Motor
from furuta_pin.plant.base import COMPONENT_VOLTAGE_MOTOR, ComponentKernel, PlantComponent
from furuta_pin.plant.motor import DCMotorParams, armature_mean_slope
from furuta_pin.validate import require_number

__all__ = [
    "Armature",
    "TorqueArmature",
    "TorqueGain",
    "VoltageMotor",
    "applied_torque",
    "armature_interval_means",
    "armature_lag",
]


def armature_lag(te: float, b_emf: float = 0.0) -> DCMotorParams:
    """The torque-commanded armature: ``DCMotorParams(km=1, kb=b_emf, r=1, l=te)`` (module docstring).

    Args:
        te: electrical time constant ``L / R`` [s], ``> 0``.
        b_emf: back-EMF damping ``km kb / R`` [N m s/rad], ``>= 0``.
    """
    return DCMotorParams(km=1.0, kb=b_emf, r=1.0, l=te)


def armature_interval_means(
    motor: DCMotorParams, voltage: np.ndarray, omega: np.ndarray, ts: float, i0: float
) -> np.ndarray:
    """Interval means of the armature current under held voltages and speeds, one per sample [A].

    Sample ``k`` holds ``voltage[k]`` and ``omega[k]`` for ``ts``; the current starts at ``i0``
    and is advanced exactly (:meth:`DCMotorParams.current_step`), its mean over each sample
    :meth:`DCMotorParams.mean_current`.
    """
    out = np.empty(len(voltage))
    i = float(i0)
    for k, (volt, w) in enumerate(zip(np.asarray(voltage, dtype=float), np.asarray(omega, dtype=float))):
        out[k] = motor.mean_current(i, float(volt), float(w), ts)
        i = motor.current_step(i, float(volt), float(w), ts)
    return out


def applied_torque(u: np.ndarray | float, gain: float) -> np.ndarray | float:
    """The torque an actuator of scale ``gain`` applies for the command ``u``, ``gain * u`` [N m]."""
    return gain * u


class TorqueGain(PlantComponent):
    """The actuator scale: adds ``applied_torque(u, gain) - u`` to the arm (see the module docstring).

    Args:
        gain: actuator scale [-], ``> 0``.
    """

    name = "torque_gain"

    def __init__(self, gain: float) -> None:
        self.gain = require_number("TorqueGain field 'gain'", gain, bound="positive", error=ValueError)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``((gain - 1) u, 0)`` [N m]."""
        return np.array([float(applied_torque(u, self.gain)) - u, 0.0])


class Armature(PlantComponent):
    """The armature as an implicit actuator; state ``(i, i_mean, d i_mean / dV, V_pred)``.

    The torque over a substep is ``km (i_mean + d i_mean/dV (V - V_pred))``: the mean current
    predicted for the next substep, corrected at once for a command that differs from the
    one it assumed (the mean current is affine in the voltage).

    Args:
        motor: the armature parameters.
        i0: the current at the start of a run [A].

    Attributes:
        peak_current: the largest ``|i|`` since the start of the run [A].
    """

    name = "armature"
    n_states = 4
    is_actuator = True
    implicit = True

    def __init__(self, motor: DCMotorParams, i0: float = 0.0) -> None:
        self._dc = motor
        self.i0 = require_number(f"{type(self).__name__} field 'i0'", i0, bound="any", error=ValueError)
        self.peak_current = abs(self.i0)

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The current ``i0``, held until the first substep's prediction (no sensitivity yet)."""
        self.peak_current = abs(self.i0)
        dc = self._dc
        return np.array([self.i0, self.i0, 0.0, dc.r * self.i0 + dc.kb * float(x0[2])])

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The motor torque ``km i_mean`` over the substep [N m]."""
        return np.array([self._dc.km * (float(z[1]) + float(z[2]) * (u - float(z[3]))), 0.0])

    def kernel(self) -> ComponentKernel:
        """The compiled form: parameters ``(km, kb, R, L, current limit)``; the peak current comes back."""
        dc = self._dc
        return ComponentKernel(
            COMPONENT_VOLTAGE_MOTOR, np.array([dc.km, dc.kb, dc.r, dc.l, dc.current_limit]), self._absorb_peak
        )

    def _absorb_peak(self, peak: float) -> None:
        self.peak_current = max(self.peak_current, peak)

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """The exact current after the substep, and its mean over the next one at the end speed."""
        dc = self._dc
        omega = 0.5 * (float(x_old[2]) + float(x_new[2]))
        i1 = dc.current_step(float(z[0]), float(u), omega, h)
        self.peak_current = max(self.peak_current, abs(i1))
        slope = float(armature_mean_slope(dc.r, dc.l, h))
        return np.array([i1, dc.mean_current(i1, float(u), float(x_new[2]), h), slope, float(u)])


class VoltageMotor(Armature):
    """A declared motor's armature driven by the voltage command (``kb = km``; see the module docstring).

    Args:
        motor: the declared :class:`~furuta_pin.model.declared.Motor`.
        i0: the current at the start of a run [A].
    """

    name = "voltage_motor"

    def __init__(self, motor: Motor, i0: float = 0.0) -> None:
        self.motor = motor
        super().__init__(DCMotorParams(km=motor.km, kb=motor.km, r=motor.r, l=motor.l), i0)


class TorqueArmature(Armature):
    """The torque-commanded armature :func:`armature_lag`: ``te dtau/dt = u - tau - b_emf w`` [N m].

    The command is the static torque [N m]; the "current" is the torque.

    Args:
        te: electrical time constant ``L / R`` [s], ``> 0``.
        b_emf: back-EMF damping ``km kb / R`` [N m s/rad], ``>= 0``.
        tau0: the torque at the start of a run [N m].
    """

    name = "torque_armature"

    def __init__(self, te: float, b_emf: float = 0.0, tau0: float = 0.0) -> None:
        self.te = require_number("TorqueArmature field 'te'", te, bound="positive", error=ValueError)
        self.b_emf = require_number(
            "TorqueArmature field 'b_emf'", b_emf, bound="non_negative", error=ValueError
        )
        super().__init__(armature_lag(self.te, self.b_emf), tau0)
