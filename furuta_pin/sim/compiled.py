"""The compiled path: lumped Furuta dynamics identified from Pinocchio, the sample step and batched rollouts.

Long sweeps (regions of attraction, success maps, Monte Carlo over parameter
spreads) evaluate the forward dynamics millions of times. A call to
``pinocchio.aba`` from Python costs about a microsecond of Python overhead for
two joints, so this module evaluates the *same* dynamics in closed form,
compiled with numba (vectorised with numpy as a fallback).

The closed form is not written by hand: its coefficients are identified from
the Pinocchio model, and the structure is then checked against Pinocchio.

Structure. For any two-joint serial chain on a fixed base, the kinetic energy is
invariant under a rotation about the first joint axis, so ``M`` depends on the
pendulum angle ``p`` only; the pendulum's inertia rotates about its own axis, so

* ``M11(p) = a0 + a1 cos p + a2 sin p + a3 cos 2p + a4 sin 2p``,
* ``M12(p) = b0 + b1 cos p + b2 sin p``, ``M22 = const``.

For the package's rigs (perpendicular axes, principal pendulum tensor, upright
zero) this is (15.9) of Hernández-Guzmán with ``a0 = I0 + m1 L0^2 + Jzz + (m1 l1^2 +
Jyy - Jzz)/2``, ``a3 = -(m1 l1^2 + Jyy - Jzz)/2``, ``b1 = m1 l1 L0`` and the other
coefficients zero; the planar rigs have ``Jyy = Jzz = 0`` exactly as (15.9).
The potential energy of the two bodies is bilinear in ``(1, cos a, sin a)`` and
``(1, cos p, sin p)``; ``g = dV/dq`` follows. On a level base only
``V = c1 cos p + c2 sin p`` remains (``c1 = m1 g l1`` as in (15.8)); a tilted base
adds the arm-angle terms. The velocity terms are the Christoffel ones
(Acosta (2.11), (15.9)), exact for ``M = M(p)``::

    h1 = M11'(p) da dp + M12'(p) dp^2,    h2 = -M11'(p) da^2 / 2,

and the accelerations solve the 2x2 system ``M qdd = tau - h - g`` explicitly.

Checking. :func:`identify` fits the coefficients by least squares on a grid of
Pinocchio evaluations; :class:`FastDynamics` then compares ``M``, ``g`` and ABA at seeded random
states. If the largest relative error exceeds :data:`EXACT_TOL` the structure
is declared not exact (``FastDynamics.exact`` is ``False``) and every batched
call falls back to a loop over ``pinocchio.aba``, with a warning in the log.

Rollouts. :func:`rollout` runs the sampled closed loop of the simulator
(:class:`furuta_pin.sim.simulator.Simulator` with exact sensors): the controller
is evaluated at each sample ``Ts`` on the true state, the clipped torque is held,
and the plant is integrated with ``n`` fixed RK4 substeps. The controller enters as
its compiled law (:class:`furuta_pin.controllers.kernel.Kernel`, from the controller's
``kernel()``): this module composes kernels and knows no controller class.

Layout (the batched loop). States are processed in blocks of :data:`BLOCK`, each
block held as four arrays (structure of arrays: arm angle, pendulum angle and the two
rates) allocated once per block; per sample the law runs state by state, then every
RK4 substep is one loop over the block with straight-line arithmetic, which LLVM
vectorises across states (AVX2: four states per instruction). The sine and cosine
inside that loop are :func:`_sincos`, a polynomial (Cody-Waite reduction by pi/2
in three parts, degree-13/14 minimax kernels on [-pi/4, pi/4]) that vectorises,
where the libm call does not; it agrees with libm to 2 ulp for ``|angle| < 1e5`` rad
(``tests/test_fast.py``), and beyond :data:`ANGLE_LIMIT` the rollout reports an error.
"""

from __future__ import annotations

import logging
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from furuta_pin.controllers.kernel import MEM_MODE, MEM_T_CATCH, Kernel, has_numba, kernel_of
from furuta_pin.controllers.lumped import (
    EXACT_TOL,
    POT_INDEX,
    LumpedCoefficients,
    fit_lumped,
    inertia_terms,
    mass_and_gravity,
)
from furuta_pin.errors import ControllerError, SimulationError
from furuta_pin.jit import compiled, numba_module
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.plant.base import (
    COMPONENT_DAMPING,
    COMPONENT_FRICTION,
    COMPONENT_VOLTAGE_MOTOR,
    ComponentKernel,
    PlantComponent,
)
from furuta_pin.plant.friction import (
    friction_applied,
    friction_predict,
    friction_z_step,
    joint_inverse_inertia,
)
from furuta_pin.plant.motor import armature_mean, armature_mean_slope, armature_step
from furuta_pin.validate import require_number

__all__ = [
    "ANGLE_LIMIT",
    "dynamics_for",
    "BLOCK",
    "EXACT_TOL",
    "STATUS_OK",
    "STATUS_STATE",
    "STATUS_TORQUE",
    "BatchResult",
    "CompiledPlant",
    "FastDynamics",
    "LumpedCoefficients",
    "has_numba",
    "identify",
    "missing_kernel",
    "run_one",
    "policy_from_controller",
    "rollout",
    "sincos",
]

logger = logging.getLogger(__name__)

Backend = Literal["auto", "numba", "numpy", "pinocchio"]
OnError = Literal["raise", "report"]

BLOCK = 64
"""States per block of the batched loop (the structure-of-arrays width)."""

ANGLE_LIMIT = 1.0e5
"""Largest angle [rad] the compiled sine/cosine reduce to 2 ulp; a rollout beyond it reports an error."""

TWO_PI = 2.0 * math.pi

#: Error codes of :attr:`BatchResult.status`.
STATUS_OK, STATUS_TORQUE, STATUS_STATE = 0, 1, 2
_STATUS_TEXT = {
    STATUS_TORQUE: "the controller returned a non-finite torque",
    STATUS_STATE: f"the state became non-finite or left |angle| < {ANGLE_LIMIT:g} rad",
}

if has_numba():
    _nb = numba_module()  # numba, taught to type the package's lazy kernels


# ------------------------------------------------------------------ coefficients
_fit = fit_lumped  # the one fit (:mod:`furuta_pin.controllers.lumped`), looked up here at each use


def identify(model: FurutaModel) -> LumpedCoefficients:
    """The lumped coefficients of a model, fitted on Pinocchio evaluations (not yet checked).

    :class:`FastDynamics` checks them against Pinocchio at random states; use its
    ``exact`` and ``max_rel_error`` before trusting them.
    """
    return _fit(model)


# ------------------------------------------------------------------ numpy kernels
_inertia_terms = inertia_terms  # one formula (:func:`furuta_pin.controllers.lumped.inertia_terms`)


