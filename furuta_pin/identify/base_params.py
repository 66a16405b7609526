"""Identifiable inertial base parameters from Pinocchio's joint-torque regressor.

The joint torques are linear in the 20 standard inertial parameters ``pi``
(:meth:`furuta_pin.model.dynamics.FurutaModel.regressor`, Pinocchio's
``computeJointTorqueRegressor``), but only some combinations of them act. A QR
decomposition with column pivoting of the regressor stacked over random
configurations picks ``nb`` independent columns; the base parameters are

    beta = pi_b + K pi_d,     Y pi = Y[:, b] beta,

(``nb = 8`` for a Furuta rig on a level base: the arm's axial inertia with the
pendulum's share, the pendulum's pivot inertia, ``Izz - Iyy``, three products of
inertia and the two first moments of the pendulum about its axis).

Two further combinations cannot be separated from one log, whatever the
excitation (step 4 of the identification method, docs/identification.md):

* a torque gain against a common scale of all inertias (the dynamics are
  homogeneous in ``(gain, beta)``); the scale is anchored by the pendulum's
  gravity moment ``m1 g l1`` (:attr:`BaseParameters.gravity_row`);
* an encoder zero error of the pendulum against a centre of mass off the rod's
  axis: both rotate the pendulum's inertia about its joint axis
  (:attr:`BaseParameters.offset_direction`); the URDF's lateral centre of mass is
  kept (:attr:`BaseParameters.lateral_row`).

:func:`coefficients` maps ``beta`` to the trigonometric coefficients of
``M(theta_pend)`` and of the pendulum's gravity torque, the form of (15.9):
``M11 = a0 + a3 cos 2p + ...``, ``M12 = m1 l1 L0 cos p + ...``, ``M22 = J1 + m1 l1^2``,
``g_pend = -m1 g l1 sin p + ...``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from furuta_pin.identify.momentum import N_STANDARD, MomentumRegressor
from furuta_pin.model.dynamics import FurutaModel

__all__ = [
    "STANDARD_NAMES",
    "BaseParameters",
    "base_parameters",
    "coefficients",
    "represent",
    "standard_from_base",
]

logger = logging.getLogger(__name__)

_FIELDS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
STANDARD_NAMES: tuple[str, ...] = tuple(f"{link}.{f}" for link in ("arm", "pend") for f in _FIELDS)
_BASIS = ("1", "cos p", "sin p", "cos 2p", "sin 2p")


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a model.

    Attributes:
        index: the independent standard parameters (QR pivots), shape (nb,).
        names: their standard names (``"pend.Ixx"``...).
        combos: each base parameter as a combination of standard ones (text).
        G: ``beta = G pi``, shape (nb, 20).
        nominal: ``beta`` of the model, shape (nb,).
        gravity_row: ``row @ beta`` is the pendulum's gravity torque at ``theta_pend = pi/2`` [N m].
        lateral_row: ``row @ beta`` is the pendulum's gravity torque upright (lateral COM) [N m].
        offset_direction: ``d beta / d delta`` for a pendulum encoder offset ``delta``, shape (nb,).
    """

    index: np.ndarray
    names: tuple[str, ...]
    combos: tuple[str, ...]
    G: np.ndarray
    nominal: np.ndarray
    gravity_row: np.ndarray
    lateral_row: np.ndarray
    offset_direction: np.ndarray

    @property
    def nb(self) -> int:
        """Number of base parameters."""
        return int(self.index.size)

    def scale(self, beta: np.ndarray) -> float:
        """The inertia scale of ``beta`` relative to the URDF: ratio of gravity moments [-]."""
        return float(self.gravity_row @ beta) / float(self.gravity_row @ self.nominal)


