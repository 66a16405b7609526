"""A model-based state observer: rates (and the LuGre bristle state) from encoder angles.

With the ``acosta`` rig's encoders (1024 and 2000 counts/rev, Acosta Appendix A) and
``Ts = 1 ms``, a backward difference of the arm angle comes in steps of
``2 pi / 1024 / 1 ms = 6.1 rad/s``. Acosta's rates are "obtained from suitable filters
to the respective angular positions" (Appendix A, which also mentions a tachometer on
the motor shaft behind a 200 Hz anti-aliasing filter). The LuGre estimate of the
compensation loop (Fig. 4) multiplies the rate by ``sigma1`` (1.77 N m s/rad on the
rig), so it needs a far better rate than the difference.

:class:`StateObserver` is an extended Kalman filter of the model the controller
software knows: the rigid bodies (2.9) (:meth:`furuta_pin.model.dynamics.FurutaModel.dynamics`,
one RK4 step per sample) driven by the applied arm torque minus, optionally, the LuGre
friction (2.28)-(2.30) of an estimated bristle state ``z``:

    s = (theta_arm, theta_pend, rate_arm, rate_pend[, z]),
    s_pred = Phi(s_hat, u - F(z_hat, rate_arm_hat)),     F = sigma0 z + sigma1 dz/dt + sigma2 v,
    s_hat  = s_pred + K (y + res / 2 - theta_pred),      K the EKF gain of the linearised step.

``y + res / 2`` removes the mean of the encoder's floor (a reading ``y`` means
``theta`` in ``[y, y + res)``); the measurement variance is ``res^2 / 12`` (uniform
quantisation). Process noise: a white acceleration error of standard deviation
``accel_std`` per joint held over the sample, and a white bristle rate of standard
deviation ``bristle_std``. The Jacobian of the step uses Pinocchio's analytic ABA
derivatives and scalar central differences of the friction law; in the Stribeck region,
where friction falls with speed and a fixed-gain observer of the rate diverges, the EKF
sees the unstable linearisation and raises its gain.

:class:`Observed` feeds any controller with the estimate;
:class:`~furuta_pin.controllers.friction_compensation.FrictionCompensated` also adds the
estimated friction ``F(z_hat, rate_arm_hat)`` (Fig. 4 closed in software).

One law, compiled. The update is written once as a kernel, :func:`observer_update` (numba through
:func:`~furuta_pin.controllers.kernel.njit`), on the lumped rigid-body form of
:mod:`~furuta_pin.controllers.optimal_kernels` (its RK4 step and its analytic ``d qdd / d(q, v, tau)``,
checked against Pinocchio's ABA when the observer is built) and the LuGre law of
:mod:`furuta_pin.plant.friction`; its state ``(s_hat, P)`` lives in a flat memory vector. The class calls
it at every sample, and the compiled simulator calls the same function inside its loop
(:meth:`Observed.kernel`, :func:`observed_compensation_law`), so the two engines run the same
arithmetic. The Pinocchio form (:meth:`StateObserver.jacobian`, ``pinocchio.computeABADerivatives``) is
kept as the reference the compiled one is tested against, and runs where the lumped form is not exact
for the model (then no kernel: the run falls back to the per-sample loop and says why).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from furuta_pin.controllers import optimal_kernels as knots
from furuta_pin.controllers.base import Controller, Wrapper
from furuta_pin.controllers.kernel import Kernel, compile_composed, kernel_of, njit, wrap_kernel
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.integrate import rk4_step
from furuta_pin.plant.friction import N_FRICTION_PARAMS, LuGreParams, friction_params, friction_z_step
from furuta_pin.validate import require_number

__all__ = [
    "N_OBSERVER_MEMORY",
    "LiveKernel",
    "Observed",
    "ObserverConfig",
    "StateObserver",
    "observed_compensation_law",
    "observer_kernel",
    "observed_law",
    "observer_friction",
    "observer_update",
]

_MIN_RESOLUTION = 1e-6  # [rad] measurement noise floor for exact angles


def _two(owner: str, name: str, value: object, bound: str) -> tuple[float, float]:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ControllerError(f"{owner} field '{name}' must be two numbers, got {value!r}")
    return tuple(  # type: ignore[return-value]  # the validated numbers, in order
        require_number(f"{owner} field '{name}'", v, bound=bound, error=ControllerError)  # type: ignore[arg-type]  # require_number checks each element
        for v in value
    )


@dataclass(frozen=True)
class ObserverConfig:
    """Tuning of :class:`StateObserver`.

    Attributes:
        resolution: one encoder count (arm, pendulum) [rad]; 0 for exact angles.
        accel_std: standard deviation of the model's acceleration error, (arm, pendulum)
            [rad/s^2]; larger trusts the encoders more.
        bristle_std: standard deviation of the bristle state's rate error [rad/s^0.5].
        saturation: the actuator's torque limit, applied to the command as the
            simulator does [N m] (``math.inf`` for none).
    """

    resolution: tuple[float, float]  # [rad]
    accel_std: tuple[float, float] = (20.0, 20.0)  # [rad/s^2]
    bristle_std: float = 1e-3  # [rad/s^0.5]
    saturation: float = math.inf  # [N m]

    def __post_init__(self) -> None:
        owner = "ObserverConfig"
        object.__setattr__(self, "resolution", _two(owner, "resolution", self.resolution, "non_negative"))
        object.__setattr__(self, "accel_std", _two(owner, "accel_std", self.accel_std, "positive"))
        require_number(f"{owner} field 'bristle_std'", self.bristle_std, error=ControllerError)
        if not (isinstance(self.saturation, (int, float)) and self.saturation > 0.0):
            raise ControllerError(
                f"{owner} field 'saturation' must be > 0 N m (math.inf for none), got {self.saturation!r}"
            )

    @classmethod
    def for_rig(cls, model: FurutaModel, quantise: bool = True, **kw: object) -> ObserverConfig:
        """The rig's encoder resolution (exact angles if not ``quantise``) and torque limit; others ``kw``."""
        rig = model.rig
        if rig is None:
            raise ControllerError("ObserverConfig.for_rig needs a model loaded from a rig preset")
        res = tuple(2.0 * math.pi / c for c in rig.counts_per_rev) if quantise else (0.0, 0.0)
        kw.setdefault("saturation", rig.torque_limit)
        return cls(resolution=res, **kw)  # type: ignore[arg-type]  # keyword values checked in __post_init__