def _np_terms(c: np.ndarray, a: np.ndarray, p: np.ndarray, level: bool) -> tuple[np.ndarray, ...]:
    """``(M11, M12, M22, dM11/dp, dM12/dp, g_a, g_p)`` for arrays of angles."""
    sp, cp = np.sin(p), np.cos(p)
    m11, dm11, m12, dm12 = _inertia_terms(c, sp, cp)
    v = c[9:]
    if level:
        ga = np.zeros_like(p)
        gp = -v[0] * sp + v[1] * cp
    else:
        sa, ca = np.sin(a), np.cos(a)
        # V = v0 cp + v1 sp + ca (v2 + v3 cp + v4 sp) + sa (v5 + v6 cp + v7 sp)
        ka = v[2] + v[3] * cp + v[4] * sp
        ks = v[5] + v[6] * cp + v[7] * sp
        ga = -sa * ka + ca * ks
        gp = -v[0] * sp + v[1] * cp + ca * (-v[3] * sp + v[4] * cp) + sa * (-v[6] * sp + v[7] * cp)
    return m11, m12, c[8], dm11, dm12, ga, gp


def _np_acc(
    c: np.ndarray, level: bool, X: np.ndarray, tau_a: np.ndarray, tau_p: np.ndarray | float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Accelerations ``(dda, ddp)`` of states ``X`` (N, 4) under joint torques (numpy)."""
    a, p, va, vp = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    m11, m12, m22, dm11, dm12, ga, gp = _np_terms(c, a, p, level)
    r1 = tau_a - (dm11 * va * vp + dm12 * vp * vp) - ga
    r2 = tau_p + 0.5 * dm11 * va * va - gp
    inv = 1.0 / (m11 * m22 - m12 * m12)
    return (m22 * r1 - m12 * r2) * inv, (m11 * r2 - m12 * r1) * inv


# ------------------------------------------------------------------ numba kernels
# pi/2 in three parts (the first two with trailing zero bits, so k * part is exact for |k| < 2^20).
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624871116645580e-21
_INV_PIO2 = 6.36619772367581382433e-01
# Minimax coefficients of sin and cos on [-pi/4, pi/4] (the classical fdlibm set).
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` by a polynomial that vectorises (see the module docstring).

    The reduction ``r = x - k pi/2`` (``k`` the nearest integer) uses pi/2 in three parts;
    the quadrant ``k mod 4`` selects and signs the two kernels. Branch-free (selects only).
    """
    k = math.floor(x * _INV_PIO2 + 0.5)
    r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
    z = r * r
    s = r + r * z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    q = k - 4.0 * math.floor(k * 0.25)
    odd = q == 1.0 or q == 3.0
    sn = c if odd else s
    cs = s if odd else c
    sn = -sn if q >= 2.0 else sn
    cs = -cs if (q == 1.0 or q == 2.0) else cs
    return sn, cs


def _acc(
    c: np.ndarray, level: bool, a: float, p: float, va: float, vp: float, tau_a: float, tau_p: float
) -> tuple[float, float]:
    """Joint accelerations of one state under the joint torques (the explicit 2x2 solve)."""
    sp, cp = sincos(p)
    m11, dm11, m12, dm12 = _inertia_terms_nb(c, sp, cp)
    m22 = c[8]
    if level:
        ga = 0.0
        gp = -c[9] * sp + c[10] * cp
    else:
        sa, ca = sincos(a)
        ka = c[11] + c[12] * cp + c[13] * sp
        ks = c[14] + c[15] * cp + c[16] * sp
        ga = -sa * ka + ca * ks
        gp = -c[9] * sp + c[10] * cp + ca * (-c[12] * sp + c[13] * cp) + sa * (-c[15] * sp + c[16] * cp)
    r1 = tau_a - (dm11 * va * vp + dm12 * vp * vp) - ga
    r2 = tau_p + 0.5 * dm11 * va * va - gp
    inv = 1.0 / (m11 * m22 - m12 * m12)
    return (m22 * r1 - m12 * r2) * inv, (m11 * r2 - m12 * r1) * inv


def _rk4(
    c: np.ndarray, level: bool, a: float, p: float, va: float, vp: float, u: float, h: float
) -> tuple[float, float, float, float]:
    """One classical RK4 step of length ``h`` under the held torque ``u``."""
    k1a, k1p = _acc(c, level, a, p, va, vp, u, 0.0)
    a2 = a + 0.5 * h * va
    p2 = p + 0.5 * h * vp
    va2 = va + 0.5 * h * k1a
    vp2 = vp + 0.5 * h * k1p
    k2a, k2p = _acc(c, level, a2, p2, va2, vp2, u, 0.0)
    a3 = a + 0.5 * h * va2
    p3 = p + 0.5 * h * vp2
    va3 = va + 0.5 * h * k2a
    vp3 = vp + 0.5 * h * k2p
    k3a, k3p = _acc(c, level, a3, p3, va3, vp3, u, 0.0)
    a4 = a + h * va3
    p4 = p + h * vp3
    va4 = va + h * k3a
    vp4 = vp + h * k3p
    k4a, k4p = _acc(c, level, a4, p4, va4, vp4, u, 0.0)
    return (
        a + (h / 6.0) * (va + 2.0 * va2 + 2.0 * va3 + va4),
        p + (h / 6.0) * (vp + 2.0 * vp2 + 2.0 * vp3 + vp4),
        va + (h / 6.0) * (k1a + 2.0 * k2a + 2.0 * k3a + k4a),
        vp + (h / 6.0) * (k1p + 2.0 * k2p + 2.0 * k3p + k4p),
    )


def _step(
    c: np.ndarray,
    level: bool,
    x: np.ndarray,
    u: float,
    h: float,
    n: int,
    out: np.ndarray,
    codes: np.ndarray,
    P: np.ndarray,
) -> None:
    """``n`` RK4 steps of one state (the simulator's sample): :func:`_rk4_plant` without components.

    ``codes`` and ``P`` are the empty component tables (allocated once by the caller), and the
    state is integrated in ``out``: the call allocates nothing. The scalar path calls the
    acceleration (:func:`_acc` compiled once, not inlined into four stages as the vectorised
    block loop needs), which keeps its cold compilation short.
    """
    for q in range(4):
        out[q] = x[q]
    for _ in range(n):
        _rk4_plant(c, level, codes, P, codes, out, False, u, h)


def _acc_batch(c: np.ndarray, level: bool, X: np.ndarray, tau: np.ndarray, out: np.ndarray) -> None:
    for i in range(X.shape[0]):
        out[i, 0], out[i, 1] = _acc_one(c, level, X[i, 0], X[i, 1], X[i, 2], X[i, 3], tau[i], 0.0)


def _good(a: float, p: float, va: float, vp: float) -> bool:
    """Finite, with both angles inside the range of :func:`sincos`."""
    return abs(a) < ANGLE_LIMIT and abs(p) < ANGLE_LIMIT and math.isfinite(va) and math.isfinite(vp)


def _rollout(
    c: np.ndarray,
    level: bool,
    law: Callable[..., float],
    prm: np.ndarray,
    X0: np.ndarray,
    ts: float,
    n_samples: int,
    n_sub: int,
    lim: float,
    every: int,
    traj: np.ndarray,
    U: np.ndarray,
    CMD: np.ndarray,
    MODE: np.ndarray,
    MEM: np.ndarray,
    status: np.ndarray,
    X_err: np.ndarray,
    t_err: np.ndarray,
) -> None:
    """The batched sampled closed loop (see :func:`rollout`); fills the record arrays in place.

    Blocks of :data:`BLOCK` states run in parallel (one block per task, all samples). In a
    block the states are four local arrays (structure of arrays): per sample the law runs
    state by state (``law`` is a first-class compiled function, so this loop is compiled once
    for every law), then each RK4 substep is one loop of straight-line arithmetic over the
    block, which LLVM vectorises across states. A state whose law returns a non-finite torque,
    or which becomes non-finite (or leaves ``|angle| < ANGLE_LIMIT``), is frozen where it was
    and reported (``status``, ``t_err``, ``X_err``); its records are ``nan`` from then on.
    """
    N = X0.shape[0]
    h = ts / n_sub
    n_blocks = (N + BLOCK - 1) // BLOCK
    for b in _prange(n_blocks):
        i0 = b * BLOCK
        nb = min(BLOCK, N - i0)
        A = np.empty(BLOCK)
        P = np.empty(BLOCK)
        VA = np.empty(BLOCK)
        VP = np.empty(BLOCK)
        UU = np.zeros(BLOCK)
        SA = np.empty(BLOCK)
        SP = np.empty(BLOCK)
        SVA = np.empty(BLOCK)
        SVP = np.empty(BLOCK)
        for j in range(nb):
            A[j] = X0[i0 + j, 0]
            P[j] = X0[i0 + j, 1]
            VA[j] = X0[i0 + j, 2]
            VP[j] = X0[i0 + j, 3]
        r = 0
        for k in range(n_samples + 1):
            t = k * ts
            record = k % every == 0 or k == n_samples
            for j in range(nb):
                i = i0 + j
                u = 0.0
                if status[i] == 0:
                    u = law(prm, MEM[i], t, A[j], P[j], VA[j], VP[j])
                    if not math.isfinite(u):
                        status[i] = 1
                        t_err[i] = t
                        X_err[i, 0] = A[j]
                        X_err[i, 1] = P[j]
                        X_err[i, 2] = VA[j]
                        X_err[i, 3] = VP[j]
                UU[j] = min(max(u, -lim), lim) if status[i] == 0 else 0.0
                if record:
                    if status[i] != 0:
                        for q in range(4):
                            traj[i, r, q] = math.nan
                        U[i, r] = math.nan
                        CMD[i, r] = math.nan
                        MODE[i, r] = math.nan
                    else:
                        traj[i, r, 0] = A[j]
                        traj[i, r, 1] = P[j]
                        traj[i, r, 2] = VA[j]
                        traj[i, r, 3] = VP[j]
                        U[i, r] = UU[j]
                        CMD[i, r] = u
                        MODE[i, r] = MEM[i, 0]
            if record:
                r += 1
            if k == n_samples:
                break
            for j in range(nb):  # the states before the substeps, reported if they blow up
                SA[j] = A[j]
                SP[j] = P[j]
                SVA[j] = VA[j]
                SVP[j] = VP[j]
            for _ in range(n_sub):
                for j in range(nb):
                    A[j], P[j], VA[j], VP[j] = _rk4(c, level, A[j], P[j], VA[j], VP[j], UU[j], h)
            for j in range(nb):
                i = i0 + j
                if status[i] == 0 and not _good(A[j], P[j], VA[j], VP[j]):
                    status[i] = 2
                    t_err[i] = t
                    X_err[i, 0] = SA[j]
                    X_err[i, 1] = SP[j]
                    X_err[i, 2] = SVA[j]
                    X_err[i, 3] = SVP[j]


# ------------------------------------------------------------------ plant components
def _plant_tau(
    codes: np.ndarray, P: np.ndarray, zo: np.ndarray, S: np.ndarray, u: float, actuator: bool, vp: float
) -> tuple[float, float]:
    """The joint torques of the components at one RK4 stage, summed in component order as :meth:`Plant.derivative`."""
    ta = 0.0 if actuator else u
    tp = 0.0
    for k in range(codes.shape[0]):
        code = codes[k]
        o = zo[k]
        if code == COMPONENT_DAMPING:
            tp += -P[k, 0] * vp
        elif code == COMPONENT_FRICTION:
            f = -friction_applied(P[k], S[o + 1], S[o + 3], S[o + 4], u)
            if P[k, 0] == 0.0:
                ta += f
            else:
                tp += f
        elif code == COMPONENT_VOLTAGE_MOTOR:
            ta += P[k, 0] * (S[o + 1] + S[o + 2] * (u - S[o + 3]))
    return ta, tp


def _rk4_plant(
    c: np.ndarray,
    level: bool,
    codes: np.ndarray,
    P: np.ndarray,
    zo: np.ndarray,
    S: np.ndarray,
    actuator: bool,
    u: float,
    h: float,
) -> None:
    """One RK4 substep of the rigid bodies in ``S[:4]`` under the components' torques (their states held)."""
    a, p, va, vp = S[0], S[1], S[2], S[3]
    ta, tp = _plant_tau(codes, P, zo, S, u, actuator, vp)
    k1a, k1p = _acc_one(c, level, a, p, va, vp, ta, tp)
    a2 = a + 0.5 * h * va
    p2 = p + 0.5 * h * vp
    va2 = va + 0.5 * h * k1a
    vp2 = vp + 0.5 * h * k1p
    ta, tp = _plant_tau(codes, P, zo, S, u, actuator, vp2)
    k2a, k2p = _acc_one(c, level, a2, p2, va2, vp2, ta, tp)
    a3 = a + 0.5 * h * va2
    p3 = p + 0.5 * h * vp2
    va3 = va + 0.5 * h * k2a
    vp3 = vp + 0.5 * h * k2p
    ta, tp = _plant_tau(codes, P, zo, S, u, actuator, vp3)
    k3a, k3p = _acc_one(c, level, a3, p3, va3, vp3, ta, tp)
    a4 = a + h * va3
    p4 = p + h * vp3
    va4 = va + h * k3a
    vp4 = vp + h * k3p
    ta, tp = _plant_tau(codes, P, zo, S, u, actuator, vp4)
    k4a, k4p = _acc_one(c, level, a4, p4, va4, vp4, ta, tp)
    S[0] = a + (h / 6.0) * (va + 2.0 * va2 + 2.0 * va3 + va4)
    S[1] = p + (h / 6.0) * (vp + 2.0 * vp2 + 2.0 * vp3 + vp4)
    S[2] = va + (h / 6.0) * (k1a + 2.0 * k2a + 2.0 * k3a + k4a)
    S[3] = vp + (h / 6.0) * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)


