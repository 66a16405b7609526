"""The lumped closed form of a two-joint Furuta model: the model terms a compiled law can evaluate.

For any two-joint serial chain on a fixed base, the kinetic energy is invariant under a
rotation about the first joint axis, so ``M`` depends on the pendulum angle ``p`` only;
the pendulum's inertia rotates about its own axis, so

* ``M11(p) = a0 + a1 cos p + a2 sin p + a3 cos 2p + a4 sin 2p``,
* ``M12(p) = b0 + b1 cos p + b2 sin p``, ``M22 = const``.

For the package's rigs this is (15.9) of Hernández-Guzmán (``b1 = m1 l1 L0``...). The
potential energy of the two bodies is bilinear in ``(1, cos a, sin a)`` and
``(1, cos p, sin p)``; on a level base only ``V = c1 cos p + c2 sin p`` remains. The velocity
terms are the Christoffel ones (Acosta (2.11)), exact for ``M = M(p)``::

    h1 = M11'(p) da dp + M12'(p) dp^2 + g_a,    h2 = -M11'(p) da^2 / 2 + g_p.

:func:`fit_lumped` identifies the 17 coefficients by least squares on Pinocchio
evaluations; :func:`model_block` returns them, with the level flag, as the first
:data:`N_MODEL` entries of a kernel's parameter vector once they reproduce Pinocchio's
``M``, ``g`` and ``h`` to :data:`EXACT_TOL` at seeded random states (``None`` otherwise:
the controller then has no kernel and runs per sample on Pinocchio).
:func:`model_terms` evaluates ``(M, h, E, p_arm)`` from that block inside a compiled law;
the per-sample controllers take the same quantities from Pinocchio and call the same law
core. The batched plant dynamics of :mod:`furuta_pin.sim.compiled` use the same fit.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from furuta_pin.controllers.kernel import njit
from furuta_pin.model.dynamics import FurutaModel

__all__ = [
    "EXACT_TOL",
    "N_MODEL",
    "POT_INDEX",
    "LumpedCoefficients",
    "fit_lumped",
    "inertia_terms",
    "mass_and_gravity",
    "model_block",
    "model_terms",
    "pinocchio_terms",
]

EXACT_TOL = 1e-11
"""Largest relative error of the identified closed form against Pinocchio for it to be used."""

N_MODEL = 18
"""Entries of the model block of a kernel's parameters: 17 coefficients and the level flag."""

