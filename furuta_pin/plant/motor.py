"""The DC motor and its digital PI current loop (Hernández-Guzmán sections 15.7, 15.8, 15.10).

Armature (section 15.7): ``L di/dt = V - R i - kb w`` and torque ``tau = km i`` with
``km = kb = 0.0368``, ``R = 2.4`` Ohm, ``L = 0.03`` H.

Current loop, as the Builder 6 C++ program of section 15.10 runs it once per control
sample ``Ts = 10`` ms:

* ``id = tau / km`` clamped to ``+-IM`` (``IM = 2.5`` A);
* the measured current ``ic = mi corr + bi`` from the 10-bit converter over
  ``[-2.5, 2.5]`` A (``mi = 2 IM / 1023``, ``bi = -2.5``);
* ``ei = id - ic``, ``propi = kpi ei``; the integral ``intei += kii Ts ei`` only while
  ``|intei| < VM``, otherwise it is reset to ``+-0.95 VM`` (the listing's anti-windup);
* ``uf = propi + intei`` clamped to ``+-VM`` (``VM = 10`` V);
* the 8-bit sign-magnitude word: ``pwm = (unsigned char) |escs uf|`` with
  ``escs = 127 / VM`` (truncation towards zero), the sign in bit 7. The applied voltage
  is ``sign * pwm / escs``.

The printed gains are ``kpi = 0.8``, ``kii = 130`` (``kpi = 0.03`` in the first series
of experiments, section 15.7).

Timing (sections 15.10 and 15.11). At the sample the PIC reads the converter first
(``conv=read_adc()``), then the counters, and sends 7 bytes (``0xAA``, two per encoder,
two for the current); the PC computes the voltage from these same-sample readings in
``ProcessByte`` (``flagcom==7``) and answers with one byte (``send_byte(pwm)``), which the
PIC applies on receipt (``kbhit()``, ``set_pwm1_duty(pwm)``) before it waits for the end of
the period (``while(TMR0<tope)``). There is no one-sample computational delay: the
voltage of sample ``t_k`` acts from ``t_k + delay``, with ``delay`` the serial time of
those 8 bytes at 115200 baud, 8 data bits, no parity (``#use rs232(baud=115200, ...,
BITS=8, PARITY=N)``: 10 bits a byte), ``80 / 115200 = 0.694`` ms (:data:`SERIAL_DELAY`; the
PC's own latency is not printed, so this is a lower bound). The armature current is
advanced exactly over each substep, piecewise at constant voltage (the voltage switches
inside the substep that contains ``t_k + delay``) and the substep's mean arm speed, so
the electrical time constant ``L / R = 12.5`` ms needs no small step.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from furuta_pin.plant.base import PlantComponent
from furuta_pin.validate import Bound, require_number

__all__ = [
    "SERIAL_DELAY",
    "CurrentLoop",
    "CurrentLoopParams",
    "DCMotorParams",
    "ServoMotor",
    "current_loop_response",
    "pwm_quantise",
]

logger = logging.getLogger(__name__)

#: The serial round trip of one sample (sections 15.10, 15.11): 7 bytes from the PIC and 1 byte
#: back, 10 bits each (8N1) at 115200 baud [s].
SERIAL_DELAY = 8 * 10 / 115200.0  # [s]


def _check(owner: str, name: str, value: float, *, positive: bool, allow_inf: bool = False) -> None:
    bound: Bound = "positive" if positive else "non_negative"
    require_number(f"{owner} field '{name}'", value, bound=bound, error=ValueError, allow_inf=allow_inf)


@dataclass(frozen=True)
class DCMotorParams:
    """Permanent-magnet DC motor (Hernández-Guzmán section 15.7).

    Attributes:
        km: torque constant.
        kb: back-emf constant.
        r: armature resistance.
        l: armature inductance.
        current_limit: the power stage's largest current magnitude (``math.inf`` for none).
    """

    km: float = 0.0368  # [N m/A]
    kb: float = 0.0368  # [V s/rad]
    r: float = 2.4  # [Ohm]
    l: float = 0.03  # [H]
    current_limit: float = math.inf  # [A]

    def __post_init__(self) -> None:
        for name in ("km", "kb", "r", "l"):
            _check("DCMotorParams", name, getattr(self, name), positive=True)
        _check("DCMotorParams", "current_limit", self.current_limit, positive=True, allow_inf=True)

    def current_step(self, i0: float, voltage: float, omega: float, h: float) -> float:
        """Exact armature current after ``h`` s at constant voltage and speed [A]."""
        i_ss = (voltage - self.kb * omega) / self.r
        i1 = i_ss + (i0 - i_ss) * math.exp(-self.r * h / self.l)
        return min(max(i1, -self.current_limit), self.current_limit)

    def mean_current(self, i0: float, voltage: float, omega: float, h: float) -> float:
        """Mean armature current over the next ``h`` s at constant voltage and speed [A]."""
        i_ss = (voltage - self.kb * omega) / self.r
        x = self.r * h / self.l
        mean = i_ss + (i0 - i_ss) * (-math.expm1(-x) / x)
        return min(max(mean, -self.current_limit), self.current_limit)


@dataclass(frozen=True)
class CurrentLoopParams:
    """The PI current loop of the C++ listing (section 15.10).

    Attributes:
        kpi: proportional gain.
        kii: integral gain.
        ts: loop period (the control sample).
        v_max: voltage limit VM.
        i_max: current-reference limit IM (also the converter's range).
        pwm_levels: magnitude levels of the sign-magnitude word (127 for 7 bits); 0 for none.
        adc_bits: resolution of the current converter; 0 for an exact measurement.
        delay: from the sample to the moment its voltage is applied (:data:`SERIAL_DELAY`).
    """

    kpi: float = 0.8  # [V/A]
    kii: float = 130.0  # [V/(A s)]
    ts: float = 0.01  # [s]
    v_max: float = 10.0  # [V]
    i_max: float = 2.5  # [A]
    pwm_levels: int = 127  # [-]
    adc_bits: int = 10  # [bit]
    delay: float = SERIAL_DELAY  # [s]

    def __post_init__(self) -> None:
        _check("CurrentLoopParams", "kpi", self.kpi, positive=False)
        _check("CurrentLoopParams", "delay", self.delay, positive=False)
        _check("CurrentLoopParams", "kii", self.kii, positive=False)
        for name in ("ts", "v_max", "i_max"):
            _check("CurrentLoopParams", name, getattr(self, name), positive=True)
        for name in ("pwm_levels", "adc_bits"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 0:
                raise ValueError(f"CurrentLoopParams field '{name}' must be an integer >= 0, got {value!r}")
        if self.delay >= self.ts:
            raise ValueError(
                f"CurrentLoopParams field 'delay' ({self.delay!r} s) must be shorter than the sample ts ({self.ts!r} s)"
            )


def pwm_quantise(voltage: float, v_max: float = 10.0, levels: int = 127) -> float:
    """The voltage the 8-bit sign-magnitude word delivers (C++ listing, ``escs = 127 / VM``).

    ``pwm = (unsigned char) |escs V|`` truncates towards zero; the applied voltage is
    ``sign(V) pwm / escs``.
    """
    if levels <= 0:
        return voltage
    escs = levels / v_max
    mag = min(int(abs(voltage) * escs), levels)
    return math.copysign(mag / escs, voltage) if mag else 0.0


def current_loop_response(
    motor: DCMotorParams, loop: CurrentLoopParams, omega: float, delay: float | None = None
) -> complex:
    """The linear sampled current loop ``i / id`` at ``omega`` [rad/s] (no limits, no quantisation).

    The voltage of sample ``k`` acts from ``t_k + delay`` (default ``loop.delay``, as
    :class:`ServoMotor`); the armature ``L di/dt = V - R i`` (back-emf neglected) sampled
    exactly gives ``i_{k+1} = a i_k + g1 V_{k-1} + g2 V_k``, ``a = exp(-R Ts / L)``; the PI of
    the listing is ``C(z) = kpi + kii Ts z / (z - 1)``; the current is measured at the
    sample. Returns ``T = C P / (1 + C P)`` at ``z = exp(j omega Ts)``; the current lags
    its reference by ``-arg T``.
    """
    r, ell, ts = motor.r, motor.l, loop.ts
    d = min(max(loop.delay if delay is None else delay, 0.0), ts)
    a = math.exp(-r * ts / ell)
    g2 = -math.expm1(-r * (ts - d) / ell) / r
    g1 = math.exp(-r * (ts - d) / ell) * -math.expm1(-r * d / ell) / r
    z = complex(math.cos(omega * ts), math.sin(omega * ts))
    c = loop.kpi + loop.kii * ts * z / (z - 1.0)
    p = (g2 + g1 / z) / (z - a)
    return c * p / (1.0 + c * p)


class CurrentLoop:
    """The discrete PI current controller, one call per sample (C++ listing, section 15.10).

    Args:
        params: gains and limits.
        km: torque constant used for ``id = tau / km`` [N m/A].
    """

    def __init__(self, params: CurrentLoopParams, km: float) -> None:
        self.params = params
        self.km = float(km)
        self.intei = 0.0

    def reset(self) -> None:
        """Clear the integrator."""
        self.intei = 0.0

    def measure(self, i: float) -> float:
        """The current the 10-bit converter reports, ``ic = mi corr + bi`` [A]."""
        p = self.params
        if p.adc_bits <= 0:
            return min(max(i, -p.i_max), p.i_max)
        top = 2**p.adc_bits - 1
        mi = 2.0 * p.i_max / top
        corr = min(max(int(round((i + p.i_max) / mi)), 0), top)
        out: float = mi * corr - p.i_max
        return out

    def reference(self, tau: float) -> float:
        """The current reference ``id = tau / km`` clamped to ``+-IM`` [A]."""
        i_max = self.params.i_max
        return min(max(tau / self.km, -i_max), i_max)

    def __call__(self, tau: float, i_measured: float) -> float:
        """The voltage [V] for the torque command ``tau`` and the measured current ``ic``."""
        p = self.params
        ei = self.reference(tau) - i_measured
        propi = p.kpi * ei
        if -p.v_max < self.intei < p.v_max:
            self.intei += p.kii * p.ts * ei
        elif self.intei >= p.v_max:
            self.intei = 0.95 * p.v_max
        else:
            self.intei = -0.95 * p.v_max
        uf = min(max(propi + self.intei, -p.v_max), p.v_max)
        return pwm_quantise(uf, p.v_max, p.pwm_levels)


class ServoMotor(PlantComponent):
    """DC motor + digital PI current loop as the plant's actuator.

    The command ``u`` of the simulator is the torque the controller asks for; this
    component turns it into a current reference, a voltage (once per ``params.ts``) and
    an armature current, and applies ``km * i`` to the arm. It is implicit: its state
    ``(i, i_mean, intei, V, V_next, n)`` is advanced in :meth:`substep_update` (exact
    armature update; ``V`` is the applied voltage, ``V_next`` the one computed at the last
    sample, applied ``loop.delay`` after it; ``n`` counts substeps to find the sample
    instants). The simulator's sample period must equal ``loop.ts``. The torque over the
    substep in which the voltage switches is the mean current at the old voltage.

    Args:
        motor: the armature.
        loop: the PI loop.
        record: if true, :attr:`samples` collects ``(t, id, ic, V, i)`` at each loop sample.
    """

    name = "servo_motor"
    n_states = 6
    is_actuator = True
    implicit = True

    def __init__(
        self,
        motor: DCMotorParams | None = None,
        loop: CurrentLoopParams | None = None,
        record: bool = False,
    ) -> None:
        self.motor = motor or DCMotorParams()
        self.loop_params = loop or CurrentLoopParams()
        self._loop = CurrentLoop(self.loop_params, self.motor.km)
        self.record = record
        self.samples: list[tuple[float, float, float, float, float]] = []

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """Zero current, integrator and voltages at the start."""
        self._loop.reset()
        self.samples = []
        return np.zeros(6)

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The motor torque ``(km i_mean, 0)`` over the substep [N m]."""
        return np.array([self.motor.km * z[1], 0.0])

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """Advance the current; at a sample instant run the PI loop on the sampled current."""
        i0, _, _, voltage, v_next, count = (float(c) for c in z)
        omega = (float(x_new[0]) - float(x_old[0])) / h
        n_sub = max(1, int(round(self.loop_params.ts / h)))
        k = int(round(count))
        if k % n_sub == 0:  # this substep started at a sample instant
            self._loop.intei = float(z[2])
            ic = self._loop.measure(i0)
            v_next = self._loop(u, ic)
            if self.record:
                t = (k // n_sub) * self.loop_params.ts
                self.samples.append((t, self._loop.reference(u), ic, v_next, i0))
        # the voltage switches at `delay` after the sample, inside this substep or a later one
        s0 = (k % n_sub) * h
        d = self.loop_params.delay - s0
        i1 = i0
        if 0.0 <= d < h:
            i1 = self.motor.current_step(i1, voltage, omega, d) if d > 0.0 else i1
            voltage, h_rest = v_next, h - d
        else:
            h_rest = h
        i1 = self.motor.current_step(i1, voltage, omega, h_rest)
        i_mean = self._next_mean(i1, voltage, v_next, float(x_new[2]), h, d - h)
        return np.array([i1, i_mean, self._loop.intei, voltage, v_next, k + 1.0])

    def _next_mean(self, i: float, voltage: float, v_next: float, omega: float, h: float, d: float) -> float:
        """Mean current over the next substep; the voltage switches to ``v_next`` after ``d`` s if ``0 <= d < h``."""
        if not 0.0 <= d < h:
            return self.motor.mean_current(i, voltage, omega, h)
        first = self.motor.mean_current(i, voltage, omega, d) * d if d > 0.0 else 0.0
        i_mid = self.motor.current_step(i, voltage, omega, d) if d > 0.0 else i
        return (first + self.motor.mean_current(i_mid, v_next, omega, h - d) * (h - d)) / h

    def recorded(self) -> np.ndarray:
        """The recorded samples as an array of rows ``(t, id, ic, V, i)``."""
        return np.asarray(self.samples, dtype=float).reshape(-1, 5)