def _central(fn: Callable[[np.ndarray], float], s: np.ndarray, i: int) -> float:
    """Central difference of the scalar ``fn`` in component ``i`` of ``s`` (step ``1e-6`` relative)."""
    e = 1e-6 * max(1.0, abs(float(s[i]))) if i != 4 else 1e-9
    up, down = s.copy(), s.copy()
    up[i] += e
    down[i] -= e
    return (fn(up) - fn(down)) / (2.0 * e)


# ---------------------------------------------------------------------------- the compiled update
# Parameters of observer_update: n (4 or 5), ts [s], the encoder offsets (2) [rad], R's diagonal (2)
# [rad^2], the torque limit [N m], the lumped knot coefficients (21, optimal_kernels' layout, friction
# zero), Q row-major (25 slots) and, with the bristle state, (sigma0, sigma1, sigma2+, sigma2-) and the
# law's parameters (plant.friction's layout).
_P_N, _P_TS, _P_OFF, _P_R, _P_SAT, _P_C, _P_Q, _P_FR = 0, 1, 2, 4, 6, 7, 28, 53
_N_KNOT = 21
N_OBSERVER_PARAMS = _P_FR + 4 + N_FRICTION_PARAMS
# Memory: initialised (0 / 1), s_hat (5 slots), P row-major (25 slots).
_M_INIT, _M_S, _M_P = 0, 1, 6
N_OBSERVER_MEMORY = 31


@njit
def _friction_at(prm: np.ndarray, z: float, v: float) -> float:
    """The LuGre torque (2.30) held over a sample from ``(z, v)``: ``dz/dt`` the exact update's mean rate."""
    ts = prm[_P_TS]
    z1 = friction_z_step(prm[_P_FR + 4 :], z, v, ts)
    s2 = prm[_P_FR + 2] if v >= 0.0 else prm[_P_FR + 3]
    return float(prm[_P_FR] * z + prm[_P_FR + 1] * (z1 - z) / ts + s2 * v)


@njit
def observer_friction(prm: np.ndarray, om: np.ndarray) -> float:
    """The friction torque at the estimate in the observer memory ``om`` [N m] (0 without the bristle state)."""
    if prm[_P_N] < 5.0 or om[_M_INIT] == 0.0:
        return 0.0
    return _friction_at(prm, om[_M_S + 4], om[_M_S + 2])


