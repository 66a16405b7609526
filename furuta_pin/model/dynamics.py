"""The one wrapper over Pinocchio: Furuta dynamics on angles, at bare-Pinocchio cost.

All functions take the package's coordinates: ``q = (theta_arm, theta_pend)``
and ``v = (dtheta_arm, dtheta_pend)`` in rad and rad/s, with
``theta_pend = 0`` upright (:mod:`furuta_pin.description.conventions`).

The Pinocchio model is built *on angles*: two 1-DoF revolute joints (``nq = nv = 1``
each, ``JointModelRX``/``RY``/``RZ`` or ``JointModelRevoluteUnaligned``) whose axes carry
the decided signs and whose pendulum placement carries the decided zero offset, so that
Pinocchio's ``q`` *is* ``(theta_arm, theta_pend)``: no per-call (cos, sin) encoding and no
sign map at call time. The joint frames, bodies and frames are the file's own (a rotation
about a joint's own axis commutes with it), so inertial parameters, frames and visuals are
those of the URDF as written. The file's model is kept as :attr:`FurutaModel.file_model`
for cross-checks; ``q_file = (arm_sign theta_arm, pendulum_sign theta_pend + offset)``.

The equations are the standard rigid-body ones,

    M(q) qdd + C(q, v) v + g(q) = (tau, 0),

with ``C`` from Pinocchio's ``computeCoriolisMatrix``, which is the
Christoffel-symbol factorisation used by the three sources (15.9), Kasahara (15)
and Acosta (2.11); so ``dM/dt - 2 C`` is skew-symmetric.

Work buffers: each thread gets its own ``pin.Data`` (:attr:`FurutaModel.data` is
thread-local), so one model may be used from several threads at once.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from furuta_pin.description.conventions import Conventions, decide
from furuta_pin.description.rig import PRESETS, Rig
from furuta_pin.description.urdf import (
    Description,
    PendulumZero,
    load_description,
    preset_urdf_path,
    write_urdf,
)
from furuta_pin.errors import URDFError

__all__ = ["FurutaModel", "load_model"]

InertiaModel = Literal["physical", "planar"]


@dataclass(frozen=True)
class _JointMap:
    """Where an angle sits in Pinocchio's vectors (on angles: its own index, no offset)."""

    idx_q: int
    nq: int
    idx_v: int
    offset: float  # [rad]


def _arr(x: Any) -> np.ndarray:
    """``x`` as a float array (Pinocchio takes arrays, not lists or tuples)."""
    return np.asarray(x, dtype=float)


class _Work(threading.local):
    """Per-thread work buffers: one ``pin.Data`` and one torque vector per thread, made on first use."""

    def __init__(self, model: pin.Model) -> None:
        self.data = model.createData()
        self.tau = np.zeros(2)


def _revolute(axis: np.ndarray) -> Any:
    """The cheapest Pinocchio revolute joint about the unit ``axis`` (joint frame)."""
    for k, joint in enumerate((pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)):
        if axis[k] == 1.0 and axis[(k + 1) % 3] == 0.0 and axis[(k + 2) % 3] == 0.0:
            return joint()
    return pin.JointModelRevoluteUnaligned(float(axis[0]), float(axis[1]), float(axis[2]))


