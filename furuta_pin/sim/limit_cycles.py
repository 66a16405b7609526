"""Limit cycles of the textbook rig: measuring them in a log, predicting them by describing functions.

Hernández-Guzmán section 15.7 measures two kinds of sustained oscillation on the
textbook build under the flatness stabiliser (15.21) with the gains of Table 15.3:

* a slow arm oscillation caused by static friction at the motor shaft (period about
  8.5 s with the gains a), 5 s with b), about 2.3 s and dying out with c); Figs.
  15.10-15.19), which section 15.6 explains with a dead zone in the loop of Fig. 8.8
  and the loop transfer function ``G(s)`` (:func:`furuta_pin.model.linear.flat_loop_tf`);
* a fast oscillation at ``2 pi / 0.15 = 41.9`` rad/s with the gains d) and the current
  loop gain ``kpi = 0.03`` (Figs. 15.23-15.26; section 8.3.4 predicts about 48 rad/s),
  with the motor current lagging its reference by about 90 degrees; with
  ``kpi = 0.8`` it is gone.

This module holds the three pieces that docs/limit_cycles.md, the tests and
``scripts/reproduce_friction.py`` share:

* :func:`measure_oscillation` (period, amplitude and offset of a logged signal) and
  :func:`phase_lag` (the lag of one sampled signal behind another at a frequency);
* the describing-function predictions on python-control's
  :func:`control.describing_function_response`: :func:`predict_dead_zone` (the
  textbook's: dead zone at the plant input, loop ``G(s)``), and
  :func:`predict_coulomb` (Coulomb friction, a relay on the arm speed, in the same loop);
* :func:`simulate_case`: the default rig's digital loop (Ts = 10 ms, 400/1000-line
  encoders with x4 decoding, backward-difference rates) with a friction component and
  optionally the DC motor with its PI current loop (:mod:`furuta_pin.plant.motor`).
"""

from __future__ import annotations

import cmath
import logging
import math
import warnings
from dataclasses import dataclass, field
from typing import Literal

import control
import numpy as np

from furuta_pin.controllers.flatness import TABLE_15_2, FlatnessController, FlatnessGains
from furuta_pin.errors import DataError, SimulationError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.linear import FlatConstants, flat_constants, flat_loop_tf, flat_plant_tf, linearise, zoh
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.friction import ArmFriction, CoulombViscous, DeadZone, DeadZoneInput
from furuta_pin.plant.motor import SERIAL_DELAY, CurrentLoopParams, DCMotorParams, ServoMotor
from furuta_pin.plant.sensors import SensorConfig
from furuta_pin.sim.log import SimLog
from furuta_pin.sim.simulator import Plant, SimConfig, simulate

__all__ = [
    "FAST_SUBSTEP",
    "STATIC_FRICTION",
    "CaseResult",
    "CoulombRelay",
    "DFPrediction",
    "DeadZoneNonlinearity",
    "LimitCycleCase",
    "Oscillation",
    "dominant_mode",
    "fundamental_amplitude",
    "measure_oscillation",
    "phase_lag",
    "predict_coulomb",
    "predict_dead_zone",
    "sampled_loop_matrix",
    "simulate_case",
]

logger = logging.getLogger(__name__)

#: Static friction at the motor shaft of the textbook rig [N m]. The chapter prints none.
#: Section 15.7 attributes the constant arm offsets around which the limit cycles run to
#: static friction; an offset ``theta_0`` can only be held if ``|k1 theta_0| <= tau_s``, so the
#: three reported offsets give lower bounds: 0.0118 x 0.8 = 9.4e-3 (a), 0.0263 x 0.35 = 9.2e-3
#: (b), 0.0415 x 0.2 = 8.3e-3 N m (c). 9 mN m is 0.25 A of the motor's 2.5 A range, a
#: plausible no-load friction for a small brushed motor. Not tuned to any period.
STATIC_FRICTION = 0.009  # [N m]