@njit
def observer_update(
    prm: np.ndarray, om: np.ndarray, angle_a: float, angle_p: float, u: float
) -> tuple[float, float, float, float]:
    """One sample of the extended Kalman filter (module docstring) on the memory ``om``; the estimated state.

    Args:
        prm: the parameters (:meth:`StateObserver.parameters`).
        om: the observer memory (:data:`N_OBSERVER_MEMORY` slots), updated in place.
        angle_a: the measured arm angle of this sample [rad].
        angle_p: the measured pendulum angle [rad].
        u: the torque applied over the last sample [N m].
    """
    n = int(prm[_P_N])
    ya = angle_a + prm[_P_OFF]
    yp = angle_p + prm[_P_OFF + 1]
    s = om[_M_S : _M_S + n]
    P = om[_M_P : _M_P + n * n]
    if om[_M_INIT] == 0.0:  # the first measurement: at rest, the angles' variance from R
        for i in range(n):
            s[i] = 0.0
        for i in range(n * n):
            P[i] = 0.0
        s[0], s[1] = ya, yp
        P[0], P[n + 1] = prm[_P_R], prm[_P_R + 1]
        P[2 * n + 2], P[3 * n + 3] = 1e-2, 1e-2
        for i in range(4, n):
            P[i * n + i] = 1e-8
        om[_M_INIT] = 1.0
        return s[0], s[1], s[2], s[3]
    h = prm[_P_TS]
    c = prm[_P_C : _P_C + _N_KNOT]
    law = prm[_P_FR + 4 :]
    friction = n == 5
    fr = dF_dv = dF_dz = 0.0
    if friction:
        z, v = s[4], s[2]
        fr = _friction_at(prm, z, v)
        e = 1e-6 * max(1.0, abs(v))  # the central differences of the reference (_central)
        dF_dv = (_friction_at(prm, z, v + e) - _friction_at(prm, z, v - e)) / (2.0 * e)
        dF_dz = (_friction_at(prm, z + 1e-9, v) - _friction_at(prm, z - 1e-9, v)) / (2.0 * 1e-9)
        dz_dv = (friction_z_step(law, z, v + e, h) - friction_z_step(law, z, v - e, h)) / (2.0 * e)
        dz_dz = friction_z_step(law, 1.0, v, h) - friction_z_step(law, 0.0, v, h)
    tau = u - fr
    x = np.empty(4)
    for i in range(4):
        x[i] = s[i]
    xdot = np.empty(4)
    Jx = np.empty((4, 5))
    knots._xdot(c, x, tau, xdot, Jx, True)  # rows 2-3: d qdd / d(q, v), then M^-1 e_arm
    # A = d s_next / d s: theta += h v + h^2/2 qdd, v += h qdd, z by its exact update
    A = np.zeros((n, n))
    for r in range(2):
        J = np.zeros(n)
        for j in range(4):
            J[j] = Jx[2 + r, j]
        if friction:
            J[2] -= Jx[2 + r, 4] * dF_dv
            J[4] = -Jx[2 + r, 4] * dF_dz
        A[r, r] = 1.0
        A[r, r + 2] = h
        A[r + 2, r + 2] = 1.0
        for j in range(n):
            A[r, j] += 0.5 * h * h * J[j]
            A[r + 2, j] += h * J[j]
    if friction:
        A[4, 2] = dz_dv
        A[4, 4] = dz_dz
    # the prediction: one RK4 step of the rigid bodies under tau, z by its exact update
    pred = np.empty(4)
    knots._step(c, x, tau, h, pred, np.empty((4, 5)), False, np.empty((9, 4, 5)))
    sp = np.empty(n)
    for i in range(4):
        sp[i] = pred[i]
    if friction:
        sp[4] = friction_z_step(law, s[4], s[2], h)
    # P = A P A' + Q
    AP = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * P[k * n + j]
            AP[i, j] = acc
    Pp = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += AP[i, k] * A[j, k]
            Pp[i, j] = acc + prm[_P_Q + i * 5 + j]
    # K = P[:, :2] S^-1, S = P[:2, :2] + R (2 x 2, symmetric)
    s00 = Pp[0, 0] + prm[_P_R]
    s01 = Pp[0, 1]
    s10 = Pp[1, 0]
    s11 = Pp[1, 1] + prm[_P_R + 1]
    det = s00 * s11 - s01 * s10
    i00, i01, i10, i11 = s11 / det, -s01 / det, -s10 / det, s00 / det
    K = np.empty((n, 2))
    for i in range(n):
        K[i, 0] = Pp[0, i] * i00 + Pp[1, i] * i10
        K[i, 1] = Pp[0, i] * i01 + Pp[1, i] * i11
    ra, rp = ya - sp[0], yp - sp[1]
    for i in range(n):
        s[i] = sp[i] + K[i, 0] * ra + K[i, 1] * rp
    for i in range(n):
        for j in range(n):
            AP[i, j] = Pp[i, j] - (K[i, 0] * Pp[0, j] + K[i, 1] * Pp[1, j])
    for i in range(n):
        for j in range(n):
            P[i * n + j] = 0.5 * (AP[i, j] + AP[j, i])
    return s[0], s[1], s[2], s[3]


