"""Joint friction laws: LuGre, Coulomb + viscous, Stribeck, dead zone (parameter records and maps).

Models (Acosta section 2.3 and Hernández-Guzmán sections 8.3 and 15.6):

* :class:`LuGreParams`, the dynamic LuGre model (2.28)-(2.30) on the arm joint,

      dz/dt = v - sigma0 |v| z / g(v),                                   (2.28)
      g(v)  = tau_c + (tau_s - tau_c) exp(-(v / v_s)^2),                 (2.29)
      tau_r = sigma0 z + sigma1 dz/dt + sigma2 v,                        (2.30)

  with per-direction parameters (Acosta Table 2 has a (+) and a (-) column);
* :class:`CoulombViscous` ``tau_c sgn(v) + sigma2 v`` and :class:`StribeckStatic`
  ``g(v) sgn(v) + sigma2 v`` (the static map (2.33) plus viscous friction), both
  with true sticking at ``v = 0`` (a set-valued friction up to the breakaway torque);
* :class:`DeadZone`, the static input nonlinearity the textbook uses for static
  friction in its describing-function analysis (section 15.6, Fig. 8.7);
* the pendulum bearing's viscous torque (2.27), ``tau_d = c_p dtheta_pend`` with
  ``c_p = 2.26e-5`` N m s/rad (:data:`ACOSTA_CP`).

The plant components that compose these laws into the simulator are in
:mod:`furuta_pin.plant.friction`.

Numerics. The bristle state is stiff (``sigma0`` up to ``1e5`` N m/rad gives bristle
frequencies of kHz). For a velocity ``v`` held over a substep ``h``, (2.28) is linear
in ``z``, ``dz/dt = v - a z`` with ``a = sigma0 |v| / g(v)``, and has the exact
solution ``z(h) = z e^{-a h} + v h phi(a h)``, ``phi(x) = (1 - e^{-x}) / x``: an
exponential update, stable for any ``sigma0`` (:meth:`LuGreParams.z_step`).
The arm-friction components (:mod:`furuta_pin.plant.friction`) also treat the *velocity* implicitly: the friction
torque held over a substep is the solution of the backward-Euler equations of the arm
(velocity, bristle) pair, with the effective arm inertia ``1 / (M^-1)_00`` of the
Furuta model and the non-friction acceleration of the previous substep. The stick
regime (a stiff spring ``sigma0`` on the arm) is therefore unconditionally stable,
and the static maps stick exactly instead of chattering.

One implementation per law. Each scalar law is written once here as a compiled function
(:func:`furuta_pin.jit.njit`): :func:`stribeck_level` (2.29), :func:`lugre_z_dot` (2.28),
:func:`lugre_torque` (2.30), :func:`lugre_z_step` (the exact update of (2.28)),
:func:`lugre_implicit_step` and :func:`set_valued_step` (the backward-Euler substeps).
The parameter records' methods, the plant's kernels (:mod:`furuta_pin.plant.friction`,
run by the compiled simulator) and the identification's regression columns all call
them; the array forms are element-wise loops over the same scalar functions.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from furuta_pin.jit import njit
from furuta_pin.validate import require_number

__all__ = [
    "ACOSTA_CP",
    "ACOSTA_K",
    "CoulombViscous",
    "DeadZone",
    "LuGreParams",
    "StribeckStatic",
    "acosta_table2_inertia",
    "acosta_table2_lugre",
    "lugre_implicit_step",
    "lugre_torque",
    "lugre_z_dot",
    "lugre_z_step",
    "phi",
    "set_valued_level",
    "set_valued_step",
    "side",
    "sliding_sign",
    "static_map_step",
    "stribeck_g",
    "stribeck_level",
    "stribeck_torque",
]

logger = logging.getLogger(__name__)

ACOSTA_K = 7.4  # [N m/V] Acosta Table 1, "constant torque" of the amplifier + motor
ACOSTA_CP = 2.26e-5  # [N m s/rad] Acosta (2.27), pendulum bearing damping c_p

Pair = tuple[float, float]


def _number(owner: str, name: str, value: object) -> float:
    return require_number(f"{owner} field '{name}'", value, bound="any", error=ValueError)


def _pair(owner: str, name: str, value: object, *, strict: bool) -> Pair:
    """A per-direction parameter ``(positive, negative)``; a single number means both."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValueError(
                f"{owner} field '{name}' must be a number or a (positive, negative) pair, got {value!r}"
            )
        items = (_number(owner, name, value[0]), _number(owner, name, value[1]))
    else:
        x = _number(owner, name, value)
        items = (x, x)
    for side, x in zip(("(+)", "(-)"), items):
        if x < 0.0 or (strict and x == 0.0):
            bound = "> 0" if strict else ">= 0"
            raise ValueError(f"{owner} field '{name}' {side} must be {bound}, got {x!r}")
    return items