#: Integration substep of the fast (kpi = 0.03) cases [s]. Their frequency converges only below
#: 1 ms: 38.9 rad/s at 1 ms, 39.3 at 0.5 ms, 40.5 at 0.25 ms, 40.7 at 0.125 ms (gains d), 5 s
#: from 0.1 rad; the stick-slip arm and the clamped armature current are resolved per substep).
FAST_SUBSTEP = 2.5e-4  # [s]


# ---------------------------------------------------------------- measurement
@dataclass(frozen=True)
class Oscillation:
    """A sustained oscillation measured in a log.

    Attributes:
        period: mean time between upward mean crossings [s] (``nan`` if fewer than two).
        amplitude: half the mean peak-to-peak over the whole cycles [signal unit].
        offset: mean of the signal over the whole cycles [signal unit].
        n_cycles: whole cycles found.
        period_spread: standard deviation of the cycle periods [s].
    """

    period: float  # [s]
    amplitude: float
    offset: float
    n_cycles: int
    period_spread: float = 0.0  # [s]

    @property
    def frequency(self) -> float:
        """``2 pi / period`` [rad/s]."""
        return 2.0 * math.pi / self.period if self.n_cycles else math.nan


def measure_oscillation(
    t: np.ndarray, y: np.ndarray, t_start: float = 0.0, hysteresis: float | None = None
) -> Oscillation:
    """Period, amplitude and offset of the oscillation of ``y`` after ``t_start``.

    Cycles are delimited by upward crossings of the mean, detected with a Schmitt
    trigger (the signal must have gone below ``mean - hysteresis`` before a crossing
    counts) so that encoder steps near the mean do not split a cycle; the crossing time
    is interpolated linearly. With fewer than two crossings the signal does not
    oscillate: ``n_cycles = 0``, ``period = nan``, ``amplitude`` is half its range.

    Args:
        t: sample times [s].
        y: the signal.
        t_start: ignore the samples before (the transient) [s].
        hysteresis: trigger half-width; default a quarter of the half-range of the central
            90 % of the samples.

    Raises:
        DataError: fewer than 4 samples after ``t_start`` or non-finite values.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    sel = t >= t_start
    t, y = t[sel], y[sel]
    if t.size < 4:
        raise DataError(f"measure_oscillation: {t.size} samples after t_start = {t_start:g} s; need 4")
    if not np.all(np.isfinite(y)):
        raise DataError("measure_oscillation: the signal contains NaN or infinite values")
    mean = float(np.mean(y))
    d = y - mean
    if hysteresis is None:
        lo, hi = np.percentile(d, [5.0, 95.0])
        hysteresis = 0.25 * 0.5 * float(hi - lo)
    crossings: list[float] = []
    armed = False
    last_neg = -1
    for i in range(d.size):
        if d[i] < 0.0:
            last_neg = i
        if d[i] < -hysteresis:
            armed = True
        elif armed and d[i] > hysteresis and last_neg >= 0:
            j = last_neg
            crossings.append(float(t[j] - d[j] * (t[j + 1] - t[j]) / (d[j + 1] - d[j])))
            armed = False
    if len(crossings) < 2:
        return Oscillation(math.nan, 0.5 * float(np.ptp(y)), mean, 0)
    periods = np.diff(crossings)
    p2p = []
    for a, b in zip(crossings[:-1], crossings[1:]):
        cyc = y[(t >= a) & (t < b)]
        p2p.append(float(np.ptp(cyc)))
    whole = (t >= crossings[0]) & (t < crossings[-1])
    return Oscillation(
        period=float(np.mean(periods)),
        amplitude=0.5 * float(np.mean(p2p)),
        offset=float(np.mean(y[whole])),
        n_cycles=len(periods),
        period_spread=float(np.std(periods)),
    )


def _fundamental(t: np.ndarray, y: np.ndarray, omega: float) -> complex:
    """The complex amplitude of ``y`` at ``omega`` over the whole cycles in ``t`` (``y ~ Re(c e^{j w t})``)."""
    n_cyc = math.floor((t[-1] - t[0]) * omega / (2.0 * math.pi))
    if n_cyc < 1:
        raise DataError("the signal does not span one period of the frequency asked for")
    keep = t < t[0] + n_cyc * 2.0 * math.pi / omega
    yk = y[keep] - np.mean(y[keep])
    return complex(2.0 * np.mean(yk * np.exp(-1j * omega * t[keep])))


def fundamental_amplitude(t: np.ndarray, y: np.ndarray, omega: float) -> float:
    """Amplitude of the component of ``y`` at ``omega`` [signal unit], what a describing function predicts.

    Raises:
        DataError: the signal does not span one period, or lengths differ.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    if t.size != y.size:
        raise DataError("fundamental_amplitude: time and signal must have the same length")
    return abs(_fundamental(t, y, omega))