def _stacked(model: FurutaModel, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.normal(size=2) * 3.0
        a = rng.normal(size=2) * 20.0
        rows.append(model.regressor(q, v, a))
    return np.vstack(rows)


def _pendulum_axis(model: FurutaModel) -> np.ndarray:
    pm = model.pin_model
    data = pm.createData()
    q0 = pin.neutral(pm)
    pin.computeJointJacobians(pm, data, q0)
    J = pin.getJointJacobian(pm, data, model.pend_joint_id, pin.ReferenceFrame.LOCAL)
    axis = np.asarray(J[3:, 1], dtype=float)
    out: np.ndarray = axis / np.linalg.norm(axis)
    return out


def _rotated_pendulum(model: FurutaModel, angle: float) -> np.ndarray:
    """Standard parameters with the pendulum's inertia rotated about its joint axis by ``angle``."""
    pi: np.ndarray = model.inertial_parameters().copy()
    axis = _pendulum_axis(model)
    inertia = model.pin_model.inertias[model.pend_joint_id]
    M = pin.SE3(pin.exp3(axis * angle), np.zeros(3))
    pi[10:] = np.asarray(inertia.se3Action(M).toDynamicParameters())
    return pi


def base_parameters(
    model: FurutaModel, regressor: MomentumRegressor, n: int = 120, seed: int = 0
) -> BaseParameters:
    """QR with column pivoting of the stacked regressor (rank tolerance 1e-9 of the largest pivot).

    Args:
        model: the nominal model.
        regressor: its momentum regressors (for the gravity rows).
        n: random configurations stacked.
        seed: their seed.
    """
    W = _stacked(model, n, seed)
    _, R, P = scipy.linalg.qr(W, mode="economic", pivoting=True)
    diag = np.abs(np.diag(R))
    nb = int(np.sum(diag > 1e-9 * diag[0]))
    b, d = P[:nb], P[nb:]
    K = np.linalg.solve(R[:nb, :nb], R[:nb, nb:])
    K[np.abs(K) < 1e-12] = 0.0
    G = np.zeros((nb, N_STANDARD))
    G[np.arange(nb), b] = 1.0
    G[:, d] = K
    order = np.argsort(b)  # a stable, readable order: by standard index
    b, G, K = b[order], G[order], K[order]
    names = tuple(STANDARD_NAMES[i] for i in b)
    combos = []
    for i in range(nb):
        terms = [names[i]] + [
            f"{K[i, j]:+.4g} {STANDARD_NAMES[d[j]]}" for j in range(d.size) if K[i, j] != 0.0
        ]
        combos.append(" ".join(terms))
    pi_nom = model.inertial_parameters()
    nominal = G @ pi_nom
    grav_h = regressor.gravity(np.array([[0.0, 0.5 * np.pi]]))[0, 1]
    grav_u = regressor.gravity(np.array([[0.0, 0.0]]))[0, 1]
    eps = 1e-4
    offset_dir = G @ (_rotated_pendulum(model, -eps) - _rotated_pendulum(model, eps)) / (2 * eps)
    out = BaseParameters(
        index=b,
        names=names,
        combos=tuple(combos),
        G=G,
        nominal=nominal,
        gravity_row=grav_h[b],
        lateral_row=grav_u[b],
        offset_direction=offset_dir,
    )
    logger.info("%d base parameters: %s", nb, "; ".join(combos))
    return out


def coefficients(bp: BaseParameters, regressor: MomentumRegressor, beta: np.ndarray) -> dict[str, float]:
    """The trigonometric coefficients of ``M(p)`` and of the pendulum's gravity torque for ``beta``.

    Keys like ``"M11[cos 2p]"`` (kg m^2) and ``"g_pend[sin p]"`` (N m); coefficients that
    vanish for every parameter value are omitted.
    """
    out: dict[str, float] = {}
    mass_c = regressor._mass_c[..., bp.index]  # (5, 2, 2, nb)
    grav_c = regressor._grav_c[..., bp.index]  # (5, 2, nb)
    tol = 1e-9 * max(float(np.max(np.abs(mass_c))), 1e-300)
    for (i, j), label in (((0, 0), "M11"), ((0, 1), "M12"), ((1, 1), "M22")):
        for k, basis in enumerate(_BASIS):
            row = mass_c[k, i, j]
            if np.max(np.abs(row)) > tol:
                out[f"{label}[{basis}]"] = float(row @ beta)
    gtol = 1e-9 * max(float(np.max(np.abs(grav_c))), 1e-300)
    for k, basis in enumerate(_BASIS):
        row = grav_c[k, 1]
        if np.max(np.abs(row)) > gtol:
            out[f"g_pend[{basis}]"] = float(row @ beta)
    return out


def standard_from_base(bp: BaseParameters, beta: np.ndarray, pi_nominal: np.ndarray) -> np.ndarray:
    """Standard parameters with base parameters ``beta`` closest to ``pi_nominal`` (minimum-norm change).

    Any such ``pi`` gives the same joint torques; this one is used to build a
    Pinocchio model of the fitted rig for simulation.
    """
    delta = np.linalg.lstsq(bp.G, np.asarray(beta) - bp.G @ pi_nominal, rcond=None)[0]
    out: np.ndarray = pi_nominal + delta
    return out


def represent(
    bp: BaseParameters, model: FurutaModel, other: FurutaModel, n: int = 200, seed: int = 1
) -> tuple[np.ndarray, float]:
    """The base parameters of ``model``'s structure that give ``other``'s joint torques, and the misfit.

    Least squares of ``Y_model[:, b] beta = Y_other pi_other`` over ``n`` random states. The
    misfit (relative residual) is zero to rounding when ``other`` differs from ``model`` by link
    inertias only, or by a pendulum moved along its own joint axis (an arm-length change: the
    pendulum's first moment along that axis absorbs it); it is how a synthetic log's *true*
    parameters are put through the fitted equation (``bench/floor.py``).

    Returns:
        ``(beta, misfit)``: the base parameters (nb,) and ``|Y beta - y| / |y|`` [-].
    """
    rng = np.random.default_rng(seed)
    pi_other = other.inertial_parameters()
    rows, rhs = [], []
    for _ in range(n):
        q, v, a = rng.uniform(-np.pi, np.pi, 2), 3.0 * rng.normal(size=2), 20.0 * rng.normal(size=2)
        rows.append(model.regressor(q, v, a)[:, bp.index])
        rhs.append(other.regressor(q, v, a) @ pi_other)
    A, y = np.vstack(rows), np.concatenate(rhs)
    beta: np.ndarray = np.linalg.lstsq(A, y, rcond=None)[0]
    return beta, float(np.linalg.norm(A @ beta - y) / np.linalg.norm(y))
