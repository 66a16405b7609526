"""Nonlinear model-predictive swing-up: Box-FDDP over a receding horizon, warm-started each sample.

At every sample the problem of :class:`~furuta_pin.controllers.optimal.SwingUpProblem` (the
package's dynamics, one arm input, the torque box, one RK4 knot per sample) is solved over
``horizon`` samples from the *measured* state, starting from the previous solution shifted by
one knot (its last input repeated); the first input is applied. The first sample has no previous
solution: it is solved from the straight line to the upright with ``first_iter`` iterations, every
later one with ``max_iter``. Through the supervisor, the registry's stabiliser takes over in the
catch window, as for the other swing-ups.

The wall time of every solve is recorded (:attr:`NMPCSwingUp.solve_times`); :meth:`NMPC.report`
gives their median and maximum and whether the maximum fits in the sample period on this machine.
"""

from __future__ import annotations

import logging
import time

import numpy as np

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
        max_iter: Box-FDDP iterations per sample (warm-started).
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
        max_iter: int = 2,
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
        self.max_iter = int(max_iter)
        self.first_iter = int(first_iter)
        self.name = name
        self.solve_times: list[float] = []
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and the recorded solve times."""
        self._xs: list[np.ndarray] | None = None
        self._us: list[np.ndarray] | None = None
        self.solve_times = []

    def __call__(self, t: float, x: np.ndarray) -> float:
        """Arm torque [N m]: the first input of the horizon's solution from the measured ``x``."""
        crocoddyl = _crocoddyl()
        x = np.asarray(x, float).reshape(4)
        shooting = self.problem.shooting(x, self.horizon)
        solver = crocoddyl.SolverBoxFDDP(shooting)
        solver.th_stop = STOP_TOLERANCE
        if self._us is None:
            xs0 = list(_straight_line(x, self.horizon))
            us0 = [np.zeros(1) for _ in range(self.horizon)]
            iters = self.first_iter
        else:
            assert self._xs is not None  # set with self._us
            us0 = self._us[1:] + [self._us[-1]]
            xs0 = [x] + self._xs[2:] + [self._xs[-1]]
            iters = self.max_iter
        t0 = time.perf_counter()
        solver.solve(xs0, us0, iters, False)
        self.solve_times.append(time.perf_counter() - t0)
        self._xs = [np.array(v) for v in solver.xs]
        self._us = [np.array(v) for v in solver.us]
        return float(self._us[0][0])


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

    def report(self) -> dict[str, object]:
        """Solve time per sample: median and maximum [s], the period, and whether it fits."""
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
        }