def phase_lag(t: np.ndarray, reference: np.ndarray, response: np.ndarray, omega: float) -> float:
    """How far ``response`` lags ``reference`` at ``omega`` [deg], by a single-frequency DFT.

    Both are projected on ``exp(-j omega t)`` over the whole cycles contained in ``t``;
    the result is ``arg(R) - arg(Y)`` wrapped to (-180, 180].

    Raises:
        DataError: the signals do not span one period or have different lengths.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    r = np.asarray(reference, dtype=float).reshape(-1)
    y = np.asarray(response, dtype=float).reshape(-1)
    if not (t.size == r.size == y.size):
        raise DataError("phase_lag: time, reference and response must have the same length")
    lag = math.degrees(cmath.phase(_fundamental(t, r, omega) / _fundamental(t, y, omega)))
    return lag if lag > -180.0 else lag + 360.0


# ---------------------------------------------------------- describing functions
class DeadZoneNonlinearity(control.DescribingFunctionNonlinearity):  # type: ignore[misc]  # control is untyped
    """The dead zone of Fig. 8.7 for python-control's describing-function tools.

    Args:
        dead_zone: the symmetric dead zone (its (+) half-width is used).
    """

    def __init__(self, dead_zone: DeadZone) -> None:
        super().__init__()
        self.dead_zone = dead_zone

    def __call__(self, x: float) -> float:
        """The dead zone's output."""
        return float(self.dead_zone(float(x)))

    def describing_function(self, A: float) -> complex:
        """``N(A)`` of :meth:`furuta_pin.plant.friction.DeadZone.describing_function`."""
        return complex(self.dead_zone.describing_function(float(A)))

    def _isstatic(self) -> bool:
        return True


class CoulombRelay(control.DescribingFunctionNonlinearity):  # type: ignore[misc]  # control is untyped
    """Coulomb friction ``tau_c sgn(v)`` as a relay on the arm speed, ``N(A) = 4 tau_c / (pi A)``.

    Args:
        tau_c: the Coulomb level [N m].
    """

    def __init__(self, tau_c: float) -> None:
        super().__init__()
        self.tau_c = float(tau_c)

    def __call__(self, x: float) -> float:
        """The friction torque for the speed ``x``."""
        return math.copysign(self.tau_c, x) if x != 0.0 else 0.0

    def describing_function(self, A: float) -> complex:
        """``4 tau_c / (pi A)`` for a speed of amplitude ``A``."""
        return complex(4.0 * self.tau_c / (math.pi * max(float(A), 1e-300)))

    def _isstatic(self) -> bool:
        return True


@dataclass(frozen=True)
class DFPrediction:
    """A limit cycle predicted by ``1 + N(A) H(j omega) = 0``.

    Attributes:
        omega: frequency [rad/s].
        amplitude: amplitude of the nonlinearity's input (torque for the dead zone [N m],
            arm speed for the relay [rad/s]).
        arm_amplitude: amplitude of the arm angle [rad].
        pend_amplitude: amplitude of the pendulum angle [rad], from (15.26).
        loop_gain: ``H(j omega)`` at the crossing of the negative real axis (``sigma`` of section 15.6).
    """

    omega: float  # [rad/s]
    amplitude: float
    arm_amplitude: float  # [rad]
    pend_amplitude: float  # [rad]
    loop_gain: complex

    @property
    def period(self) -> float:
        """``2 pi / omega`` [s]."""
        return 2.0 * math.pi / self.omega


