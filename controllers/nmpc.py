"""Nonlinear model-predictive swing-up: a real-time iteration of Box-FDDP over a receding horizon.

The problem is :class:`~furuta_pin.controllers.optimal.SwingUpProblem`'s (the package's dynamics,
one arm input, the torque box, one RK4 knot per sample) over ``horizon`` samples from the
*measured* state. The first sample has no previous solution: the nonlinear problem is solved from
the straight line to the upright with ``first_iter`` Box-FDDP iterations. Every later sample is
one **real-time iteration** (Diehl, Bock and Schloeder 2005, "A real-time iteration scheme for
nonlinear optimization in optimal feedback control", SIAM J. Control Optim. 43(5)):

1. the previous solution is shifted by one knot (its last input and state repeated) and its first
   state replaced by the measured one; every knot is linearised at its own state and input
   (multiple shooting: an open-loop rollout of a swing-up drifts off the plan) in one compiled
   call (:func:`~furuta_pin.controllers.optimal_kernels.knots`; exact RK4 Jacobians);
2. each knot becomes Crocoddyl's C++ ``ActionModelLQR``: the affine dynamics
   ``x' = A_k x + B_k u + f_k`` of that linearisation and the Gauss-Newton expansion of the knot's
   cost, with the torque box as its control bounds;
3. Box-FDDP solves that box-constrained LQ problem from the shifted solution, closing its gaps
   (``max_iter`` iterations, all in C++), and the first input is applied.

One Gauss-Newton step per sample on a trajectory that is re-linearised at every sample is what
makes the solve fit in the period; the Python per-knot model of the first solve runs only once.
Where the compiled knot is not exact for the model (``SwingUpProblem.kernel is None``) every
sample solves the nonlinear problem with ``max_iter`` iterations instead. Through the
supervisor, the registry's stabiliser takes over in the catch window, as for the other swing-ups.

The wall time of every solve is recorded (:attr:`NMPCSwingUp.solve_times`); :meth:`NMPC.report`
gives their median and maximum and whether the maximum fits in the sample period on this machine.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from furuta_pin.controllers import optimal_kernels as kernels
from furuta_pin.controllers.base import Controller
from furuta_pin.controllers.optimal import (
    DEFAULT_WEIGHTS,
    STOP_TOLERANCE,
    OCPWeights,
    SwingUpProblem,
    _crocoddyl,
    _straight_line,
    _ts,
    box_limit,
)
from furuta_pin.controllers.supervisor import DEFAULT_REGION, CatchRegion, Supervisor
from furuta_pin.errors import ControllerError
from furuta_pin.model.dynamics import FurutaModel

__all__ = ["DEFAULT_HORIZON", "MIN_HORIZON", "NMPC", "NMPCSwingUp"]

logger = logging.getLogger(__name__)

#: Default horizon [s]: longer than the default rig's minimum-time swing-up (0.55 s, docs/optimal_control.md).
DEFAULT_HORIZON = 0.8  # [s]

#: The shortest horizon [samples]: one knot cannot both move and be scored at its end.
MIN_HORIZON = 2


class NMPCSwingUp(Controller):
    """The receding-horizon law: solve, apply the first input, shift.

    Args:
        model: the Furuta model.
        horizon: knots of the horizon [samples], at least :data:`MIN_HORIZON`.
        ts: the controller's sample period [s] (default the rig's).
        torque_limit: the torque limit [N m] (default the rig's, see
            :func:`~furuta_pin.controllers.optimal.box_limit`).
        weights: the cost weights.
        max_iter: Box-FDDP iterations per sample on the linearised problem (warm-started).
        first_iter: iterations of the first, cold solve.
        name: a label.

    Raises:
        ControllerError: a horizon below :data:`MIN_HORIZON` or not a whole number.
    """

    def __init__(
        self,
        model: FurutaModel,
        horizon: int,
        *,
        ts: float | None = None,
        torque_limit: float | None = None,
        weights: OCPWeights = DEFAULT_WEIGHTS,
        max_iter: int = 1,
        first_iter: int = 60,
        name: str = "nmpc",
    ) -> None:
        if isinstance(horizon, bool) or int(horizon) != horizon or horizon < MIN_HORIZON:
            raise ControllerError(
                f"the NMPC horizon must be a whole number of samples >= {MIN_HORIZON}, got {horizon!r}"
            )
        self.horizon = int(horizon)
        self.ts = _ts(model, ts)
        self.problem = SwingUpProblem(model, self.ts, box_limit(model, torque_limit), weights, friction=True)
        self.weights = weights
        self.max_iter = int(max_iter)
        self.first_iter = int(first_iter)
        self.name = name
        self.solve_times: list[float] = []
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and the recorded solve times."""
        self._xs: list[np.ndarray] | None = None
        self._us: list[np.ndarray] | None = None
        self._lq: Any = None
        self._t_last: float | None = None
        self._gains = np.zeros((self.horizon, 4))
        self.solve_times = []

    def compensate_arm_friction(self) -> None:
        """The loop cancels the arm's friction law: the problem leaves it out (see ``SwingUpProblem``)."""
        pr = self.problem
        self.problem = SwingUpProblem(
            pr.model, pr.dt, pr.limit, pr.weights, friction=True, arm_compensated=True
        )
        self.reset()

    def _nonlinear(self, x: np.ndarray, iters: int) -> None:
        """Box-FDDP on the nonlinear knots from ``x`` (the first sample, or no compiled knot)."""
        crocoddyl = _crocoddyl()
        shooting = self.problem.shooting(x, self.horizon)
        solver = crocoddyl.SolverBoxFDDP(shooting)
        solver.th_stop = STOP_TOLERANCE
        if self._us is None:
            xs0 = list(_straight_line(x, self.horizon))
            us0 = [np.zeros(1) for _ in range(self.horizon)]
        else:
            assert self._xs is not None  # set with self._us
            us0 = self._us[1:] + [self._us[-1]]
            xs0 = [x] + self._xs[2:] + [self._xs[-1]]
        solver.solve(xs0, us0, iters, False)
        self._xs = [np.array(v) for v in solver.xs]
        self._us = [np.array(v) for v in solver.us]
        self._gains = np.array([np.asarray(v).reshape(4) for v in solver.K])

    def _lq_problem(self) -> Any:
        """The horizon's C++ LQ knots, their shooting problem and solver (built once, updated per sample)."""
        if self._lq is None:
            crocoddyl = _crocoddyl()
            box = self.problem.box
            running = []
            for _ in range(self.horizon):
                m = crocoddyl.ActionModelLQR(4, 1)
                m.u_lb, m.u_ub = np.array([-box]), np.array([box])
                running.append(m)
            terminal = crocoddyl.ActionModelLQR(4, 1)
            shooting = crocoddyl.ShootingProblem(np.zeros(4), running, terminal)
            solver = crocoddyl.SolverBoxFDDP(shooting)
            solver.th_stop = STOP_TOLERANCE
            self._lq = (running, terminal, shooting, solver)
        return self._lq

    def _real_time_iteration(self, x: np.ndarray) -> None:
        """One Gauss-Newton step of the horizon from the measured ``x`` (see the module docstring)."""
        assert self._us is not None and self._xs is not None
        pr, w = self.problem, self.weights
        kernel = pr.kernel
        assert kernel is not None  # checked by the caller
        # the warm start: the previous plan shifted by one knot (multiple shooting: its states, not a
        # rollout; an open-loop rollout of a swing-up drifts off the plan), the first the measured one
        X = np.array([x] + self._xs[2:] + [self._xs[-1]])
        us = np.array([float(u[0]) for u in self._us[1:]] + [float(self._us[-1][0])])
        Xn, F = kernels.knots(kernel.params, X, us, self.ts)
        running, terminal, shooting, solver = self._lq_problem()
        dt = self.ts
        wx_run = dt * np.asarray(w.state, float)
        r_u = np.zeros(1)
        R = np.array([[2.0 * dt * w.control / pr.box**2]])
        N = np.zeros((4, 1))
        G, H, g, h = running[0].G, running[0].H, running[0].g, running[0].h
        n = len(running)
        A_all = np.ascontiguousarray(F[:, :, :4])
        B_all = np.ascontiguousarray(F[:, :, 4:])
        f_all = Xn - np.einsum("kij,kj->ki", A_all, X[:n]) - B_all[:, :, 0] * us[:, None]
        weights = np.vstack((np.tile(wx_run, (n, 1)), np.asarray(w.terminal, float)))
        Q_all, q_all = _gauss_newton(X[: n + 1], weights)
        for k, m in enumerate(running):
            m.setLQR(A_all[k], B_all[k], Q_all[k], R, N, G, H, f_all[k], q_all[k], r_u, g, h)
        terminal.setLQR(
            np.eye(4), np.zeros((4, 1)), Q_all[n], np.zeros((1, 1)), N, G, H, np.zeros(4), q_all[n], r_u, g, h
        )
        shooting.x0 = x
        solver.solve(list(X), [np.array([v]) for v in us], self.max_iter, False)
        self._xs = [np.array(v) for v in solver.xs]
        self._us = [np.array(v) for v in solver.us]

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: the first input of the horizon's solution from the measured ``x``."""
        x = np.asarray(x, float).reshape(4)
        if self._t_last is not None and t - self._t_last > 1.5 * self.ts:
            # called again after the stabiliser held the pendulum for a while (a fallback): the
            # previous solution is from before the catch, so the horizon is solved cold
            self._xs = self._us = None
        self._t_last = t
        t0 = time.perf_counter()
        if self._us is None:
            self._nonlinear(x, self.first_iter)
        elif self.problem.kernel is None:
            self._nonlinear(x, self.max_iter)
        else:
            self._real_time_iteration(x)
        self.solve_times.append(time.perf_counter() - t0)
        assert self._us is not None
        return float(self._us[0][0])