def _model_on_angles(raw: pin.Model, conv: Conventions) -> pin.Model:
    """The file's model rebuilt with 1-DoF joints whose angles are the package's.

    For each joint, ``q_file = sign * theta + offset`` about the file's axis ``a`` equals a
    rotation ``theta`` about ``sign * a`` after a fixed rotation ``offset`` about ``a``; the
    latter is folded into the joint placement. Both rotations are about ``a``, so the joint
    frame at ``theta`` is the file's at ``q_file``: bodies and frames are copied unchanged.
    """
    ids = (raw.getJointId(conv.arm_joint), raw.getJointId(conv.pendulum_joint))
    if ids != (1, 2) or raw.njoints != 3:
        raise URDFError(f"unexpected joint layout in Pinocchio: {list(raw.names)}")
    data = raw.createData()
    pin.computeJointJacobians(raw, data, pin.neutral(raw))
    out = pin.Model()
    out.name = raw.name
    out.inertias[0] = raw.inertias[0]
    lower, upper = np.full(2, -np.inf), np.full(2, np.inf)
    for jid, sign, offset in ((1, conv.arm_sign, 0.0), (2, conv.pendulum_sign, conv.pendulum_offset)):
        joint = raw.joints[jid]
        J = pin.getJointJacobian(raw, data, jid, pin.ReferenceFrame.LOCAL)
        axis = np.asarray(J[3:, joint.idx_v], dtype=float)
        axis = axis / np.linalg.norm(axis)
        placement = raw.jointPlacements[jid]
        if offset != 0.0:
            placement = placement * pin.SE3(pin.AngleAxis(offset, axis).matrix(), np.zeros(3))
        new = out.addJoint(int(raw.parents[jid]), _revolute(sign * axis), placement, str(raw.names[jid]))
        out.appendBodyToJoint(new, raw.inertias[jid], pin.SE3.Identity())
        if joint.nq == 1:  # a revolute joint: its limits on the file's angle, mapped
            lo, hi = (
                float(raw.lowerPositionLimit[joint.idx_q]) - offset,
                float(raw.upperPositionLimit[joint.idx_q]) - offset,
            )
            lower[jid - 1], upper[jid - 1] = (lo, hi) if sign > 0 else (-hi, -lo)
    out.lowerPositionLimit = lower
    out.upperPositionLimit = upper
    for name in ("effortLimit", "velocityLimit", "damping", "friction"):
        setattr(out, name, np.array(getattr(raw, name), dtype=float))
    for frame in list(raw.frames)[1:]:
        out.addFrame(
            pin.Frame(
                frame.name, frame.parentJoint, frame.parentFrame, frame.placement, frame.type, frame.inertia
            ),
            False,
        )
    out.gravity = raw.gravity
    return out