def _flat_gains(model: FurutaModel, gains: FlatnessGains) -> tuple[FlatConstants, control.TransferFunction]:
    fc = flat_constants(*linearise(model))
    return fc, flat_loop_tf(fc, gains.kv, gains.beta, gains.kd, gains.kp)


def _arm_and_pend(fc: FlatConstants, y_amp: float, omega: float) -> tuple[float, float]:
    """(15.26): ``z1 = Y (1 + h w^2 / (a + b h))``, ``z3 = -Y w^2 / (a + b h)`` (amplitudes)."""
    ab = fc.a + fc.b * fc.h
    return y_amp * abs(1.0 + fc.h * omega**2 / ab), y_amp * omega**2 / abs(ab)


def _intersection(H: control.LTI, F: control.DescribingFunctionNonlinearity, amplitudes: np.ndarray,
                  omega: np.ndarray) -> tuple[float, float]:  # fmt: skip
    with warnings.catch_warnings():
        # python-control warns when its local refinement stalls; the grid estimate is then returned
        warnings.simplefilter("ignore", UserWarning)
        resp = control.describing_function_response(H, F, amplitudes, omega, warn_nyquist=False)
    pts = [p for p in (resp.intersections or []) if np.isfinite(p[0]) and np.isfinite(p[1])]
    if not pts:
        raise DataError("no intersection of H(j omega) with -1/N(A): no limit cycle is predicted")
    a, w = pts[0]
    return float(a), float(w)


def predict_dead_zone(model: FurutaModel, gains: FlatnessGains, delta: float) -> DFPrediction:
    """The textbook's prediction (section 15.6, Figs. 8.7-8.9): a dead zone before the plant.

    ``G(s) = -D (kv s^3 + beta s^2 + beta kd s + beta kp) / (s^2 (s^2 - b))`` crosses the
    negative real axis at ``omega_sigma = sqrt(beta kd / kv)``, where ``G = sigma``; the
    cycle has ``N(A) = -1 / sigma``. The flat output's amplitude is the dead zone's
    output fundamental ``A N(A)`` times ``|P(j omega)|`` (15.20); arm and pendulum follow
    from (15.26).

    Args:
        model: the rig (its linearisation gives ``a, b, c, d``).
        gains: one row of Table 15.2.
        delta: the dead zone's half-width [N m].
    """
    fc, G = _flat_gains(model, gains)
    dz = DeadZone(delta)
    omega = np.logspace(-1, 2.5, 600)
    a, w = _intersection(G, DeadZoneNonlinearity(dz), delta * np.geomspace(1.0001, 100.0, 120), omega)
    y_amp = a * float(dz.describing_function(a)) * abs(complex(flat_plant_tf(fc)(1j * w)))
    arm, pend = _arm_and_pend(fc, y_amp, w)
    return DFPrediction(w, a, arm, pend, complex(G(1j * w)))


def predict_coulomb(model: FurutaModel, gains: FlatnessGains, tau_c: float) -> DFPrediction:
    """Coulomb friction on the arm as a relay on its speed, in the loop of section 15.6.

    A friction torque ``w`` at the plant input moves the flat output by
    ``Y = P W / (1 + G)`` ((15.20) closed by ``G``), the arm by
    ``Z1 = (1 - h s^2 / (a + b h)) Y`` ((15.19)), and the arm speed by ``s Z1``; the
    relay ``w = -tau_c sgn(dz1/dt)`` closes ``1 + N(A) H = 0`` with
    ``H = s (1 - h s^2 / (a + b h)) P / (1 + G)``.
    """
    fc, G = _flat_gains(model, gains)
    s = control.tf("s")
    ab = fc.a + fc.b * fc.h
    H = control.minreal(s * (1 - fc.h * s**2 / ab) * flat_plant_tf(fc) / (1 + G), verbose=False)
    omega = np.logspace(-1.5, 2.0, 600)
    a, w = _intersection(H, CoulombRelay(tau_c), np.geomspace(1e-3, 1e2, 150), omega)
    arm = a / w
    y_amp = arm / abs(1.0 + fc.h * w**2 / ab)
    return DFPrediction(w, a, arm, _arm_and_pend(fc, y_amp, w)[1], complex(H(1j * w)))