#: A kernel law ``law(prm, mem, t, a, p, da, dp) -> u`` (see :mod:`.kernel`).
Law = Callable[..., float]

# The wrappers' parameters ahead of the inner kernel's: (gain, memory slot, number of observer
# parameters), then the observer's; their memory after the inner kernel's: the observer memory, then
# (the last applied torque, z, the friction estimate).
_HEAD = 3
_OBSERVED: dict[Law, Law] = {}
_COMPENSATED: dict[Law, Law] = {}


def observed_law(inner: Law) -> Law:
    """:class:`Observed` around a torque kernel: the inner law on the estimate (compiled once per inner law)."""
    if inner not in _OBSERVED:

        def law(
            prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
        ) -> float:
            slot, m = int(prm[1]), int(prm[2])
            obs = prm[_HEAD : _HEAD + m]
            om = mem[slot : slot + N_OBSERVER_MEMORY]
            last = slot + N_OBSERVER_MEMORY
            xa, xp, xva, xvp = observer_update(obs, om, a, p, mem[last])
            u = inner(prm[_HEAD + m :], mem, t, xa, xp, xva, xvp)
            mem[last] = min(max(u, -obs[_P_SAT]), obs[_P_SAT])
            return float(u)

        _OBSERVED[inner] = compile_composed(law)
    return _OBSERVED[inner]


def observed_compensation_law(inner: Law) -> Law:
    """The compensation through the observer around a torque kernel (compiled once per inner law).

    The inner law runs on the estimate, plus ``gain`` times (2.30) at the estimate (Acosta Fig. 4).
    """
    if inner not in _COMPENSATED:

        def law(
            prm: np.ndarray, mem: np.ndarray, t: float, a: float, p: float, va: float, vp: float
        ) -> float:
            gain, slot, m = prm[0], int(prm[1]), int(prm[2])
            obs = prm[_HEAD : _HEAD + m]
            om = mem[slot : slot + N_OBSERVER_MEMORY]
            last = slot + N_OBSERVER_MEMORY
            xa, xp, xva, xvp = observer_update(obs, om, a, p, mem[last])
            estimate = observer_friction(obs, om)
            u = inner(prm[_HEAD + m :], mem, t, xa, xp, xva, xvp) + gain * estimate
            mem[last] = min(max(u, -obs[_P_SAT]), obs[_P_SAT])
            mem[last + 1] = om[_M_S + 4]
            mem[last + 2] = estimate
            return float(u)

        _COMPENSATED[inner] = compile_composed(law)
    return _COMPENSATED[inner]


