"""The angle conventions the loader decides for a Furuta URDF, from inertia and gravity, never from names.

The package's angles are ``theta_arm`` and ``theta_pend``, with:

* ``theta_pend = 0`` upright: the pendulum's centre of mass as high above its pivot as it
  can be (at ``theta_arm = 0``), against gravity;
* a positive ``theta_pend`` tilts the pendulum towards the arm's positive rotation, which is
  ``M12 > 0`` at upright (the centre of mass moves the way the arm pushes it, (15.9));
* a positive ``theta_arm`` (and a positive arm torque) turns the arm counter-clockwise seen
  from above, "above" being against gravity: the arm's rotation axis points up.

A URDF's joint angles ``q`` are mapped to them by two signs and one offset,

    q_arm = arm_sign * theta_arm,    q_pend = pendulum_sign * theta_pend + pendulum_offset,

decided by :func:`decide` on the Pinocchio model of the file as written:

1. roles: the arm joint is the one nearer the root (it carries the other); its axis must be
   within 45 deg of the vertical and the pendulum's within 45 deg of the horizontal;
2. ``arm_sign``: the sign of (arm axis . up), ``up = -gravity / |gravity|``;
3. ``pendulum_offset``: the file's pendulum angle at which the pendulum's centre of mass
   (fixed children included) is highest, at the file's arm zero,
   ``atan2(up . (w x r), up . r)`` with ``w`` the pendulum axis and ``r`` the centre of mass's
   lever perpendicular to it; an angle within 1e-10 rad of 0 or pi is taken as exactly that;
4. ``pendulum_sign``: ``arm_sign * sign(M12_file)`` at that upright, so that ``M12 > 0``; a pendulum
   that does not couple to the arm (``M12 = 0``, its axis across the arm) keeps the file's sign, with
   a warning (such a rig is not controllable from the arm).
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from furuta_pin.errors import URDFError

__all__ = ["Conventions", "decide"]

_LOG = logging.getLogger(__name__)

_SNAP = 1e-10  # [rad] an upright within this of 0 or pi is the file's zero or its half turn
_MAX_ARM_TILT = 45.0  # [deg] the arm axis must be within this of the vertical
_DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class Conventions:
    """How a URDF's joint angles map to the package's, and why.

    ``q_arm = arm_sign * theta_arm`` and ``q_pend = pendulum_sign * theta_pend + pendulum_offset``,
    ``q`` being the file's joint angles.

    Attributes:
        arm_joint: the URDF joint that is the arm.
        pendulum_joint: the URDF joint that is the pendulum.
        arm_sign: +1 or -1 [1].
        pendulum_sign: +1 or -1 [1].
        pendulum_offset: the file's pendulum angle at upright [rad], in (-pi, pi].
        gravity: the gravity vector used [m/s^2], world frame of the file.
        arm_tilt: angle between the arm axis (signed to point up) and the vertical [rad].
        m12_upright: M12 at upright in the package's angles [kg m^2] (> 0; ~0 for an uncoupled pendulum).
        roles: why each joint is the arm or the pendulum, a sentence.
        arm: the arm-sign decision, a sentence.
        zero: the pendulum-zero decision, a sentence.
        pendulum: the pendulum-sign decision, a sentence.
        gravity_source: where the gravity vector came from, a sentence.
    """

    arm_joint: str
    pendulum_joint: str
    arm_sign: int  # [1]
    pendulum_sign: int  # [1]
    pendulum_offset: float  # [rad]
    gravity: tuple[float, float, float]  # [m/s^2]
    arm_tilt: float  # [rad]
    m12_upright: float  # [kg m^2]
    roles: str
    arm: str
    zero: str
    pendulum: str
    gravity_source: str

    def __post_init__(self) -> None:
        if self.arm_sign not in (-1, 1) or self.pendulum_sign not in (-1, 1):
            raise URDFError(f"Conventions signs must be +1 or -1, got {self.arm_sign}, {self.pendulum_sign}")
        if not (-math.pi < self.pendulum_offset <= math.pi):
            raise URDFError(f"Conventions pendulum_offset must be in (-pi, pi], got {self.pendulum_offset}")
        if len(self.gravity) != 3 or not all(math.isfinite(g) for g in self.gravity):
            raise URDFError(f"Conventions gravity must be three finite numbers, got {self.gravity}")

    @property
    def identity(self) -> bool:
        """True when the file's angles already are the package's."""
        return self.arm_sign == 1 and self.pendulum_sign == 1 and self.pendulum_offset == 0.0

    def sentences(self) -> tuple[str, ...]:
        """The decisions, one readable sentence each (roles, arm sign, zero, pendulum sign, gravity)."""
        return (self.roles, self.arm, self.zero, self.pendulum, self.gravity_source)

    def to_file(self, theta_arm: float, theta_pend: float) -> tuple[float, float]:
        """The file's joint angles ``(q_arm, q_pend)`` [rad] of the package's angles."""
        return (self.arm_sign * theta_arm, self.pendulum_sign * theta_pend + self.pendulum_offset)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict of every field."""
        out = asdict(self)
        out["gravity"] = list(self.gravity)
        return out