def _plant_updates(
    c: np.ndarray,
    codes: np.ndarray,
    P: np.ndarray,
    zo: np.ndarray,
    old: np.ndarray,
    S: np.ndarray,
    u: float,
    h: float,
    peak: np.ndarray,
) -> None:
    """The implicit components' updates after a substep (``old`` the state before it), as :meth:`Plant.after_substep`."""
    for k in range(codes.shape[0]):
        code = codes[k]
        o = zo[k]
        if code == COMPONENT_FRICTION:
            j = int(P[k, 0])
            v_old, v_new = old[2 + j], S[2 + j]
            sp, cp = math.sin(S[1]), math.cos(S[1])
            m11, _, m12, _ = _inertia_terms_nb(c, sp, cp)
            w, ratio = joint_inverse_inertia(m11, m12, c[8], j)
            sp0, cp0 = math.sin(old[1]), math.cos(old[1])
            m11o, _, m12o, _ = _inertia_terms_nb(c, sp0, cp0)
            w_old = joint_inverse_inertia(m11o, m12o, c[8], j)[0]
            applied = friction_applied(P[k], old[o + 1], old[o + 3], old[o + 4], u)
            a_other = (v_new - v_old) / h + w_old * applied
            z_new = friction_z_step(P[k], old[o], v_new, h)
            z, F, dfdu = friction_predict(P[k], z_new, v_new, a_other, w, h, ratio)
            S[o], S[o + 1], S[o + 2], S[o + 3], S[o + 4] = z, F, a_other, dfdu, u
        elif code == COMPONENT_VOLTAGE_MOTOR:
            kb, r, ell, lim = P[k, 1], P[k, 2], P[k, 3], P[k, 4]
            omega = 0.5 * (old[2] + S[2])
            i1 = armature_step(kb, r, ell, lim, old[o], u, omega, h)
            peak[k] = max(peak[k], abs(i1))
            S[o] = i1
            S[o + 1] = armature_mean(kb, r, ell, lim, i1, u, S[2], h)
            S[o + 2] = armature_mean_slope(r, ell, h)
            S[o + 3] = u