# ------------------------------------------------------- linear sampled loop
def _zoh_pair(Ac: np.ndarray, Bc: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    n = Ac.shape[0]
    if T <= 0.0:
        return np.eye(n), np.zeros((n, 1))
    return zoh(Ac, Bc.reshape(n, 1), T)


def sampled_loop_matrix(
    model: FurutaModel,
    gains: FlatnessGains,
    kpi: float,
    kii: float = 130.0,
    motor: DCMotorParams | None = None,
    ts: float = 0.01,
    delay: float = SERIAL_DELAY,
    velocity: Literal["backward", "exact"] = "backward",
) -> np.ndarray:
    """The one-sample transition matrix of the linearised digital loop with the motor and PI current loop.

    State ``(theta_arm, theta_pend, dtheta_arm, dtheta_pend, i, theta_arm[k-1],
    theta_pend[k-1], intei, V[k-1])``: the linearisation at the upright plus the armature
    ``L di/dt = V - R i - kb dtheta_arm`` (torque ``km i``); at each sample the C++
    listing's stabiliser on backward-difference (or exact) rates, ``id = tau / km``, the PI
    ``intei += kii Ts e``, ``V = kpi e + intei``; the previous voltage acts for the first
    ``delay`` s of the sample (the serial round trip of the listing, as
    :class:`furuta_pin.plant.motor.ServoMotor`). No limits
    or quantisation: its eigenvalues say whether small oscillations grow.
    """
    mp = motor or DCMotorParams()
    A, B = linearise(model)
    fc = flat_constants(A, B)
    K = FlatnessController.from_gains(fc, gains.kv, gains.beta, gains.kd, gains.kp).K
    Ac = np.zeros((5, 5))
    Ac[:4, :4] = A
    Ac[:4, 4] = B[:, 0] * mp.km
    Ac[4, 2] = -mp.kb / mp.l
    Ac[4, 4] = -mp.r / mp.l
    Bc = np.zeros(5)
    Bc[4] = 1.0 / mp.l
    A1, B1 = _zoh_pair(Ac, Bc, delay)
    A2, B2 = _zoh_pair(Ac, Bc, ts - delay)
    n = 9
    meas = np.zeros((4, n))
    meas[0, 0] = meas[1, 1] = 1.0
    if velocity == "backward":
        meas[2, 0], meas[2, 5], meas[3, 1], meas[3, 6] = 1 / ts, -1 / ts, 1 / ts, -1 / ts
    else:
        meas[2, 2] = meas[3, 3] = 1.0
    err = -(K @ meas) / mp.km
    err[4] -= 1.0
    intei = np.eye(n)[7] + kii * ts * err
    volt = kpi * err + intei
    x_mid = A1 @ np.eye(5, n) + B1 @ np.eye(n)[8:9]
    phi = np.zeros((n, n))
    phi[:5] = A2 @ x_mid + B2 @ volt.reshape(1, n)
    phi[5, 0] = phi[6, 1] = 1.0
    phi[7] = intei
    phi[8] = volt
    return phi


def dominant_mode(phi: np.ndarray, ts: float = 0.01) -> tuple[float, float]:
    """``(|z|, omega)`` of the eigenvalue of largest modulus: growth per sample and its frequency [rad/s]."""
    ev = np.linalg.eigvals(phi)
    z = ev[np.argmax(np.abs(ev))]
    return float(abs(z)), abs(float(np.angle(z))) / ts


# ---------------------------------------------------------------- simulation
Friction = Literal["none", "coulomb", "dead_zone"]


@dataclass(frozen=True)
class LimitCycleCase:
    """One experiment of section 15.7, simulated on the default rig.

    Attributes:
        gains: the row of Table 15.2 / 15.3 (``"a"`` to ``"d"``).
        friction: ``"coulomb"`` (static = Coulomb friction with sticking on the arm, the
            physical model), ``"dead_zone"`` (the textbook's model, on the torque; no motor)
            or ``"none"``.
        level: the static friction or the dead zone's half-width [N m].
        kpi: proportional gain of the current loop (``None``: no motor, the command is the
            arm torque, clipped to ``km IM``).
        kii: integral gain of the current loop [V/(A s)].
        duration: simulated time [s].
        theta_pend0: initial pendulum angle from upright [rad] (the arm at 0, at rest:
            the state when the stabiliser is switched on; the C++ switch needs
            ``3 e^2 + de^2 < 0.05``, i.e. ``|e| < 0.13``).
        substep: integration substep [s] (:data:`FAST_SUBSTEP` for the fast cases).
    """

    gains: str = "a"
    friction: Friction = "coulomb"
    level: float = STATIC_FRICTION  # [N m]
    kpi: float | None = 0.8  # [V/A]
    kii: float = 130.0  # [V/(A s)]
    duration: float = 40.0  # [s]
    theta_pend0: float = 0.1  # [rad]
    substep: float = 1e-3  # [s]

    def __post_init__(self) -> None:
        if self.gains not in TABLE_15_2:
            raise ValueError(f"LimitCycleCase field 'gains' must be one of a, b, c, d, got {self.gains!r}")
        if self.friction not in ("none", "coulomb", "dead_zone"):
            raise ValueError(
                f"LimitCycleCase field 'friction' must be none, coulomb or dead_zone, got {self.friction!r}"
            )
        if self.friction == "dead_zone" and self.kpi is not None:
            raise ValueError("LimitCycleCase: the dead zone acts on the torque command; use kpi=None")
        for name in ("level", "duration"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"LimitCycleCase field '{name}' must be a finite number >= 0")
        if not (math.isfinite(self.substep) and self.substep > 0.0):
            raise ValueError(
                f"LimitCycleCase field 'substep' must be a finite number > 0, got {self.substep!r}"
            )


@dataclass
class CaseResult:
    """A simulated case: the log and, with a motor, its loop samples ``(t, id, ic, V, i)``."""

    case: LimitCycleCase
    log: SimLog
    motor_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))


