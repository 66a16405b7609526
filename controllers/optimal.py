"""Optimal swing-up: Box-FDDP trajectory optimisation (Crocoddyl) and time-varying LQR tracking.

The optimal control problem is solved by Crocoddyl's ``SolverBoxFDDP`` on action models
written on the package's own dynamics (:class:`SwingUpProblem`):

* the state is the package's ``x = (theta_arm, theta_pend, dtheta_arm, dtheta_pend)`` and the
  **one** input is the arm torque (the pendulum joint is not actuated at all);
* each knot holds the torque (the loop's zero-order hold) for ``dt = hold * Ts`` and takes one RK4
  step of ``FurutaModel.pin_model``'s ABA, the same Pinocchio model the simulator integrates, with
  derivatives by the chain rule through the RK4 stages of Pinocchio's analytic ABA derivatives
  (``hold = 1`` at the default rig's 10 ms; the fast rigs hold a knot over several samples, see
  :func:`knot_hold`); the rig's declared arm friction and pendulum damping enter smoothed;
* the torque limit is the box ``|u| <= box_fraction * limit``;
* the cost is ``w_u (u / box)^2`` plus small state terms, and a heavy terminal cost on
  ``(theta_arm, 2 sin(theta_pend / 2), dtheta_arm, dtheta_pend)``, zero at every upright.

Crocoddyl's own ``DifferentialActionModelFreeFwdDynamics`` is not used: in the installed binary
build (crocoddyl 3.2.1 on pin 4.1) it evaluates the forward dynamics without the model's gravity.
Writing the knot on ``FurutaModel``'s angles also makes it independent of the Pinocchio joint
layout (continuous joints, ``nq = 2``, or revolute, ``nq = 1``).

Minimum time (:func:`minimum_horizon`). The fewest knots ``N`` whose solution ends within
:data:`TARGET` of the upright at rest (inside the stabiliser's catch window, which the tracked
swing enters before the end) is found by a ladder of horizons from 0.2 s, each 25 % longer
(:data:`SEARCH_GROWTH`), until one reaches, then by
bisection between the last horizon that did not reach and the first that did, to 5 % of the
horizon (:data:`SEARCH_RESOLUTION`). Feasibility is
assumed monotone in ``N``; each bisection trial is warm-started from the shortest reaching
solution so far, resampled to the trial's ``N``, which keeps the solver out of the local minima
a cold start falls into. The answer is the shortest reaching horizon the search found with the
iteration cap, not a certificate that no shorter one exists.

Tracking (:class:`TrajectoryTracker`). The nominal ``(x_k, u_k)`` is tracked by
``u = u_k - K_k (x - x_k)``, ``K_k`` from a backward Riccati recursion on the solver's own
linearisation ``(F_x, F_u)`` of the knots (time-varying LQR), ended by the upright's discrete LQR;
:class:`OptimalSwingUp` hands over to the registry's stabiliser in the supervisor's catch window.
With an input delay of ``d`` samples the tracker predicts the error ``d`` samples ahead on the
linearisation from the commands already sent.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.supervisor import DEFAULT_REGION, CatchRegion, Supervisor
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel
from furuta_pin.model.friction import LuGreParams
from furuta_pin.model.linear import dlqr_gain, linearise, zoh
from furuta_pin.validate import require_number

__all__ = [
    "DEFAULT_WEIGHTS",
    "SwingUpProblem",
    "TARGET",
    "HorizonError",
    "OCPWeights",
    "OptimalSwingUp",
    "Trajectory",
    "TrajectoryTracker",
    "box_limit",
    "knot_hold",
    "minimum_horizon",
    "plan",
    "tvlqr_gains",
]

logger = logging.getLogger(__name__)

#: Plans kept for later runs from the same start (a sweep over starts keeps the last ones).
_PLAN_CACHE = 64
_PLANS: dict[tuple[object, ...], Trajectory] = {}

#: Shortest knot period the optimiser uses [s]: on a rig sampled faster, one knot holds
#: ``hold = round(KNOT_PERIOD / Ts)`` samples (the feedback still runs every sample).
KNOT_PERIOD = 0.01  # [s]

#: The box on a rig that declares no torque limit, in units of ``m1 g l1`` (the largest
#: gravity torque on the pendulum): a minimum-time swing-up needs a finite box.
UNLIMITED_BOX = 1.0  # [m1 g l1]

#: Smoothing rate of the Coulomb term of a declared arm friction law in the optimiser:
#: ``sign(v)`` becomes ``tanh(v / eps)`` with ``eps`` at least this [rad/s], and at least
#: ``tau_c dt / M11`` so that the smoothed law's slope ``tau_c / eps`` stays within one RK4 knot's
#: stability (``dt * slope / M11 <= 1``; Acosta's 1.66 N m Coulomb level on a light arm needs
#: ``eps`` of about 1.2 rad/s at 10 ms knots).
FRICTION_SMOOTHING = 0.05  # [rad/s]

#: What a plan must reach at its last knot: within 0.03 rad of the upright, the pendulum slower
#: than 0.3 rad/s and the arm slower than 0.5 rad/s (inside the catch window, which the tracked
#: swing therefore enters before the end, at rates the stabiliser holds).
TARGET = CatchRegion(0.03, 0.3, 0.5)

#: Box-FDDP's stopping test on the expected improvement (crocoddyl's ``th_stop``, default 1e-9):
#: the swing-up's cost is O(1), so 1e-6 stops once the trajectory no longer changes visibly.
STOP_TOLERANCE = 1e-6

#: The search's ladder of horizons before the first that reaches: each 25 % longer than the last.
#: (Doubling skips reaching horizons: a cold solve's success is not monotone in the horizon, e.g. from
#: ``(0, pi - 0.5, 0, 2)`` on the default rig 0.8 s reaches and 1.2 s does not, under the iteration cap.)
SEARCH_GROWTH = 1.25

#: The bisection stops when the bracket is narrower than this fraction of the reaching horizon.
SEARCH_RESOLUTION = 0.05

#: The longest horizon the minimum-time search tries [s].
MAX_SEARCH_TIME = 6.0  # [s]


class HorizonError(ControllerError):
    """A requested horizon cannot bring the pendulum into the catch region under the torque limit.

    Attributes:
        shortest: the shortest horizon [knots] that can, or ``None`` if none can under this limit.
    """

    def __init__(self, message: str, shortest: int | None) -> None:
        super().__init__(message)
        self.shortest = shortest


@dataclass(frozen=True)
class OCPWeights:
    """Weights of the swing-up problem (the costs are integrated over time by the knots).

    Attributes:
        control: weight of ``(u / u_max)^2`` [1/s].
        state: running weights of the state error from the upright (package order) [1/s].
        terminal: terminal weights of the state error (package order) [1].
        box_fraction: the box of the optimiser as a fraction of the torque limit [1]; below 1 it
            leaves the tracker's feedback some torque.
    """

    control: float = 1.0  # [1/s]
    state: tuple[float, float, float, float] = (0.0, 0.1, 0.0, 0.0)  # [1/s]
    terminal: tuple[float, float, float, float] = (1e2, 1e5, 1e2, 1e4)  # [1]
    box_fraction: float = 0.9  # [1]

    def __post_init__(self) -> None:
        require_number("OCPWeights field 'control'", self.control, error=ControllerError)
        for name in ("state", "terminal"):
            values = getattr(self, name)
            if len(values) != 4:
                raise ControllerError(f"OCPWeights field '{name}' must hold 4 weights, got {values!r}")
            for v in values:
                require_number(f"OCPWeights field '{name}'", v, bound="non_negative", error=ControllerError)
        frac = require_number("OCPWeights field 'box_fraction'", self.box_fraction, error=ControllerError)
        if frac > 1.0:
            raise ControllerError(f"OCPWeights field 'box_fraction' must be in (0, 1], got {frac!r}")


DEFAULT_WEIGHTS = OCPWeights()


def _weight_moment(model: FurutaModel) -> float:
    """``m1 g l1`` [N m], half the potential-energy drop from upright to hanging."""
    return float(-model.potential_energy(np.array([0.0, math.pi])) / 2.0)


def box_limit(model: FurutaModel, torque_limit: float | None = None) -> float:
    """The torque limit [N m] the optimiser's box derives from.

    ``torque_limit`` if given, else the rig's; a rig with no limit (``math.inf``) or a
    URDF model without a rig gets :data:`UNLIMITED_BOX` ``* m1 g l1`` (logged).
    """
    if torque_limit is not None:
        return require_number("torque_limit [N m]", torque_limit, error=ControllerError)
    lim = model.rig.torque_limit if model.rig is not None else math.inf
    if math.isinf(lim):
        lim = UNLIMITED_BOX * _weight_moment(model)
        logger.info(
            "no torque limit declared: the optimiser's box is %g m1 g l1 = %.4g N m", UNLIMITED_BOX, lim
        )
    return float(lim)


def knot_hold(ts: float) -> int:
    """Samples per knot: ``max(1, round(KNOT_PERIOD / ts))`` (1 at the default rig's 10 ms)."""
    return max(1, int(round(KNOT_PERIOD / ts)))


def _crocoddyl() -> Any:  # crocoddyl, an untyped module
    try:
        import crocoddyl
    except ImportError as exc:  # pragma: no cover - crocoddyl is a declared dependency of the extra
        raise ControllerError(
            "the optimal and nmpc controllers need crocoddyl (pip install 'furuta_pin[optimal]')"
        ) from exc
    return crocoddyl


def _arm_friction_terms(model: FurutaModel) -> tuple[float, float]:
    """(Coulomb level [N m], viscous coefficient [N m s/rad]) of the rig's arm law, for the optimiser.

    The optimiser sees a smooth steady-state law ``tau_c tanh(v / eps) + b v`` (the mean of the
    two directions of an asymmetric law; the Stribeck hump and the bristle dynamics are left to
    the tracker's feedback).
    """
    law = model.rig.arm_friction if model.rig is not None else None
    if law is None:
        return 0.0, 0.0
    if isinstance(law, LuGreParams):
        return float(np.mean(law.tau_c)), float(np.mean(law.sigma2))
    tau_c = getattr(law, "tau_c", 0.0)
    visc = getattr(law, "viscous", getattr(law, "b", 0.0))
    return float(np.mean(tau_c)), float(np.mean(visc))


def _knot_model_class() -> type[Any]:
    """The knot's action model class (on crocoddyl's base, which is imported lazily)."""
    crocoddyl = _crocoddyl()

    class _KnotModel(crocoddyl.ActionModelAbstract):  # type: ignore[misc, name-defined]  # crocoddyl: untyped, lazy
        """One knot: the arm torque held over ``dt``, one RK4 step of ``FurutaModel``'s ABA.

        State: the package's ``x`` (a Euclidean ``StateVector(4)``); input: the arm torque.
        The cost is ``sum_i W_i r_i^2`` with ``r = (theta_arm, 2 sin(theta_pend / 2),
        dtheta_arm, dtheta_pend)`` (zero at every upright) plus ``w_u u^2``, times ``dt`` on a
        running knot; its Hessian is the Gauss-Newton one.
        """

        def __init__(self, spec: SwingUpProblem, wx: np.ndarray, wu: float, dt: float):
            crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(4), 1, 5)
            self._spec = spec
            self._wx = np.asarray(wx, float)
            self._wu = float(wu)
            self._dt = float(dt)
            self._scale = self._dt if dt > 0.0 else 1.0
            if dt > 0.0:
                self.u_lb = np.array([-spec.box])
                self.u_ub = np.array([spec.box])

        def _cost(self, data: object, x: np.ndarray, u: float) -> np.ndarray:
            r = np.array((x[0], 2.0 * math.sin(0.5 * x[1]), x[2], x[3]))
            data.cost = self._scale * (float(self._wx @ (r * r)) + self._wu * u * u)  # type: ignore[attr-defined]
            return r

        def calc(self, data: object, x: np.ndarray, u: np.ndarray | None = None) -> None:
            if u is None or self._dt == 0.0:
                data.xnext[:] = x  # type: ignore[attr-defined]
                self._cost(data, x, 0.0)
                return
            ua = float(u[0])
            data.xnext[:] = self._spec.step(x, ua, self._dt)  # type: ignore[attr-defined]
            self._cost(data, x, ua)

        def calcDiff(self, data: object, x: np.ndarray, u: np.ndarray | None = None) -> None:
            running = u is not None and self._dt > 0.0
            ua = float(u[0]) if u is not None and running else 0.0
            r = self._cost(data, x, ua)
            J = np.array((1.0, math.cos(0.5 * x[1]), 1.0, 1.0))  # d r_i / d x_i
            w = 2.0 * self._scale * self._wx
            data.Lx[:] = w * r * J  # type: ignore[attr-defined]
            data.Lxx[:, :] = np.diag(w * J * J)  # type: ignore[attr-defined]
            if running:
                Fx, Fu = self._spec.step_jacobians(x, ua, self._dt)
                data.Fx[:, :] = Fx  # type: ignore[attr-defined]
                data.Fu[:] = Fu.reshape(data.Fu.shape)  # type: ignore[attr-defined]
                data.Lu[0] = 2.0 * self._scale * self._wu * ua  # type: ignore[attr-defined]
                data.Luu[...] = 2.0 * self._scale * self._wu  # type: ignore[attr-defined]
            else:
                data.Fx[:, :] = np.eye(4)  # type: ignore[attr-defined]

    return _KnotModel


