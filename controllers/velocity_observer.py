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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from furuta_pin.controllers.base import Controller, Wrapper
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.integrate import rk4_step
from furuta_pin.plant.friction import LuGreParams
from furuta_pin.validate import require_number

__all__ = ["Observed", "ObserverConfig", "StateObserver"]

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


class StateObserver:
    """The extended Kalman filter of the module docstring, one update per control sample.

    Args:
        model: the rigid-body model the controller's software runs.
        ts: the control sample period [s].
        config: encoder resolution, tuning and torque limit.
        friction: the estimated LuGre law of the arm (adds the bristle state), or ``None``.

    Attributes:
        s_hat: the current estimate (4 or 5 numbers), ``None`` before the first update.
        P: its covariance.
    """

    def __init__(
        self, model: FurutaModel, ts: float, config: ObserverConfig, friction: LuGreParams | None = None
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
        self.s_hat: np.ndarray | None = None
        self.P = np.zeros((n, n))

    @property
    def n(self) -> int:
        """Number of estimated states (5 with the bristle state)."""
        return 5 if self.friction is not None else 4

    def reset(self) -> None:
        """Forget the estimate (the next measurement initialises it, at rest)."""
        self.s_hat = None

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
        y = np.asarray(angles, dtype=float)[:2] + self._offset
        if self.s_hat is None:
            self.s_hat = np.zeros(self.n)
            self.s_hat[:2] = y
            self.P = np.diag(np.concatenate((np.diag(self.R), np.full(2, 1e-2), np.full(self.n - 4, 1e-8))))
            first: np.ndarray = self.s_hat[:4].copy()
            return first
        A = self.jacobian(self.s_hat, u)
        s = self._step(self.s_hat, u)
        P = A @ self.P @ A.T + self.Q
        S = P[:2, :2] + self.R
        K = np.linalg.solve(S, P[:2, :]).T
        s = s + K @ (y - s[:2])
        P = P - K @ P[:2, :]
        self.P = 0.5 * (P + P.T)
        self.s_hat = s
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

    def reset(self) -> None:
        """Reset the inner controller and the observer."""
        super().reset()
        self.observer.reset()
        self._u = 0.0

    def __call__(self, t: float, x: np.ndarray) -> float:
        """The inner torque on the estimated state [N m]."""
        x_hat = self.observer.update(np.asarray(x)[:2], self._u)
        u = float(self.inner(t, x_hat))
        self._u = self.observer.clip(u)
        return u