def simulate_case(model: FurutaModel, case: LimitCycleCase) -> CaseResult:
    """Run one case on the rig's digital loop (the rig's Ts, encoders, backward differences).

    Raises:
        SimulationError: the run became non-finite.
    """
    rig = model.rig
    if rig is None:
        raise SimulationError(
            "the limit-cycle cases run on a preset rig's digital loop; this model has no rig"
        )
    fc = flat_constants(*linearise(model))
    g = TABLE_15_2[case.gains]
    ctrl = FlatnessController.from_gains(fc, g.kv, g.beta, g.kd, g.kp)
    comps: list[PlantComponent] = []
    motor = None
    saturation = rig.torque_limit
    if case.kpi is not None:
        i_max = rig.torque_limit / rig.motor_km
        motor = ServoMotor(
            DCMotorParams(
                km=rig.motor_km, kb=rig.motor_km, r=rig.motor_r, l=rig.motor_l, current_limit=i_max
            ),
            CurrentLoopParams(kpi=case.kpi, kii=case.kii, ts=rig.ts, v_max=rig.voltage_limit, i_max=i_max),
            record=True,
        )
        comps.append(motor)
        saturation = math.inf  # the loop clamps id to +-IM itself
    if case.friction == "coulomb" and case.level > 0.0:
        comps.append(ArmFriction(model, CoulombViscous(tau_c=case.level), command_is_torque=motor is None))
    elif case.friction == "dead_zone":
        comps.append(DeadZoneInput(DeadZone(case.level)))
    cfg = SimConfig(ts=rig.ts, duration=case.duration, saturation=saturation, substep=case.substep)
    sensors = SensorConfig(counts_per_rev=rig.counts_per_rev)
    log = simulate(Plant(model, comps), ctrl, [0.0, case.theta_pend0, 0.0, 0.0], cfg, sensors)
    samples = motor.recorded() if motor is not None else np.zeros((0, 5))
    return CaseResult(case, log, samples)
