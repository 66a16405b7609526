"""What a model declares about its rig beyond the rigid bodies: limits, damping, sensors, motor.

One accessor, :func:`declared`, so that the run, the controllers and the design read these
facts in one place. A model built from a :class:`~furuta_pin.description.rig.Rig` declares the
rig's fields; a model loaded from a URDF declares what the loader found in the file
(``model.torque_limit`` from ``<limit effort>``, ``model.joint_damping`` and
``model.joint_friction`` from ``<dynamics>``, ``model.conventions`` the loader's sign and
offset decisions). Where the model carries such an attribute it wins over the rig's field (but a rig's damping
is the rig's ``(arm_damping, pend_damping)``: the arm's viscous damping has no other home);
where neither says anything the value is "none declared" (``math.inf`` for a limit, zeros for
damping, ``None`` for a sample period, encoders or a motor), never a guess.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from furuta_pin.model.dynamics import FurutaModel
    from furuta_pin.model.friction import CoulombViscous, LuGreParams, StribeckStatic

__all__ = ["Declared", "Motor", "declared"]


@dataclass(frozen=True)
class Motor:
    """A DC motor driven by voltage: ``L di/dt = V - R i - km w``, ``tau = km i``.

    Attributes:
        km: torque constant, equal to the back-EMF constant [N m/A].
        r: armature resistance [Ohm].
        l: armature inductance [H].
        voltage_limit: the amplifier's largest voltage magnitude [V].
    """

    km: float  # [N m/A]
    r: float  # [Ohm]
    l: float  # [H]
    voltage_limit: float  # [V]

    @property
    def back_emf_damping(self) -> float:
        """The arm damping of the back-EMF under voltage drive, ``km^2 / R`` [N m s/rad]."""
        return self.km**2 / self.r

    @property
    def stall_torque(self) -> float:
        """The torque at the voltage limit and zero speed, ``km V_max / R`` [N m]."""
        return self.km * self.voltage_limit / self.r


@dataclass(frozen=True)
class Declared:
    """The facts a model declares (see the module docstring).

    Attributes:
        torque_limit: the actuator's torque limit [N m] (``math.inf``: none declared).
        joint_damping: viscous damping (arm, pendulum) [N m s/rad].
        joint_friction: Coulomb friction (arm, pendulum) [N m].
        arm_friction: the arm's friction law (LuGre or a static map), ``None`` if none.
        ts: the rig's control sample period [s], ``None`` if none declared.
        counts_per_rev: encoder counts per revolution after decoding (arm, pendulum), ``None``.
        motor: the voltage-driven motor, ``None`` if the rig is driven by torque.
        conventions: the loader's convention decisions as a record (JSON-ready).
    """

    torque_limit: float = math.inf  # [N m]
    joint_damping: tuple[float, float] = (0.0, 0.0)  # [N m s/rad]
    joint_friction: tuple[float, float] = (0.0, 0.0)  # [N m]
    arm_friction: LuGreParams | CoulombViscous | StribeckStatic | None = None
    ts: float | None = None  # [s]
    counts_per_rev: tuple[int, int] | None = None  # [counts/rev]
    motor: Motor | None = None
    conventions: dict[str, Any] = field(default_factory=dict)


def _conventions(model: FurutaModel) -> dict[str, Any]:
    record = getattr(model, "conventions", None)
    if record is not None and hasattr(record, "as_dict"):
        return dict(record.as_dict())
    if model.rig is not None:
        return {"converted": False, "note": "written from the rig in the package convention; no conversion"}
    return {"converted": False, "note": "no conversion was applied (the loader recorded none)"}


def declared(model: FurutaModel) -> Declared:
    """The limits, damping, friction, sample period, encoders and motor that ``model`` declares."""
    rig = model.rig
    motor = None
    if rig is not None and rig.drive == "voltage":
        motor = Motor(rig.motor_km, rig.motor_r, rig.motor_l, rig.voltage_limit)
    limit = getattr(model, "torque_limit", rig.torque_limit if rig is not None else math.inf)
    if rig is not None:  # the rig record is the source of a preset's damping (the arm's included)
        damping: tuple[float, float] = (rig.arm_damping, rig.pend_damping)
    else:
        damping = getattr(model, "joint_damping", (0.0, 0.0))
    friction = getattr(model, "joint_friction", (0.0, 0.0))
    return Declared(
        torque_limit=float(limit),
        joint_damping=(float(damping[0]), float(damping[1])),
        joint_friction=(float(friction[0]), float(friction[1])),
        arm_friction=rig.arm_friction if rig is not None else None,
        ts=float(rig.ts) if rig is not None else None,
        counts_per_rev=rig.counts_per_rev if rig is not None else None,
        motor=motor,
        conventions=_conventions(model),
    )