def _select(pair: Pair, v: np.ndarray | float) -> np.ndarray | float:
    """The (+) value for ``v >= 0`` and the (-) value for ``v < 0``."""
    if isinstance(v, float):
        return pair[0] if v >= 0.0 else pair[1]
    return np.where(np.asarray(v) >= 0.0, pair[0], pair[1])


def sliding_sign(v: np.ndarray | float, eps: float = 0.0) -> np.ndarray | float:
    """The sign of the sliding branch of Coulomb friction, optionally regularised.

    ``eps = 0`` is the exact ``sgn(v)`` of the plant's set-valued law (:class:`CoulombViscous`
    while sliding; at ``v = 0`` the plant sticks instead). ``eps > 0`` is ``tanh(v / eps)``,
    the regularisation the identification's regression column uses (a function of a
    measured velocity whose sign is uncertain within about ``eps`` near a reversal);
    ``tanh(v / eps) -> sgn(v)`` as ``eps -> 0`` and differs from it by less than
    ``2 exp(-2 |v| / eps)``.

    Args:
        v: velocity [rad/s].
        eps: regularisation velocity [rad/s], ``>= 0``.
    """
    if eps < 0.0:
        raise ValueError(f"sliding_sign: eps must be >= 0 rad/s, got {eps!r}")
    if eps == 0.0:
        return np.sign(v)
    return np.tanh(np.asarray(v) / eps) if not isinstance(v, float) else math.tanh(v / eps)


# ------------------------------------------------------------------ the scalar laws (compiled)
@njit
def side(pos: float, neg: float, v: float) -> float:
    """The (+) value of a per-direction pair for ``v >= 0``, the (-) value for ``v < 0``."""
    out: float = pos if v >= 0.0 else neg
    return out


@njit
def stribeck_level(tau_c: float, tau_s: float, v_s: float, v: float) -> float:
    """The Stribeck curve (2.29), ``g(v) = tau_c + (tau_s - tau_c) exp(-(v / v_s)^2)`` [N m].

    ``tau_s = tau_c`` gives ``tau_c`` exactly (the Coulomb level) for any ``v_s > 0``.
    """
    return tau_c + (tau_s - tau_c) * math.exp(-((v / v_s) ** 2))


@njit
def phi(x: float) -> float:
    """``(1 - exp(-x)) / x`` for ``x >= 0``, 1 at 0, without cancellation."""
    if x < 1e-8:
        return 1.0 - 0.5 * x
    return -math.expm1(-x) / x


@njit
def lugre_z_dot(sigma0: float, g: float, z: float, v: float) -> float:
    """The bristle rate (2.28), ``dz/dt = v - sigma0 |v| z / g(v)`` [rad/s], with ``g = g(v)``."""
    return v - sigma0 * abs(v) * z / g


@njit
def lugre_torque(sigma0: float, sigma1: float, sigma2: float, g: float, z: float, v: float) -> float:
    """The LuGre friction torque (2.30), ``sigma0 z + sigma1 dz/dt + sigma2 v`` [N m], with ``g = g(v)``."""
    return sigma0 * z + sigma1 * lugre_z_dot(sigma0, g, z, v) + sigma2 * v


@njit
def lugre_z_step(sigma0: float, g: float, z: float, v: float, h: float) -> float:
    """Exact solution of (2.28) after ``h`` seconds at the constant velocity ``v`` [rad], ``g = g(v)``.

    ``z(h) = z e^{-a h} + v h phi(a h)``, ``a = sigma0 |v| / g(v)``: stable for any ``sigma0``.
    """
    x = sigma0 * abs(v) / g * h
    return z * math.exp(-x) + v * h * phi(x)