def _minus(phi: float) -> str:
    """`` - phi`` as text, with the sign folded (empty for 0)."""
    if phi == 0.0:
        return ""
    return f" - {phi:.6g}" if phi > 0 else f" + {-phi:.6g}"


def _fmt_vec(v: np.ndarray | tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


def _axis(model: Any, data: Any, jid: int) -> np.ndarray:
    """World direction of joint ``jid``'s positive rotation at the configuration of ``data``."""
    import pinocchio as pin

    J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)
    a: np.ndarray = np.asarray(J[3:, model.joints[jid].idx_v], dtype=float)
    unit: np.ndarray = a / np.linalg.norm(a)
    return unit


def _configuration(model: Any, angles: dict[int, float]) -> np.ndarray:
    import pinocchio as pin

    q: np.ndarray = pin.neutral(model)
    for jid, a in angles.items():
        j = model.joints[jid]
        if j.nq == 2:
            q[j.idx_q], q[j.idx_q + 1] = math.cos(a), math.sin(a)
        else:
            q[j.idx_q] = a
    return q


def decide(
    source: str,
    model: Any,
    arm_jid: int,
    pend_jid: int,
    *,
    gravity_source: str,
    pendulum_zero: str = "auto",
) -> Conventions:
    """Decide the conventions of a two-joint Furuta model built from a URDF as written.

    Args:
        source: the file, for messages.
        model: the Pinocchio model of the file, its ``gravity`` set to the world's.
        arm_jid: Pinocchio id of the arm joint (the one nearer the root).
        pend_jid: Pinocchio id of the pendulum joint.
        gravity_source: where ``model.gravity`` came from (a phrase for the record).
        pendulum_zero: ``"auto"`` (decide from gravity), or ``"upright"`` / ``"hanging"``
            to state what the file's pendulum zero is (checked against gravity).

    Returns:
        The decided :class:`Conventions`.

    Raises:
        URDFError: gravity is zero; the arm axis is more than 45 deg off vertical or the pendulum
            axis less than 45 deg from it; the pendulum has no mass or its centre of mass lies on its
            axis; M is singular at upright.
    """
    import pinocchio as pin

    arm_name = str(model.names[arm_jid])
    pend_name = str(model.names[pend_jid])
    gvec = np.asarray(model.gravity.linear, dtype=float)
    g = float(np.linalg.norm(gvec))
    if not g > 0.0:
        raise URDFError(f"{source}: gravity is zero: give the gravity vector of the rig's world")
    up = -gvec / g
    data = model.createData()
    q0 = pin.neutral(model)
    pin.computeJointJacobians(model, data, q0)
    u = _axis(model, data, arm_jid)
    cos_arm = float(u @ up)
    tilt_file = math.degrees(math.acos(min(1.0, abs(cos_arm))))
    if tilt_file > _MAX_ARM_TILT:
        raise URDFError(
            f"{source}: joint '{arm_name}' (the arm: it carries '{pend_name}') turns about {_fmt_vec(u)}, "
            f"{tilt_file:.1f} deg from the vertical of gravity {_fmt_vec(gvec)}; a Furuta arm turns about the "
            "vertical: if the file is not Z-up, give its gravity vector (e.g. (0, -9.81, 0) for Y-up)"
        )
    arm_sign = 1 if cos_arm > 0 else -1
    w = _axis(model, data, pend_jid)
    tilt_pend = math.degrees(math.acos(min(1.0, abs(float(w @ up)))))
    if tilt_pend < 90.0 - _MAX_ARM_TILT:
        raise URDFError(
            f"{source}: joint '{pend_name}' (the pendulum) turns about {_fmt_vec(w)}, only {tilt_pend:.1f} deg "
            "from the vertical; a Furuta pendulum swings about a horizontal axis"
        )
    # the pendulum's centre of mass (Pinocchio merged its fixed children into the joint's body)
    inertia = model.inertias[pend_jid]
    mass = float(inertia.mass)
    if not mass > 0.0:
        raise URDFError(
            f"{source}: joint '{pend_name}' (the pendulum) moves no mass: give its link an <inertial>"
        )
    pin.forwardKinematics(model, data, q0)
    placement = data.oMi[pend_jid]
    pivot = np.asarray(placement.translation, dtype=float)
    r = np.asarray(placement.act(inertia.lever), dtype=float) - pivot
    r_perp = r - float(r @ w) * w
    lever = float(np.linalg.norm(r_perp))
    if not lever > 1e-9 * max(float(np.linalg.norm(r)), 1e-3):
        raise URDFError(
            f"{source}: the pendulum's centre of mass lies on the axis of joint '{pend_name}': gravity gives "
            "it no torque, so it has no upright"
        )
    a_cos = float(up @ r_perp)
    a_sin = float(up @ np.cross(w, r_perp))
    phi = math.atan2(a_sin, a_cos)  # the file's pendulum angle of the highest centre of mass
    if abs(phi) < _SNAP:
        phi = 0.0
    elif abs(abs(phi) - math.pi) < _SNAP:
        phi = math.pi
    if phi == -math.pi:
        phi = math.pi
    height0 = a_cos  # the centre of mass's height above the pivot at the file's zero [m] (perpendicular part)
    if pendulum_zero == "upright":
        if height0 <= 0.0:
            raise URDFError(
                f"{source}: the pendulum zero was declared upright, but at the zero of '{pend_name}' its centre "
                f"of mass is {-height0:.4g} m below the pivot"
            )
        phi = 0.0
    elif pendulum_zero == "hanging":
        if height0 >= 0.0:
            raise URDFError(
                f"{source}: the pendulum zero was declared hanging, but at the zero of '{pend_name}' its centre "
                f"of mass is {height0:.4g} m above the pivot"
            )
        phi = math.pi
    # the coupling at upright decides the pendulum's sign
    q_up = _configuration(model, {pend_jid: phi})
    M = np.asarray(pin.crba(model, data, q_up), dtype=float)
    M = np.triu(M) + np.triu(M, 1).T
    va, vp = model.joints[arm_jid].idx_v, model.joints[pend_jid].idx_v
    M2 = M[np.ix_((va, vp), (va, vp))]
    eig = np.linalg.eigvalsh(M2)
    if not (eig[1] > 0.0 and eig[0] > 1e-9 * eig[1]):
        raise URDFError(
            f"{source}: the joint-space inertia M of joints '{arm_name}' and '{pend_name}' is singular at upright "
            f"(eigenvalues {eig[0]:.3g}, {eig[1]:.3g} kg m^2): give the moving links their masses and inertias"
        )
    m12 = float(M2[0, 1])
    coupled = abs(m12) > 1e-9 * math.sqrt(M2[0, 0] * M2[1, 1])
    if coupled:
        pend_sign = arm_sign * (1 if m12 > 0 else -1)
    else:  # no coupling (e.g. a pendulum axis across the arm): no sign to decide, the file's is kept
        pend_sign = 1
        _LOG.warning(
            "%s: M12 = %.3g kg m^2 at upright: the pendulum's swing does not couple to the arm (its axis is not "
            "along the arm), so the rig is not controllable from the arm; the file's pendulum sign is kept",
            source,
            m12,
        )
    tilt = math.acos(min(1.0, abs(cos_arm)))

    roles = (
        f"arm = joint '{arm_name}': nearer the base, it carries '{pend_name}', and turns about "
        f"{math.degrees(tilt):.3g} deg from the vertical; pendulum = joint '{pend_name}', its axis "
        f"{90.0 - tilt_pend:.3g} deg from the horizontal"
    )
    arm_text = (
        f"the file's positive rotation of '{arm_name}' is {'counter-clockwise' if arm_sign > 0 else 'clockwise'} "
        f"seen from above (its axis {_fmt_vec(u)} points {'up' if arm_sign > 0 else 'down'}): "
        f"theta_arm = {'' if arm_sign > 0 else '-'}q_{arm_name}"
    )
    if phi == 0.0:
        zero_text = f"at the file's zero of '{pend_name}' the pendulum is upright (centre of mass {lever:.4g} m from the axis, above it)"
    elif phi == math.pi:
        zero_text = f"at the file's zero of '{pend_name}' the pendulum hangs: upright is q_{pend_name} = pi"
    else:
        zero_text = f"the pendulum is upright at q_{pend_name} = {phi:.6g} rad (its centre of mass highest)"
    if pendulum_zero != "auto":
        zero_text += f" (declared {pendulum_zero} by the caller, checked against gravity)"
    if coupled:
        pend_text = (
            f"a positive q_{pend_name} tilts the pendulum {'towards' if m12 > 0 else 'away from'} the file's positive "
            f"arm rotation (M12 = {m12:.4g} kg m^2 in the file's angles at upright): theta_pend = "
            f"{'' if pend_sign > 0 else '-'}(q_{pend_name}{_minus(phi)})"
        )
    else:
        pend_text = (
            f"M12 = {m12:.3g} kg m^2 at upright: the pendulum does not couple to the arm, so no sign can be decided "
            f"from it; the file's is kept: theta_pend = q_{pend_name}{_minus(phi)}"
        )
    gravity_text = f"gravity {_fmt_vec(gvec)} m/s^2 ({gravity_source})"
    return Conventions(
        arm_joint=arm_name,
        pendulum_joint=pend_name,
        arm_sign=arm_sign,
        pendulum_sign=pend_sign,
        pendulum_offset=phi,
        gravity=(float(gvec[0]), float(gvec[1]), float(gvec[2])),
        arm_tilt=tilt,
        m12_upright=arm_sign * pend_sign * m12,
        roles=roles,
        arm=arm_text,
        zero=zero_text,
        pendulum=pend_text,
        gravity_source=gravity_text,
    )


DEFAULT_GRAVITY = _DEFAULT_GRAVITY
