"""``motor_electrical``: the armature's R-L lag when ``voltage`` is logged.

With ``L di/dt = V - R i - kb w`` (Hernández-Guzmán section 15.7) the torque
``km i`` follows ``tau - b_emf w`` (``tau = km V / R`` the static torque the importer
logs, ``b_emf = km kb / R`` the back-emf damping) through a first-order lag of time
constant ``te = L / R``. The effect is ``e_arm = lag(tau) - tau - b_emf lag(w)``:
a fixed part and one linear column for ``b_emf``. For the held ``tau_k`` the lag
output ``y`` at the samples and its interval mean are exact:

    y_{k+1} = tau_k + (y_k - tau_k) a,    mean_k = tau_k + (y_k - tau_k) (te / Ts) (1 - a),

``a = exp(-Ts / te)``. ``te`` is searched on a logarithmic grid from 0.3 to 60 ms and refined by golden
section; the rate is lagged the same way (held per sample).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize_scalar

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext
from furuta_pin.plant.base import PlantComponent

__all__ = ["EFFECT", "LagComponent", "MotorElectrical", "lag_interval_mean"]


def lag_interval_mean(tau: np.ndarray, ts: float, te: float) -> np.ndarray:
    """Interval means of a first-order lag (time constant ``te``) driven by the held ``tau``, from rest at ``tau[0]``."""
    a = math.exp(-ts / te)
    w = (te / ts) * (1.0 - a)
    y = float(tau[0])
    out = np.empty_like(tau)
    for k, u in enumerate(tau):
        out[k] = u + (y - u) * w
        y = u + (y - u) * a
    return out


class LagComponent(PlantComponent):
    """The arm torque lags: ``dy/dt = (u - b_emf w - y) / te``; adds ``y - u``.

    Args:
        te: time constant [s].
        y0: initial lag output [N m].
        b_emf: back-emf damping [N m s/rad].
    """

    name = "motor_electrical"
    n_states = 1
    implicit = True

    def __init__(self, te: float, y0: float, b_emf: float = 0.0) -> None:
        self.te = float(te)
        self.y0 = float(y0)
        self.b_emf = float(b_emf)

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """The lag at ``y0``."""
        return np.array([self.y0])

    def forces(self, x: np.ndarray, z: np.ndarray, u: float) -> np.ndarray:
        """``(y - u, 0)`` [N m]."""
        return np.array([float(z[0]) - u, 0.0])

    def substep_update(
        self, x_old: np.ndarray, x_new: np.ndarray, z: np.ndarray, u: float, h: float
    ) -> np.ndarray:
        """Exact lag update over the substep (the rate held at the substep's mean)."""
        target = u - self.b_emf * 0.5 * (float(x_old[2]) + float(x_new[2]))
        return np.array([target + (float(z[0]) - target) * math.exp(-h / self.te)])


class MotorElectrical(Effect):
    """Armature lag; parameters ``te`` [s], ``b_emf`` [N m s/rad] and, with the rig's resistance, ``inductance`` [H]."""

    name = "motor_electrical"
    summary = "applied torque = tau through a first-order lag te = L / R"
    requires = ("voltage",)
    n_nonlinear = 1

    def candidates(self, ctx: EffectContext) -> list[dict[str, float]]:
        """``te`` from 0.3 to 60 ms."""
        return [{"te": float(te)} for te in np.geomspace(3e-4, 6e-2, 12)]

    def refine(self, ctx: EffectContext, settings: dict[str, float], cost: object) -> dict[str, float]:
        """Golden section on ``log te`` around the best grid point."""
        x0 = math.log(settings["te"])
        step = math.log(6e-2 / 3e-4) / 11

        def f(x: float) -> float:
            return float(cost({"te": math.exp(x)}))  # type: ignore[operator]  # cost is the caller's callable

        res = minimize_scalar(f, bounds=(x0 - step, x0 + step), method="bounded", options={"xatol": 0.01})
        return {"te": float(math.exp(res.x))} if res.fun <= f(x0) else settings

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Fixed part ``lag(tau) - tau`` and the column ``-lag(w)`` for ``b_emf``."""
        tau = ctx.prepared.tau
        ts = ctx.prepared.ts
        mean = lag_interval_mean(tau, ts, settings["te"])
        w = lag_interval_mean(ctx.prepared.interval_mean(ctx.prepared.v[:, 0]), ts, settings["te"])
        return Design(
            columns=ctx.arm(-w)[:, :, None],
            offset=ctx.arm(mean - tau),
            names=("b_emf",),
            lower=np.zeros(1),
            upper=np.full(1, np.inf),
        )

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """``{"te", "b_emf"}`` (:meth:`derived_params` adds ``inductance``)."""
        return {"te": float(settings["te"]), "b_emf": float(coeffs[0])}

    def derived_params(self, params: dict[str, float], ctx: EffectContext) -> dict[str, float]:
        """``inductance`` = ``te R`` [H], when the rig gives the armature resistance ``R``."""
        rig = ctx.rig
        return {"inductance": params["te"] * rig.motor_r} if rig is not None and rig.motor_r > 0 else {}

    def feature(self, ctx: EffectContext) -> np.ndarray:
        """The command's rate of change [N m/s]."""
        out: np.ndarray = np.gradient(ctx.prepared.tau, ctx.prepared.ts)
        return out

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent:
        """The lag, starting at the window's first command."""
        return LagComponent(params["te"], float(sim.tau[sim.start]), params["b_emf"])


EFFECT = MotorElectrical()