def _plant_step(
    c: np.ndarray,
    level: bool,
    codes: np.ndarray,
    P: np.ndarray,
    zo: np.ndarray,
    actuator: bool,
    s: np.ndarray,
    u: float,
    h: float,
    n: int,
    out: np.ndarray,
    peak: np.ndarray,
) -> None:
    """``n`` substeps of the augmented state (rigid bodies + components), as :meth:`Plant.advance` on Pinocchio."""
    S = s.copy()
    old = s.copy()
    for _ in range(n):
        for q in range(S.shape[0]):
            old[q] = S[q]
        _rk4_plant(c, level, codes, P, zo, S, actuator, u, h)
        _plant_updates(c, codes, P, zo, old, S, u, h, peak)
    for q in range(S.shape[0]):
        out[q] = S[q]


def _run_one(
    c: np.ndarray,
    level: bool,
    law: Callable[..., float],
    prm: np.ndarray,
    mem: np.ndarray,
    codes: np.ndarray,
    P: np.ndarray,
    zo: np.ndarray,
    actuator: bool,
    s0: np.ndarray,
    ts: float,
    n_samples: int,
    n_sub: int,
    lim: float,
    delay: int,
    sensing: np.ndarray,
    X: np.ndarray,
    XM: np.ndarray,
    U: np.ndarray,
    CMD: np.ndarray,
    MODE: np.ndarray,
    peak: np.ndarray,
    err: np.ndarray,
) -> int:
    """One whole simulator run in one compiled loop: sensors, law, saturation, delay, plant with components.

    The per-sample loop of :meth:`Simulator.run <furuta_pin.sim.simulator.Simulator.run>`, step
    for step: the encoders quantise ``origin + res floor((theta - origin) / res)`` (as
    :class:`~furuta_pin.plant.sensors.Encoder`), the rates are exact, the backward difference
    (0 at the first sample) or its first-order filter, the law sees the measured state, the
    clipped command enters the delay line (whole samples, zeros first) and the plant takes
    ``n_sub`` substeps (:func:`_plant_step`). ``sensing`` is ``(res_arm, res_pend, origin_arm,
    origin_pend, velocity mode (0 exact, 1 backward, 2 filter), filter factor a)`` with ``res = 0``
    for exact angles. Returns 0, 1 (the law returned a non-finite torque at the sample stored in
    ``err``) or 2 (the state became non-finite after that sample).
    """
    ns = s0.shape[0]
    S = s0.copy()
    out = np.empty(ns)
    line = np.zeros(max(delay, 1))
    prev_a = 0.0
    prev_p = 0.0
    va_f = 0.0
    vp_f = 0.0
    h = ts / n_sub
    res_a, res_p, org_a, org_p, mode, fa = (
        sensing[0],
        sensing[1],
        sensing[2],
        sensing[3],
        sensing[4],
        sensing[5],
    )
    for k in range(n_samples + 1):
        t = k * ts
        ma = S[0] if res_a == 0.0 else org_a + res_a * math.floor((S[0] - org_a) / res_a)
        mp = S[1] if res_p == 0.0 else org_p + res_p * math.floor((S[1] - org_p) / res_p)
        if mode == 0.0:
            ra, rp = S[2], S[3]
        else:
            ra = 0.0 if k == 0 else (ma - prev_a) / ts
            rp = 0.0 if k == 0 else (mp - prev_p) / ts
            if mode == 2.0:
                va_f = fa * va_f + (1.0 - fa) * ra
                vp_f = fa * vp_f + (1.0 - fa) * rp
                ra, rp = va_f, vp_f
        prev_a, prev_p = ma, mp
        cmd = law(prm, mem, t, ma, mp, ra, rp)
        if not math.isfinite(cmd):
            err[0] = t
            for q in range(4):
                err[1 + q] = S[q]
            return 1
        u = min(max(cmd, -lim), lim)
        if delay > 0:
            j = k % delay
            applied = line[j]
            line[j] = u
            u = applied
        X[k, 0], X[k, 1], X[k, 2], X[k, 3] = S[0], S[1], S[2], S[3]
        XM[k, 0], XM[k, 1], XM[k, 2], XM[k, 3] = ma, mp, ra, rp
        U[k] = u
        CMD[k] = cmd
        MODE[k] = mem[0]
        if k == n_samples:
            break
        _plant_step(c, level, codes, P, zo, actuator, S, u, h, n_sub, out, peak)
        good = _good(out[0], out[1], out[2], out[3])
        for q in range(ns):
            good = good and math.isfinite(out[q])
            S[q] = out[q]
        if not good:
            err[0] = t
            for q in range(4):
                err[1 + q] = X[k, q]
            return 2
    return 0


