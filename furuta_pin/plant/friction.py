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

from furuta_pin.model.friction import (
    ACOSTA_CP,
    ACOSTA_K,
    CoulombViscous,
    DeadZone,
    LuGreParams,
    StribeckStatic,
    acosta_table2_inertia,
    acosta_table2_lugre,
    phi,
    static_implicit_step,
)
from furuta_pin.plant.base import PlantComponent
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
]

logger = logging.getLogger(__name__)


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

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """The torque ``(0, -c_p dtheta_pend)`` [N m]."""
        return np.array([0.0, -self.c_p * x[3]])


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

    def _w(self, q: np.ndarray) -> float:
        j = self.joint
        return float(np.linalg.inv(self.model.mass_matrix(q))[j, j])

    def _ratio(self, q: np.ndarray) -> float:
        """``(M^-1)_j0 / (M^-1)_jj``: the joint's acceleration per unit command, in friction units."""
        if self.joint == 0:
            return 1.0
        inv = np.linalg.inv(self.model.mass_matrix(q))
        return float(inv[1, 0] / inv[1, 1])

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """Friction predicted for a zero command from the initial state, sensitivity to the command."""
        q = np.asarray(x0[:2], dtype=float)
        v = float(x0[2 + self.joint])
        state = np.array([self.z0, 0.0, 0.0, 0.0, 0.0])
        return self._predict(state, self.z0, v, 0.0, self._w(q), 1e-3, self._ratio(q))

    def _applied(self, z: np.ndarray, u: float) -> float:
        f = float(z[1]) + float(z[3]) * (u - float(z[4]))
        if not isinstance(self.friction, LuGreParams) and z[3] != 0.0:
            limit = self.friction.breakaway(f)
            f = min(max(f, -limit), limit)
        return f

    def _predict(
        self, out: np.ndarray, z_new: float, v_new: float, a_other: float, w: float, h: float, ratio: float
    ) -> np.ndarray:
        v_free = v_new + h * a_other
        fr = self.friction
        if isinstance(fr, LuGreParams):
            F, _ = fr.implicit_step(z_new, v_new, v_free, w, h)
            g = float(fr.g(float(v_new)))
            x = fr.sigma0 * abs(v_new) / g * h
            P = h * phi(x)
            s2 = fr.sigma2[0] if v_free >= 0.0 else fr.sigma2[1]  # type: ignore[index]
            c1 = fr.sigma0 * P + fr.sigma1 * P / h + s2
            dfdu = ratio * c1 * h * w / (1.0 + h * w * c1)
        else:
            F, v1 = static_implicit_step(fr, v_new, v_free, w, h)
            dfdu = ratio if v1 == 0.0 else 0.0
        out[0], out[1], out[2] = z_new, F, a_other
        out[3] = dfdu if self.command_is_torque else 0.0
        return out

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
        fr = self.friction
        z_new = fr.z_step(float(z[0]), v_new, h) if isinstance(fr, LuGreParams) else 0.0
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