class SwingUpProblem:
    """The swing-up problem of one model at one knot period, for any horizon and start.

    The dynamics are :class:`~furuta_pin.model.dynamics.FurutaModel`'s (Pinocchio's ABA and
    its analytic derivatives), plus the rig's declared friction smoothed
    (:func:`_arm_friction_terms`); each knot is one RK4 step of the held torque.

    Args:
        model: the Furuta model.
        dt: knot period [s].
        limit: the torque limit [N m]; the box is ``weights.box_fraction * limit``.
        weights: the cost weights.
        friction: include the rig's declared friction (smoothed) in the optimiser's model.
    """

    def __init__(
        self,
        model: FurutaModel,
        dt: float,
        limit: float,
        weights: OCPWeights = DEFAULT_WEIGHTS,
        friction: bool = True,
    ) -> None:
        self.model = model
        self.dt = require_number("knot period dt [s]", dt, error=ControllerError)
        self.limit = require_number("torque limit [N m]", limit, error=ControllerError)
        self.weights = weights
        self.box = weights.box_fraction * self.limit
        coulomb, viscous = _arm_friction_terms(model) if friction else (0.0, 0.0)
        self.coulomb, self.viscous = coulomb, viscous  # [N m], [N m s/rad]
        self.pend_damping = float(model.rig.pend_damping) if (friction and model.rig is not None) else 0.0
        self._friction = bool(self.coulomb or self.viscous or self.pend_damping)
        m11 = float(model.mass_matrix(np.zeros(2))[0, 0])
        self.smoothing = max(FRICTION_SMOOTHING, self.coulomb * self.dt / m11)  # [rad/s]
        pm = model.pin_model
        self._pm, self._pd = pm, pm.createData()
        if [m.idx_v for m in model._maps] != [0, 1]:
            raise ControllerError(f"{model!r}: expected the arm and pendulum velocities at indices 0 and 1")
        self._tau_buf = np.zeros(2)
        cls = _knot_model_class()
        self._running = cls(self, np.asarray(weights.state), weights.control / self.box**2, self.dt)
        self._terminal = cls(self, np.asarray(weights.terminal), 0.0, 0.0)
        self._cls = cls

    # ------------------------------------------------------------ dynamics
    def _pin_q(self, q0: float, q1: float) -> np.ndarray:
        """Pinocchio's configuration of the two angles (``FurutaModel.to_pin_q``, either joint layout)."""
        return self.model.to_pin_q((q0, q1))

    def _tau(self, v: np.ndarray, u: float) -> np.ndarray:
        tau = self._tau_buf
        va = v[0]
        tau[0] = u - (self.coulomb * math.tanh(va / self.smoothing) + self.viscous * va)
        tau[1] = -self.pend_damping * v[1]
        return tau

    def f(self, x: np.ndarray, u: float) -> np.ndarray:
        """``xdot`` [rad/s, rad/s^2] under the arm torque ``u`` and the modelled friction."""
        v = x[2:]
        out = np.empty(4)
        out[:2] = v
        out[2:] = pin.aba(self._pm, self._pd, self._pin_q(x[0], x[1]), v, self._tau(v, u))
        return out

    def f_jacobians(self, x: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(f, df/dx, df/du)`` from Pinocchio's analytic ABA derivatives (``computeABADerivatives``)."""
        v = x[2:]
        pd = self._pd
        pin.computeABADerivatives(self._pm, pd, self._pin_q(x[0], x[1]), v, self._tau(v, u))
        minv = pd.Minv
        m01 = minv[0, 1]
        A = np.zeros((4, 4))
        A[0, 2] = A[1, 3] = 1.0
        A[2:, :2] = pd.ddq_dq
        A[2:, 2:] = pd.ddq_dv
        fx = np.empty(4)
        fx[:2] = v
        fx[2:] = pd.ddq
        B = np.zeros(4)
        B[2] = minv[0, 0]
        B[3] = m01  # Minv is stored upper-triangular
        if self._friction:
            th = math.tanh(x[2] / self.smoothing)
            da = -(self.coulomb * (1.0 - th * th) / self.smoothing + self.viscous)
            dp = -self.pend_damping
            A[2, 2] += minv[0, 0] * da
            A[3, 2] += m01 * da
            A[2, 3] += m01 * dp
            A[3, 3] += minv[1, 1] * dp
        return fx, A, B

    def step(self, x: np.ndarray, u: float, h: float) -> np.ndarray:
        """One RK4 step of length ``h`` [s] under the held torque ``u``."""
        k1 = self.f(x, u)
        k2 = self.f(x + 0.5 * h * k1, u)
        k3 = self.f(x + 0.5 * h * k2, u)
        k4 = self.f(x + h * k3, u)
        x_next: np.ndarray = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        return x_next

    def step_jacobians(self, x: np.ndarray, u: float, h: float) -> tuple[np.ndarray, np.ndarray]:
        """``(d x_next / d x, d x_next / d u)`` of :meth:`step`, by the chain rule through the stages."""
        eye = np.eye(4)
        k1, A1, B1 = self.f_jacobians(x, u)
        k2, A2, B2 = self.f_jacobians(x + 0.5 * h * k1, u)
        k3, A3, B3 = self.f_jacobians(x + 0.5 * h * k2, u)
        _, A4, B4 = self.f_jacobians(x + h * k3, u)
        dk2x = A2 @ (eye + 0.5 * h * A1)
        dk2u = A2 @ (0.5 * h * B1) + B2
        dk3x = A3 @ (eye + 0.5 * h * dk2x)
        dk3u = A3 @ (0.5 * h * dk2u) + B3
        dk4x = A4 @ (eye + h * dk3x)
        dk4u = A4 @ (h * dk3u) + B4
        Fx = eye + (h / 6.0) * (A1 + 2.0 * dk2x + 2.0 * dk3x + dk4x)
        Fu = (h / 6.0) * (B1 + 2.0 * dk2u + 2.0 * dk3u + dk4u)
        return Fx, Fu

    # ------------------------------------------------------------ problems
    def shooting(self, x0: np.ndarray, n: int, terminal: object | None = None) -> Any:
        """A ``crocoddyl.ShootingProblem`` of ``n`` knots from the package state ``x0``."""
        crocoddyl = _crocoddyl()
        return crocoddyl.ShootingProblem(
            np.asarray(x0, float), [self._running] * n, terminal or self._terminal
        )

    def terminal_action(self, weights: np.ndarray) -> object:
        """A terminal knot with its own weights (the NMPC's cost-to-go diagonal)."""
        return self._cls(self, np.asarray(weights, float), 0.0, 0.0)


@dataclass(frozen=True)
class Trajectory:
    """An optimised swing-up: knots, held inputs and the tracking gains.

    Attributes:
        dt: knot period [s] (``hold`` samples of the controller's period).
        hold: controller samples per knot.
        x: knot states (N + 1, 4), package order, angles unwrapped from the start [rad, rad/s].
        u: held arm torques (N,) [N m].
        K: time-varying LQR gains (N, 4), ``u = u_k - K_k (x - x_k)`` [N m/rad, N m s/rad].
        K_final: the upright's discrete LQR gain after the last knot (4,).
        limit: the torque limit [N m]; the optimiser's box is ``box``.
        box: the optimiser's box [N m].
        reached: the terminal state is in the catch region.
        iterations: solver iterations.
        solve_time: wall time of the solve [s].
        cost: the optimal cost.
        Fx: the knots' state Jacobians (N, 4, 4), for the delay predictor.
        Fu: the knots' input Jacobians (N, 4).
    """

    dt: float  # [s]
    hold: int  # [samples]
    x: np.ndarray  # [rad, rad/s]
    u: np.ndarray  # [N m]
    K: np.ndarray  # [N m/rad, N m s/rad]
    K_final: np.ndarray  # [N m/rad, N m s/rad]
    limit: float  # [N m]
    box: float  # [N m]
    reached: bool
    iterations: int
    solve_time: float  # [s]
    cost: float
    Fx: np.ndarray = field(repr=False)
    Fu: np.ndarray = field(repr=False)

    @property
    def n(self) -> int:
        """Number of knots."""
        return int(self.u.shape[0])

    @property
    def t(self) -> np.ndarray:
        """Knot times [s], N + 1 of them."""
        return self.dt * np.arange(self.n + 1)

    @property
    def duration(self) -> float:
        """Horizon [s]."""
        return self.n * self.dt

    def as_dict(self) -> dict[str, object]:
        """JSON-ready record: ``t``, ``x``, ``u``, ``K`` and the settings."""
        return {
            "dt": self.dt,
            "hold": self.hold,
            "knots": self.n,
            "horizon_s": self.duration,
            "t": self.t.tolist(),
            "x": self.x.tolist(),
            "u": self.u.tolist(),
            "K": self.K.tolist(),
            "K_final": self.K_final.tolist(),
            "limit": self.limit,
            "box": self.box,
            "reached": self.reached,
            "iterations": self.iterations,
            "solve_time": self.solve_time,
            "cost": self.cost,
        }


def _tracking_weights(model: FurutaModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-knot tracking weights: the registry LQR's ``Q = diag(1, 10, 0.1, 0.1)``, ``R = 1/(m1 g l1)^2``."""
    return np.diag([1.0, 10.0, 0.1, 0.1]) * dt, np.array([[dt / _weight_moment(model) ** 2]])


def upright_gain(model: FurutaModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(K, P)`` of the discrete LQR of the upright at period ``dt`` with the tracking weights."""
    A, B = linearise(model)
    Ad, Bd = zoh(A, B, dt)
    Q, R = _tracking_weights(model, dt)
    K, P = dlqr_gain(Ad, Bd, Q, R)
    return K.reshape(-1), P


def tvlqr_gains(
    Fx: np.ndarray, Fu: np.ndarray, Q: np.ndarray, R: np.ndarray, P_final: np.ndarray
) -> np.ndarray:
    """Time-varying LQR gains along a trajectory: the backward Riccati recursion.

    ``K_k = (R + B_k' P_{k+1} B_k)^-1 B_k' P_{k+1} A_k``,
    ``P_k = Q + A_k' P_{k+1} (A_k - B_k K_k)``, from ``P_N = P_final``.

    Args:
        Fx: (N, n, n) state Jacobians ``A_k`` of the knots.
        Fu: (N, n) or (N, n, 1) input Jacobians ``B_k``.
        Q: (n, n) state weight per knot.
        R: (1, 1) input weight per knot.
        P_final: (n, n) the cost-to-go after the last knot.

    Returns:
        (N, n) gains.
    """
    n_k, n = Fx.shape[0], Fx.shape[1]
    K = np.empty((n_k, n))
    P = np.asarray(P_final, float)
    for k in range(n_k - 1, -1, -1):
        A = Fx[k]
        B = Fu[k].reshape(n, 1)
        Kk = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        P = Q + A.T @ P @ (A - B @ Kk)
        P = 0.5 * (P + P.T)
        K[k] = Kk.reshape(-1)
    return K


def _reached(x_final: np.ndarray, region: CatchRegion) -> bool:
    e = (x_final[1] + math.pi) % (2.0 * math.pi) - math.pi
    return bool(region(e, float(x_final[3]), float(x_final[2])))


def _straight_line(x0: np.ndarray, n: int) -> np.ndarray:
    """``n + 1`` states from ``x0`` to the upright nearest its pendulum angle, at rest, linear in time."""
    goal = np.zeros(4)
    goal[0] = x0[0]
    goal[1] = 2.0 * math.pi * math.floor(x0[1] / (2.0 * math.pi) + 0.5)
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    line: np.ndarray = (1.0 - s) * x0 + s * goal
    return line


def _resample(us: np.ndarray, n: int) -> np.ndarray:
    """A held input sequence stretched or shrunk to ``n`` knots (linear in normalised time)."""
    if len(us) == n:
        same: np.ndarray = us.copy()
        return same
    s_old = (np.arange(len(us)) + 0.5) / len(us)
    s_new = (np.arange(n) + 0.5) / n
    out: np.ndarray = np.interp(s_new, s_old, us)
    return out


def plan(
    model: FurutaModel,
    x0: np.ndarray,
    n: int,
    *,
    ts: float | None = None,
    torque_limit: float | None = None,
    weights: OCPWeights = DEFAULT_WEIGHTS,
    region: CatchRegion = TARGET,
    max_iter: int = 60,
    init: np.ndarray | None = None,
    friction: bool = True,
    problem: SwingUpProblem | None = None,
) -> Trajectory:
    """Optimise a swing-up of ``n`` knots from ``x0`` and its tracking gains.

    Args:
        model: the Furuta model.
        x0: start state (package order).
        n: number of knots (the horizon is ``n * dt``).
        ts: the controller's sample period [s] (default the rig's).
        torque_limit: the torque limit [N m] (default the rig's, see :func:`box_limit`).
        weights: the cost weights.
        region: the catch region the terminal state must reach.
        max_iter: Box-FDDP iteration cap.
        init: an initial guess of the held inputs (any length; resampled to ``n``).
        friction: include the rig's declared friction in the optimiser's model.
        problem: a prebuilt problem (its period and limit are used).

    Raises:
        ControllerError: bad arguments (no sample period, ``n < 1``).
    """
    crocoddyl = _crocoddyl()
    if problem is None:
        ts = _ts(model, ts)
        hold = knot_hold(ts)
        problem = SwingUpProblem(model, hold * ts, box_limit(model, torque_limit), weights, friction)
    else:
        hold = 1 if ts is None else max(1, int(round(problem.dt / ts)))
    if int(n) != n or n < 1:
        raise ControllerError(f"the horizon must be a whole number of knots >= 1, got {n!r}")
    n = int(n)
    x0 = np.asarray(x0, float).reshape(4)
    shooting = problem.shooting(x0, n)
    solver = crocoddyl.SolverBoxFDDP(shooting)
    solver.th_stop = STOP_TOLERANCE
    if init is not None:  # a previous solution: its inputs, resampled, rolled out
        us0 = [np.array([v]) for v in _resample(np.asarray(init, float), n)]
        xs0 = list(shooting.rollout(us0))
    else:  # cold start: the states on a straight line to the nearest upright (infeasible; FDDP closes the gaps)
        us0 = [np.zeros(1) for _ in range(n)]
        xs0 = list(_straight_line(x0, n))
    t0 = time.perf_counter()
    solver.solve(xs0, us0, int(max_iter), False)
    elapsed = time.perf_counter() - t0
    us = np.array([float(u[0]) for u in solver.us])
    # the solution as the loop sees it: the held inputs rolled out (FDDP may leave gaps)
    u_list = [np.array([v]) for v in us]
    xs = list(shooting.rollout(u_list))
    shooting.calc(xs, u_list)
    shooting.calcDiff(xs, u_list)
    Fx = np.array([np.array(d.Fx) for d in shooting.runningDatas])
    Fu = np.array([np.array(d.Fu).reshape(-1) for d in shooting.runningDatas])
    X = np.array(xs)
    K_final, P_final = upright_gain(model, problem.dt)
    Q, R = _tracking_weights(model, problem.dt)
    K = tvlqr_gains(Fx, Fu, Q, R, P_final)
    traj = Trajectory(
        dt=problem.dt,
        hold=hold,
        x=X,
        u=us,
        K=K,
        K_final=K_final,
        limit=problem.limit,
        box=problem.box,
        reached=_reached(X[-1], region),
        iterations=int(solver.iter),
        solve_time=elapsed,
        cost=float(solver.cost),
        Fx=Fx,
        Fu=Fu,
    )
    logger.debug(
        "plan: %d knots of %g s, %d iterations in %.3f s, reached %s",
        n,
        problem.dt,
        traj.iterations,
        elapsed,
        traj.reached,
    )
    return traj


def _ts(model: FurutaModel, ts: float | None) -> float:
    if ts is None:
        if model.rig is None:
            raise ControllerError("a model loaded from a URDF has no sample period: give ts [s]")
        ts = model.rig.ts
    return require_number("sample period ts [s]", ts, error=ControllerError)


def minimum_horizon(
    model: FurutaModel,
    x0: np.ndarray,
    *,
    ts: float | None = None,
    torque_limit: float | None = None,
    weights: OCPWeights = DEFAULT_WEIGHTS,
    region: CatchRegion = TARGET,
    max_time: float = MAX_SEARCH_TIME,
    max_iter: int = 60,
    friction: bool = True,
) -> Trajectory:
    """The minimum-time swing-up: the fewest knots whose solution reaches ``region``.

    A ladder from 0.2 s, 25 % longer each step, until a horizon reaches (at most ``max_time``), then bisection on
    the knot count between the last that did not and the first that did (see the module
    docstring); returns the shortest reaching trajectory.

    Raises:
        HorizonError: no horizon up to ``max_time`` reaches (``shortest`` is ``None``).
    """
    ts = _ts(model, ts)
    hold = knot_hold(ts)
    problem = SwingUpProblem(model, hold * ts, box_limit(model, torque_limit), weights, friction)
    n_max = max(2, int(math.ceil(max_time / problem.dt)))
    lo, n = 0, max(2, int(round(0.2 / problem.dt)))
    best: Trajectory | None = None
    while True:
        n = min(n, n_max)
        traj = plan(model, x0, n, ts=ts, max_iter=max_iter, region=region, problem=problem)
        if traj.reached:
            best = traj
            break
        lo = n
        if n >= n_max:
            raise HorizonError(
                f"no horizon up to {max_time:g} s brings the pendulum into the catch region: none under "
                f"this limit ({problem.box:.4g} N m box)",
                None,
            )
        n = max(n + 1, int(math.ceil(SEARCH_GROWTH * n)))
    hi = best.n
    while hi - lo > max(1, int(SEARCH_RESOLUTION * hi)):
        mid = (lo + hi) // 2
        traj = plan(model, x0, mid, ts=ts, max_iter=max_iter, region=region, init=best.u, problem=problem)
        if traj.reached:
            best, hi = traj, mid
        else:
            lo = mid
    logger.info("minimum-time swing-up: %d knots = %.3f s", best.n, best.duration)
    return best


class TrajectoryTracker(Controller):
    """Time-varying LQR tracking of a :class:`Trajectory`: ``u = u_k - K_k (x - x_k)``.

    The knot ``k`` of a sample is ``floor(i / hold)`` with ``i`` the samples since the first
    call; between knots the nominal state is the trajectory's RK4 sub-sampling (the same
    held input). After the last knot it regulates to the final knot with ``K_final``.

    Args:
        trajectory: the nominal and gains.
        ts: the controller's sample period [s].
        delay: the loop's input delay [samples]; the error is predicted that far ahead.
        name: a label.
    """

    def __init__(self, trajectory: Trajectory, ts: float, delay: int = 0, name: str = "tvlqr") -> None:
        self.trajectory = trajectory
        self.ts = require_number("sample period ts [s]", ts, error=ControllerError)
        if int(delay) != delay or delay < 0:
            raise ControllerError(f"delay must be a whole number of samples >= 0, got {delay!r}")
        self.delay = int(delay)
        self.name = name
        h = trajectory.hold
        # nominal state at every sample: knot states, linear between knots (one knot = hold samples)
        n = trajectory.n
        idx = np.arange(n * h + 1) / h
        self._x_nom = np.column_stack(
            [np.interp(idx, np.arange(n + 1), trajectory.x[:, j]) for j in range(4)]
        )
        self.reset()

    def reset(self) -> None:
        """Start at the trajectory's first knot at the next call."""
        self._t0: float | None = None
        self._sent: deque[float] = deque(maxlen=max(1, self.delay))

    def _knot(self, i: int) -> int:
        return i // self.trajectory.hold

    def nominal(self, i: int) -> tuple[np.ndarray, float, np.ndarray]:
        """Nominal state, input and gain at sample ``i`` (the final knot's after the end)."""
        tr = self.trajectory
        k = self._knot(i)
        if k >= tr.n:
            return tr.x[-1], 0.0, tr.K_final
        return self._x_nom[i], float(tr.u[k]), tr.K[k]

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]."""
        if self._t0 is None:
            self._t0 = t
        i = int(round((t - self._t0) / self.ts))
        e = np.asarray(x, float) - self.nominal(i)[0]
        tr = self.trajectory
        # predict the error over the delay with the commands already sent (oldest first)
        for j, u_sent in enumerate(list(self._sent)[-self.delay :] if self.delay else []):
            m = i - self.delay + j
            _, u_nom, _ = self.nominal(m)
            k = self._knot(m)
            if k < tr.n:
                A = tr.Fx[k]
                B = tr.Fu[k]
                if (
                    tr.hold > 1
                ):  # one sample of a knot: the knot's map taken to the power 1/hold, to first order
                    A = np.eye(4) + (A - np.eye(4)) / tr.hold
                    B = B / tr.hold
                e = A @ e + B * (u_sent - u_nom)
        _, u_nom, K = self.nominal(i + self.delay)
        u = float(u_nom - K @ e)
        u = min(max(u, -tr.limit), tr.limit)
        if self.delay:
            self._sent.append(u)
        return u


class OptimalSwingUp(Supervisor):
    """The optimal swing-up: plan at the first sample, track by TVLQR, catch with the stabiliser.

    The plan is made from the first measured state (the loop waits for it, as an offline
    computation would) with ``horizon`` knots, or the minimum-time horizon when ``horizon``
    is ``None``; it is kept for later runs from the same start.

    Args:
        model: the Furuta model.
        stabiliser: the balancing law handed over to in ``catch``.
        ts: the controller's sample period [s] (default the rig's).
        horizon: the plan's horizon [samples] (``None``: minimum time, plus ``margin``).
        margin: extra horizon over the minimum time [s] (default one knot per 10 of the minimum).
        torque_limit: the torque limit [N m] (default the rig's, see :func:`box_limit`).
        weights: the cost weights.
        catch: the catch region (default the registry's window).
        fallback: back to tracking the upright beyond this error [rad] (``None`` latches).
        delay: the loop's input delay [samples] for the tracker's predictor.
        name: a label.
    """

    def __init__(
        self,
        model: FurutaModel,
        stabiliser: Controller,
        *,
        ts: float | None = None,
        horizon: int | None = None,
        margin: float | None = None,
        torque_limit: float | None = None,
        weights: OCPWeights = DEFAULT_WEIGHTS,
        catch: CatchRegion = DEFAULT_REGION,
        fallback: float | None = None,
        delay: int = 0,
        name: str = "optimal",
    ) -> None:
        self.model = model
        self.ts = _ts(model, ts)
        if horizon is not None and (int(horizon) != horizon or horizon < 1):
            raise ControllerError(f"the horizon must be a whole number of samples >= 1, got {horizon!r}")
        self.horizon = None if horizon is None else int(horizon)
        self.margin = margin
        self.limit = box_limit(model, torque_limit)
        self.weights = weights
        self.region = catch
        self.delay = delay
        self.trajectory: Trajectory | None = None
        self._idle = _Idle()
        super().__init__(self._idle, stabiliser, catch=catch, fallback=fallback, name=name)

    def _key(self, x0: np.ndarray) -> tuple[object, ...]:
        m = self.model
        return (
            m.rig if m.rig is not None else m.description.source,
            m.inertia_model,
            tuple(np.round(np.asarray(x0, float), 9)),
            self.horizon,
            self.margin,
            self.ts,
            self.limit,
            self.weights,
        )

    def plan_for(self, x0: np.ndarray) -> Trajectory:
        """The trajectory from ``x0`` (cached per model, start and settings, for repeated runs).

        Raises:
            HorizonError: the fixed horizon does not reach :data:`TARGET` (the message gives the
                shortest that does, or "none under this limit").
        """
        key = self._key(x0)
        if key in _PLANS:
            return _PLANS[key]
        kw = {"ts": self.ts, "torque_limit": self.limit, "weights": self.weights}
        if self.horizon is None:
            best = minimum_horizon(self.model, x0, **kw)  # type: ignore[arg-type]
            extra = (
                max(1, int(round(0.1 * best.n))) if self.margin is None else int(round(self.margin / best.dt))
            )
            traj = plan(self.model, x0, best.n + extra, init=best.u, **kw) if extra else best  # type: ignore[arg-type]
            if not traj.reached:
                traj = best
        else:
            knots = int(math.ceil(self.horizon / knot_hold(self.ts)))
            traj = plan(self.model, x0, knots, **kw)  # type: ignore[arg-type]
            if not traj.reached:
                raise horizon_error(self.model, x0, self.horizon, self.ts, kw)
        if len(_PLANS) >= _PLAN_CACHE:
            _PLANS.pop(next(iter(_PLANS)))
        _PLANS[key] = traj
        return traj

    def prepare(self, x0: np.ndarray) -> None:
        """Plan from the start state now (the simulator's scenario calls this before the run)."""
        self.plan_for(x0)

    def reset(self) -> None:
        """Start in swing-up mode; the plan is made (or looked up) at the next sample."""
        super().reset()
        self._planned = False

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]."""
        if not self._planned:
            self.trajectory = self.plan_for(np.asarray(x, float))
            self.swing_up = TrajectoryTracker(self.trajectory, self.ts, self.delay)
            self._planned = True
        return super().__call__(t, x)

    def report(self) -> dict[str, object]:
        """The plan's figures for a run summary."""
        tr = self.trajectory
        if tr is None:
            return {}
        return {
            "horizon_knots": tr.n,
            "horizon_s": tr.duration,
            "knot_period": tr.dt,
            "box": tr.box,
            "reached": tr.reached,
            "iterations": tr.iterations,
            "solve_time": tr.solve_time,
        }


def horizon_error(
    model: FurutaModel, x0: np.ndarray, n: int, ts: float, kw: dict[str, object]
) -> HorizonError:
    """The error for a horizon of ``n`` samples that does not reach: names the shortest that does, or none."""
    try:
        best = minimum_horizon(model, x0, **kw)  # type: ignore[arg-type]
    except HorizonError:
        return HorizonError(
            f"horizon {n} samples ({n * ts:g} s) cannot bring the pendulum to the upright under the torque "
            f"limit: none under this limit does within {MAX_SEARCH_TIME:g} s",
            None,
        )
    samples = best.n * best.hold
    return HorizonError(
        f"horizon {n} samples ({n * ts:g} s) cannot bring the pendulum to the upright under the torque limit; "
        f"the shortest that can is {samples} samples ({best.duration:g} s)",
        samples,
    )


class _Idle(Controller):
    """Zero torque: the supervisor's swing-up before the plan exists."""

    name = "idle"

    def __call__(self, t: float, x: np.ndarray) -> float:
        return 0.0