@njit
def lugre_implicit_step(
    sigma0: float,
    sigma1: float,
    sigma2: float,
    g: float,
    z0: float,
    v0: float,
    v_free: float,
    w: float,
    h: float,
) -> tuple[float, float, float]:
    """LuGre's linearly implicit backward-Euler substep of a joint: ``(F, v1, dF/dv1)``.

    Solves ``v1 = v_free - h w F``, ``F = sigma0 z1 + sigma1 (z1 - z0) / h + sigma2 v1`` with
    ``z1 = E z0 + P v1`` the exact update of (2.28) (``E = e^{-a h}``, ``P = h phi(a h)``,
    ``a = sigma0 |v0| / g`` frozen at the current velocity, ``g = g(v0)``): ``F = c0 + c1 v1``
    is linear in ``v1``, so closed form; ``c1 = dF/dv1``. ``sigma2`` is the column of ``v_free``.
    """
    x = sigma0 * abs(v0) / g * h
    E = math.exp(-x)
    P = h * phi(x)
    c0 = sigma0 * E * z0 + sigma1 / h * (E - 1.0) * z0
    c1 = sigma0 * P + sigma1 * P / h + sigma2
    v1 = (v_free - h * w * c0) / (1.0 + h * w * c1)
    return c0 + c1 * v1, v1, c1


@njit
def stribeck_g(tau_c: Pair, tau_s: Pair, v_s: Pair, v: float) -> float:
    """:func:`stribeck_level` (2.29) with the ``(positive, negative)`` columns of the direction of ``v`` [N m]."""
    return stribeck_level(
        side(tau_c[0], tau_c[1], v), side(tau_s[0], tau_s[1], v), side(v_s[0], v_s[1], v), v
    )


@njit
def set_valued_level(tau_c: Pair, tau_s: Pair, v_s: Pair, v0: float, v_free: float) -> float:
    """The friction level a set-valued static map opposes over a substep [N m].

    While the joint slides on (``v0 v_free > 0``) it is the curve (2.29) at the current speed
    ``v0``; when the joint is stopped or reverses it is the curve at ``v = 0``, ``g(0) = tau_s``,
    of the column of the direction it is pushed (``v_free``): the breakaway level of that
    direction (:meth:`CoulombViscous.breakaway`, :meth:`StribeckStatic.breakaway`). Until
    2026-12-17 it was the (+) column for a push either way; an asymmetric law then held the
    joint against ``[-tau_s(+), tau_s(+)]`` instead of ``[-tau_s(-), tau_s(+)]``, and was no
    longer the symmetric law plus a constant torque (docs/identification.md, "The interval of
    each reversal"). Arguments are the ``(positive, negative)`` columns; ``tau_s = tau_c`` is
    Coulomb's.
    """
    if v0 * v_free > 0.0:
        return stribeck_g(tau_c, tau_s, v_s, v0)
    return side(tau_s[0], tau_s[1], v_free)


@njit
def set_valued_step(level: float, sigma2: float, v_free: float, w: float, h: float) -> tuple[float, float]:
    """A set-valued static friction map's backward-Euler substep of a joint: ``(F, v1)``.

    The joint slides on with ``v1 = v_free - h w (level sgn(v1) + sigma2 v1)`` (viscous part
    implicit) if that leaves a speed in the direction of ``v_free``; otherwise it sticks,
    ``v1 = 0``, with the static friction ``F = v_free / (h w)``, whose magnitude is then at most
    ``level``. The decision is on the sign of the sliding speed alone (``speed <= 0``: stick),
    so ``|v_free| = h w level`` exactly sticks. ``sigma2`` is the column of ``v_free``.
    """
    stop = v_free / (h * w)
    if v_free == 0.0:
        return stop, 0.0
    sgn = 1.0 if v_free > 0.0 else -1.0
    speed = (abs(v_free) - h * w * level) / (1.0 + h * w * sigma2)
    if speed <= 0.0:
        return stop, 0.0  # |stop| <= level: the joint sticks
    v1 = sgn * speed
    return sgn * level + sigma2 * v1, v1


@njit
def stribeck_torque(tau_c: float, tau_s: float, v_s: float, sigma2: float, v: float) -> float:
    """The sliding friction of the static map (2.33) plus viscous friction, ``g(v) sgn(v) + sigma2 v`` [N m].

    0 at ``v = 0`` (there the set-valued map sticks, :func:`set_valued_step`); with
    ``tau_s = tau_c`` it is Coulomb + viscous, ``tau_c sgn(v) + sigma2 v``. It is also LuGre's
    steady-state torque, (2.30) at the steady deflection (2.32).
    """
    sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
    return stribeck_level(tau_c, tau_s, v_s, v) * sgn + sigma2 * v


