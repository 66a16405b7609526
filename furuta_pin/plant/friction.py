"""Joint friction as plant components: a friction law on either joint, and the pendulum's damping.

The laws themselves (LuGre (2.28)-(2.30), Coulomb + viscous, Stribeck, dead zone)
are parameter records in :mod:`furuta_pin.model.friction`; the components here
compose them into :class:`furuta_pin.sim.simulator.Plant`:

* :class:`JointFriction`, any of those laws on one joint, with the implicit
  (backward-Euler) friction torque of the (velocity, bristle) pair, so that the
  stick regime is unconditionally stable and static maps stick exactly;
  :class:`ArmFriction` on the arm, :class:`PendulumFriction` on the pendulum (a URDF's
  ``<dynamics friction damping>`` of the pendulum joint);
* :class:`PendulumDamping`, the pendulum bearing's viscous torque (2.27),
  ``tau_d = c_p dtheta_pend``;
* :class:`DeadZoneInput`, the dead zone as an input nonlinearity (section 15.6).
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from furuta_pin.jit import njit
from furuta_pin.model.friction import (
    ACOSTA_CP,
    ACOSTA_K,
    CoulombViscous,
    DeadZone,
    LuGreParams,
    StribeckStatic,
    acosta_table2_inertia,
    acosta_table2_lugre,
    lugre_implicit_step,
    lugre_z_step,
    static_map_step,
    stribeck_g,
)
from furuta_pin.plant.base import COMPONENT_DAMPING, COMPONENT_FRICTION, ComponentKernel, PlantComponent
from furuta_pin.validate import require_number

if TYPE_CHECKING:
    from furuta_pin.model.dynamics import FurutaModel

__all__ = [
    "ACOSTA_CP",
    "ACOSTA_K",
    "ArmFriction",
    "CoulombViscous",
    "DeadZone",
    "DeadZoneInput",
    "JointFriction",
    "LuGreParams",
    "PendulumDamping",
    "PendulumFriction",
    "StribeckStatic",
    "acosta_table2_inertia",
    "acosta_table2_lugre",
    "friction_applied",
    "friction_params",
    "friction_predict",
    "friction_z_step",
    "joint_inverse_inertia",
]

logger = logging.getLogger(__name__)

# ------------------------------------------------------------------ kernels
# The parameter vector of a joint friction kernel (:func:`friction_params`).
_F_JOINT, _F_LUGRE, _F_TORQUE, _F_S0, _F_S1 = 0, 1, 2, 3, 4
_F_S2, _F_TC, _F_TS, _F_VS = 5, 7, 9, 11  # (+, -) pairs
N_FRICTION_PARAMS = 13


def friction_params(
    friction: LuGreParams | CoulombViscous | StribeckStatic, joint: int, command_is_torque: bool
) -> np.ndarray:
    """The flat parameter vector of a friction law on ``joint`` (the kernels' layout).

    A :class:`CoulombViscous` map is the static Stribeck map with ``tau_s = tau_c`` (its level
    ``tau_c + 0 * exp(...)`` is ``tau_c`` exactly) and ``v_s = 1`` (its ``columns``).
    """
    prm = np.zeros(N_FRICTION_PARAMS)
    prm[_F_JOINT], prm[_F_TORQUE] = float(joint), 1.0 if command_is_torque else 0.0
    fr = friction
    if isinstance(fr, LuGreParams):
        prm[_F_LUGRE], prm[_F_S0], prm[_F_S1] = 1.0, fr.sigma0, fr.sigma1
        pairs = (fr.sigma2, fr.tau_c, fr.tau_s, fr.v_s)
    else:
        pairs = (fr.sigma2, *fr.columns)
    for k, pair in zip((_F_S2, _F_TC, _F_TS, _F_VS), pairs):
        prm[k], prm[k + 1] = pair  # type: ignore[misc]  # a Pair after __post_init__
    return prm


@njit
def _side(prm: np.ndarray, k: int, v: float) -> float:
    """The (+) entry of the pair at ``k`` for ``v >= 0``, else the (-) one."""
    out: float = prm[k] if v >= 0.0 else prm[k + 1]
    return out


@njit
def _pair(prm: np.ndarray, k: int) -> tuple[float, float]:
    """The ``(positive, negative)`` pair at ``k``."""
    return prm[k], prm[k + 1]


@njit
def _level(prm: np.ndarray, v: float) -> float:
    """:func:`~furuta_pin.model.friction.stribeck_level` (2.29) with the columns of the direction of ``v`` [N m]."""
    return stribeck_g(_pair(prm, _F_TC), _pair(prm, _F_TS), _pair(prm, _F_VS), v)


@njit
def _static_step(prm: np.ndarray, v0: float, v_free: float, w: float, h: float) -> tuple[float, float]:
    """:func:`~furuta_pin.model.friction.static_map_step` ``(F, v1)`` on the kernel's parameter vector."""
    tc, ts, vs = _pair(prm, _F_TC), _pair(prm, _F_TS), _pair(prm, _F_VS)
    return static_map_step(_pair(prm, _F_S2), tc, ts, vs, v0, v_free, w, h)


@njit
def _lugre_step(
    prm: np.ndarray, z0: float, v0: float, v_free: float, w: float, h: float
) -> tuple[float, float]:
    """:func:`~furuta_pin.model.friction.lugre_implicit_step`'s ``(F, c1)``, with ``c1 = dF/dv1``."""
    F, _, c1 = lugre_implicit_step(
        prm[_F_S0], prm[_F_S1], _side(prm, _F_S2, v_free), _level(prm, v0), z0, v0, v_free, w, h
    )
    return F, c1


@njit
def joint_inverse_inertia(m11: float, m12: float, m22: float, joint: int) -> tuple[float, float]:
    """``((M^-1)_jj, (M^-1)_j0 / (M^-1)_jj)`` of the 2x2 mass matrix (closed-form inverse, one formula for every engine)."""
    det = m11 * m22 - m12 * m12
    if joint == 0:
        return m22 / det, 1.0
    return m11 / det, -m12 / m11


@njit
def friction_applied(prm: np.ndarray, f_pred: float, dfdu: float, u_pred: float, u: float) -> float:
    """The friction torque held over the substep: the prediction moved with the command, clipped to breakaway."""
    f = f_pred + dfdu * (u - u_pred)
    if prm[_F_LUGRE] == 0.0 and dfdu != 0.0:
        limit = _side(prm, _F_TS, f)
        f = min(max(f, -limit), limit)
    return f


@njit
def friction_predict(
    prm: np.ndarray, z_new: float, v_new: float, a_other: float, w: float, h: float, ratio: float
) -> tuple[float, float, float]:
    """``(z, F, dF/du)`` for the next substep (:class:`JointFriction`), from the finished one's end state."""
    v_free = v_new + h * a_other
    if prm[_F_LUGRE] != 0.0:
        F, c1 = _lugre_step(prm, z_new, v_new, v_free, w, h)
        dfdu = ratio * c1 * h * w / (1.0 + h * w * c1)
    else:
        F, v1 = _static_step(prm, v_new, v_free, w, h)
        dfdu = ratio if v1 == 0.0 else 0.0
    return z_new, F, dfdu if prm[_F_TORQUE] != 0.0 else 0.0


@njit
def friction_z_step(prm: np.ndarray, z: float, v: float, h: float) -> float:
    """LuGre's bristle state after ``h`` at the constant velocity ``v`` (exact, (2.28)); 0 for a static map."""
    if prm[_F_LUGRE] == 0.0:
        return 0.0
    return lugre_z_step(prm[_F_S0], _level(prm, v), z, v, h)


class PendulumDamping(PlantComponent):
    """Viscous damping of the pendulum bearing, ``tau_d = c_p dtheta_pend`` (Acosta (2.27)).

    Args:
        c_p: damping constant [N m s/rad]; Acosta measured 2.26e-5.

    Raises:
        ValueError: ``c_p`` negative or not finite.
    """

    name = "pendulum_damping"

    def __init__(self, c_p: float = ACOSTA_CP) -> None:
        c_p = require_number("PendulumDamping field 'c_p'", c_p, bound="any", error=ValueError)
        if c_p < 0.0:
            raise ValueError(f"PendulumDamping field 'c_p' must be >= 0 N m s/rad, got {c_p!r}")
        self.c_p = c_p

    def torque(self, v: np.ndarray | float) -> np.ndarray | float:
        """The damping torque on the pendulum, ``-c_p v``, for the pendulum rate(s) ``v`` [N m]."""
        return -self.c_p * v

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The torque ``(0, -c_p dtheta_pend)`` [N m]."""
        return np.array([0.0, self.torque(float(x[3]))])

    def kernel(self) -> ComponentKernel:
        """The compiled form: the same torque, ``-c_p dtheta_pend`` at each RK4 stage."""
        return ComponentKernel(COMPONENT_DAMPING, np.array([self.c_p]))


class DeadZoneInput(PlantComponent):
    """The dead zone of the torque input as a plant component (no actuator).

    The direct path applies the command ``u``; this component adds ``dz(u) - u`` so the
    arm receives ``dz(u)``. Use it with a torque command (no motor component).
    """

    name = "dead_zone"

    def __init__(self, dead_zone: DeadZone) -> None:
        self.dead_zone = dead_zone

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``(dz(u) - u, 0)`` [N m]."""
        return np.array([float(self.dead_zone(float(u))) - u, 0.0])


class JointFriction(PlantComponent):
    """Friction (LuGre or a static map) on one joint, for :class:`furuta_pin.sim.simulator.Plant`.

    An implicit component (see the module docstring). Its state is
    ``(z, F, a_other, dF/du, u_pred)``: the bristle deflection [rad] (0 for static maps),
    the friction torque predicted for the next substep [N m], the joint's non-friction
    acceleration over the previous substep [rad/s^2], the sensitivity of the implicit
    friction to the command, and the command the prediction assumed [N m].
    :meth:`forces` returns ``-(F + dF/du (u - u_pred))`` on the joint: a jump of the command
    at a sample instant is met at once by the friction (for a sticking joint
    ``dF/du = (M^-1)_j0 / (M^-1)_jj``, 1 on the arm), not one substep late.
    :meth:`substep_update` advances ``z`` exactly with the substep's end velocity and solves
    the next ``F`` by backward Euler, with the joint's effective inertia ``1 / (M^-1)_jj``.

    The joint is the class attribute :attr:`joint`: 0 (arm, :class:`ArmFriction`) or 1
    (pendulum, :class:`PendulumFriction`).

    Args:
        model: the Furuta model (for ``M^-1``).
        friction: :class:`LuGreParams`, :class:`CoulombViscous` or :class:`StribeckStatic`.
        z0: initial bristle state [rad] (LuGre only).
        command_is_torque: the simulator's command is the arm torque (no motor component);
            with a motor, set False (the command is then a current reference, not a torque).
    """

    name = "joint_friction"
    n_states = 5
    implicit = True
    _prefix = ("arm_friction", "pendulum_friction")

    joint = 0

    def __init__(
        self,
        model: FurutaModel,
        friction: LuGreParams | CoulombViscous | StribeckStatic,
        z0: float = 0.0,
        command_is_torque: bool = True,
    ) -> None:
        if not isinstance(friction, (LuGreParams, CoulombViscous, StribeckStatic)):
            raise ValueError(
                f"{type(self).__name__} needs LuGreParams, CoulombViscous or StribeckStatic, "
                f"got {type(friction).__name__}"
            )
        self.model = model
        self.friction = friction
        self.z0 = float(z0)
        self.command_is_torque = bool(command_is_torque)
        self.name = f"{self._prefix[self.joint]}_{type(friction).__name__}"

    def _inverse(self, q: np.ndarray) -> tuple[float, float]:
        M = self.model.mass_matrix(q)
        w, ratio = joint_inverse_inertia(float(M[0, 0]), float(M[0, 1]), float(M[1, 1]), self.joint)
        return float(w), float(ratio)

    def _w(self, q: np.ndarray) -> float:
        """``(M^-1)_jj``: the joint's inverse effective inertia [1/(kg m^2)]."""
        return self._inverse(q)[0]

    def _ratio(self, q: np.ndarray) -> float:
        """``(M^-1)_j0 / (M^-1)_jj``: the joint's acceleration per unit command, in friction units."""
        return self._inverse(q)[1]

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """Friction predicted for a zero command from the initial state, sensitivity to the command."""
        q = np.asarray(x0[:2], dtype=float)
        v = float(x0[2 + self.joint])
        state = np.array([self.z0, 0.0, 0.0, 0.0, 0.0])
        return self._predict(state, self.z0, v, 0.0, self._w(q), 1e-3, self._ratio(q))

    def _applied(self, z: np.ndarray, u: float) -> float:
        return float(friction_applied(self._prm, float(z[1]), float(z[3]), float(z[4]), float(u)))

    @property
    def _prm(self) -> np.ndarray:
        """The kernel parameters of the current settings (rebuilt if they were reassigned)."""
        key = (self.friction, self.joint, self.command_is_torque)
        cached = self.__dict__.get("_kernel_prm")
        if cached is None or cached[0] != key:
            cached = (key, friction_params(*key))
            self.__dict__["_kernel_prm"] = cached
        prm: np.ndarray = cached[1]
        return prm

    def _predict(
        self, out: np.ndarray, z_new: float, v_new: float, a_other: float, w: float, h: float, ratio: float
    ) -> np.ndarray:
        out[0], out[1], out[3] = friction_predict(self._prm, z_new, v_new, a_other, w, h, ratio)
        out[2] = a_other
        return out

    def kernel(self) -> ComponentKernel:
        """The compiled form: :func:`friction_predict` and :func:`friction_applied`, as this class runs them."""
        return ComponentKernel(COMPONENT_FRICTION, self._prm.copy())

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The friction torque on the joint, ``-F_applied`` [N m] (0 on the other joint)."""
        out = np.zeros(2)
        out[self.joint] = -self._applied(z, u)
        return out

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """Bristle update over the finished substep and the friction for the next one."""
        j = self.joint
        v_old, v_new = float(x_old[2 + j]), float(x_new[2 + j])
        w = self._w(x_new[:2])
        a_other = (v_new - v_old) / h + self._w(x_old[:2]) * self._applied(z, u)
        z_new = float(friction_z_step(self._prm, float(z[0]), v_new, h))
        out = np.empty(5)
        out[4] = u
        return self._predict(out, z_new, v_new, a_other, w, h, self._ratio(x_new[:2]))


class ArmFriction(JointFriction):
    """Arm-joint friction (LuGre or a static map): a :class:`JointFriction` on joint 0.

    Args:
        model: the Furuta model (for the effective arm inertia ``1 / (M^-1)_00``).
        friction: :class:`LuGreParams`, :class:`CoulombViscous` or :class:`StribeckStatic`.
        z0: initial bristle state [rad] (LuGre only).
        command_is_torque: the simulator's command is the arm torque (no motor component).
    """

    name = "arm_friction"
    joint = 0


class PendulumFriction(JointFriction):
    """Pendulum-joint friction: a :class:`JointFriction` on joint 1, set-valued sticking like the arm's.

    A URDF's ``<dynamics friction="tau_c" damping="c"/>`` on the pendulum joint is
    ``CoulombViscous(tau_c, c)`` here (its viscous part then replaces a separate
    :class:`PendulumDamping`, so the damping is applied once). Its arguments are
    :class:`JointFriction`'s; the effective inertia is the pendulum's, ``1 / (M^-1)_11``.
    """

    name = "pendulum_friction"
    joint = 1