def _gauss_newton(X: np.ndarray, wx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, q)`` per row of ``X`` (K, 4): the knot cost ``sum_i wx_i r_i(x)^2`` expanded at that state.

    ``r = (theta_arm, 2 sin(theta_pend / 2), dtheta_arm, dtheta_pend)``; the Gauss-Newton Hessian is
    ``2 diag(wx J^2)`` with ``J = dr/dx`` diagonal, the gradient ``2 wx r J``, so that
    ``1/2 y' Q y + q' y`` matches the cost to second order at ``y = x`` (up to a constant).
    ``wx`` is (K, 4), one row of weights per state. Returns (K, 4, 4) and (K, 4).
    """
    r = X.copy()
    r[:, 1] = 2.0 * np.sin(0.5 * X[:, 1])
    jac = np.ones_like(X)
    jac[:, 1] = np.cos(0.5 * X[:, 1])
    hess = 2.0 * wx * jac * jac
    Q = np.zeros((X.shape[0], 4, 4))
    idx = np.arange(4)
    Q[:, idx, idx] = hess
    return Q, 2.0 * wx * r * jac - hess * X


class NMPC(Supervisor):
    """NMPC swing-up caught by the stabiliser in the catch window.

    Args:
        model: the Furuta model.
        stabiliser: the balancing law.
        horizon: knots [samples] (default :data:`DEFAULT_HORIZON` in samples of ``ts``).
        ts: the controller's sample period [s] (default the rig's).
        catch: the catch window.
        fallback: back to the NMPC beyond this pendulum error [rad] (``None`` latches).
        **kwargs: passed to :class:`NMPCSwingUp`.
    """

    def __init__(
        self,
        model: FurutaModel,
        stabiliser: Controller,
        *,
        horizon: int | None = None,
        ts: float | None = None,
        catch: CatchRegion = DEFAULT_REGION,
        fallback: float | None = None,
        **kwargs: object,
    ) -> None:
        ts_ = _ts(model, ts)
        n = int(round(DEFAULT_HORIZON / ts_)) if horizon is None else horizon
        self.mpc = NMPCSwingUp(model, n, ts=ts_, **kwargs)  # type: ignore[arg-type]
        super().__init__(self.mpc, stabiliser, catch=catch, fallback=fallback, name="nmpc")

    def compensate_arm_friction(self) -> None:
        """The loop cancels the arm's friction law: the horizon's problem leaves it out."""
        self.mpc.compensate_arm_friction()

    def report(self) -> dict[str, object]:
        """Solve time per sample: median and maximum [s], the period, and whether each fits in it."""
        st = np.array(self.mpc.solve_times)
        if st.size == 0:
            return {"horizon": self.mpc.horizon, "solves": 0}
        warm = st[1:] if st.size > 1 else st
        return {
            "horizon": self.mpc.horizon,
            "solves": int(st.size),
            "first_solve_s": float(st[0]),
            "solve_median_s": float(np.median(warm)),
            "solve_max_s": float(np.max(warm)),
            "period_s": self.mpc.ts,
            "fits_in_period": bool(np.max(warm) <= self.mpc.ts),
            "median_fits_in_period": bool(np.median(warm) <= self.mpc.ts),
        }