class StateObserver:
    """The extended Kalman filter of the module docstring, one update per control sample.

    Args:
        model: the rigid-body model the controller's software runs.
        ts: the control sample period [s].
        config: encoder resolution, tuning and torque limit.
        friction: the estimated LuGre law of the arm (adds the bristle state), or ``None``.
        compiled: run the compiled update where the lumped knot is exact (else, or when ``False``, the
            Pinocchio reference: ``pinocchio.aba`` and its analytic derivatives, numpy algebra).

    Attributes:
        s_hat: the current estimate (4 or 5 numbers), ``None`` before the first update.
        P: its covariance.
    """

    def __init__(
        self,
        model: FurutaModel,
        ts: float,
        config: ObserverConfig,
        friction: LuGreParams | None = None,
        compiled: bool = True,
    ) -> None:
        if not isinstance(model, FurutaModel):
            raise ControllerError(f"StateObserver needs a FurutaModel, got {type(model).__name__}")
        if friction is not None and not isinstance(friction, LuGreParams):
            raise ControllerError(
                f"StateObserver friction must be LuGreParams, got {type(friction).__name__}"
            )
        self.ts = require_number("StateObserver field 'ts'", ts, error=ControllerError)
        self.model = model
        self.config = config
        self.friction = friction
        n = 5 if friction is not None else 4
        h = self.ts
        G = np.zeros((n, 2))
        G[0, 0] = G[1, 1] = 0.5 * h * h
        G[2, 0] = G[3, 1] = h
        self.Q = G @ np.diag(np.square(config.accel_std)) @ G.T
        if friction is not None:
            self.Q[4, 4] = config.bristle_std**2 * h
        res = np.maximum(np.array(config.resolution), _MIN_RESOLUTION)
        self.R = np.diag(res**2 / 12.0)
        self._offset = 0.5 * np.array(config.resolution)
        self.C = np.eye(2, n)
        self._mem = np.zeros(N_OBSERVER_MEMORY)
        self._prm = self._parameters() if compiled else None

    def _parameters(self) -> np.ndarray | None:
        """The compiled update's parameter vector, or ``None`` where the lumped knot is not exact (or no numba)."""
        knot = knots.knot_kernel(self.model, 0.0, 0.0, 1.0, 0.0, warm=False)  # the rigid bodies only
        if knot is None:
            return None
        n = self.n
        prm = np.zeros(N_OBSERVER_PARAMS)
        prm[_P_N], prm[_P_TS] = float(n), self.ts
        prm[_P_OFF : _P_OFF + 2] = self._offset
        prm[_P_R : _P_R + 2] = np.diag(self.R)
        prm[_P_SAT] = self.config.saturation
        prm[_P_C : _P_C + _N_KNOT] = knot.params
        Q = np.zeros((5, 5))
        Q[:n, :n] = self.Q
        prm[_P_Q : _P_Q + 25] = Q.reshape(-1)
        fr = self.friction
        if fr is not None:
            s2p, s2n = fr.sigma2  # type: ignore[misc]  # a Pair after __post_init__
            prm[_P_FR : _P_FR + 4] = (fr.sigma0, fr.sigma1, s2p, s2n)
            prm[_P_FR + 4 :] = friction_params(fr, 0, True)
        return prm

    @property
    def compiled(self) -> bool:
        """Whether :meth:`update` runs the compiled law (:func:`observer_update`)."""
        return self._prm is not None

    def parameters(self) -> np.ndarray | None:
        """A copy of the compiled update's parameters (``None`` on the Pinocchio path)."""
        return None if self._prm is None else self._prm.copy()

    @property
    def s_hat(self) -> np.ndarray | None:
        """The current estimate (4 or 5 numbers, a view of the memory), ``None`` before the first update."""
        return self._mem[_M_S : _M_S + self.n] if self._mem[_M_INIT] else None

    @property
    def P(self) -> np.ndarray:
        """Its covariance (n x n, a view of the memory)."""
        n = self.n
        cov: np.ndarray = self._mem[_M_P : _M_P + n * n].reshape(n, n)
        return cov

    def memory(self) -> np.ndarray:
        """A copy of the observer memory (initialised flag, ``s_hat``, ``P``) as the kernel keeps it."""
        copy: np.ndarray = self._mem.copy()
        return copy

    def restore(self, memory: np.ndarray) -> None:
        """Take the observer memory a compiled run left (see :meth:`memory`)."""
        self._mem[:] = memory

    @property
    def n(self) -> int:
        """Number of estimated states (5 with the bristle state)."""
        return 5 if self.friction is not None else 4

    def reset(self) -> None:
        """Forget the estimate (the next measurement initialises it, at rest)."""
        self._mem[:] = 0.0

    def friction_torque(self, s: np.ndarray | None = None) -> float:
        """The LuGre torque (2.30) at the estimate, held over the next sample [N m] (0 without friction).

        ``dz/dt`` is the mean bristle rate of the exact update over ``Ts`` at the held rate.
        """
        fr = self.friction
        s = self.s_hat if s is None else s
        if fr is None or s is None:
            return 0.0
        v, z = float(s[2]), float(s[4])
        z1 = fr.z_step(z, v, self.ts)
        s2 = fr.sigma2[0] if v >= 0.0 else fr.sigma2[1]  # type: ignore[index]
        return fr.sigma0 * z + fr.sigma1 * (z1 - z) / self.ts + s2 * v

    def _step(self, s: np.ndarray, u: float) -> np.ndarray:
        tau = u - self.friction_torque(s)
        h = self.ts
        out: np.ndarray = s.copy()
        out[:4] = rk4_step(lambda y: self.model.dynamics(y, tau), s[:4], h)
        if self.friction is not None:
            out[4] = self.friction.z_step(float(s[4]), float(s[2]), h)
        return out

    def jacobian(self, s: np.ndarray, u: float) -> np.ndarray:
        """The Jacobian of one prediction step at ``s`` under the command ``u``.

        Rigid rows: ``theta += h v + h^2/2 qdd``, ``v += h qdd`` with ``d qdd`` from
        Pinocchio's ABA derivatives and the friction's partial derivatives through
        ``M^-1``; bristle row: central differences of the exact update.
        """
        n, h = self.n, self.ts
        tau = np.array([u - self.friction_torque(s), 0.0])
        dq, dv, minv = self.model.aba_derivatives(s[:2], s[2:4], tau)
        J = np.zeros((2, n))
        J[:, :2], J[:, 2:4] = dq, dv
        if self.friction is not None:
            dF_dv = _central(self.friction_torque, s, 2)
            J[:, 2] -= minv[:, 0] * dF_dv
            J[:, 4] = -minv[:, 0] * _central(self.friction_torque, s, 4)
        A = np.zeros((n, n))
        A[:2, :2] = np.eye(2)
        A[:2, 2:4] = h * np.eye(2)
        A[:2] += 0.5 * h * h * J
        A[2:4, 2:4] = np.eye(2)
        A[2:4] += h * J
        if self.friction is not None:
            fr = self.friction

            def z_next(t: np.ndarray) -> float:
                return fr.z_step(float(t[4]), float(t[2]), h)

            A[4, 2] = _central(z_next, s, 2)
            A[4, 4] = fr.z_step(1.0, float(s[2]), h) - fr.z_step(0.0, float(s[2]), h)
        return A

    def update(self, angles: np.ndarray, u: float) -> np.ndarray:
        """Advance by one sample under the applied command of the last sample, and correct.

        Args:
            angles: the measured (quantised) angles (arm, pendulum) of this sample [rad].
            u: the arm torque applied over the last sample (clipped, before friction) [N m].

        Returns:
            The estimated rigid-body state (4,), a copy.
        """
        angles = np.asarray(angles, dtype=float)
        if self._prm is not None:
            return np.array(
                observer_update(self._prm, self._mem, float(angles[0]), float(angles[1]), float(u))
            )
        y = angles[:2] + self._offset
        n = self.n
        s_hat = self.s_hat
        if s_hat is None:
            self._mem[_M_INIT] = 1.0
            self.s_hat[:] = 0.0  # type: ignore[index]  # initialised just above
            self.s_hat[:2] = y  # type: ignore[index]
            self.P[:] = np.diag(np.concatenate((np.diag(self.R), np.full(2, 1e-2), np.full(n - 4, 1e-8))))
            first: np.ndarray = self._mem[_M_S : _M_S + 4].copy()
            return first
        A = self.jacobian(s_hat, u)
        s = self._step(s_hat, u)
        P = A @ self.P @ A.T + self.Q
        S = P[:2, :2] + self.R
        K = np.linalg.solve(S, P[:2, :]).T
        s = s + K @ (y - s[:2])
        P = P - K @ P[:2, :]
        self.P[:] = 0.5 * (P + P.T)
        s_hat[:] = s
        out: np.ndarray = s[:4].copy()
        return out

    def clip(self, u: float) -> float:
        """The torque the actuator applies for the command ``u`` [N m]."""
        lim = self.config.saturation
        return min(max(u, -lim), lim)


