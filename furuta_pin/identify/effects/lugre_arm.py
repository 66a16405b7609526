"""``lugre_arm``: LuGre friction on the arm (Acosta (2.28)-(2.30)), reusing :mod:`furuta_pin.plant.friction`.

The model (viscous ``sigma2`` is the separate :mod:`.viscous_arm`)::

    dz/dt = v - sigma0 |v| z / g(v),  g(v) = tau_c (1 + (r - 1) exp(-(v / v_s)^2)),  e_arm = -(sigma0 z + sigma1 dz/dt).

With the presliding displacement ``delta = tau_c / sigma0`` and ``zb = sigma0 z / tau_c``,
``dzb/dt = (v - |v| zb / gt(v)) / delta`` (``gt = g / tau_c``) and
``e_arm = -(tau_c zb + sigma1 (v - |v| zb / gt))``: for fixed ``(delta, r, v_s)`` the
torque is linear in ``(tau_c, sigma1)``. ``zb`` is integrated along the measured
velocity with the exact exponential update of
:meth:`furuta_pin.plant.friction.LuGreParams.z_step`. The nonlinear settings are
searched on a grid and refined by Nelder-Mead on their logarithms.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from furuta_pin.identify.effects.base import Design, Effect, EffectContext, SimContext, stuck_intervals
from furuta_pin.plant.base import PlantComponent
from furuta_pin.plant.friction import ArmFriction, LuGreParams

__all__ = ["EFFECT", "LuGreArm", "bristle"]


def bristle(
    v: np.ndarray, ts: float, delta: float, ratio: float, v_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """The normalised bristle state ``zb`` and ``gt(v)`` at the samples of ``v`` (from ``zb = 0``).

    Each interval uses its mean velocity, held (the update of ``LuGreParams.z_step``).
    """
    v = np.asarray(v, dtype=float)
    gt = 1.0 + (ratio - 1.0) * np.exp(-((v / v_s) ** 2))
    vm = 0.5 * (v[1:] + v[:-1])
    gm = 1.0 + (ratio - 1.0) * np.exp(-((vm / v_s) ** 2))
    x = np.abs(vm) * ts / (delta * gm)
    e = np.exp(-x)
    phi = np.where(x < 1e-8, 1.0 - 0.5 * x, -np.expm1(-x) / np.maximum(x, 1e-300))
    drive = vm * ts / delta * phi
    z = np.empty_like(v)
    zk = 0.0
    z[0] = 0.0
    for k in range(vm.size):
        zk = zk * e[k] + drive[k]
        z[k + 1] = zk
    return z, gt


SIMPLEX_STEP = 0.5  # first step of the refinement on each log-setting (a factor e^0.5 = 1.65)


class LuGreArm(Effect):
    """LuGre arm friction; parameters ``sigma0``, ``sigma1``, ``tau_c``, ``tau_s``, ``v_s``."""

    name = "lugre_arm"
    summary = "LuGre (Acosta (2.28)-(2.30)) on the arm, without the viscous term"
    n_nonlinear = 3

    def candidates(self, ctx: EffectContext) -> list[dict[str, float]]:
        """A grid over ``delta`` (1e-4..1e-2 rad), ``ratio`` (1..3) and ``v_s`` (0.05, 0.2 rad/s)."""
        return [
            {"delta": d, "ratio": r, "v_s": s}
            for d in (1e-4, 1e-3, 1e-2)
            for r in (1.0, 2.0, 3.0)
            for s in (0.05, 0.15, 0.4)
        ]

    def refine(self, ctx: EffectContext, settings: dict[str, float], cost: object) -> dict[str, float]:
        """Nelder-Mead on ``(log delta, log(ratio), log v_s)`` with ``ratio >= 1``."""

        def unpack(x: np.ndarray) -> dict[str, float]:
            return {"delta": math.exp(x[0]), "ratio": 1.0 + math.exp(x[1]), "v_s": math.exp(x[2])}

        x0 = np.array(
            [
                math.log(settings["delta"]),
                math.log(max(settings["ratio"] - 1.0, 0.02)),
                math.log(settings["v_s"]),
            ]
        )
        # an explicit first simplex: SciPy's default steps are 5 % of each coordinate and 2.5e-4
        # for a zero one, and log(ratio - 1) is exactly 0 at the grid's ratio 2, which froze it there
        simplex = np.vstack([x0, x0 + np.diag(np.full(3, SIMPLEX_STEP))])
        res = minimize(
            lambda x: float(cost(unpack(x))),  # type: ignore[operator]  # cost is the caller's callable
            x0,
            method="Nelder-Mead",
            options={"maxfev": 60, "xatol": 0.02, "fatol": 1e-12, "initial_simplex": simplex},
        )
        best = unpack(res.x)
        return best if float(cost(best)) <= float(cost(settings)) else settings  # type: ignore[operator]  # cost is the caller's callable

    def design(self, ctx: EffectContext, settings: dict[str, float]) -> Design:
        """Columns for ``tau_c`` and ``sigma1``."""
        v = ctx.prepared.v_slow[:, 0]
        z, gt = bristle(v, ctx.prepared.ts, settings["delta"], settings["ratio"], settings["v_s"])
        zdot = v - np.abs(v) * z / gt
        m = ctx.prepared.interval_mean
        return Design.linear([ctx.arm(-m(z)), ctx.arm(-m(zdot))], ("tau_c", "sigma1"), lower=[0.0, 0.0])

    def params(self, coeffs: np.ndarray, settings: dict[str, float]) -> dict[str, float]:
        """The LuGre parameters."""
        tau_c = float(coeffs[0])
        return {
            "sigma0": tau_c / settings["delta"],
            "sigma1": float(coeffs[1]),
            "tau_c": tau_c,
            "tau_s": tau_c * settings["ratio"],
            "v_s": settings["v_s"],
        }

    def reaction_intervals(self, ctx: EffectContext) -> np.ndarray:
        """Where the arm sticks or crawls (see :mod:`.coulomb_arm`)."""
        return stuck_intervals(ctx.prepared)

    def component(self, params: dict[str, float], sim: SimContext) -> PlantComponent | None:
        """The friction module's :class:`~furuta_pin.plant.friction.ArmFriction` with these parameters."""
        if params["tau_c"] <= 0.0:
            return None
        lugre = LuGreParams(
            sigma0=params["sigma0"],
            sigma1=params["sigma1"],
            sigma2=0.0,
            tau_c=params["tau_c"],
            tau_s=max(params["tau_s"], params["tau_c"]),
            v_s=params["v_s"],
        )
        return ArmFriction(sim.model, lugre)


EFFECT = LuGreArm()