# The compiled kernels (numba when installed) take the plain functions' signatures.
_InertiaScalar = Callable[[np.ndarray, float, float], tuple[float, float, float, float]]
_inertia_terms_nb: _InertiaScalar
_acc_one: Callable[[np.ndarray, bool, float, float, float, float, float, float], tuple[float, float]]
_prange: type[range]
if has_numba():
    # cast: the dispatcher of the generic (scalar or array) function, used on scalars here
    _inertia_terms_nb = cast(_InertiaScalar, _nb.njit(cache=True, inline="always")(_inertia_terms))
    sincos = _nb.njit(cache=True, inline="always")(sincos)
    _acc_one = _nb.njit(cache=True)(_acc)  # called, for the scalar paths (shorter compilation)
    _acc = _nb.njit(cache=True, inline="always")(_acc)  # inlined: the block loop vectorises
    _rk4 = _nb.njit(cache=True, inline="always")(_rk4)
    _good = _nb.njit(cache=True, inline="always")(_good)
    _step = _nb.njit(cache=True)(_step)
    _acc_batch = _nb.njit(cache=True)(_acc_batch)
    _plant_tau = _nb.njit(cache=True, inline="always")(_plant_tau)
    _rk4_plant = _nb.njit(cache=True)(_rk4_plant)
    _plant_updates = _nb.njit(cache=True)(_plant_updates)
    _plant_step = _nb.njit(cache=True)(_plant_step)
    _prange = _nb.prange
else:  # pragma: no cover - depends on the environment
    _prange = range
    _inertia_terms_nb = _inertia_terms
    _acc_one = _acc

_COMPILED_ROLLOUT: list[Callable[..., None]] = []


def _compiled_rollout() -> Callable[..., None]:
    """:func:`_rollout` compiled once for every law (the law a first-class function), on first use."""
    if not _COMPILED_ROLLOUT:
        from numba import types as nt

        f64, i64, vec, mat = nt.float64, nt.int64, nt.float64[::1], nt.float64[:, ::1]
        law = nt.FunctionType(f64(vec, vec, f64, f64, f64, f64, f64))
        sig = nt.void(
            vec, nt.boolean, law, vec, mat, f64, i64, i64, f64, i64,
            nt.float64[:, :, ::1], mat, mat, mat, mat, nt.int64[::1], mat, vec,
        )  # fmt: skip
        _COMPILED_ROLLOUT.append(_nb.njit(sig, parallel=True, cache=True)(_rollout))
    return _COMPILED_ROLLOUT[0]


_COMPILED_RUN: list[Callable[..., int]] = []


def _compiled_run_one() -> Callable[..., int]:
    """:func:`_run_one` compiled once for every law (the law a first-class function), on first use."""
    if not has_numba():  # pragma: no cover - depends on the environment
        return _run_one
    if not _COMPILED_RUN:
        from numba import types as nt

        f64, i64, vec, mat = nt.float64, nt.int64, nt.float64[::1], nt.float64[:, ::1]
        law = nt.FunctionType(f64(vec, vec, f64, f64, f64, f64, f64))
        ivec, b = nt.int64[::1], nt.boolean
        sig = i64(
            vec, b, law, vec, vec, ivec, mat, ivec, b, vec, f64, i64, i64, f64, i64, vec,
            mat, mat, vec, vec, vec, vec, vec,
        )  # fmt: skip
        _COMPILED_RUN.append(_nb.njit(sig, cache=True)(_run_one))
    return _COMPILED_RUN[0]


def run_one(
    plant: CompiledPlant,
    kernel: Kernel,
    s0: np.ndarray,
    memory: np.ndarray,
    *,
    ts: float,
    n_samples: int,
    n_sub: int,
    saturation: float,
    delay: int,
    sensing: np.ndarray,
) -> tuple[int, dict[str, np.ndarray]]:
    """One simulator run as one compiled call (:func:`_run_one`); returns its status and records.

    The records are ``x``, ``x_meas`` (n + 1, 4), ``u``, ``u_cmd``, ``mode`` (n + 1,), ``memory``
    (the law's final memory), ``peak`` (per component) and ``error`` (time and state of an error).
    """
    n = int(n_samples)
    rec = {
        "x": np.full((n + 1, 4), np.nan),
        "x_meas": np.full((n + 1, 4), np.nan),
        "u": np.full(n + 1, np.nan),
        "u_cmd": np.full(n + 1, np.nan),
        "mode": np.full(n + 1, np.nan),
        "peak": np.zeros(len(plant.kernels)),
        "error": np.full(5, np.nan),
    }
    mem = np.ascontiguousarray(memory, dtype=float).copy()
    fast = plant.fast
    status = _compiled_run_one()(
        fast._c, fast._level, compiled(kernel.law), kernel.params, mem, plant._codes, plant._P, plant._zo,
        plant._actuator, np.ascontiguousarray(s0, dtype=float), float(ts), n, int(n_sub), float(saturation),
        int(delay), np.ascontiguousarray(sensing, dtype=float), rec["x"], rec["x_meas"], rec["u"],
        rec["u_cmd"], rec["mode"], rec["peak"], rec["error"],
    )  # fmt: skip
    rec["memory"] = mem
    for k, kern in enumerate(plant.kernels):
        if kern.restore is not None:
            kern.restore(float(rec["peak"][k]))
    return int(status), rec