class Observed(Wrapper):
    """Any controller fed with the :class:`StateObserver`'s estimate instead of the measured state.

    The observer is driven by the applied (clipped) command of the previous sample.

    Args:
        inner: the controller.
        observer: the state observer.
    """

    def __init__(self, inner: Controller, observer: StateObserver) -> None:
        if not isinstance(inner, Controller):
            raise ControllerError(f"Observed needs a Controller, got {type(inner).__name__}")
        if not isinstance(observer, StateObserver):
            raise ControllerError(f"Observed needs a StateObserver, got {type(observer).__name__}")
        self.inner = inner
        self.observer = observer
        self.name = f"{inner.name}+observer"
        self._u = 0.0
        self._live: LiveKernel | None | bool = False  # the kernel run from Python (False: not built yet)

    def reset(self) -> None:
        """Reset the inner controller and the observer."""
        super().reset()
        self.observer.reset()
        self._u = 0.0
        self._live = False  # built at the first call after a reset

    def _explain(self, t: float) -> object:
        """The inner controller's own call on the current estimate (it names why its law is undefined)."""
        s_hat = self.observer.s_hat
        return None if s_hat is None else self.inner(t, s_hat[:4].copy())

    def kernel(self) -> Kernel | None:
        """The observed law as one kernel around the inner one (:func:`observed_law`).

        ``None`` on the observer's Pinocchio path or without an inner kernel.
        """

        def restore(tail: np.ndarray) -> None:
            self._u = float(tail[0])

        return observer_kernel(
            self.observer, self.inner, observed_law, 0.0, np.array([self._u]), restore, self.name
        )

    def __call__(self, t: float, x: np.ndarray) -> float:
        """The inner torque on the estimated state [N m] (through :meth:`kernel` when there is one)."""
        if self._live is False:
            kern = self.kernel()
            self._live = LiveKernel(kern, self._explain) if kern is not None else None
        if isinstance(self._live, LiveKernel):
            return self._live(t, x)
        x_hat = self.observer.update(np.asarray(x)[:2], self._u)
        u = float(self.inner(t, x_hat))
        self._u = self.observer.clip(u)
        return u


