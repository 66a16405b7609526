"""The supervisor: swing up, then catch with a stabiliser (Hernández-Guzmán sections 15.7, 15.10).

Each sample the supervisor picks the upright target ``theta1d`` as the multiple
of ``2 pi`` nearest the (unwrapped) pendulum angle, so the catch works however
many turns the pendulum has made. (The C++ listing's ``if (theta1 < pi)
theta1d = 0 else theta1d = 6.2832`` is the same rule on ``[0, 2 pi + pi)`` only.)

The catch test is one of

* ``"simulation"`` (Fig. 15.8): ``sqrt(3 (theta1 - theta1d)^2 + 0.1 dtheta1^2) < 0.2``;
* ``"experiment"`` (C++ listing, section 15.10): ``3 (theta1 - theta1d)^2 + dtheta1^2 < 0.05``;
* a :class:`CatchRegion` ``|theta1 - theta1d| < angle`` and ``|dtheta1| < rate`` (and
  optionally ``|dtheta0| < arm_rate``): a window sized to the stabiliser's region of
  attraction rather than to the textbook's energy band (``"region"`` is
  :data:`DEFAULT_REGION`, 0.3 rad and 4 rad/s, used by the ``textbook_window``, ``astrom``
  and ``speed_gradient`` entries of the registry; see ``docs/simulation.md``). Acosta
  (section 3.1) notes that "the arm speed must be low for the success of any
  stabiliser at the switching time"; ``arm_rate`` makes that a condition.

The textbook tests are small: ``sqrt(3 e^2 + 0.1 de^2) < 0.2`` at ``e = 0`` needs
``|de| < 0.63`` rad/s, i.e. the pendulum energy within ``J de^2 / 2 ~ 1.1e-4`` J of the
upright's on the textbook rig, below the energy error of a 10 ms backward-difference rate.

Once caught, the supervisor stays in balance mode (the C++ ``cambio`` latch)
with ``theta1d`` frozen. With ``fallback`` set to an angle [rad], it returns to
swing-up if ``|theta1 - theta1d|`` exceeds it (off by default, as in the C++).

The stabiliser receives the state with ``theta1d`` subtracted from the pendulum
angle (a state about the upright ``0``); the arm angle is passed unchanged, or, with
``arm_reference="catch"``, relative to the arm angle at the catch.

The rig's own catch region (:func:`lyapunov_region`, the default run's) is a level set of the
Lyapunov function ``x' P x`` of the stabiliser's *sampled* closed loop at the run's period,
on which ``V`` decreases over one sample of the nonlinear, torque-limited plant at seeded states; :class:`LyapunovRegion` is its slice at a zero arm error.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.linalg as sla

from furuta_pin.controllers.acceleration_lqr import acc_dlqr_law
from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.kernel import (
    MEM_ARM_TARGET,
    MEM_MODE,
    MEM_T_CATCH,
    MEM_TARGET,
    N_MEM,
    Kernel,
    compile_composed,
    has_numba,
    initial_memory,
    kernel_of,
    njit,
)
from furuta_pin.controllers.lumped import model_block, model_terms
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.integrate import rk4_step
from furuta_pin.model.linear import linearise, zoh
from furuta_pin.validate import require_number

__all__ = [
    "CATCH_TESTS",
    "DEFAULT_REGION",
    "CatchRegion",
    "LyapunovRegion",
    "Supervisor",
    "catch_kernel",
    "catch_test",
    "lyapunov_region",
    "nearest_upright",
    "supervise",
    "supervisor_law",
]

logger = logging.getLogger(__name__)

CatchName = Literal["simulation", "experiment", "region"]
TWO_PI = 2.0 * math.pi


def nearest_upright(theta_pend: float) -> float:
    """The multiple of 2 pi nearest the unwrapped pendulum angle [rad]."""
    return TWO_PI * math.floor(theta_pend / TWO_PI + 0.5)


# The switching parameters of the kernels: (test, angle, rate, arm_rate, fallback, arm reference at
# the catch (1) or zero (0), Lyapunov level, P (3 x 3, row-major)); test 0: Fig. 15.8, 1: the C++
# listing, 2: a CatchRegion window, 3: a LyapunovRegion.
_SIMULATION, _EXPERIMENT, _WINDOW, _LYAPUNOV = 0.0, 1.0, 2.0, 3.0
N_SWITCH = 16


@njit
def catch_kernel(prm: np.ndarray, e: float, de: float, arm: float) -> bool:
    """The catch test of the switching parameters ``prm`` on ``e`` [rad], ``de`` and ``arm`` [rad/s].

    ``e`` is the pendulum error, ``de`` its rate, ``arm`` the arm rate.
    Fig. 15.8 ``sqrt(3 e^2 + 0.1 de^2) < 0.2``; the C++ listing (section 15.10) ``3 e^2 + de^2 < 0.05``;
    the window ``|e| < angle``, ``|de| < rate``, ``|arm| < arm_rate``; the Lyapunov region
    ``z' P z < level`` with ``z = (e, arm, de)``.
    """
    kind = prm[0]
    if kind == 0.0:
        return math.sqrt(3.0 * e * e + 0.1 * de * de) < 0.2
    if kind == 1.0:
        return 3.0 * e * e + de * de < 0.05
    if kind == 2.0:
        inside: bool = abs(e) < prm[1] and abs(de) < prm[2] and abs(arm) < prm[3]
        return inside
    z0, z1, z2 = e, arm, de
    v = (
        z0 * (prm[7] * z0 + prm[8] * z1 + prm[9] * z2)
        + z1 * (prm[10] * z0 + prm[11] * z1 + prm[12] * z2)
        + z2 * (prm[13] * z0 + prm[14] * z1 + prm[15] * z2)
    )
    below: bool = v < prm[6]
    return below


@njit
def supervise(prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float) -> int:
    """One sample of the supervisor's switching on the memory ``mem`` (see :mod:`.kernel`).

    Returns 1 if the pendulum fell (back to swing-up), 2 if it was caught, 3 both, 0 neither.
    """
    event = 0
    if mem[MEM_MODE] == 1.0 and prm[4] > 0.0 and abs(p - mem[MEM_TARGET]) > prm[4]:
        mem[MEM_MODE] = 0.0
        event += 1
    if mem[MEM_MODE] == 0.0:
        target = TWO_PI * math.floor(p / TWO_PI + 0.5)
        if catch_kernel(prm, p - target, vp, va):
            mem[MEM_MODE] = 1.0
            mem[MEM_TARGET] = target
            mem[MEM_ARM_TARGET] = a if prm[5] == 1.0 else 0.0
            mem[MEM_T_CATCH] = t
            event += 2
    return event


def _switch_vector(kind: float, fallback: float | None, arm_catch: bool, test: object = None) -> np.ndarray:
    """The switching parameters (see above) of a catch test."""
    prm = np.zeros(N_SWITCH)
    prm[0] = kind
    prm[4] = 0.0 if fallback is None else fallback
    prm[5] = 1.0 if arm_catch else 0.0
    if isinstance(test, CatchRegion):
        prm[1:4] = (test.angle, test.rate, test.arm_rate)
    elif isinstance(test, LyapunovRegion):
        prm[6] = test.level
        prm[7:16] = np.asarray(test.P, dtype=float).reshape(9)
    return prm


#: A kernel law ``law(prm, mem, t, a, p, da, dp) -> u`` (see :mod:`.kernel`).
Law = Callable[..., float]

_COMPOSED: dict[tuple[Law, Law], Law] = {}


def supervisor_law(swing: Law, stabiliser: Law) -> Law:
    """The supervisor's kernel composed of two kernels (compiled once per pair); the stabiliser is stateless.

    Its parameters are ``(switching (N_SWITCH), n, swing params (n), m, swing reset memory (m),
    stabiliser params)``: the swing-up's own memory (an energy integral) sits after the shared slots,
    ``mem[N_MEM:N_MEM + m]``, and is set back to its reset values when the pendulum falls, as
    :class:`Supervisor` resets the swing-up. The stabiliser sees the state minus the caught upright
    and arm reference, as :class:`Supervisor`.
    """
    key = (swing, stabiliser)
    if key not in _COMPOSED:

        def law(
            prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
        ) -> float:
            event = supervise(prm, mem, t, a, p, va, vp)
            n = int(prm[N_SWITCH])
            start = N_SWITCH + 2 + n
            m = int(prm[start - 1])
            if event & 1:
                for i in range(m):
                    mem[N_MEM + i] = prm[start + i]
            if mem[MEM_MODE] == 1.0:
                rest = prm[start + m :]
                return stabiliser(rest, mem, t, a - mem[MEM_ARM_TARGET], p - mem[MEM_TARGET], va, vp)
            return swing(prm[N_SWITCH + 1 : N_SWITCH + 1 + n], mem, t, a, p, va, vp)

        _COMPOSED[key] = compile_composed(law)
    return _COMPOSED[key]


def _simulation(e: float, de: float) -> bool:
    return bool(catch_kernel(_switch_vector(_SIMULATION, None, False), e, de, 0.0))


def _experiment(e: float, de: float) -> bool:
    return bool(catch_kernel(_switch_vector(_EXPERIMENT, None, False), e, de, 0.0))


@dataclass(frozen=True)
class CatchRegion:
    """The catch window ``|e| < angle`` and ``|de| < rate`` on the pendulum error ``e``.

    Attributes:
        angle: largest pendulum error at the catch [rad].
        rate: largest pendulum rate at the catch [rad/s].
        arm_rate: largest arm rate at the catch [rad/s] (``math.inf``: no condition).
    """

    angle: float = 0.3  # [rad]
    rate: float = 4.0  # [rad/s]
    arm_rate: float = math.inf  # [rad/s]

    def __post_init__(self) -> None:
        for name in ("angle", "rate"):
            require_number(f"CatchRegion field '{name}'", getattr(self, name), error=ControllerError)
        if not (isinstance(self.arm_rate, (int, float)) and self.arm_rate > 0):
            raise ControllerError(
                f"CatchRegion field 'arm_rate' must be > 0 rad/s (inf for none), got {self.arm_rate!r}"
            )

    def __call__(self, e: float, de: float, arm_rate: float = 0.0) -> bool:
        """Whether the pendulum error ``e``, its rate ``de`` and the arm rate are inside the window."""
        return bool(catch_kernel(_switch_vector(_WINDOW, None, False, self), e, de, arm_rate))


#: The catch window (0.3 rad, 4 rad/s) of the registry's ``textbook_window``, ``astrom`` and
#: ``speed_gradient`` entries (docs/simulation.md: 100 % of the default grid for ``textbook_window``).
DEFAULT_REGION = CatchRegion(0.3, 4.0)

CATCH_TESTS: dict[str, Callable[[float, float], bool]] = {
    "simulation": _simulation,
    "experiment": _experiment,
    "region": DEFAULT_REGION,
}


@dataclass(frozen=True)
class LyapunovRegion:
    """The catch region ``V(z) = z' P z < level`` of a stabiliser's sampled closed loop.

    ``z = (e, dtheta_arm, e')``: the pendulum error, the arm rate and the pendulum rate,
    with the arm error zero (the supervisor then regulates the arm to its angle at the
    catch, ``arm_reference="catch"``). ``P`` is the 3 x 3 slice of the 4 x 4 Lyapunov matrix
    at the arm-angle coordinate, so the region is the slice of a verified level set
    (:func:`lyapunov_region`).

    Attributes:
        P: the 3 x 3 slice, rows and columns ``(theta_pend, dtheta_arm, dtheta_pend)``.
        level: the catch level (a fraction :attr:`margin` of the verified level).
        verified: the verified level ``c``: every sampled state of ``{x' P4 x <= c}`` is brought
            into the one-sample level (a sampled region-of-attraction estimate) [-].
        margin: ``level / verified``, room for the measurement error at the catch [-].
        one_sample: the level on which ``V`` decreases over one sample at every sampled state [-]
            (``None``: the same as ``verified``, no growth asked).
    """

    P: np.ndarray = field(compare=False)
    level: float
    verified: float
    margin: float
    one_sample: float | None = None

    def __call__(self, e: float, de: float, arm_rate: float = 0.0) -> bool:
        """Whether the pendulum error ``e``, its rate ``de`` and the arm rate are inside."""
        return bool(catch_kernel(_switch_vector(_LYAPUNOV, None, False, self), e, de, arm_rate))

    def half_widths(self) -> tuple[float, float, float]:
        """The largest ``|e|`` [rad], ``|dtheta_arm|`` and ``|de|`` [rad/s] in the region."""
        w = np.sqrt(self.level * np.diag(np.linalg.inv(self.P)))
        return float(w[0]), float(w[1]), float(w[2])

    def energy_band(self, mgl: float, m22: float) -> tuple[float, float]:
        """The lowest and highest pendulum energy [J] in the region with the arm at rest.

        On the slice ``dtheta_arm = 0`` the energy near the upright is the quadratic form
        ``E = (M22 de^2 - m1 g l1 e^2) / 2``; its extremes over ``{z' P z <= level}`` are ``level``
        times the extreme generalised eigenvalues of ``(H, P_slice)``, ``H = diag(-m1 g l1, M22) / 2``.
        The band is narrow along the pendulum's stable manifold ``de = -w0 e``, where the
        region is longest.

        Args:
            mgl: ``m1 g l1`` [N m].
            m22: ``M22`` [kg m^2].
        """
        idx = [0, 2]
        lam = sla.eigh(np.diag([-mgl, m22]) / 2.0, self.P[np.ix_(idx, idx)], eigvals_only=True)
        return float(self.level * lam[0]), float(self.level * lam[-1])

    def rate_at_upright(self) -> float:
        """The largest ``|de|`` at ``e = 0`` with the arm at rest [rad/s]."""
        return float(math.sqrt(self.level / self.P[2, 2]))


def _sample_ellipsoid(P: np.ndarray, level: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` points of ``{x' P x <= level}``: half on its surface, half inside (radius ``u^(1/4)``)."""
    dim = P.shape[0]
    d = rng.normal(size=(n, dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = np.ones(n)
    r[n // 2 :] = rng.random(n - n // 2) ** (1.0 / dim)
    L = np.linalg.cholesky(P)  # P = L L', x = sqrt(level) L'^-1 (r d) has x' P x = level r^2
    x: np.ndarray = math.sqrt(level) * np.linalg.solve(L.T, (d * r[:, None]).T).T
    return x


def lyapunov_region(
    model: FurutaModel,
    K: np.ndarray,
    ts: float,
    torque_limit: float = math.inf,
    *,
    weight: np.ndarray | None = None,
    linear: tuple[np.ndarray, np.ndarray] | None = None,
    law: Callable[[np.ndarray], float] | None = None,
    substep: float = 1e-3,
    samples: int = 300,
    margin: float = 0.5,
    max_angle: float = 1.0,
    seed: int = 0,
    settle: tuple[np.ndarray, float] | None = None,
) -> LyapunovRegion:
    """A catch region for ``u = -K x`` at sample period ``ts``: a verified level set of ``V = x' P x``.

    1. ``P`` solves the discrete Lyapunov equation ``Acl' P Acl - P = -W`` of the sampled
       linear closed loop ``Acl = Ad - Bd K`` (zero-order hold of the upright linearisation),
       with ``W = weight`` (default the identity; an LQR passes its ``Q + K' R K``, for which
       ``P`` is the Riccati solution).
    2. The level starts at the largest ``c`` with ``|theta_pend| <= max_angle`` on ``{x' P x <= c}``.
    3. Sampled check on the nonlinear plant: ``samples`` seeded states of the level set (half on
       its surface) are advanced one sample (RK4, substeps ``<= substep``, the torque clipped to
       ``torque_limit``); while ``V`` fails to decrease at any of them, ``c`` shrinks by 0.8. The
       set is therefore a sampled estimate of a region of attraction of the saturated loop (the
       linear bound ``c <= u_max^2 / (K P^-1 K')``, inside which the torque never saturates, is
       far smaller on the torque-limited rigs). With ``settle`` (an acceleration DLQR, below) the check
       runs on its compiled law and the lumped closed form (:mod:`.lumped`, Pinocchio to 1e-11).

    4. With ``settle = (K, horizon)``, the gain of an acceleration DLQR and a horizon [s], the
       level grows by :data:`GROWTH_STEP` while every seeded state on the larger level's surface
       is brought into the one-sample level of step 3 within the horizon by the sampled,
       torque-limited nonlinear loop (:func:`_grown_level`): a sampled region-of-attraction
       estimate. The one-sample check keeps ``V`` decreasing inside; the growth admits states
       whose ``V`` first rises (a pendulum approaching the top with the arm still turning) and
       that the stabiliser still brings in. It is an estimate from samples, not a proof.

    The catch level is ``margin * c``: a state measured inside it (quantised angles, estimated
    rates) is still inside the verified set.

    A law on another input than the torque (the arm acceleration of
    :class:`~furuta_pin.controllers.acceleration_lqr.AccelerationDLQR`) passes ``linear``, the
    ``(A, B)`` its gain ``K`` acts on, and ``law``, its torque at a state; step 3 then applies
    ``law(x)``, clipped, to the nonlinear plant.

    Raises:
        ControllerError: the sampled linear closed loop is not stable, or no level passes the check.
    """
    K = np.asarray(K, dtype=float).reshape(1, 4)
    A, B = linearise(model) if linear is None else linear
    Ad, Bd = zoh(A, B, ts)
    Acl = Ad - Bd @ K
    rho = float(np.max(np.abs(np.linalg.eigvals(Acl))))
    if rho >= 1.0:
        raise ControllerError(
            f"the stabiliser's sampled closed loop at ts = {ts:g} s is unstable (spectral radius {rho:.4g})"
        )
    W = np.eye(4) if weight is None else np.asarray(weight, dtype=float)
    P = sla.solve_discrete_lyapunov(Acl.T, W)
    P = 0.5 * (P + P.T)
    Pinv = np.linalg.inv(P)
    level = max_angle**2 / Pinv[1, 1]
    m = max(1, math.ceil(ts / substep - 1e-9))
    h = ts / m
    rng = np.random.default_rng(seed)
    compiled = None if settle is None else _compiled_law(model, settle[0])
    for _ in range(60):
        X = _sample_ellipsoid(P, level, samples, rng)
        if compiled is not None:
            ok = bool(_decrease_all(compiled, X, P, torque_limit, h, m))
        else:
            ok = _decreases(model, K, P, X, torque_limit, h, m, law)
        if ok:
            break
        level *= 0.8
    else:
        raise ControllerError(
            f"no level set of the stabiliser's Lyapunov function passed the check at ts = {ts:g} s"
        )
    verified = level
    if settle is not None:
        level = _grown_level(model, P, level, max_angle, ts, torque_limit, m, h, settle, samples, rng)
    keep = [1, 2, 3]
    return LyapunovRegion(P[np.ix_(keep, keep)].copy(), margin * level, level, margin, verified)


#: The growth factor of one step of the sampled region-of-attraction estimate [-].
GROWTH_STEP = 1.25

#: The most steps of growth (``GROWTH_STEP ** 14`` = 23 times the one-sample verified level).
GROWTH_STEPS = 14


def _grown_level(
    model: FurutaModel,
    P: np.ndarray,
    level: float,
    max_angle: float,
    ts: float,
    limit: float,
    m: int,
    h: float,
    settle: tuple[np.ndarray, float],
    samples: int,
    rng: np.random.Generator,
) -> float:
    """The largest level ``GROWTH_STEP^k level`` from which every sampled state settles into ``{V < level}``.

    ``settle`` is the arm-acceleration gain of an
    :class:`~furuta_pin.controllers.acceleration_lqr.AccelerationDLQR` (run as its compiled law,
    the linearising torque) and the horizon [s]. Each candidate level's surface is
    sampled (``samples`` seeded states) and every state is run through the sampled, torque-limited
    nonlinear closed loop (the model's lumped closed form, :mod:`.lumped`, RK4 substeps ``h``); the
    growth stops at the first level with a state that does not enter the one-sample verified set
    ``{V < level}`` within the horizon, or whose pendulum half-width would exceed ``max_angle``.
    Without a compiled closed form (:func:`~.lumped.model_block` ``None``, or no numba) the level is
    returned unchanged.
    """
    gain, horizon = settle
    prm = _compiled_law(model, gain)
    if prm is None:
        return level
    Pinv11 = float(np.linalg.inv(P)[1, 1])
    steps = max(1, math.ceil(horizon / ts))
    grown = level
    for _ in range(GROWTH_STEPS):
        candidate = grown * GROWTH_STEP
        if candidate * Pinv11 > max_angle**2:
            break
        X = _sample_ellipsoid(P, candidate, 2 * samples, rng)[:samples]  # the surface half
        if not _settle_all(prm, X, P, level, limit, h, m, steps):
            break
        grown = candidate
    return grown


def _compiled_law(model: FurutaModel, gain: np.ndarray) -> np.ndarray | None:
    """The parameters of :func:`~.acceleration_lqr.acc_dlqr_law` for ``gain`` (``None``: no compiled closed form)."""
    block = model_block(model)
    if block is None or not has_numba():
        return None
    return np.ascontiguousarray(np.append(block, np.asarray(gain, dtype=float).reshape(4)))


@njit
def _rk4_held(prm: np.ndarray, s: np.ndarray, u: float, h: float, m: int) -> np.ndarray:
    """``m`` RK4 steps of ``h`` [s] of the lumped closed form under the held torque ``u`` [N m]."""
    for _ in range(m):
        k1 = _lumped_rates(prm, s, u)
        k2 = _lumped_rates(prm, s + 0.5 * h * k1, u)
        k3 = _lumped_rates(prm, s + 0.5 * h * k2, u)
        k4 = _lumped_rates(prm, s + h * k3, u)
        s = s + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return s


@njit
def _decrease_all(prm: np.ndarray, X: np.ndarray, P: np.ndarray, limit: float, h: float, m: int) -> bool:
    """:func:`_decreases` for :func:`~.acceleration_lqr.acc_dlqr_law` on ``prm``, on the lumped closed form."""
    mem = np.zeros(N_MEM)  # the law is stateless
    for i in range(X.shape[0]):
        x = X[i].copy()
        u = min(max(acc_dlqr_law(prm, mem, 0.0, x[0], x[1], x[2], x[3]), -limit), limit)
        s = _rk4_held(prm, x, u, h, m)
        if not s @ P @ s < x @ P @ x:
            return False
    return True


@njit
def _lumped_rates(block: np.ndarray, s: np.ndarray, u: float) -> np.ndarray:
    """``(da, dp, dda, ddp)`` of the lumped closed form ``block[:N_MODEL]`` at ``s`` under the arm torque ``u`` [N m]."""
    m11, m12, m22, h1, h2 = model_terms(block, s[0], s[1], s[2], s[3])[:5]
    det = m11 * m22 - m12 * m12
    r1, r2 = u - h1, -h2
    out = np.empty(4)
    out[0], out[1] = s[2], s[3]
    out[2] = (m22 * r1 - m12 * r2) / det
    out[3] = (m11 * r2 - m12 * r1) / det
    return out


@njit
def _settle_all(
    prm: np.ndarray,
    X: np.ndarray,
    P: np.ndarray,
    target: float,
    limit: float,
    h: float,
    m: int,
    steps: int,
) -> bool:
    """Whether every row of ``X`` enters ``{x' P x < target}`` within ``steps`` held samples.

    The law is :func:`~.acceleration_lqr.acc_dlqr_law` on ``prm`` (the model block, then the gain).
    """
    mem = np.zeros(N_MEM)  # the law is stateless
    for i in range(X.shape[0]):
        s = X[i].copy()
        ok = False
        for _k in range(steps):
            u = acc_dlqr_law(prm, mem, 0.0, s[0], s[1], s[2], s[3])
            u = min(max(u, -limit), limit)
            s = _rk4_held(prm, s, u, h, m)
            v = s @ P @ s
            if v < target:
                ok = True
                break
            if not v < 1e3 * target:  # diverged (or nan)
                break
        if not ok:
            return False
    return True


def _decreases(
    model: FurutaModel,
    K: np.ndarray,
    P: np.ndarray,
    X: np.ndarray,
    limit: float,
    h: float,
    m: int,
    law: Callable[[np.ndarray], float] | None = None,
) -> bool:
    """Whether ``V(x_next) < V(x)`` for every row of ``X`` over one held sample (torque ``law``, else ``-K x``)."""
    k = K.reshape(-1)
    for x in X:
        u = min(max(-float(k @ x) if law is None else law(x), -limit), limit)

        def f(s: np.ndarray, u: float = u) -> np.ndarray:
            return model.dynamics(s, u)

        s = x.copy()
        for _ in range(m):
            s = rk4_step(f, s, h)
        if not float(s @ P @ s) < float(x @ P @ x):
            return False
    return True


def catch_test(name: str, error: float, rate: float) -> bool:
    """Evaluate the named catch condition on the pendulum error [rad] and rate [rad/s]."""
    try:
        return bool(CATCH_TESTS[name](error, rate))
    except KeyError:
        raise ControllerError(f"unknown catch test {name!r}; valid: {', '.join(CATCH_TESTS)}") from None


class Supervisor(Controller):
    """Swing-up until the catch condition holds, then the stabiliser.

    Args:
        swing_up: the swing-up law (sees the raw measured state).
        stabiliser: the balancing law (sees the state about ``theta1d``).
        catch: ``"simulation"``, ``"experiment"``, ``"region"``, a :class:`CatchRegion` or a
            :class:`LyapunovRegion`.
        fallback: return to swing-up beyond this pendulum error [rad]; ``None`` latches.
        name: a label.
        arm_reference: ``"zero"``: the stabiliser regulates the arm to 0 (the textbook's);
            ``"catch"``: to the arm angle at the catch (the region of a :class:`LyapunovRegion`
            assumes a zero arm error at the catch).

    Attributes:
        theta1d: the upright target chosen at the catch [rad] (``None`` before).
        theta0d: the arm reference of the stabiliser [rad] (0, or the arm angle at the catch).
        t_catch: the time of the (last) catch [s] (``None`` before).
    """

    theta1d: float | None
    t_catch: float | None

    def __init__(
        self,
        swing_up: Controller,
        stabiliser: Controller,
        catch: CatchName | CatchRegion | LyapunovRegion = "simulation",
        fallback: float | None = None,
        name: str = "supervisor",
        arm_reference: Literal["zero", "catch"] = "zero",
    ) -> None:
        if arm_reference not in ("zero", "catch"):
            raise ControllerError(
                f"Supervisor 'arm_reference' must be 'zero' or 'catch', got {arm_reference!r}"
            )
        self.arm_reference = arm_reference
        self._test: CatchRegion | LyapunovRegion | Callable[[float, float], bool]
        if isinstance(catch, (CatchRegion, LyapunovRegion)):
            self._test = catch
        elif isinstance(catch, str) and catch in CATCH_TESTS:
            self._test = CATCH_TESTS[catch]
        else:
            raise ControllerError(
                f"unknown catch test {catch!r}; valid: {', '.join(CATCH_TESTS)} or a CatchRegion"
            )
        if fallback is not None and not (math.isfinite(fallback) and fallback > 0):
            raise ControllerError(f"Supervisor 'fallback' must be an angle > 0 rad or None, got {fallback!r}")
        self.swing_up = swing_up
        self.stabiliser = stabiliser
        self.catch = catch
        self.fallback = fallback
        self.name = name
        self.reset()

    def _caught(self, e: float, de: float, arm_rate: float) -> bool:
        return bool(catch_kernel(self._switch_params(), e, de, arm_rate))

    def _switch_params(self) -> np.ndarray:
        """The switching parameters of :func:`supervise` (cached while the settings stay)."""
        key = (self._test, self.catch, self.fallback, self.arm_reference)
        cached = getattr(self, "_switch_cache", None)
        if cached is not None and cached[0] == key:
            prm_cached: np.ndarray = cached[1]
            return prm_cached
        if isinstance(self._test, CatchRegion):
            kind = _WINDOW
        elif isinstance(self._test, LyapunovRegion):
            kind = _LYAPUNOV
        else:
            kind = _SIMULATION if self.catch == "simulation" else _EXPERIMENT
        prm = _switch_vector(kind, self.fallback, self.arm_reference == "catch", self._test)
        self._switch_cache = (key, prm)
        return prm

    def _memory(self) -> np.ndarray:
        """The switching state as a kernel memory vector."""
        return np.array(
            (
                1.0 if self.balancing else 0.0,
                0.0 if self.theta1d is None else self.theta1d,
                math.nan if self.t_catch is None else self.t_catch,
                self.theta0d,
            )
        )

    def _restore(self, mem: np.ndarray) -> None:
        """Take the switching state from a kernel memory vector."""
        self.balancing = bool(mem[MEM_MODE] == 1.0)
        caught = not math.isnan(mem[MEM_T_CATCH])
        self.theta1d = float(mem[MEM_TARGET]) if caught else None
        self.theta0d = float(mem[MEM_ARM_TARGET])
        self.t_catch = float(mem[MEM_T_CATCH]) if caught else None

    def kernel(self) -> Kernel | None:
        """The supervisor as one compiled kernel (``None`` unless both laws have kernels, the stabiliser stateless).

        The swing-up's own memory follows the shared slots; a fall sets it back to the swing-up
        kernel's memory after a reset (:meth:`Kernel.after_reset`).
        """
        sw, st = kernel_of(self.swing_up), kernel_of(self.stabiliser)
        if sw is None or st is None or st.restore is not None:
            return None
        own = sw.initial()[N_MEM:]
        fresh = sw.after_reset()[N_MEM:]
        if fresh.size != own.size:
            raise ControllerError(
                f"kernel {sw.name!r}: its memory after a reset has {fresh.size} own slots, not {own.size}"
            )
        prm = np.concatenate(
            (self._switch_params(), [float(sw.params.size)], sw.params, [float(own.size)], fresh, st.params)
        )
        restore_swing = sw.restore

        def restore(mem: np.ndarray) -> None:
            self._restore(mem)
            if restore_swing is not None:
                restore_swing(mem)

        return Kernel(
            supervisor_law(sw.law, st.law),
            prm,
            ("swing_up", "balance"),
            restore=restore,
            name=self.name,
            memory=np.concatenate((initial_memory(), own)),
        )

    def reset(self) -> None:
        """Start in swing-up mode."""
        self.balancing = False
        self.theta1d = None
        self.theta0d = 0.0
        self.t_catch = None
        self.swing_up.reset()
        self.stabiliser.reset()

    @property
    def mode(self) -> str:
        """``"balance"`` after the catch, ``"swing_up"`` before."""
        return "balance" if self.balancing else "swing_up"

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m] from the swing-up or the stabiliser."""
        x = np.asarray(x, dtype=float)
        before = self.theta1d
        mem = self._memory()
        event = supervise(self._switch_params(), mem, t, x[0], x[1], x[2], x[3])
        self._restore(mem)
        if event & 1:
            logger.info("t = %.3f s: pendulum fell (%.3f rad off), back to swing-up", t, x[1] - before)
            self.swing_up.reset()
        if event & 2:
            self.stabiliser.reset()
            logger.info("t = %.3f s: caught at theta1d = %.4f rad", t, self.theta1d)
        if self.balancing:
            assert self.theta1d is not None
            z = x.copy()
            z[0] -= self.theta0d
            z[1] -= self.theta1d
            return float(self.stabiliser(t, z))
        return float(self.swing_up(t, x))