@njit
def static_map_step(
    sigma2: Pair, tau_c: Pair, tau_s: Pair, v_s: Pair, v0: float, v_free: float, w: float, h: float
) -> tuple[float, float]:
    """:func:`set_valued_step` ``(F, v1)`` of a static map given by its ``(positive, negative)`` columns.

    The level is :func:`set_valued_level` (the curve at ``v0`` while sliding on, ``g(0)`` when
    stopped or reversing), the viscous column that of ``v_free``.
    """
    level = set_valued_level(tau_c, tau_s, v_s, v0, v_free)
    return set_valued_step(level, side(sigma2[0], sigma2[1], v_free), v_free, w, h)


@njit
def _lugre_z_step(sigma0: float, tc: Pair, ts: Pair, vs: Pair, z: float, v: float, h: float) -> float:
    return lugre_z_step(sigma0, stribeck_g(tc, ts, vs, v), z, v, h)


@njit
def _lugre_implicit(
    s0: float,
    s1: float,
    s2: Pair,
    tc: Pair,
    ts: Pair,
    vs: Pair,
    z0: float,
    v0: float,
    v_free: float,
    w: float,
    h: float,
) -> tuple[float, float, float]:
    g = stribeck_g(tc, ts, vs, v0)
    return lugre_implicit_step(s0, s1, side(s2[0], s2[1], v_free), g, z0, v0, v_free, w, h)


# ------------------------------------------------------------------ array forms (loops over the scalar laws)
@njit
def _levels(tc: Pair, ts: Pair, vs: Pair, v: np.ndarray) -> np.ndarray:
    out = np.empty(v.size)
    for k in range(v.size):
        vk = v[k]
        out[k] = stribeck_g(tc, ts, vs, vk)
    return out


