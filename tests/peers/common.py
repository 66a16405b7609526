"""What the peer comparison shares: the reference rig, the seeded samples, angle maps, metrics.

The *reference* is the package's shipped ``qube_servo2`` preset (Pinocchio, physical
inertia), driven by voltage through the preset's own motor constants, with Quanser's
published viscous damping added outside the rigid body:

    tau_arm  = km / Rm * (u - km * dtheta_arm) - Dr * dtheta_arm
    tau_pend = -Dp * dtheta_pend

Dr = 1e-3 N m s/rad and Dp = 5e-5 N m s/rad are the values of Quanser's parameter file
``qube3_rotpen_param.m`` (quanser/Quanser_Academic_Resources, commit
d1e5b292fd0ae71a3968dc7afee96d3ed240add3, path
6_teaching/1_Controls/Qube_Servo_3/sp6_pendulum_control/1b_lqr_control/digital_twin/matlab/
qube3_rotpen_param.m, variables ``br`` and ``bp``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from furuta_pin import FurutaModel, get_rig, load_model

SEED = 17
N_SAMPLES = 200
QUANSER_DR = 1e-3  # [N m s/rad] br of qube3_rotpen_param.m
QUANSER_DP = 5e-5  # [N m s/rad] bp of qube3_rotpen_param.m
ROTOR_HUB = 4.0e-6 + 0.6e-6  # [kg m^2] Jm + Jh, QUBE-Servo 2 user manual (the preset's arm_inertia)

Params = dict[str, float]
QddFunction = Callable[[np.ndarray, float, Params], np.ndarray]


@dataclass(frozen=True)
class Reference:
    """The package's QUBE-Servo 2 under voltage drive with viscous damping.

    Attributes:
        model: the Pinocchio model of the shipped preset.
        km: torque constant = back-emf constant [N m/A].
        rm: armature resistance [Ohm].
        dr: arm viscous damping [N m s/rad].
        dp: pendulum viscous damping [N m s/rad].
    """

    model: FurutaModel
    km: float
    rm: float
    dr: float = QUANSER_DR
    dp: float = QUANSER_DP

    def qdd(self, x: np.ndarray, u: float) -> np.ndarray:
        """Joint accelerations of the package at state ``x`` under voltage ``u`` [rad/s^2]."""
        x = np.asarray(x, float)
        tau_arm = self.km / self.rm * (u - self.km * x[2]) - self.dr * x[2]
        tau_pend = -self.dp * x[3]
        return self.model.aba(x[:2], x[2:], np.array((tau_arm, tau_pend)))


def reference() -> Reference:
    """The shipped ``qube_servo2`` preset with its motor and Quanser's damping."""
    rig = get_rig("qube_servo2")
    return Reference(model=load_model(rig), km=rig.motor_km, rm=rig.motor_r)


def samples(n: int = N_SAMPLES, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """The seeded states (package convention) and voltages every comparison uses.

    Angles are uniform on [-pi, pi), rates uniform on [-10, 10] rad/s, voltages uniform
    on [-10, 10] V (the amplifier range).

    Returns:
        ``(X, U)``: states (n, 4) and voltages (n,).
    """
    rng = np.random.default_rng(seed)
    X = np.column_stack(
        (
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(-math.pi, math.pi, n),
            rng.uniform(-10.0, 10.0, n),
            rng.uniform(-10.0, 10.0, n),
        )
    )
    U = rng.uniform(-10.0, 10.0, n)
    return X, U


@dataclass(frozen=True)
class AngleMap:
    """A peer's coordinates in terms of the package's.

    ``theta_arm = arm_sign * th``, ``theta_pend = pend_sign * al + pend_offset`` and
    ``u_package = input_sign * u_peer``. Every sign is +-1, so the map is its own
    inverse up to the offset.
    """

    arm_sign: float
    pend_sign: float
    pend_offset: float
    input_sign: float = 1.0

    def to_peer(self, x: np.ndarray, u: float) -> tuple[np.ndarray, float]:
        """A package state and voltage in the peer's coordinates."""
        th = self.arm_sign * x[0]
        al = self.pend_sign * (x[1] - self.pend_offset)
        return (
            np.array((th, al, self.arm_sign * x[2], self.pend_sign * x[3])),
            self.input_sign * u,
        )

    def acc_to_package(self, a: np.ndarray) -> np.ndarray:
        """A peer's joint accelerations in the package's coordinates."""
        return np.array((self.arm_sign * a[0], self.pend_sign * a[1]))


def peer_qdd_batch(
    qdd: QddFunction, params: Params, amap: AngleMap, X: np.ndarray, U: np.ndarray
) -> np.ndarray:
    """A peer's accelerations on package states, returned in the package's convention, (n, 2)."""
    out = np.empty((len(X), 2))
    for i, (x, u) in enumerate(zip(X, U)):
        xp, up = amap.to_peer(x, float(u))
        out[i] = amap.acc_to_package(qdd(xp, up, params))
    return out


def reference_qdd_batch(ref: Reference, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """The package's accelerations on the samples, (n, 2)."""
    return np.array([ref.qdd(x, float(u)) for x, u in zip(X, U)])


def relative_difference(a: np.ndarray, ref: np.ndarray) -> float:
    """Largest acceleration difference, each joint scaled by the reference's largest magnitude.

    ``max_j max_i |a_ij - ref_ij| / max_i |ref_ij|`` over samples ``i`` and joints ``j``.
    """
    return float(np.max(np.max(np.abs(a - ref), axis=0) / np.max(np.abs(ref), axis=0)))


def rk4_energy_drift(
    qdd: QddFunction,
    energy: Callable[[np.ndarray, Params], float],
    params: Params,
    x0: np.ndarray,
    t_end: float = 5.0,
    dt: float = 2.5e-4,
) -> float:
    """Largest excursion of a port's own energy from its start over an unforced run [J].

    Classical RK4 with step ``dt`` at zero input; the caller passes parameters without
    damping or back-emf, so an exact integrator of a right model keeps the energy.
    """

    def f(x: np.ndarray) -> np.ndarray:
        return np.concatenate((x[2:], qdd(x, 0.0, params)))

    x = np.asarray(x0, float).copy()
    e0 = energy(x, params)
    worst = 0.0
    for _ in range(int(round(t_end / dt))):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        worst = max(worst, abs(energy(x, params) - e0))
    return worst


def solve2(m11: float, m12: float, m22: float, r1: float, r2: float) -> np.ndarray:
    """Solve the symmetric 2x2 system ``[[m11, m12], [m12, m22]] a = (r1, r2)``."""
    det = m11 * m22 - m12 * m12
    return np.array(((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det))