#: The (arm, pendulum) basis pairs of the potential coefficients, ``f = (1, cos a, sin a)``, ``h = (1, cos p, sin p)``.
POT_INDEX = ((0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (2, 0), (2, 1), (2, 2))

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LumpedCoefficients:
    """The lumped dynamic coefficients of a two-joint Furuta model (see the module docstring).

    Attributes:
        m11: ``(a0, a1, a2, a3, a4)`` of ``M11 = a0 + a1 cos p + a2 sin p + a3 cos 2p + a4 sin 2p`` [kg m^2].
        m12: ``(b0, b1, b2)`` of ``M12 = b0 + b1 cos p + b2 sin p`` [kg m^2].
        m22: ``M22`` [kg m^2].
        pot: the 8 coefficients of ``V(a, p) = sum_ij v_ij f_i(a) h_j(p)`` with
            ``f = (1, cos a, sin a)``, ``h = (1, cos p, sin p)``, in the order of
            :data:`POT_INDEX` [J] (constant dropped).
        level: the arm-angle terms of ``V`` are zero (the base is level).
    """

    m11: tuple[float, float, float, float, float]  # [kg m^2]
    m12: tuple[float, float, float]  # [kg m^2]
    m22: float  # [kg m^2]
    pot: tuple[float, float, float, float, float, float, float, float]  # [J]
    level: bool

    def as_array(self) -> np.ndarray:
        """All coefficients in one vector ``(m11, m12, m22, pot)``, length 17 (the kernels' layout)."""
        return np.array((*self.m11, *self.m12, self.m22, *self.pot), dtype=float)


def _trig_basis(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(1, cos, sin)`` and its derivative, each (N, 3)."""
    c, s = np.cos(theta), np.sin(theta)
    one, zero = np.ones_like(theta), np.zeros_like(theta)
    return np.stack((one, c, s), axis=1), np.stack((zero, -s, c), axis=1)


def mass_and_gravity(model: FurutaModel, a: float, p: float) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's ``M(q)`` (CRBA) and ``g(q)`` through the model's API."""
    q = np.array((a, p))
    return np.array(model.mass_matrix(q)), np.array(model.gravity(q))


def fit_lumped(model: FurutaModel) -> LumpedCoefficients:
    """Least-squares fit of the lumped coefficients on a grid of Pinocchio evaluations (not yet checked)."""
    n = 16
    grid = TWO_PI * np.arange(n) / n
    arm = np.linspace(-2.9, 3.1, n)  # any arm angles: M must not depend on them (checked later)
    Ms = np.array([mass_and_gravity(model, float(a), float(p))[0] for a, p in zip(arm, grid)])
    c1, s1, c2, s2 = np.cos(grid), np.sin(grid), np.cos(2 * grid), np.sin(2 * grid)
    B11 = np.column_stack((np.ones(n), c1, s1, c2, s2))
    B12 = np.column_stack((np.ones(n), c1, s1))
    m11 = np.linalg.lstsq(B11, Ms[:, 0, 0], rcond=None)[0]
    m12 = np.linalg.lstsq(B12, Ms[:, 0, 1], rcond=None)[0]
    m22 = float(np.mean(Ms[:, 1, 1]))
    # Gravity: g = dV/dq on a 6 x 6 grid of (a, p).
    mesh_a, mesh_p = np.meshgrid(TWO_PI * np.arange(6) / 6 + 0.1, TWO_PI * np.arange(6) / 6 + 0.2)
    ga, gp = mesh_a.ravel(), mesh_p.ravel()
    G = np.array([mass_and_gravity(model, float(a), float(p))[1] for a, p in zip(ga, gp)])
    fa, dfa = _trig_basis(ga)
    hp, dhp = _trig_basis(gp)
    rows_a = np.column_stack([dfa[:, i] * hp[:, j] for i, j in POT_INDEX])
    rows_p = np.column_stack([fa[:, i] * dhp[:, j] for i, j in POT_INDEX])
    pot = np.linalg.lstsq(np.vstack((rows_a, rows_p)), np.concatenate((G[:, 0], G[:, 1])), rcond=None)[0]
    scale_m = float(np.abs(Ms).max())
    scale_g = float(np.abs(pot).max()) or 1.0

    def clean(values: np.ndarray, scale: float) -> np.ndarray:
        # Terms that are zero up to rounding are set to zero (their removal is checked below).
        return np.where(np.abs(values) <= 1e-14 * scale, 0.0, values)

    m11, m12, pot = clean(m11, scale_m), clean(m12, scale_m), clean(pot, scale_g)
    level = bool(np.all(pot[2:] == 0.0))
    return LumpedCoefficients(
        m11=tuple(float(v) for v in m11),  # type: ignore[arg-type]  # lstsq gives 5 coefficients
        m12=tuple(float(v) for v in m12),  # type: ignore[arg-type]  # lstsq gives 3 coefficients
        m22=m22,
        pot=tuple(float(v) for v in pot),  # type: ignore[arg-type]  # lstsq gives 8 coefficients
        level=level,
    )


_Num = TypeVar("_Num", float, np.ndarray)


def inertia_terms(c: np.ndarray, sp: _Num, cp: _Num) -> tuple[_Num, _Num, _Num, _Num]:
    """``(M11, dM11/dp, M12, dM12/dp)`` of the coefficients ``c`` from ``sin p``, ``cos p`` (scalars or arrays)."""
    s2 = 2.0 * sp * cp
    c2 = cp * cp - sp * sp
    m11 = c[0] + c[1] * cp + c[2] * sp + c[3] * c2 + c[4] * s2
    dm11 = -c[1] * sp + c[2] * cp - 2.0 * c[3] * s2 + 2.0 * c[4] * c2
    m12 = c[5] + c[6] * cp + c[7] * sp
    dm12 = -c[6] * sp + c[7] * cp
    return m11, dm11, m12, dm12


_inertia_scalar = njit(inertia_terms)


@njit
def model_terms(
    prm: np.ndarray, a: float, p: float, va: float, vp: float
) -> tuple[float, float, float, float, float, float, float]:
    """``(M11, M12, M22, h1, h2, E, p_arm)`` of the model block ``prm[:N_MODEL]`` at one state.

    ``h = C(q, v) v + g(q)`` (the module docstring), ``E`` the total energy, zero upright at
    rest as :meth:`FurutaModel.energy`, and ``p_arm = M11 da + M12 dp`` the arm's conjugate
    momentum (Acosta (2.20)).
    """
    sp, cp = math.sin(p), math.cos(p)
    m11, dm11, m12, dm12 = _inertia_scalar(prm, sp, cp)
    m22 = prm[8]
    pot = prm[9] * cp + prm[10] * sp
    gp = -prm[9] * sp + prm[10] * cp
    ga = 0.0
    pot0 = prm[9]  # V(0, 0) up to the dropped constant
    if prm[17] == 0.0:  # a tilted base: the arm-angle terms
        sa, ca = math.sin(a), math.cos(a)
        ka = prm[11] + prm[12] * cp + prm[13] * sp
        ks = prm[14] + prm[15] * cp + prm[16] * sp
        pot += ca * ka + sa * ks
        ga = -sa * ka + ca * ks
        gp += ca * (-prm[12] * sp + prm[13] * cp) + sa * (-prm[15] * sp + prm[16] * cp)
        pot0 += prm[11] + prm[12]
    h1 = dm11 * va * vp + dm12 * vp * vp + ga
    h2 = -0.5 * dm11 * va * va + gp
    kin = 0.5 * (m11 * va * va + 2.0 * m12 * va * vp + m22 * vp * vp)
    return m11, m12, m22, h1, h2, kin + pot - pot0, m11 * va + m12 * vp


def pinocchio_terms(
    model: FurutaModel, x: np.ndarray
) -> tuple[float, float, float, float, float, float, float]:
    """The same ``(M11, M12, M22, h1, h2, E, p_arm)`` as :func:`model_terms`, from Pinocchio (the reference)."""
    q, v = x[:2], x[2:]
    M = model.mass_matrix(q)
    h = model.nonlinear_effects(q, v)
    p_arm = float(M[0, 0] * v[0] + M[0, 1] * v[1])
    return (
        float(M[0, 0]),
        float(M[0, 1]),
        float(M[1, 1]),
        float(h[0]),
        float(h[1]),
        float(model.energy(q, v)),
        p_arm,
    )


def _check(model: FurutaModel, block: np.ndarray, seed: int = 12345, n: int = 32) -> float:
    """Largest relative error of :func:`model_terms` against Pinocchio at random states."""
    rng = np.random.default_rng(seed)
    X = np.column_stack((rng.uniform(-math.pi, math.pi, (n, 2)), rng.normal(0.0, 8.0, (n, 2))))
    worst = 0.0
    for x in X:
        ref = np.array(pinocchio_terms(model, x))
        got = np.array(model_terms(block, float(x[0]), float(x[1]), float(x[2]), float(x[3])))
        scale_m = max(abs(ref[0]), abs(ref[2]))
        scale_h = max(abs(ref[3]), abs(ref[4]), abs(block[9]) + abs(block[10]), 1e-300)
        scale_e = max(abs(ref[5]), abs(block[9]) + abs(block[10]), 1e-300)
        worst = max(
            worst,
            float(np.abs(got[:3] - ref[:3]).max() / scale_m),
            float(np.abs(got[3:5] - ref[3:5]).max() / scale_h),
            abs(got[5] - ref[5]) / scale_e,
            abs(got[6] - ref[6]) / max(abs(ref[6]), scale_m),
        )
    return worst


_BLOCKS: weakref.WeakKeyDictionary[FurutaModel, np.ndarray | None] = weakref.WeakKeyDictionary()


def model_block(model: FurutaModel) -> np.ndarray | None:
    """The model block of a kernel's parameters, or ``None`` when the closed form is not exact for it.

    Identified and checked once per model (:func:`fit_lumped`, then :func:`model_terms` against
    Pinocchio's ``M``, ``h``, energy and momentum at seeded random states, :data:`EXACT_TOL`).
    """
    if model in _BLOCKS:
        cached = _BLOCKS[model]
        return None if cached is None else cached.copy()
    coeffs = fit_lumped(model)
    block = np.append(coeffs.as_array(), 1.0 if coeffs.level else 0.0)
    ok = _check(model, block) <= EXACT_TOL
    _BLOCKS[model] = block if ok else None
    return block.copy() if ok else None