# ------------------------------------------------------------------ the dynamics
class FastDynamics:
    """Batched forward dynamics of a :class:`FurutaModel`, identified from and checked against Pinocchio.

    Args:
        model: the Pinocchio-backed model.
        backend: ``"auto"`` (numba if installed, else numpy), ``"numba"``, ``"numpy"`` or
            ``"pinocchio"`` (a loop over ``pinocchio.aba``; the reference).
        seed: seed of the random states of the exactness check.

    Attributes:
        model: the model.
        coefficients: the identified :class:`LumpedCoefficients`.
        max_rel_error: the largest relative error of the closed form against Pinocchio
            (``M``, ``g`` and ABA) at the check states.
        exact: ``max_rel_error <= EXACT_TOL``; otherwise every call uses Pinocchio.
        backend: the backend in use (``"pinocchio"`` when the closed form is not exact).

    Raises:
        SimulationError: ``backend="numba"`` but numba is not installed, or an unknown backend.
    """

    def __init__(self, model: FurutaModel, backend: Backend = "auto", seed: int = 12345) -> None:
        if backend not in ("auto", "numba", "numpy", "pinocchio"):
            raise SimulationError(
                f"FastDynamics backend must be 'auto', 'numba', 'numpy' or 'pinocchio', got {backend!r}"
            )
        if backend == "numba" and not has_numba():
            raise SimulationError("FastDynamics backend 'numba' needs numba: pip install numba")
        self.model = model
        self.coefficients = _fit(model)
        self._c = self.coefficients.as_array()
        self._level = self.coefficients.level
        self.max_rel_error = self._check(seed)
        self.exact = self.max_rel_error <= EXACT_TOL
        if backend == "auto":
            backend = "numba" if has_numba() else "numpy"
        if not self.exact and backend != "pinocchio":
            logger.warning(
                "%r: the lumped closed form is not exact (relative error %.3g > %.1g); using Pinocchio",
                model,
                self.max_rel_error,
                EXACT_TOL,
            )
            backend = "pinocchio"
        self.backend: Backend = backend

    def _check(self, seed: int, n: int = 64) -> float:
        """Largest relative error of ``M``, ``g`` and ABA against Pinocchio at random states."""
        rng = np.random.default_rng(seed)
        X = np.column_stack((rng.uniform(-math.pi, math.pi, (n, 2)), rng.normal(0.0, 8.0, (n, 2))))
        tau = rng.normal(0.0, 1.0, n) * max(abs(self._c[9]), abs(self._c[10]), 1e-3)
        m11, m12, m22, _, _, ga, gp = _np_terms(self._c, X[:, 0], X[:, 1], self._level)
        acc = np.column_stack(_np_acc(self._c, self._level, X, tau))
        worst = 0.0
        for i in range(n):
            M, g = mass_and_gravity(self.model, X[i, 0], X[i, 1])
            Mf = np.array([[m11[i], m12[i]], [m12[i], m22]])
            worst = max(worst, float(np.abs(Mf - M).max() / np.abs(M).max()))
            gscale = max(float(np.abs(g).max()), abs(self._c[9]) + abs(self._c[10]))
            worst = max(worst, float(np.abs(np.array([ga[i], gp[i]]) - g).max() / gscale))
            ref = self.model.aba(X[i, :2].copy(), X[i, 2:].copy(), np.array([tau[i], 0.0]))
            worst = max(worst, float(np.abs(acc[i] - ref).max() / max(np.abs(ref).max(), 1e-300)))
        return worst

    # ---------------------------------------------------------------- API
    def aba_batch(self, X: np.ndarray, tau_arm: np.ndarray | float) -> np.ndarray:
        """Joint accelerations of many states: ``X`` (N, 4), arm torques (N,) or scalar -> (N, 2)."""
        X = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype=float)))
        if X.ndim != 2 or X.shape[1] != 4:
            raise SimulationError(f"states X must have shape (N, 4), got {X.shape}")
        tau = np.ascontiguousarray(np.broadcast_to(np.asarray(tau_arm, dtype=float), (X.shape[0],)))
        if self.backend == "pinocchio":
            return self.model.aba_batch(X, tau)
        if self.backend == "numba":
            out = np.empty((X.shape[0], 2))
            _acc_batch(self._c, self._level, X, tau, out)
            return out
        return np.column_stack(_np_acc(self._c, self._level, X, tau))

    def dynamics_batch(self, X: np.ndarray, tau_arm: np.ndarray | float) -> np.ndarray:
        """State derivatives ``xdot`` of many states, (N, 4) -> (N, 4)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return np.hstack((X[:, 2:], self.aba_batch(X, tau_arm)))

    def mass_matrix_batch(self, Q: np.ndarray) -> np.ndarray:
        """``M(q)`` of many configurations, (N, 2) -> (N, 2, 2) [kg m^2]."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        m11, m12, m22, *_ = _np_terms(self._c, Q[:, 0], Q[:, 1], self._level)
        out = np.empty((Q.shape[0], 2, 2))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = m11, m12, m12, m22
        return out

    def gravity_batch(self, Q: np.ndarray) -> np.ndarray:
        """``g(q)`` of many configurations, (N, 2) -> (N, 2) [N m]."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        *_, ga, gp = _np_terms(self._c, Q[:, 0], Q[:, 1], self._level)
        return np.column_stack((np.broadcast_to(ga, gp.shape), gp))

    def rk4_step(self, X: np.ndarray, tau_arm: np.ndarray | float, h: float) -> np.ndarray:
        """One classical RK4 step of length ``h`` [s] for many states under held torques."""
        k1 = self.dynamics_batch(X, tau_arm)
        k2 = self.dynamics_batch(X + 0.5 * h * k1, tau_arm)
        k3 = self.dynamics_batch(X + 0.5 * h * k2, tau_arm)
        k4 = self.dynamics_batch(X + h * k3, tau_arm)
        out: np.ndarray = X + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return out

    def step(self, x: np.ndarray, tau_arm: float, h: float, n: int = 1) -> np.ndarray:
        """``n`` RK4 steps of length ``h`` [s] of ONE state under a held arm torque (the simulator's sample).

        With numba this is one compiled call (no Python per stage); the result equals
        :meth:`rk4_step` applied ``n`` times.
        """
        x = np.ascontiguousarray(x, dtype=float)
        if x.shape != (4,):
            raise SimulationError(f"state x must have 4 entries, got shape {x.shape}")
        if self.backend == "numba":
            out = np.empty(4)
            _step(self._c, self._level, x, float(tau_arm), float(h), int(n), out, _NO_CODES, _NO_TABLE)
            return out
        X = x.reshape(1, 4)
        for _ in range(int(n)):
            X = self.rk4_step(X, tau_arm, h)
        last: np.ndarray = X[0].copy()
        return last

    def energy_batch(self, X: np.ndarray) -> np.ndarray:
        """Total energy of many states [J], zero upright at rest (as :meth:`FurutaModel.energy`)."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        m11, m12, m22, *_ = _np_terms(self._c, X[:, 0], X[:, 1], self._level)
        va, vp = X[:, 2], X[:, 3]
        kin = 0.5 * (m11 * va * va + 2.0 * m12 * va * vp + m22 * vp * vp)
        energy: np.ndarray = (
            kin + self._potential(X[:, 0], X[:, 1]) - self._potential(np.zeros(1), np.zeros(1))
        )
        return energy

    def _potential(self, a: np.ndarray, p: np.ndarray) -> np.ndarray:
        v = self._c[9:]
        fa = (np.ones_like(a), np.cos(a), np.sin(a))
        hp = (np.ones_like(p), np.cos(p), np.sin(p))
        pot: np.ndarray = sum(v[k] * fa[i] * hp[j] for k, (i, j) in enumerate(POT_INDEX))
        return pot

    def __repr__(self) -> str:
        return f"FastDynamics({self.model!r}, backend={self.backend!r}, exact={self.exact})"


class CompiledPlant:
    """The rigid bodies and plant components as one compiled sample step (the simulator's ``step`` engine).

    Every component must have a ``kernel()`` (:class:`~furuta_pin.plant.base.ComponentKernel`);
    the step is then :meth:`Plant.advance <furuta_pin.sim.simulator.Plant.advance>` with the
    lumped closed form of ``fast`` in place of ``pinocchio.aba``: the same RK4 substeps on the
    rigid bodies, the same component torques at every stage, and the same implicit updates after
    every substep, through the components' own kernel functions (one law for both engines).

    Args:
        fast: the exact compiled dynamics of the model.
        components: the plant's components, in the plant's order.

    Raises:
        SimulationError: a component has no kernel (:func:`missing_kernel` names it first).
    """

    def __init__(self, fast: FastDynamics, components: tuple[PlantComponent, ...]) -> None:
        kernels: list[ComponentKernel] = []
        for comp in components:
            kern = _component_kernel(comp)
            if kern is None:
                raise SimulationError(f"plant component {comp.name!r} has no compiled kernel")
            kernels.append(kern)
        self.fast = fast
        self.kernels = tuple(kernels)
        width = max([1] + [k.params.size for k in kernels])
        self._codes = np.array([k.code for k in kernels], dtype=np.int64)
        self._P = np.zeros((len(kernels), width))
        for i, k in enumerate(kernels):
            self._P[i, : k.params.size] = k.params
        offsets, start = [], 4
        for comp in components:
            offsets.append(start)
            start += int(comp.n_states)
        self._zo = np.array(offsets, dtype=np.int64)
        self.n_states = start
        self._actuator = any(c.is_actuator for c in components)

    def step(self, s: np.ndarray, u: float, h: float, n: int) -> np.ndarray:
        """``n`` substeps of length ``h`` [s] of the augmented state ``s`` under the held command ``u``."""
        s = np.ascontiguousarray(s, dtype=float)
        if s.shape != (self.n_states,):
            raise SimulationError(f"plant state must have {self.n_states} entries, got shape {s.shape}")
        out = np.empty_like(s)
        peak = np.zeros(len(self.kernels))
        fast = self.fast
        _plant_step(
            fast._c, fast._level, self._codes, self._P, self._zo, self._actuator, s, float(u), float(h), int(n),
            out, peak,
        )  # fmt: skip
        for k, kern in enumerate(self.kernels):
            if kern.restore is not None:
                kern.restore(float(peak[k]))
        return out


def _component_kernel(component: PlantComponent) -> ComponentKernel | None:
    make = getattr(component, "kernel", None)
    kern: ComponentKernel | None = make() if callable(make) else None
    return kern


def missing_kernel(components: tuple[PlantComponent, ...]) -> PlantComponent | None:
    """The first component without a compiled kernel (the one that makes a run fall back), or ``None``."""
    return next((c for c in components if _component_kernel(c) is None), None)


_NO_CODES = np.zeros(0, dtype=np.int64)  # the empty component tables of the sample step (never written)
_NO_TABLE = np.zeros((0, 1))

_CACHE: weakref.WeakKeyDictionary[FurutaModel, FastDynamics] = weakref.WeakKeyDictionary()


def dynamics_for(model: FurutaModel) -> FastDynamics:
    """The model's :class:`FastDynamics` (numba when installed), identified and checked once per model."""
    fast = _CACHE.get(model)
    if fast is None:
        fast = FastDynamics(model)
        _CACHE[model] = fast
    return fast


# ------------------------------------------------------------------ rollout
def policy_from_controller(controller: object) -> Kernel:
    """The compiled law of a controller (its ``kernel()``), for :func:`rollout`.

    Raises:
        ControllerError: the controller has no kernel.
    """
    kernel = kernel_of(controller)
    if kernel is None:
        raise ControllerError(
            f"controller {getattr(controller, 'name', controller)!r} has no compiled kernel; the ones that do: "
            "state feedback (LQR family), the textbook swing-up (15.10) printed form, and a Supervisor "
            "of two of them. Use the simulator for the others"
        )
    return kernel


@dataclass(frozen=True)
class BatchResult:
    """The result of a batched closed-loop rollout.

    Attributes:
        t: sample times of the recorded rows [s], shape (R,).
        x: true states, shape (N, R, 4) (``nan`` after an error of that state).
        u: held (clipped) torques from each recorded sample [N m], shape (N, R).
        u_cmd: the controller's torques before clipping [N m], shape (N, R).
        mode_log: the kernel's mode (0 swing-up / free, 1 balance) at each recorded sample, shape (N, R).
        mode: final mode per state, shape (N,).
        target: final upright target of the pendulum per state [rad], shape (N,).
        t_catch: time of the last catch (mode 0 -> 1) per state [s], NaN if never caught, shape (N,).
        memory: the kernel's final memory per state, shape (N, M).
        status: 0 ok, 1 the controller returned a non-finite torque, 2 the state became
            non-finite (or left the angle range), per state, shape (N,).
        t_error: time of the error [s] (NaN without one), shape (N,).
        x_error: the state at which the error happened (NaN without one), shape (N, 4).
        backend: the backend that ran it.
    """

    t: np.ndarray  # [s]
    x: np.ndarray
    u: np.ndarray  # [N m]
    u_cmd: np.ndarray  # [N m]
    mode_log: np.ndarray
    mode: np.ndarray
    target: np.ndarray  # [rad]
    t_catch: np.ndarray  # [s]
    memory: np.ndarray
    status: np.ndarray
    t_error: np.ndarray  # [s]
    x_error: np.ndarray
    backend: str

    @property
    def final(self) -> np.ndarray:
        """The last recorded states, (N, 4)."""
        return self.x[:, -1]

    @property
    def failed(self) -> np.ndarray:
        """Which states ended in an error (not a controller failure: an error of the run), (N,)."""
        failed: np.ndarray = self.status != STATUS_OK
        return failed

    def error_message(self, i: int, X0: np.ndarray | None = None) -> str:
        """One line describing the error of state ``i`` (its time and state)."""
        start = "" if X0 is None else f"from X0[{i}] = {np.asarray(X0)[i].tolist()}: "
        return (
            f"rollout {start}{_STATUS_TEXT.get(int(self.status[i]), 'ok')} at t = {self.t_error[i]:.4f} s, "
            f"state x = {self.x_error[i].tolist()}"
        )


def _check_rollout_args(
    X0: np.ndarray, ts: float, duration: float, substep: float | None, saturation: float
) -> tuple[np.ndarray, float]:
    X0 = np.ascontiguousarray(np.atleast_2d(np.asarray(X0, dtype=float)))
    if X0.ndim != 2 or X0.shape[1] != 4 or not np.all(np.isfinite(X0)):
        raise SimulationError(f"initial states X0 must be finite with shape (N, 4), got shape {X0.shape}")
    for name, value in (("ts", ts), ("duration", duration)):
        require_number(f"rollout '{name}' [s]", value, error=SimulationError)
    substep = ts if substep is None else substep
    if not (isinstance(substep, (int, float)) and 0 < substep <= ts * (1 + 1e-9)):
        raise SimulationError(f"rollout 'substep' must be in (0, ts] [s], got {substep!r}")
    if not (saturation > 0 and not math.isnan(saturation)):
        raise SimulationError(f"rollout 'saturation' must be > 0 N m (math.inf for none), got {saturation!r}")
    return X0, float(substep)


def rollout(
    fast: FastDynamics,
    controller: object,
    X0: np.ndarray,
    *,
    ts: float,
    duration: float,
    substep: float | None = None,
    saturation: float = math.inf,
    record_every: int | None = None,
    memory: np.ndarray | None = None,
    on_error: OnError = "raise",
) -> BatchResult:
    """The sampled closed loop for many initial states at once.

    Per sample ``k``: the law sees the true state at ``t = k ts``, its torque is
    clipped to ``|u| <= saturation`` and held over ``[t, t + ts)``, during which the
    plant takes ``ceil(ts / substep)`` RK4 steps. This is the loop of
    :class:`furuta_pin.sim.simulator.Simulator` with exact sensors and no delay.

    Args:
        fast: the batched dynamics.
        controller: a :class:`~furuta_pin.controllers.kernel.Kernel`, or a controller with a
            ``kernel()`` (:func:`policy_from_controller`).
        X0: initial states, (N, 4).
        ts: control sample period [s].
        duration: simulated time [s]; ``round(duration / ts)`` samples.
        substep: largest RK4 step [s] (default ``ts``).
        saturation: torque limit [N m].
        record_every: keep every k-th sample, and the last (default: only the first and the last).
        memory: the kernel's initial memory, (M,) for every state or (N, M) (default: a fresh one).
        on_error: ``"raise"`` the first error of a state as an exception, or ``"report"`` it in
            :attr:`BatchResult.status` (a sweep reports it with its state and counts it apart).

    Returns:
        The :class:`BatchResult`.

    Raises:
        SimulationError: bad arguments; with ``on_error="raise"``, a state became non-finite.
        ControllerError: the controller has no kernel; with ``on_error="raise"``, its law returned a
            non-finite torque (the (15.10) denominator at or below zero).
    """
    kernel = policy_from_controller(controller)
    X0, substep = _check_rollout_args(X0, ts, duration, substep, saturation)
    if on_error not in ("raise", "report"):
        raise SimulationError(f"rollout 'on_error' must be 'raise' or 'report', got {on_error!r}")
    n = max(1, int(round(duration / ts)))
    m = max(1, math.ceil(ts / substep - 1e-9))
    every = n if record_every is None else int(record_every)
    if every < 1:
        raise SimulationError(f"rollout 'record_every' must be a whole number >= 1, got {record_every!r}")
    ks = np.unique(np.append(np.arange(0, n + 1, every), n))  # the recorded samples, the last one always
    N, R = X0.shape[0], ks.size
    mem0 = kernel.initial() if memory is None else np.asarray(memory, dtype=float)
    MEM = np.ascontiguousarray(np.broadcast_to(mem0, (N, mem0.shape[-1])), dtype=float).copy()
    traj = np.empty((N, R, 4))
    U, CMD, MODE = np.empty((N, R)), np.empty((N, R)), np.empty((N, R))
    status = np.zeros(N, dtype=np.int64)
    t_err = np.full(N, np.nan)
    X_err = np.full((N, 4), np.nan)
    lim = float(saturation)
    if fast.backend == "numba":
        _compiled_rollout()(
            fast._c, fast._level, compiled(kernel.law), kernel.params, X0, float(ts), n, m, lim, every,
            traj, U, CMD, MODE, MEM, status, X_err, t_err,
        )  # fmt: skip
        backend = "numba"
    else:
        _python_rollout(
            fast, kernel, X0, float(ts), n, m, lim, every, traj, U, CMD, MODE, MEM, status, X_err, t_err
        )
        backend = fast.backend
    result = BatchResult(
        t=ts * ks,
        x=traj,
        u=U,
        u_cmd=CMD,
        mode_log=MODE,
        mode=MEM[:, MEM_MODE].astype(np.int64),
        target=MEM[:, 1].copy(),
        t_catch=MEM[:, MEM_T_CATCH].copy(),
        memory=MEM,
        status=status,
        t_error=t_err,
        x_error=X_err,
        backend=backend,
    )
    if on_error == "raise" and np.any(status):
        bad = int(np.argmax(status != 0))
        error = ControllerError if status[bad] == STATUS_TORQUE else SimulationError
        raise error(result.error_message(bad, X0) + f" (controller {kernel.name!r})")
    return result


def _python_rollout(
    fast: FastDynamics,
    kernel: Kernel,
    X0: np.ndarray,
    ts: float,
    n: int,
    m: int,
    lim: float,
    every: int,
    traj: np.ndarray,
    U: np.ndarray,
    CMD: np.ndarray,
    MODE: np.ndarray,
    MEM: np.ndarray,
    status: np.ndarray,
    X_err: np.ndarray,
    t_err: np.ndarray,
) -> None:
    """The loop of :func:`_rollout` with the law called from Python and the dynamics vectorised by numpy."""
    h = ts / m
    X = X0.copy()
    N = X.shape[0]
    u = np.zeros(N)
    cmd = np.zeros(N)
    r = 0
    for k in range(n + 1):
        t = k * ts
        for i in range(N):
            if status[i]:
                u[i] = cmd[i] = 0.0
                continue
            cmd[i] = kernel.law(kernel.params, MEM[i], t, X[i, 0], X[i, 1], X[i, 2], X[i, 3])
            if not math.isfinite(cmd[i]):
                status[i], t_err[i], X_err[i] = STATUS_TORQUE, t, X[i]
                u[i] = 0.0
            else:
                u[i] = min(max(cmd[i], -lim), lim)
        if k % every == 0 or k == n:
            bad = status != 0
            traj[:, r], U[:, r], CMD[:, r], MODE[:, r] = X, u, cmd, MEM[:, MEM_MODE]
            traj[bad, r], U[bad, r], CMD[bad, r], MODE[bad, r] = np.nan, np.nan, np.nan, np.nan
            r += 1
        if k == n:
            break
        before = X.copy()
        for _ in range(m):
            X = fast.rk4_step(X, u, h)
        ok = np.all(np.isfinite(X), axis=1) & (np.abs(X[:, :2]) < ANGLE_LIMIT).all(axis=1)
        new = (~ok) & (status == 0)
        status[new], t_err[new], X_err[new] = STATUS_STATE, t, before[new]