@njit
def _z_dots(sigma0: float, tc: Pair, ts: Pair, vs: Pair, z: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.empty(v.size)
    for k in range(v.size):
        vk = v[k]
        g = stribeck_g(tc, ts, vs, vk)
        out[k] = lugre_z_dot(sigma0, g, z[k], vk)
    return out


@njit
def _torques(
    s0: float, s1: float, s2: Pair, tc: Pair, ts: Pair, vs: Pair, z: np.ndarray, v: np.ndarray
) -> np.ndarray:
    out = np.empty(v.size)
    for k in range(v.size):
        vk = v[k]
        g = stribeck_g(tc, ts, vs, vk)
        out[k] = lugre_torque(s0, s1, side(s2[0], s2[1], vk), g, z[k], vk)
    return out


@njit
def _z_series(sigma0: float, tc: Pair, ts: Pair, vs: Pair, v: np.ndarray, h: float, z0: float) -> np.ndarray:
    z = np.empty(v.size + 1)
    zk = z0
    z[0] = zk
    for k in range(v.size):
        vk = v[k]
        g = stribeck_g(tc, ts, vs, vk)
        zk = lugre_z_step(sigma0, g, zk, vk, h)
        z[k + 1] = zk
    return z


@njit
def _static_torque(s2: Pair, tc: Pair, ts: Pair, vs: Pair, v: float) -> float:
    tck, tsk, vsk = side(tc[0], tc[1], v), side(ts[0], ts[1], v), side(vs[0], vs[1], v)
    return stribeck_torque(tck, tsk, vsk, side(s2[0], s2[1], v), v)


@njit
def _static_torques(s2: Pair, tc: Pair, ts: Pair, vs: Pair, v: np.ndarray) -> np.ndarray:
    out = np.empty(v.size)
    for k in range(v.size):
        out[k] = _static_torque(s2, tc, ts, vs, v[k])
    return out


def _flat(*arrays: np.ndarray | float) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """The broadcast shape of the arguments and each one broadcast and flattened (float64, contiguous)."""
    parts = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    return parts[0].shape, [np.ascontiguousarray(p).reshape(-1) for p in parts]


def _p(field: Pair | float) -> Pair:
    """A per-direction field as the ``(positive, negative)`` float pair it is after ``__post_init__``."""
    return cast(Pair, field)


def _col(field: Pair | float, v: float) -> float:
    """:func:`side` of a per-direction field for the direction of ``v``."""
    pair = _p(field)
    return side(pair[0], pair[1], v)


def _shaped(shape: tuple[int, ...], flat: np.ndarray) -> np.ndarray:
    """``flat`` in ``shape``; a 0-d result as a numpy scalar (as numpy's own operators return it)."""
    out: np.ndarray = flat.reshape(shape)[()]
    return out


@dataclass(frozen=True)
class LuGreParams:
    """LuGre friction (Acosta (2.28)-(2.30)) with per-direction parameters.

    Per-direction fields take one number (symmetric) or a ``(positive, negative)`` pair,
    the two columns of Acosta Table 2; the negative side is given as a magnitude.

    Attributes:
        sigma0: bristle stiffness.
        sigma1: bristle (microscopic) damping.
        sigma2: viscous friction, (+, -).
        tau_c: Coulomb friction torque, (+, -).
        tau_s: static (breakaway) friction torque, (+, -); ``tau_s >= tau_c``.
        v_s: Stribeck velocity, (+, -).

    Raises:
        ValueError: a parameter is negative, zero where it must be positive,
            non-finite, or ``tau_s < tau_c`` (the Stribeck curve (2.29) would rise).
    """

    sigma0: float  # [N m/rad]
    sigma1: float  # [N m s/rad]
    sigma2: Pair | float  # [N m s/rad]
    tau_c: Pair | float  # [N m]
    tau_s: Pair | float  # [N m]
    v_s: Pair | float  # [rad/s]

    def __post_init__(self) -> None:
        owner = "LuGreParams"
        sigma0 = _number(owner, "sigma0", self.sigma0)
        if sigma0 <= 0.0:
            raise ValueError(f"{owner} field 'sigma0' must be > 0 N m/rad, got {sigma0!r}")
        sigma1 = _number(owner, "sigma1", self.sigma1)
        if sigma1 < 0.0:
            raise ValueError(f"{owner} field 'sigma1' must be >= 0 N m s/rad, got {sigma1!r}")
        object.__setattr__(self, "sigma0", sigma0)
        object.__setattr__(self, "sigma1", sigma1)
        object.__setattr__(self, "sigma2", _pair(owner, "sigma2", self.sigma2, strict=False))
        object.__setattr__(self, "tau_c", _pair(owner, "tau_c", self.tau_c, strict=True))
        object.__setattr__(self, "tau_s", _pair(owner, "tau_s", self.tau_s, strict=True))
        object.__setattr__(self, "v_s", _pair(owner, "v_s", self.v_s, strict=True))
        _check_stribeck(owner, self.tau_c, self.tau_s)  # type: ignore[arg-type]  # a Pair after __post_init__

    def g(self, v: np.ndarray | float) -> np.ndarray | float:
        """The Stribeck curve (2.29) for the direction of ``v`` [N m]."""
        if isinstance(v, float):
            return self._g(v)
        shape, (vf,) = _flat(v)
        return _shaped(shape, _levels(_p(self.tau_c), _p(self.tau_s), _p(self.v_s), vf))

    def _g(self, v: float) -> float:
        """:func:`stribeck_level` (2.29) with the column of the direction of ``v`` [N m]."""
        return stribeck_g(_p(self.tau_c), _p(self.tau_s), _p(self.v_s), v)

    def z_dot(self, z: np.ndarray | float, v: np.ndarray | float) -> np.ndarray | float:
        """The bristle rate (2.28) [rad/s] (:func:`lugre_z_dot`)."""
        if isinstance(z, float) and isinstance(v, float):
            return lugre_z_dot(self.sigma0, self._g(v), z, v)
        shape, (zf, vf) = _flat(z, v)
        return _shaped(shape, _z_dots(self.sigma0, _p(self.tau_c), _p(self.tau_s), _p(self.v_s), zf, vf))

    def torque(self, z: np.ndarray | float, v: np.ndarray | float) -> np.ndarray | float:
        """The friction torque (2.30) opposing the motion [N m] (:func:`lugre_torque`)."""
        if isinstance(z, float) and isinstance(v, float):
            return lugre_torque(self.sigma0, self.sigma1, _col(self.sigma2, v), self._g(v), z, v)
        shape, (zf, vf) = _flat(z, v)
        s2, tc, ts, vs = _p(self.sigma2), _p(self.tau_c), _p(self.tau_s), _p(self.v_s)
        return _shaped(shape, _torques(self.sigma0, self.sigma1, s2, tc, ts, vs, zf, vf))

    def steady_state_torque(self, v: np.ndarray | float) -> np.ndarray | float:
        """The friction torque at constant velocity, ``g(v) sgn(v) + sigma2 v`` ((2.33) + viscous) [N m]."""
        return _stribeck_torque(self.sigma2, self.tau_c, self.tau_s, self.v_s, v)

    def z_steady(self, v: np.ndarray | float) -> np.ndarray | float:
        """The bristle deflection at constant velocity, ``g(v) sgn(v) / sigma0`` (2.32) [rad]."""
        return self.g(v) * np.sign(v) / self.sigma0

    def z_step(self, z: float, v: float, h: float) -> float:
        """Exact solution of (2.28) after ``h`` seconds at the constant velocity ``v`` [rad].

        ``z(h) = z e^{-a h} + v h phi(a h)``, ``a = sigma0 |v| / g(v)`` (:func:`lugre_z_step`):
        stable for any ``sigma0``.
        """
        tc, ts, vs = _p(self.tau_c), _p(self.tau_s), _p(self.v_s)
        return _lugre_z_step(self.sigma0, tc, ts, vs, float(z), float(v), float(h))

    def z_series(self, v: np.ndarray, h: float, z0: float = 0.0) -> np.ndarray:
        """The bristle state after each of a series of substeps of held velocities ``v`` [rad].

        :func:`lugre_z_step` applied in turn (the same compiled law as :meth:`z_step`); returns ``z`` at the ``len(v) + 1`` substep ends, ``z0`` first.
        """
        vf = np.ascontiguousarray(v, dtype=float).reshape(-1)
        tc, ts, vs = _p(self.tau_c), _p(self.tau_s), _p(self.v_s)
        z: np.ndarray = _z_series(self.sigma0, tc, ts, vs, vf, float(h), float(z0))
        return z

    def mirrored(self) -> LuGreParams:
        """The same friction with the (+) and (-) columns swapped (motion seen in reverse)."""
        return LuGreParams(
            self.sigma0,
            self.sigma1,
            self.sigma2[::-1],  # type: ignore[index]  # a Pair after __post_init__
            self.tau_c[::-1],  # type: ignore[index]  # a Pair after __post_init__
            self.tau_s[::-1],  # type: ignore[index]  # a Pair after __post_init__
            self.v_s[::-1],  # type: ignore[index]  # a Pair after __post_init__
        )

    def implicit_step(self, z0: float, v0: float, v_free: float, w: float, h: float) -> Pair:
        """Friction torque and end velocity of a backward-Euler substep of the arm.

        Solves ``v1 = v_free - h w F``, ``F = sigma0 z1 + sigma1 (z1 - z0) / h + sigma2 v1``
        with ``z1 = E z0 + P v1`` the exact update of (2.28) (``E = e^{-a h}``,
        ``P = h phi(a h)``) and the rate ``a = sigma0 |v0| / g(v0)`` frozen at the current
        velocity (linearly implicit Euler, :func:`lugre_implicit_step`): linear in ``v1``, so closed form. In the stick
        regime ``a -> 0`` and the step is backward Euler on the bristle spring, stable for
        any ``sigma0``; in sliding ``a h >> 1`` and ``z1`` is the steady deflection (2.32).

        Args:
            z0: bristle state at the start [rad].
            v0: arm velocity at the start [rad/s].
            v_free: arm velocity at the end of the substep without friction [rad/s].
            w: inverse effective arm inertia ``(M^-1)_00`` [1/(kg m^2)].
            h: substep [s].

        Returns:
            ``(F, v1)``: the friction torque to hold over the substep [N m] and the end velocity.
        """
        s2, tc, ts, vs = _p(self.sigma2), _p(self.tau_c), _p(self.tau_s), _p(self.v_s)
        args = (float(z0), float(v0), float(v_free), float(w), float(h))
        F, v1, _ = _lugre_implicit(self.sigma0, self.sigma1, s2, tc, ts, vs, *args)
        return F, v1


def _stribeck_torque(
    s2: Pair | float, tc: Pair | float, ts: Pair | float, vs: Pair | float, v: np.ndarray | float
) -> np.ndarray | float:
    """:func:`stribeck_torque` with the columns of the direction of ``v``, for a number or an array."""
    if isinstance(v, float):
        return _static_torque(_p(s2), _p(tc), _p(ts), _p(vs), v)
    shape, (vf,) = _flat(v)
    return _shaped(shape, _static_torques(_p(s2), _p(tc), _p(ts), _p(vs), vf))


def _check_stribeck(owner: str, tau_c: Pair, tau_s: Pair) -> None:
    for side, tc, ts in zip(("(+)", "(-)"), tau_c, tau_s):
        if ts < tc:
            raise ValueError(
                f"{owner}: static friction tau_s {side} = {ts:g} N m is below the Coulomb level "
                f"tau_c {side} = {tc:g} N m; the Stribeck curve (2.29) needs tau_s >= tau_c"
            )


@dataclass(frozen=True)
class CoulombViscous:
    """Static Coulomb + viscous friction ``tau_c sgn(v) + sigma2 v``, sticking up to ``tau_c``.

    Attributes:
        tau_c: Coulomb torque, (+, -) [N m].
        sigma2: viscous coefficient, (+, -) [N m s/rad].
    """

    tau_c: Pair | float  # [N m]
    sigma2: Pair | float = 0.0  # [N m s/rad]

    def __post_init__(self) -> None:
        object.__setattr__(self, "tau_c", _pair("CoulombViscous", "tau_c", self.tau_c, strict=False))
        object.__setattr__(self, "sigma2", _pair("CoulombViscous", "sigma2", self.sigma2, strict=False))

    @property
    def columns(self) -> tuple[Pair, Pair, Pair]:
        """``(tau_c, tau_s, v_s)`` of the equivalent static Stribeck map: ``tau_s = tau_c``, ``v_s = 1``.

        Its level ``tau_c + 0 exp(...)`` (:func:`stribeck_level`) is ``tau_c`` exactly.
        """
        return self.tau_c, self.tau_c, (1.0, 1.0)  # type: ignore[return-value]  # a Pair after __post_init__

    def level(self, v: float) -> float:
        """Sliding friction magnitude at speed ``v`` without the viscous part [N m]."""
        return float(_select(self.tau_c, v))  # type: ignore[arg-type]  # a Pair after __post_init__

    def breakaway(self, direction: float) -> float:
        """Largest static friction when pushed in ``direction`` [N m]."""
        return float(_select(self.tau_c, direction))  # type: ignore[arg-type]  # a Pair after __post_init__

    def torque(self, v: np.ndarray | float, eps: float = 0.0) -> np.ndarray | float:
        """The friction torque while sliding, ``tau_c sgn(v) + sigma2 v`` (0 at ``v = 0``) [N m].

        ``eps > 0`` regularises the sign (:func:`sliding_sign`); the plant uses ``eps = 0``.
        """
        if eps == 0.0:  # the plant's law: the static map with tau_s = tau_c
            return _stribeck_torque(self.sigma2, *self.columns, v)
        return _select(self.tau_c, v) * sliding_sign(v, eps) + _select(self.sigma2, v) * v  # type: ignore[arg-type]  # a Pair after __post_init__


@dataclass(frozen=True)
class StribeckStatic:
    """The static Stribeck map (2.33) plus viscous friction, sticking up to ``tau_s``.

    Attributes:
        tau_c: Coulomb torque, (+, -) [N m].
        tau_s: static torque, (+, -) [N m]; ``tau_s >= tau_c``.
        v_s: Stribeck velocity, (+, -) [rad/s]; ``> 0``.
        sigma2: viscous coefficient, (+, -) [N m s/rad].
    """

    tau_c: Pair | float  # [N m]
    tau_s: Pair | float  # [N m]
    v_s: Pair | float  # [rad/s]
    sigma2: Pair | float = 0.0  # [N m s/rad]

    def __post_init__(self) -> None:
        owner = "StribeckStatic"
        object.__setattr__(self, "tau_c", _pair(owner, "tau_c", self.tau_c, strict=False))
        object.__setattr__(self, "tau_s", _pair(owner, "tau_s", self.tau_s, strict=False))
        object.__setattr__(self, "v_s", _pair(owner, "v_s", self.v_s, strict=True))
        object.__setattr__(self, "sigma2", _pair(owner, "sigma2", self.sigma2, strict=False))
        _check_stribeck(owner, self.tau_c, self.tau_s)  # type: ignore[arg-type]  # a Pair after __post_init__

    @property
    def columns(self) -> tuple[Pair, Pair, Pair]:
        """``(tau_c, tau_s, v_s)``, the (+, -) columns of (2.29)."""
        return self.tau_c, self.tau_s, self.v_s  # type: ignore[return-value]  # a Pair after __post_init__

    def level(self, v: float) -> float:
        """Sliding friction magnitude (2.29) at speed ``v`` without the viscous part [N m]."""
        v = float(v)
        return stribeck_g(_p(self.tau_c), _p(self.tau_s), _p(self.v_s), v)

    def breakaway(self, direction: float) -> float:
        """Largest static friction when pushed in ``direction`` [N m]."""
        return float(_select(self.tau_s, direction))  # type: ignore[arg-type]  # a Pair after __post_init__

    def torque(self, v: np.ndarray | float) -> np.ndarray | float:
        """The friction torque while sliding (0 at ``v = 0``) [N m] (:func:`stribeck_torque`)."""
        return _stribeck_torque(self.sigma2, self.tau_c, self.tau_s, self.v_s, v)


StaticFriction = CoulombViscous | StribeckStatic


def static_implicit_step(model: StaticFriction, v0: float, v_free: float, w: float, h: float) -> Pair:
    """Friction torque and end velocity of a backward-Euler substep with a set-valued static map.

    The arm slides on with ``v1 = v_free - h w (level sgn(v1) + sigma2 v1)`` (viscous part
    implicit; ``level`` the sliding friction at the current speed, ``g(0)`` when the arm is
    stopped or reverses, :func:`set_valued_level`) if that leaves a speed in the direction of
    ``v_free``; otherwise it sticks, ``v1 = 0``, with the static friction
    ``F = v_free / (h w)``, whose magnitude is then at most ``level`` (:func:`set_valued_step`).

    Returns:
        ``(F, v1)`` [N m, rad/s].
    """
    tc, ts, vs = model.columns
    F, v1 = static_map_step(_p(model.sigma2), tc, ts, vs, float(v0), float(v_free), float(w), float(h))
    return F, v1


@dataclass(frozen=True)
class DeadZone:
    """A dead zone on the arm torque: ``0`` inside ``[-delta_neg, delta_pos]``, shifted outside.

    The textbook's model of static friction in its describing-function analysis
    (Hernández-Guzmán sections 8.3 and 15.6, Fig. 8.7): an input smaller than the
    breakaway torque produces no motion.

    Attributes:
        delta: half-width, (+, -) [N m].
    """

    delta: Pair | float  # [N m]

    def __post_init__(self) -> None:
        object.__setattr__(self, "delta", _pair("DeadZone", "delta", self.delta, strict=False))

    def __call__(self, u: np.ndarray | float) -> np.ndarray | float:
        """The dead zone's output for the input torque ``u`` [N m]."""
        dp, dn = self.delta  # type: ignore[misc]  # a Pair after __post_init__
        if isinstance(u, float):
            return u - dp if u > dp else (u + dn if u < -dn else 0.0)
        u = np.asarray(u, dtype=float)
        return np.where(u > dp, u - dp, np.where(u < -dn, u + dn, 0.0))

    def describing_function(self, amplitude: np.ndarray | float) -> np.ndarray | float:
        """Describing function of the symmetric dead zone (unit slope) for a sine of ``amplitude``.

        ``N(A) = 1 - (2/pi) (asin(d/A) + (d/A) sqrt(1 - (d/A)^2))`` for ``A > d``, else 0
        (Hernández-Guzmán section 8.3; uses the (+) half-width).
        """
        d = self.delta[0]  # type: ignore[index]  # a Pair after __post_init__
        a = np.maximum(np.asarray(amplitude, dtype=float), 1e-300)
        r = np.clip(d / a, 0.0, 1.0)
        n = 1.0 - (2.0 / math.pi) * (np.arcsin(r) + r * np.sqrt(1.0 - r * r))
        return float(n) if np.ndim(n) == 0 else n


def acosta_table2_lugre(scale_sigmas: bool = True, k: float = ACOSTA_K) -> LuGreParams:
    """Acosta Table 2's LuGre parameters of the arm joint, converted to N m.

    Table 2 prints ``tau_c / K`` and ``tau_s / K`` (volts; ``K = 7.4`` N m/V, Table 1).
    Every other torque-like entry comes out of the same regressions on the control
    ``u`` in volts (Appendix B: step 1 solves ``u = [J sigma2 Fc] phi``; step 4 computes
    ``sigma0 = du / dx`` and ``sigma1`` from (2.38)), so they are per-K too; with
    ``scale_sigmas`` (the default) ``sigma0``, ``sigma1`` and ``sigma2`` are multiplied by
    ``K`` as well. ``scale_sigmas=False`` converts only the two labelled rows. See
    docs/friction.md for the dimensional argument.
    """
    kk = float(k)
    s = kk if scale_sigmas else 1.0
    return LuGreParams(
        sigma0=30.0 * s,
        sigma1=0.2389 * s,
        sigma2=(0.0022 * s, 0.0020 * s),
        tau_c=(0.2238 * kk, 0.2308 * kk),
        tau_s=(0.3960 * kk, 0.3789 * kk),
        v_s=(0.9297, 0.9725),
    )


def acosta_table2_inertia(k: float = ACOSTA_K) -> Pair:
    """Acosta Table 2's arm inertia J_a (+, -) converted from V s^2/rad to kg m^2 (times K)."""
    return (0.0003 * k, 0.0004 * k)