class FurutaModel:
    """Furuta pendulum dynamics from a URDF, through Pinocchio, on the package's angles.

    Build one with :meth:`from_rig`, :meth:`from_urdf` or :func:`load_model`.

    Attributes:
        description: the checked URDF and its decided conventions.
        conventions: the angle maps and their reasons (:class:`~furuta_pin.description.conventions.Conventions`).
        rig: the rig the URDF came from, if any.
        inertia_model: ``"physical"`` or ``"planar"`` (see :mod:`furuta_pin.description.rig`).
        pin_model: the Pinocchio model on angles (``q`` is ``(theta_arm, theta_pend)``), with the
            planar projection applied.
        file_model: the Pinocchio model of the URDF as written (same gravity and projection).
        torque_limit: the arm's torque limit [N m] (``<limit effort>`` or the rig's; ``math.inf`` if none).
        joint_damping: viscous damping (arm, pendulum) [N m s/rad] (``<dynamics damping>``; for a rig,
            its ``pend_damping``).
        joint_friction: Coulomb friction (arm, pendulum) [N m] (``<dynamics friction>``; 0 for a rig,
            whose arm friction law is ``rig.arm_friction``).
    """

    def __init__(
        self,
        description: Description,
        *,
        inertia_model: InertiaModel = "physical",
        rig: Rig | None = None,
    ) -> None:
        if inertia_model not in ("physical", "planar"):
            raise URDFError(f"inertia_model must be 'physical' or 'planar', got {inertia_model!r}")
        try:
            raw = pin.buildModelFromXML(description.xml)
        except (ValueError, RuntimeError) as exc:
            raise URDFError(
                f"{description.source}: Pinocchio's URDF parser refused the file ({exc})"
            ) from None
        raw.gravity = pin.Motion(np.array(description.gravity, dtype=float), np.zeros(3))
        conv = description.conventions
        if conv is None:
            conv = decide(
                description.source,
                raw,
                raw.getJointId(description.arm_joint),
                raw.getJointId(description.pendulum_joint),
                gravity_source="given with the description",
            )
            description = dataclasses.replace(
                description, conventions=conv, pendulum_offset=conv.pendulum_offset
            )
        self.description = description
        self.conventions: Conventions = conv
        self.rig = rig
        self.inertia_model: InertiaModel = inertia_model
        if rig is not None:
            self.torque_limit = float(rig.torque_limit)
            self.joint_damping: tuple[float, float] = (0.0, float(rig.pend_damping))
            self.joint_friction: tuple[float, float] = (0.0, 0.0)
        else:
            self.torque_limit = float(description.torque_limit)
            self.joint_damping = description.joint_damping
            self.joint_friction = description.joint_friction
        self.file_model = raw
        self.pin_model = _model_on_angles(raw, conv)
        self.arm_joint_id = 1
        self.pend_joint_id = 2
        # Where each angle sits in Pinocchio's q (read by the simulator's encoding): itself, no offset.
        self._maps = (_JointMap(0, 1, 0, 0.0), _JointMap(1, 1, 1, 0.0))
        if inertia_model == "planar":
            self._apply_planar()
        self._work = _Work(self.pin_model)
        self._zero_pe = 0.0
        self._zero_pe = self.potential_energy(np.zeros(2))

    # ------------------------------------------------------------ work buffers
    @property
    def data(self) -> Any:
        """This thread's ``pin.Data`` of :attr:`pin_model` (made on first use in each thread)."""
        return self._work.data

    @data.setter
    def data(self, value: Any) -> None:
        """Replace the work buffers after :attr:`pin_model` was changed: every thread gets new ones."""
        self._work = _Work(self.pin_model)
        self._work.data = value

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_work"]  # per-thread buffers are neither copied nor pickled
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._work = _Work(self.pin_model)

    # ------------------------------------------------------------ construction
    @classmethod
    def from_rig(cls, rig: Rig) -> FurutaModel:
        """The model of a rig, under the rig's ``inertia_model``."""
        desc = load_description(xml=write_urdf(rig), gravity=(0.0, 0.0, -rig.g))
        assert desc.conventions is not None
        conv = dataclasses.replace(
            desc.conventions, gravity_source=f"gravity (0, 0, -{rig.g:g}) m/s^2 (the rig's g, {rig.name})"
        )
        desc = dataclasses.replace(desc, source=f"<rig {rig.name}>", conventions=conv)
        return cls(desc, inertia_model=rig.inertia_model, rig=rig)

    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        pendulum_zero: PendulumZero = "auto",
        inertia_model: InertiaModel = "physical",
        gravity: tuple[float, float, float] | np.ndarray | None = None,
    ) -> FurutaModel:
        """The model of a URDF file (checked, conventions decided, by :func:`load_description`)."""
        return cls(
            load_description(path, pendulum_zero=pendulum_zero, gravity=gravity), inertia_model=inertia_model
        )

    @classmethod
    def from_urdf_text(
        cls,
        xml: str,
        *,
        pendulum_zero: PendulumZero = "auto",
        inertia_model: InertiaModel = "physical",
        gravity: tuple[float, float, float] | np.ndarray | None = None,
    ) -> FurutaModel:
        """The model of a URDF given as text (see :meth:`from_urdf`)."""
        return cls(
            load_description(xml=xml, pendulum_zero=pendulum_zero, gravity=gravity),
            inertia_model=inertia_model,
        )

    def _apply_planar(self) -> None:
        """Project the pendulum's COM inertia onto its pivot axis: (a^T I a) a a^T (in both models)."""
        for model, jid in (
            (self.pin_model, self.pend_joint_id),
            (self.file_model, self.file_model.getJointId(self.conventions.pendulum_joint)),
        ):
            data = model.createData()
            pin.computeJointJacobians(model, data, pin.neutral(model))
            J = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL)
            axis = np.asarray(J[3:, model.joints[jid].idx_v], dtype=float)
            axis = axis / np.linalg.norm(axis)
            inertia = model.inertias[jid]
            I_c = np.asarray(inertia.inertia)
            j_axis = float(axis @ I_c @ axis)
            model.inertias[jid] = pin.Inertia(inertia.mass, inertia.lever, j_axis * np.outer(axis, axis))

    # --------------------------------------------------------------- encoding
    def to_pin_q(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """Pinocchio configuration of angles ``q = (theta_arm, theta_pend)``: the angles themselves (a copy)."""
        return np.array(q, dtype=float)

    def from_pin_q(self, q_pin: np.ndarray) -> np.ndarray:
        """Angles ``(theta_arm, theta_pend)`` of a Pinocchio configuration: the configuration itself (a copy)."""
        return np.array(q_pin, dtype=float)

    def to_file_q(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """The configuration of :attr:`file_model` (``(cos, sin)`` for continuous joints) at angles ``q``."""
        angles = self.conventions.to_file(float(q[0]), float(q[1]))
        out: np.ndarray = pin.neutral(self.file_model)
        for jid, a in zip((1, 2), angles):
            joint = self.file_model.joints[jid]
            if joint.nq == 2:
                out[joint.idx_q], out[joint.idx_q + 1] = math.cos(a), math.sin(a)
            else:
                out[joint.idx_q] = a
        return out

    # ---------------------------------------------------------------- dynamics
    # Each call hands the angles straight to Pinocchio (the model is on angles); a list or a
    # tuple, which Pinocchio refuses with a TypeError, is converted and the call made again.
    # Pinocchio >= 3 returns fresh, symmetric arrays.
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), the 2x2 joint-space inertia matrix [kg m^2] (CRBA)."""
        try:
            out: np.ndarray = pin.crba(self.pin_model, self._work.data, q)
        except TypeError:
            out = pin.crba(self.pin_model, self._work.data, _arr(q))
        return out

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) [kg m^2 / s], the Christoffel factorisation of the velocity terms."""
        try:
            out: np.ndarray = pin.computeCoriolisMatrix(self.pin_model, self._work.data, q, v)
        except TypeError:
            out = pin.computeCoriolisMatrix(self.pin_model, self._work.data, _arr(q), _arr(v))
        return out

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """g(q) [N m], the generalised gravity torque."""
        try:
            out: np.ndarray = pin.computeGeneralizedGravity(self.pin_model, self._work.data, q)
        except TypeError:
            out = pin.computeGeneralizedGravity(self.pin_model, self._work.data, _arr(q))
        return out

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + g(q) [N m]."""
        try:
            out: np.ndarray = pin.nonLinearEffects(self.pin_model, self._work.data, q, v)
        except TypeError:
            out = pin.nonLinearEffects(self.pin_model, self._work.data, _arr(q), _arr(v))
        return out

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics: the joint torques [N m] that produce acceleration ``a``."""
        try:
            out: np.ndarray = pin.rnea(self.pin_model, self._work.data, q, v, a)
        except TypeError:
            out = pin.rnea(self.pin_model, self._work.data, _arr(q), _arr(v), _arr(a))
        return out

    def aba(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics: joint accelerations [rad/s^2] under joint torques ``tau``."""
        try:
            out: np.ndarray = pin.aba(self.pin_model, self._work.data, q, v, tau)
        except TypeError:
            out = pin.aba(self.pin_model, self._work.data, _arr(q), _arr(v), _arr(tau))
        return out

    def dynamics(self, x: np.ndarray, tau_arm: float) -> np.ndarray:
        """State derivative ``xdot`` of ``x = (q, v)`` under arm torque ``tau_arm``."""
        x = _arr(x)
        work = self._work
        work.tau[0] = float(tau_arm)
        acc = pin.aba(self.pin_model, work.data, x[:2], x[2:], work.tau)
        return np.concatenate((x[2:], acc))

    def aba_derivatives(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Analytic derivatives of ABA: ``(d qdd/d q, d qdd/d v, M^-1)`` on angles."""
        dq, dv, minv = pin.computeABADerivatives(self.pin_model, self._work.data, _arr(q), _arr(v), _arr(tau))
        minv = np.array(minv)
        minv[1, 0] = minv[0, 1]
        return np.array(dq), np.array(dv), minv

    def mass_matrix_dot(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dM/dt along velocity ``v``, from Pinocchio's analytic RNEA derivatives.

        ``d tau / d q`` at zero velocity and acceleration ``e_j`` is
        ``d(M e_j)/dq + dg/dq``; removing the gravity part and contracting with
        ``v`` gives column ``j`` of dM/dt.
        """
        qp = _arr(q)
        v = _arr(v)
        data = self._work.data
        zero = np.zeros(2)
        dg = np.array(pin.computeRNEADerivatives(self.pin_model, data, qp, zero, zero)[0])
        out = np.empty((2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = 1.0
            dtau = np.array(pin.computeRNEADerivatives(self.pin_model, data, qp, zero, e)[0])
            out[:, j] = (dtau - dg) @ v
        return out

    # ------------------------------------------------------------- energy
    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy [J]."""
        return float(pin.computeKineticEnergy(self.pin_model, self._work.data, _arr(q), _arr(v)))

    def potential_energy(self, q: np.ndarray) -> float:
        """Potential energy [J], zero at the upright configuration ``q = (0, 0)``.

        On a level rig this is ``m1 g l1 (cos theta_pend - 1)``, as in (15.8) and (2.5).
        """
        return float(pin.computePotentialEnergy(self.pin_model, self._work.data, _arr(q))) - self._zero_pe

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Total energy E = T + V [J]; zero upright at rest, ``-2 m1 g l1`` hanging at rest."""
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Conjugate momenta ``p = M(q) v`` [kg m^2/s] (Acosta (2.20))."""
        p: np.ndarray = self.mass_matrix(q) @ np.asarray(v, float)
        return p

    def arm_momentum(self, q: np.ndarray, v: np.ndarray) -> float:
        """The arm's conjugate momentum, Acosta's ``p2`` [kg m^2/s]; conserved when unforced."""
        return float(self.momentum(q, v)[0])

    # ------------------------------------------------------------- regressor
    def inertial_parameters(self) -> np.ndarray:
        """The 20 inertial parameters (arm link, then pendulum link) of the regressor.

        Each block is Pinocchio's ``(m, m c, I_origin)`` in the joint frame:
        ``m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``.
        """
        return np.concatenate(
            [
                np.array(self.pin_model.inertias[j].toDynamicParameters())
                for j in (self.arm_joint_id, self.pend_joint_id)
            ]
        )

    def regressor(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Joint-torque regressor Y (2 x 20): ``rnea(q, v, a) = Y @ inertial_parameters()``."""
        try:
            out: np.ndarray = pin.computeJointTorqueRegressor(self.pin_model, self._work.data, q, v, a)
        except TypeError:
            out = pin.computeJointTorqueRegressor(self.pin_model, self._work.data, _arr(q), _arr(v), _arr(a))
        return out

    # ------------------------------------------------------------- batched
    def aba_batch(self, X: np.ndarray, tau_arm: np.ndarray | float) -> np.ndarray:
        """Joint accelerations for many states: ``X`` is (N, 4), returns (N, 2)."""
        X = np.atleast_2d(np.asarray(X, float))
        tau = np.broadcast_to(np.asarray(tau_arm, float), (X.shape[0],))
        out = np.empty((X.shape[0], 2))
        t = np.zeros(2)
        data = self._work.data
        for i, (x, u) in enumerate(zip(X, tau)):
            t[0] = u
            out[i] = pin.aba(self.pin_model, data, x[:2], x[2:], t)
        return out

    def dynamics_batch(self, X: np.ndarray, tau_arm: np.ndarray | float) -> np.ndarray:
        """State derivatives for many states: ``X`` is (N, 4), returns (N, 4)."""
        X = np.atleast_2d(np.asarray(X, float))
        return np.hstack((X[:, 2:], self.aba_batch(X, tau_arm)))

    def energy_batch(self, X: np.ndarray) -> np.ndarray:
        """Total energy for many states, (N, 4) -> (N,)."""
        X = np.atleast_2d(np.asarray(X, float))
        return np.array([self.energy(x[:2], x[2:]) for x in X])

    def __repr__(self) -> str:
        name = self.rig.name if self.rig is not None else self.description.source
        return f"FurutaModel({name!r}, inertia_model={self.inertia_model!r})"


def load_model(
    spec: str | Path | Rig,
    *,
    pendulum_zero: PendulumZero = "auto",
    inertia_model: InertiaModel | None = None,
    gravity: tuple[float, float, float] | np.ndarray | None = None,
) -> FurutaModel:
    """A model from a preset name, a :class:`Rig`, or a URDF path.

    Args:
        spec: preset name (``"hernandez_guzman"``...), a rig, or a path to a URDF.
        pendulum_zero: for a URDF path, what its zero configuration is (default: decided from gravity).
        inertia_model: override the inertia assumption.
        gravity: for a URDF path, the gravity vector of its world [m/s^2] (default ``(0, 0, -9.81)``).

    Raises:
        RigError: an unknown preset name that is not a file either.
        URDFError: the URDF is invalid.
    """
    text = str(spec)
    if (isinstance(spec, Rig) or text in PRESETS) and (gravity is not None or pendulum_zero != "auto"):
        raise URDFError(
            "gravity and pendulum_zero apply to a URDF file; a rig's gravity is its field 'g' and its zero is upright"
        )
    if isinstance(spec, Rig):
        rig = spec if inertia_model is None else spec.replace(inertia_model=inertia_model)
        return FurutaModel.from_rig(rig)
    if text in PRESETS:
        rig = PRESETS[text]
        if inertia_model is not None:
            rig = rig.replace(inertia_model=inertia_model)
        return FurutaModel.from_rig(rig)
    if text.endswith(".urdf") or Path(text).exists():
        return FurutaModel.from_urdf(
            text, pendulum_zero=pendulum_zero, inertia_model=inertia_model or "physical", gravity=gravity
        )
    from furuta_pin.description.rig import get_rig

    get_rig(text)  # raises RigError listing the valid names
    raise AssertionError("unreachable")


def preset_model(name: str) -> FurutaModel:
    """The model of a preset, loaded from its checked-in URDF file."""
    rig = PRESETS[name]
    desc = load_description(preset_urdf_path(name), pendulum_zero="upright", gravity=(0.0, 0.0, -rig.g))
    return FurutaModel(desc, inertia_model=rig.inertia_model, rig=rig)