class LiveKernel:
    """A wrapper's composed kernel called from Python: the class runs the very law the compiled loop runs.

    Each call steps the law on its own memory and hands the memory back to the controllers
    (:attr:`Kernel.restore`), so their attributes (the observer's estimate, the supervisor's mode) are
    those of a per-sample run. Where the law is undefined (it returns ``nan``), ``explain`` is called
    with the sample time: the inner controller's own call on the estimate, which raises its
    :class:`ControllerError` naming the cause.
    """

    def __init__(self, kernel: Kernel, explain: Callable[[float], object]) -> None:
        self.kernel = kernel
        self.memory = kernel.initial()
        self.explain = explain

    def __call__(self, t: float, x: np.ndarray) -> float:
        """The law's torque at the measured ``x`` [N m]; :class:`ControllerError` where it is undefined."""
        k = self.kernel
        u = float(k.law(k.params, self.memory, float(t), float(x[0]), float(x[1]), float(x[2]), float(x[3])))
        if k.restore is not None:
            k.restore(self.memory)
        if not math.isfinite(u):
            self.explain(t)
            state = ", ".join(f"{float(v):.6g}" for v in x)
            raise ControllerError(
                f"controller {k.name!r}: its law is undefined at t = {t:.4f} s, x = [{state}]"
            )
        return u


def observer_kernel(
    observer: StateObserver,
    inner: Controller,
    make_law: Callable[[Law], Law],
    gain: float,
    tail: np.ndarray,
    restore: Callable[[np.ndarray], None],
    name: str,
) -> Kernel | None:
    """A wrapper's kernel that runs :func:`observer_update` ahead of the inner kernel.

    Args:
        observer: the wrapper's observer (its parameters and current memory).
        inner: the wrapped controller.
        make_law: :func:`observed_law` or :func:`observed_compensation_law`.
        gain: the compensation gain (unused by :func:`observed_law`).
        tail: the wrapper's memory after the observer's (the last applied torque, then its own).
        restore: takes the tail after a compiled run (the observer takes its own memory).
        name: a label.

    Returns:
        The kernel, or ``None`` on the observer's Pinocchio path or without an inner kernel.
    """
    prm = observer.parameters()
    inner_kernel = kernel_of(inner)
    if prm is None or inner_kernel is None:
        return None

    def head(slot: int) -> np.ndarray:
        return np.concatenate(([gain, float(slot), float(prm.size)], prm))

    def restore_all(m: np.ndarray) -> None:
        observer.restore(m[:N_OBSERVER_MEMORY])
        restore(m[N_OBSERVER_MEMORY:])

    extra = np.concatenate((observer.memory(), tail))
    return wrap_kernel(inner_kernel, make_law(inner_kernel.law), head, extra, restore_all, name)
